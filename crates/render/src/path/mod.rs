//! The shared path core (thesis ch. 8–10): path vertices with their area-measure densities,
//! light and camera subpaths by random walks, the connection of a light and a camera subpath
//! with its visibility test, the measurement contribution, and the MIS weight of an (s, t)
//! strategy computed from per-vertex density ratios without re-tracing (pbrt-v3 §16.3).
//!
//! Conventions. A light subpath `y₀ … y_{s−1}` starts on a light; a camera subpath
//! `z₀ … z_{t−1}` starts at the camera. The complete path of strategy (s, t) is, light to eye,
//! `x̄ = y₀ … y_{s−1} z_{t−1} … z₀` with k + 1 = s + t vertices. Every vertex stores
//! `pdf_fwd`, the area density of sampling it from its predecessor along its own subpath, and
//! `pdf_rev`, the area density of sampling it from its successor (i.e. by the other subpath's
//! direction); with both, the density of any strategy of the same path is a product of the
//! vertex densities (thesis eq. 10.6). Depth counts scattering vertices, as pbrt-v3's maxdepth.

pub mod full;

use crate::bsdf::{Bsdf, TransportMode};
use crate::geometry::{Ray, Vec2, Vec3};
use crate::interaction::SurfaceInteraction;
use crate::medium::HenyeyGreenstein;
use crate::sampler::Sampler;
use crate::scene::{LocalRayCount, Scene};
use crate::spectrum::Rgb;

/// What kind of point a vertex is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VertexKind {
    /// The camera (lens point).
    Camera,
    /// A point on a light, or (with `light == None`) the endpoint of a ray that escaped the
    /// scene, standing for every infinite light at once.
    Light {
        /// Index into [`Scene::lights`], `None` for an escaped ray.
        light: Option<u32>,
    },
    /// A scattering point on a surface.
    Surface,
    /// A scattering point inside a participating medium (its phase function scatters; no
    /// normal, so no cosines in its densities or in G).
    Medium,
}

/// A vertex of a subpath.
#[derive(Clone, Copy, Debug)]
pub struct Vertex {
    /// Its kind.
    pub kind: VertexKind,
    /// Position (for an escaped ray, a point one unit along the ray).
    pub p: Vec3,
    /// Geometric normal (zero for points without a surface: pinhole camera, point light).
    pub ng: Vec3,
    /// Shading normal (zero where there is no surface).
    pub ns: Vec3,
    /// The surface geometry (for surface vertices).
    pub si: Option<SurfaceInteraction>,
    /// The BSDF (for surface vertices).
    pub bsdf: Option<Bsdf>,
    /// Throughput of the subpath up to and including this vertex (thesis α_i, eq. 10.3/10.4).
    pub beta: Rgb,
    /// True if the vertex scatters by a delta distribution (no connection through it).
    pub delta: bool,
    /// Area density of this vertex sampled from its predecessor on its own subpath.
    pub pdf_fwd: f32,
    /// Area density of this vertex sampled from its successor (from the other end).
    pub pdf_rev: f32,
    /// The medium the vertex is in: for a surface vertex, the medium of the ray that reached
    /// it (the surface's medium interface decides the medium on each side of it); for the
    /// camera and lights, theirs; `None` in vacuum and in scenes without media.
    pub medium: Option<u32>,
    /// For a medium vertex, its phase function.
    pub phase: Option<HenyeyGreenstein>,
    /// For a medium vertex, the unit direction towards its predecessor on its own subpath (a
    /// surface vertex keeps it in its interaction).
    pub wo: Vec3,
}

