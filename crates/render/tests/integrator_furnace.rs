//! The white furnace: inside a closed sphere of diffuse albedo ρ that emits Le everywhere, the
//! radiance in every direction is Le (1 + ρ + ρ² + …) = Le / (1 − ρ) (truncated at the max
//! depth d to Le (1 − ρ^{d+1}) / (1 − ρ)). Every integrator must reproduce it.
//!
//! Tolerance: each pixel value is an average of independent samples; we render K independent
//! seeds and compare each pixel's mean to the exact value within 5 standard errors estimated
//! from the K runs (5σ rather than 4σ because 64 pixels are tested at once: a per-pixel false
//! alarm rate of 6e-7 keeps the whole test's below 1e-4), and the image mean within 4.
//!
//! Both bounds also allow a systematic 1e-4 relative: ray origins are offset by
//! 4e-6·(1 + |p|) along the normal to avoid self-intersection, and on this unit sphere the
//! directions within about √ε of grazing leave from the offset point rather than the surface,
//! which moves a fraction O(ε) of the energy (measured: 1.5e-5 relative for BDPT at depth 2,
//! with a noise of 3e-6). A real error in an estimator (a wrong density, a lost strategy) is
//! orders of magnitude larger than this allowance.

use crate::common;
use common::*;

const SCENE: &str = r#"
LookAt 0 0 0  0 0 1  0 1 0
Camera "perspective" "float fov" [60]
Film "image" "integer xresolution" [8] "integer yresolution" [8]
Sampler "random" "integer pixelsamples" [16]
Integrator "path" "integer maxdepth" [10]
WorldBegin
AttributeBegin
  Material "matte" "rgb Kd" [0.5 0.5 0.5]
  AreaLightSource "diffuse" "rgb L" [1 1 1]
  ReverseOrientation
  Shape "sphere" "float radius" [1]
AttributeEnd
WorldEnd
"#;

fn furnace(integrator: &str) {
    furnace_with(integrator, |scene, seed| {
        render_image(scene, integrator, 256, seed, None)
    });
}

fn furnace_with(integrator: &str, render: impl Fn(&render::scene::Scene, u64) -> render::film::image::Image) {
    let rho: f64 = 0.5;
    let depth = 10;
    let expected = (1.0 - rho.powi(depth + 1)) / (1.0 - rho);
    closed_form(integrator, SCENE, (expected, 1e-4), render);
}

/// Asserts that `integrator`'s images of `text`, rendered by `render` with 16 seeds, have
/// `expected` as every pixel's luminance and as their mean, within the bounds of the module
/// docs, with a systematic allowance of `relative` × `expected`.
fn closed_form(
    integrator: &str,
    text: &str,
    (expected, relative): (f64, f64),
    render: impl Fn(&render::scene::Scene, u64) -> render::film::image::Image,
) {
    let scene = scene_from_str(text);
    // 16 runs of 256 samples per pixel: enough for the per-run means of a Russian-roulette
    // estimator (skewed by rare long paths) to be close to normal, so that the spread of the
    // runs is a fair standard error.
    let k = 16;
    let imgs: Vec<_> = (0..k).map(|seed| render(&scene, seed)).collect();
    let means: Vec<f64> = imgs.iter().map(mean_lum).collect();
    let (m, se) = mean_se(&means);
    let systematic = relative * expected;
    assert!(
        (m - expected).abs() < 4.0 * se + systematic,
        "{integrator}: image mean {m} ± {se}, expected {expected}"
    );
    for i in 0..imgs[0].pixels.len() {
        let xs: Vec<f64> = imgs.iter().map(|img| img.pixels[i].luminance() as f64).collect();
        let (pm, pse) = mean_se(&xs);
        assert!(
            (pm - expected).abs() < 5.0 * pse + systematic,
            "{integrator}: pixel {i}: {pm} ± {pse}, expected {expected}"
        );
    }
}

#[test]
fn white_furnace_path() {
    furnace("path");
}

#[test]
fn white_furnace_bdpt() {
    furnace("bdpt");
}

/// Veach MLT: its Monte Carlo pass (direct lighting, 16 spp) and chains over every longer path
/// (64 chains, 4096 mutations per pixel), each run with its own bootstrap.
#[test]
fn white_furnace_mlt() {
    use render::run::{render, RenderRequest};
    furnace_with("mlt", |scene, seed| {
        let req = RenderRequest {
            integrator: Some("mlt".parse().unwrap()),
            seed,
            mpp: Some(4096),
            bootstrap: Some(20_000),
            chains: Some(64),
            ..Default::default()
        };
        render(scene, &req, &std::sync::atomic::AtomicBool::new(false), &|_, _| {})
            .expect("render")
            .image
    });
}

