//! Pixel filters: values, pbrt-v3 defaults, table lookup and integrals.

use glam::Vec2;
use render::film::{Filter, FilterTable, FILTER_TABLE_WIDTH};

fn close(a: f32, b: f32, tol: f32) -> bool {
    (a - b).abs() <= tol
}

/// Midpoint-rule integral of the (continuous) filter over its support.
fn numeric_integral(f: &Filter, n: usize) -> f64 {
    let r = f.radius();
    let (hx, hy) = (2.0 * r.x as f64 / n as f64, 2.0 * r.y as f64 / n as f64);
    let mut s = 0.0;
    for j in 0..n {
        for i in 0..n {
            let p = Vec2::new(
                (-r.x as f64 + (i as f64 + 0.5) * hx) as f32,
                (-r.y as f64 + (j as f64 + 0.5) * hy) as f32,
            );
            s += f.evaluate(p) as f64;
        }
    }
    s * hx * hy
}

#[test]
fn default_radii_are_pbrt_v3s() {
    assert_eq!(Filter::default_radius("box"), Some(0.5));
    assert_eq!(Filter::default_radius("triangle"), Some(2.0));
    assert_eq!(Filter::default_radius("gaussian"), Some(2.0));
    assert_eq!(Filter::default_radius("mitchell"), Some(2.0));
    assert_eq!(Filter::default_radius("sinc"), Some(4.0));
    assert_eq!(Filter::default_radius("lanczos"), None);
    assert_eq!(Filter::default(), Filter::box_filter(Vec2::splat(0.5)));
    assert_eq!(Filter::default().name(), "box");
}

#[test]
fn box_values_and_table() {
    let f = Filter::box_filter(Vec2::new(0.5, 1.5));
    assert_eq!(f.radius(), Vec2::new(0.5, 1.5));
    assert_eq!(f.evaluate(Vec2::ZERO), 1.0);
    assert_eq!(f.evaluate(Vec2::new(0.4, -1.4)), 1.0);
    let t = f.table();
    assert!(t.values.iter().all(|&v| v == 1.0));
    assert!((t.integral() - 1.0 * 3.0).abs() < 1e-12);
}

#[test]
fn triangle_values_table_and_integral() {
    let f = Filter::triangle(Vec2::splat(2.0));
    assert_eq!(f.evaluate(Vec2::ZERO), 4.0);
    assert_eq!(f.evaluate(Vec2::new(1.0, -0.5)), 1.5);
    assert_eq!(f.evaluate(Vec2::new(2.0, 0.0)), 0.0);
    assert_eq!(f.evaluate(Vec2::new(3.0, 0.0)), 0.0);
    let t = f.table();
    // Cell (0, 0) is sampled at (r/32, r/32) = (0.0625, 0.0625).
    assert_eq!(t.values[0], 1.9375 * 1.9375);
    // Cell (15, 0) at (1.9375, 0.0625).
    assert_eq!(t.values[15], 0.0625 * 1.9375);
    // The midpoint rule is exact for a bilinear-per-cell function: ∫ = r⁴.
    assert!((t.integral() - 16.0).abs() < 1e-9, "{}", t.integral());
    // pbrt-v3's lookup: offset 0.1 px → index floor(0.1 · 0.5 · 16) = 0; offsets at or past
    // the radius clamp to the last cell (pbrt-v3 gives such a pixel a small weight).
    assert_eq!(FilterTable::index(0.1, t.inv_radius.x), 0);
    assert_eq!(FilterTable::index(-0.9, t.inv_radius.x), 7);
    assert_eq!(FilterTable::index(2.0, t.inv_radius.x), FILTER_TABLE_WIDTH - 1);
    assert_eq!(t.weight(0.1, -0.9), t.values[7 * 16]);
}

