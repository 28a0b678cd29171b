//! `mlt render`, `mlt info`: argument parsing, progress and output around the `render` library.

use crate::outputs;
use crate::partial_setup::{PartialArgs, PartialSetup};
use crate::warnings::Warnings;
use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use render::run::{IntegratorKind, PassReport, RenderRequest};
use render::scene::{load_scene, load_scene_str, AccelKind, LoadOptions, Scene};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The built-in scene, the project's own (scenes/builtin/scene.pbrt): a room lit only through
/// a door left ajar, where Veach MLT beats BDPT at equal time. Its file names the integrator
/// (`mlt`), the resolution (320x240) and the output (mlt.png).
const BUILTIN_SCENE: &str = include_str!("../../../scenes/builtin/scene.pbrt");
/// The built-in scene's name in messages and stats.
const BUILTIN_NAME: &str = "built-in door-ajar";
/// The wall-clock budget of `mlt render` without a scene, the whole render (unless --time,
/// --spp, --mpp or --shard says how long it is).
const BUILTIN_SECONDS: f64 = 10.0;
const BUILTIN_OUTPUT: &str = "mlt.png";
/// Veach MLT's two-stage mode on the built-in scene, unless --two-stage says otherwise: off.
/// Measured there at 10 s on 2 threads against a long BDPT reference (issue 18): two-stage
/// images came out 2% dark on average (5 runs) with an RMSE of 0.7-0.9, plain f* 0.4% dark
/// (9 runs, each within 4%) with an RMSE of 0.25-0.42, at about the same relMSE.
const BUILTIN_TWO_STAGE: bool = false;

