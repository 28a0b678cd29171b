//! The scene as the integrators see it: primitives (shape + material + optional area light),
//! lights with a power-proportional selection distribution, the camera, the ray-casting
//! back-end, and the render settings the scene file asked for.

mod load;
pub mod media;
pub mod names;

pub use load::{
    load_scene, load_scene_str, AccelKind, LoadOptions, MAX_FILM_PIXELS, MAX_PIXEL_SAMPLES, MAX_RESOLUTION,
};

use crate::accel::RayCaster;
use crate::camera::Camera;
use crate::film::filter::Filter;
use crate::geometry::{offset_ray_origin, spawn_ray_to, Bounds3, Ray, Vec3};
use crate::interaction::SurfaceInteraction;
use crate::light::Light;
use crate::material::Material;
use crate::medium::{Medium, MediumInterface};
use crate::sampling::Distribution1D;
use crate::shape::{Shape, TriangleMesh};
use crate::spectrum::Rgb;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// A shape with what is on it.
#[derive(Clone, Debug)]
pub struct Primitive {
    /// Its geometry.
    pub shape: Shape,
    /// Index into [`Scene::materials`]; `None` for pbrt-v3's "none" material (a surface that
    /// only delimits media: rays pass through it).
    pub material: Option<u32>,
    /// Index into [`Scene::lights`] if the shape emits.
    pub area_light: Option<u32>,
}

/// Settings the scene file gives (each overridable from the command line).
#[derive(Clone, Debug)]
pub struct SceneSettings {
    /// The `Integrator` name (`path`, `bdpt`, `mlt`, ...).
    pub integrator: String,
    /// The integrator's `maxdepth` (pbrt-v3 default 5).
    pub max_depth: u32,
    /// The sampler the file asks for (pbrt-v3's default: halton, 16 spp).
    pub sampler_config: crate::sampler::SamplerConfig,
    /// Samples per pixel of that sampler (`xsamples × ysamples` for stratified).
    pub pixel_samples: u32,
    /// Film resolution.
    pub resolution: (u32, u32),
    /// Film crop window `[x0, x1, y0, y1]` in NDC.
    pub crop_window: [f32; 4],
    /// Film `scale`.
    pub film_scale: f32,
    /// Film `filename`.
    pub filename: Option<String>,
    /// The reconstruction filter.
    pub filter: Filter,
    /// The `Integrator` directive (for integrator-specific parameters).
    pub integrator_directive: Option<pbrt::Directive>,
}

/// Counters of traced rays, shared by all threads.
#[derive(Debug, Default)]
pub struct RayCounter {
    /// Closest-hit queries.
    pub intersect: AtomicU64,
    /// Occlusion queries.
    pub occluded: AtomicU64,
}

