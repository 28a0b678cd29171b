//! The individual scattering lobes (pbrt-v3's `BxDF`s) in the local shading frame (z = n).

use super::fresnel::{fr_dielectric, Fresnel};
use super::microfacet::{cos_phi, sin_phi, sin_theta, TrowbridgeReitz};
use super::{BxdfFlags, TransportMode};
use crate::geometry::{refract, Vec2, Vec3};
use crate::sampling::{cosine_sample_hemisphere, ONE_MINUS_EPSILON};
use crate::spectrum::Rgb;
use std::f32::consts::FRAC_1_PI;

/// One lobe of a BSDF, in local coordinates. All variants are plain data (no allocation).
///
/// Lobes that transmit take the [`TransportMode`] per call: in `Radiance` mode transmission
/// is scaled by (η_i/η_t)² as in pbrt-v3 (non-symmetric scattering, Veach §5.2), in
/// `Importance` mode it is not.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bxdf {
    /// Lambertian reflection R/π.
    Lambertian {
        /// Reflectance.
        r: Rgb,
    },
    /// Lambertian transmission T/π (used by `translucent`).
    LambertianTransmission {
        /// Transmittance.
        t: Rgb,
    },
    /// Oren–Nayar rough diffuse reflection (pbrt-v3's qualitative model).
    OrenNayar {
        /// Reflectance.
        r: Rgb,
        /// The model's A coefficient.
        a: f32,
        /// The model's B coefficient.
        b: f32,
    },
    /// Torrance–Sparrow microfacet reflection with a Trowbridge–Reitz distribution.
    MicrofacetReflection {
        /// Scale.
        r: Rgb,
        /// Normal distribution.
        distrib: TrowbridgeReitz,
        /// Fresnel term.
        fresnel: Fresnel,
    },
    /// Walter et al.'s microfacet transmission through a dielectric interface.
    MicrofacetTransmission {
        /// Scale.
        t: Rgb,
        /// Normal distribution.
        distrib: TrowbridgeReitz,
        /// Index above the surface (side of +n).
        eta_a: f32,
        /// Index below the surface.
        eta_b: f32,
    },
    /// Perfect mirror reflection (a delta lobe).
    SpecularReflection {
        /// Scale.
        r: Rgb,
        /// Fresnel term.
        fresnel: Fresnel,
    },
    /// Perfect specular transmission through a dielectric interface (a delta lobe).
    SpecularTransmission {
        /// Scale.
        t: Rgb,
        /// Index above the surface.
        eta_a: f32,
        /// Index below the surface.
        eta_b: f32,
    },
    /// Smooth dielectric: specular reflection and transmission chosen by the Fresnel
    /// reflectance (pbrt-v3's `FresnelSpecular`).
    FresnelSpecular {
        /// Reflection scale.
        r: Rgb,
        /// Transmission scale.
        t: Rgb,
        /// Index above the surface.
        eta_a: f32,
        /// Index below the surface.
        eta_b: f32,
    },
    /// Ashikhmin–Shirley's diffuse + glossy coating (pbrt-v3's `FresnelBlend`, `substrate`).
    FresnelBlend {
        /// Diffuse reflectance.
        rd: Rgb,
        /// Specular reflectance at normal incidence.
        rs: Rgb,
        /// Normal distribution.
        distrib: TrowbridgeReitz,
    },
}

/// A direction sampled from one lobe, in local coordinates.
#[derive(Clone, Copy, Debug)]
pub struct LocalSample {
    /// Sampled direction.
    pub wi: Vec3,
    /// Lobe value.
    pub f: Rgb,
    /// Density (solid angle) or, for delta lobes, the discrete probability.
    pub pdf: f32,
    /// The kind of scattering sampled.
    pub flags: BxdfFlags,
}

#[inline]
fn same_hemisphere(a: Vec3, b: Vec3) -> bool {
    a.z * b.z > 0.0
}

#[inline]
fn pow5(v: f32) -> f32 {
    (v * v) * (v * v) * v
}

/// The generalised half vector of refraction (oriented to +z) and η = η_i-side / η_o-side, or
/// `None` for degenerate configurations and back-facing microfacets.
fn transmission_half(wo: Vec3, wi: Vec3, eta_a: f32, eta_b: f32) -> Option<(Vec3, f32)> {
    if same_hemisphere(wo, wi) || wo.z == 0.0 || wi.z == 0.0 {
        return None;
    }
    let eta = if wo.z > 0.0 { eta_b / eta_a } else { eta_a / eta_b };
    let mut wh = (wo + wi * eta).normalize_or_zero();
    if wh == Vec3::ZERO {
        return None;
    }
    if wh.z < 0.0 {
        wh = -wh;
    }
    // pbrt-v3 omits this test; configurations it rejects are never produced by sampling, so
    // without it f and pdf carry mass the sampler cannot reach (pbrt-v4 and Mitsuba test it).
    if wo.dot(wh) * wo.z <= 0.0 || wi.dot(wh) * wi.z <= 0.0 {
        return None;
    }
    Some((wh, eta))
}

