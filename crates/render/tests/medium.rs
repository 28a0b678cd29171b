//! Participating media: transmittance (homogeneous against Beer–Lambert, grids against
//! quadrature of their density, the grid's exact optical depth), the free-flight densities
//! path-space MLT puts into T (χ² against the samplers, with negative controls), Henyey–Greenstein
//! sampling (χ², with a negative control), a
//! constant grid against the homogeneous medium, white furnaces (in a medium, in a grid, with
//! the camera inside, inside glass), light sampling against a brute-force estimator, and the
//! scene errors with their locations.
//!
//! Error bars: every Monte Carlo comparison uses the standard error estimated from the spread of
//! independent estimates (samples, pixels or renders with different seeds), and a threshold of
//! 5σ (a false alarm below 1e-6 per comparison for a normal estimate; the few dozen comparisons
//! of this file keep the whole-file rate below 1e-4). Deterministic quantities (Beer–Lambert,
//! quadrature) get a tolerance from their floating-point or discretisation error.

use crate::common;
use common::*;
use mcmc::Rng;
use render::film::image::Image;
use render::film::Film;
use render::geometry::{spherical_phi, Frame, Mat4, Ray, Transform, Vec2, Vec3};
use render::integrators::volpath::VolPathIntegrator;
use render::integrators::{render_samples, RenderOptions};
use render::medium::{phase_hg, GridDensityMedium, HenyeyGreenstein, Medium, MediumKind};
use render::run::make_sampler;
use render::scene::{LocalRayCount, Scene};
use render::Rgb;
use std::sync::atomic::AtomicBool;

/// Mean and standard error of the estimates `f(i)`, `i < n`, per channel.
fn mean_se_rgb(n: usize, mut f: impl FnMut(usize) -> Rgb) -> ([f64; 3], [f64; 3]) {
    let mut s = [0.0f64; 3];
    let mut s2 = [0.0f64; 3];
    for i in 0..n {
        let v = f(i).to_array();
        for c in 0..3 {
            s[c] += v[c] as f64;
            s2[c] += (v[c] as f64).powi(2);
        }
    }
    let n = n as f64;
    let m = s.map(|x| x / n);
    let se = [0, 1, 2].map(|c| ((s2[c] / n - m[c] * m[c]).max(0.0) / (n - 1.0)).sqrt());
    (m, se)
}

fn assert_within(what: &str, m: [f64; 3], se: [f64; 3], expected: [f64; 3], slack: f64) {
    for c in 0..3 {
        let d = (m[c] - expected[c]).abs();
        assert!(
            d <= 5.0 * se[c] + slack,
            "{what}, channel {c}: {} ± {} vs {} ({:.1}σ)",
            m[c],
            se[c],
            expected[c],
            d / se[c]
        );
    }
}

// ---------------------------------------------------------------- transmittance

#[test]
fn homogeneous_transmittance_is_beer_lambert() {
    let (sa, ss) = (Rgb::new(0.1, 0.5, 0.0), Rgb::new(0.2, 0.3, 0.0));
    let m = Medium::homogeneous(sa, ss, 0.0);
    let ray = Ray::new(Vec3::ZERO, Vec3::X);
    let mut u = || 0.5f32;
    for d in [0.0f32, 0.25, 1.0, 3.7, 20.0] {
        let tr = m.tr(&ray, d, &mut u);
        let st = sa + ss;
        for c in 0..3 {
            let exact = (-(st[c] as f64) * d as f64).exp();
            assert!(
                (tr[c] as f64 - exact).abs() <= 1e-6 * exact.max(1e-30) + 1e-7,
                "d {d}: {tr:?}"
            );
        }
    }
    // A channel without extinction transmits fully even along an infinite ray.
    let tr = m.tr(&ray, f32::INFINITY, &mut u);
    assert_eq!(tr, Rgb::new(0.0, 0.0, 1.0));
}

/// Free-flight sampling is unbiased, per channel: E[β · 1(passed the segment)] is the
/// transmittance exp(−σt d), and E[β · 1(scattered within it)] is σs/σt (1 − exp(−σt d)) (the
/// albedo times the collision probability).
#[test]
fn homogeneous_free_flight_sampling_is_unbiased() {
    let (sa, ss) = (Rgb::new(0.2, 0.5, 0.05), Rgb::new(0.6, 0.3, 1.5));
    let m = Medium::homogeneous(sa, ss, 0.0);
    let ray = Ray::new(Vec3::ZERO, Vec3::X);
    let d = 1.3f32;
    let mut rng = Rng::new(7, 0);
    let n = 200_000;
    let st = sa + ss;
    let (mp, sp) = mean_se_rgb(n, |_| {
        let s = m.sample(&ray, d, &mut || rng.uniform_f32());
        if s.scattered {
            Rgb::BLACK
        } else {
            s.beta
        }
    });
    let tr = [0, 1, 2].map(|c| (-(st[c] as f64) * d as f64).exp());
    assert_within("pass-through weight", mp, sp, tr, 1e-6);
    let mut rng = Rng::new(8, 0);
    let (ms, ss_) = mean_se_rgb(n, |_| {
        let s = m.sample(&ray, d, &mut || rng.uniform_f32());
        if s.scattered {
            s.beta
        } else {
            Rgb::BLACK
        }
    });
    let scat = [0, 1, 2].map(|c| ss[c] as f64 / st[c] as f64 * (1.0 - tr[c]));
    assert_within("scattering weight", ms, ss_, scat, 1e-6);
}

/// The scattering distances of `n` samples of `m`'s free-flight sampling (delta tracking for
/// a grid) along `ray` over (0, d), in `bins` bins, and how many passed the segment.
fn sampled_distances(m: &Medium, ray: &Ray, d: f32, bins: usize, n: usize, seed: u64) -> (Vec<f64>, usize) {
    let mut rng = Rng::new(seed, 0);
    let mut observed = vec![0.0f64; bins];
    let mut passed = 0usize;
    for _ in 0..n {
        let s = m.sample(ray, d, &mut || rng.uniform_f32());
        if s.scattered {
            observed[((s.t / d * bins as f32) as usize).min(bins - 1)] += 1.0;
        } else {
            passed += 1;
        }
    }
    (observed, passed)
}

/// The bins' probabilities under `density` (per unit length) on (0, d), by the midpoint rule
/// on 64 steps per bin, normalised to 1 (for the rule's error) after checking that they sum
/// to `total` within 1e-3.
fn bin_probabilities(d: f32, bins: usize, total: f64, density: &dyn Fn(f32) -> f64) -> Vec<f64> {
    let steps = 64;
    let p: Vec<f64> = (0..bins)
        .map(|i| {
            (0..steps)
                .map(|j| {
                    let t = d * (i as f32 + (j as f32 + 0.5) / steps as f32) / bins as f32;
                    density(t) * (d / (bins * steps) as f32) as f64
                })
                .sum()
        })
        .collect();
    let sum: f64 = p.iter().sum();
    assert!(
        (sum - total).abs() < 1e-3,
        "the density integrates to {sum}, not {total}"
    );
    p.iter().map(|x| x / sum).collect()
}

/// The χ² p-value of the scattering distances of `m` along `ray` over (0, d) (200 000
/// samples, 16 bins) against the density `density`, after checking that the share of samples
/// passing the segment is `Medium::free_flight`'s pass probability (within 5σ of a binomial
/// count) and that the density integrates to 1 − pass.
fn distance_density_p(m: &Medium, ray: &Ray, d: f32, seed: u64, density: &dyn Fn(f32) -> f64) -> f64 {
    let (bins, n) = (16usize, 200_000usize);
    let (observed, passed) = sampled_distances(m, ray, d, bins, n, seed);
    let pass = m.free_flight(ray, d, d).pass as f64;
    let expected = pass * n as f64;
    let sd = (n as f64 * pass * (1.0 - pass)).sqrt();
    assert!(
        (passed as f64 - expected).abs() < 5.0 * sd,
        "passed {passed} of {n}, reported {pass}"
    );
    let right = bin_probabilities(d, bins, 1.0 - pass, density);
    mcmc::diagnostics::chi_square_test(&observed, &right, 5.0)
        .unwrap()
        .p_value
}

/// The densities path-space MLT puts into its tentative densities for free-flight sampling
/// (`Medium::free_flight`: the pass probability, and the density of scattering at the far end
/// of a piece of length t) are those of the sampler, in a homogeneous medium of chromatic σt
/// (pbrt-v3's scheme: a channel chosen uniformly) and in a grid (delta tracking, exact optical
/// depth): χ² of 200 000 distances in 16 bins, and the pass-through share within 5σ
/// ([`distance_density_p`]). Negative controls: in the homogeneous medium, the density of the
/// mean σt (what a sampler of one channel would report); in the grid, the homogeneous
/// medium's per-channel average σt,c ρ exp(−σt,c D) (the formula that does not describe
/// delta tracking) — both rejected.
#[test]
fn distance_densities_are_the_samplers() {
    // Channels far apart (σt 0.15, 2, 4.05), so that one channel's density is far off.
    let (sa, ss) = (Rgb::new(0.05, 0.5, 0.05), Rgb::new(0.1, 1.5, 4.0));
    let m = Medium::homogeneous(sa, ss, 0.0);
    let ray = Ray::new(Vec3::ZERO, Vec3::X);
    let d = 2.0f32;
    let reported = |t: f32| m.free_flight(&ray, t, t).scatter_far as f64;
    let p = distance_density_p(&m, &ray, d, 9, &reported);
    assert!(p > 1e-4, "homogeneous, reported density: p = {p}");
    let mean_st = (sa + ss).average();
    let wrong = |t: f32| (mean_st * (-mean_st * t).exp()) as f64;
    let (observed, _) = sampled_distances(&m, &ray, d, 16, 200_000, 9);
    let total = bin_probabilities(d, 16, 1.0 - (-mean_st * d).exp() as f64, &wrong);
    let p = mcmc::diagnostics::chi_square_test(&observed, &total, 5.0)
        .unwrap()
        .p_value;
    assert!(p < 1e-6, "homogeneous: a one-channel density accepted: p = {p}");

    // A grid with chromatic σt (0.8, 0.3, 1.5); the ray starts and ends inside it.
    let g = random_grid(4, Rgb::new(0.3, 0.1, 0.6), Rgb::new(0.5, 0.2, 0.9));
    let m = Medium {
        kind: MediumKind::Grid(g.clone()),
        phase: HenyeyGreenstein::new(0.0),
    };
    let ray = Ray::new(Vec3::new(-0.8, 0.1, -1.2), Vec3::new(1.0, 0.1, 0.9).normalize());
    let reported = |t: f32| m.free_flight(&ray, t, t).scatter_far as f64;
    let p = distance_density_p(&m, &ray, d, 10, &reported);
    assert!(p > 1e-4, "grid, reported density: p = {p}");
    let per_channel = |t: f32| {
        let depth = g.optical_depth(&ray, t);
        let rho = g.density_at_world(ray.at(t));
        [0, 1, 2]
            .map(|c| (g.sigma_t[c] * rho * (-g.sigma_t[c] * depth).exp()) as f64)
            .iter()
            .sum::<f64>()
            / 3.0
    };
    let (observed, _) = sampled_distances(&m, &ray, d, 16, 200_000, 10);
    let pass = [0, 1, 2]
        .map(|c| (-g.sigma_t[c] * g.optical_depth(&ray, d)).exp() as f64)
        .iter()
        .sum::<f64>()
        / 3.0;
    let wrong = bin_probabilities(d, 16, 1.0 - pass, &per_channel);
    let p = mcmc::diagnostics::chi_square_test(&observed, &wrong, 5.0)
        .unwrap()
        .p_value;
    assert!(p < 1e-6, "grid: the per-channel density accepted: p = {p}");
}

