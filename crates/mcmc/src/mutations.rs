//! Ready-made mutations (§3.2 of the notes) for scalar states, plus the generic independence
//! sampler of eq. 3.6.

use crate::metropolis::{Mutation, Proposal};
use crate::rng::Rng;

/// A fresh uniform sample on `[lo, hi)`, ignoring `x` (mutate₁ of §3.4 on `[0, 1)`):
/// `T(x→y) = 1/(hi − lo)` on the interval. Symmetric.
#[derive(Clone, Debug, PartialEq)]
pub struct UniformIndependent {
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
}

impl UniformIndependent {
    /// Uniform on `[0, 1)`: mutate₁ of §3.4, `T = 1`.
    pub fn unit() -> Self {
        UniformIndependent { lo: 0.0, hi: 1.0 }
    }
}

impl Mutation<f64> for UniformIndependent {
    fn name(&self) -> String {
        "uniform".into()
    }
    fn is_symmetric(&self) -> bool {
        true
    }
    fn propose(&mut self, _x: &f64, rng: &mut Rng) -> Proposal<f64> {
        Proposal::symmetric(rng.uniform_range(self.lo, self.hi))
    }
    fn density(&self, _x: &f64, y: &f64) -> f64 {
        if *y >= self.lo && *y <= self.hi {
            1.0 / (self.hi - self.lo)
        } else {
            0.0
        }
    }
}

/// `y = x + width·(ξ − 0.5)` without wrapping (mutate₂ of §3.4 with `width = 0.1`):
/// `T(x→y) = 1/width` when `|x − y| ≤ width/2`, else 0. Symmetric. Proposals can leave the
/// domain of `f`; the target must return 0 there, and such proposals are rejected.
#[derive(Clone, Debug, PartialEq)]
pub struct UniformPerturbation {
    /// Width of the proposal window.
    pub width: f64,
}

impl Mutation<f64> for UniformPerturbation {
    fn name(&self) -> String {
        format!("perturb ±{}", self.width / 2.0)
    }
    fn is_symmetric(&self) -> bool {
        true
    }
    fn propose(&mut self, x: &f64, rng: &mut Rng) -> Proposal<f64> {
        Proposal::symmetric(x + self.width * (rng.uniform_f64() - 0.5))
    }
    fn density(&self, x: &f64, y: &f64) -> f64 {
        // A small slack absorbs the rounding of x + width(ξ − 0.5).
        if (x - y).abs() <= 0.5 * self.width * (1.0 + 1e-12) {
            1.0 / self.width
        } else {
            0.0
        }
    }
}

/// The perturbation of eq. 3.5 on the unit circle: `y = (x ± s·ξ) mod 1`, i.e. uniform on the
/// arc of half-width `s` (`0 < s ≤ 0.5`) around `x`: `T = 1/(2s)` within circular distance `s`.
/// Symmetric.
#[derive(Clone, Debug, PartialEq)]
pub struct WrappedPerturbation {
    /// The scale `s`.
    pub s: f64,
}

impl Mutation<f64> for WrappedPerturbation {
    fn name(&self) -> String {
        format!("perturb ±{} mod 1", self.s)
    }
    fn is_symmetric(&self) -> bool {
        true
    }
    fn propose(&mut self, x: &f64, rng: &mut Rng) -> Proposal<f64> {
        let d = self.s * (2.0 * rng.uniform_f64() - 1.0);
        Proposal::symmetric((x + d).rem_euclid(1.0))
    }
    fn density(&self, x: &f64, y: &f64) -> f64 {
        let d = (x - y).rem_euclid(1.0);
        let d = d.min(1.0 - d);
        if d <= self.s * (1.0 + 1e-12) {
            1.0 / (2.0 * self.s)
        } else {
            0.0
        }
    }
}

/// An independence sampler (eq. 3.6): `y ~ p` regardless of `x`, so `T(x→y) = p(y)`. Not
/// symmetric: the acceptance uses `p(x)/p(y)`.
pub struct IndependentSampler<G, D> {
    name: String,
    sample: G,
    pdf: D,
}

impl<G, D> std::fmt::Debug for IndependentSampler<G, D> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("IndependentSampler").field("name", &self.name).finish()
    }
}

impl<G, D> IndependentSampler<G, D> {
    /// A sampler drawing with `sample` whose density is `pdf`.
    pub fn new(name: impl Into<String>, sample: G, pdf: D) -> Self {
        IndependentSampler {
            name: name.into(),
            sample,
            pdf,
        }
    }
}

impl<S, G, D> Mutation<S> for IndependentSampler<G, D>
where
    G: FnMut(&mut Rng) -> S,
    D: Fn(&S) -> f64,
{
    fn name(&self) -> String {
        self.name.clone()
    }
    fn propose(&mut self, x: &S, rng: &mut Rng) -> Proposal<S> {
        let y = (self.sample)(rng);
        let forward = (self.pdf)(&y);
        let backward = (self.pdf)(x);
        Proposal::with_densities(y, forward, backward)
    }
    fn density(&self, _x: &S, y: &S) -> f64 {
        (self.pdf)(y)
    }
}
