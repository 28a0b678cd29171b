//! Veach's MLT, PSSMLT and MMLT agree with BDPT on each of the four shared scenes, at a reduced
//! film resolution (the same view: pbrt-v3's fov is on the shorter axis and the aspect ratio is
//! kept) with a box filter of radius ½, so that BDPT's filtered camera samples and the chains'
//! unfiltered splats estimate the same pixel integrals (as [`common::cornell`] does), and a
//! capped maximum depth (the same for all three integrators) to keep the test cheap.
//!
//! Error bars: K independent runs per integrator (each Metropolis run has its own bootstrap,
//! b and chains, so runs are independent and the spread over runs includes b's error), image
//! means within 4 and 16×16-pixel block means within 5 combined standard errors
//! ([`common::agreement`]). The blocks are coarse so that each averages over many chains'
//! time and is nearly normal with K = 8. BDPT itself is checked against pbrt-v3's references
//! in `reference_scenes.rs`.
//!
//! Negative control, on the same renders (no extra cost): the Metropolis images with b
//! mis-scaled by `1 + misscale` (5%; 10% on veach-mis, whose
//! chains' b is noisier, see there) (a wrong normalisation, or a strategy lost) must fail the same
//! check, so the check is not vacuous at these budgets.
//!
//! Each perturbation is also paired with the bidirectional mutation alone (weights 0.3 and 0.7,
//! the other mutations off), on the scenes whose paths it suits: the pairing's 8 runs must agree
//! with BDPT in the same way, and the perturbation must have been accepted often enough
//! ([`Setup::pairings`]) for the check to say something about it.
//!
//! Veach's MLT runs in its default two-stage mode here; plain f* is tested on the in-repo
//! Cornell boxes (`integrator_mlt.rs`).
//!
//! Skipped when ../shared is absent.

use crate::common;
use common::*;
use render::film::filter::Filter;
use render::film::image::Image;
use render::geometry::Vec2;
use render::run::{render, RenderOutput, RenderRequest};
use render::scene::Scene;
use std::sync::atomic::AtomicBool;

/// Independent runs per integrator.
const RUNS: u64 = 8;
/// Block size of the block-mean check, pixels.
const BLOCK: usize = 16;

/// How one scene is tested.
struct Setup {
    name: &'static str,
    resolution: (u32, u32),
    /// Crop window `[x0, x1, y0, y1]` (NDC), if not the whole film.
    crop: Option<[f32; 4]>,
    max_depth: u32,
    bdpt_spp: u32,
    pssmlt_mpp: u64,
    mmlt_mpp: u64,
    /// Veach MLT's mutations per pixel (its direct lighting by its Monte Carlo pass, 16 spp).
    mlt_mpp: u64,
    /// Bootstrap candidates of PSSMLT and of MMLT (per depth). PSSMLT's image mean is b
    /// exactly (every mutation records luminance weight 1) and MMLT's b comes from its
    /// bootstrap alone, so the bootstrap sets how small a mis-scaling the mean check sees.
    bootstrap: (usize, usize),
    chains: usize,
    /// The relative mis-scaling of b the negative control must detect.
    misscale: f32,
    /// Perturbations tested paired with the bidirectional mutation alone, each with the fewest
    /// acceptances (summed over the runs) that exercise it: the caustic and multi-chain
    /// perturbations suit only the rare paths through glass seen via a diffuse vertex. The
    /// minimums are about a quarter of what 8 runs accepted (veach-ajar: caustic 1 606,
    /// multi-chain 427; veach-bidir: 15 667 and 2 615), so on veach-ajar those two pairings are
    /// weak checks: almost all their mutations are bidirectional.
    pairings: &'static [(&'static str, u64)],
}

/// The mutation weights of `perturbation` paired with the bidirectional mutation.
fn paired_with_bidirectional(perturbation: &str) -> String {
    let mut w: Vec<String> = [
        "lens_subpath",
        "lens_perturbation",
        "caustic_perturbation",
        "multi_chain_perturbation",
    ]
    .iter()
    .map(|m| format!("{m}={}", if *m == perturbation { 0.7 } else { 0.0 }))
    .collect();
    w.insert(0, "bidirectional=0.3".into());
    w.join(",")
}

fn chain_render(scene: &Scene, s: &Setup, integrator: &str, mpp: u64, bootstrap: usize, seed: u64) -> Image {
    chain_output(scene, s, integrator, mpp, bootstrap, seed, None).image
}

fn chain_output(
    scene: &Scene,
    s: &Setup,
    integrator: &str,
    mpp: u64,
    bootstrap: usize,
    seed: u64,
    mutations: Option<String>,
) -> RenderOutput {
    let req = RenderRequest {
        integrator: Some(integrator.parse().unwrap()),
        seed,
        max_depth: Some(s.max_depth),
        mpp: Some(mpp),
        bootstrap: Some(bootstrap),
        chains: Some(s.chains),
        mutations,
        ..Default::default()
    };
    render(scene, &req, &AtomicBool::new(false), &|_, _| {}).expect("render")
}

