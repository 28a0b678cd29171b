//! The Markov-chain driver every Metropolis integrator shares (Veach's path-space MLT, PSSMLT,
//! MMLT): the start-up bootstrap that estimates b = ∫f* and picks the chains' seeds (thesis
//! §11.3, seed notes §3.3), and the loop that runs many chains in parallel and records their
//! expected-value splats on the film.
//!
//! What a chain *is* (its state, its mutations, its acceptance) lives in the integrator; the
//! driver only asks each chain for one step at a time. Splats are buffered per chain and
//! applied to the film after each round in chain order, so the image is the same bit for bit
//! whatever the number of threads (rounds are sized from the budget, not from timings, when a
//! mutation count is given).

use crate::film::Film;
use crate::geometry::Vec2;
use crate::scene::Scene;
use crate::spectrum::Rgb;
use mcmc::Rng;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

/// Splats recorded by one chain during one round: (raster position, value). The value is
/// the recorded path's f(x̄)/f*(x̄) times its expected-value weight (a or 1 − a), unscaled;
/// the image scale b · pixels / mutations is applied when the image is formed.
#[derive(Default, Debug, Clone)]
pub struct Splats {
    values: Vec<(Vec2, Rgb)>,
    bad: u64,
}

impl Splats {
    /// Records `v` at `p_raster`. A NaN, infinite or negative value is counted and dropped
    /// (never splatted); a black one is skipped.
    #[inline]
    pub fn add(&mut self, p_raster: Vec2, v: Rgb) {
        if !v.is_finite() || v.has_negative() || !(p_raster.x.is_finite() && p_raster.y.is_finite()) {
            self.bad += 1;
            return;
        }
        if !v.is_black() {
            self.values.push((p_raster, v));
        }
    }
    /// The splats recorded so far.
    pub fn values(&self) -> &[(Vec2, Rgb)] {
        &self.values
    }
    /// Values dropped for being NaN, infinite or negative.
    pub fn bad(&self) -> u64 {
        self.bad
    }
    fn clear(&mut self) {
        self.values.clear();
        self.bad = 0;
    }
}

/// One Markov chain of a Metropolis integrator: its state, random stream and statistics.
pub trait MarkovChain: Send {
    /// Makes one mutation (propose, accept or reject) and records the expected values: the
    /// proposal with weight a and the current state with weight 1 − a (thesis §11.3.2).
    fn step(&mut self, scene: &Scene, splats: &mut Splats);
}

/// How long the chains run.
#[derive(Clone, Debug, Default)]
pub struct ChainBudget {
    /// Total mutations over all chains (mutations per pixel × pixels), split evenly over the
    /// chains (the first `mutations % chains` get one more). With `time`, an upper bound.
    pub mutations: u64,
    /// Wall-clock budget in seconds.
    pub time: Option<f64>,
    /// Call the preview callback about every this many seconds (between rounds).
    pub preview_every: Option<f64>,
    /// Splat through the film's reconstruction filter (Veach) rather than into the one pixel
    /// containing the point (pbrt-v3's MLT).
    pub filtered: bool,
}

/// What [`run_chains`] did.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct ChainRun {
    /// Mutations made, over all chains.
    pub mutations: u64,
    /// Mutations made by each chain.
    pub per_chain: Vec<u64>,
    /// Wall time, seconds.
    pub elapsed_seconds: f64,
    /// True if `stop` ended the run early.
    pub interrupted: bool,
    /// Splat values that were NaN, infinite or negative (dropped).
    pub bad_samples: u64,
}

/// Mutations per round over all chains: bounds the splat buffers (two splats a mutation at
/// most, 20 bytes each: about 40 MB) and sets how often previews and the clock are looked at.
const ROUND_MUTATIONS: u64 = 1 << 20;
/// How often (in mutations) a chain looks at the stop flag and the deadline inside a round.
const CHECK_EVERY: u64 = 256;

/// Runs `chains` until the budget is spent or `stop` is set, recording their splats on
/// `film`. `progress(done, total)` is called after each round (total = 0 for a time budget);
/// `preview(film, mutations_done)` when a preview is due (and never after the last round: the
/// caller writes the final image itself).
pub fn run_chains<C: MarkovChain>(
    scene: &Scene,
    chains: &mut [C],
    film: &Film,
    budget: &ChainBudget,
    stop: &AtomicBool,
    progress: &(dyn Fn(u64, u64) + Sync),
    preview: &mut dyn FnMut(&Film, u64),
) -> ChainRun {
    let done = vec![0; chains.len()];
    let observers = RoundObservers {
        progress,
        preview,
        after_round: &mut |_, _, _| {},
    };
    run_chains_from(scene, chains, film, budget, &done, stop, observers)
}

