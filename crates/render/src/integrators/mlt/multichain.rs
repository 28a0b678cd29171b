//! The multi-chain perturbation (thesis §11.4.3): for paths whose lens subpath E S* D is
//! followed by more delta chains, …x_h S⁺ x_j S* E with x_j and x_h not delta vertices (a
//! caustic seen through glass, L S⁺ D S⁺ E), a lens perturbation moves the image point and
//! retraces the lens subpath through the same lobes to the new x'_j; then the direction leaving
//! x'_j towards the light is the old one turned by a small angle θ (density ∝ 1/θ on [θ₁, θ₂],
//! as the caustic perturbation), and the chain behind it is retraced through the same lobes to
//! the next vertex that is not a delta one. This repeats, chain after chain, until the vertex
//! reached can be joined to the kept part of the path (its light-side neighbour is not a delta
//! vertex), or it is x'_0 and must emit.
//!
//! A chain end in a medium (x_j, or an x_h: the light reflected by glass onto a point of the
//! gas seen through a glass sphere, L S M S S E) keeps its distance from its eye-side neighbour,
//! as the lens and caustic perturbations keep it (`MediumEnd`): the distance is a coordinate of
//! both paths' measure that the move does not change, so T keeps the form below.
//!
//! Everything is traced in the eye direction, so the densities are those of the chains' own
//! (eye-direction) reduced measure: the vertex the camera sees has the density of the image
//! point carried to it, and the first vertex of each retraced chain the density of the turned
//! direction carried to it; the other delta vertices are determined by them.

use super::caustic::CausticPerturbation;
use super::lens::{ends_on_a_glint, lens_subpath_start, LensPerturbation};
use super::state::MltPath;
use super::{keep_direction_at_infinity, retrace_delta, MediumEnd, MutationContext, Proposal};
use crate::bsdf::{BxdfFlags, TransportMode};
use crate::geometry::Ray;
use crate::path::full::FullPath;
use crate::path::{trace_vertex, Vertex};
use crate::scene::Scene;
use crate::spectrum::Rgb;

/// The multi-chain perturbation: the lens perturbation's image-plane offsets and the caustic
/// perturbation's angles.
#[derive(Clone, Copy, Debug)]
pub struct MultiChainPerturbation {
    /// Image-plane offsets of the lens subpath.
    pub lens: LensPerturbation,
    /// Turning angles of the following chains.
    pub turn: CausticPerturbation,
}

/// The perturbed vertices of `x`, eye → light: the non-delta vertices x_j (the end of the lens
/// subpath) and then the end of each following chain, down to the first non-delta vertex whose
/// light-side neighbour is not a delta vertex (or x₀). `None` if the path is not of the form
/// the mutation handles.
fn chain_ends(scene: &Scene, x: &MltPath) -> Option<Vec<usize>> {
    let v = x.vertices();
    let k = v.len() - 1;
    if k < 3 {
        return None;
    }
    let j = lens_subpath_start(x);
    if j == 0 || !v[j - 1].delta {
        // The lens perturbation's case (or no surface between the camera and the light).
        return None;
    }
    let mut ends = vec![j];
    let mut i = j;
    while i > 0 && v[i - 1].delta {
        let h = (0..i - 1).rev().find(|&h| !v[h].delta).unwrap_or(0);
        // A retraced chain that must end on the light (h = 0) can hit an area light or escape
        // to the sky, but never reach a point, spot or distant light: from such a path the move
        // could never come back, so it is not made at all (proposing it would count a T(ȳ→x̄)
        // that no move realises).
        if h == 0 && !v[0].can_be_hit(scene) {
            return None;
        }
        ends.push(h);
        i = h;
    }
    Some(ends)
}

impl MultiChainPerturbation {
    /// True if the perturbation applies to `x`: a delta vertex on the
    /// light side of the lens subpath's end.
    pub fn suitable(scene: &Scene, x: &MltPath) -> bool {
        chain_ends(scene, x).is_some()
    }

    /// The density of the turned directions of `y`'s retraced chains relative to `x`'s, per
    /// unit area of each chain's first vertex: Π p(θ_c) · conv(y_i → y_{i−1}).
    fn turns_density(&self, scene: &Scene, ends: &[usize], x: &[Vertex], y: &[Vertex]) -> f64 {
        let mut p = 1.0f64;
        for &i in &ends[..ends.len() - 1] {
            let dx = x[i].ray_direction_to(&x[i - 1]);
            let dy = y[i].ray_direction_to(&y[i - 1]);
            let theta = crate::geometry::angle_between(dx, dy);
            p *= self.turn.turn_density(theta as f32) * y[i].convert_density(1.0, &y[i - 1], scene) as f64;
        }
        p
    }