/// A grid with random densities, placed by a non-trivial transform.
fn random_grid(seed: u64, sa: Rgb, ss: Rgb) -> GridDensityMedium {
    let mut rng = Rng::new(seed, 1);
    let n = [4, 3, 5];
    let density: Vec<f32> = (0..60).map(|_| rng.uniform_f32() * 2.0).collect();
    let grid_to_world = Transform::new(
        Mat4::from_translation(Vec3::new(-1.0, -0.5, -1.5)) * Mat4::from_scale(Vec3::new(2.0, 1.0, 3.0)),
    )
    .unwrap();
    GridDensityMedium::new(sa, ss, n, density, grid_to_world).unwrap()
}

/// The part of `ray` (unit direction) within (0, t_max) inside the grid's cube, as world
/// distances (empty: t0 ≥ t1).
fn clip_to_grid(g: &GridDensityMedium, ray: &Ray, t_max: f32) -> (f64, f64) {
    let o = g.world_to_grid.point(ray.o);
    let d = g.world_to_grid.vector(ray.d);
    let (mut t0, mut t1) = (0.0f64, t_max as f64);
    for a in 0..3 {
        let (oa, da) = (o[a] as f64, d[a] as f64);
        if da == 0.0 {
            if !(0.0..=1.0).contains(&oa) {
                t1 = t0;
            }
            continue;
        }
        let (near, far) = ((0.0 - oa) / da, (1.0 - oa) / da);
        t0 = t0.max(near.min(far));
        t1 = t1.min(near.max(far));
    }
    (t0, t1)
}

/// The density scale ρ at distance t along `ray`.
fn density_along(g: &GridDensityMedium, ray: &Ray, t: f64) -> f64 {
    g.density_at(g.world_to_grid.point(ray.at(t as f32))) as f64
}

/// exp(−σt ∫ρ) along `ray` over (0, t_max), by the midpoint rule on 20 000 steps over the part
/// of the ray inside the grid's cube (the density jumps at the cube's faces, to half the
/// outermost samples, so the rule runs between them; inside, the density is continuous and
/// piecewise trilinear, and the error is O(h²) ≈ 1e-7 of the optical depth).
fn quadrature_tr(g: &GridDensityMedium, ray: &Ray, t_max: f32) -> [f64; 3] {
    let (t0, t1) = clip_to_grid(g, ray, t_max);
    let steps = 20_000;
    let h = (t1 - t0).max(0.0) / steps as f64;
    let tau: f64 = (0..steps)
        .map(|i| density_along(g, ray, t0 + (i as f64 + 0.5) * h) * h)
        .sum();
    [0, 1, 2].map(|c| (-(g.sigma_t[c] as f64) * tau).exp())
}

#[test]
fn grid_ratio_tracking_matches_quadrature() {
    let g = random_grid(3, Rgb::new(0.3, 0.1, 0.6), Rgb::new(0.5, 0.2, 0.9));
    let medium = Medium {
        kind: MediumKind::Grid(g.clone()),
        phase: HenyeyGreenstein::new(0.0),
    };
    let rays = [
        (Ray::new(Vec3::new(-2.0, 0.1, 0.2), Vec3::X), 4.0f32),
        (
            Ray::new(Vec3::new(0.3, -1.0, -2.0), Vec3::new(0.1, 0.4, 1.0).normalize()),
            5.0,
        ),
        // Starting inside the grid and ending inside it.
        (
            Ray::new(Vec3::new(0.2, 0.1, 0.0), Vec3::new(-1.0, 0.2, 0.3).normalize()),
            0.8,
        ),
    ];
    let mut rng = Rng::new(11, 0);
    for (ray, t_max) in rays {
        let exact = quadrature_tr(&g, &ray, t_max);
        let (m, se) = mean_se_rgb(40_000, |_| medium.tr(&ray, t_max, &mut || rng.uniform_f32()));
        assert_within("ratio tracking", m, se, exact, 1e-5);
        assert!(
            exact.iter().all(|&t| t < 0.99),
            "the ray crosses some density: {exact:?}"
        );
    }
}

/// The grid's exact optical depth (two-point Gauss–Legendre per lattice cell) gives the
/// transmittance of 20 000-step midpoint quadrature to 1e-5 (the quadrature's own error is
/// ~1e-7), on an axis-aligned grid and on a rotated one, on rays that cross the grid, start or
/// end inside it, start on a lattice plane, run along a lattice line, or miss it; and it is
/// additive: the depth to t₁ plus the depth from there on is the whole. Negative control: the
/// same two-point rule over the whole segment, without cutting it at the lattice's planes, is
/// off by more than the tolerance on most rays that cross the grid.
#[test]
fn grid_optical_depth_is_exact() {
    let (sa, ss) = (Rgb::new(0.3, 0.1, 0.6), Rgb::new(0.5, 0.2, 0.9));
    let aligned = random_grid(3, sa, ss);
    let rotated = GridDensityMedium::new(
        sa,
        ss,
        aligned.n,
        aligned.density.clone(),
        Transform::new(
            Mat4::from_translation(Vec3::new(-0.5, -0.2, -1.0))
                * Mat4::from_rotation_y(0.6)
                * Mat4::from_rotation_x(0.3)
                * Mat4::from_scale(Vec3::new(2.0, 1.0, 3.0)),
        )
        .unwrap(),
    )
    .unwrap();
    let mut rng = Rng::new(21, 0);
    for (name, g) in [("aligned", &aligned), ("rotated", &rotated)] {
        let to_world = g.world_to_grid.inverse();
        let mut rays = vec![
            (Ray::new(Vec3::new(-2.0, 0.1, 0.2), Vec3::X), 4.0f32),
            (
                Ray::new(Vec3::new(0.2, 0.1, 0.0), Vec3::new(-1.0, 0.2, 0.3).normalize()),
                0.8,
            ),
            // Missing the grid.
            (Ray::new(Vec3::new(-1.5, 3.0, 0.0), Vec3::X), 3.0),
        ];
        // Starting on a lattice plane (s = p n − 1/2 = 1 along x), both ways, and along a
        // lattice line (s = 1 along y and 2 along z).
        let on_plane = to_world.point(Vec3::new(1.5 / 4.0, 0.4, 0.55));
        for w in [Vec3::new(1.0, 0.3, -0.2), Vec3::new(-1.0, 0.3, -0.2)] {
            rays.push((Ray::new(on_plane, to_world.vector(w).normalize()), 1.0));
        }
        let line = (
            to_world.point(Vec3::new(-0.2, 0.5, 0.5)),
            to_world.point(Vec3::new(1.2, 0.5, 0.5)),
        );
        rays.push((
            Ray::new(line.0, (line.1 - line.0).normalize()),
            (line.1 - line.0).length(),
        ));
        // Random rays towards random points of the grid's box, ending before, at or past them.
        for _ in 0..20 {
            let mut u = |lo: f32, hi: f32| lo + (hi - lo) * rng.uniform_f32();
            let target = to_world.point(Vec3::new(u(0.0, 1.0), u(0.0, 1.0), u(0.0, 1.0)));
            let o = target + Vec3::new(u(-2.0, 2.0), u(-2.0, 2.0), u(-2.0, 2.0));
            let t = u(0.5, 1.5) * (target - o).length();
            rays.push((Ray::new(o, (target - o).normalize()), t));
        }
        let (mut crossed, mut uncut_wrong) = (0, 0);
        for (ray, t_max) in &rays {
            let exact = quadrature_tr(g, ray, *t_max);
            let depth = g.optical_depth(ray, *t_max);
            for (c, quadrature) in exact.iter().enumerate() {
                let tr = (-(g.sigma_t[c] as f64) * depth as f64).exp();
                assert!(
                    (tr - quadrature).abs() < 1e-5,
                    "{name}: {ray:?} to {t_max}: {tr} against quadrature's {quadrature}"
                );
            }
            let split = 0.37 * t_max;
            let rest = Ray::new(ray.at(split), ray.d);
            let sum = g.optical_depth(ray, split) + g.optical_depth(&rest, t_max - split);
            assert!(
                (sum - depth).abs() <= 1e-5 * (1.0 + depth),
                "{name}: additivity: {sum} against {depth}"
            );
            if depth > 0.1 {
                crossed += 1;
                let (t0, t1) = clip_to_grid(g, ray, *t_max);
                let (m, h) = (0.5 * (t0 + t1), t1 - t0);
                let k = 0.5 / 3f64.sqrt();
                let uncut = 0.5 * h * (density_along(g, ray, m - k * h) + density_along(g, ray, m + k * h));
                let tr = (-(g.sigma_t[0] as f64) * uncut).exp();
                uncut_wrong += ((tr - exact[0]).abs() >= 1e-5) as usize;
            }
        }
        assert!(crossed >= 15, "{name}: only {crossed} rays cross the grid");
        assert!(
            uncut_wrong * 2 > crossed,
            "{name}: Gauss–Legendre without the lattice's cuts passed on {} of {crossed} rays",
            crossed - uncut_wrong
        );
    }
}

