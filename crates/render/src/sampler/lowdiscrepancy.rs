//! Low-discrepancy building blocks: radical inverses (plain and with random digit
//! permutations) in prime bases, their inverse, and Sobol' generator matrices built from
//! Joe & Kuo's primitive polynomials and initial direction numbers.
//!
//! The Sobol' data file `new-joe-kuo-6.21201.first1024.txt` next to this module holds the first
//! 1024 lines (header + dimensions 2..=1024) of Joe & Kuo's `new-joe-kuo-6.21201` table, byte for
//! byte (SHA-256 52eeb57738dd69f5e1f593f2085c4efb3fb410c3af241d5396d7a2bef60b9257). It is
//! distributed under the following licence:
//!
//! ```text
//! Copyright (c) 2008, Frances Y. Kuo and Stephen Joe
//! All rights reserved.
//!
//! Redistribution and use in source and binary forms, with or without
//! modification, are permitted provided that the following conditions are met:
//!
//!     * Redistributions of source code must retain the above copyright
//!       notice, this list of conditions and the following disclaimer.
//!
//!     * Redistributions in binary form must reproduce the above copyright
//!       notice, this list of conditions and the following disclaimer in the
//!       documentation and/or other materials provided with the distribution.
//!
//!     * Neither the names of the copyright holders nor the names of the
//!       University of New South Wales and the University of Waikato
//!       and its contributors may be used to endorse or promote products derived
//!       from this software without specific prior written permission.
//!
//! THIS SOFTWARE IS PROVIDED BY THE COPYRIGHT HOLDERS ``AS IS'' AND ANY
//! EXPRESS OR IMPLIED WARRANTIES, INCLUDING, BUT NOT LIMITED TO, THE IMPLIED
//! WARRANTIES OF MERCHANTABILITY AND FITNESS FOR A PARTICULAR PURPOSE ARE
//! DISCLAIMED. IN NO EVENT SHALL THE COPYRIGHT HOLDERS BE LIABLE FOR ANY
//! DIRECT, INDIRECT, INCIDENTAL, SPECIAL, EXEMPLARY, OR CONSEQUENTIAL DAMAGES
//! (INCLUDING, BUT NOT LIMITED TO, PROCUREMENT OF SUBSTITUTE GOODS OR SERVICES;
//! LOSS OF USE, DATA, OR PROFITS; OR BUSINESS INTERRUPTION) HOWEVER CAUSED AND
//! ON ANY THEORY OF LIABILITY, WHETHER IN CONTRACT, STRICT LIABILITY, OR TORT
//! (INCLUDING NEGLIGENCE OR OTHERWISE) ARISING IN ANY WAY OUT OF THE USE OF THIS
//! SOFTWARE, EVEN IF ADVISED OF THE POSSIBILITY OF SUCH DAMAGE.
//! ```
//!
//! The generator matrices themselves are computed here from that table with the standard
//! direction-number recurrence (Bratley & Fox; Joe & Kuo 2008).

use super::rng::{clamp_unit, Pcg32};
use std::sync::{Arc, OnceLock};

/// Number of prime bases (and so Halton dimensions) supported: the first 1000 primes.
pub const PRIME_TABLE_SIZE: usize = 1000;

/// Number of Sobol' dimensions with generator matrices (dimension 0 is van der Corput).
pub const NUM_SOBOL_DIMENSIONS: usize = 1024;

/// Number of columns (index bits) of each Sobol' generator matrix.
pub const SOBOL_MATRIX_COLUMNS: usize = 64;

/// The first [`PRIME_TABLE_SIZE`] primes (2, 3, 5, ...), computed once by a sieve.
pub fn primes() -> &'static [u32] {
    static PRIMES: OnceLock<Vec<u32>> = OnceLock::new();
    PRIMES.get_or_init(|| {
        // The 1000th prime is 7919.
        let limit = 8000usize;
        let mut composite = vec![false; limit];
        let mut out = Vec::with_capacity(PRIME_TABLE_SIZE);
        for n in 2..limit {
            if composite[n] {
                continue;
            }
            out.push(n as u32);
            if out.len() == PRIME_TABLE_SIZE {
                break;
            }
            let mut k = n * n;
            while k < limit {
                composite[k] = true;
                k += n;
            }
        }
        assert_eq!(out.len(), PRIME_TABLE_SIZE);
        out
    })
}

