//! How the driver runs the Metropolis integrators (Veach's MLT, PSSMLT, MMLT: [`Mlt`],
//! [`Pssmlt`], [`Mmlt`]): the shard and the checkpoint to continue are checked and the
//! checkpoint's chain splats put in the film (`start_chains`, common to the three), the
//! integrator is set up from the request, its chains' snapshots go to the checkpoint writer,
//! and the output and its statistics are formed.

use super::integrator::{Integrator, Job};
use super::{
    ChainOutput, IntegratorKind, PassReport, RenderOutput, DEFAULT_BOOTSTRAP, DEFAULT_CHAINS, DEFAULT_DIRECT_SPP,
    DEFAULT_LARGE_STEP,
};
use crate::chain::checkpoint::{ChainJob, ChainResume, ChainSnapshot, StateError};
use crate::film::partial::{PartialFilm, RenderIdentity, Shard};
use crate::film::{Film, PixelAccumulator};
use crate::integrators::{self, bdpt, emitted, mlt, mmlt, pssmlt, Observers};
use crate::scene::Scene;
use crate::stats::RenderStats;
use std::time::Instant;

/// Veach's path-space MLT ([`mlt`]): a Monte Carlo pass, then the chains.
pub struct Mlt;

/// Kelemen's primary-sample-space MLT ([`pssmlt`]).
pub struct Pssmlt;

/// Hachisuka's multiplexed MLT ([`mmlt`]).
pub struct Mmlt;

/// [`RenderStats::chains_not_started`] of a chain render that made `mutations` mutations
/// (resumed ones included) with normalisation `b`; `estimate` names what stands in for the
/// chains' part of the image, if anything does ("the bootstrap's").
fn chains_not_started(mutations: u64, estimate: Option<&str>, b: f64, interrupted: bool) -> Option<String> {
    if mutations > 0 || !(b > 0.0) && !interrupted {
        return None;
    }
    let why = if interrupted {
        "the render was interrupted before the chains started"
    } else {
        "the time budget ended before the chains could run"
    };
    Some(if let Some(estimate) = estimate {
        format!("{why}: the image is {estimate} unbiased estimate (noisy)")
    } else {
        format!("{why}: the image holds what was rendered before them")
    })
}

/// What the part common to the Metropolis integrators ([`start_chains`]) must know of one.
struct ChainPlan {
    /// The number of chains.
    chains: usize,
    /// MLT: the samples per pixel of its Monte Carlo pass, which shards split as a sample
    /// integrator's (and which a checkpoint may hold alone, taken before the chains started).
    monte_carlo_spp: Option<u32>,
    /// MLT: two-stage mode.
    two_stage: bool,
}

/// The partial-film side of a Metropolis render: its shard, the checkpoint it continues (with
/// that checkpoint's statistics) and where checkpoints go.
struct ChainPlumbing<'a, 'b> {
    shard: Shard,
    identity: RenderIdentity,
    resume: Option<&'a PartialFilm>,
    prior: RenderStats,
    start: Instant,
    on_pass: &'b mut dyn FnMut(&PassReport),
}

impl ChainPlumbing<'_, '_> {
    /// Mutations a resumed checkpoint had made.
    fn prior_mutations(&self) -> u64 {
        self.resume
            .and_then(|cp| cp.header.chains.as_ref())
            .map_or(0, |c| c.mutations)
    }

    /// A resumed chain state that does not decode, as an error naming the checkpoint.
    fn resume_error(&self, e: crate::chain::checkpoint::StateError) -> crate::error::Error {
        let from = self.resume.map_or("a checkpoint".to_string(), |cp| cp.label());
        crate::error::Error::msg(format!("cannot resume from {from}: {e}"))
    }

    /// This run's statistics with the resumed checkpoint's: `new` counts this run's work
    /// (its samples the Monte Carlo pass's and the new mutations).
    fn total_stats(&self, new: &RenderStats) -> RenderStats {
        let mut total = self.prior.clone();
        total += new;
        total.interrupted = new.interrupted;
        total.chains_not_started.clone_from(&new.chains_not_started);
        total
    }