/// Arguments of `mlt render`.
#[derive(Args, Debug)]
pub struct RenderArgs {
    /// A pbrt-v3 scene file. Without it, the built-in scene (scenes/builtin/scene.pbrt, part of
    /// the binary: a room lit only through a door left ajar) at 320x240 with Veach MLT (plain
    /// f*) for 10 s of wall-clock time into mlt.png; --time, --spp or --mpp replace the 10 s,
    /// and the other flags (--integrator, --resolution, -o, ...) apply as to any scene.
    pub scene: Option<PathBuf>,
    /// Output image (.exr, .pfm or .png); default: the scene's Film filename, or mlt.png.
    /// Every output (-o, --stats, --checkpoint) is checked before the render starts; if a
    /// write still fails at the end, the file goes to mlt-rescued-NAME in the working
    /// directory (or the temporary folder) and the error names it.
    #[arg(short = 'o', long = "output")]
    pub output: Option<PathBuf>,
    /// Integrator: path (path tracing), bdpt (bidirectional path tracing), mlt (Veach's
    /// Metropolis light transport), pssmlt (Kelemen's primary-sample-space MLT) or mmlt
    /// (Hachisuka's multiplexed MLT). Default: the scene's Integrator, else path.
    #[arg(long, value_name = "path|bdpt|mlt|pssmlt|mmlt")]
    pub integrator: Option<String>,
    /// Samples per pixel (default: the scene's pixelsamples).
    #[arg(long)]
    pub spp: Option<u32>,
    /// Render for this many seconds of wall-clock time: the whole render (loading the scene,
    /// a Metropolis integrator's bootstrap and pilot, which use fewer candidates when they
    /// must, and whole passes or rounds until the budget is spent). It overrides the scene's
    /// pixelsamples; with --spp or --mpp, whichever comes first ends the render.
    #[arg(long)]
    pub time: Option<f64>,
    /// Worker threads (default: one per core; at most 4 per core).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Seed of every random stream.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Maximum path depth (default: the scene's maxdepth).
    #[arg(long = "max-depth")]
    pub max_depth: Option<u32>,
    /// Film resolution WxH (keeps the camera's framing).
    #[arg(long, value_parser = parse_resolution)]
    pub resolution: Option<(u32, u32)>,
    /// Write statistics as JSON here.
    #[arg(long)]
    pub stats: Option<PathBuf>,
    /// No progress bar or summary (warnings are still printed: see --no-warnings).
    #[arg(long, short = 'q')]
    pub quiet: bool,
    /// Do not print warnings (about the scene, dropped samples, ignored flags).
    #[arg(long = "no-warnings")]
    pub no_warnings: bool,
    /// Also describe the first few NaN/Inf/negative samples (pixel, sample, path).
    #[arg(long, short = 'v')]
    pub verbose: bool,
    /// Ray-casting back-end: bvh (the default: our 4-wide BVH), cwbvh (obvhs's compressed wide
    /// BVH, the default before), embree (with the `embree` feature), brute (test every
    /// primitive; for debugging tiny scenes).
    #[arg(long, default_value = "bvh", value_parser = parse_accel)]
    pub accel: AccelKind,
    /// BDPT: write one image per (s, t) strategy, MIS-weighted and unweighted, into DIR
    /// (strategies of depth ≤ 6; for short renders).
    #[arg(long = "bdpt-strategies", value_name = "DIR")]
    pub bdpt_strategies: Option<PathBuf>,
    /// Shards, checkpoints and resuming.
    #[command(flatten)]
    pub partial: PartialArgs,
    /// Metropolis integrators: mutations per pixel (default: mlt 16, pssmlt/mmlt --spp or the
    /// scene's pixelsamples; with --time, the time decides).
    #[arg(long)]
    pub mpp: Option<u64>,
    /// Metropolis integrators: samples per pixel of the Monte Carlo pass (default 16; 0 hands
    /// all of it to the chains). MLT: direct lighting and lights seen through glass or in
    /// mirrors that are not far brighter than the image; with --time the pass gets a quarter
    /// of the budget instead (as many samples as fit), less when its paths hold under 10% of
    /// the light (at least one sample per pixel). PSSMLT, MMLT: the light seen directly
    /// (depth 0), transmittance evaluated through media; with --time at most a quarter of it.
    #[arg(long = "direct-spp")]
    pub direct_spp: Option<u32>,
    /// Metropolis integrators: write the image so far to the output path every SECONDS.
    #[arg(long = "preview-every", value_name = "SECONDS")]
    pub preview_every: Option<f64>,
    /// Show the image in the tev viewer at HOST:PORT while it renders (tev's TCP protocol, as
    /// pbrt-v4's --display-server; tev listens on 127.0.0.1:14158): after every pass, and for
    /// the Metropolis integrators every --preview-every seconds (default 1).
    #[arg(long = "display-server", value_name = "HOST:PORT")]
    pub display_server: Option<String>,
    /// Metropolis chain settings.
    #[command(flatten)]
    pub chain: ChainArgs,
}

