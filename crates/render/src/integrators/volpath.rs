//! The path tracer with participating media (`--integrator path` on a scene with media, or
//! `Integrator "volpath"`): pbrt-v3's `VolPathIntegrator` in this renderer's shape. Along each
//! ray, the medium it is in samples a scattering point (free-flight or delta tracking); there
//! the phase function continues the path, as a BSDF does at a surface. Next-event estimation
//! from medium and surface vertices multiplies the light by the transmittance through every
//! boundary on the way ([`Scene::tr`]); surfaces without material only change the medium.
//!
//! As in [`super::path`], the direction that continues the path also serves as the
//! phase/BSDF strategy of direct lighting, combined with light sampling by the power heuristic
//! on the two directional densities. Emission reached by that direction has survived
//! free-flight sampling with some probability the light strategy does not have; leaving it out
//! of both weights keeps them summing to one for every path (so the estimate is unbiased), at a
//! small cost in variance. Medium vertices count as bounces, as in pbrt-v3.

use super::path::{continue_with_bsdf, russian_roulette};
use super::{SampleIntegrator, TileContext};
use crate::bsdf::TransportMode;
use crate::geometry::{Ray, Vec2, Vec3};
use crate::sampler::Sampler;
use crate::sampling::power_heuristic;
use crate::scene::Scene;
use crate::spectrum::Rgb;

/// The settings of the path tracer with media.
#[derive(Clone, Debug)]
pub struct VolPathIntegrator {
    /// Maximum number of scattering events, at surfaces and in media (pbrt-v3's `maxdepth`).
    pub max_depth: u32,
    /// Russian roulette starts after this many bounces (pbrt-v3: 3).
    pub rr_depth: u32,
    /// Next-event estimation (light sampling) on; off, light is found only by the path's own
    /// directions (a brute-force estimator for tests).
    pub nee: bool,
    /// Leave out the light seen directly (emission met before the first scattering event):
    /// Veach MLT's Monte Carlo pass adds it by [`super::emitted`] instead.
    pub skip_emitted: bool,
}

impl VolPathIntegrator {
    /// With pbrt-v3's Russian roulette start and next-event estimation.
    pub fn new(max_depth: u32) -> VolPathIntegrator {
        VolPathIntegrator {
            max_depth,
            rr_depth: 3,
            nee: true,
            skip_emitted: false,
        }
    }
}

/// A scattering vertex that direct light is sampled from: a medium vertex or a surface one.
struct ScatteringVertex<M, F> {
    /// Its position.
    p: Vec3,
    /// Its geometric normal (zero in a medium).
    n: Vec3,
    /// The medium a direction leaving the vertex enters.
    medium_of: M,
    /// For a direction: `f` (the phase function, or the cosine-weighted BSDF) and the density
    /// of sampling that direction.
    f_and_pdf: F,
}

/// Light sampled from vertex `v`: the light chosen by power, its radiance times the
/// transmittance and `f` of the direction, weighted by MIS against the density of sampling
/// that direction.
fn sample_light<M, F>(
    scene: &Scene,
    v: ScatteringVertex<M, F>,
    (u_select, u_light): (f32, Vec2),
    sampler: &mut Sampler,
    ctx: &mut TileContext,
) -> Rgb
where
    M: Fn(Vec3) -> Option<u32>,
    F: Fn(Vec3) -> (Rgb, f32),
{
    let ScatteringVertex {
        p,
        n,
        medium_of,
        f_and_pdf,
    } = v;
    let (li, light_pick_pdf, _) = scene.light_distribution.sample_discrete(u_select);
    let light = &scene.lights[li];
    let Some(ls) = light.sample_li(&scene.meshes, p, u_light) else {
        return Rgb::BLACK;
    };
    if ls.li.is_black() || !(ls.pdf > 0.0) {
        return Rgb::BLACK;
    }
    let (f, pdf_scatter) = f_and_pdf(ls.wi);
    if f.is_black() {
        return Rgb::BLACK;
    }
    // A light at infinity: its light crosses the media to where they end.
    let to = match light.is_at_infinity() {
        true => scene.far_point(p, ls.wi),
        false => ls.p,
    };
    let tr = scene.tr(
        (p, n),
        (to, ls.n),
        medium_of(ls.wi),
        &mut || sampler.get_1d(),
        &mut ctx.rays,
    );
    if tr.is_black() {
        return Rgb::BLACK;
    }
    let pdf_l = light_pick_pdf * ls.pdf;
    let w = if light.is_delta() {
        1.0
    } else {
        power_heuristic(1.0, pdf_l, 1.0, pdf_scatter)
    };
    f * tr * ls.li * (w / pdf_l)
}

impl VolPathIntegrator {
    /// The MIS weight of emission found by the path's own direction from `prev` (position and
    /// directional density of the scattering vertex; `None`: camera, specular bounce, or no
    /// light sampling) towards light `li`'s point `p_light` (normal `n_light`).
    fn emission_weight(
        &self,
        scene: &Scene,
        prev: Option<(Vec3, f32)>,
        li: u32,
        d: Vec3,
        p_light: Vec3,
        n_light: Vec3,
    ) -> f32 {
        match prev {
            None => 1.0,
            Some((p, pdf_scatter)) => {
                let light = &scene.lights[li as usize];
                let pdf_light = scene.light_pdf(li) * light.pdf_li(&scene.meshes, p, d, p_light, n_light);
                power_heuristic(1.0, pdf_scatter, 1.0, pdf_light)
            }
        }
    }
}