    /// Reports a snapshot to the checkpoint writer (`sample_film`: the Monte Carlo pass's film
    /// for MLT, else the chains').
    fn report(&mut self, sample_film: &Film, snap: &ChainSnapshot) {
        let mutations = snap.info.as_ref().map_or(0, |c| c.mutations);
        let mut new = snap.sample_stats.cloned().unwrap_or_default();
        new.samples += mutations.saturating_sub(self.prior_mutations());
        new.elapsed_seconds = self.start.elapsed().as_secs_f64();
        let st = self.total_stats(&new);
        (self.on_pass)(&PassReport {
            film: sample_film,
            shard: self.shard,
            samples: snap.samples,
            stats: &st,
            identity: &self.identity,
            chains: Some(snap),
        });
    }
}

/// What a Metropolis integrator continues from a checkpoint.
fn chain_resume(resume: Option<&PartialFilm>) -> Option<ChainResume<'_>> {
    resume.map(|cp| ChainResume {
        info: cp.header.chains.as_ref(),
        state: cp.chain_state.as_deref(),
        samples: cp.header.samples,
    })
}

/// The chains' splat sums of `film`.
fn chain_splats(film: &Film) -> Vec<[f64; 3]> {
    film.accumulators().iter().map(|a| a.splat).collect()
}

/// The part of a Metropolis render common to the three: the identity completed with what
/// must agree between shards and with a checkpoint, the shard and the checkpoint to continue
/// checked, and the checkpoint's chain splats put in the film.
fn start_chains<'a, 'b>(
    kind: IntegratorKind,
    plan: &ChainPlan,
    job: &mut Job<'a>,
    on_pass: &'b mut dyn FnMut(&PassReport),
) -> crate::error::Result<ChainPlumbing<'a, 'b>> {
    use crate::error::Error;
    let (req, shard, chains) = (job.req, job.shard, plan.chains);
    let identity = &mut job.identity;
    // MLT's Monte Carlo pass is sharded like a sample integrator: its samples per pixel are
    // what the shards' sample ranges must cover.
    if let Some(spp) = plan.monte_carlo_spp {
        identity.spp = spp as u64;
    }
    // What must agree between shards and with a checkpoint, beyond the common identity.
    identity.extra = serde_json::json!({
        "mpp": req.mpp,
        "bootstrap": req.bootstrap,
        "chains": chains,
        "large_step": req.large_step,
        "sigma": req.sigma,
        "direct_spp": req.direct_spp,
        "mutations": req.mutations,
        "two_stage": plan.two_stage,
        "selective": req.selective,
    });
    if shard.count > 1 && req.time.is_some() {
        return Err(Error::msg(
            "--shard splits a mutation budget (--mpp) and cannot be combined with --time",
        ));
    }
    if shard.count as usize > chains {
        return Err(Error::msg(format!(
            "shard {shard} gets no chains: {} shards for {chains} chains (use at most {chains} shards, or more --chains)",
            shard.count
        )));
    }
    let resume = req.resume.as_deref();
    if let Some(cp) = resume {
        cp.check_resumable(identity, shard)
            .map_err(|e| Error::msg(e.to_string()))?;
        if cp.header.chains.is_none() && !(plan.monte_carlo_spp.is_some() && cp.header.samples.is_some()) {
            return Err(Error::msg(format!(
                "{} holds no chains: not a checkpoint of the {kind} integrator",
                cp.label()
            )));
        }
        let timed = cp
            .header
            .chains
            .as_ref()
            .is_some_and(|c| c.mutations_requested.is_none());
        if timed && req.time.is_none() {
            return Err(Error::msg(format!(
                "{} holds a render with a time budget: resume it with --time",
                cp.label()
            )));
        }
        let splats: Vec<PixelAccumulator> = cp
            .chain_splats
            .iter()
            .flatten()
            .map(|&splat| PixelAccumulator {
                splat,
                ..Default::default()
            })
            .collect();
        if !splats.is_empty() {
            job.film
                .add_accumulators(&splats)
                .map_err(|e| Error::msg(format!("{}: {e}", cp.label())))?;
        }
    }
    Ok(ChainPlumbing {
        shard,
        identity: job.identity.clone(),
        resume,
        prior: resume.map(|cp| cp.header.stats.clone()).unwrap_or_default(),
        start: Instant::now(),
        on_pass,
    })
}