impl Vertex {
    fn new(kind: VertexKind, p: Vec3, ng: Vec3, beta: Rgb, pdf_fwd: f32) -> Vertex {
        Vertex {
            kind,
            p,
            ng,
            ns: ng,
            si: None,
            bsdf: None,
            beta,
            delta: false,
            pdf_fwd,
            pdf_rev: 0.0,
            medium: None,
            phase: None,
            wo: Vec3::ZERO,
        }
    }
    /// Writes into `slot` the vertex [`Vertex::new`] makes, field by field when `slot`
    /// already holds one: moving a whole vertex copies its (absent) BSDF's 648 bytes.
    #[inline]
    fn emplace(slot: &mut Option<Vertex>, kind: VertexKind, p: Vec3, ng: Vec3, beta: Rgb, pdf_fwd: f32) -> &mut Vertex {
        match slot {
            Some(v) => {
                v.reset(kind, p, ng, beta, pdf_fwd);
                v
            }
            None => slot.insert(Vertex::new(kind, p, ng, beta, pdf_fwd)),
        }
    }
    /// Makes this vertex the one [`Vertex::new`] makes, field by field.
    #[inline]
    fn reset(&mut self, kind: VertexKind, p: Vec3, ng: Vec3, beta: Rgb, pdf_fwd: f32) {
        self.kind = kind;
        self.p = p;
        self.ng = ng;
        self.ns = ng;
        self.si = None;
        self.bsdf = None;
        self.beta = beta;
        self.delta = false;
        self.pdf_fwd = pdf_fwd;
        self.pdf_rev = 0.0;
        self.medium = None;
        self.phase = None;
    }
    /// Makes this vertex the one [`Vertex::surface_without_bsdf`] makes, except that its BSDF
    /// is left as it was, for [`crate::material::Material::bsdf_into`] to rewrite in place.
    #[inline]
    fn reset_surface(&mut self, si: SurfaceInteraction, beta: Rgb, pdf_fwd: f32) {
        self.kind = VertexKind::Surface;
        self.p = si.p;
        self.ng = si.n;
        self.ns = si.shading.n;
        self.si = Some(si);
        self.beta = beta;
        self.delta = false;
        self.pdf_fwd = pdf_fwd;
        self.pdf_rev = 0.0;
        self.medium = None;
        self.phase = None;
    }
    /// The camera vertex at the lens point `p` (normal: the viewing direction for a thin lens,
    /// none for a pinhole, as in pbrt-v3 where the camera is not "on a surface").
    pub fn camera(p: Vec3, beta: Rgb) -> Vertex {
        Vertex::new(VertexKind::Camera, p, Vec3::ZERO, beta, 0.0)
    }
    /// A vertex on light `light` (or an escaped-ray endpoint when `None`).
    pub fn light(light: Option<u32>, p: Vec3, n: Vec3, beta: Rgb, pdf_fwd: f32) -> Vertex {
        Vertex::new(VertexKind::Light { light }, p, n, beta, pdf_fwd)
    }
    /// A surface vertex.
    pub fn surface(si: SurfaceInteraction, bsdf: Bsdf, beta: Rgb, pdf_fwd: f32) -> Vertex {
        Vertex {
            bsdf: Some(bsdf),
            ..Vertex::surface_without_bsdf(si, beta, pdf_fwd)
        }
    }
    /// A surface vertex whose BSDF is still to be set.
    fn surface_without_bsdf(si: SurfaceInteraction, beta: Rgb, pdf_fwd: f32) -> Vertex {
        Vertex {
            kind: VertexKind::Surface,
            p: si.p,
            ng: si.n,
            ns: si.shading.n,
            si: Some(si),
            bsdf: None,
            beta,
            delta: false,
            pdf_fwd,
            pdf_rev: 0.0,
            medium: None,
            phase: None,
            wo: Vec3::ZERO,
        }
    }
    /// A vertex in medium `medium` with phase function `phase`, reached along a ray whose
    /// direction points away from `wo`.
    pub fn in_medium(p: Vec3, medium: u32, phase: HenyeyGreenstein, wo: Vec3, beta: Rgb) -> Vertex {
        Vertex {
            medium: Some(medium),
            phase: Some(phase),
            wo,
            ..Vertex::new(VertexKind::Medium, p, Vec3::ZERO, beta, 0.0)
        }
    }
    /// The medium a ray leaving this vertex in direction `w` travels in (through a surface
    /// that separates media, the one on `w`'s side).
    #[inline]
    pub fn medium_towards(&self, scene: &Scene, w: Vec3) -> Option<u32> {
        match (&self.kind, &self.si) {
            (VertexKind::Surface, Some(si)) => scene.medium_after(si, w, self.medium),
            _ => self.medium,
        }
    }
    /// True if the point lies on a surface (its density conversions include a cosine).
    #[inline]
    pub fn on_surface(&self) -> bool {
        self.ng != Vec3::ZERO
    }
    /// The light this vertex emits from, if any (a light vertex or a surface on an area light).
    #[inline]
    pub fn light_index(&self, scene: &Scene) -> Option<u32> {
        match self.kind {
            VertexKind::Light { light } => light,
            VertexKind::Surface => self.si.as_ref().and_then(|si| scene.area_light(si)),
            VertexKind::Camera | VertexKind::Medium => None,
        }
    }
    /// True if the vertex emits light (light vertices and surfaces of area lights).
    pub fn is_light(&self, scene: &Scene) -> bool {
        match self.kind {
            VertexKind::Light { .. } => true,
            VertexKind::Surface => self.si.as_ref().is_some_and(|si| scene.area_light(si).is_some()),
            VertexKind::Camera | VertexKind::Medium => false,
        }
    }
    /// True for a light vertex whose position is a delta distribution (point, spot).
    pub fn is_delta_light(&self, scene: &Scene) -> bool {
        match self.kind {
            VertexKind::Light { light: Some(l) } => scene.lights[l as usize].is_delta_position(),
            _ => false,
        }
    }
    /// The direction towards the light and the radiance of a distant light's vertex (its x₀
    /// is a direction: the path measure fixes it, as it fixes a point light's position);
    /// None for other vertices.
    pub fn distant_light(&self, scene: &Scene) -> Option<(Vec3, Rgb)> {
        match self.kind {
            VertexKind::Light { light: Some(l) } => scene.lights[l as usize].distant(),
            _ => None,
        }
    }
    /// True for a light vertex whose x₀ the path measure fixes (a Dirac distribution): a point
    /// or spot light's position, or a distant light's direction. Its density is the light's
    /// choice probability alone, and every fresh light point on its light is x₀ again.
    pub fn is_fixed_light(&self, scene: &Scene) -> bool {
        self.is_delta_light(scene) || self.distant_light(scene).is_some()
    }
    /// True for lights "at infinity": escaped rays, infinite and distant lights (pbrt-v3's
    /// `IsInfiniteLight`).
    pub fn is_infinite_light(&self, scene: &Scene) -> bool {
        match self.kind {
            VertexKind::Light { light: None } => true,
            VertexKind::Light { light: Some(l) } => scene.lights[l as usize].is_at_infinity(),
            _ => false,
        }
    }
    /// True if a ray can reach this light vertex: area lights and the sky, not point, spot or
    /// distant lights (whose position or direction is a delta distribution).
    pub fn can_be_hit(&self, scene: &Scene) -> bool {
        match self.kind {
            VertexKind::Light { light: Some(l) } => !scene.lights[l as usize].is_delta(),
            VertexKind::Light { light: None } => true,
            VertexKind::Surface => self.is_light(scene),
            VertexKind::Camera | VertexKind::Medium => false,
        }
    }
    /// True if a connection can be made through this vertex (its scattering is not a delta).
    pub fn is_connectible(&self, scene: &Scene) -> bool {
        match self.kind {
            VertexKind::Light { light: Some(l) } => !scene.lights[l as usize].is_delta_direction(),
            VertexKind::Light { light: None } => false,
            VertexKind::Camera | VertexKind::Medium => true,
            // `as_ref`: a BSDF is large to copy.
            VertexKind::Surface => self.bsdf.as_ref().is_some_and(|b| b.has_non_specular()),
        }
    }

    /// The BSDF value for scattering from the direction of `prev`… towards `next`: this is
    /// `f(wo = towards the predecessor, wi = towards next)` with the vertex's own `wo`.
    #[inline]
    pub fn f(&self, next: &Vertex, mode: TransportMode) -> Rgb {
        let (Some(si), Some(bsdf)) = (&self.si, &self.bsdf) else {
            return self.phase_f(next);
        };
        let wi = (next.p - self.p).normalize_or_zero();
        if wi == Vec3::ZERO {
            return Rgb::BLACK;
        }
        bsdf.f(si.wo, wi, mode)
    }

    /// The phase function's value towards `next` for a medium vertex (black otherwise).
    #[cold]
    fn phase_f(&self, next: &Vertex) -> Rgb {
        let Some(phase) = &self.phase else {
            return Rgb::BLACK;
        };
        let wi = (next.p - self.p).normalize_or_zero();
        if wi == Vec3::ZERO {
            return Rgb::BLACK;
        }
        Rgb::splat(phase.p(self.wo, wi))
    }

    /// The direction of the ray that leaves this vertex and hits `next`, as it was traced: from
    /// the origin [`offset_ray_origin`](crate::geometry::offset_ray_origin) moves off a surface
    /// (`Scene::spawn_ray`), not from `p`. The two differ little on most edges, but by a large
    /// angle on an edge a few ray offsets long (a floor point beside the foot of a mirror or of
    /// a glass standing on it); the perturbations that turn an edge (caustic, multi-chain)
    /// turn this one, the direction the retraced rays follow.
    #[inline]
    pub fn ray_direction_to(&self, next: &Vertex) -> Vec3 {
        let o = crate::geometry::offset_ray_origin(self.p, self.ng, next.p - self.p);
        (next.p - o).normalize_or_zero()
    }

    /// Converts a solid-angle density at this vertex towards `next` into an area density at
    /// `next` (thesis eq. 8.10; directions to infinite lights stay in solid angle).
    #[inline]
    pub fn convert_density(&self, pdf: f32, next: &Vertex, scene: &Scene) -> f32 {
        if next.is_infinite_light(scene) {
            return pdf;
        }
        let w = next.p - self.p;
        let d2 = w.length_squared();
        if d2 == 0.0 {
            return 0.0;
        }
        let inv = 1.0 / d2;
        let mut pdf = pdf * inv;
        if next.on_surface() {
            pdf *= next.ng.dot(w * inv.sqrt()).abs();
        }
        pdf
    }

