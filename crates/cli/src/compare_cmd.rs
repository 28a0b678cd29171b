//! `mlt compare SCENE --reference REF --integrators path,bdpt,pssmlt,mmlt --time S`: equal-time
//! comparison of integrators against a reference, K independent seeds each.
//!
//! Writes into the output folder, for each integrator `NAME`: `NAME_runK.exr` / `.png` (every
//! run's image), `NAME_relmse.png` (the per-pixel relMSE averaged over the runs, false colour on
//! a log scale from 1e-4 to 10), and for all of them `convergence.png` (relMSE against time,
//! log-log, mean over runs of the snapshots taken every S / `--snapshots` seconds) and
//! `table.md` / `table.json` (work done, relMSE mean ± std over runs, RMSE, mean luminance
//! against the reference's, acceptance rates), `reference.png`, and `report.html`, one page
//! with all of it that opens from the folder (relative links, no scripts or outside files). The relMSE and RMSE figures are those of
//! `mlt diff` (the same [`render::film::compare::compare`], on the images as written).

use crate::render_cmd::load;
use crate::tutorial::plots::{init_fonts, BLUE_C, GREEN_C, ORANGE_C, PURPLE_C, RED_C};
use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use plotters::prelude::*;
use render::film::compare::{compare, CompareOptions, RELMSE_EPSILON};
use render::film::image::Image;
use render::run::{render_with_preview, IntegratorKind, RenderOutput, RenderRequest};
use render::scene::LoadOptions;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// Arguments of `mlt compare`.
#[derive(Args, Debug)]
pub struct CompareArgs {
    /// A pbrt-v3 scene file; without it, the built-in scene (a room lit through a door ajar).
    pub scene: Option<PathBuf>,
    /// Reference image (.pfm, .exr); without it a long BDPT render is made first.
    #[arg(long)]
    pub reference: Option<PathBuf>,
    /// Comma-separated integrators to compare.
    #[arg(long, value_delimiter = ',', default_value = "path,bdpt,pssmlt,mmlt")]
    pub integrators: Vec<String>,
    /// Wall-clock budget of every run, seconds.
    #[arg(long)]
    pub time: f64,
    /// Independent runs (seeds) per integrator.
    #[arg(long, default_value_t = 3)]
    pub runs: usize,
    /// Output folder.
    #[arg(short = 'o', long = "output", default_value = "compare")]
    pub output: PathBuf,
    /// Film resolution WxH (default: the reference's size, else the scene's).
    #[arg(long, value_parser = crate::render_cmd::parse_resolution)]
    pub resolution: Option<(u32, u32)>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Seed of the first run (run k uses seed + k).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Maximum path depth (default: the scene's maxdepth).
    #[arg(long = "max-depth")]
    pub max_depth: Option<u32>,
    /// Snapshots per run for the convergence plot.
    #[arg(long, default_value_t = 8)]
    pub snapshots: u32,
    /// Seconds of the BDPT reference made when --reference is not given (default 10 × --time).
    #[arg(long = "reference-time")]
    pub reference_time: Option<f64>,
    /// Metropolis chain settings (as `mlt render`'s).
    #[command(flatten)]
    pub chain: crate::render_cmd::ChainArgs,
    /// No progress messages (warnings are still printed: see --no-warnings).
    #[arg(long, short = 'q')]
    pub quiet: bool,
    /// Do not print warnings (about the scene).
    #[arg(long = "no-warnings")]
    pub no_warnings: bool,
}

/// One run's figures.
#[derive(Clone, Debug, serde::Serialize)]
struct RunResult {
    seed: u64,
    /// Pixel samples or mutations.
    /// Samples (sample integrators) or the chains' mutations (Metropolis integrators; for
    /// `mlt` without its Monte Carlo pass's samples).
    work: u64,
    /// Wall time of the run, the whole render (how much of `--time` it really used).
    elapsed_seconds: f64,
    /// Metropolis integrators: whether the chains made any mutation (`false`: the image is the
    /// bootstrap's estimate, or what came before the chains).
    chains_started: Option<bool>,
    relmse: f64,
    rmse: f64,
    luminance: f64,
    /// Large- and small-step acceptance (Metropolis integrators).
    large_step_acceptance: Option<f64>,
    small_step_acceptance: Option<f64>,
    /// Acceptance over all proposals (Metropolis integrators; for `mlt` over all its
    /// mutation types).
    acceptance: Option<f64>,
    /// (seconds since the run started, relMSE) at each snapshot and at the end.
    convergence: Vec<(f64, f64)>,
    image: String,
}

/// One integrator's summary over the runs.
#[derive(Clone, Debug, serde::Serialize)]
struct Summary {
    integrator: String,
    work_unit: &'static str,
    work_mean: f64,
    relmse_mean: f64,
    relmse_std: f64,
    rmse_mean: f64,
    /// Mean wall time of a run (the budget is `--time`; this shows how well it was kept).
    seconds_mean: f64,
    luminance_mean: f64,
    luminance_ratio: f64,
    large_step_acceptance: Option<f64>,
    small_step_acceptance: Option<f64>,
    acceptance: Option<f64>,
    /// Runs whose chains did not start (Metropolis integrators).
    runs_without_chains: usize,
    runs: Vec<RunResult>,
}

fn mean_std(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let m = xs.iter().sum::<f64>() / n;
    let v = if xs.len() > 1 {
        xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    (m, v.sqrt())
}

/// The chains' mutations of a Metropolis render (its stats' count; `mlt`'s excludes the
/// Monte Carlo pass's samples), else `None`.
fn chain_mutations(out: &RenderOutput) -> Option<u64> {
    match out.integrator {
        IntegratorKind::Mlt => out.integrator_stats["total_mutations"].as_u64(),
        IntegratorKind::Pssmlt | IntegratorKind::Mmlt => out.integrator_stats["mutations"].as_u64(),
        IntegratorKind::Path | IntegratorKind::Bdpt => None,
    }
}

/// `mlt compare`.
pub fn run(args: &CompareArgs) -> Result<()> {
    // The integrators, parsed once.
    let kinds: Vec<IntegratorKind> = args
        .integrators
        .iter()
        .map(|name| name.parse::<IntegratorKind>())
        .collect::<Result<_, _>>()?;
    if !(args.time > 0.0 && args.time.is_finite()) {
        bail!("--time must be a positive number of seconds");
    }
    if args.runs == 0 {
        bail!("--runs must be at least 1");
    }
    // The output folder before anything is rendered (created if needed, and writable).
    crate::outputs::check_output_folder("-o", &args.output)?;
    let reference = match &args.reference {
        Some(p) => Some(render::film::io::read_image(p).with_context(|| format!("reading {}", p.display()))?),
        None => None,
    };
    let resolution = args
        .resolution
        .or(reference.as_ref().map(|r| (r.width as u32, r.height as u32)));
    let scene = load(
        args.scene.as_deref(),
        &LoadOptions {
            resolution,
            ..Default::default()
        },
    )?;
    let warnings = crate::warnings::Warnings {
        enabled: !args.no_warnings,
    };
    for w in &scene.warnings {
        warnings.warn(w);
    }
    let pool = crate::render_cmd::thread_pool(args.threads)?;
    let say = |m: String| {
        if !args.quiet {
            eprintln!("{m}");
        }
    };
    let base_request = args.chain.for_scene(args.scene.as_deref()).apply(RenderRequest {
        max_depth: args.max_depth,
        ..Default::default()
    });
    let reference = match reference {
        Some(r) => {
            let (w, h) = scene.settings.resolution;
            if (r.width, r.height) != (w as usize, h as usize) {
                bail!(
                    "the reference is {}x{} but the render is {w}x{h} (pass --resolution {}x{})",
                    r.width,
                    r.height,
                    r.width,
                    r.height
                );
            }
            r
        }
        None => {
            let t = args.reference_time.unwrap_or(10.0 * args.time);
            eprintln!("no --reference given: rendering a BDPT reference for {t} s first (seed 1000003)");
            let req = RenderRequest {
                integrator: Some(IntegratorKind::Bdpt),
                time: Some(t),
                seed: 1_000_003,
                ..base_request.clone()
            };
            let out = pool
                .install(|| render_with_preview(&scene, &req, &AtomicBool::new(false), &|_, _| {}, &mut |_, _| {}))?;
            let path = args.output.join("reference.exr");
            render::film::io::write_image(&path, &out.image)?;
            eprintln!(
                "reference: BDPT, {} spp in {:.1} s -> {}",
                out.stats.spp,
                out.stats.elapsed_seconds,
                path.display()
            );
            out.image
        }
    };
    let opts = CompareOptions {
        block: None,
        ..Default::default()
    };
    let mut summaries = Vec::new();
    for (&kind, name) in kinds.iter().zip(&args.integrators) {
        let work_unit = if kind.is_chain() { "mutations" } else { "samples" };
        let mut runs = Vec::new();
        let mut relmse_sum: Option<Vec<f64>> = None;
        for k in 0..args.runs {
            let seed = args.seed + k as u64;
            let req = RenderRequest {
                integrator: Some(kind),
                // The time alone decides, for every integrator.
                time: Some(args.time),
                seed,
                preview_every: Some(args.time / args.snapshots.max(1) as f64),
                ..base_request.clone()
            };
            let mut convergence = Vec::new();
            let start = Instant::now();
            let out = pool.install(|| {
                render_with_preview(&scene, &req, &AtomicBool::new(false), &|_, _| {}, &mut |img, _| {
                    if let Ok(c) = compare(img, &reference, &opts) {
                        convergence.push((start.elapsed().as_secs_f64(), c.relmse));
                    }
                })
            })?;
            let stem = format!("{name}_run{k}");
            let exr = args.output.join(format!("{stem}.exr"));
            render::film::io::write_image(&exr, &out.image)?;
            render::film::io::write_image(args.output.join(format!("{stem}.png")), &out.image)?;
            // The figures of `mlt diff` on the image as written.
            let written = render::film::io::read_image(&exr)?;
            let c = compare(&written, &reference, &opts)?;
            convergence.push((start.elapsed().as_secs_f64(), c.relmse));
            let elapsed = start.elapsed().as_secs_f64();
            let acc = |kind: &str| out.integrator_stats.get(kind).and_then(|v| v["acceptance"].as_f64());
            let work = chain_mutations(&out).unwrap_or(out.stats.samples);
            let chains_started = kind
                .is_chain()
                .then_some(out.stats.chains_not_started.is_none() && work > 0);
            let flag = match (chains_started, &out.stats.chains_not_started) {
                (Some(false), Some(why)) => format!(" — CHAINS DID NOT START: {why}"),
                (Some(false), None) => " — CHAINS DID NOT START".to_string(),
                _ => String::new(),
            };
            say(format!(
                "{name} run {k}: {work} {work_unit} in {elapsed:.1} s, relMSE {:.5}, RMSE {:.5}{flag}",
                c.relmse, c.rmse
            ));
            let map = relmse_map(&written, &reference);
            match &mut relmse_sum {
                Some(s) => s.iter_mut().zip(&map).for_each(|(a, b)| *a += b),
                None => relmse_sum = Some(map),
            }
            runs.push(RunResult {
                seed,
                work,
                elapsed_seconds: elapsed,
                chains_started,
                relmse: c.relmse,
                rmse: c.rmse,
                luminance: c.luminance,
                large_step_acceptance: acc("large_steps"),
                small_step_acceptance: acc("small_steps"),
                acceptance: overall_acceptance(&out.integrator_stats),
                convergence,
                image: exr.file_name().unwrap().to_string_lossy().into_owned(),
            });
        }
        if let Some(mut s) = relmse_sum {
            s.iter_mut().for_each(|v| *v /= args.runs as f64);
            write_relmse_png(
                &args.output.join(format!("{name}_relmse.png")),
                &s,
                reference.width,
                reference.height,
            )?;
        }
        let col = |f: fn(&RunResult) -> f64| runs.iter().map(f).collect::<Vec<_>>();
        let (relmse_mean, relmse_std) = mean_std(&col(|r| r.relmse));
        let luminance_mean = mean_std(&col(|r| r.luminance)).0;
        let opt_mean = |f: fn(&RunResult) -> Option<f64>| {
            let v: Vec<f64> = runs.iter().filter_map(f).collect();
            (!v.is_empty()).then(|| mean_std(&v).0)
        };
        summaries.push(Summary {
            integrator: name.clone(),
            work_unit,
            runs_without_chains: runs.iter().filter(|r| r.chains_started == Some(false)).count(),
            work_mean: mean_std(&col(|r| r.work as f64)).0,
            relmse_mean,
            relmse_std,
            rmse_mean: mean_std(&col(|r| r.rmse)).0,
            seconds_mean: mean_std(&col(|r| r.elapsed_seconds)).0,
            luminance_mean,
            luminance_ratio: luminance_mean / reference.mean_luminance(),
            large_step_acceptance: opt_mean(|r| r.large_step_acceptance),
            small_step_acceptance: opt_mean(|r| r.small_step_acceptance),
            acceptance: opt_mean(|r| r.acceptance),
            runs,
        });
    }
    let reference_luminance = reference.mean_luminance();
    write_tables(args, &scene.name, &summaries, reference_luminance)?;
    write_convergence_plot(&args.output.join("convergence.png"), &scene.name, args.time, &summaries)?;
    render::film::io::write_image(args.output.join("reference.png"), &reference)?;
    write_report(args, &scene.name, &summaries, (reference.width, reference.height))?;
    say(format!("wrote {}", args.output.display()));
    Ok(())
}

/// Accepted over proposed, over every kind of proposal a Metropolis integrator's `--stats`
/// counts: PSSMLT's and MMLT's `large_steps` / `small_steps`, Veach MLT's `mutations` (one entry
/// per mutation type). `None` for the other integrators.
fn overall_acceptance(stats: &serde_json::Value) -> Option<f64> {
    let counts: Vec<&serde_json::Value> = match stats.get("mutations").and_then(|m| m.as_object()) {
        Some(m) => m.values().collect(),
        None => ["large_steps", "small_steps"]
            .iter()
            .filter_map(|k| stats.get(*k))
            .collect(),
    };
    let sum = |key: &str| counts.iter().filter_map(|c| c[key].as_u64()).sum::<u64>();
    let (proposed, accepted) = (sum("proposed"), sum("accepted"));
    (proposed > 0).then(|| accepted as f64 / proposed as f64)
}

/// Per-pixel relMSE, averaged over channels: `(a − b)² / (b² + ε)` as in `mlt diff`.
fn relmse_map(a: &Image, b: &Image) -> Vec<f64> {
    a.pixels
        .iter()
        .zip(&b.pixels)
        .map(|(p, q)| {
            let (p, q) = (p.to_array(), q.to_array());
            (0..3)
                .map(|c| {
                    let d = p[c] as f64 - q[c] as f64;
                    d * d / (q[c] as f64 * q[c] as f64 + RELMSE_EPSILON)
                })
                .sum::<f64>()
                / 3.0
        })
        .collect()
}

fn de<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow!("plotting failed: {e:?}")
}

/// A perceptually ordered colour map (dark blue → purple → orange → yellow) at `t ∈ [0, 1]`.
fn colour(t: f64) -> RGBColor {
    const STOPS: [(f64, [f64; 3]); 5] = [
        (0.0, [0.0, 0.0, 0.02]),
        (0.25, [0.23, 0.06, 0.43]),
        (0.5, [0.73, 0.21, 0.33]),
        (0.75, [0.98, 0.55, 0.04]),
        (1.0, [0.99, 1.0, 0.64]),
    ];
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 1.0 };
    let i = STOPS.iter().rposition(|s| s.0 <= t).unwrap_or(0).min(STOPS.len() - 2);
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let f = (t - a.0) / (b.0 - a.0);
    let c = |k: usize| ((a.1[k] + (b.1[k] - a.1[k]) * f) * 255.0).round() as u8;
    RGBColor(c(0), c(1), c(2))
}

