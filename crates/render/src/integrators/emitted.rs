//! The light seen directly (paths L E, depth 0): PSSMLT's and MMLT's Monte Carlo pass, to which
//! their chains leave depth 0, and part of Veach MLT's ([`WithEmitted`]). Two strategies,
//! combined by the power heuristic (thesis §9.2):
//!
//! - **the camera ray** (BDPT's s = 0, t = 2): the emission of the first surface with a material
//!   that it meets (an area light's, towards the camera), or of the infinite lights if it
//!   escapes, through any number of surfaces without material (each may change the medium);
//! - **a point on an area light joined to the lens** (s = 1, t = 1, a light-tracing splat spread
//!   through the pixel filter like the camera rays it is weighed against): the light chosen by
//!   power as BDPT's light subpaths choose it, the point uniform on its area. pbrt-v3's BDPT
//!   leaves this strategy out; ours has it at depth 0 through this module's `camera_ray_weight`
//!   and `splat_light_point`, for the lights smaller than a pixel on the image
//!   ([`LIGHT_POINT_PIXELS`]) and for every area light in a scene with media (the camera
//!   rays alone see the others). For a light smaller than a pixel it is
//!   the only one that finds it: the 5 × 4 mm light of `../shared/scenes/volumetric-caustic`
//!   covers 3% of a pixel, so 16 camera samples per pixel meet it ~0.5 times per render, every
//!   light sample does.
//!
//! Both evaluate the transmittance of the media on the way instead of sampling it (a
//! homogeneous medium's in closed form, a grid's by ratio tracking): free-flight sampling would
//! carry a camera ray to a light behind a metre of gas (Tr ≈ 0.35) with probability Tr and
//! weight 1, the same in expectation and noisier. A light with a delta position (point, spot)
//! is seen by neither, as in pbrt-v3.

use super::bdpt::LightSplats;
use super::{SampleIntegrator, TileContext};
use crate::geometry::{Ray, Vec2, Vec3};
use crate::light::Light;
use crate::sampler::Sampler;
use crate::sampling::power_heuristic;
use crate::scene::Scene;
use crate::spectrum::Rgb;

/// The depth-0 estimator of the module docs.
#[derive(Clone, Copy, Debug)]
pub struct EmittedIntegrator {
    /// Which light-to-lens splats count, and their factor (a crop window's).
    pub light: LightSplats,
}

/// More boundaries than this on one ray means a ray stuck on a surface.
const MAX_CROSSINGS: usize = 10_000;

impl EmittedIntegrator {
    /// The camera-ray strategy's density of the light point `p` (normal `n`) per unit area,
    /// and the light-point strategy's, for the camera ray `ray` that met it: the camera's
    /// direction density (over the whole image, whose every sample is one of the pass's)
    /// converted to area, and the light's choice times its area density.
    fn densities(scene: &Scene, ray: &Ray, light: u32, p: Vec3, n: Vec3) -> (f32, f32) {
        let camera = scene.camera.area_density(ray, p, n);
        let l = &scene.lights[light as usize];
        let area = match l {
            Light::Area { .. } => l.pdf_le(&scene.meshes, &Ray::new(p, -ray.d), n).0,
            _ => 0.0,
        };
        (camera, scene.light_pdf(light) * area)
    }

    /// The camera-ray strategy: what the camera ray `ray` sees of the lights, MIS-weighted.
    fn camera_ray(&self, scene: &Scene, mut ray: Ray, sampler: &mut Sampler, ctx: &mut TileContext) -> Rgb {
        let origin = ray.o;
        let mut tr = Rgb::WHITE;
        let mut medium = scene.camera_medium;
        for _ in 0..MAX_CROSSINGS {
            ctx.rays.intersect += 1;
            let hit = scene.intersect(&ray);
            if let Some(m) = medium {
                let t = hit.as_ref().map_or_else(|| scene.media_exit(&ray), |si| si.t);
                tr *= scene.media[m as usize].tr(&ray, t, &mut || sampler.get_1d());
                if tr.is_black() {
                    return Rgb::BLACK;
                }
            }
            let Some(si) = hit else {
                let mut l = Rgb::BLACK;
                for &li in &scene.infinite_lights {
                    l += tr * scene.lights[li as usize].le(&ray);
                }
                return l;
            };
            let prim = scene.primitive(&si);
            if prim.material.is_none() {
                // A boundary between media (not a vertex of BDPT's subpaths, as in pbrt-v3: its
                // emission, if it has one, is not counted).
                medium = scene.medium_after(&si, ray.d, medium);
                ray = Scene::spawn_ray(si.p, si.n, ray.d);
                continue;
            }
            let Some(li) = prim.area_light else {
                return Rgb::BLACK;
            };
            let le = scene.lights[li as usize].l(si.n, -ray.d);
            if le.is_black() {
                return Rgb::BLACK;
            }
            return tr * le * camera_ray_weight(scene, origin, li, si.p, si.n);
        }
        Rgb::BLACK
    }

