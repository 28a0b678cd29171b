//! A complete path x̄ = x₀ … x_k (light to eye) with its measurement contribution f(x̄), the
//! area-measure density of generating it with each (s, t) strategy, and its MIS weights — all
//! computed from the vertices alone (thesis eq. 8.7, 10.6, 10.9), without the subpaths that
//! produced it. Metropolis light transport evaluates mutated paths with it; BDPT's incremental
//! weights are tested against it.

use super::{visible, MisHeuristic, SpecularScatter, Vertex, VertexKind};
use crate::bsdf::TransportMode;
use crate::geometry::Ray;
use crate::medium::FreeFlight;
use crate::scene::{LocalRayCount, Scene};
use crate::spectrum::Rgb;

/// A complete light transport path, stored light → eye: `vertices[0]` emits (a light vertex or
/// a surface of an area light or an escaped-ray endpoint), `vertices[k]` is the camera.
#[derive(Clone, Debug, Default)]
pub struct FullPath {
    /// The vertices x₀ … x_k.
    pub vertices: Vec<Vertex>,
}

/// Per-vertex densities of a full path (area measure; directions for points at infinity).
#[derive(Clone, Debug, Default)]
pub struct PathDensities {
    /// `fwd[i]`: density of x_i when sampled from x_{i−1} (light direction); `fwd[0]` is the
    /// density of choosing x₀ as a light subpath origin (for a point or spot light, the
    /// probability of choosing the light: its position is fixed).
    pub fwd: Vec<f32>,
    /// `rev[i]`: density of x_i when sampled from x_{i+1} (eye direction); `rev[k]` is unused.
    pub rev: Vec<f32>,
}

impl PathDensities {
    /// These densities with the media's free-flight factors multiplied in (`media`: one
    /// [`EdgeMedium`] per edge, as [`FullPath::edge_media`] gives them; empty without media):
    /// the density of x_i sampled from x_{i−1} takes edge i − 1's `fwd`, the density of x_i
    /// sampled from x_{i+1} edge i's `rev`. These are the densities with which BDPT samples the
    /// path's strategies in a scene with media.
    pub fn with_media(&self, media: &[EdgeMedium]) -> PathDensities {
        let mut d = self.clone();
        for (i, f) in d.fwd.iter_mut().enumerate() {
            *f *= EdgeMedium::fwd_factor(media, i);
        }
        for (i, r) in d.rev.iter_mut().enumerate() {
            *r *= EdgeMedium::rev_factor(media, i);
        }
        d
    }
}

/// The delta scattering of each delta vertex of a path ([`Vertex::specular_scatter`]), found
/// once: the path's f̃, its reduced densities and the perturbations that retrace its delta
/// chains all read them.
#[derive(Clone, Debug, Default)]
pub struct SpecularScatters(Vec<Option<SpecularScatter>>);

impl SpecularScatters {
    /// The scatterings of `path`'s delta vertices; `None` if one of them matches no lobe (then
    /// f(x̄) = 0). Allocates nothing for a path without delta vertices.
    pub fn of(path: &FullPath) -> Option<SpecularScatters> {
        let scatters = SpecularScatters::found(path);
        let x = &path.vertices;
        let all = (1..x.len().saturating_sub(1)).all(|i| !x[i].delta || scatters.at(i).is_some());
        all.then_some(scatters)
    }

    /// The scatterings that exist (a delta vertex that matches no lobe has none).
    fn found(path: &FullPath) -> SpecularScatters {
        let x = &path.vertices;
        let n = x.len();
        if !x.iter().take(n.saturating_sub(1)).skip(1).any(|v| v.delta) {
            return SpecularScatters(Vec::new());
        }
        let mut out = Vec::with_capacity(n);
        out.push(None);
        for i in 1..n - 1 {
            out.push(if x[i].delta {
                x[i].specular_scatter(&x[i + 1], &x[i - 1])
            } else {
                None
            });
        }
        SpecularScatters(out)
    }

    /// The scattering at vertex i (`None` if x_i is no delta vertex).
    pub fn at(&self, i: usize) -> Option<&SpecularScatter> {
        self.0.get(i).and_then(Option::as_ref)
    }
}