impl Bxdf {
    /// An Oren–Nayar lobe for reflectance `r` and roughness σ in degrees (pbrt-v3's
    /// `OrenNayar` constructor: A = 1 − σ²/(2(σ² + 0.33)), B = 0.45σ²/(σ² + 0.09), σ in radians).
    pub fn oren_nayar(r: Rgb, sigma_degrees: f32) -> Bxdf {
        let s = sigma_degrees.to_radians();
        let s2 = s * s;
        Bxdf::OrenNayar {
            r,
            a: 1.0 - s2 / (2.0 * (s2 + 0.33)),
            b: 0.45 * s2 / (s2 + 0.09),
        }
    }

    /// The kind of scattering of this lobe.
    pub fn flags(&self) -> BxdfFlags {
        use BxdfFlags as F;
        match self {
            Bxdf::Lambertian { .. } | Bxdf::OrenNayar { .. } => F::REFLECTION | F::DIFFUSE,
            Bxdf::LambertianTransmission { .. } => F::TRANSMISSION | F::DIFFUSE,
            Bxdf::MicrofacetReflection { .. } | Bxdf::FresnelBlend { .. } => F::REFLECTION | F::GLOSSY,
            Bxdf::MicrofacetTransmission { .. } => F::TRANSMISSION | F::GLOSSY,
            Bxdf::SpecularReflection { .. } => F::REFLECTION | F::SPECULAR,
            Bxdf::SpecularTransmission { .. } => F::TRANSMISSION | F::SPECULAR,
            Bxdf::FresnelSpecular { .. } => F::REFLECTION | F::TRANSMISSION | F::SPECULAR,
        }
    }

