//! Bidirectional path tracing (`--integrator bdpt`; thesis ch. 10, pbrt-v3 §16.3): a camera
//! and a light subpath per pixel sample, every (s, t) connection strategy, combined by multiple
//! importance sampling. Light-tracing strategies (t = 1) splat onto the film unfiltered, as
//! pbrt-v3 does, so renders compare directly with pbrt-v3's.

use super::{SampleIntegrator, TileContext};
use crate::geometry::{Ray, Vec2};
use crate::path::{camera_subpath, connect, light_subpath, MisHeuristic};
use crate::sampler::Sampler;
use crate::scene::Scene;
use crate::spectrum::Rgb;

/// BDPT settings.
#[derive(Clone, Debug)]
pub struct BdptIntegrator {
    /// Maximum number of scattering vertices (pbrt-v3's `maxdepth`).
    pub max_depth: u32,
    /// How strategies are weighted.
    pub heuristic: MisHeuristic,
    /// Which strategies run.
    pub strategies: Strategies,
}

/// A restriction of the strategies, for debugging and tests.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Strategies {
    /// Every (s, t), MIS-weighted.
    #[default]
    All,
    /// Light tracing: every (s, 1) plus (0, 2) for directly seen emitters, each unweighted —
    /// together an unbiased estimator on its own, which tests camera importance and splatting.
    LightTracing,
}

impl BdptIntegrator {
    /// With the power heuristic.
    pub fn new(max_depth: u32) -> BdptIntegrator {
        BdptIntegrator {
            max_depth,
            heuristic: MisHeuristic::Power,
            strategies: Strategies::All,
        }
    }
}

impl SampleIntegrator for BdptIntegrator {
    fn li(&self, scene: &Scene, ray: Ray, _p_film: Vec2, sampler: &mut Sampler, ctx: &mut TileContext) -> Rgb {
        let max_depth = self.max_depth as usize;
        let mut camera = std::mem::take(&mut ctx.camera_path);
        let mut light = std::mem::take(&mut ctx.light_path);
        camera_subpath(scene, ray, sampler, max_depth + 2, &mut camera, &mut ctx.rays);
        light_subpath(scene, sampler, max_depth + 1, &mut light, &mut ctx.rays);
        let mut l = Rgb::BLACK;
        for t in 1..=camera.len() {
            for s in 0..=light.len() {
                let depth = s as isize + t as isize - 2;
                if (s == 1 && t == 1) || depth < 0 || depth > max_depth as isize {
                    continue;
                }
                let light_tracing = self.strategies == Strategies::LightTracing;
                if light_tracing && !(t == 1 || (s == 0 && t == 2)) {
                    continue;
                }
                let Some(c) = connect(
                    scene,
                    &mut light,
                    &mut camera,
                    s,
                    t,
                    sampler,
                    self.heuristic,
                    &mut ctx.rays,
                ) else {
                    continue;
                };
                let v = if light_tracing { c.l } else { c.l * c.weight };
                if !v.is_finite() || v.has_negative() {
                    ctx.bad_samples += 1;
                    continue;
                }
                match c.p_raster {
                    Some(p) if t == 1 => ctx.splats.push((p, v)),
                    _ => l += v,
                }
            }
        }
        ctx.camera_path = camera;
        ctx.light_path = light;
        l
    }
}