impl FullPath {
    /// Puts a distant light's x₀ where the paths' measure has it: one unit from x₁ towards
    /// the light. Its direction is the light's whatever point of the light's disk a light
    /// subpath left from, or whichever x₁ a mutation joined it to; f and the densities take it
    /// as that direction (`Vertex::le`, `Vertex::pdf_light`), and the edge is tested for
    /// visibility towards infinity. Other paths are left as they are.
    pub fn place_distant_light(&mut self, scene: &Scene) {
        if self.vertices.len() < 2 {
            return;
        }
        if let Some((w, _)) = self.vertices[0].distant_light(scene) {
            let p1 = self.vertices[1].p;
            let x0 = &mut self.vertices[0];
            x0.p = p1 + w;
            x0.ng = -w;
            x0.ns = -w;
        }
    }

    /// The path of strategy (s, t): `light[..s]` followed by `camera[..t]` reversed.
    pub fn from_subpaths(light: &[Vertex], camera: &[Vertex], s: usize, t: usize) -> FullPath {
        let mut vertices = Vec::with_capacity(s + t);
        vertices.extend_from_slice(&light[..s]);
        vertices.extend(camera[..t].iter().rev().copied());
        FullPath { vertices }
    }

    /// The path a connection of strategy (s, t) made: like [`Self::from_subpaths`], with the
    /// vertex the connection sampled (`sampled`: the light point for s = 1, the lens point for
    /// t = 1) in place of the subpath's end, and the two joined vertices not flagged `delta`
    /// (a connection evaluates their BSDFs, whatever lobe their subpaths sampled next).
    pub fn from_connection(
        light: &[Vertex],
        camera: &[Vertex],
        s: usize,
        t: usize,
        sampled: Option<Vertex>,
    ) -> FullPath {
        let mut path = FullPath::from_subpaths(light, camera, s, t);
        let x = &mut path.vertices;
        if let Some(v) = sampled {
            if s == 1 {
                x[0] = v;
            } else if t == 1 {
                x[s] = v;
            }
        }
        if s > 0 {
            x[s - 1].delta = false;
        }
        x[s].delta = false;
        path
    }

    /// Number of edges k.
    pub fn edges(&self) -> usize {
        self.vertices.len().saturating_sub(1)
    }

    /// The vertex densities in both directions (thesis §10.2's p→ and p←).
    pub fn densities(&self, scene: &Scene) -> PathDensities {
        let x = &self.vertices;
        let n = x.len();
        let mut fwd = vec![0.0f32; n];
        let mut rev = vec![0.0f32; n];
        if n < 2 {
            return PathDensities { fwd, rev };
        }
        // Light direction: x₀ is chosen as an origin, x₁ by the emission distribution, the
        // rest by BSDF sampling. A point or spot light's position is a Dirac distribution that
        // the path measure leaves out (its f has the light's intensity, `Vertex::le`), so its
        // x₀ has the density of choosing the light alone, as BDPT's light subpaths give it.
        // So is a distant light's direction (light sampling finds it with the light's choice
        // alone, and a light subpath's x₁ has the disk's density, `Vertex::pdf_light`).
        fwd[0] = match x[0].light_index(scene) {
            Some(l) if x[0].is_fixed_light(scene) => scene.light_pdf(l),
            _ => x[0].pdf_light_origin(scene, &x[1]),
        };
        fwd[1] = x[0].pdf_light(scene, &x[1]);
        for i in 2..n {
            fwd[i] = if x[i - 1].delta {
                0.0
            } else {
                x[i - 1].pdf(scene, Some(&x[i - 2]), &x[i])
            };
        }
        // Eye direction: x_{k−1} from the camera, the rest by BSDF sampling (x₀ included: the
        // camera subpath hitting the light).
        let k = n - 1;
        rev[k - 1] = x[k].pdf(scene, None, &x[k - 1]);
        for i in (0..k - 1).rev() {
            rev[i] = if x[i + 1].delta {
                0.0
            } else {
                x[i + 1].pdf(scene, Some(&x[i + 2]), &x[i])
            };
        }
        PathDensities { fwd, rev }
    }

