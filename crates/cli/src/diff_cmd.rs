//! `mlt diff A B`: error metrics between two float images (B is the reference).

use anyhow::{Context, Result};
use clap::Args;
use std::fmt::Write as _;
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
    let mut out = String::new();
    if args.json {
        writeln!(out, "{}", serde_json::to_string_pretty(&c)?)?;
        return print_stdout(&out);
    }
    let m = |v: [f64; 3]| format!("{:.6} {:.6} {:.6}", v[0], v[1], v[2]);
    writeln!(out, "size:            {}x{}", c.width, c.height)?;
    writeln!(out, "RMSE:            {:.6}", c.rmse)?;
    writeln!(out, "relMSE:          {:.6}", c.relmse)?;
    writeln!(out, "mean A:          {}  (luminance {:.6})", m(c.mean), c.luminance)?;
    writeln!(
        out,
        "mean B:          {}  (luminance {:.6})",
        m(c.reference_mean),
        c.reference_luminance
    )?;
    writeln!(out, "mean ratio A/B:  {:.4}", c.luminance / c.reference_luminance)?;
    if c.nonfinite + c.reference_nonfinite > 0 {
        writeln!(
            out,
            "non-finite:      {} in A, {} in B",
            c.nonfinite, c.reference_nonfinite
        )?;
    }
    if let Some(b) = &c.blocks {
        let head = format!("{}x{} blocks:", b.block, b.block);
        match b.worst_block {
            Some((bx, by)) => writeln!(
                out,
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
            None => writeln!(
                out,
                "{head:<17}none of {} compared: no reference block has luminance ≥ {:.3e}",
                b.blocks_x * b.blocks_y,
                b.threshold
            ),
        }?;
    }
    print_stdout(&out)
}

/// Writes `text` to stdout; a closed pipe (`mlt diff A B | head`) is not an error.
fn print_stdout(text: &str) -> Result<()> {
    use std::io::Write;
    match std::io::stdout().lock().write_all(text.as_bytes()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        r => Ok(r?),
    }
}
