//! Primary-sample-space Metropolis light transport (`--integrator pssmlt`; Kelemen, Szirmay-Kalos,
//! Antal and Csonka 2002), and the primary-sample chain machinery MMLT ([`super::mmlt`]) shares.
//!
//! The state of a chain is a [`PrimarySampleVector`]: the uniform numbers that drive one BDPT
//! sample. Its image contribution is the full MIS-weighted BDPT estimate of that sample (every
//! (s, t) strategy, by [`BdptIntegrator`]'s own per-sample function; the camera sample is the
//! vector's first numbers, so the raster position is part of the state and the light-tracing
//! (t = 1) splats land at their own raster positions), and the scalar target is its luminance
//! `f*(u) = Y(Σ splats)`. Mutations: large steps (a fresh vector, probability `--large-step`,
//! default 0.3) and small steps (the wrapped normal kernel of σ = `--sigma`, default 0.01,
//! described in [`crate::sampler::primary`]), both symmetric, so `a = min(1, f*(u')/f*(u))`
//! (mcmc's [`acceptance_probability`]).
//!
//! Estimator (thesis §11.3, seed notes §3.1/§3.3): expected values — every step records the
//! proposal's splats × a/f*(u') and the current state's × (1 − a)/f*(u); the image is
//! `b · pixels / mutations` times the sum (each step records total luminance weight 1, so the
//! pixels hold the chains' time share × b). `b = ∫ f* du` comes from the bootstrap of
//! `--bootstrap` independent vectors, refined at the end with the large steps' f* values (large
//! steps are independent uniform vectors too, so their mean f* is another unbiased estimate of
//! b). The `--chains` chains start from bootstrap candidates resampled ∝ f* (no start-up bias,
//! no burn-in) and run in parallel through [`crate::chain::driver::run_chains`].

use super::bdpt::BdptIntegrator;
use super::{Observers, SampleIntegrator, TileContext};
use crate::chain::budget::{PhaseEnd, PhaseLimit, CHUNK, START_UP_SHARE};
use crate::chain::checkpoint::{ChainJob, StateError, StateReader, StateWriter};
use crate::chain::driver::{Bootstrap, ChainBudget, ChainRun, MarkovChain, Splats};
use crate::chain::render::{idle_image, image_scale, ChainFamily, ChainRender, ChainsEnd, ChainsSpec};
use crate::film::image::Image;
use crate::film::partial::{ChainsInfo, LargeStepSums};
use crate::film::Film;
use crate::geometry::{Ray, Vec2};
use crate::sampler::primary::{PrimarySampleVector, VectorState, CAMERA_STREAM, STREAMS};
use crate::sampler::Sampler;
use crate::scene::{RayCounter, Scene};
use crate::spectrum::Rgb;
use mcmc::metropolis::acceptance_probability;
use mcmc::{Acceptance, Rng, Tentative};
use std::marker::PhantomData;
use std::sync::atomic::Ordering;
use std::time::Instant;

/// The image contribution of one primary sample: splats (raster position, value) and the
/// scalar target `f*` = luminance of their sum.
#[derive(Clone, Debug, Default)]
pub struct Contribution {
    /// Splats.
    pub splats: Vec<(Vec2, Rgb)>,
    /// `f*`, the luminance of the total.
    pub f: f64,
}

impl Contribution {
    /// Empties it.
    pub fn clear(&mut self) {
        self.splats.clear();
        self.f = 0.0;
    }
    /// Adds a splat (black ones are skipped).
    pub fn add(&mut self, p: Vec2, v: Rgb) {
        if !v.is_black() {
            self.splats.push((p, v));
        }
    }
    /// Sets `f*` from the splats (non-finite totals count as 0).
    pub fn finish(&mut self) {
        let mut sum = Rgb::BLACK;
        for (_, v) in &self.splats {
            sum += *v;
        }
        let f = sum.luminance() as f64;
        self.f = if f.is_finite() && f > 0.0 { f } else { 0.0 };
    }
    /// Records every splat × `weight / f*` (nothing if `f* = 0` or `weight = 0`).
    fn record(&self, weight: f64, out: &mut Splats) {
        if self.f > 0.0 && weight > 0.0 {
            let w = (weight / self.f) as f32;
            for &(p, v) in &self.splats {
                out.add(p, v * w);
            }
        }
    }
}

