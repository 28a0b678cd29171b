//! How the driver runs the sample integrators (the path tracer and BDPT, [`PathTracer`] and
//! [`Bdpt`]): the shard's sample range, the checkpoint to continue, passes (or time slices when
//! previews are asked with a time budget), and the output (`render_passes`).

use super::integrator::{Integrator, Job};
use super::{IntegratorKind, PassReport, RenderOutput};
use crate::film::partial::SampleRange;
use crate::film::Film;
use crate::integrators::{
    bdpt, path, render_samples, render_samples_with, volpath, Observers, RenderOptions, SampleIntegrator,
};
use crate::sampler::Sampler;
use crate::scene::Scene;
use crate::stats::{RenderStats, MAX_BAD_SAMPLE_NOTES};
use std::time::Instant;

/// The path tracer ([`path::PathIntegrator`]), or the one with media
/// ([`volpath::VolPathIntegrator`]) on a scene that needs it.
pub struct PathTracer;

/// Bidirectional path tracing ([`bdpt::BdptIntegrator`]).
pub struct Bdpt;

impl Integrator for PathTracer {
    fn kind(&self) -> IntegratorKind {
        IntegratorKind::Path
    }

    fn render(
        &self,
        job: Job,
        obs: Observers,
        on_pass: &mut dyn FnMut(&PassReport),
    ) -> crate::error::Result<RenderOutput> {
        let max_depth = job.max_depth;
        let mut stats = serde_json::json!({ "max_depth": max_depth, "sampler": job.sampler.kind().name() });
        // Media, or surfaces that only delimit them, need the volumetric path tracer; the
        // plain one keeps its speed on every other scene.
        if job.scene.needs_volumetric_path() {
            stats["volumetric"] = serde_json::Value::Bool(true);
            let pt = volpath::VolPathIntegrator::new(max_depth);
            render_passes(self.kind(), &pt, job, obs, on_pass, |_| Ok(stats))
        } else {
            let pt = path::PathIntegrator::new(max_depth);
            render_passes(self.kind(), &pt, job, obs, on_pass, |_| Ok(stats))
        }
    }
}

impl Integrator for Bdpt {
    fn kind(&self) -> IntegratorKind {
        IntegratorKind::Bdpt
    }

    fn render(
        &self,
        job: Job,
        obs: Observers,
        on_pass: &mut dyn FnMut(&PassReport),
    ) -> crate::error::Result<RenderOutput> {
        let max_depth = job.max_depth;
        let mut bd = bdpt::BdptIntegrator::new(max_depth);
        bd.light = bdpt::LightSplats::of(&job.film);
        let strategies = job.req.bdpt_strategies.clone();
        if strategies.is_some() {
            bd.strategy_images = Some(std::sync::Arc::new(bdpt::StrategyImages::new(
                &job.film,
                (max_depth as usize).min(6),
            )));
        }
        let stats = serde_json::json!({ "max_depth": max_depth, "sampler": job.sampler.kind().name(), "mis": "power" });
        render_passes(self.kind(), &bd, job, obs, on_pass, |st| {
            if let (Some(dir), Some(images)) = (&strategies, &bd.strategy_images) {
                images.write(dir, st.spp)?;
            }
            Ok(stats)
        })
    }
}

/// Renders `job` with the sample integrator `integrator` (of kind `kind`): checks the shard and
/// the checkpoint to continue (whose sums go into the film), runs the passes, and forms the
/// output, its integrator statistics from `finish` (given this run's statistics, before the
/// checkpoint's are added).
fn render_passes<I: SampleIntegrator>(
    kind: IntegratorKind,
    integrator: &I,
    job: Job,
    obs: Observers,
    on_pass: &mut dyn FnMut(&PassReport),
    finish: impl FnOnce(&RenderStats) -> crate::error::Result<serde_json::Value>,
) -> crate::error::Result<RenderOutput> {
    use crate::error::Error;
    let Job {
        scene,
        req,
        max_depth,
        film,
        sampler,
        spp,
        identity,
        shard,
    } = job;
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
    let st = if nothing_to_do {
        RenderStats::default()
    } else if req.preview_every.is_some() && opts.time.is_some() {
        // Previews with a time budget: time slices (not reported to `on_pass`).
        render_sliced(scene, integrator, &sampler, &film, &opts, req.preview_every, obs)
    } else {
        render_samples_with(
            scene,
            integrator,
            &sampler,
            &film,
            &opts,
            req.passes,
            obs.stop,
            obs.progress,
            &mut hook,
        )
    };
    let integrator_stats = finish(&st)?;
    let stats = combine(&st);
    // Splats (light tracing) are sums over all samples: divide by the samples per pixel
    // (samples taken over pixels: exact for an interrupted render too).
    let image = film.image(stats.splat_scale(film.pixel_bounds().area() as u64));
    Ok(RenderOutput {
        film,
        image,
        stats,
        integrator: kind,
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

/// [`render_samples`] in time slices of `every` seconds when both a time budget and `every` are
/// given, calling `obs.preview(image, samples_done)` after each slice; otherwise one call.
fn render_sliced<I: SampleIntegrator>(
    scene: &Scene,
    integrator: &I,
    sampler: &Sampler,
    film: &Film,
    opts: &RenderOptions,
    every: Option<f64>,
    obs: Observers,
) -> RenderStats {
    let Observers {
        stop,
        progress,
        preview,
    } = obs;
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
        // A slice renders at least one whole pass: stop when less than half a pass's time
        // is left, so that the budget is kept to within half a pass as one call would keep
        // it.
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
