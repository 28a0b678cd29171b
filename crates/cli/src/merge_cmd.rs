//! Partial films on the command line: `mlt merge PARTIAL... -o OUT`, and the `--shard`,
//! `--checkpoint` and `--resume` side of `mlt render` ([`PartialSetup`]). The format, the
//! checks and the sums live in `render::film::partial`.

use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use render::film::partial::{read_partial, scene_hash, write_partial, PartialFilm, SceneId, Shard};
use render::integrators::{PassReport, RenderRequest};
use render::scene::Scene;
use std::path::PathBuf;
use std::time::Instant;

use crate::outputs::{self, Kind, Target};
use crate::render_cmd::{RenderArgs, Warnings};

/// Arguments of `mlt merge`.
#[derive(Args, Debug)]
pub struct MergeArgs {
    /// The partial films (.exr) written by `mlt render --shard I/N`, one per shard, any order.
    #[arg(required = true)]
    pub partials: Vec<PathBuf>,
    /// Output image (.exr, .pfm or .png).
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    /// Write merged statistics as JSON here.
    #[arg(long)]
    pub stats: Option<PathBuf>,
    /// No summary.
    #[arg(long, short = 'q')]
    pub quiet: bool,
}

/// `mlt merge`: checks that the partials are the disjoint shards of one render, sums them,
/// normalises, and writes the image (and statistics).
pub fn run(args: &MergeArgs) -> Result<()> {
    let t = Instant::now();
    let mut targets = vec![Target::new("-o", &args.output, Kind::Image)];
    if let Some(p) = &args.stats {
        targets.push(Target::new("--stats", p, Kind::Json));
    }
    outputs::check(&targets)?;
    let parts = args.partials.iter().map(read_partial).collect::<Result<Vec<_>, _>>()?;
    let merged = render::film::partial::merge(&parts)?;
    let bytes = render::film::io::encode_image(&args.output, &merged.image())?;
    outputs::write_or_rescue(&args.output, &bytes).map_err(|f| anyhow!(f.message("the image", &args.output)))?;
    let h = &merged.header;
    let st = &h.stats;
    let elapsed: Vec<f64> = parts.iter().map(|p| p.header.stats.elapsed_seconds).collect();
    let max_elapsed = elapsed.iter().cloned().fold(0.0, f64::max);
    if !args.quiet {
        eprintln!(
            "{}: {} {}x{}, {} shards, {} spp, shard times {:.2} s total, {:.2} s max -> {}",
            h.identity.scene,
            h.identity.integrator,
            h.identity.resolution.0,
            h.identity.resolution.1,
            parts.len(),
            st.spp,
            st.elapsed_seconds,
            max_elapsed,
            args.output.display()
        );
    }
    if let Some(path) = &args.stats {
        let mut order: Vec<&PartialFilm> = parts.iter().collect();
        order.sort_by_key(|p| p.header.shard.index);
        let json = serde_json::json!({
            "integrator": h.identity.integrator,
            "scene": h.identity.scene,
            "scene_hash": h.identity.scene_hash,
            "resolution": [h.identity.resolution.0, h.identity.resolution.1],
            "seed": h.identity.seed,
            "max_depth": h.identity.max_depth,
            "shards": parts.len(),
            "spp": st.spp,
            "samples": st.samples,
            "rays": st.rays,
            "intersect_rays": st.intersect_rays,
            "shadow_rays": st.shadow_rays,
            "nan_or_inf_samples": st.nan_or_inf_samples,
            "elapsed_seconds": st.elapsed_seconds,
            "elapsed_seconds_max": max_elapsed,
            "path_depth_share": st.depth_share,
            "merge_seconds": t.elapsed().as_secs_f64(),
            "output": args.output.display().to_string(),
            "per_shard": order.iter().map(|p| serde_json::json!({
                "file": p.label(),
                "shard": p.header.shard.to_string(),
                "samples": p.header.samples,
                "chains": p.header.chains,
                "elapsed_seconds": p.header.stats.elapsed_seconds,
                "spp": p.header.stats.spp,
            })).collect::<Vec<_>>(),
        });
        let bytes = (serde_json::to_string_pretty(&json)? + "\n").into_bytes();
        outputs::write_or_rescue(path, &bytes).map_err(|f| anyhow!(f.message("the statistics", path)))?;
    }
    Ok(())
}

