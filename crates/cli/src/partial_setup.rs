//! The `--shard`, `--checkpoint` and `--resume` side of `mlt render`: its flags, the checks of
//! the checkpoint to resume, and the checkpoints written while it runs. The format, the checks
//! and the sums live in `render::film::partial`.

use anyhow::{bail, Result};
use clap::Args;
use render::film::partial::{read_partial, write_partial, SceneId, Shard};
use render::run::{PassReport, RenderRequest};
use render::scene::scene_hash;
use render::scene::Scene;
use std::path::PathBuf;
use std::time::Instant;

use crate::warnings::Warnings;

/// `mlt render`'s flags for shards, checkpoints and resuming.
#[derive(Args, Debug, Clone)]
pub struct PartialArgs {
    /// Render shard I of N (0-based; `env/N` takes I from SLURM_ARRAY_TASK_ID or
    /// JOB_COMPLETION_INDEX): sample indices [I·spp/N, (I+1)·spp/N); Metropolis integrators:
    /// chains [I·M/N, (I+1)·M/N) of the M chains after the same bootstrap. Writes a partial
    /// film (.exr) at -o for `mlt merge`.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Write a checkpoint (a partial film, .exr; Metropolis integrators: with every chain's
    /// state) here every --checkpoint-every seconds and at the end, atomically.
    #[arg(long, value_name = "FILE")]
    pub checkpoint: Option<PathBuf>,
    /// Seconds between checkpoints.
    #[arg(long = "checkpoint-every", value_name = "SECONDS", default_value_t = 60.0)]
    pub checkpoint_every: f64,
    /// Continue the render saved in this checkpoint (same scene, settings and seed) to the
    /// requested spp or time.
    #[arg(long, value_name = "FILE")]
    pub resume: Option<PathBuf>,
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
    /// `source` is the scene's label and the bytes of its main file (which the checkpoint's
    /// scene hash covers); `quiet` silences the "resuming" line.
    pub fn new(
        args: &PartialArgs,
        (label, source): (String, Vec<u8>),
        quiet: bool,
        scene: &Scene,
        req: &mut RenderRequest,
        warnings: Warnings,
    ) -> Result<PartialSetup> {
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
            if !quiet {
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
