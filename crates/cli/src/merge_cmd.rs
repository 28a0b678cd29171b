//! Partial films on the command line: `mlt merge PARTIAL... -o OUT`, and the `--shard`,
//! `--checkpoint` and `--resume` side of `mlt render` ([`PartialSetup`]). The format, the
//! checks and the sums live in `render::film::partial`.

use anyhow::{bail, Context, Result};
use clap::Args;
use render::film::partial::{read_partial, scene_hash, write_partial, PartialFilm, SceneId, Shard};
use render::integrators::{PassReport, RenderOutput, RenderRequest};
use render::scene::Scene;
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::render_cmd::RenderArgs;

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
    render::film::io::ImageFormat::from_path(&args.output)?;
    let parts = args.partials.iter().map(read_partial).collect::<Result<Vec<_>, _>>()?;
    let merged = render::film::partial::merge(&parts)?;
    render::film::io::write_image(&args.output, &merged.image())
        .with_context(|| format!("writing {}", args.output.display()))?;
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
        std::fs::write(path, serde_json::to_string_pretty(&json)? + "\n")
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

/// What `mlt render` does about shards, checkpoints and resuming.
pub struct PartialSetup {
    /// Write the output as a partial film (`--shard`).
    partial_output: bool,
    checkpoint: Option<PathBuf>,
    every: f64,
    last_write: Instant,
    error: Option<String>,
    /// What the resumed checkpoint had done (for the stats' `resumed`).
    resumed: Option<serde_json::Value>,
}

impl PartialSetup {
    /// Checks the flags, reads and checks the checkpoint to resume, and sets `req`'s shard,
    /// resume and pass fields.
    pub fn new(args: &RenderArgs, scene: &Scene, req: &mut RenderRequest, output: &Path) -> Result<PartialSetup> {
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
            // The render checks that the checkpoint is of the same render and shard.
            let cp = read_partial(path)?;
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
        let partial_output = args.shard.is_some();
        let is_exr = |p: &Path| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("exr"));
        if partial_output && !is_exr(output) {
            bail!(
                "--shard writes a partial film: the output must be an .exr file, not {}",
                output.display()
            );
        }
        if let Some(cp) = &args.checkpoint {
            if !is_exr(cp) {
                bail!("--checkpoint must name an .exr file, not {}", cp.display());
            }
            if !(args.checkpoint_every > 0.0 && args.checkpoint_every.is_finite()) {
                bail!("--checkpoint-every must be a positive number of seconds");
            }
            // Passes short enough for the checkpoints to be on time (and at most ~1 s); the
            // Metropolis integrators report their chains between rounds.
            req.passes.seconds = Some(args.checkpoint_every.min(1.0));
            req.checkpoints = true;
        }
        Ok(PartialSetup {
            partial_output,
            checkpoint: args.checkpoint.clone(),
            every: args.checkpoint_every,
            last_write: Instant::now(),
            error: None,
            resumed,
        })
    }

    /// What the resumed checkpoint had done (`--resume`): its spp (sample integrators and
    /// MLT's Monte Carlo pass), samples, mutations (Metropolis) and seconds; `null` otherwise.
    pub fn resumed(&self) -> serde_json::Value {
        self.resumed.clone().unwrap_or(serde_json::Value::Null)
    }

    /// After each pass: writes the checkpoint when one is due.
    pub fn on_pass(&mut self, pass: &PassReport) {
        let Some(path) = &self.checkpoint else { return };
        if self.last_write.elapsed().as_secs_f64() < self.every || self.error.is_some() {
            return;
        }
        if let Err(e) = write_partial(path, &pass.partial()) {
            self.error = Some(e.to_string());
        }
        self.last_write = Instant::now();
    }

    /// After the render: the final checkpoint, then the output (a partial film for `--shard`,
    /// else the image).
    pub fn finish(&self, out: &RenderOutput, output: &Path) -> Result<()> {
        if let Some(e) = &self.error {
            bail!("writing the checkpoint: {e}");
        }
        if let Some(path) = &self.checkpoint {
            // With the chains' state: an interrupted Metropolis render continues from it.
            write_partial(path, &out.partial(true)?).context("writing the checkpoint")?;
        }
        if self.partial_output {
            write_partial(output, &out.partial(false)?)?;
        } else {
            render::film::io::write_image(output, &out.image)
                .with_context(|| format!("writing {}", output.display()))?;
        }
        Ok(())
    }
}