/// Radical inverse of `a` in a compile-time base (the division compiles to a multiply).
#[inline]
fn radical_inverse_const<const B: u64>(mut a: u64) -> f32 {
    let inv_base = 1.0 / B as f64;
    let mut reversed: u64 = 0;
    let mut inv_base_n = 1.0f64;
    while a != 0 {
        let next = a / B;
        let digit = a - next * B;
        reversed = reversed * B + digit;
        inv_base_n *= inv_base;
        a = next;
    }
    clamp_unit(reversed as f64 * inv_base_n)
}

/// Radical inverse of `a` in a run-time base.
#[inline]
fn radical_inverse_dyn(base: u64, mut a: u64) -> f32 {
    let inv_base = 1.0 / base as f64;
    let mut reversed: u64 = 0;
    let mut inv_base_n = 1.0f64;
    while a != 0 {
        let next = a / base;
        let digit = a - next * base;
        reversed = reversed * base + digit;
        inv_base_n *= inv_base;
        a = next;
    }
    clamp_unit(reversed as f64 * inv_base_n)
}

/// Scrambled radical inverse in a compile-time base (see [`scrambled_radical_inverse`]).
#[inline]
fn scrambled_const<const B: u64>(perm: &[u16], mut a: u64) -> f32 {
    let inv_base = 1.0 / B as f64;
    let mut reversed: u64 = 0;
    let mut inv_base_n = 1.0f64;
    while a != 0 {
        let next = a / B;
        let digit = a - next * B;
        reversed = reversed * B + perm[digit as usize] as u64;
        inv_base_n *= inv_base;
        a = next;
    }
    let tail = inv_base * perm[0] as f64 / (1.0 - inv_base);
    clamp_unit(inv_base_n * (reversed as f64 + tail))
}

#[inline]
fn scrambled_dyn(base: u64, perm: &[u16], mut a: u64) -> f32 {
    let inv_base = 1.0 / base as f64;
    let mut reversed: u64 = 0;
    let mut inv_base_n = 1.0f64;
    while a != 0 {
        let next = a / base;
        let digit = a - next * base;
        reversed = reversed * base + perm[digit as usize] as u64;
        inv_base_n *= inv_base;
        a = next;
    }
    let tail = inv_base * perm[0] as f64 / (1.0 - inv_base);
    clamp_unit(inv_base_n * (reversed as f64 + tail))
}

/// Dispatches the first primes to the constant-base versions.
macro_rules! dispatch_small_bases {
    ($index:expr, $f:ident, $dynf:expr, $args:tt; $($i:literal => $p:literal),* $(,)?) => {
        match $index {
            $($i => $f::<$p> $args,)*
            _ => $dynf,
        }
    };
}

/// The radical inverse of `a` in base `primes()[base_index]`: the digits of `a` mirrored about
/// the radix point, as a value in `[0, 1)`.
#[inline]
pub fn radical_inverse(base_index: usize, a: u64) -> f32 {
    if base_index == 0 {
        return super::rng::unit_f32_from_u64(a.reverse_bits());
    }
    dispatch_small_bases!(base_index, radical_inverse_const,
        radical_inverse_dyn(primes()[base_index] as u64, a), (a);
        1 => 3, 2 => 5, 3 => 7, 4 => 11, 5 => 13, 6 => 17, 7 => 19, 8 => 23, 9 => 29, 10 => 31,
        11 => 37, 12 => 41, 13 => 43, 14 => 47, 15 => 53, 16 => 59, 17 => 61, 18 => 67,
        19 => 71, 20 => 73, 21 => 79, 22 => 83, 23 => 89, 24 => 97, 25 => 101, 26 => 103,
        27 => 107, 28 => 109, 29 => 113, 30 => 127, 31 => 131)
}