/// Log-scale range of the relMSE maps.
const MAP_RANGE: (f64, f64) = (1e-4, 10.0);

/// Writes a false-colour relMSE map with a labelled colour bar beneath.
fn write_relmse_png(path: &Path, values: &[f64], w: usize, h: usize) -> Result<()> {
    init_fonts()?;
    let bar = 40u32;
    // Small images are enlarged by an integer factor (each pixel a square) to be legible.
    let zoom = (320 / w.max(1)).clamp(1, 16);
    let (zw, zh) = ((w * zoom) as u32, (h * zoom) as u32);
    let width = zw.max(260);
    let root = BitMapBackend::new(path, (width, zh + bar)).into_drawing_area();
    root.fill(&WHITE).map_err(de)?;
    let (lo, hi) = (MAP_RANGE.0.log10(), MAP_RANGE.1.log10());
    let t = |v: f64| (v.max(1e-30).log10() - lo) / (hi - lo);
    for y in 0..h * zoom {
        for x in 0..w * zoom {
            root.draw_pixel((x as i32, y as i32), &colour(t(values[(y / zoom) * w + x / zoom])))
                .map_err(de)?;
        }
    }
    let y0 = zh as i32 + 4;
    let bw = width as i32 - 20;
    for x in 0..bw {
        let c = colour(x as f64 / (bw - 1).max(1) as f64);
        root.draw(&Rectangle::new([(10 + x, y0), (11 + x, y0 + 12)], c.filled()))
            .map_err(de)?;
    }
    let style = ("sans-serif", 12).into_font().color(&BLACK);
    for (i, label) in ["1e-4", "1e-3", "1e-2", "1e-1", "1", "10"].iter().enumerate() {
        let x = 10 + (i as f64 / 5.0 * (bw - 1) as f64) as i32 - 8;
        root.draw(&Text::new(label.to_string(), (x.max(0), y0 + 14), style.clone()))
            .map_err(de)?;
    }
    root.present().map_err(de)?;
    Ok(())
}

