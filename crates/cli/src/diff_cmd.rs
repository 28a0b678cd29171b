//! `mlt diff A B`: error metrics between two float images (B is the reference).

use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;

/// Arguments of `mlt diff`.
#[derive(Args, Debug)]
pub struct DiffArgs {
    /// The test image (.exr, .pfm, .png).
    pub a: PathBuf,
    /// The reference image.
    pub b: PathBuf,
    /// Compare only the pixels x0,y0,x1,y1 (x1, y1 exclusive).
    #[arg(long, value_delimiter = ',', num_args = 4)]
    pub crop: Option<Vec<usize>>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Block size for block means (0: none).
    #[arg(long, default_value_t = 8)]
    pub block: usize,
}

/// `mlt diff`.
pub fn run(args: &DiffArgs) -> Result<()> {
    let a = render::film::io::read_image(&args.a).with_context(|| format!("reading {}", args.a.display()))?;
    let b = render::film::io::read_image(&args.b).with_context(|| format!("reading {}", args.b.display()))?;
    let opts = render::film::compare::CompareOptions {
        crop: args.crop.as_ref().map(|c| [c[0], c[1], c[2], c[3]]),
        block: if args.block > 0 { Some(args.block) } else { None },
        ..Default::default()
    };
    let c = render::film::compare::compare(&a, &b, &opts)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&c)?);
        return Ok(());
    }
    let m = |v: [f64; 3]| format!("{:.6} {:.6} {:.6}", v[0], v[1], v[2]);
    println!("size:            {}x{}", c.width, c.height);
    println!("RMSE:            {:.6}", c.rmse);
    println!("relMSE:          {:.6}", c.relmse);
    println!("mean A:          {}  (luminance {:.6})", m(c.mean), c.luminance);
    println!(
        "mean B:          {}  (luminance {:.6})",
        m(c.reference_mean),
        c.reference_luminance
    );
    println!("mean ratio A/B:  {:.4}", c.luminance / c.reference_luminance);
    if c.nonfinite + c.reference_nonfinite > 0 {
        println!("non-finite:      {} in A, {} in B", c.nonfinite, c.reference_nonfinite);
    }
    if let Some(b) = &c.blocks {
        let head = format!("{}x{} blocks:", b.block, b.block);
        match b.worst_block {
            Some((bx, by)) => println!(
                "{head:<17}{} of {} compared, mean rel. diff {:.4}, max {:.4} at block ({bx}, {by}) \
                 (pixels x {}..{}, y {}..{})",
                b.compared,
                b.blocks_x * b.blocks_y,
                b.mean_rel_diff,
                b.max_rel_diff,
                bx * b.block,
                ((bx + 1) * b.block).min(c.width),
                by * b.block,
                ((by + 1) * b.block).min(c.height),
            ),
            None => println!(
                "{head:<17}none of {} compared: no reference block has luminance ≥ {:.3e}",
                b.blocks_x * b.blocks_y,
                b.threshold
            ),
        }
    }
    Ok(())
}