    /// The vertex densities in the reduced measure of paths with delta vertices, in which
    /// f̃ = [`Self::contribution`] and f̃/p̃_s equals every strategy's BDPT estimate. For each
    /// delta vertex x_i, the Dirac distribution is taken in the eye direction (x_{i−1} is
    /// determined by x_i and x_{i+1}, as a camera subpath finds it), together with the area
    /// conversion at x_{i−1}: then x_{i−1} sampled from x_i has density p̃ = the lobe's
    /// probability, and x_{i+1} sampled from x_i in the light direction has
    /// p̃ = pdf · conv(x_i→x_{i+1}) / (J · conv(x_i→x_{i−1})), J = |dω_E/dω_L| — the density
    /// of the light direction's own reduced measure carried over by the local change of
    /// variables. Without delta vertices these are [`Self::densities`].
    pub fn reduced_densities(&self, scene: &Scene) -> PathDensities {
        self.reduced_densities_with(scene, &SpecularScatters::found(self))
    }

    /// [`Self::reduced_densities`] with the path's delta scatterings already found (a delta
    /// vertex without one gets zero densities).
    pub fn reduced_densities_with(&self, scene: &Scene, scatters: &SpecularScatters) -> PathDensities {
        let mut d = self.densities(scene);
        let x = &self.vertices;
        let n = x.len();
        for i in 1..n.saturating_sub(1) {
            if !x[i].delta {
                continue;
            }
            match scatters.at(i) {
                Some(sp) => {
                    d.rev[i - 1] = sp.pdf;
                    let conv_next = x[i].convert_density(1.0, &x[i + 1], scene);
                    let conv_prev = x[i].convert_density(1.0, &x[i - 1], scene);
                    d.fwd[i + 1] = if conv_prev > 0.0 && sp.jacobian > 0.0 {
                        sp.pdf * conv_next / (sp.jacobian * conv_prev)
                    } else {
                        0.0
                    };
                }
                None => {
                    d.rev[i - 1] = 0.0;
                    d.fwd[i + 1] = 0.0;
                }
            }
        }
        d
    }

    /// dν_E/dν_L: the factor that turns f̃ (and densities) of the eye-direction reduced measure
    /// of [`Self::reduced_densities`] into those of the light-direction one, in which each
    /// delta vertex's Dirac distribution is taken in the direction towards the eye (as a
    /// light subpath meets it): Π J · conv(x_i→x_{i−1}) / conv(x_i→x_{i+1}) over the delta
    /// vertices. 0 if a delta vertex matches no lobe.
    pub fn light_measure_factor(&self, scene: &Scene) -> f64 {
        SpecularScatters::of(self).map_or(0.0, |scatters| self.light_measure_factor_with(scene, &scatters))
    }

    /// [`Self::light_measure_factor`] with the path's delta scatterings already found.
    pub fn light_measure_factor_with(&self, scene: &Scene, scatters: &SpecularScatters) -> f64 {
        let x = &self.vertices;
        let mut factor = 1.0f64;
        for i in 1..x.len().saturating_sub(1) {
            if !x[i].delta {
                continue;
            }
            let Some(sp) = scatters.at(i) else {
                return 0.0;
            };
            let conv_next = x[i].convert_density(1.0, &x[i + 1], scene) as f64;
            let conv_prev = x[i].convert_density(1.0, &x[i - 1], scene) as f64;
            if conv_next == 0.0 {
                return 0.0;
            }
            factor *= sp.jacobian as f64 * conv_prev / conv_next;
        }
        factor
    }

    /// True if strategy `s` (s light vertices, t = k + 1 − s camera vertices) can generate this
    /// path: its connection does not pass through a delta vertex, a point light cannot be hit
    /// by the camera subpath, and lights at infinity cannot be connected to (pbrt-v3's rules).
    pub fn strategy_possible(&self, scene: &Scene, s: usize) -> bool {
        let x = &self.vertices;
        let k = x.len() - 1;
        if s > k || (s == 1 && k == 1) {
            // t ≥ 1: the camera is always sampled by the camera subpath; and a light point
            // joined directly to the lens (s = t = 1) is not one of the strategies of
            // `path::strategies` (BDPT's depth 0 adds it apart, `integrators::emitted`).
            return false;
        }
        if s == 0 {
            // (Not a point, spot or distant light.)
            return x[0].can_be_hit(scene);
        }
        // Connection edge x_{s−1} — x_s.
        let a = &x[s - 1];
        let b = &x[s];
        let a_ok = if s - 1 == 0 {
            !x[0].is_infinite_light(scene) || s == 1
        } else {
            !a.delta
        };
        a_ok && !b.delta
    }

