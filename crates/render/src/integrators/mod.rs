//! Light-transport integrators and the machinery that drives them over the image.
//!
//! Sample-based integrators (path tracing, BDPT) implement [`SampleIntegrator`]: given a camera
//! ray and a sampler positioned at one pixel sample, return the radiance estimate (and record
//! splats for light-tracing strategies). [`render_samples`] runs them over tiles in parallel,
//! passes of whole samples per pixel, deterministically: every pixel sample draws from the
//! sampler at (seed, pixel, sample index), tiles are merged in a fixed order, so the same seed
//! gives the same image bit for bit whatever the thread count.

pub mod bdpt;
pub mod kind;
pub mod mlt;
pub mod mmlt;
pub mod path;
pub mod pssmlt;
pub mod volpath;

use crate::film::partial::{ChainsInfo, PartialFilm, PartialHeader, RenderIdentity, SampleRange, SceneId, Shard};
use crate::film::{Film, PixelAccumulator, PixelBounds};
use crate::geometry::Vec2;
use crate::sampler::Sampler;
use crate::scene::{LocalRayCount, RayCounter, Scene, MAX_PIXEL_SAMPLES};
use crate::spectrum::Rgb;
use crate::chain::checkpoint::{ChainJob, ChainResume, ChainSnapshot};
pub use kind::IntegratorKind;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Per-thread state an integrator may use while computing one tile.
#[derive(Default)]
pub struct TileContext {
    /// Per-(s, t) images for `--bdpt-strategies` (shared by all tiles; atomic splats).
    pub strategies: Option<std::sync::Arc<crate::integrators::bdpt::StrategyImages>>,
    /// Rays traced.
    pub rays: LocalRayCount,
    /// Splats (raster position, value) recorded by light-tracing strategies, applied to the
    /// film after the tile, in tile order.
    pub splats: Vec<(Vec2, Rgb)>,
    /// Samples whose value was NaN, infinite or negative (not added).
    pub bad_samples: u64,
    /// Descriptions of the first [`MAX_BAD_SAMPLE_NOTES`] of them (pixel, sample, path).
    pub bad_sample_notes: Vec<String>,
    /// Luminance contributed by paths of each depth (number of scattering vertices).
    pub depth_luminance: Vec<f64>,
    /// Scratch subpaths reused from sample to sample (BDPT).
    pub camera_path: Vec<crate::path::Vertex>,
    /// Scratch subpaths reused from sample to sample (BDPT).
    pub light_path: Vec<crate::path::Vertex>,
}

/// An integrator that estimates the radiance of one camera ray at a time.
pub trait SampleIntegrator: Sync {
    /// The estimate for the camera ray through `p_film`; the sampler is positioned at the pixel
    /// sample and has already given the camera dimensions.
    fn li(
        &self,
        scene: &Scene,
        ray: crate::geometry::Ray,
        p_film: Vec2,
        sampler: &mut Sampler,
        ctx: &mut TileContext,
    ) -> Rgb;

    /// The per-strategy images to fill, if the integrator keeps them (BDPT's debug output).
    fn strategy_images(&self) -> Option<std::sync::Arc<bdpt::StrategyImages>> {
        None
    }
}

/// How long to render and with what.
#[derive(Clone, Debug)]
pub struct RenderOptions {
    /// Samples per pixel (when no time budget is given, or as the pass budget).
    pub spp: u32,
    /// Wall-clock budget in seconds: whole passes until it is spent.
    pub time: Option<f64>,
    /// First sample index (shards render disjoint ranges). The seed lives in the sampler.
    pub first_sample: u64,
    /// With a time budget: also stop after this many samples per pixel (whichever comes
    /// first); `None`: the time alone decides.
    pub max_spp: Option<u64>,
}

pub use crate::stats::{RenderStats, MAX_BAD_SAMPLE_NOTES};

/// How [`render_samples_with`] splits a render into passes. By default a sample budget runs in
/// one pass and a time budget in passes of about 1 s.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PassPlan {
    /// Samples per pixel of every pass.
    pub spp: Option<u32>,
    /// Otherwise, grow passes to about this many seconds each (for checkpoints).
    pub seconds: Option<f64>,
}