#[test]
fn gaussian_values_subtract_the_value_at_the_radius() {
    let f = Filter::gaussian(Vec2::splat(2.0), 2.0);
    let e8 = (-8.0f32).exp();
    assert!(close(f.evaluate(Vec2::ZERO), (1.0 - e8) * (1.0 - e8), 1e-6));
    let v = f.evaluate(Vec2::new(1.0, 0.0));
    assert!(close(v, ((-2.0f32).exp() - e8) * (1.0 - e8), 1e-6), "{v}");
    assert_eq!(f.evaluate(Vec2::new(2.0, 0.0)), 0.0);
    assert_eq!(f.evaluate(Vec2::new(0.0, 2.5)), 0.0);
    // ∫ (e^{-2x²} − e^{-8}) over [-2, 2] = sqrt(π/2)·erf(2√2) − 4e^{-8}.
    let erf_2sqrt2 = 0.999_936_657_516_334_f64;
    let one_d = (std::f64::consts::PI / 2.0).sqrt() * erf_2sqrt2 - 4.0 * (-8.0f64).exp();
    let exact = one_d * one_d;
    assert!((numeric_integral(&f, 1000) - exact).abs() < 1e-5);
    assert!((f.table().integral() - exact).abs() / exact < 2e-3);
}

#[test]
fn mitchell_values_and_integral() {
    let (b, c) = (1.0 / 3.0, 1.0 / 3.0);
    let f = Filter::mitchell(Vec2::splat(2.0), b, c);
    let m0 = (6.0 - 2.0 * b) / 6.0; // 8/9
    assert!(close(f.evaluate(Vec2::ZERO), m0 * m0, 1e-6));
    // At half the radius, |2x| = 1: the cubic gives 1/18 for B = C = 1/3.
    assert!(close(f.evaluate(Vec2::new(1.0, 0.0)), m0 / 18.0, 1e-6));
    assert!(close(f.evaluate(Vec2::new(2.0, 0.0)), 0.0, 1e-6));
    // Negative lobe between 1 and 2.
    assert!(f.evaluate(Vec2::new(1.5, 0.0)) < 0.0);
    // The Mitchell–Netravali kernel integrates to 1 on [-2, 2] for any B, C; scaled to
    // radius r it integrates to r/2 per axis: 1 for r = 2.
    assert!((numeric_integral(&f, 1000) - 1.0).abs() < 1e-5);
    assert!((f.table().integral() - 1.0).abs() < 2e-3, "{}", f.table().integral());
    let g = Filter::mitchell(Vec2::new(1.0, 3.0), 0.0, 0.5);
    assert!((numeric_integral(&g, 1200) - 0.5 * 1.5).abs() < 1e-4);
}

#[test]
fn lanczos_sinc_values() {
    let f = Filter::lanczos_sinc(Vec2::splat(4.0), 3.0);
    assert_eq!(f.evaluate(Vec2::ZERO), 1.0);
    assert!(close(f.evaluate(Vec2::new(1.0, 0.0)), 0.0, 1e-6));
    let pi = std::f32::consts::PI;
    let expected = (2.0 / pi) * ((pi / 6.0).sin() / (pi / 6.0));
    assert!(close(f.evaluate(Vec2::new(0.5, 0.0)), expected, 1e-6));
    assert!(close(f.evaluate(Vec2::new(0.0, -0.5)), expected, 1e-6));
    assert_eq!(f.evaluate(Vec2::new(4.5, 0.0)), 0.0);
    let exact = numeric_integral(&f, 1600);
    assert!(exact > 0.8 && exact < 1.2, "{exact}");
    assert!((f.table().integral() - exact).abs() / exact < 0.02);
}

#[test]
fn table_is_sampled_at_cell_centres() {
    for f in [
        Filter::box_filter(Vec2::splat(0.5)),
        Filter::triangle(Vec2::new(2.0, 1.0)),
        Filter::gaussian(Vec2::splat(2.0), 2.0),
        Filter::mitchell(Vec2::splat(2.0), 1.0 / 3.0, 1.0 / 3.0),
        Filter::lanczos_sinc(Vec2::splat(4.0), 3.0),
    ] {
        let t = f.table();
        let r = f.radius();
        for y in 0..16 {
            for x in 0..16 {
                let p = Vec2::new((x as f32 + 0.5) * r.x / 16.0, (y as f32 + 0.5) * r.y / 16.0);
                assert_eq!(t.values[y * 16 + x], f.evaluate(p), "{}", f.name());
            }
        }
        // Tabulated and continuous integrals agree.
        let exact = numeric_integral(&f, 800);
        assert!(
            (t.integral() - exact).abs() <= 0.02 * exact.abs(),
            "{}: {} vs {exact}",
            f.name(),
            t.integral()
        );
    }
}