    /// The area density at `next` of sampling it from this vertex, given the predecessor
    /// `prev` (needed by BSDFs; `None` for path endpoints). Lights use [`Self::pdf_light`].
    pub fn pdf(&self, scene: &Scene, prev: Option<&Vertex>, next: &Vertex) -> f32 {
        if let VertexKind::Light { .. } = self.kind {
            return self.pdf_light(scene, next);
        }
        let wn = (next.p - self.p).normalize_or_zero();
        if wn == Vec3::ZERO {
            return 0.0;
        }
        let pdf = match self.kind {
            VertexKind::Camera => scene.camera.pdf_we(&Ray::new(self.p, wn)).1,
            VertexKind::Surface => {
                let Some(prev) = prev else { return 0.0 };
                let wp = (prev.p - self.p).normalize_or_zero();
                if wp == Vec3::ZERO {
                    return 0.0;
                }
                // Both directions are normalised and non-zero: finite, as `pdf_unit` needs.
                match &self.bsdf {
                    Some(b) => b.pdf_unit(wp, wn),
                    None => 0.0,
                }
            }
            VertexKind::Medium => {
                let (Some(prev), Some(phase)) = (prev, &self.phase) else {
                    return 0.0;
                };
                let wp = (prev.p - self.p).normalize_or_zero();
                if wp == Vec3::ZERO {
                    return 0.0;
                }
                phase.p(wp, wn)
            }
            VertexKind::Light { .. } => unreachable!(),
        };
        self.convert_density(pdf, next, scene)
    }

    /// `(self.pdf(scene, Some(a), b), self.pdf(scene, Some(b), a))`, the densities both ways
    /// through this vertex between its neighbours `a` and `b`, bit for bit, with the two
    /// directions normalised and taken to the shading frame once.
    #[inline]
    pub fn pdf_pair(&self, scene: &Scene, a: &Vertex, b: &Vertex) -> (f32, f32) {
        if self.kind != VertexKind::Surface {
            return (self.pdf(scene, Some(a), b), self.pdf(scene, Some(b), a));
        }
        let wb = (b.p - self.p).normalize_or_zero();
        let wa = (a.p - self.p).normalize_or_zero();
        if wa == Vec3::ZERO || wb == Vec3::ZERO {
            return (0.0, 0.0);
        }
        let (ab, ba) = match &self.bsdf {
            Some(bsdf) => bsdf.pdf_unit_pair(wa, wb),
            None => (0.0, 0.0),
        };
        (self.convert_density(ab, b, scene), self.convert_density(ba, a, scene))
    }

    /// The area density at `v` of a direction emitted from this light vertex (pbrt-v3's
    /// `PdfLight`).
    pub fn pdf_light(&self, scene: &Scene, v: &Vertex) -> f32 {
        let w = v.p - self.p;
        let d2 = w.length_squared();
        if d2 == 0.0 {
            return 0.0;
        }
        let inv = 1.0 / d2;
        let w = w * inv.sqrt();
        let mut pdf = if self.is_infinite_light(scene) {
            let r = scene.infinity_disk_radius;
            1.0 / (std::f32::consts::PI * r * r)
        } else {
            let Some(l) = self.light_index(scene) else { return 0.0 };
            let (_, pdf_dir) = scene.lights[l as usize].pdf_le(&scene.meshes, &Ray::new(self.p, w), self.ng);
            pdf_dir * inv
        };
        if v.on_surface() {
            pdf *= v.ng.dot(w).abs();
        }
        pdf
    }

    /// The density of choosing this light vertex as a light subpath origin (light selection ×
    /// area density; for infinite lights, the solid-angle density of the direction towards
    /// `v`) — pbrt-v3's `PdfLightOrigin`.
    pub fn pdf_light_origin(&self, scene: &Scene, v: &Vertex) -> f32 {
        let w = (v.p - self.p).normalize_or_zero();
        if w == Vec3::ZERO {
            return 0.0;
        }
        if self.is_infinite_light(scene) {
            return infinite_light_density(scene, w);
        }
        let Some(l) = self.light_index(scene) else { return 0.0 };
        let (pdf_pos, _) = scene.lights[l as usize].pdf_le(&scene.meshes, &Ray::new(self.p, w), self.ng);
        pdf_pos * scene.light_pdf(l)
    }

    /// Radiance emitted from this vertex towards `v` (area lights and escaped rays); for a
    /// point or spot light, its intensity towards `v` (the emission of the path measure in
    /// which the light's position is fixed: see [`crate::light::Light::intensity`]).
    pub fn le(&self, scene: &Scene, v: &Vertex) -> Rgb {
        if !self.is_light(scene) {
            return Rgb::BLACK;
        }
        let w = (v.p - self.p).normalize_or_zero();
        if w == Vec3::ZERO {
            return Rgb::BLACK;
        }
        if let Some((_, l)) = self.distant_light(scene) {
            // The direction is the light's by construction (`FullPath::place_distant_light`).
            return l;
        }
        if self.is_infinite_light(scene) {
            let mut l = Rgb::BLACK;
            let ray = Ray::new(v.p, -w);
            for &i in &scene.infinite_lights {
                l += scene.lights[i as usize].le(&ray);
            }
            return l;
        }
        match self.light_index(scene) {
            Some(i) if self.is_delta_light(scene) => scene.lights[i as usize].intensity(w),
            Some(i) => scene.lights[i as usize].l(self.ng, w),
            None => Rgb::BLACK,
        }
    }
}

/// How close (cosine) a path direction must be to a delta lobe's direction to be scattered by it,
/// when the vertices are far apart next to their ray offsets (see [`specular_tolerance`]).
const SPECULAR_MATCH: f32 = 0.9999;

/// The angle (radians) by which a direction between path vertices, taken from their positions,
/// may differ from the direction the ray that found them was traced along. Rays leave a surface
/// from an origin moved [`ray_offset`](crate::geometry::ray_offset) along its normal, so a
/// direction to a neighbour at distance d is off by up to (offset at this end + offset at that
/// end) / d; the eye-side error carries through the lobe's map (up to about twice for
/// refraction), hence the factor 2. Without it, the two walls of thin glass (coffee's pot: 2–3e-5
/// apart where the offsets are ~4e-5) made traced paths fail their own evaluation.
fn specular_tolerance(v: &Vertex, eye_side: &Vertex, light_side: &Vertex) -> f32 {
    use crate::geometry::ray_offset;
    let off = |a: &Vertex| if a.ng == Vec3::ZERO { 0.0 } else { ray_offset(a.p) };
    let (o, oe, ol) = (off(v), off(eye_side), off(light_side));
    let de = (eye_side.p - v.p).length();
    let dl = (light_side.p - v.p).length();
    SPECULAR_MATCH.acos() + 2.0 * (o + oe) / de + (o + ol) / dl
}

/// A delta scattering at a path vertex: the lobe whose direction joins its two neighbours, seen
/// from the eye side (radiance mode).
#[derive(Clone, Copy, Debug)]
pub struct SpecularScatter {
    /// The lobe's weight with the delta removed: f·|cos θ| towards the light-side neighbour.
    pub r: Rgb,
    /// The discrete probability of sampling that lobe.
    pub pdf: f32,
    /// |dω_eye / dω_light| of the specular map at the vertex: 1 for reflection,
    /// η_L² |cos θ_L| / (η_E² |cos θ_E|) for refraction (étendue).
    pub jacobian: f32,
    /// Which kind of lobe (reflection or transmission).
    pub flags: crate::bsdf::BxdfFlags,
}

