//! The shared path core against itself: for many random BDPT samples, every (s, t) connection's
//! unweighted estimate equals f(x̄)/p_{s,t}(x̄) computed from the full path alone, its
//! incremental MIS weight equals the full-path weight, and the weights of all strategies that
//! can produce the path sum to one (thesis eq. 10.9). Runs on the built-in Cornell box and, when
//! present, on the shared scenes (glossy metals, glass, sphere lights).
//!
//! Tolerances: the MIS weights are functions of the vertex positions on both sides, so they
//! agree to f32 round-off (2e-3 relative, products of up to ~20 factors). The estimate's
//! throughput follows the directions actually sampled, which leave from origins offset by
//! 4e-6·(1 + |p|) along the normal, while f/p is evaluated between the vertex positions: on
//! diffuse scenes the two agree to round-off, but a metal of roughness 0.01 (veach-mis) turns
//! a 1e-6 change of direction into a ~1e-3 change of f/pdf, so the shared scenes allow 1e-2.

use crate::common;
use common::*;
use render::geometry::Vec2;
use render::path::full::{FullPath, ESTIMATE_MARGIN};
use render::path::{camera_subpath, connect, light_subpath, Connection, MisHeuristic, VertexKind};
use render::run::make_sampler;
use render::scene::{LocalRayCount, Scene};
use render::shape::Shape;

fn rel(a: f32, b: f32) -> f32 {
    (a - b).abs() / a.abs().max(b.abs()).max(1e-20)
}

/// Every BDPT connection (s, t) of `samples` camera samples spread over the image (subpaths to
/// `max_depth`, power heuristic): `each(s, t, connection, its full path, rays)`, for the paths
/// that do not start at the camera.
fn for_each_connection(
    scene: &Scene,
    max_depth: usize,
    samples: usize,
    mut each: impl FnMut(usize, usize, &Connection, FullPath, &mut LocalRayCount),
) {
    let film = render::film::Film::new(scene.settings.resolution, [0.0, 1.0, 0.0, 1.0], Default::default(), 1.0);
    let mut sampler = make_sampler(&scene.settings, Some(64), 7, &film);
    let mut rays = LocalRayCount::default();
    let (mut light, mut camera) = (Vec::new(), Vec::new());
    let (w, h) = scene.settings.resolution;
    for i in 0..samples {
        let px = ((i * 7919) % w as usize) as i32;
        let py = ((i * 104729 / 13) % h as usize) as i32;
        sampler.start_pixel_sample((px, py), i as u64);
        let p_film = Vec2::new(px as f32, py as f32) + sampler.get_pixel_2d();
        let _ = sampler.get_1d();
        let ray = scene.camera.generate_ray(p_film, sampler.get_2d());
        camera_subpath(scene, ray, &mut sampler, max_depth + 2, &mut camera, &mut rays);
        light_subpath(scene, &mut sampler, max_depth + 1, &mut light, &mut rays);
        for (s, t) in render::path::strategies(light.len(), camera.len(), 0..=max_depth) {
            let Some(c) = connect(
                scene,
                &mut light,
                &mut camera,
                s,
                t,
                &mut sampler,
                MisHeuristic::Power,
                &mut rays,
            ) else {
                continue;
            };
            let path = FullPath::from_connection(&light, &camera, s, t, c.sampled);
            if !matches!(path.vertices[0].kind, VertexKind::Camera) {
                each(s, t, &c, path, &mut rays);
            }
        }
    }
}