    /// The lobe's value for the pair of local directions (0 for delta lobes).
    pub fn f(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> Rgb {
        match *self {
            Bxdf::Lambertian { r } => r * FRAC_1_PI,
            Bxdf::LambertianTransmission { t } => t * FRAC_1_PI,
            Bxdf::OrenNayar { r, a, b } => {
                let sin_i = sin_theta(wi);
                let sin_o = sin_theta(wo);
                let mut max_cos = 0.0;
                if sin_i > 1e-4 && sin_o > 1e-4 {
                    let d = cos_phi(wi) * cos_phi(wo) + sin_phi(wi) * sin_phi(wo);
                    max_cos = d.max(0.0);
                }
                let (ci, co) = (wi.z.abs(), wo.z.abs());
                let (sin_alpha, tan_beta) = if ci > co {
                    (sin_o, sin_i / ci)
                } else {
                    (sin_i, if co > 0.0 { sin_o / co } else { 0.0 })
                };
                r * (FRAC_1_PI * (a + b * max_cos * sin_alpha * tan_beta))
            }
            Bxdf::MicrofacetReflection { r, distrib, fresnel } => {
                let (co, ci) = (wo.z.abs(), wi.z.abs());
                if co == 0.0 || ci == 0.0 {
                    return Rgb::BLACK;
                }
                let wh = (wo + wi).normalize_or_zero();
                if wh == Vec3::ZERO {
                    return Rgb::BLACK;
                }
                let fr = fresnel.evaluate(wi.dot(wh));
                r * fr * (distrib.d(wh) * distrib.g(wo, wi) / (4.0 * ci * co))
            }
            Bxdf::MicrofacetTransmission {
                t,
                distrib,
                eta_a,
                eta_b,
            } => {
                let Some((wh, eta)) = transmission_half(wo, wi, eta_a, eta_b) else {
                    return Rgb::BLACK;
                };
                let fr = fr_dielectric(wo.dot(wh), eta_a, eta_b);
                let sqrt_denom = wo.dot(wh) + eta * wi.dot(wh);
                let factor = match mode {
                    TransportMode::Radiance => 1.0 / eta,
                    TransportMode::Importance => 1.0,
                };
                let v = distrib.d(wh)
                    * distrib.g(wo, wi)
                    * eta
                    * eta
                    * wi.dot(wh).abs()
                    * wo.dot(wh).abs()
                    * factor
                    * factor
                    / (wi.z * wo.z * sqrt_denom * sqrt_denom);
                t * ((1.0 - fr) * v.abs())
            }
            Bxdf::FresnelBlend { rd, rs, distrib } => {
                let (ci, co) = (wi.z.abs(), wo.z.abs());
                let diffuse = rd
                    * (Rgb::WHITE - rs)
                    * ((28.0 / (23.0 * std::f32::consts::PI))
                        * (1.0 - pow5(1.0 - 0.5 * ci))
                        * (1.0 - pow5(1.0 - 0.5 * co)));
                let wh = (wi + wo).normalize_or_zero();
                if wh == Vec3::ZERO {
                    return Rgb::BLACK;
                }
                let denom = 4.0 * wi.dot(wh).abs() * ci.max(co);
                if denom == 0.0 {
                    return diffuse;
                }
                let cos_d = wi.dot(wh);
                let schlick = rs + (Rgb::WHITE - rs) * pow5(1.0 - cos_d);
                diffuse + schlick * (distrib.d(wh) / denom)
            }
            Bxdf::SpecularReflection { .. } | Bxdf::SpecularTransmission { .. } | Bxdf::FresnelSpecular { .. } => {
                Rgb::BLACK
            }
        }
    }

    /// The density with which [`sample_f`](Self::sample_f) picks `wi` (0 for delta lobes).
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        match *self {
            Bxdf::Lambertian { .. } | Bxdf::OrenNayar { .. } => {
                if same_hemisphere(wo, wi) {
                    wi.z.abs() * FRAC_1_PI
                } else {
                    0.0
                }
            }
            Bxdf::LambertianTransmission { .. } => {
                if !same_hemisphere(wo, wi) {
                    wi.z.abs() * FRAC_1_PI
                } else {
                    0.0
                }
            }
            Bxdf::MicrofacetReflection { distrib, .. } => {
                if !same_hemisphere(wo, wi) {
                    return 0.0;
                }
                let wh = (wo + wi).normalize_or_zero();
                let d = wo.dot(wh);
                if wh == Vec3::ZERO || d <= 0.0 {
                    return 0.0;
                }
                distrib.pdf(wo, wh) / (4.0 * d)
            }
            Bxdf::MicrofacetTransmission {
                distrib, eta_a, eta_b, ..
            } => {
                let Some((wh, eta)) = transmission_half(wo, wi, eta_a, eta_b) else {
                    return 0.0;
                };
                let sqrt_denom = wo.dot(wh) + eta * wi.dot(wh);
                let dwh_dwi = (eta * eta * wi.dot(wh) / (sqrt_denom * sqrt_denom)).abs();
                distrib.pdf(wo, wh) * dwh_dwi
            }
            Bxdf::FresnelBlend { distrib, .. } => {
                if !same_hemisphere(wo, wi) {
                    return 0.0;
                }
                let wh = (wo + wi).normalize_or_zero();
                let d = wo.dot(wh);
                let spec = if wh == Vec3::ZERO || d <= 0.0 {
                    0.0
                } else {
                    distrib.pdf(wo, wh) / (4.0 * d)
                };
                0.5 * (wi.z.abs() * FRAC_1_PI + spec)
            }
            Bxdf::SpecularReflection { .. } | Bxdf::SpecularTransmission { .. } | Bxdf::FresnelSpecular { .. } => 0.0,
        }
    }

    /// `(pdf(a, b), pdf(b, a))`, with one dispatch for the diffuse lobes.
    #[inline]
    pub(crate) fn pdf_pair(&self, a: Vec3, b: Vec3) -> (f32, f32) {
        match *self {
            Bxdf::Lambertian { .. } | Bxdf::OrenNayar { .. } => {
                if same_hemisphere(a, b) {
                    (b.z.abs() * FRAC_1_PI, a.z.abs() * FRAC_1_PI)
                } else {
                    (0.0, 0.0)
                }
            }
            _ => (self.pdf(a, b), self.pdf(b, a)),
        }
    }