/// What a primary sample means: evaluates the sample the vector (in `sampler`) describes.
pub trait PrimaryEvaluator: Send + Sync {
    /// Evaluates the current vector into `out` (cleared first), drawing every number from
    /// `sampler`.
    fn evaluate(
        &self,
        scene: &Scene,
        film: &FilmArea,
        sampler: &mut Sampler,
        ctx: &mut TileContext,
        out: &mut Contribution,
    );
}

/// The raster rectangle primary samples cover: the film's pixel bounds (as the sample
/// integrators sample them).
#[derive(Clone, Copy, Debug)]
pub struct FilmArea {
    /// Lower corner.
    pub min: Vec2,
    /// Size in pixels.
    pub size: Vec2,
    /// Which light-tracing splats count, and their factor with a crop window.
    pub light: super::bdpt::LightSplats,
}

impl FilmArea {
    /// The pixel bounds of `film`.
    pub fn of(film: &Film) -> FilmArea {
        let b = film.pixel_bounds();
        FilmArea {
            min: b.min.as_vec2(),
            size: (b.max - b.min).as_vec2(),
            light: super::bdpt::LightSplats::of(film),
        }
    }
    /// Number of pixels.
    pub fn pixels(&self) -> f64 {
        self.size.x as f64 * self.size.y as f64
    }
    /// The camera sample of a primary sample: film position (2 values), time (1), lens (2) from
    /// the camera stream, in pbrt-v3's order; returns the raster position and the camera ray.
    pub fn camera_ray(&self, scene: &Scene, sampler: &mut Sampler) -> (Vec2, Ray) {
        sampler.start_stream(CAMERA_STREAM);
        let p_film = self.min + sampler.get_2d() * self.size;
        let _time = sampler.get_1d();
        let u_lens = sampler.get_2d();
        (p_film, scene.camera.generate_ray(p_film, u_lens))
    }
}

/// PSSMLT's meaning of a primary sample: BDPT's estimate, all strategies.
impl PrimaryEvaluator for BdptIntegrator {
    fn evaluate(
        &self,
        scene: &Scene,
        film: &FilmArea,
        sampler: &mut Sampler,
        ctx: &mut TileContext,
        out: &mut Contribution,
    ) {
        out.clear();
        let (p_film, ray) = film.camera_ray(scene, sampler);
        ctx.splats.clear();
        ctx.filtered_splats.clear();
        let l = self.li(scene, ray, p_film, sampler, ctx);
        out.add(p_film, l);
        // (BDPT's light-tracing splats are already weighed by `self.light`; a chain's splats
        // are all filtered.)
        for &(p, v) in ctx.splats.iter().chain(&ctx.filtered_splats) {
            out.add(p, v);
        }
        ctx.splats.clear();
        ctx.filtered_splats.clear();
        out.finish();
    }
}

/// Proposed/accepted counts of one kind of step (the project's one step counter; the
/// primary-sample chains leave its `acceptance_sum` at 0).
pub use mcmc::StepCounts;

/// A step counter as the `--stats` JSON shows it: proposals, acceptances, acceptance rate.
pub fn steps_json(c: &StepCounts) -> serde_json::Value {
    serde_json::json!({ "proposed": c.proposed, "accepted": c.accepted, "acceptance": c.acceptance_rate() })
}

/// A chain's statistics.
#[derive(Clone, Copy, Debug, Default)]
pub struct ChainStats {
    /// Large steps.
    pub large: StepCounts,
    /// Small steps.
    pub small: StepCounts,
    /// Σ f* of the large-step proposals (independent vectors: an estimate of b).
    pub large_f_sum: f64,
}

