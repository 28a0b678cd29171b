//! Helpers shared by the integrator tests: locating ../shared, rendering with a seed, and
//! statistics over independent runs.
#![allow(dead_code)]

pub mod accel;
mod gen;
#[allow(unused_imports)]
pub use gen::Gen;

use render::film::compare::block_means;
use render::film::image::Image;
use render::run::{render, RenderRequest};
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

/// A class scene of `scenes/caustics/` (issue 15) at 32×24, with a box filter of radius ½ (so
/// that BDPT's filtered camera samples and the chains' unfiltered splats estimate the same
/// pixel integrals).
pub fn class_scene(name: &str) -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../scenes/caustics/{name}.pbrt"));
    let mut scene = load_scene(
        &path,
        &LoadOptions {
            resolution: Some((32, 24)),
            ..Default::default()
        },
    )
    .expect("class scene loads");
    scene.settings.filter = render::film::filter::Filter::box_filter(render::geometry::Vec2::splat(0.5));
    scene
}

/// Loads a scene from text.
pub fn scene_from_str(text: &str) -> Scene {
    load_scene_str(text, Path::new("test.pbrt"), &LoadOptions::default()).expect("scene loads")
}

/// Renders with an integrator, spp and seed.
pub fn render_image(scene: &Scene, integrator: &str, spp: u32, seed: u64, max_depth: Option<u32>) -> Image {
    let req = RenderRequest {
        integrator: Some(integrator.parse().unwrap()),
        spp: Some(spp),
        time: None,
        seed,
        max_depth,
        ..Default::default()
    };
    render(scene, &req, &AtomicBool::new(false), &|_, _| {})
        .expect("render")
        .image
}

