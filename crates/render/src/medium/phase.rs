//! The Henyey–Greenstein phase function (PBRT 3rd ed. §11.3.1), with pbrt-v3's convention:
//! both directions point away from the scattering point, so `cos θ = wo · wi` is −1 for light
//! that keeps going straight, and `g > 0` (forward scattering) makes `p` largest there.

use crate::geometry::{spherical_direction, Frame, Vec2, Vec3};
use std::f32::consts::PI;

/// The Henyey–Greenstein density in `cos θ = wo · wi` (pbrt-v3's `PhaseHG`): per steradian,
/// `(1 − g²) / (4π (1 + g² + 2g cos θ)^{3/2})`; it integrates to 1 over the sphere.
#[inline]
pub fn phase_hg(cos_theta: f32, g: f32) -> f32 {
    let denom = 1.0 + g * g + 2.0 * g * cos_theta;
    (1.0 - g * g) / (4.0 * PI * denom * denom.max(0.0).sqrt())
}

/// A Henyey–Greenstein phase function with asymmetry `g ∈ (−1, 1)` (the mean cosine between
/// the incident propagation direction and the scattered one).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HenyeyGreenstein {
    /// The asymmetry parameter.
    pub g: f32,
}

/// A direction sampled from a phase function.
#[derive(Clone, Copy, Debug)]
pub struct PhaseSample {
    /// The sampled direction (unit, away from the scattering point).
    pub wi: Vec3,
    /// The phase function's value there, which is also its density (per steradian): the
    /// sampling is exact.
    pub p: f32,
}

impl HenyeyGreenstein {
    /// The phase function with asymmetry `g`.
    pub fn new(g: f32) -> HenyeyGreenstein {
        HenyeyGreenstein { g }
    }

    /// `p(wo, wi)` per steradian.
    #[inline]
    pub fn p(&self, wo: Vec3, wi: Vec3) -> f32 {
        phase_hg(wo.dot(wi), self.g)
    }

    /// Samples `wi` with density exactly `p(wo, ·)` by inverting the CDF of the angle to the
    /// propagation direction `−wo`: with `μ = cos` of that angle,
    /// `μ = (1 + g² − ((1 − g²) / (1 − g + 2gu))²) / (2g)` (`μ = 2u − 1` as `g → 0`).
    pub fn sample_p(&self, wo: Vec3, u: Vec2) -> PhaseSample {
        let g = self.g;
        let mu = if g.abs() < 1e-3 {
            2.0 * u.x - 1.0
        } else {
            let s = (1.0 - g * g) / (1.0 - g + 2.0 * g * u.x);
            (1.0 + g * g - s * s) / (2.0 * g)
        }
        .clamp(-1.0, 1.0);
        let sin = (1.0 - mu * mu).max(0.0).sqrt();
        let frame = Frame::from_normal(-wo);
        let wi = frame.to_world(spherical_direction(sin, mu, 2.0 * PI * u.y));
        // wo · wi = −μ.
        PhaseSample {
            wi,
            p: phase_hg(-mu, g),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hg_is_normalised_and_forward_for_positive_g() {
        for g in [-0.7f32, 0.0, 0.3, 0.9] {
            // ∫ p dω = 2π ∫_{-1}^{1} p(μ) dμ, midpoint rule on 200 000 intervals.
            let n = 200_000;
            let sum: f64 = (0..n)
                .map(|i| phase_hg(-1.0 + (i as f32 + 0.5) * 2.0 / n as f32, g) as f64)
                .sum();
            let integral = 2.0 * std::f64::consts::PI * sum * 2.0 / n as f64;
            assert!((integral - 1.0).abs() < 1e-3, "g = {g}: ∫p = {integral}");
        }
        let hg = HenyeyGreenstein::new(0.5);
        let wo = Vec3::Z;
        assert!(
            hg.p(wo, -Vec3::Z) > hg.p(wo, Vec3::Z),
            "g > 0 scatters forward (wi ≈ −wo)"
        );
    }

    #[test]
    fn sampled_density_is_the_value() {
        let hg = HenyeyGreenstein::new(0.6);
        let wo = Vec3::new(0.3, -0.4, 0.866).normalize();
        for i in 0..50 {
            let u = Vec2::new((i as f32 + 0.5) / 50.0, (i as f32 * 0.37) % 1.0);
            let s = hg.sample_p(wo, u);
            assert!((s.wi.length() - 1.0).abs() < 1e-4);
            assert!(
                (s.p - hg.p(wo, s.wi)).abs() <= 1e-3 * s.p,
                "{} vs {}",
                s.p,
                hg.p(wo, s.wi)
            );
        }
    }
}