    /// The light-point strategy: a point on an area light joined to the lens, splatted at its
    /// raster position with its MIS weight.
    fn light_point(&self, scene: &Scene, sampler: &mut Sampler, ctx: &mut TileContext) {
        let (u_pick, u_pos, u_dir, u_lens) = (sampler.get_1d(), sampler.get_2d(), sampler.get_2d(), sampler.get_2d());
        if scene.lights.is_empty() {
            return;
        }
        let (i, pick, _) = scene.light_distribution.sample_discrete(u_pick);
        if !joins_to_lens(scene, i as u32) || !(pick > 0.0) {
            return;
        }
        let Some(ls) = scene.lights[i].sample_le(&scene.meshes, u_pos, u_dir) else {
            return;
        };
        let point = LightPoint {
            light: i as u32,
            p: ls.ray.o,
            n: ls.n,
            pdf: pick * ls.pdf_pos,
        };
        splat_light_point(scene, &self.light, &point, u_lens, sampler, ctx);
    }
}

/// The light-point strategy is used for the area lights that cover less than this many pixels
/// ([`Scene::light_pixels`]: a mesh light's triangles count as the whole mesh) in a scene
/// without media: lights smaller than a pixel, which most camera rays miss (the 5 × 4 mm
/// light of volumetric-caustic covers 0.03 of one at 256², in two triangles of 0.016). The
/// camera rays alone see the others: a camera ray that meets such a light has the value of
/// the part of the pixel it covers, and inside its silhouette no noise at all, while light
/// points splat it at random places (the power heuristic weighs by density, and the light
/// points' is the higher wherever a light is small against the whole image, so it gives them
/// most of the weight there and adds noise). The strategy cost a lens connection per sample:
/// 6.5% of BDPT's samples per second on veach-mis, whose three lights cover 2.6, 263 and 1052
/// pixels at 320 × 180, with no change in the error of the lights' pixels (bench/README.md,
/// 2026-12-24).
pub const LIGHT_POINT_PIXELS: f32 = 1.0;

/// True if the light seen directly is sampled by light points joined to the lens for `light`,
/// as well as by camera rays: an area light (on a shape with a material) covering less than
/// [`LIGHT_POINT_PIXELS`], or any in a scene with media. (BDPT's camera ray, s = 0, draws its
/// free flight: through gas it reaches even a large light only with probability Tr, and the
/// light point, which evaluates Tr, is the better strategy there. Without it, a 0.6 m light in
/// a gas ball gave BDPT's depth 0 at 16 spp image means 15× as spread out over 8 seeds:
/// `tests/medium.rs`, `bdpt_sees_lights_through_the_filter_as_the_path_tracer_does`,
/// 2026-12-24.)
pub(crate) fn joins_to_lens(scene: &Scene, light: u32) -> bool {
    let small = || {
        scene
            .light_pixels
            .get(light as usize)
            .is_some_and(|&px| px < LIGHT_POINT_PIXELS)
    };
    // An area light on a shape without a surface (material "none", "" or "interface") is a
    // boundary BDPT's camera rays pass through, never counting its emission: the light points
    // leave it out too.
    let seen = match scene.lights[light as usize] {
        Light::Area { prim, .. } => scene.prims[prim as usize]
            .material
            .is_some_and(|m| scene.materials[m as usize].has_surface()),
        _ => false,
    };
    seen && (scene.has_media() || small())
}

/// A point on an area light, as the light-point strategy (s = 1, t = 1) samples it.
pub(crate) struct LightPoint {
    /// The light.
    pub light: u32,
    /// The point.
    pub p: Vec3,
    /// The light's surface normal there.
    pub n: Vec3,
    /// Its density: the light's choice times the area density.
    pub pdf: f32,
}

