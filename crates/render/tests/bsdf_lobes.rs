//! Statistical and algebraic tests of the BSDF lobes in the configurations the materials use.
//!
//! All randomness is seeded (PCG32), so the tests are deterministic; the tolerances are still
//! chosen from the estimators' variances so that a correct implementation passes for (almost)
//! any seed, and each test's comment says how.

use crate::bsdf_common;

use bsdf_common::{chi2_test, sidak, Grid, Pcg32};
use glam::{Vec2, Vec3};
use render::bsdf::{fr_dielectric, roughness_to_alpha, Bsdf, Bxdf, BxdfFlags, Fresnel, TransportMode, TrowbridgeReitz};
use render::geometry::Frame;
use render::Rgb;

const RAD: TransportMode = TransportMode::Radiance;
const IMP: TransportMode = TransportMode::Importance;

fn frame_z() -> Frame {
    Frame {
        s: Vec3::X,
        t: Vec3::Y,
        n: Vec3::Z,
    }
}

fn bsdf(lobes: &[(Bxdf, Rgb)]) -> Bsdf {
    let mut b = Bsdf::from_frame(frame_z(), Vec3::Z, 1.0);
    for &(l, s) in lobes {
        b.add_scaled(l, s);
    }
    b
}

fn one(l: Bxdf) -> (Bxdf, Rgb) {
    (l, Rgb::WHITE)
}

// veach-mis's metal.
fn conductor(ax: f32, ay: f32) -> Bxdf {
    Bxdf::MicrofacetReflection {
        r: Rgb::WHITE,
        distrib: TrowbridgeReitz::new(ax, ay),
        fresnel: Fresnel::Conductor {
            eta_i: Rgb::WHITE,
            eta_t: Rgb::new(0.200438, 0.924033, 1.102212),
            k: Rgb::new(3.912949, 2.452848, 2.142188),
        },
    }
}

