//! pbrt-v3's `sobol` sampler: one image-wide (scrambled) Sobol' sequence.

use super::lowdiscrepancy::{SobolMatrices, NUM_SOBOL_DIMENSIONS, SOBOL_MATRIX_COLUMNS};
use super::rng::{hash_combine, hash_words, unit_f32};
use super::uniform_fallback;
use glam::IVec2;
use std::sync::Arc;

/// The image-wide Sobol' sequence (pbrt-v3's `SobolSampler`), with a random-digit scramble.
///
/// The image's sample bounds are covered by a `2^m × 2^m` square (`2^m` = the larger side
/// rounded up to a power of two). Dimensions 0 and 1 of the global sequence, scaled by `2^m`,
/// give the film position, so each pixel owns the points that land in it; the index of a
/// pixel's `f`-th point is computed directly (pbrt-v3's `SobolIntervalToIndex` idea: the low
/// `m` index bits follow from the pixel's x, the next `m` solve a small GF(2) system for its y
/// — the inverse is precomputed per resolution — and the frame `f` sits in the high bits).
/// Samples per pixel are rounded up to a power of two (with a warning, by
/// [`super::Sampler::new`]). Dimensions 0..1024 use Joe & Kuo's generator matrices; each is
/// XOR-scrambled with a random 32-bit word drawn from the seed (the same word for the whole
/// image, so the global sequence keeps its (t, s)-net structure; for dimensions 0 and 1 the
/// scramble relabels pixels, which the index computation accounts for). Dimensions from 1024
/// on are uniform random.
///
/// Determinism: the global index is a pure function of `(pixel, sample_index)` and the values
/// of `(seed, index, dimension)`; any sample index is valid and passes continue the sequence.
#[derive(Clone, Debug)]
pub struct SobolSampler {
    spp: u64,
    seed: u64,
    log2_res: u32,
    bounds_min: IVec2,
    /// The generator matrices (held to skip the once-cell check on every dimension).
    matrices: &'static SobolMatrices,
    tables: Arc<SobolIndexTables>,
    pixel: IVec2,
    sample_index: u64,
    cached_pixel: Option<IVec2>,
    low_bits: u64,
    base_rhs: u32,
    index: u64,
    dim: u32,
}

/// Per-sampler constants: scrambles and the index-inversion tables for one resolution.
#[derive(Debug)]
struct SobolIndexTables {
    scramble: Vec<u32>,
    /// Top `m` bits of each column of the dimension-1 matrix.
    c1_top: [u32; SOBOL_MATRIX_COLUMNS],
    /// Columns of the inverse of the `m × m` system for index bits `m..2m`.
    inverse: [u32; 32],
}

/// Inverts the `m × m` GF(2) matrix whose column `j` is `cols[j]` (an `m`-bit word), returning
/// the columns of the inverse, or `None` if singular.
fn invert_gf2(cols: &[u32]) -> Option<[u32; 32]> {
    let m = cols.len();
    // Rows of [A | I]: row k has bit j of A set iff bit k of cols[j] is set.
    let mut a = [0u32; 32];
    let mut inv = [0u32; 32];
    for k in 0..m {
        for (j, &c) in cols.iter().enumerate() {
            if (c >> k) & 1 == 1 {
                a[k] |= 1 << j;
            }
        }
        inv[k] = 1 << k;
    }
    for col in 0..m {
        let pivot = (col..m).find(|&r| (a[r] >> col) & 1 == 1)?;
        a.swap(col, pivot);
        inv.swap(col, pivot);
        for r in 0..m {
            if r != col && (a[r] >> col) & 1 == 1 {
                a[r] ^= a[col];
                inv[r] ^= inv[col];
            }
        }
    }
    // `inv` rows: z bit k = parity(inv[k] & rhs). Convert to columns.
    let mut out = [0u32; 32];
    for (k, &row) in inv.iter().enumerate().take(m) {
        for (c, o) in out.iter_mut().enumerate().take(m) {
            if (row >> c) & 1 == 1 {
                *o |= 1 << k;
            }
        }
    }
    Some(out)
}