/// Delta tracking (with its per-channel weights) is unbiased: E[β · 1(passed)] is the
/// transmittance, for a chromatic σt.
#[test]
fn grid_delta_tracking_is_unbiased() {
    let g = random_grid(5, Rgb::new(0.3, 0.0, 0.9), Rgb::new(0.4, 0.2, 0.9));
    let ray = Ray::new(Vec3::new(-2.0, 0.1, 0.2), Vec3::new(1.0, 0.05, -0.1).normalize());
    let t_max = 4.0;
    let exact = quadrature_tr(&g, &ray, t_max);
    let mut rng = Rng::new(12, 0);
    let (m, se) = mean_se_rgb(200_000, |_| {
        let s = g.sample(&ray, t_max, &mut || rng.uniform_f32());
        if s.scattered {
            Rgb::BLACK
        } else {
            s.beta
        }
    });
    assert_within("delta tracking, passing weight", m, se, exact, 1e-5);
}

/// A grid of density 1 on a box larger than the region used (pbrt-v3's density falls to 0
/// within half a voxel of the grid's faces: 2 samples per axis over [-2, 2]³ are constant on
/// [-1, 1]³) is the homogeneous medium there: ratio tracking averages to Beer–Lambert.
#[test]
fn constant_grid_transmittance_is_homogeneous() {
    let (sa, ss) = (Rgb::new(0.4, 0.2, 0.1), Rgb::new(0.3, 0.6, 1.2));
    let grid_to_world = Transform::new(Mat4::from_translation(Vec3::splat(-2.0)) * Mat4::from_scale(Vec3::splat(4.0)));
    let g = GridDensityMedium::new(sa, ss, [2, 2, 2], vec![1.0; 8], grid_to_world.unwrap()).unwrap();
    let ray = Ray::new(Vec3::new(-1.0, 0.2, -0.3), Vec3::new(1.0, 0.3, 0.2).normalize());
    let t_max = 1.5;
    let mut rng = Rng::new(13, 0);
    let (m, se) = mean_se_rgb(40_000, |_| g.tr(&ray, t_max, &mut || rng.uniform_f32()));
    let st = sa + ss;
    let exact = [0, 1, 2].map(|c| (-(st[c] as f64) * t_max as f64).exp());
    assert_within("constant grid", m, se, exact, 1e-6);
}

/// Shadow rays through any number of boundaries: nested spheres (radius 1 in medium A, then
/// up to radius 2 in medium B, then vacuum), none with a material, multiply the segments'
/// transmittances; an opaque sphere blocks.
#[test]
fn transmittance_crosses_every_boundary() {
    let text = |opaque: &str| {
        format!(
            "Camera \"perspective\"\nWorldBegin\n\
             MakeNamedMedium \"a\" \"string type\" \"homogeneous\" \"rgb sigma_a\" [0.5 0.2 0.1] \"rgb sigma_s\" [0.1 0.1 0.1]\n\
             MakeNamedMedium \"b\" \"string type\" \"homogeneous\" \"rgb sigma_a\" [0.05 0.3 0.6] \"rgb sigma_s\" [0 0 0]\n\
             Material \"none\"\n\
             AttributeBegin\nMediumInterface \"a\" \"b\"\nShape \"sphere\" \"float radius\" 1\nAttributeEnd\n\
             AttributeBegin\nMediumInterface \"b\" \"\"\nShape \"sphere\" \"float radius\" 2\nAttributeEnd\n\
             {opaque}\nWorldEnd\n"
        )
    };
    let scene = scene_from_str(&text(""));
    let mut rays = LocalRayCount::default();
    let mut u = || 0.5f32;
    let (p0, p1) = (Vec3::ZERO, Vec3::new(0.0, 3.0, 0.0));
    let tr = scene.tr((p0, Vec3::ZERO), (p1, Vec3::ZERO), Some(0), &mut u, &mut rays);
    let exact = [0.6f64 + 0.05, 0.3 + 0.3, 0.2 + 0.6].map(|tau| (-tau).exp());
    for c in 0..3 {
        assert!((tr[c] as f64 - exact[c]).abs() < 2e-4, "{tr:?} vs {exact:?}");
    }
    assert_eq!(rays.intersect, 3, "two boundaries, three segments");
    // From outside, the other way (starting in vacuum).
    let back = scene.tr((p1, Vec3::ZERO), (p0, Vec3::ZERO), None, &mut u, &mut rays);
    for c in 0..3 {
        assert!((back[c] - tr[c]).abs() < 2e-4, "{back:?} vs {tr:?}");
    }
    let blocked = scene_from_str(&text("Material \"matte\"\nShape \"sphere\" \"float radius\" 2.5"));
    let tr = blocked.tr((p0, Vec3::ZERO), (p1, Vec3::ZERO), Some(0), &mut u, &mut rays);
    assert_eq!(tr, Rgb::BLACK, "an opaque surface blocks");
}

// ---------------------------------------------------------------- Henyey–Greenstein

/// χ² of HG samples binned by cos θ = wo · wi (20 bins) and azimuth about wo (8 bins), against
/// probabilities integrated from `density` (Simpson's rule, 1024 intervals per bin: the
/// integral's error is below 1e-6 even for g = 0.9's narrow peak); returns the
/// p-value and the total probability of the bins (1 for a normalised density).
fn hg_chi2(g: f32, density: impl Fn(f32) -> f64, seed: u64) -> (f64, f64) {
    let (nc, nphi, n) = (20usize, 8usize, 200_000usize);
    let hg = HenyeyGreenstein::new(g);
    let wo = Vec3::new(0.2, -0.5, 0.8).normalize();
    let frame = Frame::from_normal(wo);
    let mut counts = vec![0.0f64; nc * nphi];
    let mut rng = Rng::new(seed, 0);
    for _ in 0..n {
        let s = hg.sample_p(wo, Vec2::new(rng.uniform_f32(), rng.uniform_f32()));
        let local = frame.to_local(s.wi);
        let ci = (((local.z + 1.0) * 0.5 * nc as f32) as usize).min(nc - 1);
        let pi = ((spherical_phi(local) / (2.0 * std::f32::consts::PI) * nphi as f32) as usize).min(nphi - 1);
        counts[ci * nphi + pi] += 1.0;
    }
    let mut probs = Vec::with_capacity(nc * nphi);
    let mut total = 0.0;
    for ci in 0..nc {
        let (a, b) = (
            -1.0 + 2.0 * ci as f64 / nc as f64,
            -1.0 + 2.0 * (ci + 1) as f64 / nc as f64,
        );
        let k = 1024;
        let h = (b - a) / k as f64;
        let mut s = 0.0;
        for j in 0..=k {
            let w = if j == 0 || j == k {
                1.0
            } else if j % 2 == 1 {
                4.0
            } else {
                2.0
            };
            s += w * density((a + j as f64 * h) as f32);
        }
        // ∫ p dω over the band = 2π ∫ p(μ) dμ, shared equally by the azimuth bins.
        let band = 2.0 * std::f64::consts::PI * s * h / 3.0;
        total += band;
        for _ in 0..nphi {
            probs.push(band / nphi as f64);
        }
    }
    let norm: Vec<f64> = probs.iter().map(|p| p / total).collect();
    let chi = mcmc::diagnostics::chi_square_test(&counts, &norm, 5.0).unwrap();
    (chi.p_value, total)
}

#[test]
fn henyey_greenstein_sampling_passes_chi_square() {
    for (i, g) in [-0.7f32, 0.0, 0.3, 0.9].into_iter().enumerate() {
        let (p, total) = hg_chi2(g, |mu| phase_hg(mu, g) as f64, 100 + i as u64);
        assert!((total - 1.0).abs() < 1e-4, "g = {g}: the pdf integrates to {total}");
        // 1e-4: a false rejection once in 10 000 runs of a correct sampler.
        assert!(p > 1e-4, "g = {g}: χ² p-value {p}");
    }
}

/// The negative control: the same test with a wrong density (g replaced by −g, or for g = 0 a
/// slightly forward one) must reject decisively, so the test above has the power to see a
/// wrong sampler.
#[test]
fn henyey_greenstein_chi_square_rejects_a_wrong_density() {
    for (i, g) in [-0.7f32, 0.0, 0.3, 0.9].into_iter().enumerate() {
        let wrong = if g == 0.0 { 0.1 } else { -g };
        let (p, _) = hg_chi2(g, |mu| phase_hg(mu, wrong) as f64, 200 + i as u64);
        assert!(
            p < 1e-12,
            "g = {g}: χ² against the density of g = {wrong} gives p = {p}"
        );
    }
}

// ---------------------------------------------------------------- renders

/// The volumetric path tracer's image of `scene` (`nee`: with light sampling).
fn volpath_image(scene: &Scene, spp: u32, seed: u64, max_depth: u32, nee: bool) -> Image {
    let s = &scene.settings;
    let film = Film::new(s.resolution, s.crop_window, s.filter, s.film_scale);
    let sampler = make_sampler(s, Some(spp), seed, &film);
    let mut pt = VolPathIntegrator::new(max_depth);
    pt.nee = nee;
    let opts = RenderOptions {
        spp,
        time: None,
        first_sample: 0,
        max_spp: None,
    };
    let st = render_samples(scene, &pt, &sampler, &film, &opts, &AtomicBool::new(false), &|_, _| {});
    film.image(1.0 / st.spp as f64)
}

/// A 16×16 view of a unit sphere at the origin, from distance 4 (`camera_medium`: the
/// `MediumInterface` line before `Camera`), lit by a constant infinite light of radiance 1 in
/// vacuum (the graphics state's medium carries over into the world block, as in pbrt-v3, and
/// lights take it: without the reset the light would be in the camera's medium).
fn furnace_scene(media: &str, camera_medium: &str, sphere: &str) -> Scene {
    scene_from_str(&format!(
        "{camera_medium}\nLookAt 0 0 -4 0 0 0 0 1 0\nCamera \"perspective\" \"float fov\" 40\n\
         Sampler \"random\"\nPixelFilter \"box\" \"float xwidth\" 0.5 \"float ywidth\" 0.5\n\
         Film \"image\" \"integer xresolution\" 16 \"integer yresolution\" 16\n\
         WorldBegin\n{media}\nMediumInterface \"\" \"\"\nLightSource \"infinite\" \"rgb L\" [1 1 1]\n{sphere}\nWorldEnd\n"
    ))
}

/// Every pixel of a white furnace is 1: the image's per-channel mean over pixels (independent
/// estimates) within 5 standard errors, and no pixel far off.
fn assert_furnace(what: &str, img: &Image) {
    let n = img.pixels.len();
    let (m, se) = mean_se_rgb(n, |i| img.pixels[i]);
    eprintln!("{what}: {m:?} ± {se:?}");
    assert_within(what, m, se, [1.0; 3], 1e-6);
}

const FOG: &str = "MakeNamedMedium \"fog\" \"string type\" \"homogeneous\" \"rgb sigma_a\" [0 0 0] \
                   \"rgb sigma_s\" [2 1 0.5] \"float g\" 0.6";