impl Integrator for Pssmlt {
    fn kind(&self) -> IntegratorKind {
        IntegratorKind::Pssmlt
    }

    fn render(
        &self,
        job: Job,
        obs: Observers,
        on_pass: &mut dyn FnMut(&PassReport),
    ) -> crate::error::Result<RenderOutput> {
        let max_depth = job.max_depth;
        let run = |scene: &Scene,
                   film: &Film,
                   settings: &pssmlt::PrimarySettings,
                   min_depth: u32,
                   cj: &mut ChainJob,
                   obs: Observers| {
            let mut bd = bdpt::BdptIntegrator::new(max_depth);
            bd.min_depth = min_depth;
            bd.light = bdpt::LightSplats::of(film);
            pssmlt::render_pssmlt(scene, &bd, film, settings, cj, obs)
        };
        render_primary(self.kind(), job, obs, on_pass, run, pssmlt::stats_json)
    }
}

impl Integrator for Mmlt {
    fn kind(&self) -> IntegratorKind {
        IntegratorKind::Mmlt
    }

    fn render(
        &self,
        job: Job,
        obs: Observers,
        on_pass: &mut dyn FnMut(&PassReport),
    ) -> crate::error::Result<RenderOutput> {
        let max_depth = job.max_depth;
        let run =
            |scene: &Scene,
             film: &Film,
             settings: &pssmlt::PrimarySettings,
             min_depth: u32,
             cj: &mut ChainJob,
             obs: Observers| { mmlt::render_mmlt(scene, (min_depth, max_depth), film, settings, cj, obs) };
        render_primary(self.kind(), job, obs, on_pass, run, mmlt::stats_json)
    }
}

/// A Metropolis render's Monte Carlo pass as a checkpoint continues it: its sample range must
/// be this shard's share of `spp`, and its sums go into `film`.
fn resume_sample_part(plumbing: &ChainPlumbing, spp: u32, film: &Film) -> crate::error::Result<()> {
    let Some(cp) = plumbing.resume else {
        return Ok(());
    };
    let (begin, end) = plumbing.shard.range(spp as u64);
    if let Some(r) = cp.header.samples {
        if (r.begin, r.end) != (begin, Some(end)) {
            return Err(crate::error::Error::msg(format!(
                "{} holds Monte Carlo samples [{}, {:?}), this render asks for [{begin}, {end})",
                cp.label(),
                r.begin,
                r.end
            )));
        }
    }
    film.add_accumulators(&cp.pixels)
        .map_err(|e| crate::error::Error::msg(format!("{}: {e}", cp.label())))
}

