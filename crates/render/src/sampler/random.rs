//! pbrt-v3's `random` sampler: independent uniform values.

use super::rng::{hash_words, pixel_word, Pcg32};
use glam::{IVec2, Vec2};

/// Independent uniform random samples (pbrt-v3's `RandomSampler`).
///
/// Each pixel sample has its own PCG32 generator, seeded (state and stream) by hashing
/// `(seed, pixel, sample_index)`; dimension `d` of the sample is the generator's `d`-th output
/// (the film position is outputs 0 and 1). Any sample index is valid: `samples_per_pixel` only
/// tells the integrator how many to take.
#[derive(Clone, Debug)]
pub struct RandomSampler {
    spp: u64,
    seed: u64,
    pixel: IVec2,
    sample_index: u64,
    start: Pcg32,
    rng: Pcg32,
}

impl RandomSampler {
    /// A random sampler taking `spp` samples per pixel, with the given seed.
    pub fn new(spp: u64, seed: u64) -> RandomSampler {
        let start = Pcg32::new(seed, 0);
        RandomSampler {
            spp: spp.max(1),
            seed,
            pixel: IVec2::ZERO,
            sample_index: 0,
            rng: start.clone(),
            start,
        }
    }

    /// Samples per pixel.
    pub fn samples_per_pixel(&self) -> u64 {
        self.spp
    }

    /// Positions the sampler at sample `sample_index` of `pixel`.
    #[inline]
    pub fn start_pixel_sample(&mut self, pixel: IVec2, sample_index: u64) {
        self.pixel = pixel;
        self.sample_index = sample_index;
        self.start = Pcg32::from_key(hash_words(&[self.seed, pixel_word(pixel.x, pixel.y), sample_index]));
        self.rng = self.start.clone();
        // Outputs 0 and 1 are the film position (`pixel_2d`).
        self.rng.next_u32();
        self.rng.next_u32();
    }

    /// The next dimension.
    #[inline]
    pub fn get_1d(&mut self) -> f32 {
        self.rng.next_f32()
    }

    /// The next two dimensions.
    #[inline]
    pub fn get_2d(&mut self) -> Vec2 {
        let x = self.rng.next_f32();
        let y = self.rng.next_f32();
        Vec2::new(x, y)
    }

    /// The film-position dimensions (outputs 0 and 1).
    #[inline]
    pub fn pixel_2d(&self) -> Vec2 {
        let mut r = self.start.clone();
        let x = r.next_f32();
        let y = r.next_f32();
        Vec2::new(x, y)
    }
}

impl RandomSampler {
    /// The pixel of the current sample.
    pub fn pixel(&self) -> IVec2 {
        self.pixel
    }

    /// The index of the current sample within its pixel.
    pub fn sample_index(&self) -> u64 {
        self.sample_index
    }
}
