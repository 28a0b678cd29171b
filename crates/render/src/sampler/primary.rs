//! The primary-sample vector of primary-sample-space MLT (Kelemen et al. 2002; pbrt-v3's
//! `MLTSampler`, Tungsten's `MetropolisSampler`): the state of a Markov chain is the (unbounded)
//! vector of uniform numbers `u ∈ [0, 1)^∞` that drive one BDPT sample, and the BDPT code draws
//! its numbers from it through [`crate::sampler::Sampler::Primary`] exactly as from any other
//! sampler.
//!
//! # Streams
//!
//! The vector is split into `streams` interleaved streams (coordinate `i·streams + k` is the
//! `i`-th value of stream `k`): [`CAMERA_STREAM`] (film position, time, lens and the camera
//! subpath), [`LIGHT_STREAM`] (the light subpath) and [`CONNECTION_STREAM`] (the connections'
//! own light and lens samples, and for MMLT the choice of strategy). A change in the length of
//! one subpath then does not shift the coordinates the other subpath reads (Hachisuka et al.
//! 2014, §4; pbrt-v3 §16.4.4). [`PrimarySampleVector::start_stream`] restarts a stream's
//! counter.
//!
//! # Mutations, evaluated lazily
//!
//! [`PrimarySampleVector::start_iteration`] begins a proposal: a *large step* (every coordinate
//! replaced by a fresh uniform number, an independent sample) or a *small step* (every
//! coordinate perturbed). A coordinate is only touched when the evaluation first reads it in an
//! iteration: it then receives the mutations of all iterations since it was last read (a small
//! step on a coordinate last read `n` iterations ago is one perturbation of `n` steps' size,
//! and a coordinate that missed a large step is drawn afresh), so a long path's unused tail
//! costs nothing. [`PrimarySampleVector::accept`] keeps the proposal;
//! [`PrimarySampleVector::reject`] restores every coordinate read in the iteration to its
//! value and bookkeeping before it, bit for bit.
//!
//! # The small-step kernel
//!
//! Each coordinate is moved by a normal offset, `u' = u + σ·N(0, 1)` wrapped around into
//! `[0, 1)` (so the kernel lives on the circle and is symmetric: `T(u→u') = T(u'→u)`, and the
//! acceptance is `min(1, f*(u')/f*(u))`). The default `σ = 0.01` (`--sigma`) is pbrt-v3's
//! choice. `n` small steps compose to one offset of `σ√n` (the sum of normals, wrapped; the
//! wrap commutes with the sum). The normal deviate comes from the Box–Muller transform of two
//! uniform numbers of the vector's own generator. Coordinates never read before, or read before
//! the last accepted large step, are drawn uniformly (a perturbation of a uniform number is
//! uniform).

use glam::{IVec2, Vec2};
use mcmc::Rng;

/// The stream of the camera sample and the camera subpath.
pub const CAMERA_STREAM: u32 = 0;
/// The stream of the light subpath.
pub const LIGHT_STREAM: u32 = 1;
/// The stream of the connections (and MMLT's strategy choice).
pub const CONNECTION_STREAM: u32 = 2;
/// Streams used by PSSMLT and MMLT.
pub const STREAMS: u32 = 3;
/// The default small-step size σ (pbrt-v3's).
pub const DEFAULT_SIGMA: f64 = 0.01;

/// `modified` of a coordinate that has never been read.
const NEVER: u64 = u64::MAX;

/// One coordinate of the vector with its lazy-mutation bookkeeping.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PrimarySample {
    /// The value in `[0, 1)`.
    pub value: f64,
    /// The iteration in which the value was last set (`u64::MAX`: never read).
    pub modified: u64,
    backup_value: f64,
    backup_modified: u64,
}

impl Default for PrimarySample {
    fn default() -> Self {
        PrimarySample {
            value: 0.0,
            modified: NEVER,
            backup_value: 0.0,
            backup_modified: NEVER,
        }
    }
}

/// The state of a primary-sample-space Markov chain and the sampler over it (module docs).
#[derive(Clone, Debug)]
pub struct PrimarySampleVector {
    rng: Rng,
    sigma: f64,
    streams: u32,
    stream: u32,
    next: u64,
    iteration: u64,
    last_large_step: u64,
    large_step: bool,
    x: Vec<PrimarySample>,
    pixel: IVec2,
    sample_index: u64,
}

