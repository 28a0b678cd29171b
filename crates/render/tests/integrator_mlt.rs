//! Veach's path-space MLT: its image agrees with BDPT's (with all mutations, and with each
//! mutation paired with the bidirectional one), a wrong acceptance ratio is caught, the
//! bidirectional mutation's T matches a brute-force enumeration of every deletion/addition that
//! maps x̄ to ȳ, the lens perturbation draws its offsets and the caustic/multi-chain
//! perturbations their direction turns from the densities they report (χ²), and a
//! scene without light gives a black image and a message.
//!
//! Error bars: K independent MLT renders (different seeds: different bootstraps and chains)
//! against K independent BDPT renders, compared as in `integrator_agreement` (image mean within
//! 4σ, 8×8 block means within 5σ, σ from the spread over the runs). The image mean of an MLT
//! render is b (plus the Monte Carlo pass), so it is the block means that see a wrong mutation.

use crate::common;
use common::*;
use mcmc::metropolis::Acceptance;
use mcmc::Rng;
use render::film::image::Image;
use render::film::Film;
use render::integrators::mlt::state::{MltPath, PathDomain};
use render::integrators::mlt::{
    bidirectional, lens::LensPerturbation, propagation::PropagationPerturbation, render_mlt, MltSettings, MutationKind,
    MutationWeights, TwoStage,
};
use render::path::VertexKind;
use render::scene::{LocalRayCount, Scene};
use std::sync::atomic::AtomicBool;

const K: u64 = 8;
const DEPTH: u32 = 5;

fn settings(scene: &Scene, seed: u64, weights: MutationWeights) -> MltSettings {
    let mut s = MltSettings::new(DEPTH, scene.settings.resolution);
    s.seed = seed;
    s.weights = weights;
    s.mpp = 256.0;
    s.bootstrap = 20_000;
    // 256 chains of 1024 steps: with 64 chains of 4096, a block of the glass Cornell box's
    // darkest corner came out 5σ low for one set of seeds and 1.4σ high over 32 others (a chain
    // that lingers in a dim block is a heavy tail that 8 runs estimate badly).
    s.chains = 256;
    // Everything but the paths with delta vertices (none here) goes to the chains.
    s.direct_spp = 0;
    // Plain f*: the mutations are under test here; two-stage MLT has a test of its own below.
    s.two_stage = None;
    s
}

fn mlt_image(scene: &Scene, s: &MltSettings) -> Image {
    mlt_run(scene, s).0
}

fn mlt_run(scene: &Scene, s: &MltSettings) -> (Image, render::integrators::mlt::MltStats) {
    let st = &scene.settings;
    let film = Film::new(st.resolution, st.crop_window, st.filter, st.film_scale);
    let direct = Film::new(st.resolution, st.crop_window, st.filter, st.film_scale);
    let (stats, scale, spp) = render_mlt(
        scene,
        s,
        &film,
        &direct,
        None,
        None,
        &AtomicBool::new(false),
        &|_, _| {},
        &mut |_, _| {},
    );
    assert_eq!(stats.seed_failures, 0);
    assert_eq!(stats.nan_or_inf_samples, 0);
    let a = direct.image(1.0 / spp.max(1) as f64);
    let b = film.image(scale);
    let pixels = a.pixels.iter().zip(&b.pixels).map(|(x, y)| *x + *y).collect();
    (Image::from_pixels(a.width, a.height, pixels), stats)
}

fn bdpt_images(scene: &Scene) -> Vec<Image> {
    (0..K)
        .map(|s| render_image(scene, "bdpt", 32, 100 + s, Some(DEPTH)))
        .collect()
}

fn mlt_images(scene: &Scene, weights: MutationWeights, acceptance: Acceptance) -> Vec<Image> {
    (0..K)
        .map(|seed| {
            let mut s = settings(scene, 1000 + seed, weights);
            s.acceptance = acceptance;
            mlt_image(scene, &s)
        })
        .collect()
}

/// K renders with the default mutation mix, seeds from `seed`, settings changed by `change`.
fn default_mix_images(scene: &Scene, seed: u64, change: impl Fn(&mut MltSettings)) -> Vec<Image> {
    (0..K)
        .map(|k| {
            let mut s = settings(scene, seed + k, MltSettings::new(DEPTH, (32, 32)).weights);
            change(&mut s);
            mlt_image(scene, &s)
        })
        .collect()
}

