//! The render driver: one request, one entry point, for every integrator.
//!
//! Plan (tracker issue 16, structural part), dependencies in one direction:
//! `cli → run → integrators → {chain, path} → scene → film / sampler`.
//!
//! * `run` (this module): [`RenderRequest`] and what it resolves to (integrator, film,
//!   sampler choice, identity), the dispatch (`render`, `render_with`, `render_with_preview`,
//!   `render_full`), shards and resuming, the observers (progress, previews and their time
//!   slices, [`PassReport`]s for checkpoints), the statistics of a render, `IntegratorKind`
//!   (`run/kind.rs`, was `integrators/kind.rs`) and how a Metropolis request is set up
//!   (`run/metropolis.rs`: was `render_chains` / `render_mlt_request` in `integrators/mod.rs`).
//! * `chain`: the machinery the Metropolis integrators call, so it must sit below them (an
//!   integrator never imports `run`): the Markov-chain driver (`chain/driver.rs`, was
//!   `integrators/chains.rs`), the fixed phases of a time budget (`chain/budget.rs`, was
//!   `integrators/budget.rs`) and the chain state of shards and checkpoints
//!   (`chain/checkpoint.rs`, was `integrators/chain_checkpoint.rs`).
//! * `integrators`: the integrators, the `SampleIntegrator` interface they implement and the
//!   tile pass loop that runs one (`integrators/passes.rs`). The pass loop stays with them
//!   because MLT's Monte Carlo pass runs it, and its `TileContext` names BDPT's
//!   `StrategyImages`.

pub mod kind;
mod metropolis;

pub use kind::IntegratorKind;

use crate::chain::checkpoint::ChainSnapshot;
use crate::film::partial::{ChainsInfo, PartialFilm, PartialHeader, RenderIdentity, SampleRange, SceneId, Shard};
use crate::film::{Film, PixelAccumulator};
use crate::integrators::{
    bdpt, path, render_samples, render_samples_with, volpath, PassPlan, RenderOptions, SampleIntegrator,
};
use crate::sampler::Sampler;
use crate::scene::{Scene, MAX_PIXEL_SAMPLES};
use crate::stats::{RenderStats, MAX_BAD_SAMPLE_NOTES};
use metropolis::{render_chains, ChainRequest};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// What the user asked of one render (each `None` takes the scene's setting).
#[derive(Clone, Debug, Default)]
pub struct RenderRequest {
    /// The integrator (default: the scene's `Integrator`).
    pub integrator: Option<IntegratorKind>,
    /// Samples per pixel.
    pub spp: Option<u32>,
    /// Wall-clock budget, seconds.
    pub time: Option<f64>,
    /// Seed.
    pub seed: u64,
    /// Maximum path depth.
    pub max_depth: Option<u32>,
    /// BDPT: write per-(s, t) images (weighted and unweighted) into this folder.
    pub bdpt_strategies: Option<std::path::PathBuf>,
    /// Render only shard `(I, N)` (0-based) of the work: for the sample integrators the sample
    /// indices [`Shard::range`] of the requested spp (see [`crate::film::partial`]).
    pub shard: Option<(u32, u32)>,
    /// Continue from this checkpoint (its sums are added to the film and the samples it holds
    /// are skipped); refused unless it comes from the same render ([`RenderIdentity`]).
    pub resume: Option<std::sync::Arc<PartialFilm>>,
    /// The scene's name and content hash, recorded in partial films and checked on resume.
    pub scene_id: SceneId,
    /// How to split the render into passes; set [`PassPlan::seconds`] when checkpointing so
    /// that passes end often.
    pub passes: PassPlan,
    /// Metropolis integrators: mutations per pixel (default: mlt 16; pssmlt/mmlt the samples
    /// per pixel).
    pub mpp: Option<u64>,
    /// Metropolis integrators: bootstrap candidates (per depth for MMLT; default 100 000).
    pub bootstrap: Option<usize>,
    /// Metropolis integrators: number of chains (default: mlt 4096, pssmlt/mmlt 1000).
    pub chains: Option<usize>,
    /// PSSMLT / MMLT: probability of a large step (default 0.3).
    pub large_step: Option<f64>,
    /// PSSMLT / MMLT: small-step size σ (default 0.01).
    pub sigma: Option<f64>,
    /// MLT: samples per pixel of the Monte Carlo pass (direct lighting); 0 hands it to MLT.
    pub direct_spp: Option<u32>,
    /// MLT: two-stage mode (f* divided by a pilot image; thesis §11.5); default on.
    pub two_stage: Option<bool>,
    /// Write the image so far about every this many seconds (Metropolis integrators between
    /// rounds; sample integrators with a time budget in time slices) to `preview_path` and to
    /// [`render_with_preview`]'s callback …
    pub preview_every: Option<f64>,
    /// … to this path.
    pub preview_path: Option<std::path::PathBuf>,
    /// MLT: mutation selection weights, `name=weight,…` (names as in `--stats`; unnamed
    /// mutations get weight 0: [`crate::integrators::mlt::MltSettings::set_weights`]).
    pub mutations: Option<String>,
    /// The caller writes checkpoints from `on_pass` ([`render_with`]): the Metropolis
    /// integrators then report their chains' state between rounds and keep it at the end.
    pub checkpoints: bool,
}