/// The settings of Metropolis chains that `mlt render` and `mlt compare` share.
#[derive(Args, Debug, Clone, Default)]
pub struct ChainArgs {
    /// Metropolis integrators: bootstrap candidates that estimate b and seed the chains
    /// (MMLT: per depth; default 100000).
    #[arg(long)]
    pub bootstrap: Option<usize>,
    /// Metropolis integrators: number of chains (default: mlt 4096, pssmlt/mmlt 1000).
    #[arg(long)]
    pub chains: Option<usize>,
    /// PSSMLT / MMLT: probability of a large step (a fresh primary sample; default 0.3).
    #[arg(long = "large-step")]
    pub large_step: Option<f64>,
    /// PSSMLT / MMLT: standard deviation of the wrapped normal small-step kernel in primary
    /// sample space (default 0.01).
    #[arg(long)]
    pub sigma: Option<f64>,
    /// MLT: mutation selection weights, e.g. `bidirectional=1,lens_perturbation=0.5`. Only the
    /// mutations named run: the others get weight 0, and bidirectional must be named with a
    /// positive weight. Without the flag: bidirectional 0.4, lens_subpath 0.1,
    /// lens_perturbation 0.3, caustic_perturbation 0.1, multi_chain_perturbation 0.1,
    /// propagation_perturbation 0.1 (points of a path in a medium moved). Unsuitable mutations are skipped for each path; the summary prints the weights in
    /// effect.
    #[arg(long)]
    pub mutations: Option<String>,
    /// MLT: two-stage mode (thesis §11.5), on unless `--two-stage=false` (for the built-in
    /// scene, off unless `--two-stage`): a pilot pass of --bootstrap BDPT samples estimates the
    /// image's brightness in tiles of 1/32 of the image, and f* is divided by it, so dark
    /// regions get their share of mutations.
    #[arg(
        long = "two-stage",
        value_name = "BOOL",
        num_args = 0..=1,
        require_equals = true,
        default_missing_value = "true"
    )]
    pub two_stage: Option<bool>,
    /// MLT: selective Metropolis (Bitterli and Jarosz 2019): `auto` (the default), `off`, or a
    /// threshold K. With K the chains render only the paths that one BDPT sample would add more
    /// than K × the image's mean to their pixel (BDPT's fireflies), and the Monte Carlo pass, a
    /// full BDPT render, renders every other path; with --time the pass gets half of it first
    /// and the part of the rest the chains do not need. `auto`: with --time and without
    /// --two-stage, a BDPT pilot (5% of the budget) forecasts BDPT's error in the budget
    /// and the light of its rare samples above K = 1; K = 1 is chosen where both are small
    /// (BDPT alone would converge: glossy and caustic scenes lit directly), the chains over
    /// the whole image otherwise (light through an opening, glints of a tiny light seen
    /// through glass); --stats says which (`mode`, `bdpt_forecast`). Not with grid media,
    /// checkpoints or --shard (`auto` then keeps the chains over the whole image).
    #[arg(long, value_name = "auto|off|K", value_parser = parse_selective)]
    pub selective: Option<Selective>,
}

/// `--selective`'s value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Selective {
    /// Chosen from a forecast of BDPT's error ([`render::integrators::mlt::choice`]).
    Auto,
    /// The chains over the whole image.
    Off,
    /// Selective MLT with this threshold κ.
    Threshold(f64),
}

fn parse_selective(s: &str) -> std::result::Result<Selective, String> {
    match s {
        "auto" => Ok(Selective::Auto),
        "off" => Ok(Selective::Off),
        k => k
            .parse()
            .map(Selective::Threshold)
            .map_err(|_| format!("expected auto, off or a number K > 0, got \"{k}\"")),
    }
}

impl ChainArgs {
    /// These settings for `scene` (`None`: the built-in scene, whose MLT renders default to
    /// plain f*, see [`BUILTIN_TWO_STAGE`]).
    pub fn for_scene(&self, scene: Option<&Path>) -> ChainArgs {
        ChainArgs {
            two_stage: self.two_stage.or(scene.is_none().then_some(BUILTIN_TWO_STAGE)),
            ..self.clone()
        }
    }

    /// These settings in a render request.
    pub fn apply(&self, req: RenderRequest) -> RenderRequest {
        RenderRequest {
            bootstrap: self.bootstrap,
            chains: self.chains,
            large_step: self.large_step,
            sigma: self.sigma,
            mutations: self.mutations.clone(),
            two_stage: self.two_stage,
            selective: match self.selective {
                Some(Selective::Threshold(k)) => Some(k),
                _ => None,
            },
            auto_selective: matches!(self.selective, None | Some(Selective::Auto)),
            ..req
        }
    }
}

fn parse_accel(s: &str) -> std::result::Result<AccelKind, String> {
    match s {
        "bvh" => Ok(AccelKind::Bvh),
        "cwbvh" => Ok(AccelKind::Cwbvh),
        "brute" => Ok(AccelKind::BruteForce),
        #[cfg(feature = "embree")]
        "embree" => Ok(AccelKind::Embree),
        #[cfg(not(feature = "embree"))]
        "embree" => Err("this mlt was built without the `embree` feature (cargo build --features embree)".into()),
        other => Err(format!("unknown back-end \"{other}\" (bvh, cwbvh, embree, brute)")),
    }
}