    /// The density p_s(x̄) of generating this path with s light vertices (thesis eq. 10.6),
    /// remapping delta vertices' zero densities to one as the ratios do.
    pub fn strategy_pdf(&self, d: &PathDensities, s: usize) -> f32 {
        let remap = |f: f32| if f != 0.0 { f } else { 1.0 };
        let k = self.vertices.len() - 1;
        let mut p = 1.0f32;
        for i in 0..s {
            p *= remap(d.fwd[i]);
        }
        for i in s..k {
            p *= remap(d.rev[i]);
        }
        p
    }

    /// The MIS weight of strategy `s` for this path: p_s^β / Σ_i p_i^β over the possible
    /// strategies (thesis eq. 10.9), computed with ratios as pbrt-v3 does.
    pub fn mis_weight(&self, scene: &Scene, d: &PathDensities, s: usize, heuristic: MisHeuristic) -> f32 {
        let k = self.vertices.len() - 1;
        if k + 1 == 2 {
            return 1.0;
        }
        let remap = |f: f32| if f != 0.0 { f } else { 1.0 };
        let h = |r: f32| match heuristic {
            MisHeuristic::Balance => r,
            MisHeuristic::Power => r * r,
        };
        let mut sum = 0.0f32;
        // Fewer light vertices: x_i moves from the light subpath to the camera subpath.
        let mut r = 1.0f32;
        for i in (0..s).rev() {
            r *= remap(d.rev[i]) / remap(d.fwd[i]);
            if self.strategy_possible(scene, i) {
                sum += h(r);
            }
        }
        // More light vertices.
        let mut r = 1.0f32;
        for i in s + 1..=k {
            r *= remap(d.fwd[i - 1]) / remap(d.rev[i - 1]);
            if self.strategy_possible(scene, i) {
                sum += h(r);
            }
        }
        let w = 1.0 / (1.0 + sum);
        if w.is_finite() {
            w
        } else {
            0.0
        }
    }

    /// The path's BDPT value c(x̄) = L / Σ_s p̃_s(x̄) for a path whose f̃ has luminance L: the
    /// balance-heuristic combination of every strategy that can generate it (thesis eq. 10.9
    /// with β = 1), which is what one BDPT sample of it adds to its pixel at one sample per
    /// pixel, whichever strategy found it. `d` are the reduced densities
    /// ([`Self::reduced_densities`]), in which f̃/p̃_s is every strategy's estimate; the sum is
    /// taken in logarithms (a long path's densities pass f64's range). +∞ if no strategy can
    /// generate the path (BDPT never finds it).
    pub fn balance_value(&self, scene: &Scene, d: &PathDensities, luminance: f64) -> f64 {
        let k = self.edges();
        if !(luminance > 0.0) {
            return 0.0;
        }
        let ln = |p: f32| if p > 0.0 { (p as f64).ln() } else { f64::NEG_INFINITY };
        // ln p̃_s = Σ_{i<s} ln fwd[i] + Σ_{s≤i<k} ln rev[i], for s = 0 … k.
        let mut ln_fwd = 0.0f64;
        let mut ln_rev: f64 = (0..k).map(|i| ln(d.rev[i])).sum();
        // Σ_s p̃_s as max · Σ exp(ln p̃_s − max), accumulated as the maximum grows (no
        // allocation: the chains call this for every proposal).
        let (mut max, mut sum) = (f64::NEG_INFINITY, 0.0f64);
        for s in 0..=k {
            if s > 0 {
                ln_fwd += ln(d.fwd[s - 1]);
                ln_rev -= ln(d.rev[s - 1]);
                if ln_rev.is_nan() {
                    // −∞ − (−∞): recompute the suffix exactly.
                    ln_rev = (s..k).map(|i| ln(d.rev[i])).sum();
                }
            }
            let lp = ln_fwd + ln_rev;
            if lp > f64::NEG_INFINITY && self.strategy_possible(scene, s) {
                if lp > max {
                    sum = sum * (max - lp).exp() + 1.0;
                    max = lp;
                } else {
                    sum += (lp - max).exp();
                }
            }
        }
        if sum == 0.0 {
            return f64::INFINITY;
        }
        (luminance.ln() - max - sum.ln()).exp()
    }