impl PrimarySampleVector {
    /// A vector with `streams` streams, small-step size `sigma`, and its own generator
    /// (`rng`): before the first [`Self::start_iteration`] every coordinate read is a fresh
    /// uniform number, so the first evaluation is an ordinary independent sample (the
    /// bootstrap's), reproduced exactly by a vector built with an equal generator.
    pub fn new(rng: Rng, sigma: f64, streams: u32) -> PrimarySampleVector {
        PrimarySampleVector {
            rng,
            sigma,
            streams: streams.max(1),
            stream: 0,
            next: 0,
            iteration: 0,
            last_large_step: 0,
            large_step: true,
            x: Vec::new(),
            pixel: IVec2::ZERO,
            sample_index: 0,
        }
    }

    /// Replaces the generator that draws the mutations (a chain started from a bootstrap
    /// candidate gets its own, so two chains started from the same candidate differ).
    pub fn set_rng(&mut self, rng: Rng) {
        self.rng = rng;
    }

    /// The generator (the chains draw their accept/reject and step-kind decisions from it).
    pub fn rng(&mut self) -> &mut Rng {
        &mut self.rng
    }

    /// The small-step size σ.
    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    /// True if the current iteration is a large step.
    pub fn is_large_step(&self) -> bool {
        self.large_step
    }

    /// The current iteration (0 before the first mutation).
    pub fn iteration(&self) -> u64 {
        self.iteration
    }

    /// The coordinates (values and bookkeeping); coordinates never read have `modified ==
    /// u64::MAX`.
    pub fn coordinates(&self) -> &[PrimarySample] {
        &self.x
    }

    /// Begins a proposal: a large step if `large_step`, else a small step. Restarts stream 0.
    pub fn start_iteration(&mut self, large_step: bool) {
        self.iteration += 1;
        self.large_step = large_step;
        self.start_stream(0);
    }

    /// Keeps the proposal.
    pub fn accept(&mut self) {
        if self.large_step {
            self.last_large_step = self.iteration;
        }
    }

    /// Discards the proposal: every coordinate read in this iteration gets back its value and
    /// bookkeeping from before it, and the iteration counter goes back.
    pub fn reject(&mut self) {
        for c in self.x.iter_mut() {
            if c.modified == self.iteration {
                c.value = c.backup_value;
                c.modified = c.backup_modified;
            }
        }
        self.iteration -= 1;
    }

    /// Restarts stream `k`: the next value read is its first.
    #[inline]
    pub fn start_stream(&mut self, k: u32) {
        self.stream = k.min(self.streams - 1);
        self.next = 0;
    }

    /// Brings coordinate `i` up to date for the current iteration (module docs) and returns it.
    fn ensure_ready(&mut self, i: usize) -> f64 {
        if i >= self.x.len() {
            self.x.resize(i + 1, PrimarySample::default());
        }
        let c = &mut self.x[i];
        if c.modified == self.iteration {
            return c.value;
        }
        c.backup_value = c.value;
        c.backup_modified = c.modified;
        if c.modified == NEVER || self.large_step || c.modified < self.last_large_step {
            c.value = self.rng.uniform_f64();
        } else {
            let steps = (self.iteration - c.modified) as f64;
            let v = c.value + self.sigma * steps.sqrt() * standard_normal(&mut self.rng);
            c.value = v - v.floor();
            if c.value >= 1.0 {
                c.value = 0.0;
            }
        }
        c.modified = self.iteration;
        c.value
    }

    /// The next value of the current stream, in `[0, 1)`.
    #[inline]
    pub fn next_value(&mut self) -> f32 {
        let i = self.next * self.streams as u64 + self.stream as u64;
        self.next += 1;
        let v = self.ensure_ready(i as usize) as f32;
        // f64 → f32 can round up to 1.
        v.min(ONE_MINUS_EPSILON)
    }

    /// Sampler interface: one value.
    #[inline]
    pub fn get_1d(&mut self) -> f32 {
        self.next_value()
    }

    /// Sampler interface: two values.
    #[inline]
    pub fn get_2d(&mut self) -> Vec2 {
        let x = self.next_value();
        Vec2::new(x, self.next_value())
    }

    /// Sampler interface: not a pixel sampler. The film position of a primary sample is the
    /// first 2D value of the camera stream, drawn by the integrator; this is the pixel centre.
    #[inline]
    pub fn pixel_2d(&self) -> Vec2 {
        Vec2::splat(0.5)
    }

    /// Sampler interface: one "sample per pixel" (the chains decide where samples go).
    pub fn samples_per_pixel(&self) -> u64 {
        1
    }

    /// Sampler interface: records the pixel and index (they do not affect the values).
    pub fn start_pixel_sample(&mut self, pixel: IVec2, sample_index: u64) {
        self.pixel = pixel;
        self.sample_index = sample_index;
    }

    /// The pixel given to the last `start_pixel_sample`.
    pub fn pixel(&self) -> IVec2 {
        self.pixel
    }

    /// The index given to the last `start_pixel_sample`.
    pub fn sample_index(&self) -> u64 {
        self.sample_index
    }
}

