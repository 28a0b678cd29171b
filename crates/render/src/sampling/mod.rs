//! Warping of uniform samples to directions and points, piecewise-constant distributions, and
//! the multiple-importance-sampling heuristics (thesis ch. 9).

mod distribution;

pub use distribution::{Distribution1D, Distribution2D};

use glam::{Vec2, Vec3};
use std::f32::consts::{FRAC_1_PI, FRAC_PI_2, FRAC_PI_4, PI};

/// The largest f32 below one: uniform samples live in `[0, ONE_MINUS_EPSILON]`.
pub const ONE_MINUS_EPSILON: f32 = 1.0 - f32::EPSILON / 2.0;

/// Concentric mapping of the unit square to the unit disk (Shirley–Chiu).
#[inline]
pub fn concentric_sample_disk(u: Vec2) -> Vec2 {
    let o = 2.0 * u - Vec2::ONE;
    if o.x == 0.0 && o.y == 0.0 {
        return Vec2::ZERO;
    }
    let (r, theta) = if o.x.abs() > o.y.abs() {
        (o.x, FRAC_PI_4 * (o.y / o.x))
    } else {
        (o.y, FRAC_PI_2 - FRAC_PI_4 * (o.x / o.y))
    };
    r * Vec2::new(theta.cos(), theta.sin())
}

/// Cosine-weighted direction in the +z hemisphere; pdf = cos θ / π.
#[inline]
pub fn cosine_sample_hemisphere(u: Vec2) -> Vec3 {
    let d = concentric_sample_disk(u);
    let z = (1.0 - d.x * d.x - d.y * d.y).max(0.0).sqrt();
    Vec3::new(d.x, d.y, z)
}

/// The pdf of [`cosine_sample_hemisphere`] (solid angle).
#[inline]
pub fn cosine_hemisphere_pdf(cos_theta: f32) -> f32 {
    cos_theta.max(0.0) * FRAC_1_PI
}

/// Uniform direction on the unit sphere; pdf = 1/(4π).
#[inline]
pub fn uniform_sample_sphere(u: Vec2) -> Vec3 {
    let z = 1.0 - 2.0 * u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// The pdf of [`uniform_sample_sphere`].
pub const UNIFORM_SPHERE_PDF: f32 = 1.0 / (4.0 * PI);

/// Uniform direction in the +z hemisphere; pdf = 1/(2π).
#[inline]
pub fn uniform_sample_hemisphere(u: Vec2) -> Vec3 {
    let z = u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// Uniform direction in a cone about +z with the given cos θ_max; pdf = 1/(2π(1 − cos θ_max)).
#[inline]
pub fn uniform_sample_cone(u: Vec2, cos_theta_max: f32) -> Vec3 {
    let cos_theta = (1.0 - u.x) + u.x * cos_theta_max;
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    let phi = u.y * 2.0 * PI;
    Vec3::new(phi.cos() * sin_theta, phi.sin() * sin_theta, cos_theta)
}

/// The pdf of [`uniform_sample_cone`].
#[inline]
pub fn uniform_cone_pdf(cos_theta_max: f32) -> f32 {
    1.0 / (2.0 * PI * (1.0 - cos_theta_max))
}

/// Uniform barycentric coordinates (b0, b1) on a triangle (b2 = 1 − b0 − b1).
#[inline]
pub fn uniform_sample_triangle(u: Vec2) -> Vec2 {
    let su0 = u.x.sqrt();
    Vec2::new(1.0 - su0, u.y * su0)
}

/// The power heuristic with β = 2 (thesis eq. 9.13), for `nf` samples of pdf `f_pdf` against
/// `ng` samples of pdf `g_pdf`.
#[inline]
pub fn power_heuristic(nf: f32, f_pdf: f32, ng: f32, g_pdf: f32) -> f32 {
    let f = nf * f_pdf;
    let g = ng * g_pdf;
    if f.is_infinite() {
        return 1.0;
    }
    if f == 0.0 && g == 0.0 {
        return 0.0;
    }
    (f * f) / (f * f + g * g)
}

/// The balance heuristic (thesis eq. 9.10).
#[inline]
pub fn balance_heuristic(nf: f32, f_pdf: f32, ng: f32, g_pdf: f32) -> f32 {
    let f = nf * f_pdf;
    let g = ng * g_pdf;
    if f == 0.0 && g == 0.0 {
        return 0.0;
    }
    f / (f + g)
}

/// Converts a solid-angle density at `from` towards `to` (with surface normal `n_to`, or a zero
/// vector for a point without a surface) into an area density at `to`: p_A = p_ω |cos θ_to| / d².
/// This is the one place where the path core changes measure (thesis eq. 8.10).
#[inline]
pub fn solid_angle_to_area(pdf_w: f32, from: Vec3, to: Vec3, n_to: Vec3) -> f32 {
    let d = to - from;
    let dist2 = d.length_squared();
    if dist2 == 0.0 {
        return 0.0;
    }
    let mut pdf = pdf_w / dist2;
    if n_to != Vec3::ZERO {
        pdf *= (n_to.dot(d) / dist2.sqrt()).abs();
    }
    pdf
}