#[test]
fn white_furnace_in_a_homogeneous_medium() {
    let sphere = "AttributeBegin\nMediumInterface \"fog\" \"\"\nMaterial \"none\"\nShape \"sphere\"\nAttributeEnd";
    let scene = furnace_scene(FOG, "", sphere);
    assert!(scene.has_media());
    assert_furnace("homogeneous", &volpath_image(&scene, 32, 1, 10_000, true));
    assert_furnace(
        "homogeneous, no light sampling",
        &volpath_image(&scene, 32, 2, 10_000, false),
    );
}

#[test]
fn white_furnace_in_a_grid_medium() {
    let mut rng = Rng::new(21, 0);
    let density: Vec<String> = (0..27)
        .map(|_| format!("{:.3}", 0.2 + 3.0 * rng.uniform_f64()))
        .collect();
    let media = format!(
        "MakeNamedMedium \"fog\" \"string type\" \"heterogeneous\" \"rgb sigma_a\" [0 0 0] \
         \"rgb sigma_s\" [1 2 0.5] \"float g\" -0.3 \"integer nx\" 3 \"integer ny\" 3 \"integer nz\" 3 \
         \"point p0\" [-1 -1 -1] \"point p1\" [1 1 1] \"float density\" [{}]",
        density.join(" ")
    );
    let sphere = "AttributeBegin\nMediumInterface \"fog\" \"\"\nMaterial \"none\"\nShape \"sphere\"\nAttributeEnd";
    let scene = furnace_scene(&media, "", sphere);
    assert_furnace("grid", &volpath_image(&scene, 32, 3, 10_000, true));
}

/// The camera inside the medium (named before `Camera`, defined in the world block).
#[test]
fn white_furnace_with_the_camera_inside_the_medium() {
    let sphere = "AttributeBegin\nMediumInterface \"fog\" \"\"\nMaterial \"none\"\nShape \"sphere\" \"float radius\" 6\nAttributeEnd";
    let scene = furnace_scene(FOG, "MediumInterface \"fog\"", sphere);
    assert_eq!(scene.camera_medium, Some(0));
    assert_furnace("camera in the medium", &volpath_image(&scene, 32, 4, 10_000, true));
}

/// The camera in an absorbing medium with no boundary at all: the medium fills
/// [`Scene::media_sphere`] (radius 8 here: twice the camera's distance), whose optical depth of
/// at least 4 absorbs all but e⁻⁴–e⁻¹² of the environment's light; at 4 spp no camera ray of
/// this seed gets through, so the image is black although the environment shines.
#[test]
fn camera_in_an_unbounded_absorbing_medium_sees_nothing() {
    let absorbing =
        "MakeNamedMedium \"fog\" \"string type\" \"homogeneous\" \"rgb sigma_a\" [1 1 1] \"rgb sigma_s\" [0 0 0]";
    let scene = furnace_scene(
        absorbing,
        "MediumInterface \"fog\"",
        "Shape \"sphere\" \"float radius\" 0.1",
    );
    let img = volpath_image(&scene, 4, 5, 100, true);
    assert!(img.pixels.iter().all(|p| p.is_black()), "absorbed");
    let vacuum = furnace_scene(absorbing, "", "Shape \"sphere\" \"float radius\" 0.1");
    assert!(
        volpath_image(&vacuum, 4, 5, 100, true).mean_luminance() > 0.5,
        "the medium is unused"
    );
}

/// A 16×16 view of a matte unit sphere from distance 4, the camera in fog with no boundary
/// anywhere, under a constant environment of radiance 1 declared in the fog (lights take the
/// current outside medium). The fog's blue channel does not interact (σt = 0), its red and green
/// scatter and absorb (σa 0.02 × `absorption`); it fills [`Scene::media_sphere`] and no more.
fn unbounded_fog_scene(absorption: f32) -> Scene {
    let a = 0.02 * absorption;
    scene_from_str(&format!(
        "MediumInterface \"fog\"\nLookAt 0 0 -4 0 0 0 0 1 0\nCamera \"perspective\" \"float fov\" 40\n\
         Sampler \"random\"\nPixelFilter \"box\" \"float xwidth\" 0.5 \"float ywidth\" 0.5\n\
         Film \"image\" \"integer xresolution\" 16 \"integer yresolution\" 16\n\
         WorldBegin\nMakeNamedMedium \"fog\" \"string type\" \"homogeneous\" \"rgb sigma_a\" [{a} {a} 0] \
         \"rgb sigma_s\" [0.1 0.05 0] \"float g\" 0.3\n\
         MediumInterface \"\" \"fog\"\nLightSource \"infinite\" \"rgb L\" [1 1 1]\n\
         MediumInterface \"\" \"\"\nMaterial \"matte\" \"rgb Kd\" [0.5 0.5 0.5]\nShape \"sphere\"\nWorldEnd\n"
    ))
}

/// Light from infinity through a medium with no boundary: every estimator takes the medium to
/// end where [`Scene::media_sphere`] ends, so the path tracer with light sampling (its shadow
/// rays to the environment's far point) and without (its escaping rays' free flights), BDPT
/// (the environment's emitted rays start where the fog ends, and their first vertices'
/// densities assume it) and Veach MLT (the walks' escaping free flights, and T) agree: 8 runs
/// each, [`agreement`] with 4×4-pixel blocks. Before the media sphere, shadow rays crossed the
/// fog to a finite far point while escaping rays' free flights ran to infinity (where every
/// channel with σt > 0 scatters), so the path tracer without light sampling lost the red and
/// green of the environment that the one with it saw. Negative control: the path tracer's
/// image of the scene with 3× the absorption disagrees.
#[test]
fn light_from_infinity_crosses_an_unbounded_medium_alike_in_every_estimator() {
    let scene = unbounded_fog_scene(1.0);
    assert_eq!(scene.camera_medium, Some(0));
    let k = 8;
    let nee: Vec<Image> = (0..k).map(|i| volpath_image(&scene, 64, 2100 + i, 6, true)).collect();
    let escapes: Vec<Image> = (0..k).map(|i| volpath_image(&scene, 64, 2200 + i, 6, false)).collect();
    assert_agree("volpath with light sampling vs without", &nee, &escapes, 4);
    let bdpt = runs(&scene, "bdpt", k, 2300, 32, 6);
    assert_agree("bdpt vs volpath", &bdpt, &nee, 4);
    let mlt = runs(&scene, "mlt", k, 2400, 256, 6);
    assert_agree("mlt vs bdpt", &mlt, &bdpt, 4);
    let darker: Vec<Image> = (0..k)
        .map(|i| volpath_image(&unbounded_fog_scene(3.0), 64, 2500 + i, 6, true))
        .collect();
    assert_disagree(
        "volpath vs volpath with 3× the absorption",
        &nee,
        &darker,
        4,
        "the agreement test does not see 3× the absorption",
    );
}

/// A non-absorbing medium inside a clear glass sphere (Kr = Kt = 1 conserves energy): still a
/// white furnace, through refraction and total internal reflection.
#[test]
fn white_furnace_in_a_medium_inside_glass() {
    let sphere = "AttributeBegin\nMediumInterface \"fog\" \"\"\nMaterial \"glass\" \"float index\" 1.5\nShape \"sphere\"\nAttributeEnd";
    let scene = furnace_scene(FOG, "", sphere);
    assert_furnace("medium in glass", &volpath_image(&scene, 64, 7, 10_000, true));
}

/// A purely absorbing sphere in front of a constant environment: the camera rays through its
/// centre (a 0.2° field of view at distance 10 from a sphere of radius 3: chords of 6 within
/// 2e-4) see exp(−σa · 6). Free-flight sampling makes each sample 0 or Tr / avg(Tr): 64 pixels
/// of 256 samples give the mean and its standard error.
#[test]
fn absorbing_sphere_is_beer_lambert_through_its_centre() {
    let media =
        "MakeNamedMedium \"ink\" \"string type\" \"homogeneous\" \"rgb sigma_a\" [0.2 0.5 0.9] \"rgb sigma_s\" [0 0 0]";
    let sphere = "AttributeBegin\nMediumInterface \"ink\" \"\"\nMaterial \"\"\nShape \"sphere\" \"float radius\" 3\nAttributeEnd";
    let scene = scene_from_str(&format!(
        "LookAt 0 0 -10 0 0 0 0 1 0\nCamera \"perspective\" \"float fov\" 0.2\nSampler \"random\"\n\
         Film \"image\" \"integer xresolution\" 8 \"integer yresolution\" 8\n\
         WorldBegin\n{media}\nLightSource \"infinite\" \"rgb L\" [1 1 1]\n{sphere}\nWorldEnd\n"
    ));
    let img = volpath_image(&scene, 256, 8, 5, true);
    let exact = [0.2f64, 0.5, 0.9].map(|s| (-s * 6.0).exp());
    let (m, se) = mean_se_rgb(img.pixels.len(), |i| img.pixels[i]);
    assert_within("absorbing sphere", m, se, exact, 2e-4);
}

