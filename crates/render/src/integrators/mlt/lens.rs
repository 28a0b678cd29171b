//! The mutations that move the lens end of a path — its lens subpath x_j … x_k: the camera, the
//! chain of delta vertices it sees through (possibly none), and the first vertex x_j that is
//! not one. The lens subpath mutation (thesis §11.4.4) replaces it by a fresh one through a new
//! image point; the lens perturbation (§11.4.3) moves the image point by a small random offset
//! and retraces it through the same lobes. Both keep x₀ … x_{j−1} and join the new x'_j to
//! x_{j−1} (or, when j = 0, require x'_0 to be on a light); a kept x₀ at infinity is kept as
//! its direction.
//!
//! Densities are those of the eye-direction reduced measure (`FullPath::reduced_densities`),
//! in which the lens subpath's only free vertex is the one the camera sees: the vertices behind
//! the delta chain are determined by it. In a scene with media the lens subpath mutation draws
//! the camera ray's free flight, and its T has each edge's free-flight factor
//! (`MltPath::medium_rev`) as well.

use super::bidirectional::{next_vertex, rng_2d};
use super::state::{Kept, MltPath};
use super::{delta_lobe, keep_direction_at_infinity, MediumEnd, MutationContext, Proposal};
use crate::bsdf::{BxdfFlags, TransportMode};
use crate::geometry::{Ray, Vec2};
use crate::path::full::FullPath;
use crate::path::{trace_vertex, Vertex};
use crate::scene::Scene;
use crate::spectrum::Rgb;

/// The first vertex of the lens subpath (largest j < k with x_j not a delta vertex; 0 if the
/// camera sees a light through delta vertices only).
pub fn lens_subpath_start(x: &MltPath) -> usize {
    let v = x.vertices();
    let k = v.len() - 1;
    (0..k).rev().find(|&i| !v[i].delta).unwrap_or(0)
}

/// True if the chain of delta vertices that a perturbation retraces from the eye side down to
/// vertex `end` of `v` must hit a light that is not at infinity (`end` = 0): the move keeps a
/// glint of it ([`LensPerturbation::glint_r1`]).
pub fn ends_on_a_glint(scene: &Scene, v: &[Vertex], end: usize) -> bool {
    end == 0 && !v[0].is_infinite_light(scene)
}

/// True if `x` is a glint for the lens perturbation: the camera sees a light that is not at
/// infinity through delta vertices only (L S⁺ E; [`LensPerturbation::glint_r1`]).
pub fn is_glint(scene: &Scene, x: &MltPath) -> bool {
    ends_on_a_glint(scene, x.vertices(), lens_subpath_start(x))
}

/// How the retraced delta vertices choose their lobe.
enum Lobes<'a> {
    /// The same kind of lobe as the path being perturbed, vertex by vertex (eye → light),
    /// and, when the perturbed path's x_j scatters in a medium, the same distance from its
    /// eye-side neighbour (the [`MediumEnd`]).
    Same(&'a [BxdfFlags], Option<MediumEnd>),
    /// Sampled, as long as the surface has nothing but delta lobes (Veach's E S* D).
    Sampled,
}

/// Traces the camera ray `ray` through delta vertices as `lobes` says, returning the new lens
/// subpath in eye → light order (without the camera), its last vertex not flagged `delta`.
/// `Lobes::Same` retraces surfaces only (a medium end is placed by its [`MediumEnd`]);
/// `Lobes::Sampled` in a scene with media draws each segment's free flight as the
/// bidirectional mutation does, so that x_j may be a point in a medium (with the density
/// [`MltPath::medium_rev`] gives).
fn trace_lens_subpath(cx: &mut MutationContext, mut ray: Ray, lobes: Lobes) -> Option<Vec<Vertex>> {
    let scene = cx.scene;
    let mut out: Vec<Vertex> = cx.buffers.take(4);
    // The point the ray leaves (its origin is offset off a surface).
    let mut from = ray.o;
    // The medium the ray travels in (free flights drawn only for `Lobes::Sampled`).
    let mut medium = scene.camera_medium;
    loop {
        if let Lobes::Same(flags, Some(end)) = &lobes {
            if out.len() == flags.len() {
                out.push(end.place(scene, from, ray.d));
                return Some(out);
            }
        }
        let mut v = match lobes {
            Lobes::Sampled => next_vertex(scene, ray, &mut medium, TransportMode::Radiance, cx.rng, cx.rays)?,
            Lobes::Same(..) => trace_vertex(scene, ray, Rgb::WHITE, TransportMode::Radiance, cx.rays)?,
        };
        let wo = -ray.d;
        let next = match &lobes {
            Lobes::Same(flags, _) => match flags.get(out.len()) {
                None => None,
                Some(&want) => Some(delta_lobe(&v, wo, want, TransportMode::Radiance)?),
            },
            Lobes::Sampled => {
                if v.is_connectible(scene) || v.bsdf.is_none() {
                    None
                } else {
                    let s = v.bsdf.as_ref()?.sample_f(wo, rng_2d(cx.rng), TransportMode::Radiance)?;
                    Some(s).filter(|s| s.is_specular())
                }
            }
        };
        match next {
            None => {
                out.push(v);
                return Some(out);
            }
            Some(s) => {
                if out.len() >= cx.domain.max_edges {
                    return None;
                }
                v.delta = true;
                let si = v.si?;
                out.push(v);
                if scene.has_media() {
                    medium = scene.medium_after(&si, s.wi, medium);
                }
                ray = Scene::spawn_ray(si.p, si.n, s.wi);
                from = si.p;
            }
        }
    }
}