/// The radical inverse of `a` in base `b = primes()[base_index]` with every digit `d` replaced
/// by `perm[d]` (a permutation of `[0, b)`), including the infinitely many leading zeros of `a`,
/// whose contribution `perm[0] / (b - 1) * b^-n` is added in closed form.
#[inline]
pub fn scrambled_radical_inverse(base_index: usize, perm: &[u16], a: u64) -> f32 {
    dispatch_small_bases!(base_index, scrambled_const,
        scrambled_dyn(primes()[base_index] as u64, perm, a), (perm, a);
        0 => 2, 1 => 3, 2 => 5, 3 => 7, 4 => 11, 5 => 13, 6 => 17, 7 => 19, 8 => 23, 9 => 29,
        10 => 31, 11 => 37, 12 => 41, 13 => 43, 14 => 47, 15 => 53, 16 => 59, 17 => 61,
        18 => 67, 19 => 71, 20 => 73, 21 => 79, 22 => 83, 23 => 89, 24 => 97, 25 => 101,
        26 => 103, 27 => 107, 28 => 109, 29 => 113, 30 => 127, 31 => 131)
}

/// The inverse of the radical inverse restricted to `n_digits` digits: given the integer
/// `inverse` whose base-`base` digits are the leading digits of a radical inverse, returns the
/// index whose lowest `n_digits` digits produce them.
#[inline]
pub fn inverse_radical_inverse(base: u64, mut inverse: u64, n_digits: u32) -> u64 {
    let mut index = 0;
    for _ in 0..n_digits {
        let digit = inverse % base;
        inverse /= base;
        index = index * base + digit;
    }
    index
}

/// Random digit permutations for every prime base, as used by the Halton sampler.
#[derive(Debug)]
pub struct DigitPermutations {
    data: Vec<u16>,
    offsets: Vec<usize>,
}

impl DigitPermutations {
    /// One uniformly random permutation of `[0, p)` for each of the first
    /// [`PRIME_TABLE_SIZE`] primes `p`, drawn (Fisher–Yates) from a PCG32 seeded by `seed`.
    pub fn new(seed: u64) -> DigitPermutations {
        let primes = primes();
        let total: usize = primes.iter().map(|&p| p as usize).sum();
        let mut data = Vec::with_capacity(total);
        let mut offsets = Vec::with_capacity(primes.len());
        let mut rng = Pcg32::new(seed, 0x4d59_5df4_d0f3_3173);
        for &p in primes {
            let start = data.len();
            offsets.push(start);
            data.extend(0..p as u16);
            let perm = &mut data[start..];
            for i in (1..p as usize).rev() {
                let j = rng.bounded(i as u32 + 1) as usize;
                perm.swap(i, j);
            }
        }
        DigitPermutations { data, offsets }
    }

    /// The permutation for base `primes()[base_index]`.
    #[inline]
    pub fn get(&self, base_index: usize) -> &[u16] {
        let start = self.offsets[base_index];
        &self.data[start..start + primes()[base_index] as usize]
    }

    /// Shared permutations for `seed`, computed once per seed per process (the table is
    /// ~7 MB, so samplers for the same seed share one copy).
    pub fn shared(seed: u64) -> Arc<DigitPermutations> {
        type Cache = std::sync::Mutex<Vec<(u64, Arc<DigitPermutations>)>>;
        static CACHE: OnceLock<Cache> = OnceLock::new();
        let cache = CACHE.get_or_init(|| std::sync::Mutex::new(Vec::new()));
        let mut guard = cache.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((_, p)) = guard.iter().find(|(s, _)| *s == seed) {
            return p.clone();
        }
        let p = Arc::new(DigitPermutations::new(seed));
        if guard.len() >= 4 {
            guard.remove(0);
        }
        guard.push((seed, p.clone()));
        p
    }
}

/// Sobol' generator matrices: for each dimension, 64 columns of 32 bits. Column `c` is the
/// contribution of index bit `c` to the 32-bit binary fraction of the sample (bit 31 is the
/// first binary digit).
pub struct SobolMatrices {
    columns: Vec<[u32; SOBOL_MATRIX_COLUMNS]>,
    /// For each dimension, the products of the matrix with every value of each 4-bit digit of
    /// the low 32 index bits: `nibbles[d][k][v]` = columns `4k..4k+4` applied to `v`. A sample
    /// is then 8 lookups instead of one XOR per set index bit (with an unpredictable loop).
    nibbles: Vec<[[u32; 16]; 8]>,
}