/// The result of [`render`].
pub struct RenderOutput {
    /// The film with its accumulators.
    pub film: Film,
    /// The final image.
    pub image: crate::film::image::Image,
    /// What the render did (including the work of a resumed checkpoint).
    pub stats: RenderStats,
    /// The integrator that ran.
    pub integrator: IntegratorKind,
    /// The maximum depth used.
    pub max_depth: u32,
    /// Integrator-specific statistics (JSON object).
    pub integrator_stats: serde_json::Value,
    /// Which shard was rendered ([`Shard::WHOLE`] unless sharded).
    pub shard: Shard,
    /// Sample integrators and MLT's Monte Carlo pass: the sample indices the film holds.
    pub samples: Option<SampleRange>,
    /// What must agree for the film to be merged with others or resumed.
    pub identity: RenderIdentity,
    /// Metropolis integrators: the chains' part.
    pub chains: Option<ChainOutput>,
}

/// The chains' part of a Metropolis render's output.
#[derive(Clone, Debug)]
pub struct ChainOutput {
    /// The chains' splat sums (unscaled), row-major over the pixel bounds.
    pub splats: Vec<[f64; 3]>,
    /// The chains section of a partial film of them.
    pub info: ChainsInfo,
    /// The chains' state (when the request asked for checkpoints).
    pub state: Option<Vec<u8>>,
}

impl RenderOutput {
    /// The render as a partial film (a shard's output, a checkpoint): the film's sums if it
    /// has a sample part, the chains' splats and (with `state`, for a checkpoint) their state.
    pub fn partial(&self, state: bool) -> Result<PartialFilm, crate::error::Error> {
        let header = PartialHeader {
            format: crate::film::partial::FORMAT_VERSION,
            identity: self.identity.clone(),
            shard: self.shard,
            samples: self.samples,
            chains: self.chains.as_ref().map(|c| c.info.clone()),
            stats: self.stats.clone(),
        };
        if self.samples.is_none() && self.chains.is_none() {
            return Err(crate::error::Error::msg(format!(
                "the {} render reported neither samples nor chains",
                self.integrator
            )));
        }
        let pixels = match self.samples {
            Some(_) => self.film.accumulators(),
            None => vec![PixelAccumulator::default(); self.film.pixel_bounds().area()],
        };
        Ok(PartialFilm {
            header,
            pixels,
            chain_splats: self.chains.as_ref().map(|c| c.splats.clone()),
            chain_state: self.chains.as_ref().and_then(|c| c.state.clone()).filter(|_| state),
            source: None,
        })
    }
}

/// The state of a render after a completed pass, given to [`render_with`]'s observer: what a
/// checkpoint stores.
pub struct PassReport<'a> {
    /// The film, holding exactly the samples `samples` (and a resumed checkpoint's).
    pub film: &'a Film,
    /// Which shard is rendered.
    pub shard: Shard,
    /// The sample indices in the film (`None`: no sample part, PSSMLT and MMLT).
    pub samples: Option<SampleRange>,
    /// The statistics so far (including a resumed checkpoint's).
    pub stats: &'a RenderStats,
    /// What must agree for the film to be merged or resumed.
    pub identity: &'a RenderIdentity,
    /// Metropolis integrators: the chains' state between two rounds.
    pub chains: Option<&'a ChainSnapshot<'a>>,
}

