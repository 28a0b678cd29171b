//! The propagation perturbation, after Pauly, Kollig and Keller ("Metropolis Light Transport
//! for Participating Media", EGWR 2000), who move the interaction points of a path inside a
//! medium: one scattering point x_i in a medium moves to x'_i = x_i + r ω, with ω uniform on the
//! sphere and r drawn with density ∝ 1/r on [r₁, r₂]; every other vertex is kept, and the two
//! edges at x'_i are traced anew (their transmittance, and any surface between, which blocks
//! the path; a new point in another medium makes it invalid: `FullPath::edge_media`).
//!
//! x_i is chosen uniformly among the path's movable points: the medium vertices whose two
//! neighbours are joined to them by an edge that any point may end (neither is a delta vertex,
//! nor a light at infinity or one whose emission is a delta in direction). The other
//! mutations either keep a medium point's distance (the lens and caustic perturbations) or
//! make it anew from free-flight sampling (the bidirectional mutation); this one explores a
//! bright region of the medium (a volumetric caustic's cone, the glow around a light) in small
//! steps.
//!
//! T is symmetric. The density of x'_i per unit volume is p(r)/(4π r²), a function of
//! |x'_i − x_i| alone; r₁ and r₂ depend on x_i's medium only, which x'_i shares; and the move
//! leaves the path's vertex kinds and neighbours as they were, so the number of movable points
//! is the same at x̄ and ȳ. So T(x̄→ȳ) = T(ȳ→x̄), and the acceptance is f*(ȳ)/f*(x̄) with f in
//! the chains' measure, where a point in a medium has the volume measure.

use super::state::{Kept, MltPath};
use super::{MutationContext, Proposal};
use crate::geometry::{Vec2, Vec3};
use crate::path::full::FullPath;
use crate::path::{Vertex, VertexKind};
use crate::sampling::uniform_sample_sphere;
use crate::scene::Scene;
use crate::spectrum::Rgb;

/// The offsets' range, as fractions of the moved point's scale: the smaller of its medium's
/// shortest mean free path (1 / max σt: for a grid, at its majorant) and the scene's diagonal.
#[derive(Clone, Copy, Debug)]
pub struct PropagationPerturbation {
    /// Smallest offset r₁ (fraction of the scale).
    pub smallest: f32,
    /// Largest offset r₂ (fraction of the scale).
    pub largest: f32,
}

impl Default for PropagationPerturbation {
    /// r₁ = 1% and r₂ = 100% of the scale. On `../shared/scenes/volumetric-caustic` (a
    /// metre's mean free path) 57% of the proposals were accepted; with [0.025%, 25%], 86%,
    /// and the image's relMSE at 60 s was no better (bench/README.md).
    fn default() -> PropagationPerturbation {
        PropagationPerturbation {
            smallest: 0.01,
            largest: 1.0,
        }
    }
}

/// True if x_i can be moved: a point in a medium between neighbours an edge may end anywhere.
fn movable(scene: &Scene, v: &[Vertex], i: usize) -> bool {
    let open = |n: usize| {
        let w = &v[n];
        !w.delta
            && match w.kind {
                VertexKind::Light { .. } => w.is_connectible(scene) && !w.is_infinite_light(scene),
                _ => true,
            }
    };
    v[i].kind == VertexKind::Medium && open(i - 1) && open(i + 1)
}

/// The movable points of `x` (interior vertices only: x₀ is on a light, x_k the camera).
fn movable_points<'a>(scene: &'a Scene, x: &'a MltPath) -> impl Iterator<Item = usize> + 'a {
    let v = x.vertices();
    (1..v.len().saturating_sub(1)).filter(move |&i| movable(scene, v, i))
}

impl PropagationPerturbation {
    /// True if the perturbation applies to `x` (it has a movable point).
    pub fn suitable(scene: &Scene, x: &MltPath) -> bool {
        movable_points(scene, x).next().is_some()
    }

    /// The number of movable points of `x` (x_i is chosen with probability 1 over it).
    pub fn movable_count(scene: &Scene, x: &MltPath) -> usize {
        movable_points(scene, x).count()
    }

