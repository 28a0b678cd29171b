//! The one random number generator of the project: PCG32 (O'Neill 2014, "PCG-XSH-RR 64/32").
//!
//! * 64 bits of state and a 64-bit odd increment that selects one of 2⁶³ *streams*; two
//!   generators with the same seed and different streams produce unrelated sequences, so
//!   every Markov chain (and later every render tile) gets its own stream:
//!   `Rng::new(seed, chain_index)`.
//! * The seed and the stream index are first scrambled with SplitMix64, so that nearby
//!   seeds/streams (0, 1, 2, …) do not give visibly related sequences.
//! * There is no global generator anywhere in the project: every random decision draws from
//!   an explicit `&mut Rng` that is passed in, which is what makes results reproducible and
//!   independent of the number of threads.
//! * [`Rng::uniform_f64`] returns one of the 2⁵³ values `k·2⁻⁵³` (it consumes two 32-bit
//!   outputs); [`Rng::uniform_f32`] returns one of the 2²⁴ values `k·2⁻²⁴` (one output).
//!   Both are in `[0, 1)`: 1.0 is never returned.
//!
//! The generator is small (16 bytes), `Copy`-cheap to clone and fast (one multiply-add per
//! 32 bits). It is not cryptographically secure.

/// The PCG32 multiplier (Knuth's MMIX LCG constant).
const PCG_MULT: u64 = 6_364_136_223_846_793_005;

/// SplitMix64 finaliser, used to scramble seeds and stream indices.
fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A seedable PCG32 random number generator with independent streams (see the module docs).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Rng {
    state: u64,
    inc: u64,
}

impl Rng {
    /// A generator for `seed` on stream `stream`. Different `(seed, stream)` pairs give
    /// independent-looking sequences; equal pairs give identical sequences.
    pub fn new(seed: u64, stream: u64) -> Self {
        let inc = (splitmix64(stream ^ 0xDA3E_39CB_94B9_5BDB) << 1) | 1;
        let mut rng = Rng { state: 0, inc };
        rng.next_u32();
        rng.state = rng.state.wrapping_add(splitmix64(seed));
        rng.next_u32();
        rng
    }