pub(crate) fn parse_resolution(s: &str) -> std::result::Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WxH, got \"{s}\""))?;
    let w: u32 = w.trim().parse().map_err(|_| format!("bad width in \"{s}\""))?;
    let h: u32 = h.trim().parse().map_err(|_| format!("bad height in \"{s}\""))?;
    let max = render::scene::MAX_RESOLUTION;
    if w == 0 || h == 0 || w > max || h > max {
        return Err(format!("resolution {w}x{h} out of range (each side 1..{max})"));
    }
    let (pixels, limit) = (w as u64 * h as u64, render::scene::MAX_FILM_PIXELS);
    if pixels > limit {
        let side = (limit as f64).sqrt() as u64;
        return Err(format!(
            "resolution {w}x{h} is {pixels} pixels, more than the limit of {limit} ({side}x{side})"
        ));
    }
    Ok((w, h))
}

/// Loads the scene named on the command line, or the built-in one.
pub fn load(scene: Option<&Path>, opts: &LoadOptions) -> Result<Scene> {
    Ok(match scene {
        Some(p) => {
            if !p.exists() {
                bail!("scene file {} not found", p.display());
            }
            load_scene(p, opts)?
        }
        None => {
            let mut s = load_scene_str(BUILTIN_SCENE, Path::new("built-in/scene.pbrt"), opts)?;
            s.name = BUILTIN_NAME.to_string();
            s
        }
    })
}

/// The time budget of `mlt render` without a scene: [`BUILTIN_SECONDS`], unless --time, --spp,
/// --mpp or --shard (which splits a sample budget) says how long the render is.
fn builtin_seconds(args: &RenderArgs) -> Option<f64> {
    let told = args.time.is_some() || args.spp.is_some() || args.mpp.is_some() || args.partial.shard.is_some();
    (args.scene.is_none() && !told).then_some(BUILTIN_SECONDS)
}

/// The pool of `--threads` workers (at most [`render::threads::max_threads`]).
pub(crate) fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    render::threads::thread_pool(threads).map_err(|e| match threads {
        Some(n) => anyhow!("--threads {n}: {e}"),
        None => anyhow!(e),
    })
}

/// `-v` for Veach MLT: the classes of paths the chains spent most steps on, and the chains that
/// stood still longest (pixel and signature), from the stats' `path_classes` and `stuck`.
fn describe_chains(stats: &serde_json::Value) {
    if let Some(classes) = stats["path_classes"].as_array() {
        let top: Vec<String> = classes
            .iter()
            .take(6)
            .map(|c| {
                format!(
                    "{} {:.1}%",
                    c["signature"].as_str().unwrap_or("?"),
                    100.0 * c["share"].as_f64().unwrap_or(0.0)
                )
            })
            .collect();
        if !top.is_empty() {
            eprintln!("chains' steps by path class: {}", top.join(", "));
        }
    }
    let stuck = &stats["stuck"];
    if let Some(worst) = stuck["worst_chains"].as_array() {
        eprintln!(
            "stuck chains: {:.2}% of the steps in runs of {} or more without a move; the longest runs:",
            100.0 * stuck["share_in_long_runs"].as_f64().unwrap_or(0.0),
            stuck["long_run"]
        );
        for w in worst {
            eprintln!(
                "  chain {}: {} steps at pixel ({:.1}, {:.1}) on {}",
                w["chain"],
                w["longest_run"],
                w["pixel"][0].as_f64().unwrap_or(f64::NAN),
                w["pixel"][1].as_f64().unwrap_or(f64::NAN),
                w["signature"].as_str().unwrap_or("?")
            );
        }
    }
}

/// The mutation weights an MLT render of `scene` with `--mutations spec` uses, in
/// `MutationKind::ALL` order (as the render sets them: the defaults, or the named ones).
pub(crate) fn mlt_weights(
    scene: &Scene,
    max_depth: u32,
    spec: Option<&str>,
) -> Result<render::integrators::mlt::MutationWeights> {
    let mut s = render::integrators::mlt::MltSettings::new(max_depth, scene.settings.resolution);
    if let Some(spec) = spec {
        s.set_weights(spec).map_err(|e| anyhow!(e))?;
    }
    Ok(s.weights)
}