/// [`RenderStats::chains_not_started`] of a chain render that made `mutations` mutations
/// (resumed ones included) with normalisation `b`.
fn chains_not_started(mutations: u64, from_bootstrap: bool, b: f64, interrupted: bool) -> Option<String> {
    if mutations > 0 || !(b > 0.0) && !interrupted {
        return None;
    }
    let why = if interrupted {
        "the render was interrupted before the chains started"
    } else {
        "the time budget ended before the chains could run"
    };
    Some(if from_bootstrap {
        format!("{why}: the image is the bootstrap's unbiased estimate (noisy)")
    } else {
        format!("{why}: the image holds what was rendered before them")
    })
}


impl TileContext {
    /// Counts a NaN, infinite or negative sample (which the caller drops) and, for the first
    /// few, keeps `describe()` (the path: strategy, depth, value); the pixel and sample index
    /// are prepended by [`render_samples`].
    #[cold]
    pub fn record_bad_sample(&mut self, describe: impl FnOnce() -> String) {
        self.bad_samples += 1;
        if self.bad_sample_notes.len() < MAX_BAD_SAMPLE_NOTES {
            self.bad_sample_notes.push(describe());
        }
    }

    /// Records that a path of `depth` scattering vertices contributed `v`.
    #[inline]
    pub fn record_depth(&mut self, depth: usize, v: Rgb) {
        if self.depth_luminance.len() <= depth {
            self.depth_luminance.resize(depth + 1, 0.0);
        }
        self.depth_luminance[depth] += v.luminance() as f64;
    }
}

fn tiles(bounds: PixelBounds, size: i32) -> Vec<PixelBounds> {
    let mut out = Vec::new();
    let mut y = bounds.min.y;
    while y < bounds.max.y {
        let mut x = bounds.min.x;
        while x < bounds.max.x {
            out.push(PixelBounds::new(
                x,
                y,
                (x + size).min(bounds.max.x),
                (y + size).min(bounds.max.y),
            ));
            x += size;
        }
        y += size;
    }
    out
}

/// The samples per pixel of the next pass of a fixed-count render, after `done` of `total`:
/// one, then growing by an eighth of what is done, so that an interruption (which keeps the
/// tiles finished in the pass it cuts short) leaves every pixel within 1/8 (or one sample) of
/// the same count, and a render of N samples takes about 8 ln N passes. Depends only on the
/// counts, so images stay bit-for-bit reproducible.
fn next_pass_spp(done: u64, total: u64) -> u64 {
    (done / 8).max(1).min(total.saturating_sub(done))
}