/// The primary-sample render `run` (PSSMLT's or MMLT's) of `job`, its `--stats` from `stats`.
/// Unless `--direct-spp 0` (or maxdepth 0), the light seen directly (depth 0) is a Monte Carlo
/// pass's ([`emitted`]), and `run` gets `min_depth` 1 for its chains: a small emitter seen
/// directly (the 5 × 4 mm light of `../shared/scenes/volumetric-caustic`) is met by so few
/// bootstrap samples that the chains' images held 3% of it.
fn render_primary(
    kind: IntegratorKind,
    mut job: Job,
    obs: Observers,
    on_pass: &mut dyn FnMut(&PassReport),
    run: impl FnOnce(
        &Scene,
        &Film,
        &pssmlt::PrimarySettings,
        u32,
        &mut ChainJob,
        Observers,
    ) -> Result<pssmlt::PrimaryRun, StateError>,
    stats: fn(&pssmlt::PrimaryRun, &pssmlt::PrimarySettings, (u32, u32)) -> serde_json::Value,
) -> crate::error::Result<RenderOutput> {
    let req = job.req;
    let direct_spp = match job.max_depth {
        0 => 0,
        _ => req.direct_spp.unwrap_or(DEFAULT_DIRECT_SPP),
    };
    let plan = ChainPlan {
        chains: req.chains.map_or(DEFAULT_CHAINS, |c| c.max(1)),
        monte_carlo_spp: (direct_spp > 0).then_some(direct_spp),
        two_stage: false,
    };
    let mut plumbing = start_chains(kind, &plan, &mut job, on_pass)?;
    let Job {
        scene,
        max_depth,
        film,
        spp,
        shard,
        identity,
        ..
    } = job;
    let chains = plan.chains;
    let mut settings = pssmlt::PrimarySettings {
        // `--mpp`, else `--spp`; with `--time`, whichever ends first (the time alone when
        // neither is given: the scene's pixelsamples do not bound a timed render).
        mpp: match (req.mpp, req.spp, req.time) {
            (Some(m), _, _) => m,
            (None, Some(s), _) => s as u64,
            (None, None, Some(_)) => u64::MAX,
            (None, None, None) => spp as u64,
        },
        time: req.time.map(|t| t - plumbing.prior.elapsed_seconds),
        bootstrap: req.bootstrap.unwrap_or(DEFAULT_BOOTSTRAP),
        chains,
        large_step: req.large_step.unwrap_or(DEFAULT_LARGE_STEP),
        sigma: req.sigma.unwrap_or(crate::sampler::primary::DEFAULT_SIGMA),
        seed: req.seed,
        preview_every: req.preview_every,
    };
    settings.validate()?;
    let s = &scene.settings;
    let direct_film = Film::new(s.resolution, s.crop_window, s.filter, s.film_scale);
    if direct_spp > 0 {
        resume_sample_part(&plumbing, direct_spp, &direct_film)?;
    }
    let resumed = chain_resume(plumbing.resume);
    // The sample part of a checkpoint: the Monte Carlo pass's film (its range is in the
    // snapshots: `ChainJob::sample_part`), else none.
    let mut report = |snap: &ChainSnapshot| match direct_spp {
        0 => plumbing.report(snap.film, snap),
        _ => plumbing.report(&direct_film, snap),
    };
    let mut chain_job = ChainJob {
        shard,
        resume: resumed,
        on_round: req.checkpoints.then_some(&mut report as &mut dyn FnMut(&ChainSnapshot)),
        keep_state: req.checkpoints,
        sample_part: None,
    };
    let Observers {
        stop,
        progress,
        preview: image_preview,
    } = obs;
    let pass_start = Instant::now();
    let (pass_stats, samples) = match direct_spp {
        0 => Default::default(),
        _ => {
            use integrators::passes::{monte_carlo_pass, MonteCarloPlan, MONTE_CARLO_SHARE};
            let plan = MonteCarloPlan {
                spp: direct_spp,
                seed: req.seed,
                time: settings.time.map(|t| t * MONTE_CARLO_SHARE),
                at_most_spp: true,
                scene_sampler: false,
                done: 0,
            };
            let films = (&direct_film, &film);
            let emitted = emitted::EmittedIntegrator {
                light: bdpt::LightSplats::of(&direct_film),
            };
            monte_carlo_pass(scene, &emitted, plan, films, &mut chain_job, stop)
        }
    };
    settings.time = settings.time.map(|t| (t - pass_start.elapsed().as_secs_f64()).max(0.0));
    let direct_scale = if samples.done > 0 {
        1.0 / samples.done as f64
    } else {
        0.0
    };
    let direct = (direct_spp > 0).then(|| direct_film.image(direct_scale));
    // The preview is the Monte Carlo pass's image plus the chains' so far.
    let mut preview = |img: &crate::film::image::Image, m: u64| match &direct {
        Some(d) => image_preview(&add_images(d, img), m),
        None => image_preview(img, m),
    };
    let obs = Observers {
        stop,
        progress,
        preview: &mut preview,
    };
    let min_depth = (direct_spp > 0) as u32;
    let result = run(scene, &film, &settings, min_depth, &mut chain_job, obs);
    let run = result.map_err(|e| plumbing.resume_error(e))?;
    let integrator_stats = {
        let mut j = stats(&run, &settings, (min_depth, max_depth));
        j["direct_spp"] = serde_json::json!(samples.done);
        j
    };
    let pixels = film.pixel_bounds().area() as u64;
    let new = RenderStats {
        samples: pass_stats.samples + run.run.mutations.saturating_sub(plumbing.prior_mutations()),
        rays: pass_stats.rays + run.rays.0 + run.rays.1,
        intersect_rays: pass_stats.intersect_rays + run.rays.0,
        shadow_rays: pass_stats.shadow_rays + run.rays.1,
        elapsed_seconds: pass_stats.elapsed_seconds + run.elapsed_seconds,
        nan_or_inf_samples: pass_stats.nan_or_inf_samples
            + run.run.bad_samples
            + run.bad_samples
            + film.nan_or_inf_samples(),
        nan_or_inf_examples: pass_stats.nan_or_inf_examples.clone(),
        interrupted: run.run.interrupted || pass_stats.interrupted,
        chains_not_started: chains_not_started(
            run.run.mutations,
            run.bootstrap_image.is_some().then_some("the bootstrap's"),
            run.b,
            run.run.interrupted,
        ),
        ..Default::default()
    };
    let mut stats = plumbing.total_stats(&new);
    stats.spp = run.run.mutations / pixels.max(1);
    let chain_image = run.image(&film);
    let image = match &direct {
        Some(d) => add_images(d, &chain_image),
        None => chain_image,
    };
    let chain_splats = chain_splats(&film);
    Ok(RenderOutput {
        chains: Some(ChainOutput {
            splats: chain_splats,
            info: run.info,
            state: run.chain_state,
        }),
        film: if direct_spp > 0 { direct_film } else { film },
        image,
        stats,
        integrator: kind,
        max_depth,
        integrator_stats,
        shard,
        samples: (direct_spp > 0).then_some(samples),
        identity,
    })
}