    /// The measurement contribution f(x̄) (thesis eq. 8.7): emitted radiance × geometric terms
    /// × BSDFs × importance, with visibility of every edge tested, and the raster position of
    /// the path. `None` if the camera does not see x_{k−1} or any factor is zero. At a vertex
    /// flagged `delta`, f is a Dirac distribution in area measure; the value returned is then
    /// the reduced contribution f̃ of [`Self::reduced_densities`]: the lobe's weight instead of
    /// the BSDF, and no geometric factor for the edge on the vertex's light side.
    pub fn contribution(&self, scene: &Scene, rays: &mut LocalRayCount) -> Option<(Rgb, crate::geometry::Vec2)> {
        let k = self.edges();
        let c = self.unoccluded_contribution(scene)?;
        self.edges_visible(scene, 0..k, rays).then_some(c)
    }

    /// True if every edge (x_i, x_{i+1}) for i in `edges` is unblocked.
    pub fn edges_visible(&self, scene: &Scene, edges: std::ops::Range<usize>, rays: &mut LocalRayCount) -> bool {
        let x = &self.vertices;
        edges.into_iter().all(|i| visible(scene, &x[i], &x[i + 1], rays))
    }

    /// [`Self::contribution`] without the visibility tests (for callers that know which edges
    /// are unblocked already and test the others with [`Self::edges_visible`]).
    pub fn unoccluded_contribution(&self, scene: &Scene) -> Option<(Rgb, crate::geometry::Vec2)> {
        self.unoccluded_contribution_with(scene, &SpecularScatters::of(self)?)
    }

    /// [`Self::unoccluded_contribution`] with the path's delta scatterings already found.
    pub fn unoccluded_contribution_with(
        &self,
        scene: &Scene,
        scatters: &SpecularScatters,
    ) -> Option<(Rgb, crate::geometry::Vec2)> {
        let ([r, g, b], p) = self.unoccluded_contribution_f64(scene, scatters)?;
        Some((Rgb::new(r as f32, g as f32, b as f32), p))
    }

    /// [`Self::unoccluded_contribution_with`] in double precision. f itself can pass f32's
    /// range where its density does too: a path bouncing 13 times in a 1.3 mm crack between
    /// glossy surfaces (coffee's maker) has G ≈ 5·10⁵ per edge and BSDF values to 7·10⁴, and
    /// f > 10³⁸ (BDPT never forms f alone: its throughputs are ratios f/p).
    pub fn unoccluded_contribution_f64(
        &self,
        scene: &Scene,
        scatters: &SpecularScatters,
    ) -> Option<([f64; 3], crate::geometry::Vec2)> {
        let x = &self.vertices;
        let n = x.len();
        if n < 2 || x[n - 1].kind != VertexKind::Camera {
            return None;
        }
        let k = n - 1;
        let (we, p_raster) = scene
            .camera
            .we(&Ray::new(x[k].p, (x[k - 1].p - x[k].p).normalize_or_zero()))?;
        let mut f = F64Rgb::of(x[0].le(scene, &x[1]) * we);
        if f.is_black() {
            return None;
        }
        for i in 1..k {
            // x_i scatters light arriving from x_{i−1} towards x_{i+1}: with wo = towards the
            // eye, this is the BSDF f(x_{i+1} → x_i → x_{i−1}) in radiance mode; a delta
            // vertex contributes its lobe's weight instead (see `reduced_densities`).
            let v = &x[i];
            if v.delta {
                f.mul(scatters.at(i)?.r);
            } else if v.kind == VertexKind::Medium {
                // A scattering point in a medium: σs there times the phase function (the
                // medium's transmittance along the edges is in `edge_media`).
                let (Some(m), Some(phase)) = (v.medium, &v.phase) else {
                    return None;
                };
                let sigma_s = scene.media[m as usize].sigma_s_at(v.p);
                let wo = (x[i + 1].p - v.p).normalize_or_zero();
                let wi = (x[i - 1].p - v.p).normalize_or_zero();
                f.mul(sigma_s * phase.p(wo, wi));
            } else {
                let Some(bsdf) = &v.bsdf else {
                    return None;
                };
                let wo = (x[i + 1].p - v.p).normalize_or_zero();
                let wi = (x[i - 1].p - v.p).normalize_or_zero();
                f.mul(bsdf.f(wo, wi, TransportMode::Radiance));
            }
            if f.is_black() {
                return None;
            }
        }
        // Edge factors in pbrt-v3's convention (which BDPT's estimates follow, the adjoint BSDF
        // of light subpaths included, thesis §5.3): at a surface vertex, the cosine towards the
        // light side uses the shading normal and the one towards the eye side the geometric
        // normal; lights use their surface normal, the camera its viewing direction.
        for i in 0..k {
            let (a, b) = (&x[i], &x[i + 1]);
            if b.delta {
                // The edge on the light side of a delta vertex: its geometry went with the delta.
                continue;
            }
            let d = b.p - a.p;
            let d2 = d.length_squared();
            if d2 == 0.0 {
                return None;
            }
            let w = d / d2.sqrt();
            let mut g = if a.is_infinite_light(scene) { 1.0 } else { 1.0 / d2 };
            // (A point light's vertex carries the direction it was sampled in as its normal:
            // it is no surface, and its intensity already says how it emits.)
            if a.on_surface() && !a.is_infinite_light(scene) && !a.is_delta_light(scene) {
                g *= a.ng.dot(w).abs();
            }
            if b.kind == VertexKind::Camera {
                // The lens is a surface facing the view direction: We is defined per unit lens
                // area and projected solid angle (pbrt-v3 eq. 16.3).
                g *= scene.camera.forward().dot(w).abs();
            } else if b.on_surface() {
                g *= b.ns.dot(w).abs();
            }
            f.scale(g as f64);
            if f.is_black() {
                return None;
            }
        }
        Some((f.0, p_raster))
    }
}