impl ChainStats {
    fn add(&mut self, o: &ChainStats) {
        self.large += &o.large;
        self.small += &o.small;
        self.large_f_sum += o.large_f_sum;
    }
}

/// A Markov chain over primary samples: the vector, the current sample's contribution, and
/// the meaning `E` of a sample.
pub struct PrimarySampleChain<E> {
    /// What a sample means (PSSMLT: BDPT; MMLT: one depth's strategy).
    pub evaluator: E,
    area: FilmArea,
    sampler: Sampler,
    ctx: TileContext,
    current: Contribution,
    proposed: Contribution,
    large_step_probability: f64,
    /// Counts.
    pub stats: ChainStats,
}

impl<E: PrimaryEvaluator> PrimarySampleChain<E> {
    /// A chain whose state is the vector `vector` as first evaluated (iteration 0: the
    /// bootstrap candidate it reproduces).
    pub fn new(scene: &Scene, evaluator: E, area: FilmArea, vector: PrimarySampleVector, large_step: f64) -> Self {
        let mut c = PrimarySampleChain {
            evaluator,
            area,
            sampler: Sampler::Primary(vector),
            ctx: TileContext::default(),
            current: Contribution::default(),
            proposed: Contribution::default(),
            large_step_probability: large_step,
            stats: ChainStats::default(),
        };
        c.evaluator
            .evaluate(scene, &c.area, &mut c.sampler, &mut c.ctx, &mut c.current);
        c
    }

    /// The primary-sample vector (the chain's state).
    pub fn vector(&self) -> &PrimarySampleVector {
        match &self.sampler {
            Sampler::Primary(v) => v,
            _ => unreachable!("a primary-sample chain holds a primary-sample vector"),
        }
    }

    fn vector_mut(&mut self) -> &mut PrimarySampleVector {
        match &mut self.sampler {
            Sampler::Primary(v) => v,
            _ => unreachable!("a primary-sample chain holds a primary-sample vector"),
        }
    }

    /// `f*` of the current state.
    pub fn current_f(&self) -> f64 {
        self.current.f
    }

    /// The current state's contribution.
    pub fn current(&self) -> &Contribution {
        &self.current
    }

    /// Replaces the mutation generator (see [`PrimarySampleVector::set_rng`]).
    pub fn set_rng(&mut self, rng: Rng) {
        self.vector_mut().set_rng(rng);
    }

    /// Proposes a large (`large`) or small step and evaluates it, without deciding.
    /// Returns the acceptance probability.
    pub fn propose(&mut self, scene: &Scene, large: bool) -> f64 {
        self.vector_mut().start_iteration(large);
        self.evaluator
            .evaluate(scene, &self.area, &mut self.sampler, &mut self.ctx, &mut self.proposed);
        if large {
            self.stats.large_f_sum += self.proposed.f;
        }
        acceptance_probability(
            self.current.f,
            self.proposed.f,
            Tentative::Symmetric,
            Acceptance::MetropolisHastings,
            "primary-sample step",
        )
        .unwrap_or(0.0)
    }

    /// Ends the step: keeps the proposal (`accept`) or restores the previous state.
    pub fn decide(&mut self, accept: bool) {
        let large = self.vector().is_large_step();
        let counts = if large {
            &mut self.stats.large
        } else {
            &mut self.stats.small
        };
        counts.proposed += 1;
        if accept {
            counts.accepted += 1;
            self.vector_mut().accept();
            std::mem::swap(&mut self.current, &mut self.proposed);
        } else {
            self.vector_mut().reject();
        }
    }

    /// Flushes the ray counts of the chain's evaluations.
    pub fn flush_rays(&mut self, to: &RayCounter) {
        self.ctx.rays.flush(to);
    }

    /// Samples dropped by the BDPT evaluation (NaN, infinite or negative strategies).
    pub fn bad_samples(&self) -> u64 {
        self.ctx.bad_samples
    }
}