/// A loaded scene.
pub struct Scene {
    /// Triangle meshes (world space).
    pub meshes: Arc<Vec<TriangleMesh>>,
    /// Primitives, indexed by the ray caster's primitive ids.
    pub prims: Vec<Primitive>,
    /// Materials.
    pub materials: Vec<Material>,
    /// Lights.
    pub lights: Vec<Light>,
    /// Indices of infinite lights (seen by escaping rays).
    pub infinite_lights: Vec<u32>,
    /// Light selection proportional to power (pbrt-v3's "power" strategy).
    pub light_distribution: Distribution1D,
    /// The camera.
    pub camera: Camera,
    /// The ray-casting back-end.
    pub accel: Box<dyn RayCaster>,
    /// World bounds.
    pub bounds: Bounds3,
    /// Radius of the world's bounding sphere (at least 1e-3).
    pub world_radius: f32,
    /// Radius of the disk through which lights at infinity emit: the world's radius, or
    /// [`Self::media_sphere`]'s when a light at infinity is in a medium.
    pub infinity_disk_radius: f32,
    /// [`Self::media_sphere`] (centre, radius), computed at load ([`media_sphere_of`]).
    pub media_end: (Vec3, f32),
    /// What the file asked for.
    pub settings: SceneSettings,
    /// Participating media (indexed by [`MediumInterface`]s), in `MakeNamedMedium` order.
    pub media: Vec<Medium>,
    /// The media on the two sides of each primitive, indexed as [`Scene::prims`], `None` where
    /// they are the same (pbrt-v3: such a surface leaves a ray's medium as it is). Empty when no
    /// primitive separates media, so that scenes without media carry nothing more per
    /// primitive.
    pub medium_interfaces: Vec<Option<MediumInterface>>,
    /// True if some primitive has no material (pbrt-v3's `""`/`"none"`): rays, shadow rays and
    /// connections pass through it, so visibility is [`Scene::tr`]'s, not a plain occlusion
    /// query's.
    pub pass_through: bool,
    /// The medium the camera is in (`None`: vacuum).
    pub camera_medium: Option<u32>,
    /// The medium each light is in, indexed as [`Scene::lights`] (`None`: vacuum).
    pub light_media: Vec<Option<u32>>,
    /// Per light, about how many of the camera's pixels its emitter covers (a mesh light's
    /// triangles the whole mesh's: [`crate::light::Light::pixels_covered_by_emitters`]; 0 for
    /// lights without a surface).
    pub light_pixels: Vec<f32>,
    /// Where each medium's `MakeNamedMedium` is (`file:line:column`), indexed as [`Scene::media`].
    pub media_locs: Vec<String>,
    /// Warnings from loading (unknown parameters, ignored directives, fallbacks).
    pub warnings: Vec<String>,
    /// Name used in stats (the scene file, or "built-in").
    pub name: String,
}