/// What the media along one edge x_i — x_{i+1} of a path do, for path-space MLT in scenes with
/// media: the transmittance, which f(x̄) takes, and the factors that free-flight sampling
/// (delta tracking in a grid: [`crate::medium::Medium::free_flight`]) puts into the densities of
/// the edge's two ends when one is sampled from the other along the edge. The edge's pieces are
/// those between the surfaces without material it crosses; sampling x_{i+1} from x_i passes
/// every piece before x_{i+1}'s, then scatters at x_{i+1} (a medium vertex: the scattering
/// density, per unit length, which with the solid-angle density and 1/d² makes a volume
/// density) or passes its piece too (a surface).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EdgeMedium {
    /// Tr(x_i ↔ x_{i+1}).
    pub tr: Rgb,
    /// The factor in the density of x_{i+1} sampled from x_i.
    pub fwd: f32,
    /// The factor in the density of x_i sampled from x_{i+1}.
    pub rev: f32,
}

impl EdgeMedium {
    /// The factor free-flight sampling puts into the density of x_i sampled from x_{i−1}
    /// (edge i − 1's `fwd`; 1 for x₀ and without media), `media` one entry per edge.
    pub fn fwd_factor(media: &[EdgeMedium], i: usize) -> f32 {
        i.checked_sub(1).and_then(|e| media.get(e)).map_or(1.0, |e| e.fwd)
    }

    /// The same for x_i sampled from x_{i+1} (edge i's `rev`; 1 for the last vertex and
    /// without media).
    pub fn rev_factor(media: &[EdgeMedium], i: usize) -> f32 {
        media.get(i).map_or(1.0, |e| e.rev)
    }

    /// `f` (a path's unoccluded contribution, per channel) times the transmittance of every
    /// edge in `media`: f(x̄) in a scene with media.
    pub fn times_transmittance(f: [f64; 3], media: &[EdgeMedium]) -> [f64; 3] {
        media.iter().fold(f, |[r, g, b], e| {
            [r * e.tr.r as f64, g * e.tr.g as f64, b * e.tr.b as f64]
        })
    }
}

/// One piece of an edge between boundaries: its medium and what that does along it.
#[derive(Clone, Copy, Debug)]
struct Piece {
    medium: Option<u32>,
    flight: FreeFlight,
}