fn check_scene(scene: &Scene, max_depth: usize, samples: usize, tol: f32) -> (usize, usize, usize) {
    let (mut checked, mut sums, mut delta_checked, mut values) = (0, 0, 0, 0);
    for_each_connection(scene, max_depth, samples, |s, t, c, path, rays| {
        // Sphere lights are sampled by the cone they subtend for s = 1, which the MIS
        // densities (area measure, as pbrt-v3) do not describe: skip that ratio there.
        let cone = s == 1
            && matches!(
                path.vertices[0].light_index(scene).map(|l| &scene.lights[l as usize]),
                Some(render::light::Light::Area {
                    shape: Shape::Sphere(_),
                    ..
                })
            );
        // Selective MLT's split: the path's BDPT value c(x̄) = f̃/Σ p̃_i is at most the
        // estimate (its p̃_s is one of the sum's terms), and within `ESTIMATE_MARGIN` of it
        // for cone-sampled sphere lights, paths from infinite lights included; otherwise
        // the shortcut `SelectiveSplit::owned_path` takes would give the pass paths the
        // chains own.
        if let Some((f, _)) = path.contribution(scene, rays) {
            let value = path.balance_value(scene, &path.reduced_densities(scene), f.luminance() as f64);
            let loose = cone || path.vertices[0].is_infinite_light(scene);
            let bound = c.l.luminance() as f64 * if loose { ESTIMATE_MARGIN } else { 1.0 + tol as f64 };
            assert!(
                value <= bound,
                "(s={s}, t={t}): BDPT value {value} above {bound} (estimate {})",
                c.l.luminance()
            );
            // Without delta vertices the reduced densities are the plain ones, and c(x̄) is
            // the estimate times its balance-heuristic weight.
            if !loose && !path.vertices.iter().any(|v| v.delta) {
                let w = path.mis_weight(scene, &path.densities(scene), s, MisHeuristic::Balance) as f64;
                let expect = c.l.luminance() as f64 * w;
                assert!(
                    (value - expect).abs() <= 4.0 * tol as f64 * expect.max(value),
                    "(s={s}, t={t}): BDPT value {value} vs estimate × balance weight {expect}"
                );
            }
            values += 1;
        }
        if path.vertices[0].is_infinite_light(scene) {
            return;
        }
        let d = path.densities(scene);
        let w_full = path.mis_weight(scene, &d, s, MisHeuristic::Power);
        assert!(
            rel(c.weight, w_full) < 2e-3,
            "(s={s}, t={t}): incremental weight {} vs full-path {w_full}",
            c.weight
        );
        if !cone {
            // Paths through delta vertices are checked in the reduced measure, in which
            // f̃/p̃_s must equal the estimate whichever subpath crossed the delta.
            let Some((f, _)) = path.contribution(scene, rays) else {
                panic!("(s={s}, t={t}): no contribution");
            };
            let p = path.strategy_pdf(&path.reduced_densities(scene), s);
            if path.vertices.iter().any(|v| v.delta) {
                delta_checked += 1;
            }
            let expect = f.luminance() / p;
            assert!(
                rel(c.l.luminance(), expect) < tol,
                "(s={s}, t={t}): estimate {} vs f/p {expect}",
                c.l.luminance()
            );
        }
        checked += 1;
        // All strategies of this path: weights sum to one.
        let total: f32 = (0..path.vertices.len())
            .filter(|&i| path.strategy_possible(scene, i))
            .map(|i| path.mis_weight(scene, &d, i, MisHeuristic::Power))
            .sum();
        assert!((total - 1.0).abs() < 2e-3, "(s={s}, t={t}): weights sum to {total}");
        sums += 1;
    });
    assert!(
        values * 2 > checked,
        "only {values} of {checked} paths had their BDPT value checked"
    );
    (checked, sums, delta_checked)
}

#[test]
fn path_core_cornell_box() {
    let text = include_str!("../../cli/scenes/cornell-box/scene.pbrt");
    let scene = render::scene::load_scene_str(
        text,
        std::path::Path::new("cornell.pbrt"),
        &render::scene::LoadOptions {
            resolution: Some((64, 64)),
            ..Default::default()
        },
    )
    .unwrap();
    let (checked, _, _) = check_scene(&scene, 6, 400, 2e-3);
    assert!(checked > 1000, "only {checked} connections checked");
}

/// Paths through glass and a mirror: f̃/p̃_s in the reduced measure equals the estimate of
/// every strategy, whichever subpath crossed the delta vertices (refraction's étendue
/// Jacobian and the light direction's change of variables included).
#[test]
fn path_core_delta_vertices() {
    let scene = common::cornell_glass();
    // 5e-3: refracted directions recomputed from f32 positions move Fresnel terms by a few
    // 1e-4 (1812 paths here, the largest error 2.5e-3); a wrong Jacobian errs by far more.
    let (checked, _, delta) = check_scene(&scene, 6, 3000, 5e-3);
    eprintln!("{checked} connections, {delta} through delta vertices");
    assert!(delta > 500, "only {delta} connections through delta vertices checked");
}

/// A sphere light 2 mm across (sampled by its cone for s = 1), glass and a glossy floor: the
/// class scene (c) of `scenes/caustics`.
#[test]
fn path_core_small_sphere_light() {
    let scene = common::class_scene("tiny-area");
    let (checked, _, delta) = check_scene(&scene, 8, 8000, 1e-2);
    eprintln!("{checked} connections, {delta} through delta vertices");
    assert!(
        checked > 4000 && delta > 20,
        "only {checked} connections, {delta} through delta vertices"
    );
}

