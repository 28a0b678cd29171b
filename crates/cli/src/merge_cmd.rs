//! `mlt merge PARTIAL... -o OUT`: the shards of one render summed into its image. The format,
//! the checks and the sums live in `render::film::partial`; the `--shard`, `--checkpoint` and
//! `--resume` side of `mlt render` in `partial_setup`.

use anyhow::{anyhow, Result};
use clap::Args;
use render::film::partial::{read_partial, PartialFilm};
use std::path::PathBuf;
use std::time::Instant;

use crate::outputs::{self, Kind, Target};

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