impl Scene {
    /// The nearest surface hit along `ray`, with its local geometry.
    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<SurfaceInteraction> {
        let hit = self.accel.intersect(ray)?;
        let prim = &self.prims[hit.prim as usize];
        Some(prim.shape.interaction(&self.meshes, ray, &hit))
    }
    /// True if something blocks `ray` within `(0, t_max)`.
    #[inline]
    pub fn occluded(&self, ray: &Ray) -> bool {
        self.accel.occluded(ray)
    }
    /// True if nothing blocks the segment between surface points `p0` (normal `n0`) and `p1`
    /// (normal `n1`; zero for points without a surface).
    #[inline]
    pub fn unoccluded(&self, p0: Vec3, n0: Vec3, p1: Vec3, n1: Vec3) -> bool {
        !self.occluded(&spawn_ray_to(p0, n0, p1, n1))
    }
    /// The ray leaving surface point `p` (geometric normal `n`) in direction `d`.
    #[inline]
    pub fn spawn_ray(p: Vec3, n: Vec3, d: Vec3) -> Ray {
        Ray::new(offset_ray_origin(p, n, d), d)
    }
    /// The primitive behind a surface interaction.
    #[inline]
    pub fn primitive(&self, si: &SurfaceInteraction) -> &Primitive {
        &self.prims[si.prim as usize]
    }
    /// The light index of the area light at `si`, if it emits.
    #[inline]
    pub fn area_light(&self, si: &SurfaceInteraction) -> Option<u32> {
        self.prims[si.prim as usize].area_light
    }
    /// Probability of choosing light `i` for next-event estimation.
    #[inline]
    pub fn light_pdf(&self, i: u32) -> f32 {
        self.light_distribution.discrete_pdf(i as usize)
    }
    /// True if the scene has participating media.
    #[inline]
    pub fn has_media(&self) -> bool {
        !self.media.is_empty()
    }
    /// The sphere at which media end (centre, radius): centred on the world's bounds, of twice
    /// the larger of the world's radius and the camera's distance from the centre. The medium
    /// outside every boundary (the camera's, say, with no boundary around it) fills this sphere
    /// and no more, so light from infinity crosses a finite stretch of it, as pbrt-v3's light
    /// sampling has it (its far point lies two world radii out). Every estimator and density
    /// takes that end from here: the far point of a connection to a light at infinity
    /// ([`Self::far_point`]), the end of an escaping ray's free flight ([`Self::media_exit`]), and
    /// the start of a light at infinity's emitted ray in a medium. A light at infinity that is
    /// itself in a medium emits through a disk as wide as this sphere (its light reaches every
    /// point of the medium, and BDPT's densities assume so).
    pub fn media_sphere(&self) -> (Vec3, f32) {
        self.media_end
    }
    /// The ray parameters (t_in, t_out) at which `ray`'s line enters and leaves
    /// [`Self::media_sphere`] (t_in < 0 when the origin is inside; (0, 0) if the line misses it).
    pub fn media_span(&self, ray: &Ray) -> (f32, f32) {
        let (c, r) = self.media_sphere();
        let oc = ray.o - c;
        let a = ray.d.length_squared();
        let b = oc.dot(ray.d);
        let disc = b * b - a * (oc.length_squared() - r * r);
        if !(a > 0.0) || !(disc >= 0.0) {
            return (0.0, 0.0);
        }
        let q = disc.sqrt();
        ((-b - q) / a, ((-b + q) / a).max(0.0))
    }
    /// Where the free flight of a ray that leaves the scene ends: the ray parameter at which it
    /// leaves [`Self::media_sphere`].
    pub fn media_exit(&self, ray: &Ray) -> f32 {
        self.media_span(ray).1
    }
    /// The point a light at infinity in direction `d` (unit) stands for, seen from `p`: where
    /// the line leaves [`Self::media_sphere`] (beyond every surface).
    pub fn far_point(&self, p: Vec3, d: Vec3) -> Vec3 {
        p + d * self.media_exit(&Ray::new(p, d))
    }
    /// The medium light `i` is in (`None`: vacuum).
    #[inline]
    pub fn light_medium(&self, i: u32) -> Option<u32> {
        self.light_media.get(i as usize).copied().flatten()
    }
    /// True if the path tracer must follow media and boundaries ([`crate::integrators::volpath`]):
    /// the scene has media or surfaces without material (which do not block shadow rays there).
    #[inline]
    pub fn needs_volumetric_path(&self) -> bool {
        self.has_media() || self.pass_through
    }
    /// The medium a ray leaving surface `si` in direction `w` is in, given `current`, the medium
    /// of the ray that reached `si` (unchanged unless the surface separates two media).
    #[inline]
    pub fn medium_after(&self, si: &SurfaceInteraction, w: Vec3, current: Option<u32>) -> Option<u32> {
        match self.medium_interfaces.get(si.prim as usize) {
            Some(Some(mi)) => mi.towards(si.n, w),
            _ => current,
        }
    }
    /// Free-flight (or delta-tracking) sampling of medium `m` along `ray` up to the surface it
    /// hits (`hit`; `None`: to where media end, [`Self::media_exit`]), with the sample's weight multiplied into `beta`;
    /// `None` if the throughput is then black or not finite (the path ends).
    #[inline]
    pub fn sample_medium(
        &self,
        m: u32,
        ray: &Ray,
        hit: Option<&SurfaceInteraction>,
        beta: &mut Rgb,
        u: &mut impl FnMut() -> f32,
    ) -> Option<crate::medium::MediumSample> {
        let t_hit = hit.map_or_else(|| self.media_exit(ray), |si| si.t);
        let ms = self.media[m as usize].sample(ray, t_hit, u);
        *beta *= ms.beta;
        (!beta.is_black() && beta.is_finite()).then_some(ms)
    }
    /// The transmittance between `from = (p0, n0)` (a point and its geometric normal; zero
    /// for a point in a medium) and `to = (p1, n1)`, leaving `p0` in `medium`: the product over the segments between
    /// boundaries of each medium's [`Medium::tr`], crossing any number of surfaces without
    /// material (each may change the medium); black if a surface with a material is in the way.
    /// `u` gives the random numbers of ratio tracking; `rays` counts the rays traced.
    pub fn tr(
        &self,
        from: (Vec3, Vec3),
        to: (Vec3, Vec3),
        medium: Option<u32>,
        u: &mut impl FnMut() -> f32,
        rays: &mut LocalRayCount,
    ) -> Rgb {
        let mut tr = Rgb::WHITE;
        let open = self.segments(from, to, medium, rays, |m, ray, t, _| {
            if let Some(m) = m {
                tr *= self.media[m as usize].tr(ray, t, u);
            }
            !tr.is_black()
        });
        if open {
            tr
        } else {
            Rgb::BLACK
        }
    }
    /// Follows the segment from `from = (p0, n0)` to `to = (p1, n1)` as [`Self::tr`] does,
    /// leaving `p0` in `medium`: calls `each(medium, ray, t, last)` for every piece between
    /// the surfaces without material it crosses (each may change the medium), `ray` starting
    /// at the piece's start, `t` its length along it, `last` true for the piece that ends at
    /// `p1`. Returns false if a surface with a material is in the way or `each` returns false.
    pub fn segments(
        &self,
        (p0, n0): (Vec3, Vec3),
        (p1, n1): (Vec3, Vec3),
        mut medium: Option<u32>,
        rays: &mut LocalRayCount,
        mut each: impl FnMut(Option<u32>, &Ray, f32, bool) -> bool,
    ) -> bool {
        /// More boundaries than this between two points means a ray stuck on a surface.
        const MAX_CROSSINGS: usize = 10_000;
        let mut ray = spawn_ray_to(p0, n0, p1, n1);
        for _ in 0..MAX_CROSSINGS {
            rays.intersect += 1;
            let hit = self.intersect(&ray);
            let t = hit.as_ref().map_or(ray.t_max, |si| si.t);
            if !each(medium, &ray, t, hit.is_none()) {
                return false;
            }
            let Some(si) = hit else {
                return true;
            };
            if self.prims[si.prim as usize].material.is_some() {
                return false;
            }
            medium = self.medium_after(&si, ray.d, medium);
            ray = spawn_ray_to(si.p, si.n, p1, n1);
        }
        false
    }
    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.meshes.iter().map(|m| m.triangle_count()).sum()
    }
}