impl Vertex {
    /// The delta lobe of this vertex's BSDF that scatters between `eye_side` and `light_side`,
    /// if the three points line up with one (`None` otherwise, or without a BSDF).
    pub fn specular_scatter(&self, eye_side: &Vertex, light_side: &Vertex) -> Option<SpecularScatter> {
        let bsdf = self.bsdf.as_ref()?;
        let w_e = (eye_side.p - self.p).normalize_or_zero();
        let w_l = (light_side.p - self.p).normalize_or_zero();
        if w_e == Vec3::ZERO || w_l == Vec3::ZERO {
            return None;
        }
        // The best-aligned delta lobe within the tolerance (a reflection and a refraction can
        // both be within it where the tolerance is wide).
        let min_cos = specular_tolerance(self, eye_side, light_side)
            .min(std::f32::consts::FRAC_PI_2)
            .cos();
        let s = bsdf
            .specular_samples(w_e, TransportMode::Radiance)
            .filter(|s| s.wi.dot(w_l) > min_cos)
            .max_by(|a, b| a.wi.dot(w_l).total_cmp(&b.wi.dot(w_l)))?;
        let (cl, ce) = (self.ns.dot(w_l).abs(), self.ns.dot(w_e).abs());
        if ce == 0.0 {
            return None;
        }
        Some(SpecularScatter {
            r: s.f * cl,
            pdf: s.pdf,
            jacobian: s.eta * s.eta * cl / ce,
            flags: s.flags,
        })
    }
}

/// The density of sampling direction `w` (pointing away from the scene towards the light) by
/// choosing one infinite light and sampling its emitted direction.
pub fn infinite_light_density(scene: &Scene, w: Vec3) -> f32 {
    let mut pdf = 0.0;
    for &i in &scene.infinite_lights {
        pdf +=
            scene.lights[i as usize].pdf_li(&scene.meshes, Vec3::ZERO, -w, Vec3::ZERO, Vec3::ZERO) * scene.light_pdf(i);
    }
    pdf
}

/// The geometric term G between two vertices (with shading-normal cosines, as the subpath
/// throughputs use them), without visibility.
#[inline]
pub fn geometry_term(v0: &Vertex, v1: &Vertex) -> f32 {
    let d = v0.p - v1.p;
    let d2 = d.length_squared();
    if d2 == 0.0 {
        return 0.0;
    }
    let mut g = 1.0 / d2;
    let d = d * g.sqrt();
    if v0.on_surface() {
        g *= v0.ns.dot(d).abs();
    }
    if v1.on_surface() {
        g *= v1.ns.dot(d).abs();
    }
    g
}

/// True if the segment between two vertices is unblocked (surfaces without material do not
/// block it; media are not looked at: see [`connection_tr`]).
#[inline]
pub fn visible(scene: &Scene, a: &Vertex, b: &Vertex, rays: &mut LocalRayCount) -> bool {
    if scene.pass_through {
        let (pa, pb) = connection_ends(scene, a, b);
        return !scene.tr(pa, pb, None, &mut || 0.5, rays).is_black();
    }
    rays.occluded += 1;
    if b.is_infinite_light(scene) {
        let d = (b.p - a.p).normalize_or_zero();
        return !scene.occluded(&Scene::spawn_ray(a.p, a.ng, d));
    }
    if a.is_infinite_light(scene) {
        let d = (a.p - b.p).normalize_or_zero();
        return !scene.occluded(&Scene::spawn_ray(b.p, b.ng, d));
    }
    scene.unoccluded(a.p, a.ng, b.p, b.ng)
}

/// Extends a subpath by a random walk from `ray` (pbrt-v3's `RandomWalk`): appends up to
/// `max_vertices` vertices to `path`, whose last vertex is the walk's origin. Surfaces without
/// a material are passed through. In radiance mode an escaping ray ends in an escaped-ray light
/// vertex.
///
/// The throughput `beta` follows the directions actually sampled, but the stored densities
/// (`pdf_fwd`, `pdf_rev`) are recomputed from the vertex positions, exactly as
/// [`full::FullPath::densities`] computes them: the MIS weights of all strategies are then
/// functions of the path alone and sum to one to round-off, instead of differing by the ray
/// origins' offsets (which matters for vertices a few millimetres apart in a corner).
#[allow(clippy::too_many_arguments)]
pub fn random_walk(
    scene: &Scene,
    ray: Ray,
    sampler: &mut Sampler,
    beta: Rgb,
    max_vertices: usize,
    mode: TransportMode,
    path: &mut Vec<Vertex>,
    rays: &mut LocalRayCount,
) {
    let mut len = path.len();
    random_walk_in(scene, ray, sampler, beta, max_vertices, mode, path, &mut len, rays);
}

/// [`random_walk`] on the subpath `buf[..*len]`, writing each new vertex into the slot an
/// earlier subpath left in `buf` when there is one (a vertex with its BSDF is large to build
/// and move: the BSDF's storage is reused) and pushing it otherwise. `buf[*len..]` is left
/// over from earlier subpaths.
#[allow(clippy::too_many_arguments)]
fn random_walk_in(
    scene: &Scene,
    mut ray: Ray,
    sampler: &mut Sampler,
    mut beta: Rgb,
    max_vertices: usize,
    mode: TransportMode,
    buf: &mut Vec<Vertex>,
    len: &mut usize,
    rays: &mut LocalRayCount,
) {
    if scene.has_media() {
        return random_walk_in_media(scene, ray, sampler, beta, max_vertices, mode, buf, len, rays);
    }
    let mut added = 0usize;
    while added < max_vertices {
        let i = *len;
        let escaped = match trace_surface(scene, ray, mode, rays) {
            Traced::Surface(si, m) => {
                if i < buf.len() {
                    buf[i].reset_surface(si, beta, 0.0);
                } else {
                    buf.push(Vertex::surface_without_bsdf(si, beta, 0.0));
                }
                scene.materials[m as usize].bsdf_into(&si, mode, &mut buf[i].bsdf);
                false
            }
            Traced::Escaped(ray) => {
                let (p, n) = (ray.o + ray.d, -ray.d);
                if i < buf.len() {
                    buf[i].reset(VertexKind::Light { light: None }, p, n, beta, 0.0);
                } else {
                    buf.push(Vertex::light(None, p, n, beta, 0.0));
                }
                true
            }
            Traced::Lost => break,
        };
        *len = i + 1;
        let path = &mut buf[..i + 1];
        set_last_densities(scene, path);
        added += 1;
        if escaped || added >= max_vertices {
            break;
        }
        let Some(next) = continue_from_surface(&mut path[i], sampler, mode, &mut beta) else {
            break;
        };
        ray = next;
    }
}