impl Default for Piece {
    fn default() -> Piece {
        Piece {
            medium: None,
            flight: FreeFlight::VACUUM,
        }
    }
}

impl FullPath {
    /// The media along every edge ([`EdgeMedium`]), tracing each from its eye-side end. The
    /// media are found from the camera's on, edge by edge: each surface vertex is given the
    /// medium the ray from its eye-side neighbour reaches it in (so vertices found by tracing
    /// alone, as the perturbations find them, get theirs). `None` if an edge is blocked or a
    /// medium vertex lies in another medium than the one its edge reaches it in.
    pub fn edge_media(&mut self, scene: &Scene, rays: &mut LocalRayCount) -> Option<Vec<EdgeMedium>> {
        self.edge_media_keeping(scene, rays, |_| None)
    }

    /// [`Self::edge_media`], taking edge i as `known(i)` gives it instead of tracing it: an
    /// edge between two vertices copied from a path already evaluated (a mutation's kept
    /// vertices), which has the same media. (Unless the medium of its eye-side vertex changed
    /// in this pass, which only a scene whose media contradict each other makes happen: the
    /// edge is traced then.)
    pub fn edge_media_keeping(
        &mut self,
        scene: &Scene,
        rays: &mut LocalRayCount,
        known: impl Fn(usize) -> Option<EdgeMedium>,
    ) -> Option<Vec<EdgeMedium>> {
        let k = self.edges();
        let x = &mut self.vertices;
        // Whether the eye-side vertex of the next edge got another medium in this pass.
        let mut changed = false;
        if let Some(camera) = x.last_mut() {
            changed = camera.medium != scene.camera_medium;
            camera.medium = scene.camera_medium;
        }
        let mut media = vec![
            EdgeMedium {
                tr: Rgb::WHITE,
                fwd: 1.0,
                rev: 1.0
            };
            k
        ];
        for i in (0..k).rev() {
            if let Some(e) = known(i).filter(|_| !changed) {
                media[i] = e;
                continue;
            }
            let (light_side, eye_side) = x.split_at_mut(i + 1);
            let (e, arrival) = edge_medium(scene, &light_side[i], &eye_side[0], rays)?;
            media[i] = e;
            changed = false;
            if light_side[i].kind == VertexKind::Surface {
                changed = light_side[i].medium != arrival;
                light_side[i].medium = arrival;
            }
        }
        Some(media)
    }
}

/// [`EdgeMedium`] of the edge a — b (a on the light side), traced from b, and the medium the
/// trace reaches a in.
fn edge_medium(scene: &Scene, a: &Vertex, b: &Vertex, rays: &mut LocalRayCount) -> Option<(EdgeMedium, Option<u32>)> {
    // From the finite end b (a may be a light at infinity).
    let (pb, pa) = super::connection_ends(scene, b, a);
    let medium = b.medium_towards(scene, (a.p - b.p).normalize_or_zero());
    let (mut at_b, mut at_a) = (Piece::default(), Piece::default());
    let (mut before, mut before_last, mut after_first) = (1.0f32, 1.0f32, 1.0f32);
    let mut pieces = 0usize;
    let mut tr = Rgb::WHITE;
    let open = scene.segments(pb, pa, medium, rays, |m, ray, t, is_last| {
        let len = if is_last { (pa.0 - ray.o).length() } else { t };
        let flight = match m {
            Some(m) => scene.media[m as usize].free_flight(ray, t, len),
            None => FreeFlight::VACUUM,
        };
        tr *= flight.tr;
        let piece = Piece { medium: m, flight };
        if pieces == 0 {
            at_b = piece;
        } else {
            after_first *= flight.pass;
        }
        at_a = piece;
        before_last = before;
        before *= flight.pass;
        pieces += 1;
        !tr.is_black()
    });
    if !open {
        return None;
    }
    // Each end's piece: its scattering density at that end (a medium vertex) or its pass
    // probability, times the passes of the other pieces. The trace runs from b: b is the
    // first piece's origin, a the last piece's far end.
    let end = |v: &Vertex, piece: Piece, scatter: f32, others: f32| -> Option<f32> {
        let factor = match (v.kind, piece.medium) {
            (VertexKind::Medium, Some(m)) if v.medium == Some(m) => scatter,
            (VertexKind::Medium, _) => return None,
            (_, Some(_)) => piece.flight.pass,
            (_, None) => 1.0,
        };
        Some(factor * others)
    };
    let e = EdgeMedium {
        tr,
        fwd: end(b, at_b, at_b.flight.scatter_near, after_first)?,
        rev: end(a, at_a, at_a.flight.scatter_far, before_last)?,
    };
    Some((e, at_a.medium))
}