impl PassReport<'_> {
    /// The state reported as a partial film (a checkpoint), the chains' state encoded.
    pub fn partial(&self) -> PartialFilm {
        let info = self.chains.and_then(|c| c.info.clone());
        let header = PartialHeader {
            format: crate::film::partial::FORMAT_VERSION,
            identity: self.identity.clone(),
            shard: self.shard,
            samples: self.samples,
            chains: info.clone(),
            stats: self.stats.clone(),
        };
        let pixels = match self.samples {
            Some(_) => self.film.accumulators(),
            None => vec![PixelAccumulator::default(); self.film.pixel_bounds().area()],
        };
        let chains = self.chains.filter(|_| info.is_some());
        PartialFilm {
            header,
            pixels,
            chain_splats: chains.map(|c| c.film.accumulators().iter().map(|a| a.splat).collect()),
            chain_state: chains.and_then(|c| (c.encode)()),
            source: None,
        }
    }
}

/// Names of the integrators [`render`] knows ([`IntegratorKind::ALL`]'s).
pub const INTEGRATORS: &[&str] = &["path", "bdpt", "mlt", "pssmlt", "mmlt"];

/// Default bootstrap size of the Metropolis integrators (pbrt-v3's `bootstrapsamples`).
pub const DEFAULT_BOOTSTRAP: usize = 100_000;
/// Default number of chains of PSSMLT and MMLT (pbrt-v3's `chains`).
pub const DEFAULT_CHAINS: usize = 1000;
/// Default large-step probability (pbrt-v3's `largestepprobability`).
pub const DEFAULT_LARGE_STEP: f64 = 0.3;

/// The integrator, maximum depth, film and sampler a request resolves to on a scene.
struct Resolved {
    integrator: IntegratorKind,
    max_depth: u32,
    film: Film,
    sampler: Sampler,
    spp: u32,
}

fn resolve(scene: &Scene, req: &RenderRequest) -> crate::error::Result<Resolved> {
    let s = &scene.settings;
    let integrator = match req.integrator {
        Some(k) => k,
        // The scene's name, parsed here once; the error names its Integrator directive.
        None => s.integrator.parse().map_err(|e| {
            let at = s
                .integrator_directive
                .as_ref()
                .map_or(String::new(), |d| format!("{}: ", d.loc));
            crate::error::Error::msg(format!("{at}{e}"))
        })?,
    };
    check_media_support(scene, integrator)?;
    let film = Film::new(s.resolution, s.crop_window, s.filter, s.film_scale);
    let sampler = make_sampler(s, req.spp, req.seed, &film);
    Ok(Resolved {
        integrator,
        max_depth: req.max_depth.unwrap_or(s.max_depth),
        spp: sampler.samples_per_pixel().min(MAX_PIXEL_SAMPLES) as u32,
        film,
        sampler,
    })
}

/// The path tracer, BDPT, PSSMLT and MMLT render every medium (the last two on BDPT's path
/// core); Veach's path-space MLT renders homogeneous media only: its tentative densities need
/// the transmittance in closed form, which a grid medium does not have. It refuses a scene
/// with a grid medium before rendering (never an image without its media).
pub fn check_media_support(scene: &Scene, integrator: IntegratorKind) -> crate::error::Result<()> {
    if integrator != IntegratorKind::Mlt || scene.media.iter().all(|m| m.as_homogeneous().is_some()) {
        return Ok(());
    }
    Err(crate::error::Error::msg(format!(
        "{}: the scene has a heterogeneous (grid) medium, which Veach's path-space MLT does not \
         render (its mutations need the transmittance in closed form): use --integrator bdpt, \
         pssmlt, mmlt or path (volpath)",
        scene.media_loc.as_deref().unwrap_or("the scene")
    )))
}

/// What a render resolved as `r` from `req` must share with another to be merged with it or
/// resumed from it.
fn render_identity(r: &Resolved, req: &RenderRequest) -> RenderIdentity {
    let b = r.film.pixel_bounds();
    RenderIdentity {
        mlt_version: env!("CARGO_PKG_VERSION").to_string(),
        scene: req.scene_id.label.clone(),
        scene_hash: req.scene_id.hash.clone(),
        integrator: r.integrator.name().to_string(),
        max_depth: r.max_depth,
        spp: r.spp as u64,
        seed: req.seed,
        resolution: r.film.full_resolution(),
        pixel_bounds: [b.min.x, b.min.y, b.max.x, b.max.y],
        filter: format!("{:?}", r.film.filter()),
        film_scale: r.film.scale(),
        sampler: r.sampler.kind().name().to_string(),
        extra: serde_json::Value::Null,
    }
}

