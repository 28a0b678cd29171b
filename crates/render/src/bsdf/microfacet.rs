//! The Trowbridge–Reitz (GGX) microfacet distribution with pbrt-v3's visible-normal sampling.

use crate::geometry::Vec2;
use crate::geometry::Vec3;
use std::f32::consts::PI;

/// Smallest α used; pbrt-v3 has no floor, but α = 0 makes D infinite (NaN images), and below
/// 1e-4 the lobe is narrower than f32 direction precision anyway.
pub const MIN_ALPHA: f32 = 1e-4;

// Local-frame trigonometry (z = normal), as pbrt-v3's inline helpers.
#[inline]
pub(crate) fn cos2_theta(w: Vec3) -> f32 {
    w.z * w.z
}
#[inline]
pub(crate) fn sin2_theta(w: Vec3) -> f32 {
    (1.0 - cos2_theta(w)).max(0.0)
}
#[inline]
pub(crate) fn sin_theta(w: Vec3) -> f32 {
    sin2_theta(w).sqrt()
}
#[inline]
pub(crate) fn tan2_theta(w: Vec3) -> f32 {
    sin2_theta(w) / cos2_theta(w)
}
#[inline]
pub(crate) fn cos_phi(w: Vec3) -> f32 {
    let s = sin_theta(w);
    if s == 0.0 {
        1.0
    } else {
        (w.x / s).clamp(-1.0, 1.0)
    }
}
#[inline]
pub(crate) fn sin_phi(w: Vec3) -> f32 {
    let s = sin_theta(w);
    if s == 0.0 {
        0.0
    } else {
        (w.y / s).clamp(-1.0, 1.0)
    }
}

/// pbrt-v3's `TrowbridgeReitzDistribution::RoughnessToAlpha` (the `remaproughness` mapping).
pub fn roughness_to_alpha(roughness: f32) -> f32 {
    let r = roughness.max(1e-3);
    let x = r.ln();
    1.62142 + 0.819955 * x + 0.1734 * x * x + 0.0171201 * x * x * x + 0.000640711 * x * x * x * x
}

/// An anisotropic Trowbridge–Reitz distribution of microfacet normals in the local frame,
/// sampled by its visible normals (pbrt-v3's default `sampleVisibleArea = true`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrowbridgeReitz {
    /// Roughness α along the local x (shading ∂p/∂u) axis.
    pub alpha_x: f32,
    /// Roughness α along the local y axis.
    pub alpha_y: f32,
}

impl TrowbridgeReitz {
    /// A distribution with the given α values (floored at [`MIN_ALPHA`]).
    pub fn new(alpha_x: f32, alpha_y: f32) -> TrowbridgeReitz {
        let fix = |a: f32| if a.is_finite() { a.max(MIN_ALPHA) } else { 1.0 };
        TrowbridgeReitz {
            alpha_x: fix(alpha_x),
            alpha_y: fix(alpha_y),
        }
    }

    /// The distribution of normals D(ω_h) (normalised so that ∫ D cos θ_h dω_h = 1).
    pub fn d(&self, wh: Vec3) -> f32 {
        let c2 = cos2_theta(wh);
        if c2.is_nan() || c2 <= 0.0 {
            return 0.0;
        }
        let tan2 = tan2_theta(wh);
        if !tan2.is_finite() {
            return 0.0;
        }
        let cos4 = c2 * c2;
        let (cp, sp) = (cos_phi(wh), sin_phi(wh));
        let e = (cp * cp / (self.alpha_x * self.alpha_x) + sp * sp / (self.alpha_y * self.alpha_y)) * tan2;
        1.0 / (PI * self.alpha_x * self.alpha_y * cos4 * (1.0 + e) * (1.0 + e))
    }

