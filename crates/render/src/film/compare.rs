//! Image comparison metrics (for `mlt diff` and for tests against pbrt-v3 references).
//!
//! All sums are in f64 over the compared region (the whole image, or a crop rectangle):
//! * `rmse = sqrt(mean over pixels and channels of (a − b)²)`;
//! * `relmse = mean over pixels and channels of (a − b)² / (b² + 0.01)`, `b` the reference;
//! * per-channel means and mean luminance of each image;
//! * optionally, block means: the region is cut into `block × block` squares (the last row and
//!   column of blocks may be partial and are averaged over the pixels they have), and for each
//!   block whose reference luminance is *bright enough* — at least
//!   `min_block_luminance_fraction` × the reference's mean luminance over the region, and
//!   above 1e-8 — the relative difference `|Y_a − Y_b| / Y_b` of block luminances is taken;
//!   the maximum and mean of those are reported. Dim blocks are skipped because their
//!   relative difference is dominated by noise.

use serde::Serialize;

use crate::film::image::{luminance64, Image};
use crate::spectrum::Rgb;

/// Offset in the relMSE denominator, `(a − b)² / (b² + RELMSE_EPSILON)`.
pub const RELMSE_EPSILON: f64 = 0.01;

/// Absolute floor of the block-brightness threshold.
pub const MIN_BLOCK_LUMINANCE: f64 = 1e-8;

/// What to compare.
#[derive(Clone, Debug, PartialEq)]
pub struct CompareOptions {
    /// Only the pixels `[x0, x1) × [y0, y1)`, given as `[x0, y0, x1, y1]`.
    pub crop: Option<[usize; 4]>,
    /// Block size for the block-mean comparison (`None`: no block comparison).
    pub block: Option<usize>,
    /// A reference block is compared only if its luminance is at least this fraction of the
    /// reference's mean luminance (default 0.1).
    pub min_block_luminance_fraction: f64,
}

impl Default for CompareOptions {
    fn default() -> CompareOptions {
        CompareOptions {
            crop: None,
            block: Some(16),
            min_block_luminance_fraction: 0.1,
        }
    }
}

/// Errors of [`compare`].
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CompareError {
    /// The images differ in size.
    #[error("image sizes differ: {0}×{1} vs reference {2}×{3}")]
    SizeMismatch(usize, usize, usize, usize),
    /// The crop rectangle is empty or outside the images.
    #[error("crop rectangle {0:?} is empty or outside the {1}×{2} image")]
    BadCrop([usize; 4], usize, usize),
    /// A block size of 0.
    #[error("block size must be at least 1")]
    ZeroBlock,
}

/// The comparison of block means (see the module documentation).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BlockComparison {
    /// Block size in pixels.
    pub block: usize,
    /// Number of blocks across.
    pub blocks_x: usize,
    /// Number of blocks down.
    pub blocks_y: usize,
    /// Luminance a reference block needed to be compared.
    pub threshold: f64,
    /// Number of blocks compared (bright enough).
    pub compared: usize,
    /// Largest relative difference of block luminance (0 if none compared).
    pub max_rel_diff: f64,
    /// Mean relative difference of block luminance (0 if none compared).
    pub mean_rel_diff: f64,
    /// Block `(bx, by)` of the largest relative difference.
    pub worst_block: Option<(usize, usize)>,
}

/// The result of [`compare`]; serialisable for `--json`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Comparison {
    /// Width of the compared region.
    pub width: usize,
    /// Height of the compared region.
    pub height: usize,
    /// The crop rectangle `[x0, y0, x1, y1]`, if any.
    pub crop: Option<[usize; 4]>,
    /// Root mean squared error.
    pub rmse: f64,
    /// Relative mean squared error, `(a − b)² / (b² + 0.01)`.
    pub relmse: f64,
    /// Per-channel means of the image.
    pub mean: [f64; 3],
    /// Per-channel means of the reference.
    pub reference_mean: [f64; 3],
    /// Mean luminance of the image.
    pub luminance: f64,
    /// Mean luminance of the reference.
    pub reference_luminance: f64,
    /// Pixels of the image with a NaN or infinite channel.
    pub nonfinite: usize,
    /// Pixels of the reference with a NaN or infinite channel.
    pub reference_nonfinite: usize,
    /// The block-mean comparison, if asked for.
    pub blocks: Option<BlockComparison>,
}