/// The MIS weight (power heuristic) of the camera-ray strategy for the camera ray from `origin`
/// that met area light `light` at `p` (normal `n`), against the light-point strategy.
pub(crate) fn camera_ray_weight(scene: &Scene, origin: Vec3, light: u32, p: Vec3, n: Vec3) -> f32 {
    if !joins_to_lens(scene, light) {
        return 1.0;
    }
    let from_lens = Ray::new(origin, (p - origin).normalize_or_zero());
    camera_share(EmittedIntegrator::densities(scene, &from_lens, light, p, n))
}

/// The camera ray's MIS weight from the two strategies' densities `(camera, light point)`: the
/// power heuristic (the light point's is one minus it).
fn camera_share((camera, light): (f32, f32)) -> f32 {
    power_heuristic(1.0, camera, 1.0, light)
}

/// The light-point strategy for a sampled light point: joined to the lens at `u_lens`, with the
/// transmittance on the way, MIS-weighted against the camera-ray strategy and splatted (by the
/// `splats` rule) at its raster position through the reconstruction filter, as the camera rays
/// it is weighed against are filtered (`TileContext::filtered_splats`). Returns what it
/// splatted: the raster position, the weighted value and the unweighted one (both times the
/// rule's factor).
pub(crate) fn splat_light_point(
    scene: &Scene,
    splats: &LightSplats,
    point: &LightPoint,
    u_lens: Vec2,
    sampler: &mut Sampler,
    ctx: &mut TileContext,
) -> Option<(Vec2, Rgb, Rgb)> {
    let (p, n) = (point.p, point.n);
    let light = &scene.lights[point.light as usize];
    if !(point.pdf > 0.0) || !joins_to_lens(scene, point.light) {
        return None;
    }
    let cs = scene.camera.sample_wi(p, u_lens)?;
    let le = light.l(n, cs.wi);
    if le.is_black() || !(cs.pdf > 0.0) {
        return None;
    }
    let tr = if scene.needs_volumetric_path() {
        scene.tr(
            (p, n),
            (cs.p_lens, Vec3::ZERO),
            scene.light_medium(point.light),
            &mut || sampler.get_1d(),
            &mut ctx.rays,
        )
    } else {
        // No media and no surfaces that only delimit them: one shadow ray.
        ctx.rays.occluded += 1;
        if scene.unoccluded(p, n, cs.p_lens, Vec3::ZERO) {
            Rgb::WHITE
        } else {
            Rgb::BLACK
        }
    };
    if tr.is_black() {
        return None;
    }
    let from_lens = Ray::new(cs.p_lens, -cs.wi);
    let w = 1.0 - camera_share(EmittedIntegrator::densities(scene, &from_lens, point.light, p, n));
    let unweighted = le * tr * cs.we * (n.dot(cs.wi).abs() / (cs.pdf * point.pdf));
    let v = unweighted * w;
    if !v.is_finite() || v.has_negative() {
        ctx.record_bad_sample(|| format!("light seen directly, light point joined to the lens: {v:?}"));
        return None;
    }
    let v = splats.weigh(cs.p_raster, v)?;
    ctx.record_depth(0, v);
    ctx.filtered_splats.push((cs.p_raster, v));
    Some((cs.p_raster, v, unweighted * splats.scale))
}

impl SampleIntegrator for EmittedIntegrator {
    fn li(&self, scene: &Scene, ray: Ray, _p_film: Vec2, sampler: &mut Sampler, ctx: &mut TileContext) -> Rgb {
        let l = self.camera_ray(scene, ray, sampler, ctx);
        ctx.record_depth(0, l);
        self.light_point(scene, sampler, ctx);
        l
    }
}

/// An integrator's estimate with the light seen directly by [`EmittedIntegrator`] instead of by
/// its own camera rays (`rest` must leave it out: the path tracers' `skip_emitted`): Veach
/// MLT's Monte Carlo pass.
pub struct WithEmitted<'a> {
    /// The light seen directly.
    pub emitted: EmittedIntegrator,
    /// Everything else the pass renders.
    pub rest: &'a dyn SampleIntegrator,
}

impl SampleIntegrator for WithEmitted<'_> {
    fn li(&self, scene: &Scene, ray: Ray, p_film: Vec2, sampler: &mut Sampler, ctx: &mut TileContext) -> Rgb {
        let l = self.rest.li(scene, ray, p_film, sampler, ctx);
        l + self.emitted.li(scene, ray, p_film, sampler, ctx)
    }
}