impl SampleIntegrator for VolPathIntegrator {
    fn li(&self, scene: &Scene, mut ray: Ray, _p_film: Vec2, sampler: &mut Sampler, ctx: &mut TileContext) -> Rgb {
        let mut l = Rgb::BLACK;
        let mut beta = Rgb::WHITE;
        let mut bounces = 0u32;
        let mut eta_scale = 1.0f32;
        let mut medium = scene.camera_medium;
        // The previous scattering vertex: position and directional density of the direction
        // taken, for weighting emission found by it (None: no MIS weight applies).
        let mut prev: Option<(Vec3, f32)> = None;
        let can_sample_lights = self.nee && !scene.lights.is_empty();
        loop {
            ctx.rays.intersect += 1;
            let hit = scene.intersect(&ray);
            if let Some(m) = medium {
                let Some(ms) = scene.sample_medium(m, &ray, hit.as_ref(), &mut beta, &mut || sampler.get_1d()) else {
                    break;
                };
                if ms.scattered {
                    // A medium vertex.
                    if bounces >= self.max_depth {
                        break;
                    }
                    let p = ray.at(ms.t);
                    let wo = -ray.d;
                    let phase = scene.media[m as usize].phase;
                    let u_light = (sampler.get_1d(), sampler.get_2d());
                    if can_sample_lights {
                        let v = beta
                            * sample_light(
                                scene,
                                ScatteringVertex {
                                    p,
                                    n: Vec3::ZERO,
                                    medium_of: |_| medium,
                                    f_and_pdf: |wi| {
                                        let f = phase.p(wo, wi);
                                        (Rgb::splat(f), f)
                                    },
                                },
                                u_light,
                                sampler,
                                ctx,
                            );
                        l += v;
                        ctx.record_depth(bounces as usize + 1, v);
                    }
                    let ps = phase.sample_p(wo, sampler.get_2d());
                    let u_rr = sampler.get_1d();
                    // p / pdf = 1: the throughput is unchanged.
                    ray = Ray::new(p, ps.wi);
                    prev = self.nee.then_some((p, ps.p));
                    bounces += 1;
                    if !russian_roulette(&mut beta, eta_scale, bounces, self.rr_depth, u_rr) {
                        break;
                    }
                    continue;
                }
            }
            let seen_directly = self.skip_emitted && bounces == 0;
            let Some(si) = hit else {
                for &li in scene.infinite_lights.iter().filter(|_| !seen_directly) {
                    let le = scene.lights[li as usize].le(&ray);
                    if le.is_black() {
                        continue;
                    }
                    let w = self.emission_weight(scene, prev, li, ray.d, ray.o, ray.o);
                    l += beta * le * w;
                    ctx.record_depth(bounces as usize, beta * le * w);
                }
                break;
            };
            let prim = scene.primitive(&si);
            if let Some(li) = prim.area_light.filter(|_| !seen_directly) {
                let le = scene.lights[li as usize].l(si.n, -ray.d);
                if !le.is_black() {
                    let w = self.emission_weight(scene, prev, li, ray.d, si.p, si.n);
                    l += beta * le * w;
                    ctx.record_depth(bounces as usize, beta * le * w);
                }
            }
            let bsdf = match prim.material {
                Some(mat) if bounces < self.max_depth => {
                    scene.materials[mat as usize].bsdf(&si, TransportMode::Radiance)
                }
                Some(_) => break,
                None => None,
            };
            let Some(bsdf) = bsdf else {
                // A surface without material: the ray goes on, perhaps into another medium;
                // not a bounce.
                medium = scene.medium_after(&si, ray.d, medium);
                ray = Scene::spawn_ray(si.p, si.n, ray.d);
                continue;
            };
            let wo = si.wo;
            let u_light = (sampler.get_1d(), sampler.get_2d());
            if can_sample_lights && bsdf.has_non_specular() {
                let v = beta
                    * sample_light(
                        scene,
                        ScatteringVertex {
                            p: si.p,
                            n: si.n,
                            medium_of: |wi| scene.medium_after(&si, wi, medium),
                            f_and_pdf: |wi| {
                                let f = bsdf.f(wo, wi, TransportMode::Radiance) * wi.dot(si.shading.n).abs();
                                (f, bsdf.pdf(wo, wi))
                            },
                        },
                        u_light,
                        sampler,
                        ctx,
                    );
                l += v;
                ctx.record_depth(bounces as usize + 1, v);
            }
            let u_bsdf = sampler.get_2d();
            let u_rr = sampler.get_1d();
            let Some((wi, pdf, specular)) =
                continue_with_bsdf(&bsdf, wo, si.shading.n, u_bsdf, &mut beta, &mut eta_scale)
            else {
                break;
            };
            medium = scene.medium_after(&si, wi, medium);
            ray = Scene::spawn_ray(si.p, si.n, wi);
            prev = (self.nee && !specular).then_some((ray.o, pdf));
            bounces += 1;
            if !russian_roulette(&mut beta, eta_scale, bounces, self.rr_depth, u_rr) {
                break;
            }
        }
        if !l.is_finite() || l.has_negative() {
            ctx.record_bad_sample(|| format!("volumetric path tracing, {bounces} bounces: L = {l:?}"));
            return Rgb::BLACK;
        }
        l
    }
}
