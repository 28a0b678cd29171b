//! The mutations that move the lens end of a path: the lens subpath mutation (thesis §11.4.4),
//! which replaces the vertex the camera sees by a fresh one through a new, stratified image
//! point, and the lens perturbation (§11.4.3), which moves the image point by a small random
//! offset and retraces. Both keep x₀ … x_{k−2} and join the new x'_{k−1} to x_{k−2}.

use super::bidirectional::{rng_2d, walk};
use super::state::MltPath;
use super::{MutationContext, Proposal};
use crate::bsdf::TransportMode;
use crate::geometry::Vec2;
use crate::path::full::FullPath;
use crate::path::Vertex;
use crate::scene::Scene;
use crate::spectrum::Rgb;
use mcmc::Rng;

/// Replaces x_{k−1} (and, for a thin lens, the lens point) by tracing the camera ray through
/// raster point `p_raster` with lens sample `u_lens`, then evaluates the path. T in both
/// directions is the density of the vertex the camera sees when the image point is uniform
/// (thesis eq. 11.9 for a lens subpath of one edge): T(x̄→ȳ) = p_rev(y_{k−1}) · `scale`.
fn retrace_lens_edge(
    cx: &mut MutationContext,
    x: &MltPath,
    p_raster: Vec2,
    u_lens: Vec2,
    scale: f64,
) -> Option<Proposal> {
    let (scene, domain) = (cx.scene, cx.domain);
    let (rng, rays) = (&mut *cx.rng, &mut *cx.rays);
    let xv = x.vertices();
    let k = x.edges();
    let ray = scene.camera.generate_ray(p_raster, u_lens);
    let mut new = Vec::with_capacity(1);
    if !walk(scene, ray, 1, TransportMode::Radiance, rng, rays, &mut new) {
        return None;
    }
    let mut vertices: Vec<Vertex> = xv[..k - 1].to_vec();
    vertices.push(new[0]);
    vertices.push(Vertex::camera(ray.o, Rgb::WHITE));
    let y = FullPath { vertices };
    // The camera ray is traced; only the join to x_{k−2} is new (none when x'_{k−1} = x'₀).
    let test: Vec<usize> = if k >= 2 { vec![k - 2] } else { Vec::new() };
    if k >= 2 && !y.strategy_possible(scene, k - 1) {
        return None;
    }
    if k == 1 && !y.strategy_possible(scene, 0) {
        return None;
    }
    let y = MltPath::evaluate(scene, y, domain, &test, rays)?;
    let forward = y.densities(scene).rev[k - 1] as f64 * scale;
    let backward = x.densities(scene).rev[k - 1] as f64 * scale;
    Some(Proposal { y, forward, backward })
}

/// The lens subpath mutation: a new image point (`u_image`, uniform over the raster), a fresh
/// lens sample, the camera ray traced to its first vertex and joined to x_{k−2}.
pub fn propose_lens_subpath(cx: &mut MutationContext, x: &MltPath, u_image: Vec2) -> Option<Proposal> {
    let (w, h) = cx.scene.camera.resolution;
    let p = Vec2::new(u_image.x * w as f32, u_image.y * h as f32);
    let u_lens = rng_2d(cx.rng);
    retrace_lens_edge(cx, x, p, u_lens, 1.0)
}

/// Lens perturbation parameters: the image-plane offset has length r ∈ [r₁, r₂] (pixels) with
/// density ∝ 1/r (Veach: r = r₂ · (r₁/r₂)^u), and a uniform direction.
#[derive(Clone, Copy, Debug)]
pub struct LensPerturbation {
    /// Smallest offset, pixels (Veach: 0.1).
    pub r1: f32,
    /// Largest offset, pixels (Veach: 10% of the image size).
    pub r2: f32,
}

impl LensPerturbation {
    /// The density of an offset of length r in the image plane (per unit raster area):
    /// 1 / (2π r² ln(r₂/r₁)) for r₁ ≤ r ≤ r₂.
    pub fn offset_density(&self, r: f32) -> f64 {
        if r < self.r1 || r > self.r2 {
            return 0.0;
        }
        let r = r as f64;
        1.0 / (2.0 * std::f64::consts::PI * r * r * (self.r2 as f64 / self.r1 as f64).ln())
    }

    /// Draws an offset.
    pub fn sample_offset(&self, rng: &mut Rng) -> Vec2 {
        let r = self.r2 * (self.r1 / self.r2).powf(rng.uniform_f32());
        let phi = 2.0 * std::f32::consts::PI * rng.uniform_f32();
        Vec2::new(r * phi.cos(), r * phi.sin())
    }

    /// True if the perturbation applies: a pinhole camera (the lens point is kept; a thin lens
    /// would need its sample kept too) and a path the camera sees through a non-specular vertex.
    pub fn suitable(scene: &Scene, x: &MltPath) -> bool {
        scene.camera.lens_radius == 0.0 && x.edges() >= 1
    }

    /// Proposes ȳ by moving the image point of x̄ and retracing x'_{k−1}. T(x̄→ȳ) = p(Δ) ·
    /// |dA_raster/dA(y_{k−1})|, written as p(Δ) · A_raster · p_rev(y_{k−1}) since p_rev is the
    /// density of a uniform raster point carried to the vertex.
    pub fn propose(&self, cx: &mut MutationContext, x: &MltPath) -> Option<Proposal> {
        let d = self.sample_offset(cx.rng);
        let p = x.p_raster + d;
        let (w, h) = cx.scene.camera.resolution;
        if !(p.x >= 0.0 && p.y >= 0.0 && p.x < w as f32 && p.y < h as f32) {
            return None;
        }
        let scale = self.offset_density(d.length()) * (w as f64 * h as f64);
        retrace_lens_edge(cx, x, p, Vec2::splat(0.5), scale)
    }
}