    /// Proposes ȳ: the lens perturbation of the lens subpath, then each following chain turned
    /// and retraced, the last vertex joined to the kept light end (or required to emit).
    pub fn propose(&self, cx: &mut MutationContext, x: &MltPath) -> Option<Proposal> {
        let scene = cx.scene;
        let ends = chain_ends(scene, x)?;
        let v = x.vertices();
        let k = v.len() - 1;
        let (w, h) = scene.camera.resolution;
        // The last chain's end decides the offsets' range (`LensPerturbation::glint_r1`).
        let last = *ends.last()?;
        let glint = ends_on_a_glint(scene, v, last);
        let offset = self.lens.sample_offset(cx.rng, glint);
        let p = x.p_raster + offset;
        if !(p.x >= 0.0 && p.y >= 0.0 && p.x < w as f32 && p.y < h as f32) {
            return None;
        }
        // The new vertices, indexed as in x̄ (the path length is kept).
        let mut y: Vec<Vertex> = cx.buffers.take(v.len());
        y.extend_from_slice(v);
        // (Through a thin lens, from the path's lens point.)
        let camera_ray = scene.camera.ray_through_lens_point(p, v[k].p);
        y[k] = Vertex::camera(camera_ray.o, Rgb::WHITE);
        // Each chain: from the vertex `from` along `ray`, through the delta vertices `from−1`
        // … `to+1` with x̄'s lobes, to the non-delta `to`.
        let mut ray = camera_ray;
        let mut from = k;
        for &to in &ends {
            for i in (to + 1..from).rev() {
                let want: BxdfFlags = x.scatter(i)?.flags;
                let (vi, next) = retrace_delta(cx, ray, want, TransportMode::Radiance)?;
                y[i] = vi;
                ray = next;
            }
            // A chain end in a medium keeps its distance from its eye-side neighbour (as the
            // lens and caustic perturbations keep it): the move is one of the direction alone.
            let mut end = match MediumEnd::of(x, to, to + 1) {
                Some(kept) => kept.place(scene, y[to + 1].p, ray.d),
                None => trace_vertex(scene, ray, Rgb::WHITE, TransportMode::Radiance, cx.rays)?,
            };
            end.delta = false;
            if to > 0 && !end.is_connectible(scene) {
                return None;
            }
            y[to] = end;
            if to == 0 || !v[to - 1].delta {
                break;
            }
            // Turn the old direction towards the next chain and leave the new vertex along it.
            let old = v[to].ray_direction_to(&v[to - 1]);
            let (dir, _) = self.turn.turn(old, cx.rng);
            ray = match y[to].si {
                Some(si) => Scene::spawn_ray(si.p, si.n, dir),
                None => Ray::new(y[to].p, dir),
            };
            from = to;
        }
        if last == 1 {
            // The sky's x₀ is kept as a direction.
            keep_direction_at_infinity(scene, [&v[0], &v[1]], &mut y);
        }
        let y = FullPath { vertices: y };
        if !y.strategy_possible(scene, last) {
            return None;
        }
        // Traced edges are unblocked; only the join x_{last−1} — y_last is new.
        let join = [last.wrapping_sub(1)];
        let test: &[usize] = if last >= 1 { &join } else { &[] };
        let y = MltPath::evaluate(scene, y, cx.domain, test, cx.rays)?;
        let yv = y.vertices();
        let raster = w as f64 * h as f64;
        // (ȳ's chain ends are x̄'s: the same lobes and length; only its x₀ may be another light.)
        let back_glint = ends_on_a_glint(scene, yv, last);
        let forward = self.lens.offset_density(offset.length(), glint)
            * raster
            * y.densities().rev[k - 1] as f64
            * self.turns_density(scene, &ends, v, yv);
        let backward = self.lens.offset_density(offset.length(), back_glint)
            * raster
            * x.densities().rev[k - 1] as f64
            * self.turns_density(scene, &ends, yv, v);
        Some(Proposal { y, forward, backward })
    }
}