/// Renders with a sample integrator into `film`. `progress(done, total)` is called after each
/// tile (in units of pixel samples; total is 0 for time-budgeted renders).
///
/// `stop` interrupts: every worker checks it before each sample, so the render returns within
/// one sample's time of it being set. A render of a fixed sample count keeps the tiles of the
/// interrupted pass that were finished (their pixels have one pass more, which the
/// filter-weight normalisation of the film accounts for) and discards the tile being computed;
/// a time-budgeted one discards the interrupted pass (see [`render_samples_with`]).
/// [`RenderStats::samples`] counts exactly the samples kept, so that splats normalised by it
/// ([`render`]) stay unbiased; [`RenderStats::spp`] is the number of whole passes.
pub fn render_samples<I: SampleIntegrator>(
    scene: &Scene,
    integrator: &I,
    sampler: &Sampler,
    film: &Film,
    opts: &RenderOptions,
    stop: &AtomicBool,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> RenderStats {
    render_samples_with(
        scene,
        integrator,
        sampler,
        film,
        opts,
        PassPlan::default(),
        stop,
        progress,
        &mut |_, _| {},
    )
}

/// One tile's result of a pass: its film tile, its context (splats, counts) and its pixels.
type TileResult = (crate::film::FilmTile, TileContext, u64);

/// What the merged passes add up to.
#[derive(Default)]
struct PassTotals {
    stats: RenderStats,
    depth_total: Vec<f64>,
    /// Samples per pixel merged.
    spp_done: u64,
    /// Pixel samples merged.
    samples_kept: u64,
}

impl PassTotals {
    /// Merges a pass's tiles (`spp` samples per pixel each) into `film`, in tile order: their
    /// pixel sums, then their splats, then their counts. A complete pass counts towards
    /// `spp_done`.
    fn merge(&mut self, film: &Film, results: Vec<TileResult>, spp: u64, complete: bool) {
        for (ft, ctx, tile_pixels) in results {
            self.samples_kept += tile_pixels * spp;
            film.merge_tile(ft);
            for (p, v) in ctx.splats {
                film.add_splat(p, v);
            }
            self.stats.nan_or_inf_samples += ctx.bad_samples;
            let room = MAX_BAD_SAMPLE_NOTES - self.stats.nan_or_inf_examples.len().min(MAX_BAD_SAMPLE_NOTES);
            self.stats
                .nan_or_inf_examples
                .extend(ctx.bad_sample_notes.into_iter().take(room));
            if self.depth_total.len() < ctx.depth_luminance.len() {
                self.depth_total.resize(ctx.depth_luminance.len(), 0.0);
            }
            for (t, d) in self.depth_total.iter_mut().zip(&ctx.depth_luminance) {
                *t += d;
            }
        }
        if complete {
            self.spp_done += spp;
        }
    }

    /// The statistics of the render so far.
    fn report(&self, counter: &RayCounter, film: &Film, start: Instant) -> RenderStats {
        let mut stats = self.stats.clone();
        let sum: f64 = self.depth_total.iter().sum();
        stats.depth_share = self
            .depth_total
            .iter()
            .map(|d| if sum > 0.0 { d / sum } else { 0.0 })
            .collect();
        stats.spp = self.spp_done;
        stats.samples = self.samples_kept;
        stats.intersect_rays = counter.intersect.load(Ordering::Relaxed);
        stats.shadow_rays = counter.occluded.load(Ordering::Relaxed);
        stats.rays = stats.intersect_rays + stats.shadow_rays;
        stats.nan_or_inf_samples += film.nan_or_inf_samples();
        stats.elapsed_seconds = start.elapsed().as_secs_f64();
        stats
    }
}

/// [`render_samples`], calling `on_pass(film, stats so far)` after every completed pass (from
/// the calling thread, once the pass is merged: the film then holds exactly `stats.spp`
/// samples per pixel from `opts.first_sample`, the state a checkpoint stores). With the
/// default [`PassPlan`] a pass is merged while the next one renders, so `on_pass` comes one
/// pass late and the ray counts it sees may include the pass being rendered; with a plan set
/// (checkpoints) each pass is merged and reported before the next one starts.
///
/// When the render runs in several passes (a time budget, or a [`PassPlan`] set), a
/// pass cut short by `stop` is discarded, so that the film always holds whole passes; a
/// single-pass render keeps the tiles it finished.
#[allow(clippy::too_many_arguments)]
pub fn render_samples_with<I: SampleIntegrator>(
    scene: &Scene,
    integrator: &I,
    sampler: &Sampler,
    film: &Film,
    opts: &RenderOptions,
    passes: PassPlan,
    stop: &AtomicBool,
    progress: &(dyn Fn(u64, u64) + Sync),
    on_pass: &mut dyn FnMut(&Film, &RenderStats),
) -> RenderStats {
    let start = Instant::now();
    let counter = RayCounter::default();
    let tile_list = tiles(film.pixel_bounds(), 16);
    let pixels: u64 = film.pixel_bounds().area() as u64;
    let total_spp = opts.spp.max(1) as u64;
    let total = if opts.time.is_some() { 0 } else { pixels * total_spp };
    let done = std::sync::atomic::AtomicU64::new(0);
    let mut totals = PassTotals::default();
    let multi_pass = opts.time.is_some() || passes != PassPlan::default();
    let timed_passes = opts.time.is_some() || passes.seconds.is_some();
    let target_pass_seconds = passes.seconds.unwrap_or(1.0);
    let mut pass_spp: u64 = match (passes.spp, timed_passes) {
        (Some(n), _) => n.max(1) as u64,
        (None, true) => 1,
        (None, false) => next_pass_spp(0, total_spp),
    };
    if opts.time.is_none() {
        pass_spp = pass_spp.min(total_spp);
    }
    // With a time budget, a sample cap as well: whichever comes first.
    let cap = opts.time.and(opts.max_spp).map(|m| m.max(1));
    if let Some(m) = cap {
        pass_spp = pass_spp.min(m);
    }
    // A complete pass whose tiles are merged into the film while the next pass renders (the
    // merge, splats included, is serial: in tile order, so that the film's sums do not depend
    // on the threads), with its samples per pixel. Only without a pass plan: `on_pass` then
    // comes a pass late, and a checkpoint writer (which sets a plan) wants it on time, and a
    // stop it sets to interrupt the next pass.
    let pipelined = passes == PassPlan::default();
    let mut pending: Option<(Vec<TileResult>, u64)> = None;
    loop {
        let pass_start = Instant::now();
        let pending_spp = pending.as_ref().map_or(0, |p| p.1);
        let s0 = opts.first_sample + totals.spp_done + pending_spp;
        let s1 = s0 + pass_spp;
        let merging = pending.take();
        let render_pass = || -> Vec<TileResult> {
            tile_list
                .par_iter()
                .filter_map(|tb| {
                    if stop.load(Ordering::Relaxed) {
                        return None;
                    }
                    let mut ctx = TileContext {
                        strategies: integrator.strategy_images(),
                        ..Default::default()
                    };
                    let mut ft = film.tile(*tb);
                    let mut s = sampler.clone();
                    for y in tb.min.y..tb.max.y {
                        for x in tb.min.x..tb.max.x {
                            for i in s0..s1 {
                                if stop.load(Ordering::Relaxed) {
                                    ctx.rays.flush(&counter);
                                    return None;
                                }
                                s.start_pixel_sample((x, y), i);
                                let p_film = Vec2::new(x as f32, y as f32) + s.get_pixel_2d();
                                let _time = s.get_1d();
                                let u_lens = s.get_2d();
                                let ray = scene.camera.generate_ray(p_film, u_lens);
                                let noted = ctx.bad_sample_notes.len();
                                let l = integrator.li(scene, ray, p_film, &mut s, &mut ctx);
                                for n in &mut ctx.bad_sample_notes[noted..] {
                                    *n = format!("pixel ({x}, {y}) sample {i}: {n}");
                                }
                                ft.add_sample(p_film, l, 1.0);
                            }
                        }
                    }
                    ctx.rays.flush(&counter);
                    // The scratch subpaths are not needed until the merge.
                    ctx.camera_path = Vec::new();
                    ctx.light_path = Vec::new();
                    let n =
                        done.fetch_add(tb.area() as u64 * pass_spp, Ordering::Relaxed) + tb.area() as u64 * pass_spp;
                    progress(n, total);
                    Some((ft, ctx, tb.area() as u64))
                })
                .collect()
        };
        let (results, merged) = rayon::join(render_pass, || {
            merging.map(|(results, spp)| totals.merge(film, results, spp, true))
        });
        if merged.is_some() {
            on_pass(film, &totals.report(&counter, film, start));
        }
        let pass_complete = results.len() == tile_list.len();
        if !pass_complete {
            // Several passes (a time budget, a pass plan for checkpoints): the film keeps
            // whole passes only, so that it holds exactly `spp_done` samples per pixel. One
            // pass of a fixed sample count: the finished tiles are kept, and the samples they
            // hold normalise the splats (`RenderStats::splat_scale`).
            // The first pass of a time budget, cut short before any pass was kept, keeps its
            // tiles too (without a checkpoint plan): an image is never empty.
            let nothing_kept = totals.spp_done == 0 && passes == PassPlan::default();
            if !multi_pass || nothing_kept {
                totals.merge(film, results, pass_spp, false);
            }
            totals.stats.interrupted = true;
            break;
        }
        let rendered = totals.spp_done + pass_spp;
        let elapsed = start.elapsed().as_secs_f64();
        let pass_time = pass_start.elapsed().as_secs_f64() / pass_spp as f64;
        let remaining = match opts.time {
            _ if stop.load(Ordering::Relaxed) => {
                totals.stats.interrupted = true;
                None
            }
            None if rendered >= total_spp => None,
            None => Some(f64::INFINITY),
            Some(_) if cap.is_some_and(|m| rendered >= m) => None,
            Some(budget) if budget - elapsed < pass_time => None,
            Some(budget) => Some(budget - elapsed),
        };
        let last = remaining.is_none();
        if pipelined && !last {
            pending = Some((results, pass_spp));
        } else {
            totals.merge(film, results, pass_spp, true);
            on_pass(film, &totals.report(&counter, film, start));
        }
        let Some(remaining) = remaining else { break };
        pass_spp = match (passes.spp, timed_passes) {
            (Some(n), _) => n.max(1) as u64,
            // Grow passes to about `target_pass_seconds` each (whole samples per pixel) while
            // fitting the budget.
            (None, true) => {
                ((target_pass_seconds.min(remaining) / pass_time.max(1e-9)).floor() as u64).clamp(1, 1 << 20)
            }
            (None, false) => next_pass_spp(rendered, total_spp),
        };
        if opts.time.is_none() {
            pass_spp = pass_spp.min(total_spp - rendered);
        }
        if let Some(m) = cap {
            pass_spp = pass_spp.min(m - rendered);
        }
    }
    totals.report(&counter, film, start)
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
    /// mutations get weight 0: [`mlt::MltSettings::set_weights`]).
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

/// Only the path tracer renders participating media so far: any other integrator refuses a
/// scene with media before rendering (never an image without its media).
pub fn check_media_support(scene: &Scene, integrator: IntegratorKind) -> crate::error::Result<()> {
    if !scene.has_media() || integrator == IntegratorKind::Path {
        return Ok(());
    }
    Err(crate::error::Error::msg(format!(
        "{}: the scene has participating media (MakeNamedMedium), which only the path tracer \
         supports so far: render it with --integrator path (or volpath), not {integrator}",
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
        let mut total = crate::film::partial::merge_stats(&[prior.clone(), st.clone()]);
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

/// What [`render_full`] resolved for a Metropolis render.
struct ChainRequest {
    integrator: IntegratorKind,
    max_depth: u32,
    film: Film,
    spp: u32,
    identity: RenderIdentity,
    shard: Shard,
}

/// The partial-film side of a Metropolis render: its shard, the checkpoint it continues (with
/// that checkpoint's statistics) and where checkpoints go.
struct ChainPlumbing<'a> {
    shard: Shard,
    identity: &'a RenderIdentity,
    resume: Option<&'a PartialFilm>,
    prior: RenderStats,
    start: Instant,
    on_pass: &'a mut dyn FnMut(&PassReport),
}

impl ChainPlumbing<'_> {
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
        let mut total = crate::film::partial::merge_stats(&[self.prior.clone(), new.clone()]);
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
            identity: self.identity,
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

/// [`render_full`] for the Metropolis integrators: checks the shard and the checkpoint to
/// continue, puts the checkpoint's chain splats in the film, and runs the integrator.
fn render_chains(
    scene: &Scene,
    req: &RenderRequest,
    r: ChainRequest,
    stop: &AtomicBool,
    progress: &(dyn Fn(u64, u64) + Sync),
    on_pass: &mut dyn FnMut(&PassReport),
    preview: &mut dyn FnMut(&crate::film::image::Image, u64),
) -> crate::error::Result<RenderOutput> {
    use crate::error::Error;
    let ChainRequest {
        integrator,
        max_depth,
        film,
        spp,
        mut identity,
        shard,
    } = r;
    let is_mlt = integrator == IntegratorKind::Mlt;
    let mlt_defaults = mlt::MltSettings::new(max_depth, scene.settings.resolution);
    let chains = match (req.chains, is_mlt) {
        (Some(c), _) => c.max(1),
        (None, true) => mlt_defaults.chains,
        (None, false) => DEFAULT_CHAINS,
    };
    // MLT's Monte Carlo pass is sharded like a sample integrator: its samples per pixel are
    // what the shards' sample ranges must cover.
    if is_mlt {
        identity.spp = req.direct_spp.unwrap_or(mlt_defaults.direct_spp) as u64;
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
        "two_stage": is_mlt && req.two_stage.unwrap_or(mlt_defaults.two_stage.is_some()),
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
        cp.check_resumable(&identity, shard)
            .map_err(|e| Error::msg(e.to_string()))?;
        if cp.header.chains.is_none() && !(is_mlt && cp.header.samples.is_some()) {
            return Err(Error::msg(format!(
                "{} holds no chains: not a checkpoint of the {integrator} integrator",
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
            film.add_accumulators(&splats)
                .map_err(|e| Error::msg(format!("{}: {e}", cp.label())))?;
        }
    }
    let mut plumbing = ChainPlumbing {
        shard,
        identity: &identity,
        resume,
        prior: resume.map(|cp| cp.header.stats.clone()).unwrap_or_default(),
        start: Instant::now(),
        on_pass,
    };
    if is_mlt {
        return render_mlt_request(scene, req, max_depth, film, &mut plumbing, stop, progress, preview);
    }
    let settings = pssmlt::PrimarySettings {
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
    let mut preview_to_path = |img: &crate::film::image::Image, work: u64| {
        if let Some(path) = &req.preview_path {
            let _ = crate::film::io::write_image(path, img);
        }
        preview(img, work);
    };
    let resumed = chain_resume(resume);
    let mut report = |snap: &ChainSnapshot| plumbing.report(snap.film, snap);
    let mut job = ChainJob {
        shard,
        resume: resumed,
        on_round: req.checkpoints.then_some(&mut report as &mut dyn FnMut(&ChainSnapshot)),
        keep_state: req.checkpoints,
    };
    let mut bd = bdpt::BdptIntegrator::new(max_depth);
    bd.light = bdpt::LightSplats::of(&film);
    let pssmlt = integrator == IntegratorKind::Pssmlt;
    let result = if pssmlt {
        pssmlt::render_pssmlt(
            scene,
            &bd,
            &film,
            &settings,
            &mut job,
            stop,
            progress,
            &mut preview_to_path,
        )
    } else {
        mmlt::render_mmlt(
            scene,
            max_depth,
            &film,
            &settings,
            &mut job,
            stop,
            progress,
            &mut preview_to_path,
        )
    };
    let run = result.map_err(|e| plumbing.resume_error(e))?;
    let integrator_stats = if pssmlt {
        pssmlt::stats_json(&run, &settings, max_depth)
    } else {
        mmlt::stats_json(&run, &settings, max_depth)
    };
    let pixels = film.pixel_bounds().area() as u64;
    let new = RenderStats {
        samples: run.run.mutations.saturating_sub(plumbing.prior_mutations()),
        rays: run.rays.0 + run.rays.1,
        intersect_rays: run.rays.0,
        shadow_rays: run.rays.1,
        elapsed_seconds: run.elapsed_seconds,
        nan_or_inf_samples: run.run.bad_samples + run.bad_samples + film.nan_or_inf_samples(),
        interrupted: run.run.interrupted,
        chains_not_started: chains_not_started(
            run.run.mutations,
            run.bootstrap_image.is_some(),
            run.b,
            run.run.interrupted,
        ),
        ..Default::default()
    };
    let mut stats = plumbing.total_stats(&new);
    stats.spp = run.run.mutations / pixels.max(1);
    let image = run.image(&film);
    Ok(RenderOutput {
        chains: Some(ChainOutput {
            splats: chain_splats(&film),
            info: run.info,
            state: run.chain_state,
        }),
        film,
        image,
        stats,
        integrator,
        max_depth,
        integrator_stats,
        shard,
        samples: None,
        identity,
    })
}

/// [`render_chains`] for `mlt`: the Monte Carlo pass and the chains (into `film`), their
/// images summed.
#[allow(clippy::too_many_arguments)]
fn render_mlt_request(
    scene: &Scene,
    req: &RenderRequest,
    max_depth: u32,
    film: Film,
    plumbing: &mut ChainPlumbing,
    stop: &AtomicBool,
    progress: &(dyn Fn(u64, u64) + Sync),
    image_preview: &mut dyn FnMut(&crate::film::image::Image, u64),
) -> crate::error::Result<RenderOutput> {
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
    if let Some(l) = scene.lights.iter().position(|l| l.is_delta_direction()) {
        // Paths from a distant light are not chain states yet (their x₀ is a direction that a
        // mutation would have to re-derive from x₁): the bootstrap's b would count them and
        // the chains could not hold them, so their share of the image would go elsewhere.
        return Err(crate::error::Error::msg(format!(
            "--integrator mlt does not support distant lights yet (light {l} of the scene is one): use bdpt, pssmlt or mmlt"
        )));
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
    if let Some(cp) = plumbing.resume {
        // The Monte Carlo pass's sums; its sample range must be this shard's.
        let (begin, end) = plumbing.shard.range(settings.direct_spp as u64);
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
        direct_film
            .add_accumulators(&cp.pixels)
            .map_err(|e| crate::error::Error::msg(format!("{}: {e}", cp.label())))?;
    }
    let start = std::time::Instant::now();
    // The preview is the Monte Carlo pass's image plus the chains' so far.
    let mut direct_image: Option<crate::film::image::Image> = None;
    let mut preview = |f: &Film, scale: f64| {
        let d = direct_image.get_or_insert_with(|| direct_film.image(1.0 / settings.direct_spp.max(1) as f64));
        let img = add_images(d, &f.image(scale));
        if let Some(path) = &req.preview_path {
            let _ = crate::film::io::write_image(path, &img);
        }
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
        chains_not_started: chains_not_started(stats.mutations, stats.image_from_bootstrap, stats.b, stats.interrupted),
    };
    let render_stats = plumbing.total_stats(&new);
    let integrator_stats = serde_json::json!({
        "max_depth": max_depth,
        "b": stats.b,
        "b_std_error": stats.b_std_error,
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
            "acceptance_rate": if c.proposed > 0 { c.accepted as f64 / c.proposed as f64 } else { 0.0 },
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