/// Continues a random walk from surface vertex `v` by sampling its BSDF: multiplies `beta` by
/// f·|cos θ| / pdf, marks `v` delta if the sampled lobe is, and returns the ray leaving it;
/// `None` ends the walk (no BSDF, no sample, or a throughput that is black or not finite).
#[inline]
fn continue_from_surface(v: &mut Vertex, sampler: &mut Sampler, mode: TransportMode, beta: &mut Rgb) -> Option<Ray> {
    let (Some(si), Some(bsdf)) = (&v.si, &v.bsdf) else {
        return None;
    };
    let bs = bsdf.sample_f(si.wo, sampler.get_2d(), mode)?;
    if bs.f.is_black() || !(bs.pdf > 0.0) {
        return None;
    }
    *beta *= bs.f * (bs.wi.dot(si.shading.n).abs() / bs.pdf);
    if !beta.is_finite() || beta.is_black() {
        return None;
    }
    let ray = Scene::spawn_ray(si.p, si.n, bs.wi);
    if bs.is_specular() {
        v.delta = true;
    }
    Some(ray)
}

/// What [`random_walk_in_media`] found along a ray.
enum Found {
    /// A surface with a material, or a scattering point in a medium: a vertex that scatters.
    Scatterer,
    /// The ray escaped the scene (radiance mode): an escaped-ray light vertex.
    Escaped,
}

/// [`random_walk_in`] in a scene with participating media (PBRT 3rd ed. §16.3.2): along each
/// ray the medium it travels in (starting from the subpath's origin vertex's) samples a
/// scattering point by free-flight or delta tracking, which becomes a medium vertex whose
/// phase function continues the walk; the throughput takes the medium's weight
/// ([`crate::medium::MediumSample::beta`]: σs·Tr / density at a scattering point, Tr / its
/// probability past the segment). Surfaces without material are passed through and may change
/// the medium. Medium vertices count as vertices of the walk (pbrt-v3's bounces). The stored
/// densities are those of [`random_walk_in`] (positions only: the distance sampling's density
/// cancels in the ratios of the MIS weights as in pbrt-v3, whose weights leave it out).
#[allow(clippy::too_many_arguments)]
fn random_walk_in_media(
    scene: &Scene,
    mut ray: Ray,
    sampler: &mut Sampler,
    mut beta: Rgb,
    max_vertices: usize,
    mode: TransportMode,
    buf: &mut Vec<Vertex>,
    len: &mut usize,
    rays: &mut LocalRayCount,
) {
    let Some(origin) = len.checked_sub(1).map(|i| &buf[i]) else {
        return;
    };
    let mut medium = origin.medium_towards(scene, ray.d);
    let mut added = 0usize;
    while added < max_vertices {
        let i = *len;
        let found = loop {
            rays.intersect += 1;
            let hit = scene.intersect(&ray);
            if let Some(m) = medium {
                let Some(ms) = scene.sample_medium(m, &ray, hit.as_ref(), &mut beta, &mut || sampler.get_1d()) else {
                    return;
                };
                if ms.scattered {
                    let v = Vertex::in_medium(ray.at(ms.t), m, scene.media[m as usize].phase, -ray.d, beta);
                    if i < buf.len() {
                        buf[i] = v;
                    } else {
                        buf.push(v);
                    }
                    break Found::Scatterer;
                }
            }
            match hit {
                None if mode == TransportMode::Radiance => {
                    let (p, n) = (ray.o + ray.d, -ray.d);
                    if i < buf.len() {
                        buf[i].reset(VertexKind::Light { light: None }, p, n, beta, 0.0);
                    } else {
                        buf.push(Vertex::light(None, p, n, beta, 0.0));
                    }
                    break Found::Escaped;
                }
                None => return,
                Some(si) => match scene.primitive(&si).material {
                    Some(m) if scene.materials[m as usize].has_surface() => {
                        if i < buf.len() {
                            buf[i].reset_surface(si, beta, 0.0);
                        } else {
                            buf.push(Vertex::surface_without_bsdf(si, beta, 0.0));
                        }
                        buf[i].medium = medium;
                        scene.materials[m as usize].bsdf_into(&si, mode, &mut buf[i].bsdf);
                        break Found::Scatterer;
                    }
                    _ => {
                        medium = scene.medium_after(&si, ray.d, medium);
                        ray = Scene::spawn_ray(si.p, si.n, ray.d);
                    }
                },
            }
        };
        *len = i + 1;
        let path = &mut buf[..i + 1];
        set_last_densities(scene, path);
        added += 1;
        if matches!(found, Found::Escaped) || added >= max_vertices {
            break;
        }
        let v = &mut path[i];
        if let Some(phase) = &v.phase {
            // The phase function is sampled exactly: p / pdf = 1, the throughput is unchanged.
            let ps = phase.sample_p(v.wo, sampler.get_2d());
            ray = Ray::new(v.p, ps.wi);
            continue;
        }
        let Some(next) = continue_from_surface(v, sampler, mode, &mut beta) else {
            break;
        };
        if let Some(si) = &v.si {
            medium = scene.medium_after(si, next.d, medium);
        }
        ray = next;
    }
}

/// The transmittance between two vertices of a connection (black if a surface with a material
/// is in the way), leaving `a` in the medium on the side of `b`: [`Scene::tr`]. A light vertex
/// at infinity stands for the direction towards it, followed to where media end
/// ([`Scene::far_point`]).
pub fn connection_tr(scene: &Scene, a: &Vertex, b: &Vertex, sampler: &mut Sampler, rays: &mut LocalRayCount) -> Rgb {
    let (pa, pb) = connection_ends(scene, a, b);
    let (from, to) = if a.is_infinite_light(scene) { (b, a) } else { (a, b) };
    let medium = from.medium_towards(scene, (to.p - from.p).normalize_or_zero());
    scene.tr(pa, pb, medium, &mut || sampler.get_1d(), rays)
}

/// The two ends (point, geometric normal) of the segment between `a` and `b` as [`Scene::tr`]
/// takes them, from the finite end first: a light vertex at infinity stands for the direction
/// towards it, followed to where media end ([`Scene::far_point`]).
fn connection_ends(scene: &Scene, a: &Vertex, b: &Vertex) -> ((Vec3, Vec3), (Vec3, Vec3)) {
    let far = |from: &Vertex, to: &Vertex| scene.far_point(from.p, (to.p - from.p).normalize_or_zero());
    if b.is_infinite_light(scene) {
        ((a.p, a.ng), (far(a, b), Vec3::ZERO))
    } else if a.is_infinite_light(scene) {
        ((b.p, b.ng), (far(b, a), Vec3::ZERO))
    } else {
        ((a.p, a.ng), (b.p, b.ng))
    }
}

/// The vertex a ray finds: the first surface with a material (surfaces without one are passed
/// through), or, in radiance mode, an escaped-ray light vertex one unit along the ray when it
/// leaves the scene (`None` in importance mode). Its densities are left zero and its throughput
/// is `beta`.
pub fn trace_vertex(
    scene: &Scene,
    ray: Ray,
    beta: Rgb,
    mode: TransportMode,
    rays: &mut LocalRayCount,
) -> Option<Vertex> {
    match trace_surface(scene, ray, mode, rays) {
        Traced::Surface(si, m) => {
            let bsdf = scene.materials[m as usize].bsdf(&si, mode)?;
            Some(Vertex::surface(si, bsdf, beta, 0.0))
        }
        Traced::Escaped(ray) => Some(Vertex::light(None, ray.o + ray.d, -ray.d, beta, 0.0)),
        Traced::Lost => None,
    }
}

