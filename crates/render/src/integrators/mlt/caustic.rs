//! The caustic perturbation (thesis §11.4.3): for a path …x_j S⁺ D E — a chain of delta
//! vertices between a vertex x_j that is not one (a diffuse or glossy surface, or the light) and
//! the vertex x_{k−1} the camera sees (a surface, or a point in a medium: a volumetric caustic)
//! — turn the direction leaving x_j by a small angle θ (density ∝ 1/θ between θ₁ and θ₂),
//! retrace the chain through the same lobes, and join the new x'_{k−1} to the camera.
//!
//! θ₁ and θ₂ follow the path, so that the turn moves the image point about as far as the lens
//! perturbation moves it (r₁ to r₂ pixels; Mitsuba's caustic perturbation is likewise set in
//! image-plane distances). A turn θ at x_j moves x_{k−1} by about θ ℓ, ℓ the chain's length
//! from x_j to x_{k−1}, which the camera at distance d sees as an angle θ ℓ / d; so
//! θᵢ = rᵢ α d / ℓ, α a pixel's angle. The fixed angles given in the thesis (0.0001 and 0.1
//! radians, kept for the multi-chain perturbation's later chains) made steps of a hundredth of
//! a pixel to a few pixels on a 64-pixel image of a caustic 1 m from its light and 4 m from the
//! camera, accepted 98% of the time. T(x̄→ȳ) takes the angles of x̄, T(ȳ→x̄) those of ȳ.
//!
//! From a distant light (x_j = x₀, a fixed direction), there is no direction to turn: the beam
//! is shifted across itself instead, by a distance r (density ∝ 1/r between r₁ and r₂, matched
//! to the image steps as θ is), and retraced from beyond the scene.
//!
//! It generates the path in the light direction, so its densities are those of the light
//! direction's reduced measure (x_{j+1} has the area density of the turned direction, the rest
//! of the chain is determined); `FullPath::light_measure_factor` carries them and f̃ over to the
//! eye-direction measure the chains use.

use super::state::{Kept, MltPath};
use super::{retrace_delta, MediumEnd, MutationContext, Proposal};
use crate::bsdf::{BxdfFlags, TransportMode};
use crate::geometry::{Frame, Ray, Vec3};
use crate::path::full::FullPath;
use crate::path::{trace_vertex, Vertex};
use crate::scene::Scene;
use crate::spectrum::Rgb;

/// Caustic perturbation parameters (radians).
#[derive(Clone, Copy, Debug)]
pub struct CausticPerturbation {
    /// Smallest turn.
    pub theta1: f32,
    /// Largest turn.
    pub theta2: f32,
    /// The image-plane moves (r₁, r₂, pixels) the turns are matched to on each path (the
    /// module docs); None: the fixed θ₁ and θ₂.
    pub image_steps: Option<(f32, f32)>,
}

/// The largest turn a path's matched angles may take (radians).
const MAX_TURN: f32 = std::f32::consts::FRAC_PI_2;

/// The vertex x_j the chain leaves from, if `x` ends in …x_j S⁺ D E (the new x'_{k−1} is
/// joined to the kept lens point, through a thin lens too).
fn chain_start(scene: &Scene, x: &MltPath) -> Option<usize> {
    let v = x.vertices();
    let k = v.len() - 1;
    if k < 3 || v[k - 1].delta || !v[k - 2].delta {
        return None;
    }
    let j = (0..k - 2).rev().find(|&i| !v[i].delta)?;
    // The sky's x₀ is a direction of the measure with no direction to turn; a distant light's
    // beam is shifted instead (`CausticPerturbation::shift`).
    (!v[j].is_infinite_light(scene) || v[j].distant_light(scene).is_some()).then_some(j)
}

impl CausticPerturbation {
    /// True if the perturbation applies to `x`.
    pub fn suitable(scene: &Scene, x: &MltPath) -> bool {
        chain_start(scene, x).is_some()
    }

    /// The angles for a path `v` whose chain leaves x_j: θᵢ = rᵢ α d / ℓ with `image_steps`
    /// (the module docs; θ₂ at most π/2, θ₁ at most θ₂/2), else the fixed ones.
    pub fn angles_for(&self, scene: &Scene, v: &[Vertex], j: usize) -> CausticPerturbation {
        let Some((r1, r2)) = self.image_steps else {
            return *self;
        };
        let k = v.len() - 1;
        let chain: f32 = (j..k - 1).map(|i| (v[i + 1].p - v[i].p).length()).sum();
        let ratio = scene.camera.pixel_angle() * (v[k].p - v[k - 1].p).length() / chain;
        let theta2 = (r2 * ratio).min(MAX_TURN);
        CausticPerturbation {
            theta1: (r1 * ratio).min(0.5 * theta2),
            theta2,
            image_steps: None,
        }
    }