fn write_tables(args: &CompareArgs, scene: &str, s: &[Summary], reference_luminance: f64) -> Result<()> {
    let mut md = format!(
        "Equal-time comparison on {scene}: {} s per run, {} run(s) per integrator (seeds {}..{}), \
         reference mean luminance {reference_luminance:.6}.\n\n\
         | integrator | samples or mutations | seconds | relMSE (mean ± std) | RMSE | mean luminance (ratio to reference) | large-step acceptance | small-step acceptance | acceptance (all proposals) |\n\
         |---|---|---|---|---|---|---|---|---|\n",
        args.time,
        args.runs,
        args.seed,
        args.seed + args.runs as u64 - 1
    );
    for x in s {
        md += &format!("| {} |\n", row_cells(x).join(" | "));
    }
    md += "\nrelMSE = mean over pixels and channels of (a − b)² / (b² + 0.01), as `mlt diff`; \
           the relMSE maps (`*_relmse.png`) show it per pixel, averaged over runs, on a log \
           scale from 1e-4 (black) to 10 (yellow). seconds: mean wall time of a run, bootstrap \
           and (mlt) its Monte Carlo pass included.\n";
    std::fs::write(args.output.join("table.md"), md)?;
    let json = serde_json::json!({
        "scene": scene,
        "time": args.time,
        "runs": args.runs,
        "reference_luminance": reference_luminance,
        "integrators": s,
    });
    std::fs::write(
        args.output.join("table.json"),
        serde_json::to_string_pretty(&json)? + "\n",
    )?;
    Ok(())
}