/// A Metropolis render's image without its chains' part (their splats times b over the
/// mutations, per pixel): the Monte Carlo pass alone, for negative controls.
pub fn without_chains(out: &render::run::RenderOutput) -> Image {
    let chains = out.chains.as_ref().expect("the chains ran");
    let scale = chains.info.b * out.image.pixels.len() as f64 / chains.info.mutations.max(1) as f64;
    Image::from_pixels(
        out.image.width,
        out.image.height,
        out.image
            .pixels
            .iter()
            .zip(&chains.splats)
            .map(|(p, c)| {
                let c = render::spectrum::Rgb::new(c[0] as f32, c[1] as f32, c[2] as f32) * scale as f32;
                *p - c
            })
            .collect(),
    )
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

/// Per-block means and standard errors over independent images (`block`×`block`-pixel blocks).
pub fn blocks_of(imgs: &[Image], block: usize) -> (Vec<f64>, Vec<f64>) {
    let per: Vec<Vec<f64>> = imgs
        .iter()
        .map(|i| block_means(i, block).iter().map(|c| c.luminance() as f64).collect())
        .collect();
    let n = per[0].len();
    (0..n)
        .map(|b| mean_se(&per.iter().map(|p| p[b]).collect::<Vec<_>>()))
        .unzip()
}

/// Per-block means and standard errors over independent images (8×8-pixel blocks).
pub fn blocks(imgs: &[Image]) -> (Vec<f64>, Vec<f64>) {
    blocks_of(imgs, 8)
}

/// Whether two sets of independent images agree: image means within 4σ and
/// `block`×`block`-pixel block means within 5σ, σ the combined standard error from the spread
/// over the images of each set. `Ok` holds a one-line account, `Err` the first disagreement.
pub fn agreement(name: &str, a: &[Image], b: &[Image], block: usize) -> Result<String, String> {
    let (ma, sa) = mean_se(&a.iter().map(mean_lum).collect::<Vec<_>>());
    let (mb, sb) = mean_se(&b.iter().map(mean_lum).collect::<Vec<_>>());
    let s = (sa * sa + sb * sb).sqrt();
    if (ma - mb).abs() >= 4.0 * s {
        return Err(format!("{name}: image means {ma} ± {sa} vs {mb} ± {sb}"));
    }
    let (ba, bsa) = blocks_of(a, block);
    let (bb, bsb) = blocks_of(b, block);
    let mut worst = 0.0f64;
    for i in 0..ba.len() {
        let s = (bsa[i] * bsa[i] + bsb[i] * bsb[i]).sqrt();
        let d = (ba[i] - bb[i]).abs();
        let z = if d == 0.0 { 0.0 } else { d / s };
        if z.is_nan() || z >= 5.0 {
            return Err(format!(
                "{name}: block {i}: {} ± {} vs {} ± {}",
                ba[i], bsa[i], bb[i], bsb[i]
            ));
        }
        worst = worst.max(z);
    }
    Ok(format!(
        "{name}: image means {ma:.5} ± {sa:.5} vs {mb:.5} ± {sb:.5} ({:+.2}σ); {} blocks, worst {worst:.2}σ",
        (ma - mb) / s,
        ba.len()
    ))
}

/// Asserts that two sets of independent images agree ([`agreement`] with 8×8-pixel blocks).
pub fn agree(name: &str, a: &[Image], b: &[Image]) {
    match agreement(name, a, b, 8) {
        Ok(account) => eprintln!("{account}"),
        Err(e) => panic!("{e}"),
    }
}

/// The built-in Cornell box at 32×32 with a box filter of radius ½: every sample lands in its
/// own pixel whether it is filtered (camera strategies) or splatted (light tracing), so the
/// integrators estimate exactly the same pixel integrals (with the scene's triangle filter,
/// camera samples are blurred over a pixel more than pbrt-v3's unfiltered splats, which moves
/// block means near high-contrast edges by several percent at this resolution).
pub fn cornell() -> Scene {
    box_filtered_32(CORNELL, "cornell.pbrt")
}

const CORNELL: &str = include_str!("../../../cli/scenes/cornell-box/scene.pbrt");

/// A scene's text at 32×32 with the box filter of [`cornell`].
pub fn box_filtered_32(text: &str, name: &str) -> Scene {
    let mut scene = load_scene_str(
        text,
        std::path::Path::new(name),
        &LoadOptions {
            resolution: Some((32, 32)),
            ..Default::default()
        },
    )
    .unwrap();
    scene.settings.filter = render::film::filter::Filter::box_filter(render::geometry::Vec2::splat(0.5));
    scene
}

/// [`cornell_glass`] through a thin lens (radius 5 cm, focused on the glass sphere): depth of
/// field, where the camera's lens point is a vertex of its own.
pub fn cornell_glass_thin_lens() -> Scene {
    let text = cornell_glass_text().replace(
        "Camera \"perspective\" \"float fov\" [ 19.500000 ]",
        "Camera \"perspective\" \"float fov\" [ 19.500000 ] \"float lensradius\" [ 0.05 ] \"float focaldistance\" [ 6.4 ]",
    );
    assert!(text.contains("lensradius"));
    box_filtered_32(&text, "cornell-glass-thin-lens.pbrt")
}

/// [`cornell`] with a glass sphere on the short box and a mirror sphere on the floor: paths
/// with delta vertices (caustics, reflections, refraction chains) in a small scene.
pub fn cornell_glass() -> Scene {
    box_filtered_32(&cornell_glass_text(), "cornell-glass.pbrt")
}

fn cornell_glass_text() -> String {
    CORNELL.replace(
        "WorldEnd",
        "AttributeBegin Material \"glass\" \"float index\" 1.5 Translate 0.33 0.85 0.37 Shape \"sphere\" \"float radius\" 0.25 AttributeEnd
         AttributeBegin Material \"mirror\" Translate -0.55 0.25 0.45 Shape \"sphere\" \"float radius\" 0.25 AttributeEnd
         WorldEnd",
    )
}

/// Lit by the sky alone: a diffuse ground, a diffuse ball and a glass ball under a uniform
/// `infinite` light, so that most paths end at a light at infinity, whose x₀ the paths' measure
/// takes as a direction.
pub const SKY: &str = r#"LookAt 0 3 -6  0 0.5 0  0 1 0
Camera "perspective" "float fov" [40]
Sampler "random" "integer pixelsamples" [16]
WorldBegin
LightSource "infinite" "rgb L" [1 1 1]
Material "matte" "rgb Kd" [0.5 0.5 0.5]
Shape "trianglemesh" "integer indices" [0 1 2 0 2 3] "point P" [-5 0 -5 5 0 -5 5 0 5 -5 0 5]
AttributeBegin
  Translate 0 1 0
  Material "glass"
  Shape "sphere" "float radius" [0.8]
AttributeEnd
AttributeBegin
  Translate 1.5 0.5 0.5
  Shape "sphere" "float radius" [0.5]
AttributeEnd
WorldEnd
"#;

/// [`SKY`] with a sun: a distant light from high on the left, whose caustic through the glass
/// ball (L S S D E) BDPT makes by light tracing alone.
pub fn sun_scene() -> Scene {
    let text = SKY.replace(
        "LightSource \"infinite\" \"rgb L\" [1 1 1]",
        "LightSource \"infinite\" \"rgb L\" [0.1 0.1 0.1]\nLightSource \"distant\" \"point from\" [-2 5 -1] \"point to\" [0 0 0] \"rgb L\" [4 4 4]",
    );
    assert!(text.contains("distant"));
    box_filtered_32(&text, "sun.pbrt")
}