/// What [`trace_surface`] finds.
enum Traced {
    /// A surface with a material (its index).
    Surface(SurfaceInteraction, u32),
    /// The ray (the last one, after pass-throughs) escaped, in radiance mode.
    Escaped(Ray),
    /// The ray escaped in importance mode.
    Lost,
}

/// The first surface with a material along `ray` (surfaces without one are passed through),
/// for [`trace_vertex`].
#[inline]
fn trace_surface(scene: &Scene, mut ray: Ray, mode: TransportMode, rays: &mut LocalRayCount) -> Traced {
    loop {
        rays.intersect += 1;
        match scene.intersect(&ray) {
            None if mode == TransportMode::Radiance => return Traced::Escaped(ray),
            None => return Traced::Lost,
            Some(si) => match scene.primitive(&si).material {
                Some(m) if scene.materials[m as usize].has_surface() => return Traced::Surface(si, m),
                _ => ray = Scene::spawn_ray(si.p, si.n, ray.d),
            },
        }
    }
}

/// Sets the forward density of a subpath's last vertex and its predecessor's reverse density
/// from the vertex positions (zero across delta vertices).
fn set_last_densities(scene: &Scene, path: &mut [Vertex]) {
    let n = path.len() - 1;
    let (head, tail) = path.split_at_mut(n);
    let v = &mut tail[0];
    let prev = &head[n - 1];
    if n < 2 {
        v.pdf_fwd = if prev.delta { 0.0 } else { prev.pdf(scene, None, v) };
        return;
    }
    let (fwd, rev) = if prev.delta {
        (0.0, 0.0)
    } else {
        prev.pdf_pair(scene, &head[n - 2], v)
    };
    v.pdf_fwd = fwd;
    head[n - 2].pdf_rev = rev;
}

/// Generates a camera subpath of at most `max_vertices` vertices (camera included) for the
/// camera ray through `p_film`.
pub fn camera_subpath(
    scene: &Scene,
    ray: Ray,
    sampler: &mut Sampler,
    max_vertices: usize,
    path: &mut Vec<Vertex>,
    rays: &mut LocalRayCount,
) {
    let n = camera_subpath_in(scene, ray, sampler, max_vertices, path, rays);
    path.truncate(n);
}

/// [`camera_subpath`] into `buf[..n]`, returning `n`: the vertices past `n` are left over from
/// earlier subpaths, and their slots are reused (see [`random_walk_in`]).
pub(crate) fn camera_subpath_in(
    scene: &Scene,
    ray: Ray,
    sampler: &mut Sampler,
    max_vertices: usize,
    buf: &mut Vec<Vertex>,
    rays: &mut LocalRayCount,
) -> usize {
    if max_vertices == 0 {
        return 0;
    }
    match buf.first_mut() {
        Some(v) => v.reset(VertexKind::Camera, ray.o, Vec3::ZERO, Rgb::WHITE, 0.0),
        None => buf.push(Vertex::camera(ray.o, Rgb::WHITE)),
    }
    buf[0].medium = scene.camera_medium;
    let mut len = 1;
    random_walk_in(
        scene,
        ray,
        sampler,
        Rgb::WHITE,
        max_vertices - 1,
        TransportMode::Radiance,
        buf,
        &mut len,
        rays,
    );
    len
}

/// Generates a light subpath of at most `max_vertices` vertices (light vertex included): a
/// light chosen by power, an emitted ray, then a random walk in importance mode.
pub fn light_subpath(
    scene: &Scene,
    sampler: &mut Sampler,
    max_vertices: usize,
    path: &mut Vec<Vertex>,
    rays: &mut LocalRayCount,
) {
    let n = light_subpath_in(scene, sampler, max_vertices, path, rays);
    path.truncate(n);
}

/// [`light_subpath`] into `buf[..n]`, returning `n`, as [`camera_subpath_in`].
pub(crate) fn light_subpath_in(
    scene: &Scene,
    sampler: &mut Sampler,
    max_vertices: usize,
    buf: &mut Vec<Vertex>,
    rays: &mut LocalRayCount,
) -> usize {
    if max_vertices == 0 {
        return 0;
    }
    let u = sampler.get_1d();
    let u1 = sampler.get_2d();
    let u2 = sampler.get_2d();
    let Some((o, ray, beta)) = sample_light_emission(scene, u, u1, u2) else {
        return 0;
    };
    let kind = VertexKind::Light { light: Some(o.light) };
    match buf.first_mut() {
        Some(v) => v.reset(kind, o.p, o.n, o.le, o.pdf),
        None => buf.push(Vertex::new(kind, o.p, o.n, o.le, o.pdf)),
    }
    buf[0].medium = scene.light_medium(o.light);
    let le_dir = ray.d;
    let mut len = 1;
    random_walk_in(
        scene,
        ray,
        sampler,
        beta,
        max_vertices - 1,
        TransportMode::Importance,
        buf,
        &mut len,
        rays,
    );
    // Lights at infinity: the origin's density is one of directions (pbrt-v3's special case;
    // the first surface's forward density, the positional one, is what `pdf_light` gives).
    if buf[0].is_infinite_light(scene) {
        buf[0].pdf_fwd = infinite_light_density(scene, le_dir);
    }
    len
}

/// The light vertex [`sample_light_origin`] returns, as its fields.
struct LightOrigin {
    light: u32,
    p: Vec3,
    n: Vec3,
    le: Rgb,
    pdf: f32,
}

/// The start of a light subpath: a light chosen by power (`u`), a point and direction emitted
/// from it (`u1`, `u2`). Returns the light vertex (its `pdf_fwd` the light-selection × area
/// density), the emitted ray (origin offset off the surface) and the throughput after the
/// emission, Le·cos / (p_light · p_pos · p_dir). `None` if the light emits nothing there.
pub fn sample_light_origin(scene: &Scene, u: f32, u1: Vec2, u2: Vec2) -> Option<(Vertex, Ray, Rgb)> {
    let (o, ray, beta) = sample_light_emission(scene, u, u1, u2)?;
    let mut v = Vertex::light(Some(o.light), o.p, o.n, o.le, o.pdf);
    v.medium = scene.light_medium(o.light);
    Some((v, ray, beta))
}

/// [`sample_light_origin`] with the vertex as its fields (a vertex is large to move).
fn sample_light_emission(scene: &Scene, u: f32, u1: Vec2, u2: Vec2) -> Option<(LightOrigin, Ray, Rgb)> {
    if scene.lights.is_empty() {
        return None;
    }
    let (li, light_pdf, _) = scene.light_distribution.sample_discrete(u);
    let le = scene.lights[li].sample_le(&scene.meshes, u1, u2)?;
    if le.pdf_pos == 0.0 || le.pdf_dir == 0.0 || le.le.is_black() || light_pdf == 0.0 {
        return None;
    }
    let origin = LightOrigin {
        light: li as u32,
        p: le.ray.o,
        n: le.n,
        le: le.le,
        pdf: le.pdf_pos * light_pdf,
    };
    let cos = if le.n == Vec3::ZERO {
        1.0
    } else {
        le.n.dot(le.ray.d).abs()
    };
    let beta = le.le * (cos / (light_pdf * le.pdf_pos * le.pdf_dir));
    let mut ray = Ray::new(crate::geometry::offset_ray_origin(le.ray.o, le.n, le.ray.d), le.ray.d);
    let light = &scene.lights[li];
    if scene.has_media() && light.is_at_infinity() {
        // Light from infinity enters the media where they end (`Scene::media_sphere`), as
        // the densities of its first vertex assume: start the ray there (no surface lies
        // between it and the disk).
        ray.o = ray.at(scene.media_span(&ray).0);
    }
    Some((origin, ray, beta))
}