/// Replaces the lens subpath x_j … x_k of `x` by the one traced along the camera ray `ray`
/// (from its lens point), joined to x_{j−1}; evaluates the path.
fn retrace(cx: &mut MutationContext, x: &MltPath, ray: Ray, lobes: Lobes) -> Option<MltPath> {
    let scene = cx.scene;
    let j = lens_subpath_start(x);
    let mut new = trace_lens_subpath(cx, ray, lobes)?;
    let mut vertices: Vec<Vertex> = cx.buffers.take(j + new.len() + 1);
    vertices.extend_from_slice(&x.vertices()[..j]);
    vertices.extend(new.drain(..).rev());
    cx.buffers.give(new);
    vertices.push(Vertex::camera(ray.o, Rgb::WHITE));
    if j == 1 {
        // The sky's x₀ is kept as a direction.
        keep_direction_at_infinity(scene, [&x.vertices()[0], &x.vertices()[1]], &mut vertices);
    }
    let y = FullPath { vertices };
    // Traced edges are unblocked; only the join x_{j−1} — x'_j is new (none when j = 0, where
    // x'_0 must emit).
    let join = [j.wrapping_sub(1)];
    let test: &[usize] = if j >= 1 { &join } else { &[] };
    if !y.strategy_possible(scene, j) {
        return None;
    }
    // Kept: x̄'s edges before x_{j−1}.
    let kept = Kept {
        from: Some(x),
        runs: [(0, 0, j.saturating_sub(1)), (0, 0, 0)],
    };
    MltPath::evaluate_keeping(scene, y, cx.domain, test, cx.rays, kept)
}

/// True if the lens subpath mutation applies to `x`: its new lens subpath is joined to
/// x_{j−1}, which must not be a delta vertex (or, for j = 0, the new one must emit). (x_j may
/// be a point in a medium: the mutation draws the camera ray's free flight.)
pub fn lens_subpath_suitable(x: &MltPath) -> bool {
    let j = lens_subpath_start(x);
    j == 0 || !x.vertices()[j - 1].delta
}

/// The density of generating the lens subpath of `x` by the lens subpath mutation: the vertex
/// the camera sees, then every delta vertex's lobe choice (its reduced density), each with its
/// edge's free-flight factor in a scene with media (passing the edge, or scattering at a
/// medium x_j). 0 if the lens subpath is not one the mutation makes (a delta vertex on a
/// surface with non-delta lobes).
fn lens_subpath_density(scene: &Scene, x: &MltPath) -> f64 {
    let v = x.vertices();
    let k = v.len() - 1;
    let j = lens_subpath_start(x);
    if v[j + 1..k].iter().any(|w| w.is_connectible(scene)) || (j > 0 && !v[j].is_connectible(scene)) {
        return 0.0;
    }
    (j..k).map(|i| x.rev_with_medium(i)).product()
}

/// The lens subpath mutation: a new image point (`u_image`, uniform over the raster), a fresh
/// lens sample, the camera ray traced through surfaces with only delta lobes (sampling them)
/// to the first other vertex (in a scene with media, possibly a point where a free flight
/// ends), which is joined to x_{j−1}.
pub fn propose_lens_subpath(cx: &mut MutationContext, x: &MltPath, u_image: Vec2) -> Option<Proposal> {
    let (w, h) = cx.scene.camera.resolution;
    let p = Vec2::new(u_image.x * w as f32, u_image.y * h as f32);
    let ray = cx.scene.camera.generate_ray(p, rng_2d(cx.rng));
    let y = retrace(cx, x, ray, Lobes::Sampled)?;
    let forward = lens_subpath_density(cx.scene, &y);
    let backward = lens_subpath_density(cx.scene, x);
    Some(Proposal { y, forward, backward })
}