impl<E: PrimaryEvaluator> MarkovChain for PrimarySampleChain<E> {
    fn step(&mut self, scene: &Scene, splats: &mut Splats) {
        let large = self.vector_mut().rng().uniform_f64() < self.large_step_probability;
        let a = self.propose(scene, large);
        // Expected values (thesis §11.3.2): the proposal with weight a, the current with 1 − a.
        self.proposed.record(a, splats);
        self.current.record(1.0 - a, splats);
        let u = self.vector_mut().rng().uniform_f64();
        self.decide(u < a);
    }
}

/// Settings of a primary-sample-space Metropolis render.
#[derive(Clone, Debug)]
pub struct PrimarySettings {
    /// Mutations per pixel (total mutations = this × pixels), an upper bound with `time`.
    pub mpp: u64,
    /// Wall-clock budget in seconds, bootstrap included.
    pub time: Option<f64>,
    /// Bootstrap candidates (per depth for MMLT).
    pub bootstrap: usize,
    /// Number of chains.
    pub chains: usize,
    /// Probability of a large step.
    pub large_step: f64,
    /// Small-step size σ.
    pub sigma: f64,
    /// Seed of every stream.
    pub seed: u64,
    /// Call the preview callback about every this many seconds.
    pub preview_every: Option<f64>,
}

impl PrimarySettings {
    /// Errors for settings out of range.
    pub fn validate(&self) -> crate::error::Result<()> {
        let bad = |m: &str| Err(crate::error::Error::msg(m.to_string()));
        if !(0.0..=1.0).contains(&self.large_step) {
            return bad("--large-step must be in [0, 1]");
        }
        if !(self.sigma > 0.0 && self.sigma.is_finite()) {
            return bad("--sigma must be a positive number");
        }
        if self.bootstrap == 0 {
            return bad("--bootstrap must be at least 1");
        }
        if self.chains == 0 {
            return bad("--chains must be at least 1");
        }
        Ok(())
    }
}

/// What a primary-sample-space render did.
#[derive(Clone, Debug, Default)]
pub struct PrimaryRun {
    /// The chain driver's account.
    pub run: ChainRun,
    /// The bootstrap.
    pub bootstrap: Bootstrap,
    /// The normalisation b used for the image.
    pub b: f64,
    /// b as the bootstrap alone estimates it.
    pub b_bootstrap: f64,
    /// Seconds spent in the bootstrap.
    pub bootstrap_seconds: f64,
    /// Per chain: its evaluator's group (MMLT: the depth; PSSMLT: 0) and its statistics.
    pub chains: Vec<(usize, ChainStats)>,
    /// Rays traced (bootstrap and chains).
    pub rays: (u64, u64),
    /// Dropped samples in the evaluations.
    pub bad_samples: u64,
    /// Wall time, seconds.
    pub elapsed_seconds: f64,
    /// The chains section of a partial film of this run (its shard's chains).
    pub info: ChainsInfo,
    /// The chains' final state, when the job asked to keep it (for a checkpoint).
    pub chain_state: Option<Vec<u8>>,
    /// How the bootstrap ended: candidates used of those asked, cut by the budget or an
    /// interrupt.
    pub bootstrap_end: PhaseEnd,
    /// The bootstrap's own estimate of the image, when the chains made no mutation (they
    /// could not start: too short a budget, or an interrupt) but the bootstrap found light.
    pub bootstrap_image: Option<Image>,
}

impl PrimaryRun {
    /// The image of `film` after this run: splats × b · pixels / mutations, or the bootstrap's
    /// estimate when the chains made no mutation ([`PrimaryRun::bootstrap_image`]).
    pub fn image(&self, film: &Film) -> Image {
        match &self.bootstrap_image {
            Some(img) => img.clone(),
            None => film.image(image_scale(self.b, FilmArea::of(film).pixels(), self.run.mutations)),
        }
    }
    /// Statistics summed over the chains whose group satisfies `keep`.
    pub fn stats_where(&self, keep: impl Fn(usize) -> bool) -> ChainStats {
        let mut s = ChainStats::default();
        for (g, c) in &self.chains {
            if keep(*g) {
                s.add(c);
            }
        }
        s
    }
}