fn describe_weights(w: &render::integrators::mlt::MutationWeights) -> String {
    render::integrators::mlt::MutationKind::ALL
        .iter()
        .zip(w)
        .map(|(k, w)| format!("{} {w}", k.name()))
        .collect::<Vec<_>>()
        .join(", ")
}

/// `mlt render`.
pub fn run(args: &RenderArgs) -> Result<()> {
    let warnings = Warnings {
        enabled: !args.no_warnings,
    };
    // The flags first, then every output named on the command line: a mistake is reported
    // before the scene is loaded, not after hours of rendering.
    if let Some(n) = args.spp {
        if n == 0 || n as u64 > render::scene::MAX_PIXEL_SAMPLES {
            bail!("--spp must be between 1 and {}", render::scene::MAX_PIXEL_SAMPLES);
        }
    }
    if let Some(t) = args.time {
        if !(t > 0.0 && t.is_finite()) {
            bail!("--time must be a positive number of seconds");
        }
    }
    // The integrator, parsed once.
    let requested: Option<IntegratorKind> = match &args.integrator {
        Some(name) => Some(name.parse().map_err(|_| {
            anyhow!(
                "--integrator {name}: unknown integrator (known: {})",
                IntegratorKind::known()
            )
        })?),
        None => None,
    };
    let pool = thread_pool(args.threads)?;
    let output_kind = if args.partial.shard.is_some() {
        outputs::Kind::Partial
    } else {
        outputs::Kind::Image
    };
    let explicit_output = args.output.as_deref().or(if args.scene.is_none() {
        Some(Path::new(BUILTIN_OUTPUT))
    } else {
        None
    });
    let mut targets = Vec::new();
    if let Some(o) = explicit_output {
        targets.push(outputs::Target::new("-o", o, output_kind));
    }
    if let Some(p) = &args.stats {
        targets.push(outputs::Target::new("--stats", p, outputs::Kind::Json));
    }
    if let Some(p) = &args.partial.checkpoint {
        targets.push(outputs::Target::new("--checkpoint", p, outputs::Kind::Partial));
    }
    outputs::check(&targets)?;
    if let Some(dir) = &args.bdpt_strategies {
        outputs::check_output_folder("--bdpt-strategies", dir)?;
    }

    let t_load = Instant::now();
    let scene = load(
        args.scene.as_deref(),
        &LoadOptions {
            resolution: args.resolution,
            accel: args.accel,
        },
    )?;
    let load_seconds = t_load.elapsed().as_secs_f64();
    for w in &scene.warnings {
        warnings.warn(w);
    }
    let output = match explicit_output {
        Some(o) => o.to_path_buf(),
        None => {
            // The scene's Film filename, relative to the working directory as in pbrt-v3.
            let o = PathBuf::from(scene.settings.filename.as_deref().unwrap_or(BUILTIN_OUTPUT));
            targets.insert(
                0,
                outputs::Target::new("the scene's Film \"filename\"", &o, output_kind),
            );
            outputs::check(&targets)?;
            o
        }
    };
    // The scene's integrator when none is asked for (an unknown name is the render's error,
    // which names the scene's directive).
    let kind = requested.or_else(|| scene.settings.integrator.parse().ok());
    let integrator = kind.map_or_else(|| scene.settings.integrator.clone(), |k| k.name().to_string());
    let metropolis = kind.is_some_and(|k| k.is_chain());
    if args.mpp.is_some() && !metropolis {
        warnings.warn(format!(
            "--mpp is for the Metropolis integrators (mlt, pssmlt, mmlt); the {integrator} integrator ignores it"
        ));
    }
    // The built-in scene's budget, unless the flags say how long the render is.
    let budget = args.time.or(builtin_seconds(args));
    if args.preview_every.is_some() && !metropolis && budget.is_none() {
        warnings.warn(format!(
            "--preview-every needs --time with the {integrator} integrator (or a Metropolis integrator); ignored"
        ));
    }
    // The mutation weights in effect, for the summary (and a bad --mutations before the render).
    let weights = match kind {
        Some(IntegratorKind::Mlt) => Some(mlt_weights(
            &scene,
            args.max_depth.unwrap_or(scene.settings.max_depth),
            args.chain.mutations.as_deref(),
        )?),
        _ => None,
    };
    if args.chain.mutations.is_some() && weights.is_none() {
        warnings.warn(format!(
            "--mutations is for --integrator mlt; the {integrator} integrator ignores it"
        ));
    }
    // The budget is the whole render's: what loading took is spent.
    let time = budget.map(|t| (t - load_seconds).max(1e-3));
    let mut req = args.chain.for_scene(args.scene.as_deref()).apply(RenderRequest {
        integrator: requested,
        spp: args.spp,
        time,
        seed: args.seed,
        max_depth: args.max_depth,
        bdpt_strategies: args.bdpt_strategies.clone(),
        mpp: args.mpp,
        direct_spp: args.direct_spp,
        preview_every: args.preview_every,
        preview_path: args.preview_every.map(|_| output.clone()),
        ..Default::default()
    });
    let display = args.display_server.as_deref().map(|address| {
        if metropolis {
            req.preview_every = req.preview_every.or(Some(crate::tev::CHAIN_PREVIEW_SECONDS));
        }
        crate::tev::Display::connect(address, format!("{} ({})", output.display(), std::process::id()))
    });
    let source = match &args.scene {
        Some(p) => (
            p.display().to_string(),
            std::fs::read(p).with_context(|| format!("reading {}", p.display()))?,
        ),
        None => (scene.name.clone(), BUILTIN_SCENE.as_bytes().to_vec()),
    };
    let mut partial = PartialSetup::new(&args.partial, source, args.quiet, &scene, &mut req, warnings)?;
    let threads = pool.current_num_threads();
    let show = !args.quiet && std::io::stderr().is_terminal();
    let bar = if show {
        ProgressBar::new(0)
    } else {
        ProgressBar::hidden()
    };
    if show {
        bar.set_draw_target(ProgressDrawTarget::stderr());
        let template = if budget.is_some() {
            "{spinner} [{elapsed_precise}] {human_pos} samples, {rate}"
        } else {
            "[{elapsed_precise}] {wide_bar} {percent}%  ETA {eta}  {human_pos}/{human_len} samples, {rate}"
        };
        let style = ProgressStyle::with_template(template).unwrap().with_key(
            "rate",
            |state: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                let _ = write!(w, "{:.0} k samples/s", state.per_sec() / 1e3);
            },
        );
        bar.set_style(style);
    }
    let stop = crate::signals::stop_flag();
    let progress = |done: u64, total: u64| {
        if total > 0 && bar.length() != Some(total) {
            bar.set_length(total);
        }
        bar.set_position(done);
    };
    let mut on_pass = |pass: &PassReport| {
        partial.on_pass(pass);
        if let Some(d) = &display {
            d.show(
                &pass
                    .film
                    .image(pass.stats.splat_scale(pass.film.pixel_bounds().area() as u64)),
            );
        }
    };
    let mut preview = |img: &render::film::image::Image, _: u64| display.iter().for_each(|d| d.show(img));
    let out = pool.install(|| render::run::render_full(&scene, &req, stop, &progress, &mut on_pass, &mut preview))?;
    if let Some(d) = display {
        d.finish(&out.image);
    }
    bar.finish_and_clear();

    // The outputs, each on its own: a failed one does not keep the others from being written,
    // and its bytes go to a fallback file.
    let mut failures: Vec<String> = Vec::new();
    let mut write = |what: &str, path: &Path, bytes: Result<Vec<u8>, String>| -> PathBuf {
        let bytes = match bytes {
            Ok(b) => b,
            Err(e) => {
                failures.push(format!("{what} {}: {e}", path.display()));
                return path.to_path_buf();
            }
        };
        match outputs::write_or_rescue(path, &bytes) {
            Ok(()) => path.to_path_buf(),
            Err(f) => {
                failures.push(f.message(what, path));
                f.rescued.unwrap_or_else(|| path.to_path_buf())
            }
        }
    };
    if let Some(path) = &args.partial.checkpoint {
        // With the chains' state: an interrupted Metropolis render continues from it.
        let bytes = out
            .partial(true)
            .map_err(|e| e.to_string())
            .and_then(|p| render::film::partial::encode_partial(&p).map_err(|e| e.to_string()));
        write("the checkpoint", path, bytes);
    }
    let bytes = if args.partial.shard.is_some() {
        out.partial(false)
            .map_err(|e| e.to_string())
            .and_then(|p| render::film::partial::encode_partial(&p).map_err(|e| e.to_string()))
    } else {
        render::film::io::encode_image(&output, &out.image).map_err(|e| e.to_string())
    };
    let written = write(
        if args.partial.shard.is_some() {
            "the partial film"
        } else {
            "the image"
        },
        &output,
        bytes,
    );
    let st = &out.stats;
    if !args.quiet {
        eprintln!(
            "{}: {} {}x{}, {} spp, {:.2} s, {:.0} samples/s, {:.2} Mrays/s -> {}",
            scene.name,
            out.integrator,
            scene.settings.resolution.0,
            scene.settings.resolution.1,
            st.spp,
            st.elapsed_seconds,
            st.samples as f64 / st.elapsed_seconds.max(1e-9),
            st.rays as f64 / st.elapsed_seconds.max(1e-9) / 1e6,
            written.display()
        );
        if let Some(w) = &weights {
            eprintln!("mutation weights: {}", describe_weights(w));
        }
        if st.interrupted {
            let pixels = (scene.settings.resolution.0 as u64 * scene.settings.resolution.1 as u64).max(1);
            eprintln!(
                "interrupted: wrote the image of the {} samples taken ({:.2} per pixel on average)",
                st.samples,
                st.samples as f64 / pixels as f64
            );
        }
        if let Some(rss) = peak_rss_bytes() {
            eprintln!("peak memory (RSS): {:.1} MB", rss as f64 / 1e6);
        }
    }
    if let Some(why) = &st.chains_not_started {
        warnings.warn(format!("the Markov chains made no mutation: {why}"));
    }
    if st.nan_or_inf_samples > 0 {
        warnings.warn(format!(
            "{} NaN/Inf/negative samples were dropped{}",
            st.nan_or_inf_samples,
            if args.verbose {
                ":"
            } else {
                " (-v describes the first few)"
            }
        ));
    }
    if args.verbose {
        for e in &st.nan_or_inf_examples {
            eprintln!("  {e}");
        }
        describe_chains(&out.integrator_stats);
    }
    if let Some(path) = &args.stats {
        let mut json = serde_json::json!({
            "integrator": out.integrator.name(),
            "scene": scene.name,
            "resolution": [scene.settings.resolution.0, scene.settings.resolution.1],
            "threads": threads,
            "seed": args.seed,
            "max_depth": out.max_depth,
            "spp": st.spp,
            "elapsed_seconds": st.elapsed_seconds,
            "load_seconds": load_seconds,
            "samples": st.samples,
            "samples_per_second": st.samples as f64 / st.elapsed_seconds.max(1e-9),
            "rays": st.rays,
            "rays_per_second": st.rays as f64 / st.elapsed_seconds.max(1e-9),
            "intersect_rays": st.intersect_rays,
            "shadow_rays": st.shadow_rays,
            "nan_or_inf_samples": st.nan_or_inf_samples,
            "interrupted": st.interrupted,
            "chains_not_started": st.chains_not_started,
            "nan_or_inf_examples": st.nan_or_inf_examples,
            "peak_rss_bytes": peak_rss_bytes(),
            "path_depth_share": st.depth_share,
            "output": written.display().to_string(),
            "shard": out.shard.to_string(),
            "sample_range": out.samples,
            "resumed": partial.resumed(),
            out.integrator.name(): out.integrator_stats,
        });
        if let (Some(w), Some(m)) = (&weights, json.get_mut("mlt").and_then(|m| m.as_object_mut())) {
            let names = render::integrators::mlt::MutationKind::ALL
                .iter()
                .map(|k| k.name().to_string());
            m.insert(
                "mutation_weights".into(),
                names.zip(w.iter().map(|&w| serde_json::json!(w))).collect(),
            );
        }
        let bytes = serde_json::to_string_pretty(&json)
            .map(|s| (s + "\n").into_bytes())
            .map_err(|e| e.to_string());
        write("the statistics", path, bytes);
    }
    if !failures.is_empty() {
        bail!("{}", failures.join("\nerror: "));
    }
    Ok(())
}