/// A diffuse plane (albedo ρ) under a distant light of radiance L from an angle θ, seen from
/// above: every pixel's radiance is ρ/π · L cos θ (one bounce; nothing else in the scene).
/// Here cos θ = 3/√11. Distant lights cannot be hit by rays; BDPT's MIS counted the s = 0
/// strategy for them anyway (only a delta position was tested), which took weight from the
/// possible strategies: BDPT, PSSMLT and MMLT came out 7.4% dark. (Systematic allowance 1e-3:
/// the pixels BDPT estimates by light sampling alone get the same value from every sample,
/// exact but for f32 rounding, 1.4e-4 relative.)
const SUN_ON_A_PLANE: &str = r#"
LookAt 0 -1 3  0 0 0  0 0 1
Camera "perspective" "float fov" [30]
Film "image" "integer xresolution" [8] "integer yresolution" [8]
WorldBegin
LightSource "distant" "point from" [1 1 3] "point to" [0 0 0] "rgb L" [3 3 3]
Material "matte" "rgb Kd" [0.5 0.5 0.5]
Shape "trianglemesh" "integer indices" [0 1 2 0 2 3] "point P" [-6 -6 0 6 -6 0 6 6 0 -6 6 0]
WorldEnd
"#;

/// Every integrator's image of `text` (a diffuse plane of albedo 0.5 under the distant light of
/// [`SUN_ON_A_PLANE`]) has the closed form ρ/π · L cos θ in every pixel.
fn sun_on_a_plane_has_its_closed_form(text: &str) {
    let expected = 0.5 / std::f64::consts::PI * 3.0 * 3.0 / 11f64.sqrt();
    for integrator in ["path", "bdpt", "pssmlt", "mmlt", "mlt"] {
        closed_form(integrator, text, (expected, 1e-3), |scene, seed| {
            render_image(scene, integrator, 16, seed, None)
        });
    }
}

#[test]
fn a_plane_under_a_distant_light_has_its_closed_form() {
    sun_on_a_plane_has_its_closed_form(SUN_ON_A_PLANE);
}

/// [`SUN_ON_A_PLANE`] made small (a 1 m square seen from 1 m, which fills the 50° view) and
/// rendered through pbrt-v3's default Gaussian filter (2 pixels wide) on 8×8 pixels. The
/// distant light's disk is then small enough that the light-tracing strategy (t = 1) carries
/// a fifth of BDPT's estimate (`--bdpt-strategies`: s = 2, t = 1 gives 0.086 of 0.431).
const SMALL_SUN_ON_A_PLANE: &str = r#"
LookAt 0 0 1  0 0 0  0 1 0
Camera "perspective" "float fov" [50]
PixelFilter "gaussian"
Film "image" "integer xresolution" [8] "integer yresolution" [8]
WorldBegin
LightSource "distant" "point from" [1 1 3] "point to" [0 0 0] "rgb L" [3 3 3]
Material "matte" "rgb Kd" [0.5 0.5 0.5]
Shape "trianglemesh" "integer indices" [0 1 2 0 2 3] "point P" [-0.5 -0.5 0 0.5 -0.5 0 0.5 0.5 0 -0.5 0.5 0]
WorldEnd
"#;

/// [`SMALL_SUN_ON_A_PLANE`]: the image must not depend on the pixel filter's width. pbrt-v3's
/// BDPT samples camera rays over the filter's sample bounds (here 12×12 pixels) but divides its
/// light-tracing (t = 1) splats by the samples per pixel alone, as if there were one light
/// subpath per sample of the image: its t = 1 share comes out too bright by the ratio of the two
/// areas (2.25 here; 1.031 at 256², where it makes pbrt-v3's BDPT reference of
/// volumetric-caustic 1.5% too bright). Negative control (by hand): splats 10% too bright fail
/// BDPT (+2%) and MMLT here (PSSMLT on [`SUN_ON_A_PLANE`]; Veach MLT's image does not use
/// that scale).
#[test]
fn a_small_plane_under_a_distant_light_has_its_closed_form_through_a_wide_filter() {
    sun_on_a_plane_has_its_closed_form(SMALL_SUN_ON_A_PLANE);
}