/// relMSE against time, log-log: per integrator the mean over runs of the i-th snapshot.
fn write_convergence_plot(path: &Path, scene: &str, time: f64, s: &[Summary]) -> Result<()> {
    init_fonts()?;
    let colours = [BLUE_C, ORANGE_C, GREEN_C, RED_C, PURPLE_C];
    let curves: Vec<Vec<(f64, f64)>> = s
        .iter()
        .map(|x| {
            let n = x.runs.iter().map(|r| r.convergence.len()).min().unwrap_or(0);
            (0..n)
                .map(|i| {
                    let k = x.runs.len() as f64;
                    let t = x.runs.iter().map(|r| r.convergence[i].0).sum::<f64>() / k;
                    let e = x.runs.iter().map(|r| r.convergence[i].1).sum::<f64>() / k;
                    (t, e)
                })
                .filter(|&(t, e)| t > 0.0 && e > 0.0 && e.is_finite())
                .collect()
        })
        .collect();
    let all: Vec<(f64, f64)> = curves.iter().flatten().copied().collect();
    let (mut e_lo, mut e_hi) = all
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), &(_, e)| (lo.min(e), hi.max(e)));
    if !(e_lo.is_finite() && e_hi > 0.0) {
        (e_lo, e_hi) = (1e-3, 1.0);
    }
    let t_lo = all.iter().map(|p| p.0).fold(f64::INFINITY, f64::min).min(time / 10.0);
    let t_hi = all.iter().map(|p| p.0).fold(time, f64::max);
    let root = BitMapBackend::new(path, (800, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(de)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("{scene}: relMSE against time"), ("sans-serif", 22))
        .margin(14)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(
            (t_lo.max(1e-3) * 0.8..t_hi * 1.15).log_scale(),
            (e_lo * 0.7..e_hi * 1.4).log_scale(),
        )
        .map_err(de)?;
    chart
        .configure_mesh()
        .x_desc("seconds (log)")
        .y_desc("relMSE (log)")
        .y_label_formatter(&|v| format!("{v:.1e}"))
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 16))
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(BLACK.mix(0.08))
        .draw()
        .map_err(de)?;
    for (i, (x, pts)) in s.iter().zip(&curves).enumerate() {
        let c = colours[i % colours.len()];
        chart
            .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
            .map_err(de)?
            .label(x.integrator.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 3, c.filled())))
            .map_err(de)?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.5))
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(de)?;
    root.present().map_err(de)?;
    Ok(())
}

