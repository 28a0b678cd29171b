//! Helpers shared by the integrator tests: locating ../shared, rendering with a seed, and
//! statistics over independent runs.
#![allow(dead_code)]

pub mod accel;
mod gen;
#[allow(unused_imports)]
pub use gen::Gen;

use render::film::image::Image;
use render::integrators::{render, RenderRequest};
use render::scene::{load_scene, load_scene_str, LoadOptions, Scene};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

/// The shared folder (scenes, references): `MLT_SHARED_DIR`, else `../shared` beside the
/// checkout. `None` (and a message saying the test is skipped) when absent.
pub fn shared_dir(test: &str) -> Option<PathBuf> {
    let candidates = [
        std::env::var_os("MLT_SHARED_DIR").map(PathBuf::from),
        Some(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared")),
    ];
    for c in candidates.into_iter().flatten() {
        if c.join("scenes").is_dir() {
            return Some(c);
        }
    }
    eprintln!("{test}: skipped: shared scenes not found (set MLT_SHARED_DIR)");
    None
}

/// Loads a shared scene at a resolution.
pub fn shared_scene(shared: &Path, name: &str, res: Option<(u32, u32)>) -> Scene {
    let path = shared.join("scenes").join(name).join("scene.pbrt");
    load_scene(
        &path,
        &LoadOptions {
            resolution: res,
            ..Default::default()
        },
    )
    .expect("scene loads")
}

/// Loads a scene from text.
pub fn scene_from_str(text: &str) -> Scene {
    load_scene_str(text, Path::new("test.pbrt"), &LoadOptions::default()).expect("scene loads")
}

/// Renders with an integrator, spp and seed.
pub fn render_image(scene: &Scene, integrator: &str, spp: u32, seed: u64, max_depth: Option<u32>) -> Image {
    let req = RenderRequest {
        integrator: Some(integrator.into()),
        spp: Some(spp),
        time: None,
        seed,
        max_depth,
        bdpt_strategies: None,
        ..Default::default()
    };
    render(scene, &req, &AtomicBool::new(false), &|_, _| {})
        .expect("render")
        .image
}

/// Mean luminance of an image.
pub fn mean_lum(img: &Image) -> f64 {
    img.mean_luminance()
}

/// Mean and standard error of a set of independent estimates.
pub fn mean_se(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let m = xs.iter().sum::<f64>() / n;
    let v = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
    (m, (v / n).sqrt())
}

/// The average of several images.
pub fn average(imgs: &[Image]) -> Image {
    let mut out = imgs[0].clone();
    for p in out.pixels.iter_mut() {
        *p = render::Rgb::BLACK;
    }
    for img in imgs {
        for (o, p) in out.pixels.iter_mut().zip(&img.pixels) {
            *o += *p;
        }
    }
    let k = imgs.len() as f32;
    for p in out.pixels.iter_mut() {
        *p /= k;
    }
    out
}