fn check(s: Setup) {
    let Some(shared) = shared_dir(&format!("mlt/pssmlt/mmlt on {}", s.name)) else {
        return;
    };
    let mut scene = shared_scene(&shared, s.name, Some(s.resolution));
    scene.settings.filter = Filter::box_filter(Vec2::splat(0.5));
    if let Some(c) = s.crop {
        scene.settings.crop_window = c;
    }
    let bd: Vec<Image> = (0..RUNS)
        .map(|k| render_image(&scene, "bdpt", s.bdpt_spp, 100 + k, Some(s.max_depth)))
        .collect();
    let ps: Vec<Image> = (0..RUNS)
        .map(|k| chain_render(&scene, &s, "pssmlt", s.pssmlt_mpp, s.bootstrap.0, 300 + k))
        .collect();
    let mm: Vec<Image> = (0..RUNS)
        .map(|k| chain_render(&scene, &s, "mmlt", s.mmlt_mpp, s.bootstrap.1, 500 + k))
        .collect();
    let ml: Vec<Image> = (0..RUNS)
        .map(|k| chain_render(&scene, &s, "mlt", s.mlt_mpp, s.bootstrap.0, 700 + k))
        .collect();
    let mut failures = Vec::new();
    for (label, imgs) in [("pssmlt", &ps), ("mmlt", &mm), ("mlt", &ml)] {
        match agreement(&format!("{} {label} vs bdpt", s.name), imgs, &bd, BLOCK) {
            Ok(account) => eprintln!("{account}"),
            Err(e) => failures.push(e),
        }
        let wrong: Vec<Image> = imgs.iter().map(|i| i.scaled(1.0 + s.misscale)).collect();
        let name = format!("{} {label} with b × {} vs bdpt", s.name, 1.0 + s.misscale);
        match agreement(&name, &wrong, &bd, BLOCK) {
            Ok(account) => failures.push(format!("negative control passed: {account}")),
            Err(e) => eprintln!("negative control fails as it should: {e}"),
        }
    }
    for &(perturbation, least) in s.pairings {
        let mut accepted = 0;
        let imgs: Vec<Image> = (0..RUNS)
            .map(|k| {
                let mutations = Some(paired_with_bidirectional(perturbation));
                let out = chain_output(&scene, &s, "mlt", s.mlt_mpp, s.bootstrap.0, 900 + k, mutations);
                accepted += out.integrator_stats["mutations"][perturbation]["accepted"]
                    .as_u64()
                    .unwrap_or(0);
                out.image
            })
            .collect();
        let name = format!("{} mlt (bidirectional + {perturbation}) vs bdpt", s.name);
        match agreement(&name, &imgs, &bd, BLOCK) {
            Ok(account) => eprintln!("{account}; {perturbation} accepted {accepted} times"),
            Err(e) => failures.push(e),
        }
        if accepted < least {
            failures.push(format!(
                "{name}: {perturbation} accepted only {accepted} times (< {least})"
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn cornell_box() {
    check(Setup {
        name: "cornell-box",
        resolution: (64, 64),
        crop: None,
        max_depth: 5,
        bdpt_spp: 16,
        pssmlt_mpp: 16,
        mmlt_mpp: 64,
        mlt_mpp: 64,
        bootstrap: (20000, 20000),
        chains: 1024,
        misscale: 0.05,
        pairings: &[("lens_subpath", 50_000), ("lens_perturbation", 200_000)],
    });
}

/// The crop keeps the lower half of the image (the three rougher plates and the floor): above
/// it the sphere lights are seen directly, and the smoothest plate (roughness 0.01) mirrors
/// them, and the smallest light and its mirror image cover about 1e-4 of the film. The
/// uniform film positions of the chains' bootstrap and large steps hit them a few times per
/// run, so b and those blocks are heavy-tailed at any affordable budget (8 runs are mostly
/// low, now and then very high: with the full film, 8-run means came out 5–15% low at
/// 5–6σ by the runs' own spread, and BDPT's own blocks there are bimodal at 8 spp).
#[test]
fn veach_mis() {
    check(Setup {
        name: "veach-mis",
        resolution: (128, 72),
        crop: Some([0.0, 1.0, 0.5, 1.0]),
        max_depth: 3,
        bdpt_spp: 16,
        pssmlt_mpp: 16,
        mmlt_mpp: 64,
        mlt_mpp: 64,
        bootstrap: (60000, 60000),
        chains: 1024,
        misscale: 0.10,
        pairings: &[("lens_subpath", 10_000), ("lens_perturbation", 200_000)],
    });
}

#[test]
fn veach_ajar() {
    check(Setup {
        name: "veach-ajar",
        resolution: (96, 54),
        crop: None,
        max_depth: 6,
        bdpt_spp: 16,
        pssmlt_mpp: 16,
        mmlt_mpp: 32,
        mlt_mpp: 64,
        bootstrap: (20000, 80000),
        chains: 1024,
        misscale: 0.05,
        pairings: &[
            ("lens_subpath", 100_000),
            ("lens_perturbation", 300_000),
            ("caustic_perturbation", 400),
            ("multi_chain_perturbation", 100),
        ],
    });
}

#[test]
fn veach_bidir() {
    check(Setup {
        name: "veach-bidir",
        resolution: (64, 64),
        crop: None,
        max_depth: 7,
        bdpt_spp: 8,
        pssmlt_mpp: 8,
        mmlt_mpp: 32,
        mlt_mpp: 64,
        bootstrap: (10000, 10000),
        chains: 1024,
        misscale: 0.05,
        pairings: &[
            ("lens_subpath", 100_000),
            ("lens_perturbation", 250_000),
            ("caustic_perturbation", 4_000),
            ("multi_chain_perturbation", 600),
        ],
    });
}