/// The named BSDF configurations: (name, lobes, has transmission).
/// A named configuration: (name, lobes with scales, has transmission).
type Config = (&'static str, Vec<(Bxdf, Rgb)>, bool);

fn configs() -> Vec<Config> {
    let a_plastic = roughness_to_alpha(0.1);
    let diel = TrowbridgeReitz::new(0.3, 0.3);
    vec![
        (
            "lambert",
            vec![one(Bxdf::Lambertian {
                r: Rgb::new(0.8, 0.6, 0.4),
            })],
            false,
        ),
        (
            "oren-nayar-20",
            vec![one(Bxdf::oren_nayar(Rgb::splat(0.9), 20.0))],
            false,
        ),
        ("conductor-0.01", vec![one(conductor(0.01, 0.01))], false),
        ("conductor-0.05", vec![one(conductor(0.05, 0.05))], false),
        ("conductor-0.1", vec![one(conductor(0.1, 0.1))], false),
        ("conductor-0.25", vec![one(conductor(0.25, 0.25))], false),
        ("conductor-aniso", vec![one(conductor(0.05, 0.3))], false),
        ("conductor-aniso2", vec![one(conductor(0.4, 0.1))], false),
        (
            "rough-dielectric",
            vec![
                one(Bxdf::MicrofacetReflection {
                    r: Rgb::WHITE,
                    distrib: diel,
                    fresnel: Fresnel::Dielectric { eta_i: 1.0, eta_t: 1.5 },
                }),
                one(Bxdf::MicrofacetTransmission {
                    t: Rgb::WHITE,
                    distrib: diel,
                    eta_a: 1.0,
                    eta_b: 1.5,
                }),
            ],
            true,
        ),
        (
            "plastic",
            vec![
                one(Bxdf::Lambertian { r: Rgb::splat(0.5) }),
                one(Bxdf::MicrofacetReflection {
                    r: Rgb::splat(0.4),
                    distrib: TrowbridgeReitz::new(a_plastic, a_plastic),
                    fresnel: Fresnel::Dielectric { eta_i: 1.5, eta_t: 1.0 },
                }),
            ],
            false,
        ),
        (
            "substrate",
            vec![one(Bxdf::FresnelBlend {
                rd: Rgb::new(0.7, 0.5, 0.3),
                rs: Rgb::splat(0.2),
                distrib: TrowbridgeReitz::new(0.1, 0.25),
            })],
            false,
        ),
        (
            "uber",
            vec![
                one(Bxdf::Lambertian { r: Rgb::splat(0.25) }),
                one(Bxdf::MicrofacetReflection {
                    r: Rgb::splat(0.25),
                    distrib: TrowbridgeReitz::new(a_plastic, a_plastic),
                    fresnel: Fresnel::Dielectric { eta_i: 1.0, eta_t: 1.5 },
                }),
                one(Bxdf::SpecularReflection {
                    r: Rgb::splat(0.3),
                    fresnel: Fresnel::Dielectric { eta_i: 1.0, eta_t: 1.5 },
                }),
            ],
            false,
        ),
        (
            "mix",
            vec![
                (Bxdf::Lambertian { r: Rgb::splat(0.8) }, Rgb::splat(0.3)),
                (conductor(0.1, 0.1), Rgb::splat(0.7)),
            ],
            false,
        ),
        (
            "translucent",
            vec![
                one(Bxdf::Lambertian { r: Rgb::splat(0.2) }),
                one(Bxdf::LambertianTransmission { t: Rgb::splat(0.2) }),
                one(Bxdf::MicrofacetReflection {
                    r: Rgb::splat(0.1),
                    distrib: diel,
                    fresnel: Fresnel::Dielectric { eta_i: 1.0, eta_t: 1.5 },
                }),
                one(Bxdf::MicrofacetTransmission {
                    t: Rgb::splat(0.1),
                    distrib: diel,
                    eta_a: 1.0,
                    eta_b: 1.5,
                }),
            ],
            true,
        ),
    ]
}

/// Outgoing directions tested: polar angles 10°, 45°, 75° (and mirrored below the surface for
/// transmissive configurations), at a non-axis-aligned azimuth.
fn wos(transmissive: bool) -> Vec<Vec3> {
    let mut v = Vec::new();
    for deg in [10.0f32, 45.0, 75.0] {
        let t = deg.to_radians();
        let phi = 0.7f32;
        let w = Vec3::new(t.sin() * phi.cos(), t.sin() * phi.sin(), t.cos());
        v.push(w);
        if transmissive {
            v.push(Vec3::new(w.x, w.y, -w.z));
        }
    }
    v
}

fn total_chi2_tests() -> usize {
    configs().iter().map(|(_, _, tr)| wos(*tr).len()).sum::<usize>()
}

/// χ² goodness of fit of `Bsdf::sample_f` against `Bsdf::pdf`, for every configuration and
/// outgoing direction: 200 000 samples in 16 × 32 (cos θ, φ) bins, low-expectation cells pooled,
/// level 0.01 overall with a Šidák correction over all the tests of this function. Delta-lobe
/// samples count as the "no density" cell, whose expectation is n (1 − ∫pdf). Also checks that
/// the pdf integrates to at most 1: the quadrature is adaptive with an absolute error target of
/// ~1e-7 per bin (~1e-4 in total), hence the 2e-3 allowance.
#[test]
fn chi2_sampling_matches_pdf() {
    let grid = Grid { nc: 16, np: 32 };
    let alpha = sidak(0.01, total_chi2_tests());
    let mut failures = Vec::new();
    let mut seed = 1;
    for (name, lobes, tr) in configs() {
        let b = bsdf(&lobes);
        for wo in wos(tr) {
            seed += 1;
            let r = chi2_test(
                &grid,
                200_000,
                seed,
                |u| b.sample_f(wo, u, RAD).filter(|s| !s.is_specular()).map(|s| s.wi),
                &|wi| b.pdf(wo, wi),
            );
            if r.p < alpha || r.pdf_integral > 1.002 {
                failures.push(format!("{name} wo={wo}: {r:?}"));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "χ² failures (α = {alpha:e}):\n{}",
        failures.join("\n")
    );
}

/// Negative control: the same GGX sampler checked against a pdf without the reflection
/// Jacobian 1/(4 wo·wh) must be rejected by the χ² routine at the same corrected level.
#[test]
fn chi2_rejects_wrong_pdf() {
    let grid = Grid { nc: 16, np: 32 };
    let alpha = sidak(0.01, total_chi2_tests());
    let d = TrowbridgeReitz::new(0.3, 0.3);
    let b = bsdf(&[one(Bxdf::MicrofacetReflection {
        r: Rgb::WHITE,
        distrib: d,
        fresnel: Fresnel::NoOp,
    })]);
    let wo = Vec3::new(0.5, 0.1, 0.86).normalize();
    let wrong = |wi: Vec3| {
        if wi.z <= 0.0 {
            return 0.0;
        }
        let wh = (wo + wi).normalize();
        d.pdf(wo, wh)
    };
    let r = chi2_test(&grid, 200_000, 99, |u| b.sample_f(wo, u, RAD).map(|s| s.wi), &wrong);
    assert!(r.p < alpha, "wrong pdf not rejected: {r:?}");
    // And the right one passes with the same samples.
    let r = chi2_test(&grid, 200_000, 99, |u| b.sample_f(wo, u, RAD).map(|s| s.wi), &|wi| {
        b.pdf(wo, wi)
    });
    assert!(r.p >= alpha, "right pdf rejected: {r:?}");
}

/// `sample_f`'s f and pdf equal `f()` and `pdf()` at the sampled direction (non-specular
/// samples), in both transport modes. Deterministic identities: relative tolerance 1e-4
/// (f32 rounding of the recomputed half vector).
#[test]
fn sample_consistent_with_eval() {
    let mut rng = Pcg32::new(7);
    for (name, lobes, tr) in configs() {
        let b = bsdf(&lobes);
        for wo in wos(tr) {
            for mode in [RAD, IMP] {
                for _ in 0..2000 {
                    let Some(s) = b.sample_f(wo, rng.vec2(), mode) else {
                        continue;
                    };
                    assert!(s.f.is_finite() && s.pdf.is_finite() && s.pdf > 0.0);
                    if s.is_specular() {
                        continue;
                    }
                    let f = b.f(wo, s.wi, mode);
                    let p = b.pdf(wo, s.wi);
                    let close = |a: f32, b: f32| (a - b).abs() <= 1e-4 * a.abs().max(b.abs()) + 1e-7;
                    assert!(
                        close(s.pdf, p) && close(s.f.r, f.r) && close(s.f.g, f.g) && close(s.f.b, f.b),
                        "{name} wo={wo} wi={}: sample (f {:?}, pdf {}) vs eval (f {f:?}, pdf {p})",
                        s.wi,
                        s.f,
                        s.pdf
                    );
                }
            }
        }
    }
}

/// Energy conservation: the directional albedo ∫ f |cos θ_i| dω_i ≤ 1 for each outgoing
/// direction of the tests plus 40 random ones, estimated with 50 000 importance samples
/// (estimator X = f |cos| / pdf, 0 for failed samples). The bound is 1 + 4σ̂/√n with σ̂ the
/// sample standard deviation of X: a conserving BSDF exceeds it with probability ≈ 3e-5 per
/// check. Importance mode for transmissive configurations, since radiance-mode transmission
/// is scaled by (η_i/η_t)² and legitimately exceeds 1 when leaving the denser medium.
#[test]
fn energy_conservation() {
    let mut rng = Pcg32::new(11);
    let n = 50_000;
    for (name, lobes, tr) in configs() {
        let b = bsdf(&lobes);
        let mode = if tr { IMP } else { RAD };
        let mut dirs = wos(tr);
        for _ in 0..40 {
            let mut w = rng.upper(0.01);
            if tr && rng.f32() < 0.5 {
                w.z = -w.z;
            }
            dirs.push(w);
        }
        for wo in dirs {
            let (mut s1, mut s2) = ([0.0f64; 3], [0.0f64; 3]);
            for _ in 0..n {
                if let Some(s) = b.sample_f(wo, rng.vec2(), mode) {
                    let x = s.f * (s.wi.z.abs() / s.pdf);
                    for c in 0..3 {
                        s1[c] += x[c] as f64;
                        s2[c] += (x[c] as f64).powi(2);
                    }
                }
            }
            for c in 0..3 {
                let mean = s1[c] / n as f64;
                let var = (s2[c] / n as f64 - mean * mean).max(0.0);
                let bound = 1.0 + 4.0 * (var / n as f64).sqrt();
                assert!(mean <= bound, "{name} wo={wo} channel {c}: albedo {mean} > {bound}");
            }
        }
    }
}

/// Reciprocity f(wo, wi) = f(wi, wo) for the reflection-only configurations, at 2000 random
/// pairs each (exact identity up to f32 rounding: relative 1e-4).
#[test]
fn reciprocity_of_reflection() {
    let mut rng = Pcg32::new(3);
    for (name, lobes, tr) in configs() {
        if tr {
            continue;
        }
        let b = bsdf(&lobes);
        for _ in 0..2000 {
            let (wo, wi) = (rng.upper(1e-3), rng.upper(1e-3));
            let (a, c) = (b.f(wo, wi, RAD), b.f(wi, wo, RAD));
            for k in 0..3 {
                assert!(
                    (a[k] - c[k]).abs() <= 1e-4 * a[k].abs().max(c[k].abs()) + 1e-6,
                    "{name}: f({wo},{wi}) = {a:?} but f(wi,wo) = {c:?}"
                );
            }
        }
    }
}

/// A tilted shading frame (shading normal 20° from the geometric one).
fn tilted(b: &[(Bxdf, Rgb)]) -> Bsdf {
    let ns = Vec3::new(0.342, 0.0, 0.94).normalize();
    let mut bs = Bsdf::from_frame(Frame::from_normal_tangent(ns, Vec3::X), Vec3::Z, 1.5);
    for &(l, s) in b {
        bs.add_scaled(l, s);
    }
    bs
}

/// Importance mode is the adjoint with Veach's shading-normal correction:
/// f_imp(wo, wi) = f_rad(wi, wo) · |wo·ns||wi·ng| / (|wo·ng||wi·ns|), with ns ≠ ng, for all
/// configurations (the transmissive ones exercise the (η_i/η_t)² asymmetry). Deterministic:
/// relative tolerance 1e-3 (f32 rounding, divisions by small cosines are excluded by
/// requiring every cosine ≥ 0.05).
#[test]
fn importance_is_corrected_adjoint() {
    let mut rng = Pcg32::new(5);
    for (name, lobes, _) in configs() {
        let b = tilted(&lobes);
        let (ns, ng) = (b.ns(), b.ng());
        let mut checked = 0;
        while checked < 1000 {
            let (wo, wi) = (rng.sphere(), rng.sphere());
            if [wo.dot(ns), wi.dot(ns), wo.dot(ng), wi.dot(ng)]
                .iter()
                .any(|c| c.abs() < 0.05)
            {
                continue;
            }
            checked += 1;
            let corr = wo.dot(ns).abs() * wi.dot(ng).abs() / (wo.dot(ng).abs() * wi.dot(ns).abs());
            let a = b.f(wo, wi, IMP);
            let e = b.f(wi, wo, RAD) * corr;
            for k in 0..3 {
                assert!(
                    (a[k] - e[k]).abs() <= 1e-3 * a[k].abs().max(e[k].abs()) + 1e-6,
                    "{name}: f_imp({wo},{wi}) = {a:?}, f_rad(wi,wo)·corr = {e:?}"
                );
            }
        }
    }
}

/// Degenerate inputs: grazing, zero and NaN directions give zero f and pdf and no sample.
#[test]
fn degenerate_inputs_are_finite() {
    let mut rng = Pcg32::new(13);
    let bad = [
        Vec3::ZERO,
        Vec3::X,
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::new(f32::NAN, 0.0, 1.0),
        Vec3::new(f32::INFINITY, 0.0, 1.0),
    ];
    for (name, lobes, _) in configs() {
        for b in [bsdf(&lobes), tilted(&lobes)] {
            for &w in &bad {
                let good = rng.upper(0.1);
                for mode in [RAD, IMP] {
                    assert!(b.f(w, good, mode).is_finite(), "{name}");
                    assert!(b.f(good, w, mode).is_finite(), "{name}");
                    assert!(b.pdf(w, good).is_finite() && b.pdf(good, w).is_finite());
                    if let Some(s) = b.sample_f(w, rng.vec2(), mode) {
                        assert!(s.f.is_finite() && s.pdf.is_finite(), "{name}");
                    }
                }
                if w == Vec3::X || w == Vec3::Y || w == Vec3::ZERO {
                    // Directions in the shading tangent plane (frame_z) / zero length.
                    if b.ns() == Vec3::Z {
                        assert!(b.f(w, good, RAD).is_black() && b.pdf(w, good) == 0.0);
                        assert!(b.f(good, w, RAD).is_black() && b.pdf(good, w) == 0.0);
                        assert!(b.sample_f(w, rng.vec2(), RAD).is_none());
                    }
                }
            }
            // Random extreme samples never give NaN.
            for u in [Vec2::ZERO, Vec2::new(0.999_999_9, 0.999_999_9), Vec2::new(0.5, 0.0)] {
                for _ in 0..50 {
                    let wo = rng.sphere();
                    if let Some(s) = b.sample_f(wo, u, RAD) {
                        assert!(s.f.is_finite() && s.pdf.is_finite() && s.wi.is_finite());
                    }
                }
            }
        }
    }
}

/// A mirror reflects about the shading normal with weight f |cos| / pdf = R exactly.
#[test]
fn mirror_reflects() {
    let b = tilted(&[one(Bxdf::SpecularReflection {
        r: Rgb::splat(0.9),
        fresnel: Fresnel::NoOp,
    })]);
    assert!(b.is_specular() && !b.has_non_specular());
    let wo = Vec3::new(0.3, 0.2, 0.9).normalize();
    let s = b.sample_f(wo, Vec2::new(0.3, 0.6), RAD).unwrap();
    let ns = b.ns();
    let expect = -wo + 2.0 * wo.dot(ns) * ns;
    assert!((s.wi - expect).length() < 1e-5);
    assert!(s.flags.contains(BxdfFlags::SPECULAR | BxdfFlags::REFLECTION));
    let w = s.f * (s.wi.dot(ns).abs() / s.pdf);
    assert!((w.r - 0.9).abs() < 1e-5 && s.pdf == 1.0 && s.eta == 1.0);
    assert!(b.f(wo, s.wi, RAD).is_black() && b.pdf(wo, s.wi) == 0.0);
}

/// FresnelSpecular (smooth glass) chooses reflection with probability F(cos θ_o): over
/// n = 100 000 draws the reflected fraction is binomial with σ = √(F(1−F)/n) ≤ 0.0016, and we
/// allow 4σ + 1e-4. The weights f |cos| / pdf are R for reflection and T (η_i/η_t)² for
/// radiance transmission (T in importance mode), exactly.
#[test]
fn fresnel_specular_fractions() {
    let b = bsdf(&[one(Bxdf::FresnelSpecular {
        r: Rgb::WHITE,
        t: Rgb::splat(0.9),
        eta_a: 1.0,
        eta_b: 1.5,
    })]);
    let mut rng = Pcg32::new(21);
    let n = 100_000;
    // Outside at several angles, inside below and near the critical angle (41.8°).
    for deg in [0.0f32, 30.0, 60.0, 85.0, -20.0, -40.0, -41.0, -50.0] {
        let t = deg.abs().to_radians();
        let wo = if deg < 0.0 {
            Vec3::new(t.sin(), 0.0, -t.cos())
        } else {
            Vec3::new(t.sin(), 0.0, t.cos())
        };
        let fr = fr_dielectric(wo.z, 1.0, 1.5) as f64;
        let mut refl = 0usize;
        for _ in 0..n {
            let s = b.sample_f(wo, rng.vec2(), RAD).unwrap();
            let w = s.f * (s.wi.z.abs() / s.pdf);
            if s.flags.is_reflection() {
                refl += 1;
                assert!(s.wi.z * wo.z > 0.0 && (w.r - 1.0).abs() < 1e-4);
            } else {
                assert!(s.wi.z * wo.z < 0.0 && s.flags.is_transmission());
                let (ei, et) = if wo.z > 0.0 { (1.0, 1.5) } else { (1.5, 1.0) };
                assert!((w.r - 0.9 * ei * ei / (et * et)).abs() < 1e-4, "{w:?}");
                assert!((s.eta - et / ei).abs() < 1e-6);
                let si = b.sample_f(wo, Vec2::new(0.999, 0.5), IMP).unwrap();
                let wi_ = si.f * (si.wi.z.abs() / si.pdf);
                assert!((wi_.r - 0.9).abs() < 1e-4);
            }
        }
        let frac = refl as f64 / n as f64;
        let sigma = (fr * (1.0 - fr) / n as f64).sqrt();
        assert!(
            (frac - fr).abs() <= 4.0 * sigma + 1e-4,
            "θ={deg}: reflected {frac}, Fresnel {fr}"
        );
    }
}

/// Scale and remap helpers: pbrt-v3's RoughnessToAlpha reference values (computed from the
/// polynomial by hand) and lobe counting.
#[test]
fn helpers() {
    assert!((roughness_to_alpha(1.0) - 1.62142).abs() < 1e-5);
    assert!((roughness_to_alpha(0.0) - roughness_to_alpha(1e-3)).abs() < 1e-7);
    let b = bsdf(&configs()[11].1);
    assert_eq!(b.num_components(), 3);
    assert!(b.has_non_specular() && !b.is_specular());
    assert!(b
        .flags()
        .contains(BxdfFlags::SPECULAR | BxdfFlags::DIFFUSE | BxdfFlags::GLOSSY));
}
