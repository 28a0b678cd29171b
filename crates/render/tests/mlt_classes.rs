//! Veach's MLT on the classes of light transport it exists for (issue 15), on the in-repo
//! scenes of `scenes/caustics/`: caustics from a spot light (a), a point light (b) and a tiny
//! area light (c) through closed glass solids, a caustic seen in a mirror (d, paths
//! L S⁺ D S⁺ E), and the caustics of a sun, a distant light (f). Each is rendered at 32×24 with the scenes' box filter of radius ½ (so that
//! BDPT's filtered camera samples and the chains' unfiltered splats estimate the same pixel
//! integrals) and maxdepth 8 by MLT, in two-stage mode and with plain f*, and compared with
//! BDPT references at the same settings: 4 independent runs of 8192 spp each, stored in
//! `scenes/caustics/reference/` (`make.sh` there renders them). BDPT at a test's budget is too
//! noisy for a 1% check on scenes c and d: their brightest paths (a 4 mm light seen through
//! glass) are found by its s = 0 strategy alone, and 8 runs of 256 spp differed by 5–7%.
//!
//! Error bars: 8 independent MLT runs (each with its own bootstrap, b and chains) against the 4
//! reference runs: image means within 4 and 8×8-pixel block means within 5 combined standard
//! errors ([`common::agreement`]), and the image means within 1% (or 4 combined standard
//! errors where those are larger). Negative control on the same renders: the MLT images with b
//! × 1.05 (or 1 + 8 standard errors) must fail.
//!
//! On the main of 2026-12-21 (before paths from point and spot lights could be chain states,
//! their share of b went to other paths) the spot and point scenes' MLT image means were 0.78
//! and 0.86 of BDPT's, with caustic blocks at 0.2.
//!
//! Stuck chains: one long-chain run per scene (64 chains of 12 000 steps each) must spend
//! less than 2% of its steps in runs of 1000 or more rejections.

use crate::common;
use common::*;
use render::film::image::Image;
use render::run::{render, RenderOutput, RenderRequest};
use render::scene::Scene;

use std::sync::atomic::AtomicBool;

const RUNS: u64 = 8;
const MAX_DEPTH: u32 = 8;

fn mlt(scene: &Scene, seed: u64, two_stage: bool, mpp: u64, chains: usize) -> RenderOutput {
    let req = RenderRequest {
        integrator: Some("mlt".parse().unwrap()),
        seed,
        max_depth: Some(MAX_DEPTH),
        mpp: Some(mpp),
        bootstrap: Some(20_000),
        chains: Some(chains),
        two_stage: Some(two_stage),
        ..Default::default()
    };
    render(scene, &req, &AtomicBool::new(false), &|_, _| {}).expect("render")
}

/// The 4 BDPT reference runs of a class scene.
fn references(name: &str) -> Vec<Image> {
    (1..=4)
        .map(|k| {
            let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join(format!("../../scenes/caustics/reference/{name}-32x24-d8-{k}.pfm"));
            render::film::io::read_image(&path).expect("reference image")
        })
        .collect()
}

/// The image means of `runs` and of the references `refs` within 1%, unless the runs' own noise
/// is larger (scene d: its L S⁺ D S⁺ E paths are made by BDPT's s = 0 strategy alone, and
/// MLT's b comes from BDPT samples too), then 4 combined standard errors; a failure goes to
/// `failures`. Returns the combined standard error relative to the references' mean.
fn means_within(label: &str, runs: &[Image], refs: &[Image], failures: &mut Vec<String>) -> f64 {
    let (m, sm) = mean_se(&runs.iter().map(mean_lum).collect::<Vec<_>>());
    let (b, sb) = mean_se(&refs.iter().map(mean_lum).collect::<Vec<_>>());
    let relative_se = (sm * sm + sb * sb).sqrt() / b;
    let tolerance = 0.01f64.max(4.0 * relative_se);
    if (m / b - 1.0).abs() > tolerance {
        failures.push(format!(
            "{label}: image means {m:.5} vs {b:.5}, ratio {:.4} (tolerance {tolerance:.4})",
            m / b
        ));
    }
    relative_se
}

