//! pbrt-v3's `halton` sampler: one image-wide Halton sequence with random digit permutations.

use super::lowdiscrepancy::{
    inverse_radical_inverse, radical_inverse, scrambled_radical_inverse, DigitPermutations, PRIME_TABLE_SIZE,
};
use super::uniform_fallback;
use glam::IVec2;
use std::sync::Arc;

/// pbrt-v3's limit on the pixel-area scale: the sequence's pixel pattern repeats every 128
/// pixels in x and y.
const MAX_RESOLUTION: i32 = 128;

/// The image-wide Halton sequence (pbrt-v3's `HaltonSampler`).
///
/// Dimension 0 uses base 2 and dimension 1 base 3, scaled so that the first `2^j × 3^k`
/// points cover a `2^j × 3^k`-pixel area (at most 128 × 128, `j`, `k` minimal) once each; the
/// samples of a pixel are the points whose index is congruent, modulo `2^j 3^k`, to an offset
/// found with the inverse radical inverse and the Chinese remainder theorem. Dimension `d >= 2`
/// is the radical inverse in the `d`-th prime with a random permutation of the digits (one
/// permutation per base, drawn from the sampler seed). Dimensions beyond the 1000th prime are
/// uniform random. With `samplepixelcenter`, dimensions 0 and 1 are 0.5.
///
/// Determinism: index = offset(pixel mod 128) + sample_index × 2^j 3^k, so every value is a
/// pure function of `(seed, pixel, sample_index, dimension)` and any sample index is valid
/// (passes just continue the sequence). As in pbrt-v3, pixels 128 apart get the same samples.
#[derive(Clone, Debug)]
pub struct HaltonSampler {
    spp: u64,
    seed: u64,
    perms: Arc<DigitPermutations>,
    base_scales: [u64; 2],
    base_exponents: [u32; 2],
    stride: u64,
    mult_inverse: [u64; 2],
    sample_at_center: bool,
    pixel: IVec2,
    sample_index: u64,
    offset_pixel: Option<IVec2>,
    offset: u64,
    index: u64,
    dim: u32,
}

/// `x` with `a x ≡ 1 (mod n)` (`a`, `n` coprime, `n >= 1`).
fn multiplicative_inverse(a: i64, n: i64) -> u64 {
    // Iterative extended Euclid on (a, n).
    let (mut r0, mut r1) = (a, n);
    let (mut s0, mut s1) = (1i64, 0i64);
    while r1 != 0 {
        let q = r0 / r1;
        (r0, r1) = (r1, r0 - q * r1);
        (s0, s1) = (s1, s0 - q * s1);
    }
    s0.rem_euclid(n) as u64
}

impl HaltonSampler {
    /// A Halton sampler for an image whose sample bounds are `bounds_min..bounds_max`
    /// (pixels), with `spp` samples per pixel.
    pub fn new(spp: u64, bounds_min: IVec2, bounds_max: IVec2, sample_at_center: bool, seed: u64) -> HaltonSampler {
        let res = (bounds_max - bounds_min).max(IVec2::ONE);
        let mut base_scales = [1u64; 2];
        let mut base_exponents = [0u32; 2];
        for i in 0..2 {
            let base = if i == 0 { 2 } else { 3 };
            let limit = res[i].min(MAX_RESOLUTION) as u64;
            while base_scales[i] < limit {
                base_scales[i] *= base;
                base_exponents[i] += 1;
            }
        }
        let stride = base_scales[0] * base_scales[1];
        let mult_inverse = [
            multiplicative_inverse(base_scales[1] as i64, base_scales[0] as i64),
            multiplicative_inverse(base_scales[0] as i64, base_scales[1] as i64),
        ];
        HaltonSampler {
            spp: spp.max(1),
            seed,
            perms: DigitPermutations::shared(seed),
            base_scales,
            base_exponents,
            stride,
            mult_inverse,
            sample_at_center,
            pixel: IVec2::ZERO,
            sample_index: 0,
            offset_pixel: None,
            offset: 0,
            index: 0,
            dim: 2,
        }
    }

    /// Samples per pixel.
    pub fn samples_per_pixel(&self) -> u64 {
        self.spp
    }

    /// The offset of `pixel`'s first sample in the global sequence.
    fn pixel_offset(&self, pixel: IVec2) -> u64 {
        if self.stride <= 1 {
            return 0;
        }
        let pm = [
            pixel.x.rem_euclid(MAX_RESOLUTION) as u64,
            pixel.y.rem_euclid(MAX_RESOLUTION) as u64,
        ];
        let mut offset = 0u64;
        for (i, (&p, base)) in pm.iter().zip([2u64, 3]).enumerate() {
            let dim_offset = inverse_radical_inverse(base, p, self.base_exponents[i]);
            offset += dim_offset * (self.stride / self.base_scales[i]) * self.mult_inverse[i];
        }
        offset % self.stride
    }

    /// The global index of the current sample.
    pub fn global_index(&self) -> u64 {
        self.index
    }

    /// Positions the sampler at sample `sample_index` of `pixel`.
    #[inline]
    pub fn start_pixel_sample(&mut self, pixel: IVec2, sample_index: u64) {
        if self.offset_pixel != Some(pixel) {
            self.offset = self.pixel_offset(pixel);
            self.offset_pixel = Some(pixel);
        }
        self.pixel = pixel;
        self.sample_index = sample_index;
        self.index = self.offset.wrapping_add(sample_index.wrapping_mul(self.stride));
        self.dim = 2;
    }

    /// Dimension `dim` of the current sample.
    #[inline]
    pub fn sample_dimension(&self, dim: u32) -> f32 {
        match dim {
            0 | 1 if self.sample_at_center => 0.5,
            0 => radical_inverse(0, self.index >> self.base_exponents[0]),
            1 => radical_inverse(1, self.index / self.base_scales[1]),
            d if (d as usize) < PRIME_TABLE_SIZE => {
                scrambled_radical_inverse(d as usize, self.perms.get(d as usize), self.index)
            }
            d => uniform_fallback(self.seed, self.pixel, self.sample_index, d as u64),
        }
    }
}

impl HaltonSampler {
    /// The pixel of the current sample.
    pub fn pixel(&self) -> IVec2 {
        self.pixel
    }

    /// The index of the current sample within its pixel.
    pub fn sample_index(&self) -> u64 {
        self.sample_index
    }
}

impl super::GlobalSampler for HaltonSampler {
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
