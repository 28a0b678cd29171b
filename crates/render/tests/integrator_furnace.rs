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
    let scene = scene_from_str(SCENE);
    let rho: f64 = 0.5;
    let depth = 10;
    let expected = (1.0 - rho.powi(depth + 1)) / (1.0 - rho);
    // 16 runs of 256 samples per pixel: enough for the per-run means of a Russian-roulette
    // estimator (skewed by rare long paths) to be close to normal, so that the spread of the
    // runs is a fair standard error.
    let k = 16;
    let imgs: Vec<_> = (0..k).map(|seed| render(&scene, seed)).collect();
    let means: Vec<f64> = imgs.iter().map(mean_lum).collect();
    let (m, se) = mean_se(&means);
    let systematic = 1e-4 * expected;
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