    /// The next 32 uniformly distributed bits.
    #[inline]
    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.state = old.wrapping_mul(PCG_MULT).wrapping_add(self.inc);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        xorshifted.rotate_right(rot)
    }

    /// The next 64 uniformly distributed bits (two 32-bit outputs, high word first).
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        let hi = u64::from(self.next_u32());
        let lo = u64::from(self.next_u32());
        (hi << 32) | lo
    }

    /// A uniform `f64` in `[0, 1)` with 53 random bits.
    #[inline]
    pub fn uniform_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A uniform `f32` in `[0, 1)` with 24 random bits.
    #[inline]
    pub fn uniform_f32(&mut self) -> f32 {
        (self.next_u32() >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
    }

    /// A uniform `f64` in `[lo, hi)` (for `lo < hi`).
    #[inline]
    pub fn uniform_range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform_f64()
    }

    /// A uniform integer in `0..n` without modulo bias (Lemire's multiply-and-reject).
    ///
    /// # Panics
    /// If `n == 0` (there is no integer in `0..0`).
    pub fn below(&mut self, n: u32) -> u32 {
        assert!(n > 0, "Rng::below(0)");
        let threshold = n.wrapping_neg() % n;
        loop {
            let m = u64::from(self.next_u32()) * u64::from(n);
            if (m as u32) >= threshold {
                return (m >> 32) as u32;
            }
        }
    }

    /// Index `i` with probability `weights[i] / Σ weights` (weights must be non-negative with a
    /// positive finite sum; this is checked by the callers). Linear scan: meant for short lists
    /// such as the components of a mutation mixture.
    pub fn choose_weighted(&mut self, weights: &[f64]) -> usize {
        let total: f64 = weights.iter().sum();
        let mut u = self.uniform_f64() * total;
        for (i, &w) in weights.iter().enumerate() {
            if u < w {
                return i;
            }
            u -= w;
        }
        // Rounding left u ≥ the last weight: return the last index with positive weight.
        weights.iter().rposition(|&w| w > 0.0).unwrap_or(0)
    }

    /// The generator's whole state, `[state, increment]`, e.g. to save a chain in a checkpoint;
    /// [`Rng::from_raw`] restores it exactly.
    pub fn to_raw(&self) -> [u64; 2] {
        [self.state, self.inc]
    }

    /// The generator saved by [`Rng::to_raw`]; `None` if the increment is even (not a state
    /// any generator can be in).
    pub fn from_raw(raw: [u64; 2]) -> Option<Rng> {
        (raw[1] & 1 == 1).then_some(Rng {
            state: raw[0],
            inc: raw[1],
        })
    }

    /// Skips `delta` 32-bit outputs in O(log delta) time (Brown 1994, "Random number generation
    /// with arbitrary strides"), e.g. to give each pixel a disjoint piece of one stream.
    pub fn advance(&mut self, delta: u64) {
        let (mut cur_mult, mut cur_plus) = (PCG_MULT, self.inc);
        let (mut acc_mult, mut acc_plus) = (1u64, 0u64);
        let mut d = delta;
        while d > 0 {
            if d & 1 == 1 {
                acc_mult = acc_mult.wrapping_mul(cur_mult);
                acc_plus = acc_plus.wrapping_mul(cur_mult).wrapping_add(cur_plus);
            }
            cur_plus = cur_mult.wrapping_add(1).wrapping_mul(cur_plus);
            cur_mult = cur_mult.wrapping_mul(cur_mult);
            d >>= 1;
        }
        self.state = acc_mult.wrapping_mul(self.state).wrapping_add(acc_plus);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn raw_state_round_trips() {
        let mut a = Rng::new(7, 3);
        a.next_u32();
        let mut b = Rng::from_raw(a.to_raw()).unwrap();
        assert_eq!(
            (0..8).map(|_| a.next_u32()).collect::<Vec<_>>(),
            (0..8).map(|_| b.next_u32()).collect::<Vec<_>>()
        );
        assert!(Rng::from_raw([1, 2]).is_none());
    }

    #[test]
    fn reproducible_and_streams_differ() {
        let mut a = Rng::new(7, 0);
        let mut b = Rng::new(7, 0);
        let mut c = Rng::new(7, 1);
        let xa: Vec<u32> = (0..8).map(|_| a.next_u32()).collect();
        let xb: Vec<u32> = (0..8).map(|_| b.next_u32()).collect();
        let xc: Vec<u32> = (0..8).map(|_| c.next_u32()).collect();
        assert_eq!(xa, xb);
        assert_ne!(xa, xc);
    }

    #[test]
    fn uniform_in_unit_interval_with_correct_mean() {
        let mut r = Rng::new(1, 2);
        let n = 200_000;
        let mut sum = 0.0;
        for _ in 0..n {
            let u = r.uniform_f64();
            assert!((0.0..1.0).contains(&u));
            let v = r.uniform_f32();
            assert!((0.0..1.0).contains(&v));
            sum += u;
        }
        // Var(U) = 1/12, so the mean has standard error sqrt(1/(12 n)); allow 4 of them.
        let se = (1.0 / (12.0 * n as f64)).sqrt();
        assert!((sum / n as f64 - 0.5).abs() < 4.0 * se);
    }

    #[test]
    fn advance_matches_stepping() {
        let mut a = Rng::new(3, 9);
        let mut b = a.clone();
        for _ in 0..1000 {
            a.next_u32();
        }
        b.advance(1000);
        assert_eq!(a, b);
    }

    #[test]
    fn below_and_choose_are_in_range() {
        let mut r = Rng::new(5, 5);
        for _ in 0..1000 {
            assert!(r.below(5) < 5);
            let i = r.choose_weighted(&[0.0, 1.0, 0.0, 2.0]);
            assert!(i == 1 || i == 3);
        }
    }
}
