//! Acceptance-rejection sampling (von Neumann), §2.1 of the notes.
//!
//! Both variants draw a candidate X and accept it with probability `f(X) / bound(X)`:
//!
//! * (a) [`sample_uniform_bound`]: X ~ U(a, b), bound f_max, acceptance rate
//!   `∫f / (f_max (b − a))`;
//! * (b) [`sample_envelope`]: X ~ g, bound c·g(X) ≥ f(X), acceptance rate `∫f / c`.
//!
//! The accepted X are exactly distributed as `f / ∫f` *provided the bound holds*; an observed
//! `f(X) > bound` is therefore reported as [`McmcError::BoundExceeded`] instead of silently
//! producing biased samples, and a negative/NaN `f` as [`McmcError::InvalidTarget`].

use crate::error::{check_density, check_target, McmcError, Result};
use crate::rng::Rng;

/// Consecutive rejections after which sampling gives up with
/// [`McmcError::TooManyRejections`] (an `f` that is zero almost everywhere, or a bound that is
/// astronomically loose).
pub const MAX_CONSECUTIVE_REJECTIONS: u64 = 100_000_000;

/// Samples and counts from acceptance-rejection sampling.
#[derive(Clone, Debug, PartialEq)]
pub struct RejectionSamples<S> {
    /// The accepted samples, in order.
    pub samples: Vec<S>,
    /// Number of candidates drawn.
    pub proposals: u64,
}

impl<S> RejectionSamples<S> {
    /// Accepted / proposed.
    pub fn acceptance_rate(&self) -> f64 {
        self.samples.len() as f64 / self.proposals as f64
    }
}

/// Variant (a): `count` samples of `f` on `[a, b]` from uniform candidates X ~ U(a, b) and
/// Y ~ U(0, f_max), accepting X when `Y < f(X)`.
pub fn sample_uniform_bound<F>(
    f: F,
    a: f64,
    b: f64,
    f_max: f64,
    count: usize,
    rng: &mut Rng,
) -> Result<RejectionSamples<f64>>
where
    F: Fn(f64) -> f64,
{
    if !(a.is_finite() && b.is_finite() && a < b) {
        return Err(McmcError::InvalidArgument(format!(
            "interval [{a}, {b}] must be finite with a < b"
        )));
    }
    if !(f_max.is_finite() && f_max > 0.0) {
        return Err(McmcError::InvalidArgument(format!(
            "f_max = {f_max} must be finite and > 0"
        )));
    }
    let mut samples = Vec::with_capacity(count);
    let mut proposals = 0u64;
    let mut since_accept = 0u64;
    while samples.len() < count {
        let x = rng.uniform_range(a, b);
        let y = rng.uniform_f64() * f_max;
        proposals += 1;
        let fx = check_target(f(x), || format!("rejection sampling at x = {x}"))?;
        if fx > f_max {
            return Err(McmcError::BoundExceeded {
                at: format!("{x}"),
                f: fx,
                bound: f_max,
            });
        }
        if y < fx {
            samples.push(x);
            since_accept = 0;
        } else {
            since_accept += 1;
            if since_accept >= MAX_CONSECUTIVE_REJECTIONS {
                return Err(McmcError::TooManyRejections {
                    proposals: since_accept,
                });
            }
        }
    }
    Ok(RejectionSamples { samples, proposals })
}

/// Variant (b): `count` samples of `f` from candidates X ~ g (drawn by `sample_g`, with density
/// `g`), accepting X with probability `f(X) / (c·g(X))`. Requires `c·g ≥ f` everywhere; works for
/// any state type.
pub fn sample_envelope<S, F, G, D>(
    f: F,
    mut sample_g: G,
    g: D,
    c: f64,
    count: usize,
    rng: &mut Rng,
) -> Result<RejectionSamples<S>>
where
    S: std::fmt::Debug,
    F: Fn(&S) -> f64,
    G: FnMut(&mut Rng) -> S,
    D: Fn(&S) -> f64,
{
    if !(c.is_finite() && c > 0.0) {
        return Err(McmcError::InvalidArgument(format!(
            "envelope constant c = {c} must be finite and > 0"
        )));
    }
    let mut samples = Vec::with_capacity(count);
    let mut proposals = 0u64;
    let mut since_accept = 0u64;
    while samples.len() < count {
        let x = sample_g(rng);
        proposals += 1;
        let gx = check_density(g(&x), "envelope density g")?;
        let fx = check_target(f(&x), || format!("rejection sampling at {x:?}"))?;
        let bound = c * gx;
        if fx > bound {
            return Err(McmcError::BoundExceeded {
                at: format!("{x:?}"),
                f: fx,
                bound,
            });
        }
        // Accept with probability f/(c g): Y ~ U(0, c g(X)), accept if Y < f(X).
        if rng.uniform_f64() * bound < fx {
            samples.push(x);
            since_accept = 0;
        } else {
            since_accept += 1;
            if since_accept >= MAX_CONSECUTIVE_REJECTIONS {
                return Err(McmcError::TooManyRejections {
                    proposals: since_accept,
                });
            }
        }
    }
    Ok(RejectionSamples { samples, proposals })
}
