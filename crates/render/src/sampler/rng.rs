//! Small deterministic random-number tools for the samplers: a PCG32 generator, 64-bit hashing
//! of sample coordinates, conversion of random bits to `[0, 1)` floats, and keyed pseudo-random
//! permutations of `[0, n)` that can be evaluated one element at a time.

use crate::sampling::ONE_MINUS_EPSILON;

/// PCG32 (O'Neill's XSH-RR variant: 64-bit LCG state, 32-bit output), with a selectable stream.
///
/// Small (16 bytes), fast, and good enough for sample generation; the samplers seed one per
/// (seed, pixel, sample index) by hashing, so that every value is a pure function of those.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Pcg32 {
    state: u64,
    inc: u64,
}

const PCG_MULTIPLIER: u64 = 0x5851_f42d_4c95_7f2d;

impl Pcg32 {
    /// A generator with initial state `seed` on stream `stream` (any value; the stream
    /// selects one of 2^63 distinct sequences).
    pub fn new(seed: u64, stream: u64) -> Pcg32 {
        let mut r = Pcg32 {
            state: 0,
            inc: (stream << 1) | 1,
        };
        r.step();
        r.state = r.state.wrapping_add(seed);
        r.step();
        r
    }

    /// A generator whose state and stream both come from hashing `key`.
    pub fn from_key(key: u64) -> Pcg32 {
        Pcg32::new(mix64(key), mix64(key ^ 0x6a09_e667_f3bc_c909))
    }

    #[inline]
    fn step(&mut self) {
        self.state = self.state.wrapping_mul(PCG_MULTIPLIER).wrapping_add(self.inc);
    }

    /// The next 32 random bits.
    #[inline]
    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.step();
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        xorshifted.rotate_right((old >> 59) as u32)
    }

    /// A uniform float in `[0, 1)` (24 random bits, so exactly representable and never 1).
    #[inline]
    pub fn next_f32(&mut self) -> f32 {
        unit_f32(self.next_u32())
    }

    /// A uniform integer in `[0, n)` (`n > 0`), without modulo bias.
    pub fn bounded(&mut self, n: u32) -> u32 {
        debug_assert!(n > 0);
        // Lemire's multiply-and-reject method.
        let mut m = self.next_u32() as u64 * n as u64;
        if (m as u32) < n {
            let threshold = n.wrapping_neg() % n;
            while (m as u32) < threshold {
                m = self.next_u32() as u64 * n as u64;
            }
        }
        (m >> 32) as u32
    }
}

/// A 64-bit finaliser with full avalanche (the SplitMix64 output function).
#[inline]
pub fn mix64(mut x: u64) -> u64 {
    x ^= x >> 30;
    x = x.wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x ^= x >> 27;
    x = x.wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^ (x >> 31)
}

/// Hashes `value` into the running hash `h` (order-sensitive).
#[inline]
pub fn hash_combine(h: u64, value: u64) -> u64 {
    mix64(h ^ mix64(value.wrapping_add(0x9e37_79b9_7f4a_7c15)))
}

/// Hashes a short list of words (order-sensitive).
#[inline]
pub fn hash_words(words: &[u64]) -> u64 {
    words.iter().fold(0x243f_6a88_85a3_08d3, |h, &w| hash_combine(h, w))
}

/// The pixel coordinates packed into one word for hashing.
#[inline]
pub fn pixel_word(x: i32, y: i32) -> u64 {
    ((x as u32 as u64) << 32) | (y as u32 as u64)
}

/// Maps 32 random bits to `[0, 1)` by keeping the top 24 (exact in f32, never 1).
///
/// For low-discrepancy values this is truncation of the binary fraction `v / 2^32`, so a value
/// stays inside every elementary interval of size `>= 2^-24` that `v` is in.
#[inline]
pub fn unit_f32(v: u32) -> f32 {
    (v >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// Maps a 64-bit binary fraction `v / 2^64` to `[0, 1)` (truncating, never 1).
#[inline]
pub fn unit_f32_from_u64(v: u64) -> f32 {
    unit_f32((v >> 32) as u32)
}

/// Converts a value in `[0, 1]` computed in double precision to f32 in `[0, 1)`.
#[inline]
pub fn clamp_unit(v: f64) -> f32 {
    (v as f32).min(ONE_MINUS_EPSILON)
}

/// `(stratum + jitter) / n` as f32, guaranteed to lie in `[stratum / n, (stratum + 1) / n)`
/// (so in `[0, 1)`) despite rounding. `jitter` is in `[0, 1)`.
#[inline]
pub fn stratum_value(stratum: u32, jitter: f32, n: u32) -> f32 {
    let v = ((stratum as f64 + jitter as f64) / n as f64) as f32;
    // f32 * integer is exact in f64 for n < 2^29, so this test is exact.
    if (v as f64) * (n as f64) >= (stratum + 1) as f64 {
        f32::from_bits(v.to_bits() - 1)
    } else {
        v.min(ONE_MINUS_EPSILON)
    }
}

/// One round of an invertible mix on `bits`-bit integers (all steps are bijections of
/// `[0, 2^bits)`: xor with a constant, multiplication by an odd constant, xorshift).
#[inline]
fn permute_round(mut x: u32, key: u32, mask: u32, bits: u32) -> u32 {
    x ^= key & mask;
    x = x.wrapping_mul(0x9e37_79b1 | 1) & mask;
    x ^= x >> (bits / 2).max(1);
    x = x.wrapping_add(key >> 16) & mask;
    x = x.wrapping_mul(0x85eb_ca6b | 1) & mask;
    x ^= x >> (bits.div_ceil(3)).max(1);
    x = x.wrapping_mul(0xc2b2_ae35 | 1) & mask;
    x ^= x >> (bits / 2).max(1);
    x
}

/// Element `i` of a pseudo-random permutation of `[0, n)` selected by `key`.
///
/// Each call is O(1) expected (a keyed bijection of the enclosing power-of-two range followed
/// by cycle walking back into `[0, n)`), so a sampler can shuffle strata per dimension without
/// storing a permutation, and the result depends only on `(i, n, key)`.
#[inline]
pub fn permute(i: u32, n: u32, key: u64) -> u32 {
    debug_assert!(i < n);
    if n <= 1 {
        return 0;
    }
    let bits = 32 - (n - 1).leading_zeros();
    let mask = if bits == 32 { u32::MAX } else { (1u32 << bits) - 1 };
    let k0 = key as u32;
    let k1 = (key >> 32) as u32;
    let mut x = i;
    loop {
        x = permute_round(x, k0, mask, bits);
        x = permute_round(x, k1, mask, bits);
        if x < n {
            return x;
        }
    }
}