/// The state of a [`PrimarySampleVector`] between iterations, as plain data (a checkpoint
/// stores it; the backups of a rejected proposal are not part of it: no coordinate holds one
/// between iterations).
#[derive(Clone, Debug, PartialEq)]
pub struct VectorState {
    /// The generator ([`Rng::to_raw`]).
    pub rng: [u64; 2],
    /// Small-step size σ.
    pub sigma: f64,
    /// Number of streams.
    pub streams: u32,
    /// The current iteration.
    pub iteration: u64,
    /// The iteration of the last accepted large step.
    pub last_large_step: u64,
    /// Whether the last iteration was a large step.
    pub large_step: bool,
    /// Each coordinate's value and the iteration it was set in (`u64::MAX`: never read).
    pub values: Vec<(f64, u64)>,
}

impl PrimarySampleVector {
    /// The vector's state between iterations (after [`Self::accept`] or [`Self::reject`]).
    pub fn state(&self) -> VectorState {
        VectorState {
            rng: self.rng.to_raw(),
            sigma: self.sigma,
            streams: self.streams,
            iteration: self.iteration,
            last_large_step: self.last_large_step,
            large_step: self.large_step,
            values: self.x.iter().map(|c| (c.value, c.modified)).collect(),
        }
    }

    /// The vector of a saved [`VectorState`]: it continues exactly as the saved one would. An
    /// inconsistent state (values outside [0, 1), iterations in the future, a bad generator) is
    /// an error.
    pub fn from_state(s: VectorState) -> Result<PrimarySampleVector, String> {
        let rng = Rng::from_raw(s.rng).ok_or("invalid generator state")?;
        if !(s.sigma > 0.0 && s.sigma.is_finite()) || s.streams == 0 || s.last_large_step > s.iteration {
            return Err(format!(
                "inconsistent primary-sample vector (σ {}, {} streams, last large step {} of {})",
                s.sigma, s.streams, s.last_large_step, s.iteration
            ));
        }
        let bad = s
            .values
            .iter()
            .any(|&(v, m)| !(0.0..1.0).contains(&v) || (m != NEVER && m > s.iteration));
        if bad {
            return Err("a primary sample out of [0, 1) or set in a future iteration".into());
        }
        let x = s
            .values
            .iter()
            .map(|&(value, modified)| PrimarySample {
                value,
                modified,
                backup_value: value,
                backup_modified: modified,
            })
            .collect();
        Ok(PrimarySampleVector {
            rng,
            sigma: s.sigma,
            streams: s.streams,
            stream: 0,
            next: 0,
            iteration: s.iteration,
            last_large_step: s.last_large_step,
            large_step: s.large_step,
            x,
            pixel: IVec2::ZERO,
            sample_index: 0,
        })
    }
}

/// The largest f32 below 1.
const ONE_MINUS_EPSILON: f32 = 1.0 - f32::EPSILON / 2.0;

/// A standard normal deviate by the Box–Muller transform.
fn standard_normal(rng: &mut Rng) -> f64 {
    let u1 = 1.0 - rng.uniform_f64(); // (0, 1]
    let u2 = rng.uniform_f64();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_evaluation_is_reproducible_and_streams_interleave() {
        let mut a = PrimarySampleVector::new(Rng::new(1, 2), 0.01, 3);
        let mut b = PrimarySampleVector::new(Rng::new(1, 2), 0.01, 3);
        a.start_stream(1);
        let va: Vec<f32> = (0..5).map(|_| a.get_1d()).collect();
        b.start_stream(1);
        let vb: Vec<f32> = (0..5).map(|_| b.get_1d()).collect();
        assert_eq!(va, vb);
        // Stream 1 occupies coordinates 1, 4, 7, …
        assert_eq!(a.coordinates().len(), 14);
        assert_eq!(a.coordinates()[0].modified, NEVER);
        assert_eq!(a.coordinates()[4].value as f32, va[1]);
    }

    #[test]
    fn small_steps_move_by_about_sigma() {
        let mut v = PrimarySampleVector::new(Rng::new(4, 0), 0.01, 1);
        let x0 = v.get_1d() as f64;
        let n = 4000;
        let mut sum2 = 0.0;
        for _ in 0..n {
            v.start_iteration(false);
            let x1 = v.get_1d() as f64;
            let mut d = x1 - x0;
            d -= d.round(); // distance on the circle
            sum2 += d * d;
            v.reject();
        }
        let rms = (sum2 / n as f64).sqrt();
        // The RMS of a normal offset is σ; with n = 4000 its relative standard error is
        // 1/√(2n) ≈ 1.1 %: allow 5 %.
        assert!((rms / 0.01 - 1.0).abs() < 0.05, "rms {rms}");
    }
}