/// The peak resident set size of this process (`VmHWM` of /proc/self/status), where the
/// system reports it (Linux); `None` elsewhere.
pub fn peak_rss_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Arguments of `mlt info`.
#[derive(Args, Debug)]
pub struct InfoArgs {
    /// A pbrt-v3 scene file; without it, the built-in scene.
    pub scene: Option<PathBuf>,
}

/// `mlt info`: what was loaded.
pub fn info(args: &InfoArgs) -> Result<()> {
    let t = Instant::now();
    let scene = load(args.scene.as_deref(), &LoadOptions::default())?;
    let s = &scene.settings;
    let mut shapes = std::collections::BTreeMap::<&str, usize>::new();
    for p in &scene.prims {
        let k = match p.shape {
            render::shape::Shape::Triangle { .. } => "triangle",
            render::shape::Shape::Sphere(_) => "sphere",
            render::shape::Shape::Disk(_) => "disk",
        };
        *shapes.entry(k).or_default() += 1;
    }
    println!("scene:        {}", scene.name);
    println!("loaded in:    {:.3} s", t.elapsed().as_secs_f64());
    println!(
        "primitives:   {} ({})",
        scene.prims.len(),
        shapes
            .iter()
            .map(|(k, v)| format!("{v} {k}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!(
        "meshes:       {} ({} triangles)",
        scene.meshes.len(),
        scene.triangle_count()
    );
    println!(
        "lights:       {} ({} area, {} infinite)",
        scene.lights.len(),
        scene
            .lights
            .iter()
            .filter(|l| matches!(l, render::light::Light::Area { .. }))
            .count(),
        scene.infinite_lights.len()
    );
    println!("materials:    {}", scene.materials.len());
    println!("camera:       {}x{}", s.resolution.0, s.resolution.1);
    println!("integrator:   {} (maxdepth {})", s.integrator, s.max_depth);
    println!(
        "sampler:      {} ({} spp)",
        s.sampler_config.kind.name(),
        s.pixel_samples
    );
    println!("filter:       {}", s.filter.name());
    println!("warnings:     {}", scene.warnings.len());
    for w in &scene.warnings {
        println!("  {w}");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: RenderArgs,
    }

    /// The default budget of `mlt render ARGV`.
    fn budget(argv: &[&str]) -> Option<f64> {
        let cli = Cli::try_parse_from(std::iter::once("render").chain(argv.iter().copied())).unwrap();
        builtin_seconds(&cli.args)
    }

    #[test]
    fn the_builtin_job_has_a_budget_unless_the_flags_say_how_long_it_is() {
        assert_eq!(budget(&[]), Some(BUILTIN_SECONDS));
        assert_eq!(
            budget(&["--integrator", "bdpt", "--resolution", "64x48", "-o", "x.pfm"]),
            Some(BUILTIN_SECONDS)
        );
        for argv in [
            &["--time", "3"][..],
            &["--spp", "4"],
            &["--mpp", "2"],
            &["--shard", "0/2"],
            &["scene.pbrt"],
        ] {
            assert_eq!(budget(argv), None, "{argv:?}");
        }
    }

    #[test]
    fn the_builtin_scene_loads_without_warnings_as_an_mlt_job() {
        let scene = load(None, &LoadOptions::default()).unwrap();
        assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
        assert_eq!(scene.settings.resolution, (320, 240));
        assert_eq!(scene.settings.integrator, "mlt");
        assert!(scene.infinite_lights.is_empty());
    }
}