impl std::fmt::Debug for SobolMatrices {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "SobolMatrices({} dimensions)", self.columns.len())
    }
}

const JOE_KUO_TABLE: &str = include_str!("new-joe-kuo-6.21201.first1024.txt");

impl SobolMatrices {
    fn build() -> SobolMatrices {
        let mut columns = Vec::with_capacity(NUM_SOBOL_DIMENSIONS);
        // Dimension 0: the van der Corput sequence (identity matrix in bit-reversed order).
        let mut vdc = [0u32; SOBOL_MATRIX_COLUMNS];
        for (c, col) in vdc.iter_mut().enumerate().take(32) {
            *col = 1u32 << (31 - c);
        }
        columns.push(vdc);
        for line in JOE_KUO_TABLE.lines().skip(1) {
            let fields: Vec<u64> = line
                .split_whitespace()
                .map(|f| f.parse().expect("Sobol' table: bad number"))
                .collect();
            if fields.is_empty() {
                continue;
            }
            let s = fields[1] as usize;
            let a = fields[2];
            let m = &fields[3..];
            assert_eq!(m.len(), s, "Sobol' table: wrong number of direction numbers");
            // Direction numbers as 64-bit binary fractions: v[i] = m_i / 2^i (1-based i),
            // stored 0-based. The recurrence is exact in 64 bits for the first 64 of them.
            let mut v = [0u64; SOBOL_MATRIX_COLUMNS];
            for i in 0..SOBOL_MATRIX_COLUMNS {
                v[i] = if i < s {
                    m[i] << (63 - i)
                } else {
                    let mut x = v[i - s] ^ (v[i - s] >> s);
                    for k in 1..s {
                        if (a >> (s - 1 - k)) & 1 == 1 {
                            x ^= v[i - k];
                        }
                    }
                    x
                };
            }
            let mut cols = [0u32; SOBOL_MATRIX_COLUMNS];
            for (c, col) in cols.iter_mut().enumerate() {
                *col = (v[c] >> 32) as u32;
            }
            columns.push(cols);
        }
        assert_eq!(columns.len(), NUM_SOBOL_DIMENSIONS);
        let nibbles = columns
            .iter()
            .map(|cols| {
                let mut t = [[0u32; 16]; 8];
                for (k, tk) in t.iter_mut().enumerate() {
                    for v in 1..16usize {
                        // v without its lowest set bit, plus that bit's column.
                        tk[v] = tk[v & (v - 1)] ^ cols[4 * k + v.trailing_zeros() as usize];
                    }
                }
                t
            })
            .collect();
        SobolMatrices { columns, nibbles }
    }

    /// The matrices, built on first use from the embedded Joe & Kuo table.
    pub fn get() -> &'static SobolMatrices {
        static M: OnceLock<SobolMatrices> = OnceLock::new();
        M.get_or_init(SobolMatrices::build)
    }

    /// The 64 columns of dimension `dim` (< [`NUM_SOBOL_DIMENSIONS`]).
    #[inline]
    pub fn columns(&self, dim: usize) -> &[u32; SOBOL_MATRIX_COLUMNS] {
        &self.columns[dim]
    }

    /// Sample `index` of Sobol' dimension `dim`, as a 32-bit binary fraction (unscrambled).
    #[inline]
    pub fn sample_u32(&self, index: u64, dim: usize) -> u32 {
        let t = &self.nibbles[dim];
        let lo = index as u32;
        let mut v = 0u32;
        for (k, tk) in t.iter().enumerate() {
            v ^= tk[((lo >> (4 * k)) & 15) as usize];
        }
        // Index bits above 32, one column each.
        v ^ multiply_generator(&self.columns[dim], index & !u64::from(u32::MAX))
    }
}

/// Multiplies a generator matrix (columns as 32-bit words) by the bit vector `a` over GF(2).
#[inline]
pub fn multiply_generator(columns: &[u32; SOBOL_MATRIX_COLUMNS], mut a: u64) -> u32 {
    let mut v = 0u32;
    while a != 0 {
        v ^= columns[a.trailing_zeros() as usize];
        a &= a - 1;
    }
    v
}
