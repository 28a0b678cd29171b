//! PSSMLT and MMLT agree with BDPT on the built-in Cornell box (32×32, box filter of radius ½
//! so that camera samples and splats estimate the same pixel integrals, depth ≤ 5), and
//! PSSMLT with large-step probability 1 (every proposal an independent primary sample) agrees
//! with an independent BDPT render.
//!
//! Error bars come from the spread of independent runs: K seeds per integrator (each run has
//! its own bootstrap and chains, so runs are independent), per-block and image means with
//! their standard errors, agreement within 4 (image) / 5 (blocks) combined standard errors
//! (the shared [`common::agree`]; its negative control is in `integrator_agreement.rs`). The
//! 8×8-pixel blocks average over many chains' time, so their means are nearly normal.

use crate::common;
use common::*;
use render::film::image::Image;
use render::run::{render, RenderRequest};
use render::scene::Scene;
use std::sync::atomic::AtomicBool;

const DEPTH: u32 = 5;
const RUNS: u64 = 8;

fn chain_render(scene: &Scene, integrator: &str, seed: u64, large_step: f64, bootstrap: usize) -> Image {
    let req = RenderRequest {
        integrator: Some(integrator.parse().unwrap()),
        seed,
        max_depth: Some(DEPTH),
        mpp: Some(24),
        bootstrap: Some(bootstrap),
        chains: Some(128),
        large_step: Some(large_step),
        ..Default::default()
    };
    render(scene, &req, &AtomicBool::new(false), &|_, _| {})
        .expect("render")
        .image
}

#[test]
fn pssmlt_and_mmlt_agree_with_bdpt() {
    let scene = cornell();
    let bd: Vec<Image> = (0..RUNS)
        .map(|s| render_image(&scene, "bdpt", 16, 100 + s, Some(DEPTH)))
        .collect();
    let ps: Vec<Image> = (0..RUNS)
        .map(|s| chain_render(&scene, "pssmlt", 300 + s, 0.3, 8000))
        .collect();
    agree("pssmlt vs bdpt", &ps, &bd);
    let mm: Vec<Image> = (0..RUNS)
        .map(|s| chain_render(&scene, "mmlt", 400 + s, 0.3, 10000))
        .collect();
    agree("mmlt vs bdpt", &mm, &bd);
    // PSSMLT with only large steps is an independence sampler over BDPT samples.
    let ls: Vec<Image> = (0..RUNS)
        .map(|s| chain_render(&scene, "pssmlt", 500 + s, 1.0, 8000))
        .collect();
    agree("pssmlt (large steps only) vs bdpt", &ls, &bd);
}