    /// Samples an incident direction for `wo` with the 2D sample `u` (pbrt-v3's
    /// `BxDF::Sample_f` of each lobe). `None` when no direction results (below the horizon,
    /// total internal reflection, zero density).
    pub fn sample_f(&self, wo: Vec3, u: Vec2, mode: TransportMode) -> Option<LocalSample> {
        if wo.z == 0.0 {
            return None;
        }
        let flags = self.flags();
        let from_wi = |wi: Vec3| -> Option<LocalSample> {
            let pdf = self.pdf(wo, wi);
            if pdf.is_nan() || pdf <= 0.0 || !pdf.is_finite() {
                return None;
            }
            Some(LocalSample {
                wi,
                f: self.f(wo, wi, mode),
                pdf,
                flags,
            })
        };
        match *self {
            Bxdf::Lambertian { .. } | Bxdf::OrenNayar { .. } => {
                let mut wi = cosine_sample_hemisphere(u);
                if wo.z < 0.0 {
                    wi.z = -wi.z;
                }
                from_wi(wi)
            }
            Bxdf::LambertianTransmission { .. } => {
                let mut wi = cosine_sample_hemisphere(u);
                if wo.z > 0.0 {
                    wi.z = -wi.z;
                }
                from_wi(wi)
            }
            Bxdf::MicrofacetReflection { distrib, .. } => {
                let wh = distrib.sample_wh(wo, u);
                if wo.dot(wh) <= 0.0 {
                    return None;
                }
                let wi = crate::geometry::reflect(wo, wh);
                if !same_hemisphere(wo, wi) {
                    return None;
                }
                from_wi(wi)
            }
            Bxdf::MicrofacetTransmission {
                distrib, eta_a, eta_b, ..
            } => {
                let wh = distrib.sample_wh(wo, u);
                if wo.dot(wh) <= 0.0 {
                    return None;
                }
                let eta = if wo.z > 0.0 { eta_a / eta_b } else { eta_b / eta_a };
                let wi = refract(wo, wh, eta)?.normalize_or_zero();
                from_wi(wi)
            }
            Bxdf::FresnelBlend { distrib, .. } => {
                let wi = if u.x < 0.5 {
                    let u2 = Vec2::new((2.0 * u.x).min(ONE_MINUS_EPSILON), u.y);
                    let mut wi = cosine_sample_hemisphere(u2);
                    if wo.z < 0.0 {
                        wi.z = -wi.z;
                    }
                    wi
                } else {
                    let u2 = Vec2::new((2.0 * (u.x - 0.5)).min(ONE_MINUS_EPSILON), u.y);
                    let wh = distrib.sample_wh(wo, u2);
                    let wi = crate::geometry::reflect(wo, wh);
                    if !same_hemisphere(wo, wi) {
                        return None;
                    }
                    wi
                };
                from_wi(wi)
            }
            Bxdf::SpecularReflection { r, fresnel } => {
                let wi = Vec3::new(-wo.x, -wo.y, wo.z);
                Some(LocalSample {
                    wi,
                    f: fresnel.evaluate(wi.z) * r / wi.z.abs(),
                    pdf: 1.0,
                    flags,
                })
            }
            Bxdf::SpecularTransmission { t, eta_a, eta_b } => {
                let (wi, ft) = specular_refraction(wo, eta_a, eta_b, mode)?;
                let fr = fr_dielectric(wi.z, eta_a, eta_b);
                Some(LocalSample {
                    wi,
                    f: t * ((1.0 - fr) * ft / wi.z.abs()),
                    pdf: 1.0,
                    flags,
                })
            }
            Bxdf::FresnelSpecular { r, t, eta_a, eta_b } => {
                let fr = fr_dielectric(wo.z, eta_a, eta_b);
                if u.x < fr {
                    let wi = Vec3::new(-wo.x, -wo.y, wo.z);
                    Some(LocalSample {
                        wi,
                        f: r * (fr / wi.z.abs()),
                        pdf: fr,
                        flags: BxdfFlags::REFLECTION | BxdfFlags::SPECULAR,
                    })
                } else {
                    let (wi, ft) = specular_refraction(wo, eta_a, eta_b, mode)?;
                    Some(LocalSample {
                        wi,
                        f: t * ((1.0 - fr) * ft / wi.z.abs()),
                        pdf: 1.0 - fr,
                        flags: BxdfFlags::TRANSMISSION | BxdfFlags::SPECULAR,
                    })
                }
            }
        }
    }

    /// The relative index η_t/η_i seen by a ray leaving along `wi` after arriving from `wo`
    /// through this lobe (1 for lobes without refraction or for reflection).
    pub(crate) fn relative_eta(&self, wo: Vec3, wi: Vec3) -> f32 {
        match *self {
            Bxdf::MicrofacetTransmission { eta_a, eta_b, .. }
            | Bxdf::SpecularTransmission { eta_a, eta_b, .. }
            | Bxdf::FresnelSpecular { eta_a, eta_b, .. }
                if !same_hemisphere(wo, wi) =>
            {
                if wo.z > 0.0 {
                    eta_b / eta_a
                } else {
                    eta_a / eta_b
                }
            }
            _ => 1.0,
        }
    }
}

/// The refracted direction through the local z = 0 interface and the radiance scaling
/// (η_i/η_t)² (1 in importance mode).
fn specular_refraction(wo: Vec3, eta_a: f32, eta_b: f32, mode: TransportMode) -> Option<(Vec3, f32)> {
    let entering = wo.z > 0.0;
    let (ei, et) = if entering { (eta_a, eta_b) } else { (eta_b, eta_a) };
    let n = if entering { Vec3::Z } else { -Vec3::Z };
    let wi = refract(wo, n, ei / et)?;
    if wi.z == 0.0 || !wi.is_finite() {
        return None;
    }
    let scale = match mode {
        TransportMode::Radiance => (ei * ei) / (et * et),
        TransportMode::Importance => 1.0,
    };
    Some((wi, scale))
}