/// Salt of the chains' own mutation generators (the bootstrap candidates use `Rng::new(seed,
/// index)`).
const CHAIN_SALT: u64 = 0xC4A1_5EED_0FC4_A15E;

impl<E: PrimaryEvaluator> PrimarySampleChain<E> {
    /// Writes the chain's state between steps (vector, current contribution, statistics) for
    /// a checkpoint.
    pub fn write_state(&self, w: &mut StateWriter) {
        let v = self.vector().state();
        v.rng.into_iter().for_each(|x| w.u64(x));
        w.f64(v.sigma);
        w.u32(v.streams);
        w.u64(v.iteration);
        w.u64(v.last_large_step);
        w.bool(v.large_step);
        w.u64(v.values.len() as u64);
        for (value, modified) in v.values {
            w.f64(value);
            w.u64(modified);
        }
        w.f64(self.current.f);
        w.u64(self.current.splats.len() as u64);
        for (p, c) in &self.current.splats {
            w.vec2(*p);
            w.rgb(*c);
        }
        let st = &self.stats;
        for x in [
            st.large.proposed,
            st.large.accepted,
            st.small.proposed,
            st.small.accepted,
        ] {
            w.u64(x);
        }
        w.f64(st.large_f_sum);
        w.u64(self.ctx.bad_samples);
    }

    /// The chain of a state written by [`Self::write_state`], with the meaning `evaluator`
    /// (which the checkpoint does not store: it follows from the chain's seed).
    pub fn read_state(r: &mut StateReader, evaluator: E, area: FilmArea, large_step: f64) -> Result<Self, StateError> {
        let rng = [r.u64()?, r.u64()?];
        let (sigma, streams, iteration, last_large_step, large) = (r.f64()?, r.u32()?, r.u64()?, r.u64()?, r.bool()?);
        let n = r.count(16)?;
        let values = (0..n)
            .map(|_| Ok((r.f64()?, r.u64()?)))
            .collect::<Result<Vec<_>, StateError>>()?;
        let vector = PrimarySampleVector::from_state(VectorState {
            rng,
            sigma,
            streams,
            iteration,
            last_large_step,
            large_step: large,
            values,
        })
        .map_err(|e| StateError(format!("chain state: {e}")))?;
        let f = r.f64()?;
        let n = r.count(20)?;
        let mut current = Contribution::default();
        for _ in 0..n {
            current.splats.push((r.vec2()?, r.rgb()?));
        }
        current.finish();
        if current.f.to_bits() != f.to_bits() || !(f > 0.0) {
            return Err(StateError(format!(
                "chain state: the current sample's f* = {f} does not match its splats ({})",
                current.f
            )));
        }
        let mut stats = ChainStats::default();
        for x in [
            &mut stats.large.proposed,
            &mut stats.large.accepted,
            &mut stats.small.proposed,
            &mut stats.small.accepted,
        ] {
            *x = r.u64()?;
        }
        stats.large_f_sum = r.f64()?;
        let ctx = TileContext {
            bad_samples: r.u64()?,
            ..Default::default()
        };
        Ok(PrimarySampleChain {
            evaluator,
            area,
            sampler: Sampler::Primary(vector),
            ctx,
            current,
            proposed: Contribution::default(),
            large_step_probability: large_step,
            stats,
        })
    }
}

/// How the chains of a primary-sample render are normalised and named in checkpoints, and how
/// many candidates its bootstrap draws.
#[derive(Clone, Copy, Debug)]
pub struct PrimaryKind {
    /// The integrator's name (checked when a checkpoint is resumed).
    pub integrator: &'static str,
    /// Bootstrap candidates (MMLT: the settings' per depth, times the depths).
    pub candidates: usize,
    /// Scales the bootstrap mean into b (MMLT: the number of depths).
    pub b_factor: f64,
    /// Refine b with the large steps' f* (PSSMLT: they are independent uniform samples too).
    pub refine_b: bool,
}