/// What the driver tells its caller while the chains run: `progress(done, total)` after each
/// round (total = 0 for a time budget), `preview(film, mutations_done)` when a preview is due
/// (never after the last round), and `after_round(film, chains, run so far)` after every round
/// but the last (checkpoints: the film and the chains then agree with the counts).
pub struct RoundObservers<'a, C> {
    /// Progress, in mutations.
    pub progress: &'a (dyn Fn(u64, u64) + Sync),
    /// Previews of the unscaled chains' film.
    pub preview: &'a mut dyn FnMut(&Film, u64),
    /// The state after a round, for checkpoints.
    pub after_round: &'a mut dyn FnMut(&Film, &[C], &ChainRun),
}

/// [`run_chains`] continuing chains that have made `done[i]` mutations already (a resumed
/// checkpoint): each chain runs on to its share of `budget.mutations`, which counts the
/// mutations done; the returned [`ChainRun`] counts them too (its time and bad splats are this
/// call's). The driver reports to `observers` ([`RoundObservers`]).
pub fn run_chains_from<C: MarkovChain>(
    scene: &Scene,
    chains: &mut [C],
    film: &Film,
    budget: &ChainBudget,
    done: &[u64],
    stop: &AtomicBool,
    observers: RoundObservers<C>,
) -> ChainRun {
    let RoundObservers {
        progress,
        preview,
        after_round,
    } = observers;
    let start = Instant::now();
    let m = chains.len();
    let mut run = ChainRun {
        per_chain: (0..m).map(|i| done.get(i).copied().unwrap_or(0)).collect(),
        ..Default::default()
    };
    run.mutations = run.per_chain.iter().sum();
    if m == 0 {
        return run;
    }
    // Each chain's share of the mutation budget.
    let share: Vec<u64> = (0..m as u64)
        .map(|i| budget.mutations / m as u64 + u64::from(i < budget.mutations % m as u64))
        .collect();
    let round_len = (ROUND_MUTATIONS / m as u64).max(CHECK_EVERY);
    let deadline = budget
        .time
        .map(|t| start + std::time::Duration::from_secs_f64(t.max(0.0)));
    let total = if budget.time.is_some() { 0 } else { budget.mutations };
    let mut buffers: Vec<Splats> = (0..m).map(|_| Splats::default()).collect();
    let mut last_preview = Instant::now();
    let timed_out = || deadline.is_some_and(|d| Instant::now() >= d);
    loop {
        let done_before = run.mutations;
        let counts: Vec<u64> = chains
            .par_iter_mut()
            .zip(buffers.par_iter_mut())
            .zip(run.per_chain.par_iter())
            .zip(share.par_iter())
            .map(|(((chain, buf), &done), &share)| {
                buf.clear();
                let n = round_len.min(share.saturating_sub(done));
                let mut k = 0;
                while k < n {
                    if k % CHECK_EVERY == 0 && (stop.load(Ordering::Relaxed) || timed_out()) {
                        break;
                    }
                    chain.step(scene, buf);
                    k += 1;
                }
                k
            })
            .collect();
        for (i, (buf, k)) in buffers.iter().zip(&counts).enumerate() {
            for &(p, v) in buf.values() {
                if budget.filtered {
                    film.add_splat_filtered(p, v);
                } else {
                    film.add_splat(p, v);
                }
            }
            run.bad_samples += buf.bad();
            run.per_chain[i] += k;
            run.mutations += k;
        }
        progress(run.mutations, total);
        if stop.load(Ordering::Relaxed) {
            run.interrupted = true;
            break;
        }
        let budget_left = run.per_chain.iter().zip(&share).any(|(d, s)| d < s);
        if timed_out() || !budget_left || run.mutations == done_before {
            break;
        }
        if let Some(every) = budget.preview_every {
            if last_preview.elapsed().as_secs_f64() >= every {
                preview(film, run.mutations);
                last_preview = Instant::now();
            }
        }
        after_round(film, chains, &run);
    }
    run.elapsed_seconds = start.elapsed().as_secs_f64();
    run
}

