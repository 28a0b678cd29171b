//! pbrt-v3's `stratified` sampler: jittered strata, shuffled independently per dimension.

use super::rng::{hash_combine, hash_words, permute, pixel_word, stratum_value, unit_f32};
use super::{sample_key, PixelDimensions};
use glam::{IVec2, Vec2};

const TAG_1D: u64 = 0x1d00_0000;
const TAG_2D: u64 = 0x2d00_0000;

/// Jittered stratified sampling (pbrt-v3's `StratifiedSampler`).
///
/// With `n = xsamples * ysamples` samples per pixel, each of the first `dimensions` 1D
/// dimensions splits `[0, 1)` into `n` strata and each of the first `dimensions` 2D dimensions
/// splits `[0, 1)^2` into `xsamples × ysamples` strata; every stratum receives exactly one of
/// the pixel's `n` samples, with a random offset inside it (`jitter`, else the centre). Which
/// sample gets which stratum is an independent random permutation per dimension (pbrt-v3's
/// shuffle), so dimensions are uncorrelated. Like pbrt-v3, 1D and 2D requests are counted
/// separately; requests beyond `dimensions` are uniform random.
///
/// Determinism and passes: everything is a pure function of `(seed, pixel, sample_index,
/// dimension)`; the permutation is evaluated per element (no per-pixel tables). Sample indices
/// `i >= n` belong to block `i / n`, which is a fresh, independent stratification of the same
/// kind (keyed by the block number), so a render of `k * n` samples is `k` stratified passes.
#[derive(Clone, Debug)]
pub struct StratifiedSampler {
    xs: u32,
    ys: u32,
    jitter: bool,
    seed: u64,
    pixel: IVec2,
    sample_index: u64,
    block_key: u64,
    j: u32,
    dims: PixelDimensions,
}

impl StratifiedSampler {
    /// `xsamples × ysamples` strata, jittered or centred, stratifying the first `dimensions`
    /// 1D and 2D requests of each sample.
    pub fn new(xsamples: u32, ysamples: u32, jitter: bool, dimensions: u32, seed: u64) -> Self {
        StratifiedSampler {
            xs: xsamples.max(1),
            ys: ysamples.max(1),
            jitter,
            seed,
            pixel: IVec2::ZERO,
            sample_index: 0,
            block_key: 0,
            j: 0,
            dims: PixelDimensions::new(dimensions),
        }
    }

    /// Samples per pixel: `xsamples * ysamples`.
    pub fn samples_per_pixel(&self) -> u64 {
        self.xs as u64 * self.ys as u64
    }

    /// Positions the sampler at sample `sample_index` of `pixel`.
    #[inline]
    pub fn start_pixel_sample(&mut self, pixel: IVec2, sample_index: u64) {
        let n = self.samples_per_pixel();
        let block = sample_index / n;
        self.pixel = pixel;
        self.sample_index = sample_index;
        self.j = (sample_index % n) as u32;
        self.block_key = hash_words(&[self.seed, pixel_word(pixel.x, pixel.y), block]);
        self.dims.start(sample_key(self.seed, pixel, sample_index));
    }

    fn stratified_1d(&self, k: u32) -> f32 {
        let n = self.xs * self.ys;
        let key = hash_combine(self.block_key, TAG_1D + k as u64);
        let s = permute(self.j, n, key);
        let jit = if self.jitter {
            unit_f32(hash_combine(key, s as u64) as u32)
        } else {
            0.5
        };
        stratum_value(s, jit, n)
    }

    fn stratified_2d(&self, k: u32) -> Vec2 {
        let n = self.xs * self.ys;
        let key = hash_combine(self.block_key, TAG_2D + k as u64);
        let s = permute(self.j, n, key);
        let (sx, sy) = (s % self.xs, s / self.xs);
        let (jx, jy) = if self.jitter {
            let h = hash_combine(key, s as u64);
            (unit_f32(h as u32), unit_f32((h >> 32) as u32))
        } else {
            (0.5, 0.5)
        };
        Vec2::new(stratum_value(sx, jx, self.xs), stratum_value(sy, jy, self.ys))
    }

    /// The next 1D dimension.
    #[inline]
    pub fn get_1d(&mut self) -> f32 {
        match self.dims.take_1d() {
            Some(k) => self.stratified_1d(k),
            None => self.dims.fallback(),
        }
    }

    /// The next 2D dimension.
    #[inline]
    pub fn get_2d(&mut self) -> Vec2 {
        match self.dims.take_2d() {
            Some(k) => self.stratified_2d(k),
            None => self.dims.fallback_2d(),
        }
    }

    /// The film position: 2D dimension 0 (always stratified, as pbrt-v3 requires
    /// `dimensions >= 1` in practice; with `dimensions == 0` it is still stratified here).
    #[inline]
    pub fn pixel_2d(&self) -> Vec2 {
        self.stratified_2d(0)
    }
}

impl StratifiedSampler {
    /// The pixel of the current sample.
    pub fn pixel(&self) -> IVec2 {
        self.pixel
    }

    /// The index of the current sample within its pixel.
    pub fn sample_index(&self) -> u64 {
        self.sample_index
    }
}