/// Asserts that K MLT renders with each of `mixes` agree with the BDPT renders `bd`.
fn agree_with_each_mix(scene: &Scene, label: &str, bd: &[Image], mixes: &[(&str, MutationWeights)]) {
    for &(name, w) in mixes {
        let m = mlt_images(scene, w, Acceptance::MetropolisHastings);
        agree(&format!("mlt ({label}{name}) vs bdpt"), &m, bd);
    }
}

/// The glass Cornell box's mixes: every mutation, and each perturbation or the lens subpath
/// mutation beside the bidirectional one.
const GLASS_MIXES: [(&str, MutationWeights); 4] = [
    ("bidirectional + lens subpath", [0.5, 0.5, 0.0, 0.0, 0.0, 0.0]),
    ("bidirectional + lens perturbation", [0.3, 0.0, 0.7, 0.0, 0.0, 0.0]),
    ("bidirectional + caustic perturbation", [0.3, 0.0, 0.0, 0.7, 0.0, 0.0]),
    (
        "bidirectional + multi-chain perturbation",
        [0.3, 0.0, 0.0, 0.0, 0.7, 0.0],
    ),
];

#[test]
fn mlt_agrees_with_bdpt_with_every_mutation_mix() {
    let scene = cornell();
    let bd = bdpt_images(&scene);
    let mixes: [(&str, MutationWeights); 4] = [
        ("all mutations", MltSettings::new(DEPTH, (32, 32)).weights),
        ("bidirectional alone", [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
        ("bidirectional + lens subpath", [0.5, 0.5, 0.0, 0.0, 0.0, 0.0]),
        ("bidirectional + lens perturbation", [0.3, 0.0, 0.7, 0.0, 0.0, 0.0]),
    ];
    agree_with_each_mix(&scene, "", &bd, &mixes);
    // Two-stage MLT: f* divided by a pilot image of 4×4-pixel tiles; the image is the same.
    let m = default_mix_images(&scene, 3000, |s| {
        s.two_stage = Some(TwoStage {
            samples: 20_000,
            tile: 4,
            floor: 0.1,
        })
    });
    agree("mlt (two-stage) vs bdpt", &m, &bd);
}

/// Under a sky: the mutations that keep x₀ and move x₁ (the lens subpath mutation and the lens
/// perturbation with j = 1, the bidirectional mutation deleting from l = 0) must keep the sky's
/// x₀ as its direction. Kept as a point one unit from the old x₁ (main before 2026-12-25), the
/// sky was seen from the new x₁ in another direction, with a Jacobian no T had: here the
/// default mix put a block at 0.581 ± 0.009 against BDPT's 0.645 ± 0.001 (7σ), and at 10 s
/// its image had 9 times the relMSE it has now.
#[test]
fn mlt_agrees_with_bdpt_under_a_sky() {
    let scene = box_filtered_32(SKY, "sky.pbrt");
    let bd = bdpt_images(&scene);
    let mixes: [(&str, MutationWeights); 4] = [
        ("all mutations", MltSettings::new(DEPTH, (32, 32)).weights),
        ("bidirectional + lens subpath", [0.2, 0.8, 0.0, 0.0, 0.0, 0.0]),
        ("bidirectional + lens perturbation", [0.2, 0.0, 0.8, 0.0, 0.0, 0.0]),
        // The ground seen through the glass ball, L D S S E, moved with j = 1 (its moves are
        // small: with the sky's x₀ kept as a point it passed here too).
        (
            "bidirectional + multi-chain perturbation",
            [0.2, 0.0, 0.0, 0.0, 0.8, 0.0],
        ),
    ];
    agree_with_each_mix(&scene, "sky, ", &bd, &mixes);
}

/// Under a sun: a distant light's x₀ is its direction, fixed as a point light's position is
/// (`FullPath::place_distant_light`): the bidirectional mutation regenerates it with the light
/// end, and the mutations that keep x₀ and move x₁ keep it as that direction. (Before
/// 2026-12-25 `mlt` refused distant lights, and BDPT's MIS lost 7.4% of their light.)
#[test]
fn mlt_agrees_with_bdpt_under_a_sun() {
    let scene = sun_scene();
    let bd = bdpt_images(&scene);
    let mixes: [(&str, MutationWeights); 5] = [
        ("all mutations", MltSettings::new(DEPTH, (32, 32)).weights),
        ("bidirectional alone", [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
        ("bidirectional + lens subpath", [0.3, 0.7, 0.0, 0.0, 0.0, 0.0]),
        ("bidirectional + lens perturbation", [0.3, 0.0, 0.7, 0.0, 0.0, 0.0]),
        ("bidirectional + caustic perturbation", [0.3, 0.0, 0.0, 0.7, 0.0, 0.0]),
    ];
    agree_with_each_mix(&scene, "sun, ", &bd, &mixes);
}

/// Depth of field: the glass Cornell box through a thin lens. The lens point is a vertex of its
/// own; the perturbations and the bidirectional mutation's re-aimed camera keep it
/// (`Camera::ray_through_lens_point`), the lens subpath mutation draws a new one.
#[test]
fn mlt_agrees_with_bdpt_through_a_thin_lens() {
    let scene = cornell_glass_thin_lens();
    let bd = bdpt_images(&scene);
    let default = MltSettings::new(DEPTH, (32, 32)).weights;
    let alone = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    agree_with_each_mix(
        &scene,
        "thin lens, ",
        &bd,
        &[("all mutations", default), ("bidirectional alone", alone)],
    );
    agree_with_each_mix(&scene, "thin lens, ", &bd, &GLASS_MIXES);
}

/// Glass and a mirror: chains whose states pass through delta vertices (reduced measure).
#[test]
fn mlt_agrees_with_bdpt_through_glass_and_mirrors() {
    let scene = cornell_glass();
    let bd = bdpt_images(&scene);
    let default = MltSettings::new(DEPTH, (32, 32)).weights;
    agree_with_each_mix(&scene, "glass, ", &bd, &[("all mutations", default)]);
    agree_with_each_mix(&scene, "glass, ", &bd, &GLASS_MIXES);
    // With direct lighting by the depth-1 path tracer and the chains covering paths of 3+ edges.
    let m = default_mix_images(&scene, 2000, |s| s.direct_spp = 16);
    agree("mlt (glass, direct lighting apart) vs bdpt", &m, &bd);
    // The perturbations did move paths through the delta chains.
    let (_, stats) = mlt_run(&scene, &settings(&scene, 9, [0.2, 0.2, 0.2, 0.2, 0.2, 0.0]));
    for (name, c) in &stats.mutation_counts {
        eprintln!("{name}: {} proposed, {} accepted", c.proposed, c.accepted);
        if name == "propagation_perturbation" {
            // No media here: never suitable, never proposed.
            assert_eq!(c.proposed, 0);
            continue;
        }
        // Paths the multi-chain perturbation applies to (a diffuse vertex seen through glass or
        // a mirror, lit through a delta chain) are rare here: ~1% of the proposals.
        let least = if name == "multi_chain_perturbation" { 30 } else { 100 };
        assert!(c.accepted > least, "{name}: {} accepted", c.accepted);
    }
}

/// Negative control: ignoring T(ȳ→x̄)/T(x̄→ȳ) in the acceptance (a wrong ratio) biases the
/// image enough for the same comparison to fail.
#[test]
#[should_panic(expected = "block")]
fn a_wrong_acceptance_ratio_fails_the_agreement_test() {
    let scene = cornell();
    let bd = bdpt_images(&scene);
    let m = mlt_images(
        &scene,
        [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        Acceptance::IgnoreTransitionDensities,
    );
    agree("mlt with T ignored vs bdpt", &m, &bd);
}

/// Chain states to test mutations on: the seeds of a short MLT start-up.
fn some_states(scene: &Scene, n: usize) -> (Vec<MltPath>, PathDomain) {
    let film = Film::new(scene.settings.resolution, [0.0, 1.0, 0.0, 1.0], Default::default(), 1.0);
    let b = film.pixel_bounds();
    let domain = PathDomain {
        max_edges: DEPTH as usize + 1,
        min_edges: 1,
        specular_in_monte_carlo: Default::default(),
        raster: (b.min.as_vec2(), b.max.as_vec2()),
        pilot: None,
        selective: None,
    };
    let mut s = settings(scene, 7, [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    s.chains = n;
    s.mpp = 0.0;
    let states = render::integrators::mlt::seed_states(scene, &s, &domain, &film);
    (states, domain)
}

/// On the glass Cornell box, and in media (the gas box of `medium`, with the smoke-filled glass
/// sphere, and with its gas a grid: medium vertices, whose densities include free-flight
/// sampling, kept and added).
#[test]
fn bidirectional_t_matches_a_brute_force_enumeration_of_deletions() {
    bidirectional_t_matches_enumeration(&cornell());
    let gas = crate::medium::gas_box_scene(16, true, 1.0);
    bidirectional_t_matches_enumeration(&gas);
    // A grid: delta tracking's densities from the exact optical depth.
    bidirectional_t_matches_enumeration(&crate::medium::grid_gas_box_scene(16, 1.0));
}

fn bidirectional_t_matches_enumeration(scene: &Scene) {
    let (states, domain) = some_states(scene, 200);
    assert!(states.len() > 150);
    let mut with_medium_vertices = 0;
    let mut rng = Rng::new(5, 5);
    let mut rays = LocalRayCount::default();
    let mut checked = 0;
    let mut cx_rng = Rng::new(9, 9);
    for x in &states {
        for _ in 0..20 {
            let mut cx = render::integrators::mlt::MutationContext {
                scene,
                domain: &domain,
                rng: &mut cx_rng,
                rays: &mut rays,
                buffers: &mut Default::default(),
            };
            let Some(p) = bidirectional::propose(&mut cx, x) else {
                continue;
            };
            let fwd = bidirectional::density(scene, x, &p.y, &domain);
            let bwd = bidirectional::density(scene, &p.y, x, &domain);
            let rel = |a: f64, b: f64| (a - b).abs() / a.abs().max(b.abs()).max(1e-300);
            assert!(
                rel(p.forward, fwd) < 1e-6,
                "T(x→y): proposal {} vs enumeration {fwd}",
                p.forward
            );
            assert!(
                rel(p.backward, bwd) < 1e-6,
                "T(y→x): proposal {} vs enumeration {bwd}",
                p.backward
            );
            assert!(p.forward > 0.0);
            // T(ȳ→x̄) may be 0: e.g. x̄ = L E (an emitter seen directly) cannot be rebuilt by
            // joining the light point to the lens (s = t = 1 is not a strategy).
            checked += 1;
            if p.y.has_medium_vertex() && x.has_medium_vertex() {
                with_medium_vertices += 1;
            }
        }
        let _ = rng.next_u32();
    }
    assert!(checked > 400, "only {checked} proposals checked");
    if scene.has_media() {
        assert!(
            with_medium_vertices > 100,
            "only {with_medium_vertices} proposals between paths with medium vertices"
        );
    }
}

/// The offsets' lengths, for ordinary paths (r₁ = 0.1 px) and for glints (down to r₁/1000), in
/// 24 bins equal in log r, against the reported density (χ²; negative control: ∝ 1/r in the
/// plane).
#[test]
fn lens_perturbation_offsets_follow_the_reported_density() {
    let lp = LensPerturbation::new(25.0);
    for glint in [false, true] {
        let r1 = lp.smallest(glint) as f64;
        let r2 = lp.r2 as f64;
        let mut rng = Rng::new(1, 2);
        let bins = 24;
        // Bins equal in log r; the probability of each is ∫ p(r) 2πr dr over its annulus.
        let edge = |i: usize| r1 * (r2 / r1).powf(i as f64 / bins as f64);
        let prob = |density: &dyn Fn(f64) -> f64| -> Vec<f64> {
            (0..bins)
                .map(|i| {
                    let (a, b) = (edge(i), edge(i + 1));
                    let n = 64;
                    (0..n)
                        .map(|j| {
                            let r = a + (b - a) * (j as f64 + 0.5) / n as f64;
                            density(r) * 2.0 * std::f64::consts::PI * r * (b - a) / n as f64
                        })
                        .sum()
                })
                .collect()
        };
        let mut observed = vec![0.0; bins];
        for _ in 0..100_000 {
            let d = lp.sample_offset(&mut rng, glint).length() as f64;
            let i = (((d / r1).ln() / (r2 / r1).ln() * bins as f64) as usize).min(bins - 1);
            observed[i] += 1.0;
        }
        chi_square_right_and_wrong(
            &observed,
            &prob(&|r| lp.offset_density(r as f32, glint)),
            1e-4,
            &prob(&|r| 1.0 / r),
        );
    }
}

/// χ² of `observed` counts: the reported density's bin probabilities (`right`, which must sum to
/// 1 within `tolerance`: the density is normalised) are accepted (p > 1e-4), and a wrong
/// density's (`wrong`, normalised here) are rejected (p < 1e-6).
fn chi_square_right_and_wrong(observed: &[f64], right: &[f64], tolerance: f64, wrong: &[f64]) {
    let total: f64 = right.iter().sum();
    assert!((total - 1.0).abs() < tolerance, "the density integrates to {total}");
    let right: Vec<f64> = right.iter().map(|p| p / total).collect();
    let chi = mcmc::diagnostics::chi_square_test(observed, &right, 5.0).unwrap();
    assert!(chi.p_value > 1e-4, "reported density: p = {}", chi.p_value);
    let total: f64 = wrong.iter().sum();
    let wrong: Vec<f64> = wrong.iter().map(|p| p / total).collect();
    let chi = mcmc::diagnostics::chi_square_test(observed, &wrong, 5.0).unwrap();
    assert!(chi.p_value < 1e-6, "wrong density accepted: p = {}", chi.p_value);
}

/// The caustic and multi-chain perturbations' direction turn: the angle measured between the
/// old and the new direction (not the θ the routine returns), binned in log θ × azimuth, follows
/// the solid-angle density the mutation reports (χ², with the bins' probabilities integrated
/// from `turn_density`); a density ∝ 1/θ² instead of 1/θ is rejected.
#[test]
fn caustic_turns_follow_the_reported_density() {
    use render::geometry::{Frame, Vec3};
    use render::integrators::mlt::caustic::CausticPerturbation;
    let cp = CausticPerturbation {
        theta1: 1e-4,
        theta2: 0.1,
        image_steps: None,
    };
    let old = Vec3::new(0.3, -0.5, 0.8).normalize();
    let frame = Frame::from_normal(old);
    let (nt, nphi) = (12, 6);
    let span = (cp.theta2 as f64 / cp.theta1 as f64).ln();
    let edge = |i: usize| cp.theta1 as f64 * (span * i as f64 / nt as f64).exp();
    // P(bin) = ∫∫ density(θ) sin θ dθ dφ over the bin (midpoint rule, 64 steps in θ).
    let prob = |density: &dyn Fn(f64) -> f64| -> Vec<f64> {
        let mut p = Vec::new();
        for i in 0..nt {
            let (a, b) = (edge(i), edge(i + 1));
            let ring: f64 = (0..64)
                .map(|j| {
                    let t = a + (b - a) * (j as f64 + 0.5) / 64.0;
                    density(t) * t.sin() * (b - a) / 64.0
                })
                .sum();
            p.extend(std::iter::repeat_n(
                ring * 2.0 * std::f64::consts::PI / nphi as f64,
                nphi,
            ));
        }
        p
    };
    let mut rng = Rng::new(3, 4);
    let mut observed = vec![0.0; nt * nphi];
    for _ in 0..120_000 {
        let (dir, _) = cp.turn(old, &mut rng);
        let local = frame.to_local(dir);
        let (x, y, z) = (local.x as f64, local.y as f64, local.z as f64);
        let theta = (x * x + y * y).sqrt().atan2(z);
        let phi = y.atan2(x).rem_euclid(2.0 * std::f64::consts::PI);
        let i = (((theta / cp.theta1 as f64).ln() / span * nt as f64).floor().max(0.0) as usize).min(nt - 1);
        let j = ((phi / (2.0 * std::f64::consts::PI) * nphi as f64) as usize).min(nphi - 1);
        observed[i * nphi + j] += 1.0;
    }
    chi_square_right_and_wrong(
        &observed,
        &prob(&|t| cp.turn_density(t as f32)),
        1e-3,
        &prob(&|t| 1.0 / (t * t * t.sin())),
    );
}

#[test]
fn every_mutation_has_a_name_and_the_perturbations_keep_the_path_length() {
    let scene = cornell();
    let (states, domain) = some_states(&scene, 50);
    let s = settings(&scene, 3, [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
    let mut rng = Rng::new(3, 3);
    let mut rays = LocalRayCount::default();
    let mut moved = 0;
    for x in &states {
        let mut cx = render::integrators::mlt::MutationContext {
            scene: &scene,
            domain: &domain,
            rng: &mut rng,
            rays: &mut rays,
            buffers: &mut Default::default(),
        };
        if let Some(p) = render::integrators::mlt::propose(
            &mut cx,
            &s,
            MutationKind::LensPerturbation,
            x,
            render::geometry::Vec2::ZERO,
        ) {
            assert_eq!(p.y.edges(), x.edges());
            assert!((p.y.p_raster - x.p_raster).length() <= s.lens.r2 * 1.001);
            moved += 1;
        }
    }
    assert!(moved > 10);
    let names: Vec<&str> = MutationKind::ALL.iter().map(|k| k.name()).collect();
    assert_eq!(
        names,
        [
            "bidirectional",
            "lens_subpath",
            "lens_perturbation",
            "caustic_perturbation",
            "multi_chain_perturbation",
            "propagation_perturbation"
        ]
    );
}

#[test]
fn a_scene_without_light_gives_a_black_image_and_a_message() {
    let scene = scene_from_str(
        "Film \"image\" \"integer xresolution\" 16 \"integer yresolution\" 16 Camera \"perspective\"
         WorldBegin Material \"matte\" Shape \"sphere\" \"float radius\" 1 WorldEnd",
    );
    let st = &scene.settings;
    let film = Film::new(st.resolution, st.crop_window, st.filter, st.film_scale);
    let direct = Film::new(st.resolution, st.crop_window, st.filter, st.film_scale);
    let s = settings(&scene, 1, MltSettings::new(DEPTH, (16, 16)).weights);
    let (stats, scale, _) = render_mlt(
        &scene,
        &s,
        &film,
        &direct,
        None,
        None,
        &AtomicBool::new(false),
        &|_, _| {},
        &mut |_, _| {},
    );
    assert!(stats.message.is_some());
    assert_eq!(scale, 0.0);
    assert!(film.image(scale).pixels.iter().all(|p| p.is_black()));
}

/// The propagation perturbation on the seed paths of the gas box with smoke in its glass
/// sphere: each proposal moves exactly one point in a medium, by at most r₂ of its
/// medium, and keeps every other vertex bit for bit; ȳ has as many movable points as x̄ (the
/// premise of its symmetric T); and the T it reports is the density of the offset it made,
/// p(r)/(4πr²) over the number of movable points, the same both ways.
#[test]
fn propagation_perturbation_moves_one_point_in_a_medium_symmetrically() {
    let scene = crate::medium::gas_box_scene(16, true, 1.0);
    let (states, domain) = some_states(&scene, 200);
    let pp = PropagationPerturbation::default();
    let mut rng = Rng::new(4, 4);
    let mut rays = LocalRayCount::default();
    let (mut proposed, mut moved) = (0, 0);
    let mut media_moved = std::collections::BTreeSet::new();
    for x in &states {
        let n = PropagationPerturbation::movable_count(&scene, x);
        assert_eq!(n > 0, PropagationPerturbation::suitable(&scene, x));
        if n == 0 {
            continue;
        }
        for _ in 0..10 {
            let mut cx = render::integrators::mlt::MutationContext {
                scene: &scene,
                domain: &domain,
                rng: &mut rng,
                rays: &mut rays,
                buffers: &mut Default::default(),
            };
            proposed += 1;
            let Some(p) = pp.propose(&mut cx, x) else {
                continue;
            };
            moved += 1;
            let (xv, yv) = (x.vertices(), p.y.vertices());
            assert_eq!(xv.len(), yv.len());
            let changed: Vec<usize> = (0..xv.len()).filter(|&i| xv[i].p != yv[i].p).collect();
            assert_eq!(changed.len(), 1, "moved vertices {changed:?}");
            let i = changed[0];
            assert_eq!(yv[i].kind, VertexKind::Medium);
            assert_eq!(xv[i].kind, VertexKind::Medium);
            let m = xv[i].medium.unwrap();
            assert_eq!(yv[i].medium, Some(m));
            media_moved.insert(m);
            let (r1, r2) = pp.range(&scene, m).unwrap();
            let r = (yv[i].p - xv[i].p).length();
            assert!(r <= r2 * 1.0001 && r >= r1 * 0.9999, "offset {r} outside [{r1}, {r2}]");
            assert_eq!(PropagationPerturbation::movable_count(&scene, &p.y), n);
            assert_eq!(p.y.signature, x.signature);
            let t = PropagationPerturbation::offset_density(r1, r2, r) / n as f64;
            assert!(
                (p.forward - t).abs() <= 1e-3 * t,
                "T {} vs the offset's density {t}",
                p.forward
            );
            assert_eq!(p.forward, p.backward);
        }
    }
    assert!(
        moved > 300 && moved * 4 > proposed,
        "{moved} of {proposed} proposals made"
    );
    // (A point in the smoke is movable only between two others in it, or in it and a diffuse
    // wall: rare among these seeds, whose smoke points see the gas through the glass.)
    assert!(media_moved.contains(&0), "points moved in media {media_moved:?}");
}
