//! The render driver: one request, one entry point, for every integrator.
//!
//! Dependencies run one way: `cli → run → integrators → {chain, path} → scene → film /
//! sampler`.
//!
//! * This module: [`RenderRequest`] and what it resolves to on a scene (a [`Job`]: the
//!   integrator's kind, film, sampler, identity and shard), the entry points (`render`,
//!   `render_with`, `render_with_preview`, `render_full`), the outputs ([`RenderOutput`],
//!   [`PassReport`] for checkpoints) and the observers (progress, previews written to
//!   `preview_path`).
//! * [`integrator`]: the [`Integrator`] trait every integrator implements, through which
//!   `render_full` runs it ([`IntegratorKind::integrator`] finds it).
//! * [`kind`]: [`IntegratorKind`], the integrator parsed once from its name.
//! * [`samples`]: the sample integrators (path tracing, BDPT): shards of the sample range,
//!   resuming, passes and time slices.
//! * [`metropolis`]: the Metropolis integrators (MLT, PSSMLT, MMLT): what they share before
//!   their chains run (identity, shard and checkpoint checks), each one's setup from the
//!   request, checkpoints of their chains, their output and statistics.

pub mod integrator;
pub mod kind;
pub mod metropolis;
pub mod samples;

pub use integrator::{Integrator, Job};
pub use kind::IntegratorKind;

use crate::chain::checkpoint::ChainSnapshot;
use crate::film::partial::{ChainsInfo, PartialFilm, PartialHeader, RenderIdentity, SampleRange, SceneId, Shard};
use crate::film::{Film, PixelAccumulator};
use crate::integrators::{Observers, PassPlan};
use crate::sampler::Sampler;
use crate::scene::{Scene, MAX_PIXEL_SAMPLES};
use crate::stats::RenderStats;
use std::sync::atomic::AtomicBool;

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
    /// MLT: selective mode's κ ([`crate::integrators::mlt::MltSettings::selective`]); default
    /// off.
    pub selective: Option<f64>,
    /// MLT with a time budget and neither `selective` nor `two_stage` given: choose selective
    /// MLT (κ = 1) where BDPT alone is forecast to converge in the budget
    /// ([`crate::integrators::mlt::choice`]), else the default chains. Off by default here; the
    /// command line turns it on unless told otherwise.
    pub auto_selective: bool,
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
/// PSSMLT and MMLT: samples per pixel of the Monte Carlo pass that renders the light seen
/// directly (depth 0; `--direct-spp`, 0 gives it to the chains).
pub const DEFAULT_DIRECT_SPP: u32 = 16;

/// Resolves `req` on `scene`: the integrator and the job it renders.
fn resolve<'a>(scene: &'a Scene, req: &'a RenderRequest) -> crate::error::Result<(IntegratorKind, Job<'a>)> {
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
    let shard = match req.shard {
        Some((i, n)) => Shard::new(i, n).map_err(|e| crate::error::Error::msg(e.to_string()))?,
        None => Shard::WHOLE,
    };
    let film = Film::new(s.resolution, s.crop_window, s.filter, s.film_scale);
    let sampler = make_sampler(s, req.spp, req.seed, &film);
    let max_depth = req.max_depth.unwrap_or(s.max_depth);
    let spp = sampler.samples_per_pixel().min(MAX_PIXEL_SAMPLES) as u32;
    let identity = render_identity(integrator, max_depth, &film, &sampler, spp, req);
    let job = Job {
        scene,
        req,
        max_depth,
        film,
        sampler,
        spp,
        identity,
        shard,
    };
    Ok((integrator, job))
}

/// What a render by `integrator` with that depth, film, sampler and samples per pixel, asked
/// by `req`, must share with another to be merged with it or resumed from it.
fn render_identity(
    integrator: IntegratorKind,
    max_depth: u32,
    film: &Film,
    sampler: &Sampler,
    spp: u32,
    req: &RenderRequest,
) -> RenderIdentity {
    let b = film.pixel_bounds();
    RenderIdentity {
        mlt_version: env!("CARGO_PKG_VERSION").to_string(),
        scene: req.scene_id.label.clone(),
        scene_hash: req.scene_id.hash.clone(),
        integrator: integrator.name().to_string(),
        max_depth,
        spp: spp as u64,
        seed: req.seed,
        resolution: film.full_resolution(),
        pixel_bounds: [b.min.x, b.min.y, b.max.x, b.max.y],
        filter: format!("{:?}", film.filter()),
        film_scale: film.scale(),
        sampler: sampler.kind().name().to_string(),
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
    // On a pool of thousands of threads a render looks like a hang (`crate::threads`).
    crate::threads::check_threads(rayon::current_num_threads())?;
    let (kind, job) = resolve(scene, req)?;
    // Previews go to the caller and, when asked, to `preview_path`.
    let mut preview_to_path = |img: &crate::film::image::Image, work: u64| {
        if let Some(path) = &req.preview_path {
            let _ = crate::film::io::write_image(path, img);
        }
        preview(img, work);
    };
    let obs = Observers {
        stop,
        progress,
        preview: &mut preview_to_path,
    };
    kind.integrator().render(job, obs, on_pass)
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
