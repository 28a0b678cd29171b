//! pbrt-v3's `02sequence` / `lowdiscrepancy` sampler: a per-pixel scrambled (0,2)-sequence.

use super::lowdiscrepancy::{multiply_generator, SobolMatrices};
use super::rng::{hash_combine, hash_words, permute, pixel_word, unit_f32};
use super::{sample_key, PixelDimensions};
use glam::{IVec2, Vec2};

const TAG_1D: u64 = 0x1d00_0000;
const TAG_2D: u64 = 0x2d00_0000;

/// A per-pixel randomised (0,2)-sequence (pbrt-v3's `ZeroTwoSequenceSampler`).
///
/// Samples per pixel are a power of two `n = 2^k` (other counts are rounded up, with a
/// warning, by [`super::Sampler::new`]). Each of the first `dimensions` 1D dimensions of the
/// pixel's samples is the van der Corput sequence and each 2D dimension the first two Sobol'
/// dimensions (generator matrices: identity and Pascal mod 2), randomised by a random-digit
/// (XOR) scramble per pixel and dimension — which keeps the (0,2)-sequence property — and with
/// the points handed to the pixel's samples in an independent random order per dimension
/// (pbrt-v3's shuffle). Requests beyond `dimensions` are uniform random.
///
/// Determinism and passes: all values are a pure function of `(seed, pixel, sample_index,
/// dimension)`. Sample index `i` takes point `(i / n) * n + π_b(i mod n)` of the pixel's
/// scrambled sequence, where `π_b` is the shuffle of block `b = i / n`. So every block of `n`
/// samples is a (0, k, 2)-net, and the first `2^j` blocks together are the first `2^(j+k)`
/// points of the same (0,2)-sequence: passes beyond `n` keep refining the same point set.
#[derive(Clone, Debug)]
pub struct ZeroTwoSequenceSampler {
    log2_spp: u32,
    seed: u64,
    pixel: IVec2,
    sample_index: u64,
    pixel_key: u64,
    block: u64,
    j: u32,
    dims: PixelDimensions,
}

impl ZeroTwoSequenceSampler {
    /// `spp` (rounded up to a power of two) samples per pixel, the first `dimensions` 1D and
    /// 2D requests taken from the (0,2)-sequence.
    pub fn new(spp: u64, dimensions: u32, seed: u64) -> Self {
        let spp = spp.max(1).next_power_of_two().min(1 << 31);
        ZeroTwoSequenceSampler {
            log2_spp: spp.trailing_zeros(),
            seed,
            pixel: IVec2::ZERO,
            sample_index: 0,
            pixel_key: 0,
            block: 0,
            j: 0,
            dims: PixelDimensions::new(dimensions),
        }
    }

    /// Samples per pixel (a power of two).
    pub fn samples_per_pixel(&self) -> u64 {
        1 << self.log2_spp
    }

    /// Positions the sampler at sample `sample_index` of `pixel`.
    #[inline]
    pub fn start_pixel_sample(&mut self, pixel: IVec2, sample_index: u64) {
        if pixel != self.pixel || self.pixel_key == 0 {
            self.pixel_key = hash_words(&[self.seed, pixel_word(pixel.x, pixel.y)]) | 1;
        }
        self.pixel = pixel;
        self.sample_index = sample_index;
        self.block = sample_index >> self.log2_spp;
        self.j = (sample_index & (self.samples_per_pixel() - 1)) as u32;
        self.dims.start(sample_key(self.seed, pixel, sample_index));
    }

    /// The index into the pixel's sequence for dimension key `key`.
    #[inline]
    fn point_index(&self, key: u64) -> u64 {
        let n = self.samples_per_pixel() as u32;
        let shuffled = permute(self.j, n, hash_combine(key, self.block));
        (self.block << self.log2_spp) | shuffled as u64
    }

    fn sequence_1d(&self, k: u32) -> f32 {
        let key = hash_combine(self.pixel_key, TAG_1D + k as u64);
        let idx = self.point_index(key);
        let scramble = (key >> 32) as u32;
        unit_f32((idx as u32).reverse_bits() ^ scramble)
    }

    fn sequence_2d(&self, k: u32) -> Vec2 {
        let key = hash_combine(self.pixel_key, TAG_2D + k as u64);
        let idx = self.point_index(key);
        let s = hash_combine(key, 0x5eed);
        let x = (idx as u32).reverse_bits() ^ (s as u32);
        let y = multiply_generator(SobolMatrices::get().columns(1), idx) ^ ((s >> 32) as u32);
        Vec2::new(unit_f32(x), unit_f32(y))
    }

    /// The next 1D dimension.
    #[inline]
    pub fn get_1d(&mut self) -> f32 {
        match self.dims.take_1d() {
            Some(k) => self.sequence_1d(k),
            None => self.dims.fallback(),
        }
    }

    /// The next 2D dimension.
    #[inline]
    pub fn get_2d(&mut self) -> Vec2 {
        match self.dims.take_2d() {
            Some(k) => self.sequence_2d(k),
            None => self.dims.fallback_2d(),
        }
    }

    /// The film position: 2D dimension 0.
    #[inline]
    pub fn pixel_2d(&self) -> Vec2 {
        self.sequence_2d(0)
    }
}

impl ZeroTwoSequenceSampler {
    /// The pixel of the current sample.
    pub fn pixel(&self) -> IVec2 {
        self.pixel
    }

    /// The index of the current sample within its pixel.
    pub fn sample_index(&self) -> u64 {
        self.sample_index
    }
}