/// What `mlt render` does about shards, checkpoints and resuming.
pub struct PartialSetup {
    checkpoint: Option<PathBuf>,
    every: f64,
    last_write: Instant,
    /// The last checkpoint write failed (warned about once until one succeeds).
    failing: bool,
    warnings: Warnings,
    /// What the resumed checkpoint had done (for the stats' `resumed`).
    resumed: Option<serde_json::Value>,
}

impl PartialSetup {
    /// Checks the flags, reads and checks the checkpoint to resume, and sets `req`'s shard,
    /// resume and pass fields. (The outputs' paths are checked by `mlt render` before.)
    pub fn new(args: &RenderArgs, scene: &Scene, req: &mut RenderRequest, warnings: Warnings) -> Result<PartialSetup> {
        let (label, source) = match &args.scene {
            Some(p) => (
                p.display().to_string(),
                std::fs::read(p).with_context(|| format!("reading {}", p.display()))?,
            ),
            None => (scene.name.clone(), crate::render_cmd::BUILTIN_SCENE.as_bytes().to_vec()),
        };
        let mut shard = match &args.shard {
            Some(s) => Some(Shard::parse(s, |k| std::env::var(k).ok())?),
            None => None,
        };
        req.scene_id = SceneId {
            hash: scene_hash(&source, scene),
            label,
        };
        let mut resumed = None;
        if let Some(path) = &args.resume {
            // The render checks that the checkpoint is of the same render and shard; the scene
            // first, since every other difference follows from another scene.
            let cp = read_partial(path)?;
            let id = &cp.header.identity;
            if id.scene_hash != req.scene_id.hash {
                bail!(
                    "cannot resume from {}: it is a checkpoint of the scene {}, and this render is of {} \
                     (another scene, or its file changed since the checkpoint)",
                    path.display(),
                    id.scene,
                    req.scene_id.label
                );
            }
            shard.get_or_insert(cp.header.shard);
            let h = &cp.header;
            resumed = Some(serde_json::json!({
                "checkpoint": path.display().to_string(),
                "spp": h.samples.as_ref().map(|r| r.done),
                "samples": h.stats.samples,
                "mutations": h.chains.as_ref().map(|c| c.mutations),
                "elapsed_seconds": h.stats.elapsed_seconds,
            }));
            if !args.quiet {
                let spp = h
                    .samples
                    .as_ref()
                    .map_or(String::new(), |r| format!("{} spp, ", r.done));
                let mutations = h
                    .chains
                    .as_ref()
                    .map_or(String::new(), |c| format!("{} mutations, ", c.mutations));
                eprintln!(
                    "resuming {}: {spp}{mutations}{} samples, {:.2} s done",
                    path.display(),
                    h.stats.samples,
                    h.stats.elapsed_seconds
                );
            }
            req.resume = Some(std::sync::Arc::new(cp));
        }
        req.shard = shard.map(|s| (s.index, s.count));
        if args.checkpoint.is_some() {
            if !(args.checkpoint_every > 0.0 && args.checkpoint_every.is_finite()) {
                bail!("--checkpoint-every must be a positive number of seconds");
            }
            // Passes short enough for the checkpoints to be on time (and at most ~1 s); the
            // Metropolis integrators report their chains between rounds.
            req.passes.seconds = Some(args.checkpoint_every.min(1.0));
            req.checkpoints = true;
        }
        Ok(PartialSetup {
            checkpoint: args.checkpoint.clone(),
            every: args.checkpoint_every,
            last_write: Instant::now(),
            failing: false,
            warnings,
            resumed,
        })
    }

    /// What the resumed checkpoint had done (`--resume`): its spp (sample integrators and
    /// MLT's Monte Carlo pass), samples, mutations (Metropolis) and seconds; `null` otherwise.
    pub fn resumed(&self) -> serde_json::Value {
        self.resumed.clone().unwrap_or(serde_json::Value::Null)
    }

    /// After each pass: writes the checkpoint when one is due. A failed write is a warning (the
    /// render goes on, and the next checkpoint tries again); the final one is written with a
    /// fallback by `mlt render`.
    pub fn on_pass(&mut self, pass: &PassReport) {
        let Some(path) = &self.checkpoint else { return };
        if self.last_write.elapsed().as_secs_f64() < self.every {
            return;
        }
        match write_partial(path, &pass.partial()) {
            Ok(()) => self.failing = false,
            Err(e) => {
                if !std::mem::replace(&mut self.failing, true) {
                    self.warnings.warn(format!(
                        "writing the checkpoint failed ({e}); the render goes on, and the next \
                         checkpoint tries again"
                    ));
                }
            }
        }
        self.last_write = Instant::now();
    }
}