/// The start-up bootstrap (thesis §11.3, seed notes §3.3): n candidate paths drawn by an
/// ordinary sampler with density p, each weighted by w = f*/p (MIS-weighted over the
/// strategies that produced it). Their mean estimates b = ∫f* dμ without bias, and chains
/// seeded by resampling the candidates ∝ w start in the stationary distribution, so there is
/// no start-up bias and no burn-in. Only the weights are stored: a candidate is regenerated
/// from its index when it is chosen.
#[derive(Clone, Debug, Default)]
pub struct Bootstrap {
    /// The candidates' weights w_i (zero for invalid ones).
    pub weights: Vec<f64>,
    /// b = mean w.
    pub b: f64,
    /// Standard error of `b` (sample standard deviation of w / √n).
    pub b_std_error: f64,
    /// Candidates whose weight was NaN, infinite or negative (given weight 0).
    pub bad: u64,
}

impl Bootstrap {
    /// Evaluates `weight_of(i)` for `i in 0..n` in parallel (each must depend on `i` alone, so
    /// the result does not depend on the thread count).
    pub fn run(n: usize, weight_of: impl Fn(usize) -> f64 + Sync) -> Bootstrap {
        let raw: Vec<f64> = (0..n).into_par_iter().map(&weight_of).collect();
        let bad = AtomicU64::new(0);
        let weights: Vec<f64> = raw
            .into_iter()
            .map(|w| {
                if w.is_finite() && w >= 0.0 {
                    w
                } else {
                    bad.fetch_add(1, Ordering::Relaxed);
                    0.0
                }
            })
            .collect();
        Bootstrap::from_weights(weights, bad.into_inner())
    }

    /// [`Bootstrap::run`] as a fixed phase of a render ([`super::budget::run_chunks`]): the
    /// candidates in chunks of `chunk`, ending early when `limit`'s deadline passes or its stop
    /// flag is set, so that the bootstrap holds a prefix of the `n` candidates (the same
    /// weights, bit for bit, as [`Bootstrap::run`] of that many). `weight_of(i, splats)` also
    /// pushes candidate i's image contribution (raster position, value); `on_splats` gets each
    /// kept chunk's, in chunk order (deterministic), for the bootstrap's own estimate of the
    /// image.
    pub fn run_limited(
        n: usize,
        chunk: usize,
        limit: &super::budget::PhaseLimit,
        weight_of: impl Fn(usize, &mut Vec<(Vec2, Rgb)>) -> f64 + Sync,
        mut on_splats: impl FnMut(&[(Vec2, Rgb)]),
    ) -> (Bootstrap, super::budget::PhaseEnd) {
        let mut weights = Vec::with_capacity(n);
        let mut bad = 0;
        let end = super::budget::run_chunks(
            n,
            chunk,
            limit,
            |range| {
                let mut splats = Vec::new();
                let mut w = Vec::with_capacity(range.len());
                for i in range {
                    if limit.stopped() {
                        return None;
                    }
                    w.push(weight_of(i, &mut splats));
                }
                Some((w, splats))
            },
            |batch| {
                for (w, splats) in batch {
                    for x in w {
                        if x.is_finite() && x >= 0.0 {
                            weights.push(x);
                        } else {
                            bad += 1;
                            weights.push(0.0);
                        }
                    }
                    on_splats(&splats);
                }
            },
        );
        (Bootstrap::from_weights(weights, bad), end)
    }

    /// The bootstrap of already computed weights (which must be finite and non-negative).
    pub fn from_weights(weights: Vec<f64>, bad: u64) -> Bootstrap {
        let n = weights.len();
        if n == 0 {
            return Bootstrap::default();
        }
        let b = weights.iter().sum::<f64>() / n as f64;
        let var = if n > 1 {
            weights.iter().map(|w| (w - b) * (w - b)).sum::<f64>() / (n - 1) as f64
        } else {
            0.0
        };
        Bootstrap {
            weights,
            b,
            b_std_error: (var / n as f64).sqrt(),
            bad,
        }
    }

    /// True if no candidate had a positive weight (nothing reaches the camera).
    pub fn is_empty(&self) -> bool {
        !(self.b > 0.0)
    }