impl SobolSampler {
    /// A Sobol' sampler for sample bounds `bounds_min..bounds_max` (pixels) with `spp`
    /// (rounded up to a power of two) samples per pixel.
    pub fn new(spp: u64, bounds_min: IVec2, bounds_max: IVec2, seed: u64) -> SobolSampler {
        let spp = spp.max(1).next_power_of_two();
        let res = (bounds_max - bounds_min).max(IVec2::ONE);
        let resolution = (res.x.max(res.y) as u32).next_power_of_two();
        let m = resolution.trailing_zeros().min(24);
        let matrices = SobolMatrices::get();
        let scramble = (0..NUM_SOBOL_DIMENSIONS as u64)
            .map(|d| (hash_words(&[seed, 0x50b0_1000, d]) >> 32) as u32)
            .collect();
        let mut c1_top = [0u32; SOBOL_MATRIX_COLUMNS];
        let mut inverse = [0u32; 32];
        if m > 0 {
            for (t, &c) in c1_top.iter_mut().zip(matrices.columns(1).iter()) {
                *t = c >> (32 - m);
            }
            inverse = invert_gf2(&c1_top[m as usize..2 * m as usize]).expect("Sobol' index system is singular");
        }
        SobolSampler {
            spp,
            seed,
            log2_res: m,
            bounds_min,
            matrices,
            tables: Arc::new(SobolIndexTables {
                scramble,
                c1_top,
                inverse,
            }),
            pixel: IVec2::ZERO,
            sample_index: 0,
            cached_pixel: None,
            low_bits: 0,
            base_rhs: 0,
            index: 0,
            dim: 2,
        }
    }

    /// Samples per pixel (a power of two).
    pub fn samples_per_pixel(&self) -> u64 {
        self.spp
    }

    /// `log2` of the side of the square the sequence's first two dimensions are scaled to.
    pub fn log2_resolution(&self) -> u32 {
        self.log2_res
    }

    /// The global index of the current sample.
    pub fn global_index(&self) -> u64 {
        self.index
    }

    fn prepare_pixel(&mut self, pixel: IVec2) {
        let m = self.log2_res;
        if m == 0 {
            self.low_bits = 0;
            self.base_rhs = 0;
            return;
        }
        let mask = (1u32 << m) - 1;
        let t = &self.tables;
        let rel = pixel - self.bounds_min;
        // The unscrambled pixel whose points the scramble moves into `pixel`.
        let x = (rel.x as u32 ^ (t.scramble[0] >> (32 - m))) & mask;
        let y = (rel.y as u32 ^ (t.scramble[1] >> (32 - m))) & mask;
        // Dimension 0 is van der Corput: its top m bits are the low m index bits reversed.
        let low = (x.reverse_bits() >> (32 - m)) as u64;
        let mut rhs = y;
        let mut b = low;
        while b != 0 {
            rhs ^= t.c1_top[b.trailing_zeros() as usize];
            b &= b - 1;
        }
        self.low_bits = low;
        self.base_rhs = rhs;
    }

    /// Positions the sampler at sample `sample_index` of `pixel`.
    #[inline]
    pub fn start_pixel_sample(&mut self, pixel: IVec2, sample_index: u64) {
        if self.cached_pixel != Some(pixel) {
            self.prepare_pixel(pixel);
            self.cached_pixel = Some(pixel);
        }
        self.pixel = pixel;
        self.sample_index = sample_index;
        self.dim = 2;
        let m = self.log2_res;
        if m == 0 {
            self.index = sample_index;
            return;
        }
        let t = &self.tables;
        let frame_bits = SOBOL_MATRIX_COLUMNS as u32 - 2 * m;
        let frame = if frame_bits >= 64 {
            sample_index
        } else {
            sample_index & ((1u64 << frame_bits) - 1)
        };
        let mut rhs = self.base_rhs;
        let mut f = frame;
        while f != 0 {
            rhs ^= t.c1_top[2 * m as usize + f.trailing_zeros() as usize];
            f &= f - 1;
        }
        let mut z = 0u32;
        while rhs != 0 {
            z ^= t.inverse[rhs.trailing_zeros() as usize];
            rhs &= rhs - 1;
        }
        self.index = (frame << (2 * m)) | ((z as u64) << m) | self.low_bits;
    }

    /// Dimension `dim` of the current sample.
    #[inline]
    pub fn sample_dimension(&self, dim: u32) -> f32 {
        let d = dim as usize;
        if d < NUM_SOBOL_DIMENSIONS {
            let v = self.matrices.sample_u32(self.index, d) ^ self.tables.scramble[d];
            if d < 2 {
                // Offset inside the pixel: drop the m bits that select the pixel.
                unit_f32(((v as u64) << self.log2_res) as u32)
            } else {
                unit_f32(v)
            }
        } else {
            uniform_fallback(self.seed, self.pixel, self.sample_index, hash_combine(d as u64, 1))
        }
    }
}

impl SobolSampler {
    /// The pixel of the current sample.
    pub fn pixel(&self) -> IVec2 {
        self.pixel
    }

    /// The index of the current sample within its pixel.
    pub fn sample_index(&self) -> u64 {
        self.sample_index
    }
}

impl super::GlobalSampler for SobolSampler {
    #[inline]
    fn dimension(&self, dim: u32) -> f32 {
        self.sample_dimension(dim)
    }
    #[inline]
    fn take_dimensions(&mut self, n: u32) -> u32 {
        self.dim += n;
        self.dim - n
    }
}
