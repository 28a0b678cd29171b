//! Integrators agree on the same scene: the path tracer, BDPT (all strategies, MIS) and light
//! tracing alone (every (s, 1) plus (0, 2), unweighted: a test of camera importance We and of
//! splatting) on the built-in Cornell box, within their error bars.
//!
//! Error bars: K independent seeds per integrator give per-block means and their standard
//! errors; two integrators agree on a block if the difference is within 5 combined standard
//! errors (5σ since 16 blocks × 2 comparisons are tested: a false alarm rate below 1e-4 for
//! the whole test), and on the image mean within 4.

use crate::common;
use common::*;
use render::film::image::Image;
use render::film::Film;
use render::integrators::bdpt::{BdptIntegrator, LightSplats, Strategies};
use render::integrators::{render_samples, RenderOptions};
use render::run::make_sampler;
use render::scene::Scene;
use std::sync::atomic::AtomicBool;

fn light_tracing(scene: &Scene, spp: u32, seed: u64, max_depth: u32) -> Image {
    let s = &scene.settings;
    let film = Film::new(s.resolution, s.crop_window, s.filter, s.film_scale);
    let sampler = make_sampler(s, Some(spp), seed, &film);
    let mut bd = BdptIntegrator::new(max_depth);
    bd.strategies = Strategies::LightTracing;
    bd.light = LightSplats::of(&film);
    let opts = RenderOptions {
        spp,
        time: None,
        first_sample: 0,
        max_spp: None,
    };
    let st = render_samples(scene, &bd, &sampler, &film, &opts, &AtomicBool::new(false), &|_, _| {});
    film.image(1.0 / st.spp as f64)
}

/// The path tracer against BDPT and against light tracing alone, 8 seeds each, depth 5.
fn three_integrators_agree(scene: &Scene, label: &str) {
    let depth = 5;
    let k = 8;
    let pt: Vec<Image> = (0..k)
        .map(|s| render_image(scene, "path", 64, s, Some(depth)))
        .collect();
    let bd: Vec<Image> = (0..k)
        .map(|s| render_image(scene, "bdpt", 16, 100 + s, Some(depth)))
        .collect();
    let lt: Vec<Image> = (0..k).map(|s| light_tracing(scene, 64, 200 + s, depth)).collect();
    agree(&format!("path vs bdpt{label}"), &pt, &bd);
    agree(&format!("path vs light tracing{label}"), &pt, &lt);
}

#[test]
fn path_bdpt_and_light_tracing_agree() {
    three_integrators_agree(&cornell(), "");
}

/// With a crop window (the lower half of the film) light tracing's splats still estimate the
/// pixels they land on: camera importance is normalised over the whole image, so they are
/// scaled by the full pixel count over the cropped one (without it BDPT was 11% dark on
/// veach-mis's lower half, light tracing alone 50%).
#[test]
fn path_bdpt_and_light_tracing_agree_with_a_crop_window() {
    let mut scene = cornell();
    scene.settings.crop_window = [0.0, 1.0, 0.5, 1.0];
    assert_eq!(render_image(&scene, "path", 1, 0, Some(1)).height, 16);
    three_integrators_agree(&scene, ", cropped");
}

/// Negative control: the same comparison sees a 3% error in one integrator's estimate (as a
/// wrong density or a lost strategy would make), so the test above is not vacuous.
#[test]
#[should_panic(expected = "image means")]
fn agreement_test_sees_a_three_percent_error() {
    let scene = cornell();
    let k = 8;
    let pt: Vec<Image> = (0..k).map(|s| render_image(&scene, "path", 64, s, Some(5))).collect();
    let wrong: Vec<Image> = (0..k)
        .map(|s| render_image(&scene, "bdpt", 16, 100 + s, Some(5)).scaled(1.03))
        .collect();
    agree("path vs 1.03 × bdpt", &pt, &wrong);
}
