//! Distribution properties of the samplers: stratification, (0,2)-nets, pixel membership of
//! the global samplers' film samples, uniformity in higher dimensions, and the error payoff of
//! low-discrepancy sampling on a smooth integrand.

use glam::{IVec2, Vec2};
use render::sampler::lowdiscrepancy::{radical_inverse, SobolMatrices};
use render::sampler::{Sampler, SamplerConfig};

/// Whether `pts` (2^m points in [0,1)^2) has exactly one point in every elementary interval
/// `[i/2^a, (i+1)/2^a) × [j/2^b, (j+1)/2^b)` with `a + b = m`: a (0, m, 2)-net in base 2.
fn is_02_net(pts: &[Vec2]) -> bool {
    let m = pts.len().trailing_zeros();
    assert!(pts.len().is_power_of_two());
    for a in 0..=m {
        let b = m - a;
        let mut seen = vec![false; pts.len()];
        for p in pts {
            let i = (p.x as f64 * (1u64 << a) as f64) as usize;
            let j = (p.y as f64 * (1u64 << b) as f64) as usize;
            let cell = (i << b) | j;
            if seen[cell] {
                return false;
            }
            seen[cell] = true;
        }
    }
    true
}

#[test]
fn unscrambled_sobol_prefixes_are_02_nets() {
    let m = SobolMatrices::get();
    for log_n in 0..=10 {
        let pts: Vec<Vec2> = (0..1u64 << log_n)
            .map(|i| Vec2::new(radical_inverse(0, i), m.sample_u32(i, 1) as f32 / 4294967296.0))
            .collect();
        assert!(is_02_net(&pts), "2^{log_n}");
    }
}

#[test]
fn zero_two_sequence_pixel_samples_are_nets_after_scrambling() {
    for spp in [1u64, 2, 4, 16, 64, 256] {
        let c = SamplerConfig::zero_two(spp);
        let mut s = Sampler::new(&c, IVec2::ZERO, IVec2::new(64, 64), 77);
        for pixel in [IVec2::new(0, 0), IVec2::new(5, 9), IVec2::new(63, 1)] {
            // Three blocks of spp; blocks 0 and 1 together must also be a net.
            let mut film = Vec::new();
            let mut lens = Vec::new();
            let mut time = Vec::new();
            for i in 0..3 * spp {
                s.start_pixel_sample(pixel, i);
                film.push(s.get_pixel_2d());
                time.push(s.get_1d());
                lens.push(s.get_2d());
                let _ = s.get_2d(); // 2D dimension 2
            }
            let n = spp as usize;
            for blk in 0..3 {
                let r = blk * n..(blk + 1) * n;
                assert!(is_02_net(&film[r.clone()]), "film spp {spp} block {blk}");
                assert!(is_02_net(&lens[r.clone()]), "lens spp {spp} block {blk}");
                // 1D: one point per 1/n interval.
                let mut seen = vec![false; n];
                for &t in &time[r] {
                    let cell = (t as f64 * n as f64) as usize;
                    assert!(!seen[cell], "time spp {spp}");
                    seen[cell] = true;
                }
            }
            assert!(is_02_net(&film[..2 * n]), "film first two blocks, spp {spp}");
            assert!(is_02_net(&lens[..2 * n]), "lens first two blocks, spp {spp}");
            // The shuffle decorrelates dimensions: film and lens are not paired identically.
            if spp >= 16 {
                let same = (0..n).filter(|&k| film[k] == lens[k]).count();
                assert!(same < n / 2);
            }
        }
    }
}

#[test]
fn stratified_has_one_sample_per_stratum() {
    for (xs, ys, jitter) in [(4u32, 4u32, true), (3, 5, true), (7, 2, false), (1, 1, true)] {
        let c = SamplerConfig::stratified(xs, ys, jitter);
        let mut s = Sampler::new(&c, IVec2::ZERO, IVec2::new(8, 8), 5);
        let n = (xs * ys) as usize;
        for pixel in [IVec2::new(0, 0), IVec2::new(3, 7)] {
            for block in 0..2u64 {
                let mut film = vec![0u32; n];
                let mut lens = vec![0u32; n];
                let mut d2 = vec![0u32; n];
                let mut time = vec![0u32; n];
                let mut d1 = vec![0u32; n];
                let cell2 = |p: Vec2| {
                    let i = (p.x as f64 * xs as f64) as usize;
                    let j = (p.y as f64 * ys as f64) as usize;
                    assert!(i < xs as usize && j < ys as usize);
                    j * xs as usize + i
                };
                let cell1 = |v: f32| (v as f64 * n as f64) as usize;
                for k in 0..n as u64 {
                    s.start_pixel_sample(pixel, block * n as u64 + k);
                    let cs = s.get_camera_sample();
                    film[cell2(cs.p_film - pixel.as_vec2())] += 1;
                    time[cell1(cs.time)] += 1;
                    lens[cell2(cs.p_lens)] += 1;
                    d1[cell1(s.get_1d())] += 1;
                    d2[cell2(s.get_2d())] += 1;
                    if !jitter {
                        let f = cs.p_film - pixel.as_vec2();
                        let fx = f.x * xs as f32 - (f.x * xs as f32).floor();
                        assert!((fx - 0.5).abs() < 1e-5);
                    }
                }
                for h in [&film, &lens, &d2, &time, &d1] {
                    assert!(h.iter().all(|&c| c == 1), "{xs}x{ys} {h:?}");
                }
            }
        }
    }
}