/// Renders `scene` as `req` asks: builds the film, sampler and integrator and runs it.
pub fn render(
    scene: &Scene,
    req: &RenderRequest,
    stop: &AtomicBool,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> crate::error::Result<RenderOutput> {
    render_full(scene, req, stop, progress, &mut |_| {}, &mut |_, _| {})
}

/// [`render`], calling `on_pass` after every completed pass (for checkpoints).
pub fn render_with(
    scene: &Scene,
    req: &RenderRequest,
    stop: &AtomicBool,
    progress: &(dyn Fn(u64, u64) + Sync),
    on_pass: &mut dyn FnMut(&PassReport),
) -> crate::error::Result<RenderOutput> {
    render_full(scene, req, stop, progress, on_pass, &mut |_, _| {})
}

/// [`render`], calling `preview(image, work_done)` about every `req.preview_every` seconds
/// (work: pixel samples or mutations). Sample integrators with a time budget render in time
/// slices of that length (the union of slices is the same render as one, sample indices
/// continuing); chain integrators preview between the driver's rounds.
pub fn render_with_preview(
    scene: &Scene,
    req: &RenderRequest,
    stop: &AtomicBool,
    progress: &(dyn Fn(u64, u64) + Sync),
    preview: &mut dyn FnMut(&crate::film::image::Image, u64),
) -> crate::error::Result<RenderOutput> {
    render_full(scene, req, stop, progress, &mut |_| {}, preview)
}

/// [`render`] with both observers: `on_pass` after every completed pass of a sample integrator
/// (checkpoints; not called while previews slice a time budget), `preview` as in
/// [`render_with_preview`].
pub fn render_full(
    scene: &Scene,
    req: &RenderRequest,
    stop: &AtomicBool,
    progress: &(dyn Fn(u64, u64) + Sync),
    on_pass: &mut dyn FnMut(&PassReport),
    preview: &mut dyn FnMut(&crate::film::image::Image, u64),
) -> crate::error::Result<RenderOutput> {
    use crate::error::Error;
    // On a pool of thousands of threads a render looks like a hang (`crate::threads`).
    crate::threads::check_threads(rayon::current_num_threads())?;
    let resolved = resolve(scene, req)?;
    let identity = render_identity(&resolved, req);
    let Resolved {
        integrator,
        max_depth,
        film,
        sampler,
        spp,
    } = resolved;
    let shard = match req.shard {
        Some((i, n)) => Shard::new(i, n).map_err(|e| Error::msg(e.to_string()))?,
        None => Shard::WHOLE,
    };
    if integrator.is_chain() {
        let r = ChainRequest {
            integrator,
            max_depth,
            film,
            spp,
            identity,
            shard,
        };
        return render_chains(scene, req, r, stop, progress, on_pass, preview);
    }
    if shard.count > 1 && req.time.is_some() {
        return Err(Error::msg(
            "--shard splits a sample budget (--spp) and cannot be combined with --time",
        ));
    }
    let (begin, end) = shard.range(spp as u64);
    if begin == end {
        return Err(Error::msg(format!(
            "shard {shard} gets no samples: {} shards for {spp} samples per pixel (use at most {spp} shards)",
            shard.count
        )));
    }
    let mut prior = RenderStats::default();
    let mut done0 = 0u64;
    if let Some(cp) = &req.resume {
        cp.check_resumable(&identity, shard)
            .map_err(|e| Error::msg(e.to_string()))?;
        let range = cp.header.samples.ok_or_else(|| {
            Error::msg(format!(
                "{} holds no sample range: not a path/BDPT checkpoint",
                cp.label()
            ))
        })?;
        if range.begin != begin || (req.time.is_none() && range.end != Some(end)) {
            return Err(Error::msg(format!(
                "{} holds samples from {} to {} (a {}), this render asks for samples [{begin}, {end})",
                cp.label(),
                range.begin,
                range.end.map_or("a time budget".to_string(), |e| e.to_string()),
                if range.end.is_some() {
                    "sample budget"
                } else {
                    "time budget: resume it with --time"
                }
            )));
        }
        film.add_accumulators(&cp.pixels)
            .map_err(|e| Error::msg(format!("{}: {e}", cp.label())))?;
        prior = cp.header.stats.clone();
        done0 = range.done;
    }
    let time = req.time.map(|t| t - prior.elapsed_seconds);
    let todo = (end - begin).saturating_sub(done0);
    let nothing_to_do = match time {
        Some(t) => t <= 0.0,
        None => todo == 0,
    };
    let opts = RenderOptions {
        spp: todo.min(u32::MAX as u64) as u32,
        time,
        first_sample: begin + done0,
        // `--spp` with `--time`: whichever comes first (the scene's pixelsamples do not bound
        // a timed render).
        max_spp: req.spp.map(|n| (n as u64).saturating_sub(done0)),
    };
    let samples_end = if req.time.is_some() { None } else { Some(end) };
    let combine = |st: &RenderStats| {
        let mut total = prior.clone();
        total += st;
        total.interrupted = st.interrupted;
        total
    };
    let mut hook = |film: &Film, st: &RenderStats| {
        let total = combine(st);
        on_pass(&PassReport {
            film,
            shard,
            samples: Some(SampleRange {
                begin,
                end: samples_end,
                done: done0 + st.spp,
            }),
            stats: &total,
            identity: &identity,
            chains: None,
        });
    };
    // Previews go to the caller and, when asked, to `preview_path`.
    let mut preview_to_path = |img: &crate::film::image::Image, work: u64| {
        if let Some(path) = &req.preview_path {
            let _ = crate::film::io::write_image(path, img);
        }
        preview(img, work);
    };
    let preview: &mut dyn FnMut(&crate::film::image::Image, u64) = &mut preview_to_path;
    let (st, integrator_stats, splat_scale) = match integrator {
        IntegratorKind::Path => {
            // Media, or surfaces that only delimit them, need the volumetric path tracer; the
            // plain one keeps its speed on every other scene.
            let volumetric = scene.needs_volumetric_path();
            macro_rules! run {
                ($pt:expr) => {
                    run_samples(
                        scene,
                        &$pt,
                        &sampler,
                        &film,
                        &opts,
                        req,
                        nothing_to_do,
                        stop,
                        progress,
                        preview,
                        &mut hook,
                    )
                };
            }
            let st = if volumetric {
                run!(volpath::VolPathIntegrator::new(max_depth))
            } else {
                run!(path::PathIntegrator::new(max_depth))
            };
            let mut stats = serde_json::json!({ "max_depth": max_depth, "sampler": sampler.kind().name() });
            if volumetric {
                stats["volumetric"] = serde_json::Value::Bool(true);
            }
            (st, stats, None)
        }
        IntegratorKind::Bdpt => {
            let mut bd = bdpt::BdptIntegrator::new(max_depth);
            bd.light = bdpt::LightSplats::of(&film);
            if req.bdpt_strategies.is_some() {
                bd.strategy_images = Some(std::sync::Arc::new(bdpt::StrategyImages::new(
                    &film,
                    (max_depth as usize).min(6),
                )));
            }
            let st = run_samples(
                scene,
                &bd,
                &sampler,
                &film,
                &opts,
                req,
                nothing_to_do,
                stop,
                progress,
                preview,
                &mut hook,
            );
            if let (Some(dir), Some(images)) = (&req.bdpt_strategies, &bd.strategy_images) {
                images.write(dir, st.spp)?;
            }
            (
                st,
                serde_json::json!({ "max_depth": max_depth, "sampler": sampler.kind().name(), "mis": "power" }),
                None,
            )
        }
        IntegratorKind::Mlt | IntegratorKind::Pssmlt | IntegratorKind::Mmlt => {
            unreachable!("the chain integrators are rendered by render_chains")
        }
    };
    let stats = combine(&st);
    // Splats (light tracing) are sums over all samples: divide by the samples per pixel
    // (samples taken over pixels: exact for an interrupted render too; chain integrators:
    // b · pixels / mutations).
    let image = film.image(splat_scale.unwrap_or_else(|| stats.splat_scale(film.pixel_bounds().area() as u64)));
    Ok(RenderOutput {
        film,
        image,
        stats,
        integrator,
        max_depth,
        integrator_stats,
        shard,
        samples: Some(SampleRange {
            begin,
            end: samples_end,
            done: done0 + st.spp,
        }),
        identity,
        chains: None,
    })
}

/// Runs a sample integrator for [`render_full`]: nothing when nothing is left to do, time
/// slices when previews are asked with a time budget, else passes reported to `on_pass`.
#[allow(clippy::too_many_arguments)]
fn run_samples<I: SampleIntegrator>(
    scene: &Scene,
    integrator: &I,
    sampler: &Sampler,
    film: &Film,
    opts: &RenderOptions,
    req: &RenderRequest,
    nothing_to_do: bool,
    stop: &AtomicBool,
    progress: &(dyn Fn(u64, u64) + Sync),
    preview: &mut dyn FnMut(&crate::film::image::Image, u64),
    on_pass: &mut dyn FnMut(&Film, &RenderStats),
) -> RenderStats {
    if nothing_to_do {
        RenderStats::default()
    } else if req.preview_every.is_some() && opts.time.is_some() {
        render_sliced(
            scene,
            integrator,
            sampler,
            film,
            opts,
            req.preview_every,
            stop,
            progress,
            preview,
        )
    } else {
        render_samples_with(
            scene, integrator, sampler, film, opts, req.passes, stop, progress, on_pass,
        )
    }
}

/// [`render_samples`] in time slices of `every` seconds when both a time budget and `every` are
/// given, calling `preview(image, samples_done)` after each slice; otherwise one call.
#[allow(clippy::too_many_arguments)]
fn render_sliced<I: SampleIntegrator>(
    scene: &Scene,
    integrator: &I,
    sampler: &Sampler,
    film: &Film,
    opts: &RenderOptions,
    every: Option<f64>,
    stop: &AtomicBool,
    progress: &(dyn Fn(u64, u64) + Sync),
    preview: &mut dyn FnMut(&crate::film::image::Image, u64),
) -> RenderStats {
    let (Some(budget), Some(every)) = (opts.time, every) else {
        return render_samples(scene, integrator, sampler, film, opts, stop, progress);
    };
    let start = Instant::now();
    let mut total = RenderStats::default();
    let mut depth_total: Vec<f64> = Vec::new();
    let mut tile_bad = 0;
    loop {
        let elapsed = start.elapsed().as_secs_f64();
        let remaining = budget - elapsed;
        // A slice renders at least one whole pass: stop when less than half a pass's time is
        // left, so that the budget is kept to within half a pass as one call would keep it.
        let pass_time = if total.spp > 0 { elapsed / total.spp as f64 } else { 0.0 };
        if remaining <= 0.5 * pass_time || remaining <= 0.0 {
            break;
        }
        if opts.max_spp.is_some_and(|m| total.spp >= m) {
            break;
        }
        let slice = RenderOptions {
            time: Some(every.min(remaining)),
            first_sample: opts.first_sample + total.spp,
            max_spp: opts.max_spp.map(|m| m - total.spp),
            ..opts.clone()
        };
        let st = render_samples(scene, integrator, sampler, film, &slice, stop, progress);
        total.spp += st.spp;
        total.samples += st.samples;
        total.rays += st.rays;
        total.intersect_rays += st.intersect_rays;
        total.shadow_rays += st.shadow_rays;
        total.interrupted |= st.interrupted;
        let room = MAX_BAD_SAMPLE_NOTES - total.nan_or_inf_examples.len().min(MAX_BAD_SAMPLE_NOTES);
        total
            .nan_or_inf_examples
            .extend(st.nan_or_inf_examples.into_iter().take(room));
        tile_bad += st.nan_or_inf_samples - film.nan_or_inf_samples();
        if depth_total.len() < st.depth_share.len() {
            depth_total.resize(st.depth_share.len(), 0.0);
        }
        for (t, d) in depth_total.iter_mut().zip(&st.depth_share) {
            *t += d * st.samples as f64;
        }
        if st.interrupted || st.spp == 0 {
            break;
        }
        if start.elapsed().as_secs_f64() < budget {
            preview(&film.image(1.0 / total.spp as f64), total.samples);
        }
    }
    let sum: f64 = depth_total.iter().sum();
    total.depth_share = depth_total
        .iter()
        .map(|d| if sum > 0.0 { d / sum } else { 0.0 })
        .collect();
    total.nan_or_inf_samples = tile_bad + film.nan_or_inf_samples();
    total.elapsed_seconds = start.elapsed().as_secs_f64();
    total
}

/// The scene's sampler, with `spp` samples per pixel when the user overrides the count (for
/// `stratified`, the most square `xsamples × ysamples` factorisation of it).
pub fn make_sampler(s: &crate::scene::SceneSettings, spp: Option<u32>, seed: u64, film: &Film) -> Sampler {
    use crate::sampler::SamplerKind;
    let mut cfg = s.sampler_config.clone();
    if let Some(spp) = spp {
        cfg.pixel_samples = spp as u64;
        if cfg.kind == SamplerKind::Stratified && cfg.x_samples * cfg.y_samples != spp {
            let mut x = (spp as f64).sqrt() as u32;
            while x > 1 && spp % x != 0 {
                x -= 1;
            }
            cfg.x_samples = x.max(1);
            cfg.y_samples = spp / cfg.x_samples.max(1);
        }
    }
    let b = film.sample_bounds();
    Sampler::new(&cfg, b.min, b.max, seed)
}