fn check(name: &str, mpp: u64) {
    let scene = class_scene(name);
    let bd = references(name);
    let mut failures = Vec::new();
    for two_stage in [true, false] {
        let label = format!(
            "{name} mlt ({}) vs bdpt",
            if two_stage { "two-stage" } else { "plain f*" }
        );
        let ml: Vec<Image> = (0..RUNS)
            .map(|k| mlt(&scene, 700 + k, two_stage, mpp, 1024).image)
            .collect();
        let (mb, mbs) = blocks_of(&ml, 8);
        let (rb, rbs) = blocks_of(&bd, 8);
        let z: Vec<String> = (0..mb.len())
            .map(|i| {
                format!(
                    "{:+.1}",
                    (mb[i] - rb[i]) / (mbs[i].powi(2) + rbs[i].powi(2)).sqrt().max(1e-12)
                )
            })
            .collect();
        eprintln!("{label}: block z-scores {}", z.join(" "));
        match agreement(&label, &ml, &bd, 8) {
            Ok(account) => eprintln!("{account}"),
            Err(e) => failures.push(e),
        }
        let relative_se = means_within(&label, &ml, &bd, &mut failures);
        // (5%, or 8 standard errors where the runs are noisier.)
        let misscale = 0.05f64.max(8.0 * relative_se);
        let wrong: Vec<Image> = ml.iter().map(|i| i.scaled(1.0 + misscale as f32)).collect();
        assert!(
            agreement(&format!("{label}, b × {}", 1.0 + misscale), &wrong, &bd, 8).is_err(),
            "{label}: an error of {misscale:.3} in b went unnoticed"
        );
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn mlt_agrees_with_bdpt_on_caustics_from_a_spot_light() {
    check("spot", 1500);
}

#[test]
fn mlt_agrees_with_bdpt_on_caustics_from_a_point_light() {
    check("point", 1500);
}

/// A distant light's x₀ is its direction (`FullPath::place_distant_light`); before 2026-12-25
/// `mlt` refused such scenes, and BDPT's own MIS lost the sun beside a sky.
#[test]
fn mlt_agrees_with_bdpt_on_caustics_from_the_sun() {
    check("sun", 1500);
}

/// Selective MLT (`--selective`): the chains take the paths whose BDPT value c(x̄) exceeds τ,
/// the BDPT pass every other path, b and the seeds come from the pass. κ = 0.05 puts τ at
/// 0.05 × 16 spp × the image's mean, which gives the chains about a third of the light on these
/// scenes, so that a wrong split (a path counted by both sides or by neither) or a wrong b
/// shows. The same error bars as [`check`]: 8 runs against the 4 references, block means
/// within 5 and the image mean within 4 combined standard errors (and 1%). Negative
/// controls: the pass alone (the image without the chains' part) and the image × (1 ± 5%)
/// must fail. Every seed drawn from the pass must be a chain state (the two sides of the
/// split ask the same function of the path).
fn check_selective(name: &str) {
    let scene = class_scene(name);
    let bd = references(name);
    let label = format!("{name} selective mlt vs bdpt");
    let (mut images, mut passes, mut shares) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..RUNS {
        let req = RenderRequest {
            integrator: Some("mlt".parse().unwrap()),
            seed: 900 + k,
            max_depth: Some(MAX_DEPTH),
            mpp: Some(1500),
            chains: Some(1024),
            selective: Some(0.05),
            ..Default::default()
        };
        let out = render(&scene, &req, &AtomicBool::new(false), &|_, _| {}).expect("render");
        let st = &out.integrator_stats;
        assert_eq!(
            st["seed_failures"].as_u64(),
            Some(0),
            "{label}: seeds that are no chain state"
        );
        shares.push(out.chains.as_ref().expect("the chains ran").info.b / mean_lum(&out.image));
        passes.push(without_chains(&out));
        images.push(out.image);
    }
    let share = shares.iter().sum::<f64>() / shares.len() as f64;
    eprintln!("{label}: the chains' share of the image {share:.3}");
    assert!(
        share > 0.1 && share < 0.9,
        "{label}: the chains hold {share:.3} of the image"
    );
    let mut failures = Vec::new();
    match agreement(&label, &images, &bd, 8) {
        Ok(account) => eprintln!("{account}"),
        Err(e) => failures.push(e),
    }
    means_within(&label, &images, &bd, &mut failures);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert!(
        agreement(&format!("{label}, the pass alone"), &passes, &bd, 8).is_err(),
        "{label}: the image without the chains' part went unnoticed"
    );
    for f in [0.95f32, 1.05] {
        let wrong: Vec<Image> = images.iter().map(|i| i.scaled(f)).collect();
        assert!(
            agreement(&format!("{label} × {f}"), &wrong, &bd, 8).is_err(),
            "{label}: an error of {f} went unnoticed"
        );
    }
}

/// Selective MLT whose time budget ends before its chains can run (here before anything
/// could: 1 ms): the pass still takes one sample per pixel, as a sample integrator's render
/// does, and the chains' part of the image is the pass's own estimate of the paths it left to
/// them. So the image is the pass's plus b of luminance on average (exactly: the pass's
/// estimates are what b sums). Before this, the image came back black with exit status 0.
#[test]
fn selective_mlt_without_time_for_its_chains_keeps_the_pass_estimate_of_their_part() {
    let scene = class_scene("spot");
    let req = RenderRequest {
        integrator: Some("mlt".parse().unwrap()),
        seed: 7,
        max_depth: Some(MAX_DEPTH),
        time: Some(1e-3),
        chains: Some(256),
        selective: Some(0.05),
        ..Default::default()
    };
    let out = render(&scene, &req, &AtomicBool::new(false), &|_, _| {}).expect("render");
    let st = &out.integrator_stats;
    assert_eq!(st["total_mutations"].as_u64(), Some(0), "the chains ran");
    let why = out.stats.chains_not_started.clone().unwrap_or_default();
    assert!(why.contains("Monte Carlo pass's"), "the warning: {why:?}");
    let spp = out.samples.expect("the pass's samples").done;
    assert!(spp >= 1, "the pass took no sample");
    let pass = out.film.image(1.0 / spp as f64);
    let b = st["b"].as_f64().unwrap_or(0.0);
    assert!(b > 0.0, "the pass left no path to the chains: b = {b}");
    let chains_part = mean_lum(&out.image) - mean_lum(&pass);
    assert!(
        mean_lum(&pass) > 0.0 && (chains_part - b).abs() <= 1e-3 * b,
        "the image holds {chains_part} of luminance beside the pass's {}, b = {b}",
        mean_lum(&pass)
    );
}

/// Plain MLT with a time budget gives its Monte Carlo pass (direct light, glints) a quarter of
/// it only where the pass's paths hold at least 10% of the light, less in proportion below,
/// and at least one sample per pixel. Class scene (e) lamp without its dim environment: the
/// point light is inside glass, so no path of at most two edges carries light and none is seen
/// through the glass; the pass's share of the light is exactly 0, and it renders one pass. Before,
/// it rendered for a quarter of the budget an image of nothing (on veach-ajar, whose direct
/// light is 0.5% of the image, that quarter's return to the chains lowered relMSE by 17–22% at
/// 60 s, bench/README.md). Control: on the spot scene the pass holds the floor's direct light
/// and keeps its quarter.
#[test]
fn plain_mlt_gives_its_monte_carlo_pass_time_for_the_light_it_holds() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/caustics/lamp.pbrt");
    let text = std::fs::read_to_string(path).expect("lamp.pbrt");
    let dark: Vec<&str> = text.lines().filter(|l| !l.contains("\"infinite\"")).collect();
    assert!(
        dark.len() < text.lines().count(),
        "lamp.pbrt has no environment to remove"
    );
    let dark = dark.join("\n").replace("[ 128 ]", "[ 32 ]").replace("[ 96 ]", "[ 24 ]");
    let req = |seed, time| RenderRequest {
        integrator: Some("mlt".parse().unwrap()),
        seed,
        max_depth: Some(MAX_DEPTH),
        // (3 s and a small bootstrap: with 1 s, under the test suite's load on 2 cores the
        // bootstrap and the pass took the whole budget twice, and no chain ran. 6 s for the
        // control: its pass's quarter counts from the render's start, the pilot's estimates
        // included, and under that load a quarter of 3 s held one pass only, twice.)
        time: Some(time),
        chains: Some(256),
        bootstrap: Some(20_000),
        ..Default::default()
    };
    let out = render(
        &scene_from_str(&dark),
        &req(3, 3.0),
        &AtomicBool::new(false),
        &|_, _| {},
    )
    .expect("render");
    let st = &out.integrator_stats;
    assert_eq!(st["monte_carlo_light_share"].as_f64(), Some(0.0), "{st}");
    assert_eq!(st["monte_carlo_time_share"].as_f64(), Some(0.0));
    assert_eq!(
        out.samples.expect("the pass's samples").done,
        1,
        "the pass took more than one pass"
    );
    assert!(st["total_mutations"].as_u64().unwrap_or(0) > 0 && mean_lum(&out.image) > 0.0);
    let out = render(&class_scene("spot"), &req(4, 6.0), &AtomicBool::new(false), &|_, _| {}).expect("render");
    let st = &out.integrator_stats;
    let share = st["monte_carlo_light_share"].as_f64().unwrap_or(0.0);
    assert!(
        share > 0.1 && share < 1.0,
        "the spot scene's pass holds {share} of the light"
    );
    assert_eq!(st["monte_carlo_time_share"].as_f64(), Some(0.25));
    assert!(out.samples.expect("the pass's samples").done > 1);
}

#[test]
fn selective_mlt_agrees_with_bdpt_on_caustics_from_a_spot_light() {
    check_selective("spot");
}

#[test]
fn selective_mlt_agrees_with_bdpt_on_caustics_from_a_point_light() {
    check_selective("point");
}

// Ignored until these two have a converged reference: their 4 mm light is seen through glass
// and in the mirror by paths that only BDPT's s = 0 strategy makes, so at 32×24 the 4 reference
// runs of 8192 spp differ by 0.6% (c) and 1.9% (d) in their means and by 5–40% in single blocks,
// a path tracer at 16384 spp differs from them by 5% (d), and MLT's b, from BDPT samples, has the
// same heavy tail (d: b's standard error 2.7% with 20 000 candidates, 8% with 400 000). MLT came
// out 3% (c) and 2% (d) darker than these references, with single blocks of d at 0.6–0.7.
#[test]
#[ignore]
fn mlt_agrees_with_bdpt_on_caustics_from_a_tiny_area_light() {
    check("tiny-area", 1500);
}

#[test]
#[ignore]
fn mlt_agrees_with_bdpt_on_a_caustic_seen_in_a_mirror() {
    check("mirrored", 1500);
}

#[test]
fn chains_do_not_stand_still_on_the_class_scenes() {
    for name in ["spot", "point", "tiny-area", "mirrored", "sun"] {
        let scene = class_scene(name);
        // 64 chains × 12 000 steps: 768 pixels × 1000 mutations per pixel.
        let out = mlt(&scene, 11, true, 1000, 64);
        let stuck = &out.integrator_stats["stuck"];
        let share = stuck["share_in_long_runs"].as_f64().expect("stuck share in the stats");
        eprintln!(
            "{name}: longest run {} steps, {:.3}% of the steps in runs ≥ 1000; worst chains {}",
            stuck["longest_run"],
            100.0 * share,
            stuck["worst_chains"]
        );
        assert!(
            share < 0.02,
            "{name}: {:.1}% of the chains' steps in runs of ≥ 1000 rejections",
            100.0 * share
        );
    }
}

/// A glass pane 1e-4 thick between a sphere light and a matte floor, seen obliquely through the
/// pane: its paths L S S D S S E cross the pane's two faces on edges as short as 1e-4, where a
/// direction taken from the vertices' positions differs from the traced one by up to the ray
/// offset (8e-6 here) over the edge's length, 0.03 rad and more at these angles. A tolerance of
/// a fixed cosine (0.9999, 0.014 rad) made such traced paths fail their own evaluation: on the
/// main of 2026-12-22 this scene's start-up lost 510 of its 512 chain seeds (coffee's glass pot,
/// whose walls are 2–3e-5 apart, 57 of 4096).
const THIN_PANE: &str = r#"
LookAt 0 -3 1.2  0 0 0  0 0 1
Camera "perspective" "float fov" [ 40 ]
Film "image" "integer xresolution" [ 32 ] "integer yresolution" [ 24 ]
Sampler "random" "integer pixelsamples" [ 4 ]
WorldBegin
AttributeBegin
  AreaLightSource "diffuse" "rgb L" [ 30 30 30 ]
  Translate 0.3 0.2 2
  Shape "sphere" "float radius" [ 0.15 ]
AttributeEnd
Material "matte" "rgb Kd" [ 0.5 0.5 0.5 ]
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point P" [ -4 -4 0 4 -4 0 4 4 0 -4 4 0 ]
Material "glass" "float index" [ 1.5 ]
# A closed box 3 × 3 × 1e-4 at z = 0.5.
Shape "trianglemesh" "integer indices" [ 0 2 1 0 3 2  4 5 6 4 6 7  0 1 5 0 5 4  1 2 6 1 6 5  2 3 7 2 7 6  3 0 4 3 4 7 ]
  "point P" [ -1.5 -1.5 0.5  1.5 -1.5 0.5  1.5 1.5 0.5  -1.5 1.5 0.5
              -1.5 -1.5 0.5001  1.5 -1.5 0.5001  1.5 1.5 0.5001  -1.5 1.5 0.5001 ]
"#;

#[test]
fn paths_through_thin_glass_are_chain_states() {
    let scene = scene_from_str(THIN_PANE);
    let req = RenderRequest {
        integrator: Some("mlt".parse().unwrap()),
        seed: 3,
        max_depth: Some(MAX_DEPTH),
        mpp: Some(1),
        bootstrap: Some(20_000),
        chains: Some(512),
        two_stage: Some(false),
        ..Default::default()
    };
    let out = render(&scene, &req, &AtomicBool::new(false), &|_, _| {}).expect("render");
    let failures = out.integrator_stats["seed_failures"]
        .as_u64()
        .expect("seed_failures in the stats");
    let classes: Vec<String> = out.integrator_stats["path_classes"]
        .as_array()
        .expect("path_classes")
        .iter()
        .take(4)
        .map(|c| c["signature"].as_str().unwrap_or("?").to_string())
        .collect();
    println!("thin pane: {failures} of 512 seeds failed; classes {classes:?}");
    assert_eq!(
        failures, 0,
        "traced paths through the thin pane failed their own evaluation"
    );
    // The scene is what it claims: the chains stand on paths through the pane.
    assert!(
        classes.iter().any(|c| c.contains("SS")),
        "no paths through the pane: {classes:?}"
    );
}

/// Glints: a sphere light out of view and one behind a glass ball, seen in a mirror ball and in
/// and through the glass ball
/// over a dark matte floor (paths L S E, L S S E, L S S S E …). A path whose interior vertices are
/// all delta is made by BDPT's s = 0 strategy alone, so a chain on one leaves its class only by
/// hitting the light anew; such paths are the Monte Carlo pass's (`specular_in_monte_carlo`).
const GLINTS: &str = r#"
LookAt 0 -4 1.2  0 0 0.5  0 0 1
Camera "perspective" "float fov" [ 35 ]
Film "image" "integer xresolution" [ 32 ] "integer yresolution" [ 24 ]
Sampler "random" "integer pixelsamples" [ 4 ]
PixelFilter "box" "float xwidth" [ 0.5 ] "float ywidth" [ 0.5 ]
WorldBegin
AttributeBegin
  AreaLightSource "diffuse" "rgb L" [ 40 40 40 ]
  Translate -0.8 -1.5 2.2
  Shape "sphere" "float radius" [ 0.25 ]
AttributeEnd
AttributeBegin
  # Hidden from the camera behind the glass ball, seen through it.
  AreaLightSource "diffuse" "rgb L" [ 20 20 20 ]
  Translate 0.8 1.5 0.3
  Shape "sphere" "float radius" [ 0.2 ]
AttributeEnd
Material "matte" "rgb Kd" [ 0.1 0.1 0.1 ]
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point P" [ -6 -6 0 6 -6 0 6 6 0 -6 6 0 ]
AttributeBegin
  Material "glass" "float index" [ 1.5 ]
  Translate 0.55 0 0.5
  Shape "sphere" "float radius" [ 0.5 ]
AttributeEnd
AttributeBegin
  Material "mirror" "rgb Kr" [ 0.9 0.9 0.9 ]
  Translate -0.6 0 0.5
  Shape "sphere" "float radius" [ 0.5 ]
AttributeEnd
"#;

/// The share of the chains' steps on L S⁺ E paths (the share of ∫f* with plain f*).
fn specular_share(out: &RenderOutput) -> f64 {
    out.integrator_stats["path_classes"]
        .as_array()
        .expect("path_classes")
        .iter()
        .filter(|c| {
            let s = c["signature"].as_str().unwrap_or("");
            s.len() > 3 && s.starts_with('L') && s.ends_with('E') && s[1..s.len() - 1].bytes().all(|b| b == b'S')
        })
        .map(|c| c["share"].as_f64().unwrap_or(0.0))
        .sum()
}

#[test]
fn glints_are_rendered_by_the_monte_carlo_pass_and_agree_with_the_path_tracer() {
    let scene = scene_from_str(GLINTS);
    let request = |seed: u64, direct_spp: Option<u32>| RenderRequest {
        integrator: Some("mlt".parse().unwrap()),
        seed,
        max_depth: Some(MAX_DEPTH),
        mpp: Some(512),
        bootstrap: Some(50_000),
        // 64 chains: the Monte Carlo pass takes a light whose radiance over the image's mean
        // is below 16 spp × 768 pixels / 64 chains = 192 (these: about 100 and 50).
        chains: Some(64),
        two_stage: Some(false),
        direct_spp,
        ..Default::default()
    };
    let run = |req: &RenderRequest| render(&scene, req, &AtomicBool::new(false), &|_, _| {}).expect("render");
    // With everything in the chains (plain f*: their steps share out ∫f*), the share of the
    // image in glints of k ≥ 3 edges (L S E, the mirror's single bounce, is the depth-1 pass's
    // in any case).
    let all_chains = run(&request(5, Some(0)));
    let share = specular_share(&all_chains);
    // With the Monte Carlo pass, no chain stands on such a path.
    let split = run(&request(5, None));
    let left = specular_share(&split);
    println!(
        "glints: L S+ E is {:.1}% of the chains' steps without the Monte Carlo pass, {left} with it",
        100.0 * share
    );
    assert_eq!(left, 0.0, "chains stood on L S+ E paths");
    // 8 MLT runs against 8 path-tracer runs (error bars as in `check`).
    // (256 spp for the Monte Carlo pass: with its default 16 the direct light's noise would
    // hide the glints.)
    let ml: Vec<Image> = (0..RUNS).map(|k| run(&request(900 + k, Some(256))).image).collect();
    let pt: Vec<Image> = (0..RUNS)
        .map(|k| render_image(&scene, "path", 256, 40 + k, Some(MAX_DEPTH)))
        .collect();
    let account = agreement("glints mlt vs path", &ml, &pt, 8).unwrap_or_else(|e| panic!("{e}"));
    println!("{account}");
    // The test can see the glints (k ≥ 3): without them the image means would differ by more
    // than the 4 standard errors the agreement allows.
    let (m, sm) = mean_se(&ml.iter().map(mean_lum).collect::<Vec<_>>());
    let (_, sp) = mean_se(&pt.iter().map(mean_lum).collect::<Vec<_>>());
    let glints = share * mean_lum(&all_chains.image);
    assert!(
        glints > 4.0 * (sm * sm + sp * sp).sqrt() && share > 0.02,
        "the glints ({glints:.4} of {m:.4}) are within the test's noise ({sm:.2e}, {sp:.2e})"
    );
}

/// The rule of `MonteCarloLights`: on scene (c) at its own 128×96 and 16 spp with 4096 chains
/// (L/L̄ < 16 · 12 288 / 4096 = 48), the 4 mm light (16 000, about 10⁵ times the image's mean of
/// 0.18) stays with the chains and the dim sky (0.02) goes to the Monte Carlo pass; with 64
/// chains (limit 3 072) the light still stays, and with an image mean of 1 000 it goes.
#[test]
fn the_monte_carlo_pass_takes_the_glints_of_dim_lights_only() {
    use render::integrators::mlt::state::MonteCarloLights;
    let scene = class_scene("tiny-area");
    let area = scene
        .lights
        .iter()
        .position(|l| l.peak_radiance() > 1000.0)
        .expect("the tiny light");
    let escaped = scene.lights.len();
    let owned = |mean: f64, chains: f64| MonteCarloLights::choose(&scene, mean, 16.0, 12_288.0, chains).owned;
    let o = owned(0.18, 4096.0);
    assert!(!o[area] && o[escaped], "{o:?}");
    assert!(!owned(0.18, 64.0)[area]);
    assert!(owned(1000.0, 4096.0)[area]);
    // One entry per light, and one for escaped rays.
    assert_eq!(o.len(), scene.lights.len() + 1);
}