#[test]
fn sobol_film_samples_land_in_their_pixel_and_cover_the_sequence() {
    for (res, spp) in [
        (IVec2::new(16, 16), 16u64),
        (IVec2::new(37, 23), 8),
        (IVec2::new(1, 1), 4),
    ] {
        let c = SamplerConfig::sobol(spp);
        let lo = IVec2::new(-3, 5); // sample bounds need not start at 0
        let mut s = Sampler::new(&c, lo, lo + res, 1234);
        let mut indices = Vec::new();
        for y in lo.y..lo.y + res.y {
            for x in lo.x..lo.x + res.x {
                let mut offs = Vec::new();
                for i in 0..spp {
                    s.start_pixel_sample((x, y), i);
                    let cs = s.get_camera_sample();
                    assert_eq!(cs.p_film.floor(), Vec2::new(x as f32, y as f32), "({x},{y}) {i}");
                    offs.push(cs.p_film - Vec2::new(x as f32, y as f32));
                    if let Sampler::Sobol(ss) = &s {
                        indices.push(ss.global_index());
                    }
                }
                // Within the pixel the film offsets are a (0, log2 spp, 2)-net.
                assert!(is_02_net(&offs), "pixel ({x},{y})");
            }
        }
        // For a square power-of-two image the pixels partition the first 2^(2m) spp points.
        if res == IVec2::new(16, 16) {
            indices.sort_unstable();
            let expect: Vec<u64> = (0..16 * 16 * spp).collect();
            assert_eq!(indices, expect);
        }
    }
}

/// The first `n` base-`b` digits of the radical inverse of `a`, as an integer.
fn leading_digits(mut a: u64, b: u64, n: u32) -> u64 {
    let mut r = 0;
    for _ in 0..n {
        r = r * b + a % b;
        a /= b;
    }
    r
}

fn radical_inverse_f64(mut a: u64, b: u64) -> f64 {
    let (mut v, mut w) = (0.0, 1.0 / b as f64);
    while a > 0 {
        v += (a % b) as f64 * w;
        w /= b as f64;
        a /= b;
    }
    v
}

#[test]
fn halton_film_samples_follow_the_global_sequence() {
    let res = IVec2::new(30, 20); // scales 32 (2^5) and 27 (3^3)
    let c = SamplerConfig::halton(12);
    let mut s = Sampler::new(&c, IVec2::ZERO, res, 8);
    let mut indices = Vec::new();
    for y in 0..res.y {
        for x in 0..res.x {
            for i in 0..12u64 {
                s.start_pixel_sample((x, y), i);
                let off = s.get_pixel_2d();
                let Sampler::Halton(h) = &s else { unreachable!() };
                let idx = h.global_index();
                indices.push(idx);
                // The first 5 base-2 digits select x, the first 3 base-3 digits select y.
                assert_eq!(leading_digits(idx, 2, 5), x as u64);
                assert_eq!(leading_digits(idx, 3, 3), y as u64);
                // The film offset is the rest of the radical inverse.
                let rx = radical_inverse_f64(idx, 2) * 32.0;
                let ry = radical_inverse_f64(idx, 3) * 27.0;
                assert!(((rx - rx.floor()) - off.x as f64).abs() < 1e-6);
                assert!(((ry - ry.floor()) - off.y as f64).abs() < 1e-6);
            }
        }
    }
    let n = indices.len();
    indices.sort_unstable();
    indices.dedup();
    assert_eq!(indices.len(), n, "two samples share a global index");
}

/// χ² statistic of `values` against the uniform distribution on `bins` bins.
fn chi2(values: &[f32], bins: usize) -> f64 {
    let mut h = vec![0f64; bins];
    for &v in values {
        h[((v as f64 * bins as f64) as usize).min(bins - 1)] += 1.0;
    }
    let e = values.len() as f64 / bins as f64;
    h.iter().map(|&o| (o - e) * (o - e) / e).sum()
}