impl Integrator for Mlt {
    fn kind(&self) -> IntegratorKind {
        IntegratorKind::Mlt
    }

    /// The Monte Carlo pass and the chains (into `job.film`), their images summed.
    fn render(
        &self,
        mut job: Job,
        obs: Observers,
        on_pass: &mut dyn FnMut(&PassReport),
    ) -> crate::error::Result<RenderOutput> {
        let (scene, req) = (job.scene, job.req);
        let defaults = mlt::MltSettings::new(job.max_depth, scene.settings.resolution);
        let plan = ChainPlan {
            chains: req.chains.map_or(defaults.chains, |c| c.max(1)),
            monte_carlo_spp: Some(req.direct_spp.unwrap_or(defaults.direct_spp)),
            two_stage: req.two_stage.unwrap_or(defaults.two_stage.is_some()),
        };
        let mut plumbing = start_chains(self.kind(), &plan, &mut job, on_pass)?;
        render_mlt(job, &mut plumbing, obs)
    }
}

/// [`Mlt`]'s render once [`start_chains`] has checked the shard and the checkpoint.
fn render_mlt(job: Job, plumbing: &mut ChainPlumbing, obs: Observers) -> crate::error::Result<RenderOutput> {
    let Job {
        scene,
        req,
        max_depth,
        film,
        ..
    } = job;
    let Observers {
        stop,
        progress,
        preview: image_preview,
    } = obs;
    let s = &scene.settings;
    let direct_film = Film::new(s.resolution, s.crop_window, s.filter, s.film_scale);
    let mut settings = mlt::MltSettings::new(max_depth, s.resolution);
    settings.seed = req.seed;
    match (req.mpp, req.time) {
        (Some(m), _) => settings.mpp = m as f64,
        // A time budget alone: the time decides (no mutation count bounds the chains).
        (None, Some(_)) => settings.mpp = f64::INFINITY,
        (None, None) => {}
    }
    if let Some(b) = req.bootstrap {
        settings.bootstrap = b.max(1);
    }
    if let Some(c) = req.chains {
        settings.chains = c.max(1);
    }
    if let Some(d) = req.direct_spp {
        settings.direct_spp = d;
    }
    if let Some(spec) = &req.mutations {
        settings.set_weights(spec).map_err(crate::error::Error::msg)?;
    }
    if let Some(kappa) = req.selective {
        if let Some(grid) = scene.media.iter().position(|m| !m.is_homogeneous()) {
            return Err(crate::error::Error::msg(format!(
                "{}: --selective is not available with grid (heterogeneous) media yet (BDPT estimates a \
                 grid's transmittance by ratio tracking, and the split of path space needs it exactly): \
                 leave it out",
                scene.media_locs.get(grid).map_or("the scene", String::as_str)
            )));
        }
        if settings.direct_spp == 0 {
            return Err(crate::error::Error::msg(
                "--selective needs the Monte Carlo pass, which renders the paths the chains leave: --direct-spp must be > 0",
            ));
        }
        if req.checkpoints || plumbing.resume.is_some() || plumbing.shard.count > 1 {
            // Its chains are seeded from the pass's samples, which a checkpoint does not keep.
            return Err(crate::error::Error::msg(
                "--selective cannot be combined with checkpoints, --resume or --shard yet",
            ));
        }
        if !(kappa > 0.0 && kappa.is_finite()) {
            return Err(crate::error::Error::msg(format!(
                "--selective: κ must be a number > 0, got {kappa}"
            )));
        }
        settings.selective = Some(kappa);
    }
    // Two-stage as the request says, else as the defaults do; its pilot pass has as many
    // samples as the bootstrap.
    settings.two_stage = match req.two_stage.unwrap_or(settings.two_stage.is_some()) {
        true => Some(mlt::TwoStage {
            samples: settings.bootstrap,
            ..Default::default()
        }),
        false => None,
    };
    let start = std::time::Instant::now();
    // The default with a time budget: selective MLT where BDPT alone is forecast to converge
    // in it (`mlt::choice`), where selective MLT can run and nothing else was asked for.
    let forecast = match req.time {
        Some(t) if req.auto_selective && req.selective.is_none() && req.two_stage.is_none() => {
            let can = scene.media.iter().all(|m| m.is_homogeneous())
                && settings.direct_spp > 0
                && !req.checkpoints
                && plumbing.resume.is_none()
                && plumbing.shard.count <= 1;
            let budget = (t - plumbing.prior.elapsed_seconds).max(0.0);
            can.then(|| {
                mlt::choice::forecast_bdpt(
                    scene,
                    max_depth,
                    &film,
                    req.seed,
                    budget,
                    settings.direct_spp,
                    settings.chains,
                    stop,
                )
            })
            .flatten()
        }
        _ => None,
    };
    if forecast.is_some_and(|f| f.prefers_selective()) {
        settings.selective = Some(mlt::choice::AUTO_KAPPA);
    }
    // The Monte Carlo pass's sums; its sample range must be this shard's.
    resume_sample_part(plumbing, settings.direct_spp, &direct_film)?;
    // The preview is the Monte Carlo pass's image plus the chains' so far.
    let mut direct_image: Option<crate::film::image::Image> = None;
    let mut preview = |f: &Film, scale: f64| {
        let d = direct_image.get_or_insert_with(|| direct_film.image(1.0 / settings.direct_spp.max(1) as f64));
        let img = add_images(d, &f.image(scale));
        image_preview(&img, 0);
    };
    let time = req
        .time
        .map(|t| (t - plumbing.prior.elapsed_seconds - start.elapsed().as_secs_f64()).max(0.0));
    let resumed = chain_resume(plumbing.resume);
    let prior_mutations = plumbing.prior_mutations();
    let shard = plumbing.shard;
    let result = {
        let mut report = |snap: &ChainSnapshot| plumbing.report(&direct_film, snap);
        let mut job = ChainJob {
            shard,
            resume: resumed,
            on_round: req.checkpoints.then_some(&mut report as &mut dyn FnMut(&ChainSnapshot)),
            keep_state: req.checkpoints,
            sample_part: None,
        };
        mlt::render_mlt_job(
            scene,
            &settings,
            &film,
            &direct_film,
            time,
            req.preview_every,
            &mut job,
            stop,
            progress,
            &mut preview,
        )
    };
    let run = result.map_err(|e| plumbing.resume_error(e))?;
    let stats = &run.stats;
    let direct_spp = run.samples.done;
    // The Monte Carlo pass's splats over the samples it took (none: a path tracer).
    let direct_scale = if direct_spp > 0 { 1.0 / direct_spp as f64 } else { 0.0 };
    let direct = direct_film.image(direct_scale);
    // Chains that could not start leave their part to the bootstrap's estimate of it.
    let image = add_images(&direct, run.bootstrap_image.as_ref().unwrap_or(&film.image(run.scale)));
    let d = stats.direct.clone().unwrap_or_default();
    let new = RenderStats {
        samples: d.samples + stats.mutations.saturating_sub(prior_mutations),
        spp: d.spp,
        rays: d.rays,
        intersect_rays: d.intersect_rays,
        shadow_rays: d.shadow_rays,
        elapsed_seconds: start.elapsed().as_secs_f64(),
        nan_or_inf_samples: d.nan_or_inf_samples + stats.nan_or_inf_samples,
        interrupted: stats.interrupted || d.interrupted,
        nan_or_inf_examples: d.nan_or_inf_examples.clone(),
        depth_share: Vec::new(),
        chains_not_started: chains_not_started(
            stats.mutations,
            stats.image_from_bootstrap.then_some(match stats.selective_tau {
                Some(_) => "the Monte Carlo pass's",
                None => "the bootstrap's",
            }),
            stats.b,
            stats.interrupted,
        ),
    };
    let render_stats = plumbing.total_stats(&new);
    let integrator_stats = serde_json::json!({
        "max_depth": max_depth,
        "b": stats.b,
        "b_std_error": stats.b_std_error,
        "selective_tau": stats.selective_tau,
        "mode": match (settings.selective, &settings.two_stage) {
            (Some(_), _) => "selective",
            (None, Some(_)) => "two-stage",
            (None, None) => "plain",
        },
        "bdpt_forecast": forecast.map(|f| serde_json::json!({
            "rel_mse": f.rel_mse,
            "relative_variance_per_sample": f.per_sample,
            "spp": f.spp,
            "chains_share": f.chains_share,
            "glint_lights": f.glint_lights,
            "pilot_spp": f.pilot_spp,
            "pilot_seconds": f.seconds,
            "chose_selective": f.prefers_selective(),
        })),
        "monte_carlo_light_share": stats.monte_carlo_share.map(|s| s.0),
        "monte_carlo_time_share": stats.monte_carlo_share.map(|s| s.1),
        "bootstrap_samples": stats.bootstrap_samples,
        "bootstrap_requested": stats.bootstrap_requested,
        "bootstrap_truncated": stats.bootstrap_truncated,
        "pilot_samples": stats.pilot_samples,
        "chains_started": stats.mutations > 0,
        "image_from_bootstrap": stats.image_from_bootstrap,
        "chains": stats.chains,
        "chain_range": run.info.as_ref().map(|c| [c.first, c.end]),
        "mutations": stats.mutation_counts.iter().map(|(n, c)| (n.clone(), serde_json::json!({
            "proposed": c.proposed, "accepted": c.accepted,
            "acceptance_rate": c.acceptance_rate(),
        }))).collect::<serde_json::Map<_, _>>(),
        "total_mutations": stats.mutations,
        "mutations_per_pixel": stats.mutations as f64 / film.pixel_bounds().area().max(1) as f64,
        "path_lengths": stats.path_lengths,
        "seed_failures": stats.seed_failures,
        "resume_reseeded": stats.resume_reseeded,
        "nan_or_inf_samples": stats.nan_or_inf_samples,
        "chain_seconds": stats.chain_seconds,
        "direct_spp": direct_spp,
        "two_stage_pilot_tiles": stats.pilot_tiles,
        "message": stats.message,
        "path_classes": stats.path_classes,
        "stuck": stats.stuck,
    });
    let chains = run.info.clone().map(|info| ChainOutput {
        splats: chain_splats(&film),
        info,
        state: run.chain_state.clone(),
    });
    Ok(RenderOutput {
        film: direct_film,
        image,
        stats: render_stats,
        integrator: IntegratorKind::Mlt,
        max_depth,
        integrator_stats,
        shard: plumbing.shard,
        samples: Some(run.samples),
        identity: plumbing.identity.clone(),
        chains,
    })
}

/// The pixelwise sum of two images of the same size.
fn add_images(a: &crate::film::image::Image, b: &crate::film::image::Image) -> crate::film::image::Image {
    let pixels = a.pixels.iter().zip(&b.pixels).map(|(x, y)| *x + *y).collect();
    crate::film::image::Image::from_pixels(a.width, a.height, pixels)
}
