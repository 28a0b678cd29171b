//! A tiny deterministic generator for test data (SplitMix64), shared by the tests and the
//! benchmarks.
#![allow(dead_code)]

use render::geometry::{Vec2, Vec3};

/// SplitMix64 with helpers for uniform floats and vectors.
pub struct Gen(pub u64);

impl Gen {
    /// A uniform value in [0, 1).
    pub fn next(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(0x9e3779b97f4a7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
        ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
    }
    /// A uniform point of [0, 1)².
    pub fn v2(&mut self) -> Vec2 {
        Vec2::new(self.next(), self.next())
    }
    /// A uniform point of [−s, s)³.
    pub fn v(&mut self, s: f32) -> Vec3 {
        Vec3::new(
            self.next() * 2.0 - 1.0,
            self.next() * 2.0 - 1.0,
            self.next() * 2.0 - 1.0,
        ) * s
    }
}