/// An RGB value in double precision, for products that can leave f32's range.
#[derive(Clone, Copy, Debug)]
struct F64Rgb([f64; 3]);

impl F64Rgb {
    fn of(c: Rgb) -> F64Rgb {
        F64Rgb([c.r as f64, c.g as f64, c.b as f64])
    }
    fn mul(&mut self, c: Rgb) {
        self.0[0] *= c.r as f64;
        self.0[1] *= c.g as f64;
        self.0[2] *= c.b as f64;
    }
    fn scale(&mut self, k: f64) {
        self.0.iter_mut().for_each(|v| *v *= k);
    }
    fn is_black(&self) -> bool {
        self.0.iter().all(|&v| v == 0.0)
    }
}

/// Selective Metropolis's split of path space (Bitterli and Jarosz 2019): the paths of at least
/// `min_edges` edges whose BDPT value c(x̄) ([`FullPath::balance_value`]) exceeds `tau` — the
/// ones BDPT finds as rare, bright samples — belong to the Markov chains; every other path to
/// the BDPT pass. Both sides ask this one function of the path, so each path is counted once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SelectiveSplit {
    /// The threshold τ on c(x̄) (luminance per sample at one sample per pixel).
    pub tau: f64,
    /// The shortest paths the chains take (edges).
    pub min_edges: usize,
}

/// How far below τ a BDPT estimate f̃/p_s may be while its path's c(x̄) exceeds τ: c ≤ f̃/p̃_s
/// always (p̃_s is one term of the sum), and the estimate equals f̃/p̃_s except for s = 1 on a
/// sphere light, which is sampled by the cone it subtends; that density is at most 4× the area
/// density p̃ counts (4·cos θ from afar, 2·cos θ up close). Paths from infinite lights differ
/// by a few percent (`tests/path_core.rs` checks both). 8 leaves room for round-off.
pub const ESTIMATE_MARGIN: f64 = 8.0;

impl SelectiveSplit {
    /// True if the chains own the path `x` of reduced densities `d` and f̃ of luminance
    /// `luminance`.
    pub fn owns(&self, scene: &Scene, x: &FullPath, d: &PathDensities, luminance: f64) -> bool {
        x.edges() >= self.min_edges && x.balance_value(scene, d, luminance) > self.tau
    }

    /// The path of the BDPT connection (s, t) of `light` and `camera` whose estimate is
    /// `estimate` (`sampled`: the vertex the connection sampled, for s = 1 or t = 1), if the
    /// chains own it. Most estimates are far below τ, and then so is c(x̄): only the others
    /// build the path and its densities (and in a scene with media trace its edges for their
    /// transmittance and free-flight densities, [`FullPath::edge_media`], as the chains do).
    pub fn owned_path(
        &self,
        scene: &Scene,
        (light, camera): (&[Vertex], &[Vertex]),
        (s, t): (usize, usize),
        sampled: Option<&Vertex>,
        estimate: Rgb,
        rays: &mut LocalRayCount,
    ) -> Option<FullPath> {
        if s + t - 1 < self.min_edges || (estimate.luminance() as f64) * ESTIMATE_MARGIN <= self.tau {
            return None;
        }
        let mut x = FullPath::from_connection(light, camera, s, t, sampled.copied());
        let scatters = SpecularScatters::of(&x)?;
        let (mut f, _) = x.unoccluded_contribution_f64(scene, &scatters)?;
        let mut d = x.reduced_densities_with(scene, &scatters);
        if scene.has_media() {
            let media = x.edge_media(scene, rays)?;
            f = EdgeMedium::times_transmittance(f, &media);
            d = d.with_media(&media);
        }
        let luminance = crate::film::image::luminance64(f);
        self.owns(scene, &x, &d, luminance).then_some(x)
    }
}