    /// The candidates for `m` chains, resampled ∝ weight by systematic resampling (one
    /// uniform offset ξ from `seed`, then the points (j + ξ)/m of the weights' CDF): each
    /// chain's seed is marginally distributed ∝ w, as independent draws would be, with less
    /// spread in how often each candidate is chosen. Empty if every weight is zero.
    pub fn select(&self, m: usize, seed: u64) -> Vec<usize> {
        if self.is_empty() || m == 0 {
            return Vec::new();
        }
        let total: f64 = self.weights.iter().sum();
        let xi = Rng::new(seed, 0xB007_5742).uniform_f64();
        let mut out = Vec::with_capacity(m);
        let mut cdf = 0.0;
        let mut last_positive = 0;
        let mut weights = self.weights.iter().enumerate().filter(|(_, &w)| w > 0.0);
        let mut current = weights.next();
        for j in 0..m {
            let u = (j as f64 + xi) / m as f64 * total;
            // Advance to the candidate whose CDF interval holds u; round-off at the top end
            // keeps the last candidate with positive weight.
            while let Some((i, &w)) = current {
                last_positive = i;
                if cdf + w > u {
                    break;
                }
                cdf += w;
                current = weights.next();
            }
            out.push(current.map_or(last_positive, |(i, _)| i));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::film::Filter;

    #[test]
    fn systematic_resampling_follows_the_weights_and_skips_zeros() {
        let weights = vec![0.0, 1.0, 0.0, 3.0, 0.0, 0.0, 4.0, 0.0];
        let b = Bootstrap::from_weights(weights.clone(), 0);
        assert!((b.b - 1.0).abs() < 1e-12);
        for seed in 0..20 {
            let picks = b.select(800, seed);
            assert_eq!(picks.len(), 800);
            let mut counts = vec![0usize; weights.len()];
            for &i in &picks {
                counts[i] += 1;
            }
            // Systematic resampling gives each candidate ⌊m w/W⌋ or ⌈m w/W⌉ chains exactly.
            for (i, &w) in weights.iter().enumerate() {
                let expected = 800.0 * w / 8.0;
                assert!(
                    (counts[i] as f64 - expected).abs() <= 1.0,
                    "{i}: {} vs {expected}",
                    counts[i]
                );
            }
        }
        assert!(Bootstrap::from_weights(vec![0.0; 5], 0).select(3, 0).is_empty());
        let bad = Bootstrap::run(4, |i| if i == 2 { f64::NAN } else { i as f64 });
        assert_eq!(bad.bad, 1);
        assert_eq!(bad.weights, vec![0.0, 1.0, 0.0, 3.0]);
    }

    /// A chain that splats a pseudo-random value per step: enough to check budgets and
    /// thread-count independence.
    struct Toy(Rng);
    impl MarkovChain for Toy {
        fn step(&mut self, _: &Scene, splats: &mut Splats) {
            let p = Vec2::new(self.0.uniform_f32() * 8.0, self.0.uniform_f32() * 8.0);
            splats.add(p, Rgb::new(self.0.uniform_f32(), 0.1, 0.2));
            if self.0.below(100) == 0 {
                splats.add(p, Rgb::new(f32::NAN, 0.0, 0.0));
            }
        }
    }

    fn run_toy(threads: usize, mutations: u64) -> (Vec<Rgb>, ChainRun) {
        let scene = crate::scene::load_scene_str(
            "Camera \"perspective\" Film \"image\" \"integer xresolution\" 8 \"integer yresolution\" 8 WorldBegin WorldEnd",
            std::path::Path::new("toy.pbrt"),
            &Default::default(),
        )
        .unwrap();
        let film = Film::new((8, 8), [0.0, 1.0, 0.0, 1.0], Filter::default(), 1.0);
        let mut chains: Vec<Toy> = (0..7).map(|i| Toy(Rng::new(3, i))).collect();
        let budget = ChainBudget {
            mutations,
            ..Default::default()
        };
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let run = pool.install(|| {
            run_chains(
                &scene,
                &mut chains,
                &film,
                &budget,
                &AtomicBool::new(false),
                &|_, _| {},
                &mut |_, _| {},
            )
        });
        (film.image(1.0).pixels, run)
    }

    #[test]
    fn the_budget_is_split_over_chains_and_the_image_ignores_the_thread_count() {
        let (a, run) = run_toy(1, 500_003);
        assert_eq!(run.mutations, 500_003);
        assert_eq!(run.per_chain.iter().sum::<u64>(), 500_003);
        assert!(run.per_chain.iter().all(|&n| n == 71_429 || n == 71_428));
        assert!(run.bad_samples > 0, "NaN splats are counted");
        let (b, _) = run_toy(3, 500_003);
        assert!(a.iter().zip(&b).all(|(x, y)| x.to_array() == y.to_array()));
    }
}