    /// Smith's Λ(ω).
    pub fn lambda(&self, w: Vec3) -> f32 {
        let c2 = cos2_theta(w);
        if c2.is_nan() || c2 <= 0.0 {
            return 0.0;
        }
        let abs_tan = tan2_theta(w).sqrt();
        if !abs_tan.is_finite() {
            return 0.0;
        }
        let (cp, sp) = (cos_phi(w), sin_phi(w));
        let alpha = (cp * cp * self.alpha_x * self.alpha_x + sp * sp * self.alpha_y * self.alpha_y).sqrt();
        let a2t2 = (alpha * abs_tan) * (alpha * abs_tan);
        (-1.0 + (1.0 + a2t2).sqrt()) / 2.0
    }

    /// Smith's masking G1(ω) = 1 / (1 + Λ(ω)).
    pub fn g1(&self, w: Vec3) -> f32 {
        1.0 / (1.0 + self.lambda(w))
    }

    /// The height-correlated masking–shadowing G(ω_o, ω_i) = 1 / (1 + Λ(ω_o) + Λ(ω_i)).
    pub fn g(&self, wo: Vec3, wi: Vec3) -> f32 {
        1.0 / (1.0 + self.lambda(wo) + self.lambda(wi))
    }

    /// Samples a microfacet normal visible from `wo` (in the hemisphere of `wo`).
    pub fn sample_wh(&self, wo: Vec3, u: Vec2) -> Vec3 {
        let flip = wo.z < 0.0;
        let w = if flip { -wo } else { wo };
        let wh = sample_visible(w, self.alpha_x, self.alpha_y, u.x, u.y);
        if flip {
            -wh
        } else {
            wh
        }
    }

    /// The density of [`sample_wh`](Self::sample_wh) with respect to solid angle of ω_h:
    /// D(ω_h) G1(ω_o) |ω_o·ω_h| / |cos θ_o|.
    pub fn pdf(&self, wo: Vec3, wh: Vec3) -> f32 {
        let c = wo.z.abs();
        if c == 0.0 {
            return 0.0;
        }
        self.d(wh) * self.g1(wo) * wo.dot(wh).abs() / c
    }
}

/// Exact sampling of the visible normals for `wi` in the upper hemisphere (Heitz 2018,
/// "Sampling the GGX Distribution of Visible Normals"): stretch to α = 1, sample the projected
/// hemisphere of the stretched direction, unstretch. Its density is exactly pbrt-v3's
/// `Pdf(wo, wh)` = D G1 |wo·wh| / |cos θ_o|.
///
/// pbrt-v3 uses Heitz & d'Eon 2014's slope-space inversion with a fitted rational
/// approximation of the y-slope inverse CDF; that fit is not exact and fails our χ² test at
/// 2·10⁵ samples (p ≈ 1e-6…1e-15 for α ≤ 0.1 and anisotropic α), i.e. pbrt-v3's estimator is
/// very slightly biased. Both target the same density, so images agree in expectation.
fn sample_visible(wi: Vec3, ax: f32, ay: f32, u1: f32, u2: f32) -> Vec3 {
    let vh = Vec3::new(ax * wi.x, ay * wi.y, wi.z).normalize_or_zero();
    if vh == Vec3::ZERO {
        return Vec3::Z;
    }
    let lensq = vh.x * vh.x + vh.y * vh.y;
    let t1 = if lensq > 0.0 {
        Vec3::new(-vh.y, vh.x, 0.0) / lensq.sqrt()
    } else {
        Vec3::X
    };
    let t2 = vh.cross(t1);
    let r = u1.sqrt();
    let phi = 2.0 * PI * u2;
    let p1 = r * phi.cos();
    let mut p2 = r * phi.sin();
    let s = 0.5 * (1.0 + vh.z);
    p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * p2;
    let nh = p1 * t1 + p2 * t2 + (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt() * vh;
    let n = Vec3::new(ax * nh.x, ay * nh.y, nh.z.max(0.0)).normalize_or_zero();
    if n == Vec3::ZERO || !n.is_finite() {
        Vec3::Z
    } else {
        n
    }
}