    /// The density of turning a direction by θ, per unit solid angle: p(θ) / (2π sin θ) with
    /// p(θ) = 1 / (θ ln(θ₂/θ₁)) on [θ₁, θ₂].
    pub fn turn_density(&self, theta: f32) -> f64 {
        if theta < self.theta1 || theta > self.theta2 {
            return 0.0;
        }
        let t = theta as f64;
        1.0 / (t * (self.theta2 as f64 / self.theta1 as f64).ln() * 2.0 * std::f64::consts::PI * t.sin())
    }

    /// The direction `old` turned by an angle θ drawn with density ∝ 1/θ on [θ₁, θ₂] (θ =
    /// θ₂ (θ₁/θ₂)^u) about a uniformly chosen axis, and θ.
    pub fn turn(&self, old: Vec3, rng: &mut mcmc::Rng) -> (Vec3, f32) {
        let theta = self.theta2 * (self.theta1 / self.theta2).powf(rng.uniform_f32());
        let phi = 2.0 * std::f32::consts::PI * rng.uniform_f32();
        let dir = Frame::from_normal(old)
            .to_world(Vec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos()))
            .normalize();
        (dir, theta)
    }

    /// The radii r₁, r₂ by which a distant light's beam is shifted on a path `v` it lights
    /// (`shift`): those that move the image point by the image steps' r₁ to r₂ pixels, as a
    /// shift r moves x_{k−1} by about r (the chain images a parallel beam; at distance d from
    /// the camera that is r / (α d) pixels). With fixed angles, the turn at x₁ that moves x_{k−1}
    /// as far. (Returned as a perturbation whose θ₁, θ₂ are the radii.)
    fn radii_for(&self, scene: &Scene, v: &[Vertex]) -> CausticPerturbation {
        let k = v.len() - 1;
        let scale = match self.image_steps {
            Some(_) => scene.camera.pixel_angle() * (v[k].p - v[k - 1].p).length(),
            None => (1..k - 1).map(|i| (v[i + 1].p - v[i].p).length()).sum(),
        };
        let (r1, r2) = self.image_steps.unwrap_or((self.theta1, self.theta2));
        let r2 = (r2 * scale).min(0.5 * scene.world_radius);
        CausticPerturbation {
            theta1: (r1 * scale).min(0.5 * r2),
            theta2: r2,
            image_steps: None,
        }
    }

    /// The density of shifting a beam by r, per unit area of the plane across it:
    /// p(r) / (2π r) with p(r) = 1 / (r ln(r₂/r₁)) on [r₁, r₂] (θ₁, θ₂ being the radii).
    fn shift_density(&self, r: f32) -> f64 {
        if r < self.theta1 || r > self.theta2 {
            return 0.0;
        }
        let r = r as f64;
        1.0 / (r * (self.theta2 as f64 / self.theta1 as f64).ln() * 2.0 * std::f64::consts::PI * r)
    }

    /// A shift across the beam of direction `w`: length r with density ∝ 1/r on [r₁, r₂] (θ₁,
    /// θ₂ being the radii), in a uniformly chosen direction; and r.
    fn shift(&self, w: Vec3, rng: &mut mcmc::Rng) -> (Vec3, f32) {
        let r = self.theta2 * (self.theta1 / self.theta2).powf(rng.uniform_f32());
        let phi = 2.0 * std::f32::consts::PI * rng.uniform_f32();
        let frame = Frame::from_normal(w);
        (frame.to_world(Vec3::new(r * phi.cos(), r * phi.sin(), 0.0)), r)
    }

    /// Proposes ȳ by turning the direction x_j → x_{j+1} (from a distant light, x₀: shifting
    /// its beam across itself) and retracing the chain.
    pub fn propose(&self, cx: &mut MutationContext, x: &MltPath) -> Option<Proposal> {
        let scene = cx.scene;
        let j = chain_start(scene, x)?;
        let v = x.vertices();
        let k = v.len() - 1;
        // The lobes of the chain, light → eye.
        let mut flags: Vec<BxdfFlags> = Vec::with_capacity(k - 2 - j);
        for i in j + 1..k - 1 {
            flags.push(x.scatter(i)?.flags);
        }
        // A distant light's x₀ is its direction (`FullPath::place_distant_light`): the beam
        // through x₁ is shifted by r across itself, and x'₁ is where the shifted ray, coming
        // from beyond the scene, first hits (the reverse shift by r leads back to x₁). x'₁ then
        // has the shift's density per unit area across the beam times |cos θ'₁|, as a light
        // subpath's x₁ has the disk's (`Vertex::pdf_light`).
        if let Some((w, _)) = v[j].distant_light(scene) {
            let radii = self.radii_for(scene, v);
            if !(radii.theta1 > 0.0 && radii.theta1 < radii.theta2) {
                return None;
            }
            let (offset, r) = radii.shift(w, cx.rng);
            let o = v[1].p + offset;
            let far = 3.0 * scene.world_radius + (o - scene.bounds.center()).length();
            let ray = Ray::new(o + w * far, -w);
            let y = self.retrace(cx, x, j, &flags, ray)?;
            let yv = y.vertices();
            let across = |p: Vertex| p.ng.dot(w).abs() as f64;
            let forward = radii.shift_density(r) * across(yv[1]);
            let backward = self.radii_for(scene, yv).shift_density(r) * across(v[1]);
            return self.in_the_chains_measure(scene, x, y, forward, backward);
        }
        let old = v[j].ray_direction_to(&v[j + 1]);
        let angles = self.angles_for(scene, v, j);
        if !(angles.theta1 > 0.0 && angles.theta1 < angles.theta2) {
            return None;
        }
        let (dir, theta) = angles.turn(old, cx.rng);
        let ray = Scene::spawn_ray(v[j].p, v[j].ng, dir);
        let y = self.retrace(cx, x, j, &flags, ray)?;
        let yv = y.vertices();
        let back = self.angles_for(scene, yv, j).turn_density(theta);
        let t_forward_light = angles.turn_density(theta) * v[j].convert_density(1.0, &yv[j + 1], scene) as f64;
        let t_backward_light = back * v[j].convert_density(1.0, &v[j + 1], scene) as f64;
        self.in_the_chains_measure(scene, x, y, t_forward_light, t_backward_light)
    }

    /// The proposal ȳ with T(x̄→ȳ) and T(ȳ→x̄) from their densities in the light direction's
    /// reduced measure (`forward` of ȳ's x_{j+1}, `backward` of x̄'s), each divided by
    /// dν_E/dν_L of its target path.
    fn in_the_chains_measure(
        &self,
        scene: &Scene,
        x: &MltPath,
        y: MltPath,
        forward: f64,
        backward: f64,
    ) -> Option<Proposal> {
        let (ly, lx) = (y.light_measure_factor(scene), x.light_measure_factor(scene));
        if !(ly > 0.0 && lx > 0.0) {
            return None;
        }
        Some(Proposal {
            y,
            forward: forward / ly,
            backward: backward / lx,
        })
    }

    /// ȳ: x̄'s vertices up to x_j, then the chain retraced from `ray` through the lobes
    /// `flags`, its last vertex x'_{k−1} and x̄'s camera vertex; evaluated.
    fn retrace(
        &self,
        cx: &mut MutationContext,
        x: &MltPath,
        j: usize,
        flags: &[BxdfFlags],
        mut ray: Ray,
    ) -> Option<MltPath> {
        let scene = cx.scene;
        let v = x.vertices();
        let k = v.len() - 1;
        let mut vertices: Vec<Vertex> = cx.buffers.take(k + 1);
        vertices.extend_from_slice(&v[..=j]);
        for &want in flags {
            let (w, next) = retrace_delta(cx, ray, want, TransportMode::Importance)?;
            vertices.push(w);
            ray = next;
        }
        // A medium vertex x_{k−1} (a volumetric caustic) keeps its distance from the chain's
        // last vertex: the move is then one of x_{j+1} alone, whose density is the turn's (the
        // distance is a coordinate of both paths' measure that the move does not change; a
        // surface in between blocks the new edge, and another medium there makes ȳ invalid:
        // `FullPath::edge_media`).
        let last = match MediumEnd::of(x, k - 1, k - 2) {
            Some(end) => end.place(scene, vertices.last()?.p, ray.d),
            None => trace_vertex(scene, ray, Rgb::WHITE, TransportMode::Importance, cx.rays)?,
        };
        vertices.push(last);
        vertices.push(v[k]);
        let y = FullPath { vertices };
        if !y.strategy_possible(scene, k) {
            return None;
        }
        // Only the join to the camera is untested.
        // Kept: x̄'s edges before x_j.
        let kept = Kept {
            from: Some(x),
            runs: [(0, 0, j), (0, 0, 0)],
        };
        MltPath::evaluate_keeping(scene, y, cx.domain, &[k - 1], cx.rays, kept)
    }
}
