//! The time budget of a render and its fixed phases.
//!
//! `--time T` is the wall time of the whole render. The integrators' fixed phases (the
//! Metropolis bootstraps, two-stage MLT's pilot) are sized to fit it: they run their candidates
//! in fixed-size chunks ([`run_chunks`]) and stop between chunks once their share of `T`
//! ([`START_UP_SHARE`]) is spent, using fewer candidates than asked. Which candidates were used
//! is then a prefix of the candidate indices, so the result is a function of their number
//! alone; without a time budget every chunk runs and the result is the same, bit for bit, as
//! one parallel pass over all candidates. The same chunks look at the stop flag, so an
//! interrupt ends a fixed phase within one chunk's time.

use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The share of a time budget the fixed start-up phases (bootstrap and pilot together) may
/// take.
pub const START_UP_SHARE: f64 = 0.1;

/// Candidates per chunk of a fixed phase (a multiple of it for MMLT's depths): small enough
/// that a chunk takes milliseconds, so that a deadline or an interrupt is met promptly.
pub const CHUNK: usize = 1024;

/// When a fixed phase must end: its deadline (none without a time budget) and the stop flag.
#[derive(Clone, Copy, Debug)]
pub struct PhaseLimit<'a> {
    /// Stop starting chunks after this instant.
    pub deadline: Option<Instant>,
    /// The render's interrupt flag.
    pub stop: &'a AtomicBool,
}

impl<'a> PhaseLimit<'a> {
    /// No deadline: only `stop` ends the phase early.
    pub fn unlimited(stop: &'a AtomicBool) -> PhaseLimit<'a> {
        PhaseLimit { deadline: None, stop }
    }

    /// A deadline `seconds` from now (none if `seconds` is `None`).
    pub fn within(seconds: Option<f64>, stop: &'a AtomicBool) -> PhaseLimit<'a> {
        PhaseLimit {
            deadline: seconds.map(|s| Instant::now() + Duration::from_secs_f64(s.clamp(0.0, 1e9))),
            stop,
        }
    }

    /// True once the stop flag is set.
    pub fn stopped(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }

    /// True once the deadline has passed.
    pub fn expired(&self) -> bool {
        self.deadline.is_some_and(|d| Instant::now() >= d)
    }
}

/// How a chunked phase ended.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PhaseEnd {
    /// Work items done (a prefix `0..done` of them).
    pub done: usize,
    /// Items asked for.
    pub requested: usize,
    /// True if the deadline cut the phase short.
    pub truncated: bool,
    /// True if the stop flag cut it short.
    pub interrupted: bool,
}

/// Runs the work items `0..n` in chunks of `chunk` items: `work(range)` computes one chunk
/// (returning `None` if it saw the stop flag and gave up), in parallel batches of a few chunks
/// per thread; after each batch `merge` gets the batch's results in chunk order, and the phase
/// ends early if `limit`'s deadline has passed (at least one batch runs) or its stop flag is
/// set (the chunks after the first abandoned one are discarded). The items done are always a
/// prefix of `0..n` whose length is a multiple of `chunk` (or `n`).
pub fn run_chunks<T: Send>(
    n: usize,
    chunk: usize,
    limit: &PhaseLimit,
    work: impl Fn(std::ops::Range<usize>) -> Option<T> + Sync,
    mut merge: impl FnMut(Vec<T>),
) -> PhaseEnd {
    let chunk = chunk.max(1);
    let chunks = n.div_ceil(chunk);
    // Batches of one chunk per thread at first (so that a short budget is met), growing to
    // four per thread.
    let threads = rayon::current_num_threads().max(1);
    let mut batch = threads;
    let mut end = PhaseEnd {
        requested: n,
        ..Default::default()
    };
    let mut next = 0;
    while next < chunks {
        if limit.stopped() {
            end.interrupted = true;
            break;
        }
        let last = (next + batch).min(chunks);
        let results: Vec<Option<T>> = (next..last)
            .into_par_iter()
            .map(|c| {
                if limit.stopped() {
                    return None;
                }
                work(c * chunk..((c + 1) * chunk).min(n))
            })
            .collect();
        let complete = results.iter().take_while(|r| r.is_some()).count();
        end.done = ((next + complete) * chunk).min(n);
        merge(results.into_iter().map_while(|r| r).collect());
        if complete < last - next {
            end.interrupted = true;
            break;
        }
        next = last;
        batch = (batch * 2).min(4 * threads);
        if next < chunks && limit.expired() {
            end.truncated = true;
            break;
        }
    }
    end
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunks_are_a_prefix_and_stop_and_deadline_cut_them() {
        let stop = AtomicBool::new(false);
        let mut seen = Vec::new();
        let end = run_chunks(
            10_000,
            100,
            &PhaseLimit::unlimited(&stop),
            |r| Some(r.sum::<usize>()),
            |b| seen.extend(b),
        );
        assert_eq!(end.done, 10_000);
        assert!(!end.truncated && !end.interrupted);
        assert_eq!(seen.len(), 100);
        assert_eq!(seen.iter().sum::<usize>(), (0..10_000).sum::<usize>());
        // A deadline in the past: one batch runs.
        let end = run_chunks(
            1_000_000,
            10,
            &PhaseLimit::within(Some(0.0), &stop),
            |r| Some(r.len()),
            |_| {},
        );
        assert!(end.truncated && end.done > 0 && end.done < 1_000_000 && end.done % 10 == 0);
        stop.store(true, Ordering::Relaxed);
        let end = run_chunks(1_000, 10, &PhaseLimit::unlimited(&stop), |r| Some(r.len()), |_| {});
        assert!(end.interrupted && end.done == 0);
    }
}