/// The (s, t) strategies BDPT evaluates for a light subpath of `light` vertices and a camera
/// subpath of `camera` vertices, in BDPT's order (t outer, s inner): every s + t − 2 (the
/// depth, pbrt-v3's count of scattering vertices) in `depths`, except s = t = 1.
pub fn strategies(
    light: usize,
    camera: usize,
    depths: std::ops::RangeInclusive<usize>,
) -> impl Iterator<Item = (usize, usize)> {
    (1..=camera).flat_map(move |t| {
        let depths = depths.clone();
        (0..=light)
            .filter(move |&s| s + t >= 2 && depths.contains(&(s + t - 2)) && !(s == 1 && t == 1))
            .map(move |s| (s, t))
    })
}

/// Which MIS heuristic combines the strategies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum MisHeuristic {
    /// Balance heuristic (thesis eq. 9.10; pbrt-v3's choice).
    Balance,
    /// Power heuristic with β = 2 (thesis eq. 9.13).
    #[default]
    Power,
}

/// The MIS weight of strategy (s, t) for the path formed by `light[..s]` and `camera[..t]`,
/// where the connection vertices have been replaced by `sampled` for s = 1 or t = 1 (pbrt-v3's
/// `MISWeight`, thesis §10.2: ratios p_i/p_s of the other strategies' densities, computed from
/// the stored per-vertex densities after updating those the connection changes).
///
/// The subpaths are left as they were (the slices are `&mut` for the callers' convenience
/// only): the densities and delta flags the connection changes are computed into locals.
pub fn mis_weight(
    scene: &Scene,
    light: &mut [Vertex],
    camera: &mut [Vertex],
    sampled: Option<Vertex>,
    s: usize,
    t: usize,
    heuristic: MisHeuristic,
) -> f32 {
    mis_weight_ref(scene, light, camera, sampled.as_ref(), s, t, heuristic)
}

/// [`mis_weight`] without copying or modifying any vertex: the (at most four) densities and
/// delta flags the connection changes are computed into locals and substituted when the ratios
/// are accumulated, in the same order of operations as pbrt-v3's scoped assignments.
fn mis_weight_ref(
    scene: &Scene,
    light: &[Vertex],
    camera: &[Vertex],
    sampled: Option<&Vertex>,
    s: usize,
    t: usize,
    heuristic: MisHeuristic,
) -> f32 {
    if s + t == 2 {
        return 1.0;
    }
    let remap = |f: f32| if f != 0.0 { f } else { 1.0 };
    let h = |r: f32| match heuristic {
        MisHeuristic::Balance => r,
        MisHeuristic::Power => r * r,
    };
    // The end vertices, with `sampled` standing in for light[0] (s = 1) or camera[0] (t = 1).
    let light_at = |i: usize| -> &Vertex {
        match sampled {
            Some(v) if s == 1 && i == 0 => v,
            _ => &light[i],
        }
    };
    let camera_at = |i: usize| -> &Vertex {
        match sampled {
            Some(v) if t == 1 && i == 0 && s != 1 => v,
            _ => &camera[i],
        }
    };
    // pt = camera[t-1], qs = light[s-1]: their reverse densities and those of their
    // predecessors as this strategy's connection makes them (`None`: not changed). The
    // densities both ways through qs and through pt come in pairs sharing their directions.
    let pt = camera_at(t - 1);
    let (pt_rev, pt_minus_rev, qs_rev, qs_minus_rev) = if s > 0 {
        let qs = light_at(s - 1);
        let (pt_rev, qs_minus_rev) = if s > 1 {
            let (to_pt, to_qs_minus) = qs.pdf_pair(scene, light_at(s - 2), pt);
            (to_pt, Some(to_qs_minus))
        } else {
            (qs.pdf(scene, None, pt), None)
        };
        let (pt_minus_rev, qs_rev) = if t > 1 {
            let (to_pt_minus, to_qs) = pt.pdf_pair(scene, qs, camera_at(t - 2));
            (Some(to_pt_minus), to_qs)
        } else {
            (None, pt.pdf(scene, None, qs))
        };
        (pt_rev, pt_minus_rev, Some(qs_rev), qs_minus_rev)
    } else {
        let pt_minus_rev = (t > 1).then(|| pt.pdf_light(scene, camera_at(t - 2)));
        (pt.pdf_light_origin(scene, camera_at(t - 2)), pt_minus_rev, None, None)
    };
    let cam_rev = |i: usize| match (i + 1 == t, i + 2 == t) {
        (true, _) => pt_rev,
        (_, true) => pt_minus_rev.unwrap_or(camera_at(i).pdf_rev),
        _ => camera_at(i).pdf_rev,
    };
    let light_rev = |i: usize| match (i + 1 == s, i + 2 == s) {
        (true, _) => qs_rev.unwrap_or(light_at(i).pdf_rev),
        (_, true) => qs_minus_rev.unwrap_or(light_at(i).pdf_rev),
        _ => light_at(i).pdf_rev,
    };
    // The connection's end vertices are not delta for this strategy.
    let cam_delta = |i: usize| i + 1 != t && camera_at(i).delta;
    let light_delta = |i: usize| i + 1 != s && light_at(i).delta;
    let mut sum = 0.0f32;
    let mut ri = 1.0f32;
    for i in (1..t).rev() {
        ri *= remap(cam_rev(i)) / remap(camera_at(i).pdf_fwd);
        if !cam_delta(i) && !cam_delta(i - 1) {
            sum += h(ri);
        }
    }
    ri = 1.0;
    for i in (0..s).rev() {
        ri *= remap(light_rev(i)) / remap(light_at(i).pdf_fwd);
        // (i = 0: the strategy s = 0, impossible unless a ray can hit the light: not a point,
        // spot or distant light. Counting it for a distant light, as when only a delta
        // position was tested, took the weight of the others: a plane under a distant light
        // came out 7.4% dark, and under a sun and a sky the sun's light was gone.)
        let delta_prev = if i > 0 {
            light_delta(i - 1)
        } else {
            !light_at(0).can_be_hit(scene)
        };
        if !light_delta(i) && !delta_prev {
            sum += h(ri);
        }
    }
    let w = 1.0 / (1.0 + sum);
    if w.is_finite() {
        w
    } else {
        0.0
    }
}

/// The result of connecting two subpaths.
#[derive(Clone, Copy, Debug)]
pub struct Connection {
    /// Unweighted contribution f(x̄)/p_{s,t}(x̄).
    pub l: Rgb,
    /// MIS weight.
    pub weight: f32,
    /// For t = 1, the raster position to splat at.
    pub p_raster: Option<Vec2>,
    /// The vertex sampled by the connection itself (the light point for s = 1, the lens point
    /// for t = 1), which replaces the subpath's end vertex in the full path.
    pub sampled: Option<Vertex>,
}