/// The chains of a primary-sample render ([`ChainFamily`]): chain `j` starts at bootstrap
/// candidate `seeds[j]`, with that candidate's meaning (`evaluator_of`) and its own mutation
/// generator.
struct PrimaryFamily<'a, E, G> {
    scene: &'a Scene,
    settings: &'a PrimarySettings,
    area: FilmArea,
    seeds: &'a [usize],
    evaluator_of: &'a G,
    refine_b: bool,
    evaluator: PhantomData<fn() -> E>,
}

impl<E: PrimaryEvaluator, G: Fn(usize) -> (usize, E) + Sync> ChainFamily for PrimaryFamily<'_, E, G> {
    type Chain = PrimarySampleChain<E>;

    fn fresh(&self, j: usize) -> PrimarySampleChain<E> {
        let i = self.seeds[j];
        let s = self.settings;
        let mut c = PrimarySampleChain::new(
            self.scene,
            (self.evaluator_of)(i).1,
            self.area,
            candidate_vector(s, i),
            s.large_step,
        );
        c.set_rng(Rng::new(s.seed ^ CHAIN_SALT, j as u64));
        c
    }

    fn read(&self, j: usize, r: &mut StateReader) -> Result<PrimarySampleChain<E>, StateError> {
        let evaluator = (self.evaluator_of)(self.seeds[j]).1;
        PrimarySampleChain::read_state(r, evaluator, self.area, self.settings.large_step)
    }

    fn write(&self, chain: &PrimarySampleChain<E>, w: &mut StateWriter) {
        chain.write_state(w);
    }

    fn amend_info(&self, chains: &[PrimarySampleChain<E>], info: &mut ChainsInfo) {
        if self.refine_b {
            let mut large = LargeStepSums::default();
            for c in chains {
                large.proposed += c.stats.large.proposed;
                large.f_sum += c.stats.large_f_sum;
            }
            info.large_steps = Some(large);
        }
    }
}

/// Bootstrap candidate `i`'s vector (its generator `Rng::new(seed, i)`).
fn candidate_vector(settings: &PrimarySettings, i: usize) -> PrimarySampleVector {
    PrimarySampleVector::new(Rng::new(settings.seed, i as u64), settings.sigma, STREAMS)
}

