//! A medium of constant coefficients (pbrt-v3's `HomogeneousMedium`, PBRT 3rd ed. §15.2.1).

use super::MediumSample;
use crate::spectrum::Rgb;

/// Constant absorption and scattering coefficients (per unit of world distance).
#[derive(Clone, Debug, PartialEq)]
pub struct HomogeneousMedium {
    /// Absorption coefficient σa.
    pub sigma_a: Rgb,
    /// Scattering coefficient σs.
    pub sigma_s: Rgb,
    /// Extinction coefficient σt = σa + σs.
    pub sigma_t: Rgb,
}

/// `exp(−σ d)` per channel, with `0 · ∞ = 0` (a channel without extinction transmits fully
/// along an infinite ray).
#[inline]
pub(super) fn beer_lambert(sigma_t: Rgb, d: f32) -> Rgb {
    let one = |s: f32| if s == 0.0 { 1.0 } else { (-s * d).exp() };
    Rgb::new(one(sigma_t.r), one(sigma_t.g), one(sigma_t.b))
}

impl HomogeneousMedium {
    /// The medium with coefficients `sigma_a` and `sigma_s`.
    pub fn new(sigma_a: Rgb, sigma_s: Rgb) -> HomogeneousMedium {
        HomogeneousMedium {
            sigma_a,
            sigma_s,
            sigma_t: sigma_a + sigma_s,
        }
    }

    /// Transmittance over a distance `d`: exactly `exp(−σt d)`.
    #[inline]
    pub fn tr(&self, d: f32) -> Rgb {
        beer_lambert(self.sigma_t, d)
    }

    /// Free-flight sampling over a segment of length `t_max` (pbrt-v3's scheme): a channel `c`
    /// is chosen uniformly and the distance drawn with density `σt_c exp(−σt_c t)`; the density
    /// of the result is that averaged over the channels, so the weight is
    /// `Tr σs / avg(σt Tr)` at a scattering point and `Tr / avg(Tr)` past the segment.
    pub fn sample(&self, t_max: f32, u: &mut impl FnMut() -> f32) -> MediumSample {
        let channel = ((u() * 3.0) as usize).min(2);
        let s = self.sigma_t[channel];
        let u_dist = u();
        let dist = if s > 0.0 {
            -(1.0 - u_dist).ln() / s
        } else {
            f32::INFINITY
        };
        let scattered = dist < t_max;
        let t = if scattered { dist } else { t_max };
        let tr = self.tr(t);
        let density = if scattered { self.sigma_t * tr } else { tr };
        let pdf = density.average();
        let weight = if scattered { tr * self.sigma_s } else { tr };
        MediumSample {
            t,
            scattered,
            beta: if pdf > 0.0 { weight / pdf } else { Rgb::BLACK },
        }
    }
}