/// Block means of `image`: `ceil(w / block) × ceil(h / block)` values, row-major; edge blocks
/// average the pixels they cover.
///
/// # Panics
/// If `block == 0`.
pub fn block_means(image: &Image, block: usize) -> Vec<Rgb> {
    assert!(block > 0, "block_means: block size 0");
    let bx = image.width.div_ceil(block);
    let by = image.height.div_ceil(block);
    let mut sums = vec![([0.0f64; 3], 0usize); bx * by];
    for y in 0..image.height {
        for x in 0..image.width {
            let p = image.get(x, y);
            let s = &mut sums[(y / block) * bx + x / block];
            s.0[0] += p.r as f64;
            s.0[1] += p.g as f64;
            s.0[2] += p.b as f64;
            s.1 += 1;
        }
    }
    sums.into_iter()
        .map(|(s, n)| {
            let n = n.max(1) as f64;
            Rgb::new((s[0] / n) as f32, (s[1] / n) as f32, (s[2] / n) as f32)
        })
        .collect()
}

/// Compares block means `a` against reference block means `b` (same length, `blocks_x` per
/// row): relative luminance differences over the blocks with `Y_b ≥ threshold`.
pub fn compare_block_means(a: &[Rgb], b: &[Rgb], blocks_x: usize, block: usize, threshold: f64) -> BlockComparison {
    let blocks_y = b.len().checked_div(blocks_x).unwrap_or(0);
    let threshold = threshold.max(MIN_BLOCK_LUMINANCE);
    let (mut compared, mut sum, mut max, mut worst) = (0usize, 0.0f64, 0.0f64, None);
    for (i, (pa, pb)) in a.iter().zip(b).enumerate() {
        let yb = pb.luminance() as f64;
        if yb.is_nan() || yb < threshold {
            continue;
        }
        let rel = (pa.luminance() as f64 - yb).abs() / yb;
        compared += 1;
        sum += rel;
        if worst.is_none() || rel > max || rel.is_nan() {
            max = rel;
            worst = Some((i % blocks_x, i / blocks_x));
        }
    }
    BlockComparison {
        block,
        blocks_x,
        blocks_y,
        threshold,
        compared,
        max_rel_diff: max,
        mean_rel_diff: if compared > 0 { sum / compared as f64 } else { 0.0 },
        worst_block: worst,
    }
}

/// Compares `image` against `reference` (same size) as described in the module
/// documentation.
pub fn compare(image: &Image, reference: &Image, opts: &CompareOptions) -> Result<Comparison, CompareError> {
    if image.width != reference.width || image.height != reference.height {
        return Err(CompareError::SizeMismatch(
            image.width,
            image.height,
            reference.width,
            reference.height,
        ));
    }
    let (a, b) = match opts.crop {
        Some(c) => {
            let [x0, y0, x1, y1] = c;
            if x0 >= x1 || y0 >= y1 || x1 > image.width || y1 > image.height {
                return Err(CompareError::BadCrop(c, image.width, image.height));
            }
            (image.crop(x0, y0, x1, y1), reference.crop(x0, y0, x1, y1))
        }
        None => (image.clone(), reference.clone()),
    };
    let (mut se, mut rel) = (0.0f64, 0.0f64);
    for (pa, pb) in a.pixels.iter().zip(&b.pixels) {
        for c in 0..3 {
            let (va, vb) = (pa[c] as f64, pb[c] as f64);
            let d2 = (va - vb) * (va - vb);
            se += d2;
            rel += d2 / (vb * vb + RELMSE_EPSILON);
        }
    }
    let n = (3 * a.pixels.len()).max(1) as f64;
    let reference_mean = b.mean();
    let reference_luminance = luminance64(reference_mean);
    let blocks = match opts.block {
        Some(0) => return Err(CompareError::ZeroBlock),
        Some(block) => Some(compare_block_means(
            &block_means(&a, block),
            &block_means(&b, block),
            a.width.div_ceil(block),
            block,
            opts.min_block_luminance_fraction * reference_luminance,
        )),
        None => None,
    };
    Ok(Comparison {
        width: a.width,
        height: a.height,
        crop: opts.crop,
        rmse: (se / n).sqrt(),
        relmse: rel / n,
        mean: a.mean(),
        reference_mean,
        luminance: a.mean_luminance(),
        reference_luminance,
        nonfinite: a.count_nonfinite(),
        reference_nonfinite: b.count_nonfinite(),
        blocks,
    })
}