    /// [r₁, r₂] for a point in medium `m`.
    pub fn range(&self, scene: &Scene, m: u32) -> Option<(f32, f32)> {
        // The mean free path at the medium's largest extinction (its majorant, for a grid):
        // a property of the medium, not of the point, so that T(x̄→ȳ) = T(ȳ→x̄).
        let free_path = 1.0 / scene.media.get(m as usize)?.max_sigma_t();
        let scale = free_path.min(scene.bounds.diagonal().length());
        (scale.is_finite() && scale > 0.0).then_some((self.smallest * scale, self.largest * scale))
    }

    /// The density of an offset of length r per unit volume: p(r) / (4π r²) with
    /// p(r) = 1 / (r ln(r₂/r₁)) on [r₁, r₂].
    pub fn offset_density(r1: f32, r2: f32, r: f32) -> f64 {
        if !(r >= r1 && r <= r2) {
            return 0.0;
        }
        let r = r as f64;
        1.0 / (r * (r2 as f64 / r1 as f64).ln() * 4.0 * std::f64::consts::PI * r * r)
    }

    /// Proposes ȳ by moving one movable point of `x`.
    pub fn propose(&self, cx: &mut MutationContext, x: &MltPath) -> Option<Proposal> {
        let scene = cx.scene;
        let n = Self::movable_count(scene, x);
        if n == 0 {
            return None;
        }
        let pick = ((cx.rng.uniform_f64() * n as f64) as usize).min(n - 1);
        let i = movable_points(scene, x).nth(pick)?;
        let v = x.vertices();
        let k = v.len() - 1;
        let medium = v[i].medium?;
        let phase = v[i].phase?;
        let (r1, r2) = self.range(scene, medium)?;
        let r = r2 * (r1 / r2).powf(cx.rng.uniform_f32());
        let u = Vec2::new(cx.rng.uniform_f32(), cx.rng.uniform_f32());
        let p = v[i].p + uniform_sample_sphere(u) * r;
        let wo = (v[i + 1].p - p).normalize_or_zero();
        if wo == Vec3::ZERO || (v[i - 1].p - p).length_squared() == 0.0 {
            return None;
        }
        let mut vertices: Vec<Vertex> = cx.buffers.take(k + 1);
        vertices.extend_from_slice(v);
        vertices[i] = Vertex::in_medium(p, medium, phase, wo, Rgb::WHITE);
        let y = FullPath { vertices };
        // Kept: x̄'s edges before x_{i−1} — x_i and after x_i — x_{i+1}.
        let kept = Kept {
            from: Some(x),
            runs: [(0, 0, i - 1), (i + 1, i + 1, k - i - 1)],
        };
        let y = MltPath::evaluate_keeping(scene, y, cx.domain, &[i - 1, i], cx.rays, kept)?;
        // Symmetric: the choice of x_i (1/n at both paths) times the offset's density.
        let t = Self::offset_density(r1, r2, r) / n as f64;
        Some(Proposal {
            y,
            forward: t,
            backward: t,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The offset density integrates to 1 over its shell: ∫ p(r)/(4πr²) 4πr² dr.
    #[test]
    fn offset_density_is_normalised() {
        let (r1, r2) = (1e-3f32, 1.0f32);
        let n = 100_000;
        // Integrate in ln r, where 4π r² · density · r is constant.
        let (a, b) = ((r1 as f64).ln(), (r2 as f64).ln());
        let mut sum = 0.0;
        for j in 0..n {
            let lr = a + (b - a) * (j as f64 + 0.5) / n as f64;
            let r = lr.exp();
            let d = PropagationPerturbation::offset_density(r1, r2, r as f32);
            sum += d * 4.0 * std::f64::consts::PI * r * r * r * (b - a) / n as f64;
        }
        assert!((sum - 1.0).abs() < 1e-3, "∫ = {sum}");
        assert_eq!(PropagationPerturbation::offset_density(r1, r2, 2.0), 0.0);
        assert_eq!(PropagationPerturbation::offset_density(r1, r2, 1e-4), 0.0);
    }
}