/// A scene where light sampling matters: a matte floor and an area light in a sphere of haze (a
/// grid), and a glass sphere filled with an absorbing, scattering smoke. The path tracer
/// with light sampling and MIS against the same path tracer with light found only by its own
/// directions (no light sampling, no MIS: they share the medium and BSDF sampling, nothing
/// else): 6 seeds each, image means within 4σ and 4×4-pixel blocks within 5σ.
#[test]
fn light_sampling_agrees_with_brute_force_in_media() {
    let scene = scene_from_str(
        "LookAt 0 1.5 -5 0 0.5 0 0 1 0\nCamera \"perspective\" \"float fov\" 45\n\
         Sampler \"random\"\nPixelFilter \"box\" \"float xwidth\" 0.5 \"float ywidth\" 0.5\n\
         Film \"image\" \"integer xresolution\" 16 \"integer yresolution\" 16\n\
         WorldBegin\n\
         MakeNamedMedium \"smoke\" \"string type\" \"homogeneous\" \"rgb sigma_a\" [0.4 0.2 0.1] \"rgb sigma_s\" [1 1.5 2] \"float g\" 0.4\n\
         MakeNamedMedium \"haze\" \"string type\" \"heterogeneous\" \"rgb sigma_a\" [0.1 0.1 0.1] \"rgb sigma_s\" [0.6 0.8 1.0] \
           \"integer nx\" 2 \"integer ny\" 1 \"integer nz\" 2 \"float density\" [0.5 1 1.5 0.2] \"point p0\" [-3 -1 -3] \"point p1\" [3 3 3]\n\
         LightSource \"infinite\" \"rgb L\" [0.1 0.1 0.1]\n\
         AttributeBegin\nAreaLightSource \"diffuse\" \"rgb L\" [6 6 6]\nMediumInterface \"haze\"\nTranslate 0.8 2 0\nShape \"sphere\" \"float radius\" 0.5\nAttributeEnd\n\
         AttributeBegin\nMediumInterface \"haze\" \"\"\nMaterial \"none\"\nTranslate 0 1 0\nShape \"sphere\" \"float radius\" 2.2\nAttributeEnd\n\
         AttributeBegin\nMediumInterface \"smoke\" \"haze\"\nMaterial \"glass\" \"float index\" 1.33\nTranslate -0.3 0.5 0\nShape \"sphere\" \"float radius\" 0.7\nAttributeEnd\n\
         AttributeBegin\nMediumInterface \"haze\"\nMaterial \"matte\" \"rgb Kd\" [0.6 0.5 0.4]\n\
           Shape \"trianglemesh\" \"integer indices\" [0 1 2 0 2 3] \"point P\" [-1.2 -0.2 -1.2  1.2 -0.2 -1.2  1.2 -0.2 1.2  -1.2 -0.2 1.2]\nAttributeEnd\n\
         WorldEnd\n",
    );
    assert!(scene.has_media());
    let k = 6;
    let nee: Vec<Image> = (0..k).map(|s| volpath_image(&scene, 128, 300 + s, 8, true)).collect();
    let brute: Vec<Image> = (0..k).map(|s| volpath_image(&scene, 256, 400 + s, 8, false)).collect();
    match agreement("light sampling vs brute force", &nee, &brute, 4) {
        Ok(a) => eprintln!("{a}"),
        Err(e) => panic!("{e}"),
    }
    let m = nee.iter().map(mean_lum).sum::<f64>() / k as f64;
    assert!(m > 0.02, "the scene is lit: {m}");
}

/// A small render through a constant grid equals one through the homogeneous medium with the
/// same coefficients (the grid's constant region, [-1, 1]³, holds the fog's sphere): the two
/// share the integrator but not the medium's sampling (free-flight vs delta tracking).
#[test]
fn constant_grid_renders_as_homogeneous() {
    let coeffs = "\"rgb sigma_a\" [0.3 0.2 0.1] \"rgb sigma_s\" [0.8 1.2 1.6] \"float g\" 0.5";
    let homogeneous = format!("MakeNamedMedium \"fog\" \"string type\" \"homogeneous\" {coeffs}");
    let grid = format!(
        "MakeNamedMedium \"fog\" \"string type\" \"heterogeneous\" {coeffs} \"integer nx\" 2 \"integer ny\" 2 \
         \"integer nz\" 2 \"point p0\" [-2 -2 -2] \"point p1\" [2 2 2] \"float density\" [1 1 1 1 1 1 1 1]"
    );
    let sphere = "AttributeBegin\nMediumInterface \"fog\" \"\"\nMaterial \"none\"\nShape \"sphere\" \"float radius\" 0.999\nAttributeEnd\n\
                  AttributeBegin\nAreaLightSource \"diffuse\" \"rgb L\" [4 4 4]\nTranslate 0 2.5 0\nShape \"sphere\" \"float radius\" 0.5\nAttributeEnd";
    let a = furnace_scene(&homogeneous, "", sphere);
    let b = furnace_scene(&grid, "", sphere);
    let k = 6;
    let ia: Vec<Image> = (0..k).map(|s| volpath_image(&a, 32, 500 + s, 20, true)).collect();
    let ib: Vec<Image> = (0..k).map(|s| volpath_image(&b, 32, 600 + s, 20, true)).collect();
    match agreement("homogeneous vs constant grid", &ia, &ib, 4) {
        Ok(a) => eprintln!("{a}"),
        Err(e) => panic!("{e}"),
    }
}

// ---------------------------------------------------------------- the scene format