#[test]
fn path_core_shared_scenes() {
    let Some(shared) = shared_dir("path_core_shared_scenes") else {
        return;
    };
    for (name, depth) in [("veach-mis", 3), ("veach-bidir", 7), ("veach-ajar", 6)] {
        let scene = shared_scene(&shared, name, Some((64, 36)));
        let (checked, _, _) = check_scene(&scene, depth, 300, 1e-2);
        eprintln!("{name}: {checked} connections checked");
        assert!(checked > 200, "{name}: only {checked} connections checked");
    }
}

/// In a scene with homogeneous media (the gas box of `medium` with its smoke-filled glass
/// sphere): every BDPT connection's estimate equals f(x̄)·Tr / p̃_s(x̄) with the path's media
/// traced by `FullPath::edge_media` and its densities taking their free-flight factors
/// (`PathDensities::with_media`), to round-off (see `tol` and `outlier` below), and its BDPT
/// value c(x̄) is at most the estimate (as closely) — the
/// densities and the bound selective MLT's split relies on in media. Negative control: without
/// the free-flight factors, the estimates of paths with medium vertices differ from f·Tr/p̃_s.
#[test]
fn path_core_homogeneous_media() {
    let scene = crate::medium::gas_box_scene(16, true, 1.0);
    let max_depth = 5;
    // 5e-3 as for `path_core_delta_vertices`: the glass sphere's refracted directions,
    // recomputed from f32 positions, move Fresnel terms by a few 1e-4. Paths that refract
    // between the two media at near-grazing angles have a tail beyond that (of the 634 with a
    // medium vertex next to a delta one in one run: 496 within 1e-4, 14 in [1e-3, 1e-2), 2 in
    // [1e-2, 3e-2)), so at most 0.1% of the connections may exceed `tol`, none `outlier`. A
    // missing or wrong free-flight factor is off on most paths (the negative control below).
    let (tol, outlier) = (5e-3f32, 0.05f32);
    let (mut checked, mut in_media, mut wrong_without_factors, mut beyond_tol) = (0usize, 0usize, 0usize, 0usize);
    for_each_connection(&scene, max_depth, 3000, |s, t, c, mut path, rays| {
        if c.l.luminance() <= 0.0 {
            return;
        }
        let media = path
            .edge_media(&scene, rays)
            .unwrap_or_else(|| panic!("(s={s}, t={t}): a connected path's media are not traceable"));
        let Some((f, _)) = path.unoccluded_contribution(&scene) else {
            panic!("(s={s}, t={t}): no contribution");
        };
        let f = media.iter().fold(f, |f, e| f * e.tr);
        let plain = path.reduced_densities(&scene);
        let d = plain.with_media(&media);
        let expect = f.luminance() / path.strategy_pdf(&d, s);
        let err = rel(c.l.luminance(), expect);
        assert!(
            err < outlier,
            "(s={s}, t={t}): estimate {} vs f·Tr/p {expect}",
            c.l.luminance()
        );
        beyond_tol += (err >= tol) as usize;
        let value = path.balance_value(&scene, &d, f.luminance() as f64);
        assert!(
            value <= c.l.luminance() as f64 * (1.0 + outlier as f64),
            "(s={s}, t={t}): BDPT value {value} above the estimate {}",
            c.l.luminance()
        );
        checked += 1;
        if path.vertices.iter().any(|v| v.kind == VertexKind::Medium) {
            in_media += 1;
            let without = f.luminance() / path.strategy_pdf(&plain, s);
            wrong_without_factors += (rel(c.l.luminance(), without) > 0.01) as usize;
        }
    });
    eprintln!("{checked} connections, {in_media} with medium vertices, {beyond_tol} beyond {tol}");
    assert!(
        beyond_tol * 1000 <= checked,
        "{beyond_tol} of {checked} estimates differ from f·Tr/p by {tol} or more"
    );
    assert!(
        checked > 3000 && in_media > 1000,
        "only {checked} connections, {in_media} in media"
    );
    assert!(
        wrong_without_factors * 2 > in_media,
        "without the free-flight factors only {wrong_without_factors} of {in_media} estimates differ"
    );
}
