//! Fresnel reflectance: dielectric, conductor and the no-op "always 1" (pbrt-v3's `Fresnel`).

use crate::spectrum::Rgb;

/// Unpolarised Fresnel reflectance of a dielectric interface.
///
/// `cos_theta_i` is the cosine of the incident direction with the normal on the `eta_i` side;
/// a negative cosine means the direction is on the `eta_t` side and the indices are swapped.
/// Returns 1 under total internal reflection.
pub fn fr_dielectric(cos_theta_i: f32, eta_i: f32, eta_t: f32) -> f32 {
    let mut cos_i = cos_theta_i.clamp(-1.0, 1.0);
    let (mut ei, mut et) = (eta_i, eta_t);
    if cos_i <= 0.0 {
        std::mem::swap(&mut ei, &mut et);
        cos_i = cos_i.abs();
    }
    let sin_i = (1.0 - cos_i * cos_i).max(0.0).sqrt();
    let sin_t = ei / et * sin_i;
    if sin_t.is_nan() || sin_t >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin_t * sin_t).max(0.0).sqrt();
    let par = (et * cos_i - ei * cos_t) / (et * cos_i + ei * cos_t);
    let perp = (ei * cos_i - et * cos_t) / (ei * cos_i + et * cos_t);
    let r = 0.5 * (par * par + perp * perp);
    if r.is_finite() {
        r
    } else {
        1.0
    }
}

/// Fresnel reflectance of a conductor with complex index `eta + i k` (per channel) under a
/// dielectric of index `eta_i` (Lagarde's formulation, as pbrt-v3's `FrConductor`).
pub fn fr_conductor(cos_theta_i: f32, eta_i: Rgb, eta_t: Rgb, k: Rgb) -> Rgb {
    let c = cos_theta_i.clamp(-1.0, 1.0);
    let mut out = [0.0f32; 3];
    for (ch, o) in out.iter_mut().enumerate() {
        let eta = eta_t[ch] / eta_i[ch];
        let etak = k[ch] / eta_i[ch];
        let c2 = c * c;
        let s2 = 1.0 - c2;
        let eta2 = eta * eta;
        let etak2 = etak * etak;
        let t0 = eta2 - etak2 - s2;
        let a2pb2 = (t0 * t0 + 4.0 * eta2 * etak2).max(0.0).sqrt();
        let t1 = a2pb2 + c2;
        let a = (0.5 * (a2pb2 + t0)).max(0.0).sqrt();
        let t2 = 2.0 * c * a;
        let rs = (t1 - t2) / (t1 + t2);
        let t3 = c2 * a2pb2 + s2 * s2;
        let t4 = t2 * s2;
        let rp = rs * (t3 - t4) / (t3 + t4);
        let v = 0.5 * (rp + rs);
        *o = if v.is_finite() { v } else { 1.0 };
    }
    Rgb::new(out[0], out[1], out[2])
}

/// A Fresnel term attached to a reflective lobe.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Fresnel {
    /// Reflects everything (pbrt-v3's `FresnelNoOp`, used by `mirror`).
    NoOp,
    /// A dielectric interface with indices `eta_i` (outside, the side of +n) and `eta_t`.
    Dielectric {
        /// Index on the side of the normal.
        eta_i: f32,
        /// Index on the other side.
        eta_t: f32,
    },
    /// A conductor (pbrt-v3's `FresnelConductor`): evaluated at |cos θ|.
    Conductor {
        /// Index of the outside medium.
        eta_i: Rgb,
        /// Real part of the conductor's index.
        eta_t: Rgb,
        /// Absorption coefficient (imaginary part of the index).
        k: Rgb,
    },
}

impl Fresnel {
    /// The reflectance for a direction at `cos_theta_i` to the (local) normal.
    pub fn evaluate(&self, cos_theta_i: f32) -> Rgb {
        match *self {
            Fresnel::NoOp => Rgb::WHITE,
            Fresnel::Dielectric { eta_i, eta_t } => Rgb::splat(fr_dielectric(cos_theta_i, eta_i, eta_t)),
            Fresnel::Conductor { eta_i, eta_t, k } => fr_conductor(cos_theta_i.abs(), eta_i, eta_t, k),
        }
    }
}