fn load_err(text: &str) -> String {
    match render::scene::load_scene_str(text, std::path::Path::new("test.pbrt"), &Default::default()) {
        Ok(_) => panic!("expected an error for {text:?}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn medium_parameters_are_read_as_pbrt_v3_reads_them() {
    let scene = scene_from_str(
        "Camera \"perspective\"\nWorldBegin\n\
         MakeNamedMedium \"d\" \"string type\" \"homogeneous\"\n\
         MakeNamedMedium \"p\" \"string type\" \"homogeneous\" \"string preset\" \"Ketchup\" \"float scale\" 2\n\
         MakeNamedMedium \"s\" \"string type\" \"homogeneous\" \"rgb sigma_a\" [1 2 3] \"spectrum sigma_s\" [400 1 700 1] \"float g\" -0.25\n\
         WorldEnd\n",
    );
    let h = |i: usize| match &scene.media[i].kind {
        MediumKind::Homogeneous(h) => h.clone(),
        k => panic!("{k:?}"),
    };
    assert_eq!(h(0).sigma_a, Rgb::new(0.0011, 0.0024, 0.014), "pbrt-v3's default");
    assert_eq!(h(0).sigma_s, Rgb::new(2.55, 3.21, 3.77));
    assert_eq!(scene.media[0].phase.g, 0.0);
    assert_eq!(h(1).sigma_a, Rgb::new(0.061, 0.97, 1.45) * 2.0, "Ketchup's σa, scaled");
    assert_eq!(h(1).sigma_s, Rgb::new(0.18, 0.07, 0.03) * 2.0);
    assert_eq!(h(2).sigma_a, Rgb::new(1.0, 2.0, 3.0));
    // A sampled spectrum goes through the CIE matching functions (a flat one is not exactly
    // grey in sRGB).
    assert!(h(2).sigma_s.to_array().iter().all(|&c| c > 0.5), "{:?}", h(2).sigma_s);
    assert_eq!(scene.media[2].phase.g, -0.25);
    assert!(
        scene.warnings.iter().all(|w| !w.contains("unused")),
        "{:?}",
        scene.warnings
    );
}

#[test]
fn medium_errors_name_file_line_and_column() {
    let base = |m: &str| format!("Camera \"perspective\"\nWorldBegin\n  {m}\nWorldEnd\n");
    let cases = [
        ("MakeNamedMedium \"m\" \"string type\" \"smoke\"", "unknown medium type \"smoke\""),
        ("MakeNamedMedium \"m\" \"string type\" \"homogeneous\" \"string preset\" \"Ketchupp\"", "unknown preset"),
        ("MakeNamedMedium \"m\" \"string type\" \"homogeneous\" \"float g\" 1", "\"g\" is 1"),
        ("MakeNamedMedium \"m\" \"string type\" \"homogeneous\" \"rgb sigma_a\" [-1 0 0]", "non-negative"),
        ("MakeNamedMedium \"m\" \"string type\" \"heterogeneous\" \"integer nx\" 2", "needs \"float density\""),
        (
            "MakeNamedMedium \"m\" \"string type\" \"heterogeneous\" \"integer nx\" 2 \"float density\" [1 2 3]",
            "\"density\" has 3 values",
        ),
        (
            "MakeNamedMedium \"m\" \"string type\" \"heterogeneous\" \"float density\" [-1]",
            "finite and non-negative",
        ),
        (
            "MakeNamedMedium \"m\" \"string type\" \"heterogeneous\" \"float density\" [1] \"point p0\" [0 0 0] \"point p1\" [1 0 1]",
            "is empty",
        ),
    ];
    for (line, message) in cases {
        let e = load_err(&base(line));
        assert!(e.starts_with("test.pbrt:3:3: "), "{line}: {e}");
        assert!(e.contains(message), "{line}: {e}");
    }
    // An unused parameter is a warning, not dropped silently.
    let scene = scene_from_str(&base(
        "MakeNamedMedium \"m\" \"string type\" \"homogeneous\" \"float density\" [1]",
    ));
    assert!(
        scene
            .warnings
            .iter()
            .any(|w| w.contains("test.pbrt:3:3") && w.contains("density")),
        "{:?}",
        scene.warnings
    );
}

// ---------------------------------------------------------------- BDPT, PSSMLT, MMLT in media

/// A white furnace seen by BDPT: a non-absorbing homogeneous medium in a unit sphere (no
/// material) and, separately, inside clear glass, under a constant environment of radiance 1.
/// Every (s, t) strategy with its transmittance and MIS weight must add up to exactly 1 per
/// pixel (depth 64 leaves out a negligible share of paths: the optical radius is at most 2).
#[test]
fn bdpt_white_furnace_in_media() {
    let boundary = "AttributeBegin\nMediumInterface \"fog\" \"\"\nMaterial \"none\"\nShape \"sphere\"\nAttributeEnd";
    let scene = furnace_scene(FOG, "", boundary);
    assert_furnace("bdpt, homogeneous", &render_image(&scene, "bdpt", 32, 11, Some(64)));
    let glass = "AttributeBegin\nMediumInterface \"fog\" \"\"\nMaterial \"glass\" \"float index\" 1.5\nShape \"sphere\"\nAttributeEnd";
    let scene = furnace_scene(FOG, "", glass);
    assert_furnace("bdpt, medium in glass", &render_image(&scene, "bdpt", 64, 12, Some(64)));
    // Thinner fog: from inside a sphere of radius 6, FOG would take more than 64 scatterings
    // to leave for a noticeable share of paths.
    let thin = "MakeNamedMedium \"fog\" \"string type\" \"homogeneous\" \"rgb sigma_a\" [0 0 0] \
                \"rgb sigma_s\" [0.3 0.2 0.1] \"float g\" 0.6";
    let camera_inside = "AttributeBegin\nMediumInterface \"fog\" \"\"\nMaterial \"none\"\nShape \"sphere\" \"float radius\" 6\nAttributeEnd";
    let scene = furnace_scene(thin, "MediumInterface \"fog\"", camera_inside);
    assert_furnace(
        "bdpt, camera in the medium",
        &render_image(&scene, "bdpt", 32, 13, Some(64)),
    );
}

/// The scene of [`light_sampling_agrees_with_brute_force_in_media`] at `res`²: a grid haze
/// bounded by a material-less sphere, around an area light, a matte floor and a glass sphere
/// filled with smoke (a medium inside glass); `smoke_scale` scales the smoke's σs.
fn haze_scene(res: u32, smoke_scale: f32) -> Scene {
    let ss = [1.0f32, 1.5, 2.0].map(|x| x * smoke_scale);
    scene_from_str(&format!(
        "LookAt 0 1.5 -5 0 0.5 0 0 1 0\nCamera \"perspective\" \"float fov\" 45\n\
         Sampler \"random\"\nPixelFilter \"box\" \"float xwidth\" 0.5 \"float ywidth\" 0.5\n\
         Film \"image\" \"integer xresolution\" {res} \"integer yresolution\" {res}\n\
         WorldBegin\n\
         MakeNamedMedium \"smoke\" \"string type\" \"homogeneous\" \"rgb sigma_a\" [0.4 0.2 0.1] \"rgb sigma_s\" [{} {} {}] \"float g\" 0.4\n\
         MakeNamedMedium \"haze\" \"string type\" \"heterogeneous\" \"rgb sigma_a\" [0.1 0.1 0.1] \"rgb sigma_s\" [0.6 0.8 1.0] \
           \"integer nx\" 2 \"integer ny\" 1 \"integer nz\" 2 \"float density\" [0.5 1 1.5 0.2] \"point p0\" [-3 -1 -3] \"point p1\" [3 3 3]\n\
         LightSource \"infinite\" \"rgb L\" [0.1 0.1 0.1]\n\
         AttributeBegin\nAreaLightSource \"diffuse\" \"rgb L\" [6 6 6]\nMediumInterface \"haze\"\nTranslate 0.8 2 0\nShape \"sphere\" \"float radius\" 0.5\nAttributeEnd\n\
         AttributeBegin\nMediumInterface \"haze\" \"\"\nMaterial \"none\"\nTranslate 0 1 0\nShape \"sphere\" \"float radius\" 2.2\nAttributeEnd\n\
         AttributeBegin\nMediumInterface \"smoke\" \"haze\"\nMaterial \"glass\" \"float index\" 1.33\nTranslate -0.3 0.5 0\nShape \"sphere\" \"float radius\" 0.7\nAttributeEnd\n\
         AttributeBegin\nMediumInterface \"haze\"\nMaterial \"matte\" \"rgb Kd\" [0.6 0.5 0.4]\n\
           Shape \"trianglemesh\" \"integer indices\" [0 1 2 0 2 3] \"point P\" [-1.2 -0.2 -1.2  1.2 -0.2 -1.2  1.2 -0.2 1.2  -1.2 -0.2 1.2]\nAttributeEnd\n\
         WorldEnd\n",
        ss[0], ss[1], ss[2]
    ))
}

/// A closed matte box holding a ball of homogeneous forward-scattering fog (bounded by a
/// material-less sphere) with the camera inside it, lit by a spot light outside the fog (in
/// vacuum) shining down through it past a matte sphere: a light shaft, seen from inside the
/// medium, where the spot (a delta light) is reached only by connections through the fog's
/// boundary. (A point or spot light *inside* a medium gives the path tracer's light sampling
/// infinite variance near the light, ∫ dV / d⁴: its images of such a scene cannot serve as a
/// reference at a few runs.) `absorption` scales σa.
pub(crate) fn fog_box_scene(res: u32, absorption: f32) -> Scene {
    scene_from_str(&fog_box_scene_text(res, absorption))
}

/// A quad (two triangles) as a pbrt-v3 `trianglemesh`.
fn quad(p: [[f32; 3]; 4]) -> String {
    let pts: Vec<String> = p.iter().map(|v| format!("{} {} {}", v[0], v[1], v[2])).collect();
    format!(
        "Shape \"trianglemesh\" \"integer indices\" [0 1 2 0 2 3] \"point P\" [{}]\n",
        pts.join("  ")
    )
}

/// The six inward-facing walls of the box [−1, 1]³.
fn box_walls() -> String {
    [
        quad([[-1., -1., -1.], [1., -1., -1.], [1., -1., 1.], [-1., -1., 1.]]),
        quad([[-1., 1., -1.], [-1., 1., 1.], [1., 1., 1.], [1., 1., -1.]]),
        quad([[-1., -1., 1.], [1., -1., 1.], [1., 1., 1.], [-1., 1., 1.]]),
        quad([[-1., -1., -1.], [-1., 1., -1.], [1., 1., -1.], [1., -1., -1.]]),
        quad([[-1., -1., -1.], [-1., -1., 1.], [-1., 1., 1.], [-1., 1., -1.]]),
        quad([[1., -1., -1.], [1., 1., -1.], [1., 1., 1.], [1., -1., 1.]]),
    ]
    .concat()
}

/// The text of [`fog_box_scene`].
fn fog_box_scene_text(res: u32, absorption: f32) -> String {
    let walls = box_walls();
    let sa = [0.1f32, 0.2, 0.3].map(|x| x * absorption);
    format!(
        "MediumInterface \"fog\"\nLookAt 0 0 -0.9 0 0 0 0 1 0\nCamera \"perspective\" \"float fov\" 70\n\
         Sampler \"random\"\nPixelFilter \"box\" \"float xwidth\" 0.5 \"float ywidth\" 0.5\n\
         Film \"image\" \"integer xresolution\" {res} \"integer yresolution\" {res}\n\
         WorldBegin\n\
         MakeNamedMedium \"fog\" \"string type\" \"homogeneous\" \"rgb sigma_a\" [{} {} {}] \"rgb sigma_s\" [0.8 0.8 0.8] \"float g\" 0.5\n\
         MediumInterface \"\" \"\"\n\
         LightSource \"spot\" \"point from\" [0.3 0.95 0.3] \"point to\" [0.3 -1 0.3] \"float coneangle\" 25 \"float conedeltaangle\" 5 \"rgb I\" [4 4 4]\n\
         AttributeBegin\nMaterial \"matte\" \"rgb Kd\" [0.7 0.6 0.5]\n{walls}AttributeEnd\n\
         AttributeBegin\nMediumInterface \"fog\" \"\"\nMaterial \"none\"\nTranslate 0 -0.2 -0.2\nShape \"sphere\" \"float radius\" 0.76\nAttributeEnd\n\
         AttributeBegin\nMaterial \"matte\" \"rgb Kd\" [0.3 0.5 0.7]\nTranslate -0.3 -0.6 0.4\nShape \"sphere\" \"float radius\" 0.35\nAttributeEnd\n\
         WorldEnd\n",
        sa[0], sa[1], sa[2]
    )
}

/// The fog box's walls, sphere and spot light without any medium, with a pane of no material
/// (pbrt-v3's `"none"`) across the box between the camera and the rest: every connection to the
/// camera crosses it. (Before the path core let connections pass through such surfaces, BDPT
/// lost every strategy that connects across the pane: the volumetric-caustic scene's open front
/// wall is one, and BDPT's image of it without its gas came out a third too dark.)
fn pane_scene(res: u32) -> Scene {
    let text = fog_box_scene_text(res, 1.0)
        .replace("MediumInterface \"fog\"\n", "")
        .replace(
            "AttributeBegin\nMediumInterface \"fog\" \"\"\nMaterial \"none\"\nTranslate 0 -0.2 -0.2\nShape \"sphere\" \"float radius\" 0.76\nAttributeEnd\n",
            "AttributeBegin\nMaterial \"none\"\nShape \"trianglemesh\" \"integer indices\" [0 1 2 0 2 3] \"point P\" [-1 -1 -0.6  1 -1 -0.6  1 1 -0.6  -1 1 -0.6]\nAttributeEnd\n",
        );
    let text: String = text
        .lines()
        .filter(|l| !l.starts_with("MakeNamedMedium"))
        .map(|l| format!("{l}\n"))
        .collect();
    let scene = scene_from_str(&text);
    assert!(
        !scene.has_media() && scene.pass_through && text.contains("-1 -1 -0.6"),
        "{text}"
    );
    scene
}

/// `k` independent images of `scene` by `integrator` (seeds from `seed0`): spp per pixel for
/// BDPT and the path tracer, mutations per pixel for the chains (each run its own bootstrap).
/// `"mlt-bidirectional"` is Veach MLT with the bidirectional mutation alone and plain f*;
/// `"mlt-propagation"`, `"mlt-multichain"` and `"mlt-lens-subpath"` give that mutation 70% of
/// the steps (the bidirectional mutation the rest, and all of them on paths the other cannot
/// move).
fn runs(scene: &Scene, integrator: &str, k: u64, seed0: u64, spp: u32, depth: u32) -> Vec<Image> {
    (0..k)
        .map(|i| {
            let chains = matches!(
                integrator,
                "pssmlt"
                    | "mmlt"
                    | "mlt"
                    | "mlt-bidirectional"
                    | "mlt-propagation"
                    | "mlt-multichain"
                    | "mlt-lens-subpath"
            );
            let bidirectional_only = integrator == "mlt-bidirectional";
            let propagation = integrator == "mlt-propagation";
            let multichain = integrator == "mlt-multichain";
            let lens_subpath = integrator == "mlt-lens-subpath";
            let integrator = if chains && integrator.starts_with("mlt") {
                "mlt"
            } else {
                integrator
            };
            let req = render::run::RenderRequest {
                integrator: Some(integrator.parse().unwrap()),
                seed: seed0 + i,
                max_depth: Some(depth),
                spp: (!chains).then_some(spp),
                mpp: chains.then_some(spp as u64),
                bootstrap: chains.then_some(20_000),
                // Veach MLT's chains each carry b/M of the image, M = chains: 512 of them keep
                // a chain's share of a 4×4 block at 3% (with 128 it was 13%, and one chain on
                // a bright path failed a block at 5σ).
                chains: chains.then_some(if integrator == "mlt" { 512 } else { 128 }),
                // Veach MLT with its bidirectional mutation alone, or with the propagation
                // perturbation's points in a medium moved in most steps; plain f*.
                mutations: match (bidirectional_only, propagation, multichain, lens_subpath) {
                    (true, _, _, _) => Some("bidirectional=1".to_string()),
                    (_, true, _, _) => Some("bidirectional=0.3,propagation_perturbation=0.7".to_string()),
                    (_, _, true, _) => Some("bidirectional=0.3,multi_chain_perturbation=0.7".to_string()),
                    (_, _, _, true) => Some("bidirectional=0.3,lens_subpath=0.7".to_string()),
                    _ => None,
                },
                two_stage: (bidirectional_only || propagation || multichain || lens_subpath).then_some(false),
                ..Default::default()
            };
            render::run::render(scene, &req, &AtomicBool::new(false), &|_, _| {})
                .expect("render")
                .image
        })
        .collect()
}

/// A negative control of [`agreement`]: `a` and `b` must disagree (`missed` says what the test
/// would have missed otherwise).
fn assert_disagree(name: &str, a: &[Image], b: &[Image], block: usize, missed: &str) {
    match agreement(name, a, b, block) {
        Err(e) => eprintln!("negative control, as it should: {e}"),
        Ok(account) => panic!("{missed}: {account}"),
    }
}

fn assert_agree(name: &str, a: &[Image], b: &[Image], block: usize) {
    match agreement(name, a, b, block) {
        Ok(account) => eprintln!("{account}"),
        Err(e) => panic!("{e}"),
    }
}

/// BDPT (every strategy through media: medium vertices, connections with transmittance) and
/// the volumetric path tracer agree on a grid haze with a smoke-filled glass sphere, and on a
/// fog ball with the camera inside it, lit by a spot light, and on that scene without media but
/// with a pane without material in front of the camera ([`pane_scene`]): 8 independent runs each,
/// image means within 4σ and 8×8-pixel blocks within 5σ ([`agreement`]). Negative control: the
/// same test fails against the path tracer's image of the fog box with 20% more absorption
/// (6% darker; 15% more *scattering* barely changes this image, in-scattering making up for
/// extinction).
#[test]
fn bdpt_agrees_with_the_volumetric_path_tracer() {
    let k = 8;
    let haze = haze_scene(16, 1.0);
    let bd = runs(&haze, "bdpt", k, 700, 64, 8);
    let pt = runs(&haze, "volpath", k, 800, 128, 8);
    assert_agree("haze: bdpt vs volpath", &bd, &pt, 8);
    let fog = fog_box_scene(16, 1.0);
    let bd = runs(&fog, "bdpt", k, 900, 64, 6);
    let pt = runs(&fog, "volpath", k, 1000, 128, 6);
    assert_agree("fog box: bdpt vs volpath", &bd, &pt, 8);
    let pane = pane_scene(16);
    let bd_pane = runs(&pane, "bdpt", k, 1400, 32, 6);
    let pt_pane = runs(&pane, "volpath", k, 1500, 64, 6);
    assert_agree("pane without material: bdpt vs volpath", &bd_pane, &pt_pane, 8);
    let darker = runs(&fog_box_scene(16, 1.2), "volpath", k, 1100, 128, 6);
    assert_disagree(
        "fog box: bdpt vs volpath with 20% more absorption",
        &bd,
        &darker,
        8,
        "the agreement test does not see 20% more absorption (6% darker)",
    );
}

/// PSSMLT and MMLT, which run on BDPT's path core, agree with BDPT in media (the two scenes of
/// [`bdpt_agrees_with_the_volumetric_path_tracer`]; 8 runs each, every run its own bootstrap
/// and chains, so runs are independent).
#[test]
fn pssmlt_and_mmlt_agree_with_bdpt_in_media() {
    let k = 8;
    for (name, scene, depth) in [("haze", haze_scene(16, 1.0), 8), ("fog box", fog_box_scene(16, 1.0), 6)] {
        let bd = runs(&scene, "bdpt", k, 1200, 64, depth);
        for integrator in ["pssmlt", "mmlt"] {
            let img = runs(&scene, integrator, k, 1300, 64, depth);
            assert_agree(&format!("{name}: {integrator} vs bdpt"), &img, &bd, 8);
        }
    }
}

// ---------------------------------------------------------------- Veach MLT in media

/// A closed matte box holding a ball of homogeneous gas (bounded by a material-less sphere),
/// lit by a 20 cm area light under the ceiling, outside the gas, above a clear glass sphere
/// (vacuum inside) in the gas that focuses its light into a cone in it: a volumetric caustic
/// (paths L S S M … E), the gas seen through the sphere (… M S S E), single and multiple
/// scattering. The class of `../shared/scenes/volumetric-caustic`, small. (Its light is 6 mm
/// and inside the gas; here a light inside the gas would give BDPT's connections from the
/// points next to it a heavy tail, ∫ dV / d⁴, and with a 6 cm light 300 times brighter than
/// the image its glints in the sphere, one camera sample in 10⁴–10⁵, made the means of 8 runs
/// of every integrator heavy-tailed: no reference.) `smoke` fills the glass sphere with a
/// denser medium instead of vacuum (a medium inside glass); `absorption` scales the gas's σa.
pub(crate) fn gas_box_scene(res: u32, smoke: bool, absorption: f32) -> Scene {
    let sa = 0.05 * absorption;
    let gas = format!(
        "MakeNamedMedium \"gas\" \"string type\" \"homogeneous\" \"rgb sigma_a\" [{sa} {sa} {sa}] \"rgb sigma_s\" [0.6 0.5 0.4] \"float g\" 0.3"
    );
    gas_box_with(res, &gas, smoke)
}

/// [`gas_box_scene`] with its gas a grid: the same coefficients, scaled by densities 0.2–1.8
/// that vary along every axis on a 4×3×5 grid over the gas ball's bounding box, and
/// `absorption` scaling σa. (The density falls to 0 within half a voxel of the box's faces, so
/// the ball's edge is thinner.)
pub(crate) fn grid_gas_box_scene(res: u32, absorption: f32) -> Scene {
    let sa = 0.05 * absorption;
    let (nx, ny, nz) = (4, 3, 5);
    let density: Vec<String> = (0..nx * ny * nz)
        .map(|i| {
            let (x, y, z) = (i % nx, i / nx % ny, i / (nx * ny));
            let d = 0.2 + 1.6 * (((x * 7 + y * 3 + z * 5) % 9) as f32 / 8.0);
            format!("{d}")
        })
        .collect();
    let gas = format!(
        "MakeNamedMedium \"gas\" \"string type\" \"heterogeneous\" \"rgb sigma_a\" [{sa} {sa} {sa}] \"rgb sigma_s\" [0.6 0.5 0.4] \"float g\" 0.3 \
         \"integer nx\" {nx} \"integer ny\" {ny} \"integer nz\" {nz} \"point p0\" [-0.8 -1 -0.6] \"point p1\" [0.8 0.6 1] \
         \"float density\" [{}]",
        density.join(" ")
    );
    gas_box_with(res, &gas, false)
}

/// The gas box with the gas medium named "gas" defined by `gas` (a `MakeNamedMedium` line).
fn gas_box_with(res: u32, gas: &str, smoke: bool) -> Scene {
    let walls = box_walls();
    let h = 0.1;
    let light = quad([
        [-h, 0.97, 0.2 - h],
        [h, 0.97, 0.2 - h],
        [h, 0.97, 0.2 + h],
        [-h, 0.97, 0.2 + h],
    ]);
    let inside = if smoke { "smoke" } else { "" };
    scene_from_str(&format!(
        "LookAt 0 0 -0.9 0 0 0 0 1 0\nCamera \"perspective\" \"float fov\" 70\n\
         Sampler \"random\"\nPixelFilter \"box\" \"float xwidth\" 0.5 \"float ywidth\" 0.5\n\
         Film \"image\" \"integer xresolution\" {res} \"integer yresolution\" {res}\n\
         WorldBegin\n\
         {gas}\n\
         MakeNamedMedium \"smoke\" \"string type\" \"homogeneous\" \"rgb sigma_a\" [0.3 0.5 0.2] \"rgb sigma_s\" [2 2.5 3] \"float g\" -0.2\n\
         AttributeBegin\nMaterial \"matte\" \"rgb Kd\" [0.6 0.6 0.6]\n{walls}AttributeEnd\n\
         AttributeBegin\nAreaLightSource \"diffuse\" \"rgb L\" [30 30 30]\n{light}AttributeEnd\n\
         AttributeBegin\nMediumInterface \"gas\" \"\"\nMaterial \"none\"\n\
           Translate 0 -0.2 0.2\nShape \"sphere\" \"float radius\" 0.8\nAttributeEnd\n\
         AttributeBegin\nMediumInterface \"{inside}\" \"gas\"\nMaterial \"glass\" \"float index\" 1.5\n\
           Translate 0 0.15 0.2\nShape \"sphere\" \"float radius\" 0.25\nAttributeEnd\n\
         WorldEnd\n"
    ))
}

/// `k` runs each of Veach MLT's variants (default, the bidirectional mutation alone, the
/// propagation and the multi-chain perturbations and the lens subpath mutation, which draws the
/// camera ray's free flight, in 70% of the steps they can take; 256 mutations per pixel) against `k` BDPT runs (64 spp) of `scene`, depth 6, [`agreement`] with 4×4-pixel
/// blocks; seeds from `seed0` (BDPT), `seed0 + 100` (MLT), `seed0 + 200` (the negative control:
/// the last variant against BDPT's image of `darker`, the scene with 3× the absorption).
fn mlt_variants_agree_with_bdpt(label: &str, scene: &Scene, darker: &Scene, k: u64, seed0: u64) {
    let bd = runs(scene, "bdpt", k, seed0, 64, 6);
    let mut last = Vec::new();
    for integrator in [
        "mlt",
        "mlt-bidirectional",
        "mlt-propagation",
        "mlt-multichain",
        "mlt-lens-subpath",
    ] {
        let img = runs(scene, integrator, k, seed0 + 100, 256, 6);
        assert_agree(&format!("{label}: {integrator} vs bdpt"), &img, &bd, 4);
        last = img;
    }
    let darker = runs(darker, "bdpt", k, seed0 + 200, 64, 6);
    assert_disagree(
        &format!("{label}: mlt vs bdpt with 3× the absorption"),
        &last,
        &darker,
        4,
        "the agreement test does not see 3× the absorption",
    );
}

/// Veach's path-space MLT agrees with BDPT in homogeneous media: the gas box's volumetric
/// caustic ([`gas_box_scene`]), the same with a smoke-filled sphere (a medium inside glass),
/// and the fog box (a spot light outside the fog, the camera inside it: [`fog_box_scene`]), with its default
/// mutations, with the bidirectional mutation alone, whose T counts the media's free-flight
/// sampling, with the propagation perturbation moving points in the gas in 70% of the
/// steps, and with the multi-chain perturbation in 70% of the steps of the paths it moves (the
/// gas seen through the sphere and lit through it or by its reflection: L S S M E,
/// L D S S M E, L M S S M E, with a medium chain end kept at its distance), and with the lens
/// subpath mutation in 70% of the steps (8 runs each, [`agreement`] with 4×4-pixel blocks: the image mean is
/// b, so the blocks are what see a wrong T). Negative control: the comparison fails
/// against BDPT's image of the gas box with 3× the gas's absorption (σa 0.15 instead of 0.05).
#[test]
fn veach_mlt_agrees_with_bdpt_in_homogeneous_media() {
    let k = 8;
    mlt_variants_agree_with_bdpt(
        "gas box",
        &gas_box_scene(16, false, 1.0),
        &gas_box_scene(16, false, 3.0),
        k,
        1600,
    );
    for (name, scene, depth) in [
        ("smoke in glass", gas_box_scene(16, true, 1.0), 6),
        ("fog box", fog_box_scene(16, 1.0), 6),
    ] {
        let bd = runs(&scene, "bdpt", k, 1900, 64, depth);
        let img = runs(&scene, "mlt", k, 2000, 256, depth);
        assert_agree(&format!("{name}: mlt vs bdpt"), &img, &bd, 4);
    }
}

/// Veach's path-space MLT agrees with BDPT in a grid medium: the gas box with its gas a grid
/// ([`grid_gas_box_scene`]), where f takes the transmittance from the grid's exact optical
/// depth and T the densities of delta tracking (`Medium::free_flight`), with the default
/// mutations, the bidirectional mutation alone, and the propagation and multi-chain
/// perturbations and the lens subpath mutation in 70% of the steps they can take (16 runs each, [`agreement`] with 4×4-pixel blocks). Negative control: the
/// comparison fails against BDPT's image of the grid gas box with 3× the gas's absorption.
/// (Before this test, `--integrator mlt` refused scenes with a grid medium.) Why 16 runs: a
/// block's mean over runs of the propagation-heavy mix is skewed (128 steps per chain, mostly
/// small moves); with 8 runs (seeds 2200–2207) one block came out at 5.6 of its estimated σ,
/// from a sample spread that was small by chance, while 32 runs of other seeds put the same
/// block at 1.001 ± 0.011 of BDPT's.
#[test]
fn veach_mlt_agrees_with_bdpt_in_a_grid_medium() {
    mlt_variants_agree_with_bdpt(
        "grid gas box",
        &grid_gas_box_scene(16, 1.0),
        &grid_gas_box_scene(16, 3.0),
        16,
        2100,
    );
}

/// Selective MLT in homogeneous media: the gas box ([`gas_box_scene`]) with τ = 0.01 × 16 spp ×
/// the image's mean, which gives the chains about a fifth of the light (both sides of the split
/// evaluate c(x̄) with the media's transmittance and free-flight densities), against BDPT:
/// 8 runs each, [`agreement`] with 4×4-pixel blocks; every seed drawn from the pass is a chain
/// state. Negative control: the pass alone (the image without the chains' part) fails.
#[test]
fn selective_mlt_agrees_with_bdpt_in_homogeneous_media() {
    let k = 8;
    let gas = gas_box_scene(16, false, 1.0);
    let bd = runs(&gas, "bdpt", k, 2400, 64, 6);
    let (mut images, mut passes, mut share) = (Vec::new(), Vec::new(), 0.0);
    for i in 0..k {
        let req = render::run::RenderRequest {
            integrator: Some("mlt".parse().unwrap()),
            seed: 2500 + i,
            max_depth: Some(6),
            mpp: Some(256),
            chains: Some(512),
            selective: Some(0.01),
            ..Default::default()
        };
        let out = render::run::render(&gas, &req, &AtomicBool::new(false), &|_, _| {}).expect("render");
        assert_eq!(
            out.integrator_stats["seed_failures"].as_u64(),
            Some(0),
            "seeds that are no chain state"
        );
        share += out.chains.as_ref().expect("the chains ran").info.b / mean_lum(&out.image) / k as f64;
        passes.push(without_chains(&out));
        images.push(out.image);
    }
    eprintln!("gas box, selective: the chains' share of the image {share:.3}");
    assert!(share > 0.1 && share < 0.9, "the chains hold {share:.3} of the image");
    assert_agree("gas box: selective mlt vs bdpt", &images, &bd, 4);
    assert_disagree(
        "gas box: selective mlt's pass alone vs bdpt",
        &passes,
        &bd,
        4,
        "the image without the chains' part went unnoticed",
    );
}

// ------------------------------------------------ the light seen directly (PSSMLT's, MMLT's pass)

/// Two area lights seen directly through a gas ball (bounded by a sphere without material, in
/// front of the camera): a 0.6 m quad and a 5 cm one (a sixth of a pixel), both inside the gas,
/// a one-sided quad light turned away (never seen), and a constant infinite light around the
/// ball. `absorption` scales the gas's chromatic σa.
fn seen_lights_scene(absorption: f32, filter: &str) -> Scene {
    let sa = [0.2f32, 0.4, 0.6].map(|x| x * absorption);
    scene_from_str(&format!(
        "LookAt 0 0 -4 0 0 0 0 1 0\nCamera \"perspective\" \"float fov\" 30\n\
         Sampler \"random\"\nPixelFilter {filter}\n\
         Film \"image\" \"integer xresolution\" 16 \"integer yresolution\" 16\n\
         WorldBegin\n\
         MakeNamedMedium \"gas\" \"string type\" \"homogeneous\" \"rgb sigma_a\" [{} {} {}] \"rgb sigma_s\" [0.5 0.5 0.5]\n\
         LightSource \"infinite\" \"rgb L\" [0.3 0.4 0.5]\n\
         AttributeBegin\nMediumInterface \"gas\" \"\"\nMaterial \"none\"\nShape \"sphere\" \"float radius\" 1\nAttributeEnd\n\
         AttributeBegin\nMediumInterface \"gas\" \"gas\"\nMaterial \"matte\" \"rgb Kd\" [0 0 0]\n\
           AreaLightSource \"diffuse\" \"rgb L\" [4 3 2]\n{}AttributeEnd\n\
         AttributeBegin\nMediumInterface \"gas\" \"gas\"\nMaterial \"matte\" \"rgb Kd\" [0 0 0]\n\
           AreaLightSource \"diffuse\" \"rgb L\" [300 400 500]\n{}AttributeEnd\n\
         AttributeBegin\nMediumInterface \"gas\" \"gas\"\nMaterial \"matte\" \"rgb Kd\" [0 0 0]\n\
           AreaLightSource \"diffuse\" \"rgb L\" [50 50 50]\n{}AttributeEnd\n\
         WorldEnd\n",
        sa[0],
        sa[1],
        sa[2],
        // Facing the camera (normal −z): counter-clockwise seen from it.
        quad([[-0.6, -0.3, 0.3], [0.0, -0.3, 0.3], [0.0, 0.3, 0.3], [-0.6, 0.3, 0.3]]),
        quad([[0.3, 0.2, 0.0], [0.35, 0.2, 0.0], [0.35, 0.25, 0.0], [0.3, 0.25, 0.0]]),
        // Facing away from the camera.
        quad([[0.2, -0.6, 0.2], [0.2, -0.3, 0.2], [0.5, -0.3, 0.2], [0.5, -0.6, 0.2]]),
    ))
}

fn emitted_image(scene: &Scene, spp: u32, seed: u64) -> Image {
    use render::integrators::bdpt::LightSplats;
    use render::integrators::emitted::EmittedIntegrator;
    let s = &scene.settings;
    let film = Film::new(s.resolution, s.crop_window, s.filter, s.film_scale);
    let sampler = make_sampler(s, Some(spp), seed, &film);
    let integrator = EmittedIntegrator {
        light: LightSplats::of(&film),
    };
    let opts = RenderOptions {
        spp,
        time: None,
        first_sample: 0,
        max_spp: None,
    };
    let st = render_samples(
        scene,
        &integrator,
        &sampler,
        &film,
        &opts,
        &AtomicBool::new(false),
        &|_, _| {},
    );
    film.image(1.0 / st.spp as f64)
}

/// PSSMLT's and MMLT's Monte Carlo pass for the light seen directly (camera rays and light
/// points joined to the lens, MIS-weighted, the transmittance evaluated) agrees with the
/// volumetric path tracer at depth 0 (camera rays only, free-flight sampling) on
/// [`seen_lights_scene`]: 8 runs each, image means and 4×4-pixel blocks ([`agreement`]).
/// Negative control: the comparison fails against the path tracer's image with 20% more
/// absorption in the gas.
#[test]
fn the_light_seen_directly_agrees_with_the_volumetric_path_tracer() {
    let scene = seen_lights_scene(1.0, BOX);
    let pass: Vec<Image> = (0..8).map(|i| emitted_image(&scene, 16, 100 + i)).collect();
    let vp: Vec<Image> = (0..8).map(|i| volpath_image(&scene, 1024, 200 + i, 0, true)).collect();
    assert_agree(
        "light seen directly: Monte Carlo pass vs volpath depth 0",
        &pass,
        &vp,
        4,
    );
    let darker = seen_lights_scene(1.2, BOX);
    let vp: Vec<Image> = (0..8).map(|i| volpath_image(&darker, 1024, 300 + i, 0, true)).collect();
    assert_disagree(
        "light seen directly vs volpath with 20% more absorption",
        &pass,
        &vp,
        4,
        "the agreement test does not see 20% more absorption",
    );
}

/// The pixel filters of [`seen_lights_scene`]: a box of one pixel, and pbrt-v3's triangle of
/// width 1 (the shared scenes' filter), which spreads a camera sample over 2×2 pixels.
const BOX: &str = "\"box\" \"float xwidth\" 0.5 \"float ywidth\" 0.5";
const TRIANGLE: &str = "\"triangle\" \"float xwidth\" 1 \"float ywidth\" 1";

/// BDPT's depth 0 (the camera ray and the light subpath's origin joined to the lens,
/// MIS-weighted; the light point splatted through the filter) agrees with the volumetric path
/// tracer's camera rays at depth 0 on [`seen_lights_scene`] with the triangle filter: 8 runs
/// each, 2×2-pixel blocks ([`agreement`]). A light point splatted into its pixel alone would
/// put the 5 cm light's (a sixth of a pixel) energy into one pixel where the filtered camera
/// rays spread it over four (that version fails this test). Negative control: 20% more
/// absorption.
#[test]
fn bdpt_sees_lights_through_the_filter_as_the_path_tracer_does() {
    let scene = seen_lights_scene(1.0, TRIANGLE);
    let bd = runs(&scene, "bdpt", 8, 400, 16, 0);
    let vp: Vec<Image> = (0..8).map(|i| volpath_image(&scene, 1024, 500 + i, 0, true)).collect();
    assert_agree("light seen directly: BDPT depth 0 vs volpath depth 0", &bd, &vp, 2);
    let darker = seen_lights_scene(1.2, TRIANGLE);
    let vp: Vec<Image> = (0..8).map(|i| volpath_image(&darker, 1024, 600 + i, 0, true)).collect();
    assert_disagree(
        "BDPT depth 0 vs volpath with 20% more absorption",
        &bd,
        &vp,
        2,
        "the agreement test does not see 20% more absorption",
    );
}