/// Runs primary-sample chains on `film`: a bootstrap of `candidates` independent vectors
/// (candidate i is the first evaluation of a vector with generator `Rng::new(seed, i)`, by
/// `evaluator_of(i)`), then the chains of `job`'s shard among the `settings.chains` chains
/// seeded ∝ f*, run by the chain driver (continuing `job`'s checkpoint if it has one).
/// `obs.preview(image, mutations)` gets the scaled image between rounds. An error if the
/// checkpoint's chain state does not belong to this render.
pub fn run_primary<E: PrimaryEvaluator>(
    scene: &Scene,
    film: &Film,
    settings: &PrimarySettings,
    kind: PrimaryKind,
    evaluator_of: impl Fn(usize) -> (usize, E) + Sync,
    job: &mut ChainJob,
    obs: Observers,
) -> Result<PrimaryRun, StateError> {
    let Observers {
        stop,
        progress,
        preview,
    } = obs;
    let candidates = kind.candidates;
    let start = Instant::now();
    let area = FilmArea::of(film);
    let counter = RayCounter::default();
    // The bootstrap is a fixed phase: at most `START_UP_SHARE` of a time budget, in chunks
    // (of whole groups: MMLT's candidates cycle through the depths), fewer candidates when the
    // budget is short. A resumed render repeats its checkpoint's bootstrap exactly (its b and
    // seeds must be the same).
    let resumed_candidates = job.resume.and_then(|r| r.info).map(|c| c.bootstrap_samples as usize);
    let (candidates, limit) = match resumed_candidates {
        Some(n) => (n.min(candidates), PhaseLimit::unlimited(stop)),
        None => (
            candidates,
            PhaseLimit::within(settings.time.map(|t| t * START_UP_SHARE), stop),
        ),
    };
    let group = kind.b_factor.max(1.0) as usize;
    let chunk = CHUNK.div_ceil(group) * group;
    // The bootstrap's own estimate of the image (its candidates are independent samples of
    // it): the image when the chains cannot start.
    let boot_film = film.blank();
    let (bootstrap, bootstrap_end) = Bootstrap::run_limited(
        candidates,
        chunk,
        &limit,
        |i, splats| {
            let (_, e) = evaluator_of(i);
            let mut sampler = Sampler::Primary(candidate_vector(settings, i));
            let mut ctx = TileContext::default();
            let mut c = Contribution::default();
            e.evaluate(scene, &area, &mut sampler, &mut ctx, &mut c);
            ctx.rays.flush(&counter);
            if c.f > 0.0 {
                splats.extend_from_slice(&c.splats);
            }
            c.f
        },
        |splats| splats.iter().for_each(|&(p, v)| boot_film.add_splat(p, v)),
    );
    let candidates = bootstrap.weights.len();
    // An interrupted bootstrap has no b to continue from: its run keeps no chain state.
    let bootstrap_interrupted = bootstrap_end.interrupted;
    let bootstrap_seconds = start.elapsed().as_secs_f64();
    let b_boot = bootstrap.b * kind.b_factor;
    let mut out = PrimaryRun {
        bootstrap_seconds,
        b: b_boot,
        b_bootstrap: b_boot,
        bootstrap_end,
        ..Default::default()
    };
    // Every shard draws the same seeds; this one runs its range of them.
    let seeds = bootstrap.select(settings.chains, settings.seed);
    let family = PrimaryFamily {
        scene,
        settings,
        area,
        seeds: &seeds,
        evaluator_of: &evaluator_of,
        refine_b: kind.refine_b,
        evaluator: PhantomData,
    };
    let spec = ChainsSpec {
        integrator: kind.integrator,
        chains: seeds.len() as u64,
        shard: job.shard,
        mutations: settings.mpp.saturating_mul(area.pixels() as u64),
        timed: settings.time.is_some(),
        b: b_boot,
        b_std_error: bootstrap.b_std_error * kind.b_factor,
        bootstrap_samples: candidates as u64,
        pilot_samples: None,
    };
    let mut render = ChainRender::start(scene, film, family, &spec, job.resume.and_then(|r| r.state))?;
    if let Some((range, st)) = job.sample_part.clone() {
        render.report_samples(range, Some(st));
    }
    let (first, end) = render.range();
    let shard_mutations = render.shard_mutations();
    let groups: Vec<usize> = (first as usize..end as usize)
        .map(|j| evaluator_of(seeds[j]).0)
        .collect();
    let mut on_round = job.on_round.take();
    let chain_time = settings.time.map(|t| (t - bootstrap_seconds).max(0.0));
    if !render.chains.is_empty() && !bootstrap_interrupted && !stop.load(Ordering::Relaxed) {
        match (chain_time, settings.preview_every) {
            // A time budget with previews: the driver runs in time slices of the preview
            // interval (its rounds are sized in mutations, which for slow chains can be longer
            // than the interval), the chains carrying their state from slice to slice.
            (Some(t), Some(every)) => {
                let chain_start = Instant::now();
                loop {
                    let remaining = t - chain_start.elapsed().as_secs_f64();
                    if remaining <= 0.0 || render.run.mutations >= shard_mutations {
                        break;
                    }
                    let budget = ChainBudget {
                        mutations: shard_mutations,
                        time: Some(every.min(remaining)),
                        preview_every: None,
                        filtered: false,
                    };
                    let before = render.run.mutations;
                    let r = render.advance(&budget, stop, progress, &mut |_, _| {}, &mut on_round);
                    if r.interrupted || r.mutations == before {
                        break;
                    }
                    if chain_start.elapsed().as_secs_f64() < t {
                        let m = render.run.mutations;
                        preview(&film.image(image_scale(b_boot, area.pixels(), m)), m);
                    }
                }
            }
            _ => {
                let budget = ChainBudget {
                    mutations: shard_mutations,
                    time: chain_time,
                    preview_every: settings.preview_every,
                    filtered: false,
                };
                render.advance(
                    &budget,
                    stop,
                    progress,
                    &mut |f, m| preview(&f.image(image_scale(b_boot, area.pixels(), m)), m),
                    &mut on_round,
                );
            }
        }
    }
    let ChainsEnd {
        mut chains,
        run,
        info,
        state,
        ..
    } = render.finish(job.keep_state && !bootstrap_interrupted);
    out.run = run;
    out.run.interrupted |= bootstrap_interrupted || stop.load(Ordering::Relaxed);
    // No mutation made (the budget ended, or an interrupt came, before the chains could run):
    // the image is the bootstrap's estimate, b_factor · pixels / candidates × its splats.
    out.bootstrap_image = idle_image(&out.run, &bootstrap, &boot_film, kind.b_factor, area.pixels());
    for c in chains.iter_mut() {
        c.flush_rays(&counter);
        out.bad_samples += c.bad_samples();
    }
    out.b = info.image_b();
    out.chain_state = state;
    out.info = info;
    out.chains = groups.into_iter().zip(chains.iter().map(|c| c.stats)).collect();
    out.bootstrap = bootstrap;
    out.rays = (
        counter.intersect.load(Ordering::Relaxed),
        counter.occluded.load(Ordering::Relaxed),
    );
    out.elapsed_seconds = start.elapsed().as_secs_f64();
    Ok(out)
}