/// The cells of one integrator's row of the results table (markdown and report.html alike).
fn row_cells(x: &Summary) -> Vec<String> {
    let pct = |v: Option<f64>| v.map_or("–".to_string(), |a| format!("{:.1} %", 100.0 * a));
    let flag = match x.runs_without_chains {
        0 => String::new(),
        n => format!(" (chains did not start in {n} of {} runs)", x.runs.len()),
    };
    vec![
        x.integrator.clone(),
        format!("{:.3e} {}{flag}", x.work_mean, x.work_unit),
        format!("{:.1}", x.seconds_mean),
        format!("{:.5} ± {:.5}", x.relmse_mean, x.relmse_std),
        format!("{:.5}", x.rmse_mean),
        format!("{:.6} ({:.4})", x.luminance_mean, x.luminance_ratio),
        pct(x.large_step_acceptance),
        pct(x.small_step_acceptance),
        pct(x.acceptance),
    ]
}

/// Text for HTML: `&`, `<`, `>` and `"` escaped.
fn html(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// `report.html`: the table, the convergence plot, the reference and, per integrator, the first
/// run's image and the relMSE map, with links to every run's files. Every file it names is in
/// the output folder, by a relative link, so the page opens from the folder without a server.
fn write_report(args: &CompareArgs, scene: &str, s: &[Summary], (w, h): (usize, usize)) -> Result<()> {
    // Small renders are shown enlarged, pixels as squares.
    let shown_width = (w * (320 / w.max(1)).clamp(1, 16)).max(w);
    let img = |file: &str, alt: &str| {
        format!(
            "<img src=\"{}\" alt=\"{}\" width=\"{shown_width}\" class=\"render\">",
            html(file),
            html(alt)
        )
    };
    let mut page = format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <title>mlt compare: {title}</title>\n<style>\n\
         body {{ font-family: sans-serif; margin: 2em; color: #222; }}\n\
         table {{ border-collapse: collapse; }}\n\
         th, td {{ border: 1px solid #bbb; padding: 0.3em 0.6em; text-align: right; }}\n\
         th:first-child, td:first-child {{ text-align: left; }}\n\
         figure {{ display: inline-block; margin: 0 1em 1em 0; vertical-align: top; }}\n\
         img.render {{ image-rendering: pixelated; }}\n\
         </style>\n</head>\n<body>\n\
         <h1>Equal-time comparison: {title}</h1>\n\
         <p>{time} s per run, {runs} run(s) per integrator (seeds {s0}..{s1}), {w}×{h} pixels. \
         relMSE is the mean over pixels and channels of (a − b)² / (b² + 0.01) against the \
         reference, as <code>mlt diff</code>; the maps show it per pixel, averaged over the runs, \
         on a log scale from 1e-4 (black) to 10 (yellow).</p>\n",
        title = html(scene),
        time = args.time,
        runs = args.runs,
        s0 = args.seed,
        s1 = args.seed + args.runs as u64 - 1,
    );
    page += "<h2>Results</h2>\n<table>\n<tr><th>integrator</th><th>samples or mutations</th>\
             <th>seconds</th><th>relMSE (mean ± std)</th><th>RMSE</th>\
             <th>mean luminance (ratio to reference)</th><th>large-step acceptance</th>\
             <th>small-step acceptance</th><th>acceptance (all proposals)</th></tr>\n";
    for x in s {
        let mut cells = row_cells(x);
        cells[0] = html(&cells[0]);
        page += &format!("<tr><td>{}</td></tr>\n", cells.join("</td><td>"));
    }
    page += "</table>\n<p>The same as <a href=\"table.md\">table.md</a> and \
             <a href=\"table.json\">table.json</a> (with every run's figures).</p>\n\
             <h2>Convergence</h2>\n\
             <p><img src=\"convergence.png\" alt=\"relMSE against time, log-log\"></p>\n\
             <h2>Images</h2>\n";
    let reference_file = match &args.reference {
        Some(p) => format!("reference: {}", html(&p.display().to_string())),
        None => "reference (BDPT): <a href=\"reference.exr\">reference.exr</a>".to_string(),
    };
    page += &format!(
        "<figure>{}<figcaption>{reference_file}</figcaption></figure>\n",
        img("reference.png", "reference")
    );
    for x in s {
        let name = &x.integrator;
        let runs: Vec<String> = x
            .runs
            .iter()
            .enumerate()
            .map(|(k, r)| {
                let stem = format!("{name}_run{k}");
                format!(
                    "run {k} (seed {}): <a href=\"{}\">PNG</a>, <a href=\"{}\">EXR</a>",
                    r.seed,
                    html(&format!("{stem}.png")),
                    html(&r.image)
                )
            })
            .collect();
        page += &format!(
            "<h3>{n}</h3>\n<figure>{}<figcaption>{n}, run 0</figcaption></figure>\n\
             <figure><img src=\"{}\" alt=\"{n} relMSE map\"><figcaption>{n}: relMSE per pixel \
             (mean over runs)</figcaption></figure>\n<p>{}</p>\n",
            img(&format!("{name}_run0.png"), &format!("{name}, run 0")),
            html(&format!("{name}_relmse.png")),
            runs.join("; "),
            n = html(name),
        );
    }
    page += "</body>\n</html>\n";
    let path = args.output.join("report.html");
    std::fs::write(&path, page).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}