/// Lens perturbation parameters: the image-plane offset has length r ∈ [r₁, r₂] (pixels) with
/// density ∝ 1/r (Veach: r = r₂ · (r₁/r₂)^u), and a uniform direction.
///
/// A path whose move must hit a light not at infinity through delta vertices (a glint: L S⁺ E,
/// or the last chain of the multi-chain perturbation ending on such a light) draws r from the wider range
/// [`glint_r1`](Self::glint_r1), r₂] instead: the image of a small light in a curved mirror or
/// glass is a spot far smaller than a pixel (a 4 mm light in a glass ball 1 m across, seen
/// from 5 m: 0.05 px at 128 px across), and from r₁ = 0.1 px every step would leave it, so a
/// chain seeded on it could never move. T(x̄→ȳ) uses x̄'s range and T(ȳ→x̄) ȳ's, so the
/// acceptance stays exact even where a move changes whether the path is a glint.
#[derive(Clone, Copy, Debug)]
pub struct LensPerturbation {
    /// Smallest offset, pixels (Veach: 0.1).
    pub r1: f32,
    /// Largest offset, pixels (Veach: 10% of the image size).
    pub r2: f32,
    /// Smallest offset for glints, pixels (default r₁/1000).
    pub glint_r1: f32,
}

impl LensPerturbation {
    /// Veach's offsets, r₁ = 0.1 px and r₂ = `r2`, with glints' offsets down to r₁/1000.
    pub fn new(r2: f32) -> LensPerturbation {
        LensPerturbation {
            r1: 0.1,
            r2,
            glint_r1: 1e-4,
        }
    }

    /// The smallest offset of a path's move: `glint_r1` for a glint, r₁ otherwise.
    pub fn smallest(&self, glint: bool) -> f32 {
        if glint {
            self.glint_r1.min(self.r1)
        } else {
            self.r1
        }
    }

    /// The density of an offset of length r in the image plane (per unit raster area):
    /// 1 / (2π r² ln(r₂/r₁)) for r₁ ≤ r ≤ r₂ (r₁ = [`smallest`](Self::smallest)).
    pub fn offset_density(&self, r: f32, glint: bool) -> f64 {
        let r1 = self.smallest(glint);
        if r < r1 || r > self.r2 {
            return 0.0;
        }
        let r = r as f64;
        1.0 / (2.0 * std::f64::consts::PI * r * r * (self.r2 as f64 / r1 as f64).ln())
    }

    /// Draws an offset.
    pub fn sample_offset(&self, rng: &mut mcmc::Rng, glint: bool) -> Vec2 {
        let r = self.r2 * (self.smallest(glint) / self.r2).powf(rng.uniform_f32());
        let phi = 2.0 * std::f32::consts::PI * rng.uniform_f32();
        Vec2::new(r * phi.cos(), r * phi.sin())
    }

    /// True if the perturbation applies: the lens subpath's end can be joined to its
    /// light-side neighbour (not a delta vertex: those paths are the multi-chain
    /// perturbation's). Through a thin lens the move keeps the path's lens point.
    pub fn suitable(x: &MltPath) -> bool {
        let j = lens_subpath_start(x);
        x.edges() >= 1 && (j == 0 || !x.vertices()[j - 1].delta)
    }

    /// Proposes ȳ by moving the image point of x̄ and retracing its lens subpath through the
    /// same lobes, from the same lens point. T(x̄→ȳ) = p(Δ) · |dA_raster/dA(y_{k−1})|, written
    /// p(Δ) · A_raster · p_rev(y_{k−1}) since p_rev is the density of a uniform raster point
    /// carried to the vertex from that lens point; the delta vertices behind it are
    /// determined.
    pub fn propose(&self, cx: &mut MutationContext, x: &MltPath) -> Option<Proposal> {
        let glint = is_glint(cx.scene, x);
        let d = self.sample_offset(cx.rng, glint);
        let p = x.p_raster + d;
        let (w, h) = cx.scene.camera.resolution;
        if !(p.x >= 0.0 && p.y >= 0.0 && p.x < w as f32 && p.y < h as f32) {
            return None;
        }
        let v = x.vertices();
        let k = v.len() - 1;
        let j = lens_subpath_start(x);
        // The lobes of x's delta vertices, eye → light.
        let mut flags = Vec::with_capacity(k - 1 - j);
        for i in (j + 1..k).rev() {
            flags.push(x.scatter(i)?.flags);
        }
        // x_j in a medium keeps its distance from its eye-side neighbour.
        let end = MediumEnd::of(x, j, j + 1);
        let ray = cx.scene.camera.ray_through_lens_point(p, v[k].p);
        let y = retrace(cx, x, ray, Lobes::Same(&flags, end))?;
        if y.edges() != k {
            return None;
        }
        let raster = w as f64 * h as f64;
        let (rx, ry) = (x.densities().rev[k - 1] as f64, y.densities().rev[k - 1] as f64);
        let forward = self.offset_density(d.length(), glint) * raster * ry;
        let backward = self.offset_density(d.length(), is_glint(cx.scene, &y)) * raster * rx;
        Some(Proposal { y, forward, backward })
    }
}