/// Ray counts of one thread, added to a [`RayCounter`] when the thread's work ends.
#[derive(Clone, Copy, Debug, Default)]
pub struct LocalRayCount {
    /// Closest-hit queries.
    pub intersect: u64,
    /// Occlusion queries.
    pub occluded: u64,
}

impl LocalRayCount {
    /// Adds these counts to the shared counter.
    pub fn flush(&mut self, to: &RayCounter) {
        to.intersect.fetch_add(self.intersect, Ordering::Relaxed);
        to.occluded.fetch_add(self.occluded, Ordering::Relaxed);
        *self = LocalRayCount::default();
    }
}

/// A content hash of a scene (16 hex digits, FNV-1a 64): of `source`, the bytes of the scene
/// file as given (its includes, meshes and textures are not read again), and of the loaded
/// scene's structure (primitive, triangle, light and material counts, world bounds), which
/// changes when an included file or a mesh does in most practical cases.
pub fn scene_hash(source: &[u8], scene: &Scene) -> String {
    let mut h = Fnv::default();
    h.write(source);
    for n in [
        scene.prims.len(),
        scene.triangle_count(),
        scene.lights.len(),
        scene.materials.len(),
    ] {
        h.write(&(n as u64).to_le_bytes());
    }
    for v in [scene.bounds.min, scene.bounds.max] {
        for c in v.to_array() {
            h.write(&c.to_bits().to_le_bytes());
        }
    }
    format!("{:016x}", h.0)
}

/// FNV-1a, 64-bit: stable across platforms and Rust versions (unlike `DefaultHasher`).
struct Fnv(u64);
impl Default for Fnv {
    fn default() -> Fnv {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
}
impl Fnv {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ b as u64).wrapping_mul(0x0100_0000_01b3);
        }
    }
}

/// [`Scene::media_sphere`] for a scene of `bounds`, bounding-sphere radius `world_radius` and
/// `camera`: centred on the bounds, of twice the larger of that radius and the camera's distance.
pub fn media_sphere_of(bounds: &Bounds3, world_radius: f32, camera: &Camera) -> (Vec3, f32) {
    let c = bounds.center();
    let eye = camera.camera_to_world.point(Vec3::ZERO);
    (c, 2.0 * world_radius.max((eye - c).length()))
}