/// Connects the first `s` light and first `t` camera vertices (pbrt-v3's `ConnectBDPT`,
/// thesis §10.2): s = 0 uses the camera subpath's emitter hit, s = 1 samples a fresh light
/// point, t = 1 samples the lens and splats, otherwise the two end vertices are joined with a
/// visibility test. Returns `None` when the strategy contributes nothing.
#[allow(clippy::too_many_arguments)]
pub fn connect(
    scene: &Scene,
    light: &mut [Vertex],
    camera: &mut [Vertex],
    s: usize,
    t: usize,
    sampler: &mut Sampler,
    heuristic: MisHeuristic,
    rays: &mut LocalRayCount,
) -> Option<Connection> {
    let mut sampled = None;
    let c = connect_value(scene, light, camera, s, t, sampler, heuristic, rays, &mut sampled)?;
    Some(Connection {
        l: c.l,
        weight: c.weight,
        p_raster: c.p_raster,
        sampled,
    })
}

/// A [`Connection`] without its sampled vertex.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ConnectionValue {
    /// Unweighted contribution f(x̄)/p_{s,t}(x̄).
    pub l: Rgb,
    /// MIS weight.
    pub weight: f32,
    /// For t = 1, the raster position to splat at.
    pub p_raster: Option<Vec2>,
}

/// [`connect`], leaving the vertex the connection samples (s = 1: the light point, t = 1:
/// the lens point) in `sampled` instead of returning it: BDPT does not need it, and a vertex
/// is large to move around for every strategy. The vertex is written into the one `sampled`
/// holds, if any (BDPT passes the same slot for every strategy). Strategies that sample no
/// vertex leave `sampled` as it was, and a failed connection may leave its abandoned vertex
/// there: it means something only for s = 1 or t = 1 when a connection is returned.
#[allow(clippy::too_many_arguments)]
pub(crate) fn connect_value(
    scene: &Scene,
    light: &mut [Vertex],
    camera: &mut [Vertex],
    s: usize,
    t: usize,
    sampler: &mut Sampler,
    heuristic: MisHeuristic,
    rays: &mut LocalRayCount,
    sampled: &mut Option<Vertex>,
) -> Option<ConnectionValue> {
    let mut used = false;
    if t > 1 && s != 0 && matches!(camera[t - 1].kind, VertexKind::Light { .. }) {
        return None;
    }
    let mut p_raster = None;
    let l = if s == 0 {
        let pt = &camera[t - 1];
        if !pt.is_light(scene) {
            return None;
        }
        pt.le(scene, &camera[t - 2]) * pt.beta
    } else if t == 1 {
        let qs = &light[s - 1];
        if !qs.is_connectible(scene) {
            return None;
        }
        let cs = scene.camera.sample_wi(qs.p, sampler.get_2d())?;
        if !(cs.pdf > 0.0) || cs.we.is_black() {
            return None;
        }
        // Built in place (a vertex is large to move); `sampled` means something only when a
        // connection is returned.
        let cam = Vertex::emplace(sampled, VertexKind::Camera, cs.p_lens, Vec3::ZERO, cs.we / cs.pdf, 0.0);
        cam.medium = scene.camera_medium;
        used = true;
        let mut l = qs.beta * qs.f(cam, TransportMode::Importance) * cam.beta;
        if qs.on_surface() {
            l *= cs.wi.dot(qs.ns).abs();
        }
        if l.is_black() {
            return None;
        }
        if scene.needs_volumetric_path() {
            l *= connection_tr(scene, qs, cam, sampler, rays);
        } else if !visible(scene, qs, cam, rays) {
            return None;
        }
        p_raster = Some(cs.p_raster);
        l
    } else if s == 1 {
        let pt = &camera[t - 1];
        if !pt.is_connectible(scene) || scene.lights.is_empty() {
            return None;
        }
        let (li, light_pdf, _) = scene.light_distribution.sample_discrete(sampler.get_1d());
        let ls = scene.lights[li].sample_li(&scene.meshes, pt.p, sampler.get_2d())?;
        if !(ls.pdf > 0.0) || ls.li.is_black() || light_pdf == 0.0 {
            return None;
        }
        let kind = VertexKind::Light { light: Some(li as u32) };
        let v = Vertex::emplace(sampled, kind, ls.p, ls.n, ls.li / (ls.pdf * light_pdf), 0.0);
        v.medium = scene.light_medium(li as u32);
        used = true;
        if scene.lights[li].is_at_infinity() {
            // Store the direction's far point so that `p − pt.p` points at the light.
            v.p = pt.p + ls.wi;
            v.ng = -ls.wi;
        }
        v.pdf_fwd = v.pdf_light_origin(scene, pt);
        let mut l = pt.beta * pt.f(v, TransportMode::Radiance) * v.beta;
        if pt.on_surface() {
            l *= ls.wi.dot(pt.ns).abs();
        }
        if l.is_black() {
            return None;
        }
        if scene.needs_volumetric_path() {
            l *= connection_tr(scene, pt, v, sampler, rays);
            if l.is_black() {
                return None;
            }
            return finish_connection(scene, light, camera, sampled, used, s, t, heuristic, l, p_raster);
        }
        rays.occluded += 1;
        let vis = if v.is_infinite_light(scene) {
            !scene.occluded(&Scene::spawn_ray(pt.p, pt.ng, ls.wi))
        } else {
            scene.unoccluded(pt.p, pt.ng, ls.p, ls.n)
        };
        if !vis {
            return None;
        }
        l
    } else {
        let (qs, pt) = (&light[s - 1], &camera[t - 1]);
        if !qs.is_connectible(scene) || !pt.is_connectible(scene) {
            return None;
        }
        let mut l = qs.beta * qs.f(pt, TransportMode::Importance) * pt.f(qs, TransportMode::Radiance) * pt.beta;
        if l.is_black() {
            return None;
        }
        l *= geometry_term(qs, pt);
        if l.is_black() {
            return None;
        }
        if scene.needs_volumetric_path() {
            l *= connection_tr(scene, qs, pt, sampler, rays);
        } else if !visible(scene, qs, pt, rays) {
            return None;
        }
        l
    };
    finish_connection(scene, light, camera, sampled, used, s, t, heuristic, l, p_raster)
}

/// The end of [`connect_value`]: the contribution `l`, if it is one, with its MIS weight.
#[allow(clippy::too_many_arguments)]
#[inline]
fn finish_connection(
    scene: &Scene,
    light: &[Vertex],
    camera: &[Vertex],
    sampled: &Option<Vertex>,
    used: bool,
    s: usize,
    t: usize,
    heuristic: MisHeuristic,
    l: Rgb,
    p_raster: Option<Vec2>,
) -> Option<ConnectionValue> {
    if l.is_black() || !l.is_finite() {
        return None;
    }
    let weight = mis_weight_ref(scene, light, camera, sampled.as_ref().filter(|_| used), s, t, heuristic);
    Some(ConnectionValue { l, weight, p_raster })
}