/// Renders with PSSMLT: BDPT of `max_depth` as the meaning of a primary sample, b refined
/// with the large steps' f* (module docs), the chains of `job`'s shard.
pub fn render_pssmlt(
    scene: &Scene,
    bdpt: &BdptIntegrator,
    film: &Film,
    settings: &PrimarySettings,
    job: &mut ChainJob,
    obs: Observers,
) -> Result<PrimaryRun, StateError> {
    // b refined: the bootstrap candidates and the large-step proposals are all independent
    // uniform vectors, so their pooled mean f* is the better estimate of b
    // (`ChainsInfo::image_b`).
    let kind = PrimaryKind {
        integrator: "pssmlt",
        candidates: settings.bootstrap,
        b_factor: 1.0,
        refine_b: true,
    };
    run_primary(scene, film, settings, kind, |_| (0, bdpt.clone()), job, obs)
}

/// The `--stats` JSON of a primary-sample run (shared by PSSMLT and MMLT) whose chains
/// rendered the depths `min_depth..=max_depth`.
pub fn stats_json(
    run: &PrimaryRun,
    settings: &PrimarySettings,
    (min_depth, max_depth): (u32, u32),
) -> serde_json::Value {
    let all = run.stats_where(|_| true);
    serde_json::json!({
        "max_depth": max_depth,
        "chains_min_depth": min_depth,
        "b": run.b,
        "b_bootstrap": run.b_bootstrap,
        "b_bootstrap_relative_std_error": run.bootstrap.b_std_error / run.bootstrap.b.max(f64::MIN_POSITIVE),
        "bootstrap": run.bootstrap.weights.len(),
        "bootstrap_requested": run.bootstrap_end.requested,
        "bootstrap_truncated": run.bootstrap_end.truncated,
        "chains_started": run.run.mutations > 0,
        "image_from_bootstrap": run.bootstrap_image.is_some(),
        "bootstrap_seconds": run.bootstrap_seconds,
        "bootstrap_bad": run.bootstrap.bad,
        "chains": run.chains.len(),
        "mutations": run.run.mutations,
        "large_step_probability": settings.large_step,
        "sigma": settings.sigma,
        "large_steps": steps_json(&all.large),
        "small_steps": steps_json(&all.small),
        "bad_splats": run.run.bad_samples,
    })
}