#[test]
fn higher_dimensions_are_uniform() {
    // χ² with 63 degrees of freedom: the 0.1% critical value is 103.4. The low-discrepancy
    // samplers are far more uniform than random (their statistic is typically < 10); the
    // random and fallback dimensions must still pass.
    for c in [
        SamplerConfig::random(16),
        SamplerConfig::stratified(4, 4, true),
        SamplerConfig::halton(16),
        SamplerConfig::sobol(16),
        SamplerConfig::zero_two(16),
    ] {
        let mut s = Sampler::new(&c, IVec2::ZERO, IVec2::new(32, 32), 99);
        for (skip_2d, label) in [(4usize, "2D dims after 4 pairs"), (700, "beyond the tables")] {
            let mut xs = Vec::new();
            let mut pairs = Vec::new();
            for y in 0..32 {
                for x in 0..32 {
                    for i in 0..16 {
                        s.start_pixel_sample((x, y), i);
                        for _ in 0..skip_2d {
                            s.get_2d();
                        }
                        let u = s.get_2d();
                        xs.push(u.x);
                        // Joint 8×8 histogram of the pair as one 64-bin variable.
                        let cell = ((u.x * 8.0) as usize).min(7) * 8 + ((u.y * 8.0) as usize).min(7);
                        pairs.push((cell as f32 + 0.5) / 64.0);
                    }
                }
            }
            let c1 = chi2(&xs, 64);
            let c2 = chi2(&pairs, 64);
            assert!(c1 < 103.4 && c2 < 103.4, "{:?} {label}: χ² {c1:.1} / {c2:.1}", c.kind);
        }
    }
}

/// A smooth, non-separable integrand on [0,1]^2 and its integral.
fn f(p: Vec2) -> f64 {
    let (x, y) = (p.x as f64, p.y as f64);
    x.exp() * y.cos() + x * y * y
}
const F_INTEGRAL: f64 = 1.612_550_969_037_612_5; // (e - 1) sin 1 + 1/6

/// RMS error of 64-sample estimates of ∫f over 1024 pixels, with the film dimensions and with
/// the lens dimensions (the first `get_2d` after the time sample).
fn rms_errors(c: &SamplerConfig, seed: u64) -> (f64, f64) {
    let mut s = Sampler::new(c, IVec2::ZERO, IVec2::new(32, 32), seed);
    assert_eq!(s.samples_per_pixel(), 64);
    let (mut e_film, mut e_lens) = (0.0, 0.0);
    let mut n = 0.0;
    for y in 0..32 {
        for x in 0..32 {
            let (mut sf, mut sl) = (0.0, 0.0);
            for i in 0..64 {
                s.start_pixel_sample((x, y), i);
                let cs = s.get_camera_sample();
                sf += f(cs.p_film - Vec2::new(x as f32, y as f32));
                sl += f(cs.p_lens);
            }
            e_film += (sf / 64.0 - F_INTEGRAL).powi(2);
            e_lens += (sl / 64.0 - F_INTEGRAL).powi(2);
            n += 1.0;
        }
    }
    ((e_film / n).sqrt(), (e_lens / n).sqrt())
}

#[test]
fn low_discrepancy_beats_random_on_a_smooth_integrand() {
    // Check the reference value by a fine midpoint rule.
    let m = 2000;
    let mut r = 0.0;
    for i in 0..m {
        for j in 0..m {
            r += f(Vec2::new((i as f32 + 0.5) / m as f32, (j as f32 + 0.5) / m as f32));
        }
    }
    assert!((r / (m * m) as f64 - F_INTEGRAL).abs() < 1e-6);

    let (rf, rl) = rms_errors(&SamplerConfig::random(64), 1);
    // Random: σ(f)/8 ≈ 0.06.
    assert!(rf > 0.03 && rl > 0.03, "random {rf} {rl}");
    let mut report = format!("random: film {rf:.2e} lens {rl:.2e}\n");
    for c in [
        SamplerConfig::stratified(8, 8, true),
        SamplerConfig::halton(64),
        SamplerConfig::sobol(64),
        SamplerConfig::zero_two(64),
    ] {
        let (ef, el) = rms_errors(&c, 1);
        report += &format!(
            "{:?}: film {ef:.2e} (×{:.0}) lens {el:.2e} (×{:.0})\n",
            c.kind,
            rf / ef,
            rl / el
        );
        // Expected ratios (seed 1): stratified 8×8 and 02sequence ≈ 8 (jittered sampling and
        // random-digit-scrambled (0,2)-nets have RMS error ~N^-1 on smooth 2D integrands,
        // random ~N^-0.5, so ≈ √64), halton ≈ 39 (film) / 7 (lens), sobol ≈ 140 (film) /
        // 400 (lens: dimensions 3–4 with one image-wide scramble). Require at least 5.
        let min_ratio = 5.0;
        assert!(rf / ef > min_ratio, "{:?} film: {report}", c.kind);
        assert!(rl / el > min_ratio, "{:?} lens: {report}", c.kind);
    }
    println!("{report}");
}
