//! Shared helpers of the BSDF tests: a seeded RNG, sphere binning with adaptive quadrature of
//! a pdf per bin, and Pearson's χ² goodness-of-fit test (as pbrt-v4's and Mitsuba's suites).
#![allow(dead_code)]

use glam::{Vec2, Vec3};

/// PCG32 (O'Neill), seeded; enough for tests and independent of other crates.
pub struct Pcg32 {
    state: u64,
    inc: u64,
}

impl Pcg32 {
    /// A generator for `seed`.
    pub fn new(seed: u64) -> Pcg32 {
        let mut r = Pcg32 {
            state: 0,
            inc: (seed << 1) | 1,
        };
        r.next_u32();
        r.state = r.state.wrapping_add(0x853c_49e6_748f_ea9b ^ seed);
        r.next_u32();
        r
    }
    /// 32 random bits.
    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.state = old.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(self.inc);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        xorshifted.rotate_right(rot)
    }
    /// Uniform in [0, 1).
    pub fn f32(&mut self) -> f32 {
        (self.next_u32() >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
    }
    /// A uniform 2D sample.
    pub fn vec2(&mut self) -> Vec2 {
        Vec2::new(self.f32(), self.f32())
    }
    /// A uniform direction on the sphere.
    pub fn sphere(&mut self) -> Vec3 {
        let z = 1.0 - 2.0 * self.f32();
        let r = (1.0 - z * z).max(0.0).sqrt();
        let phi = 2.0 * std::f32::consts::PI * self.f32();
        Vec3::new(r * phi.cos(), r * phi.sin(), z)
    }
    /// A uniform direction in the upper hemisphere, at least `min_cos` from the horizon.
    pub fn upper(&mut self, min_cos: f32) -> Vec3 {
        loop {
            let v = self.sphere();
            if v.z > min_cos {
                return v;
            }
        }
    }
}

/// The direction with the given cos θ and φ.
pub fn dir(cos_theta: f64, phi: f64) -> Vec3 {
    let s = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    Vec3::new((s * phi.cos()) as f32, (s * phi.sin()) as f32, cos_theta as f32)
}

fn simpson(f: &dyn Fn(f64) -> f64, a: f64, b: f64, eps: f64) -> f64 {
    #[allow(clippy::too_many_arguments)]
    fn rec(f: &dyn Fn(f64) -> f64, a: f64, b: f64, fa: f64, fm: f64, fb: f64, whole: f64, eps: f64, depth: u32) -> f64 {
        let m = 0.5 * (a + b);
        let (lm, rm) = (0.5 * (a + m), 0.5 * (m + b));
        let (flm, frm) = (f(lm), f(rm));
        let left = (m - a) / 6.0 * (fa + 4.0 * flm + fm);
        let right = (b - m) / 6.0 * (fm + 4.0 * frm + fb);
        let delta = left + right - whole;
        if depth == 0 || delta.abs() <= 15.0 * eps {
            left + right + delta / 15.0
        } else {
            rec(f, a, m, fa, flm, fm, left, eps / 2.0, depth - 1)
                + rec(f, m, b, fm, frm, fb, right, eps / 2.0, depth - 1)
        }
    }
    // Pre-subdivide so that a narrow peak cannot hide between the first nodes.
    let pieces = 6;
    let h = (b - a) / pieces as f64;
    (0..pieces)
        .map(|i| {
            let (x0, x1) = (a + i as f64 * h, a + (i + 1) as f64 * h);
            let xm = 0.5 * (x0 + x1);
            let (f0, fm, f1) = (f(x0), f(xm), f(x1));
            let whole = (x1 - x0) / 6.0 * (f0 + 4.0 * fm + f1);
            rec(f, x0, x1, f0, fm, f1, whole, eps / pieces as f64, 12)
        })
        .sum()
}

/// A (cos θ, φ) binning of the sphere: `nc` equal-area cos θ bands × `np` φ sectors.
pub struct Grid {
    /// cos θ bands.
    pub nc: usize,
    /// φ sectors.
    pub np: usize,
}

impl Grid {
    /// The bin of a direction.
    pub fn bin(&self, w: Vec3) -> usize {
        let c = w.z.clamp(-1.0, 1.0) as f64;
        let mut phi = (w.y as f64).atan2(w.x as f64);
        if phi < 0.0 {
            phi += 2.0 * std::f64::consts::PI;
        }
        let ic = (((c + 1.0) * 0.5 * self.nc as f64) as usize).min(self.nc - 1);
        let ip = ((phi / (2.0 * std::f64::consts::PI) * self.np as f64) as usize).min(self.np - 1);
        ic * self.np + ip
    }
    /// ∫ pdf dω over each bin, by nested adaptive Simpson quadrature in (cos θ, φ)
    /// (dω = d cos θ dφ).
    pub fn integrate(&self, pdf: &dyn Fn(Vec3) -> f32) -> Vec<f64> {
        let mut out = vec![0.0; self.nc * self.np];
        let dc = 2.0 / self.nc as f64;
        let dp = 2.0 * std::f64::consts::PI / self.np as f64;
        for ic in 0..self.nc {
            for ip in 0..self.np {
                let (c0, p0) = (-1.0 + ic as f64 * dc, ip as f64 * dp);
                let inner = |c: f64| simpson(&|p: f64| pdf(dir(c, p)) as f64, p0, p0 + dp, 1e-5);
                out[ic * self.np + ip] = simpson(&inner, c0, c0 + dc, 1e-6);
            }
        }
        out
    }
}

/// Regularised upper incomplete gamma Q(a, x): the `mcmc` library's (one implementation
/// serves the sampling library and the renderer's tests).
pub use mcmc::diagnostics::gamma_q;

/// Result of a χ² test.
#[derive(Debug)]
pub struct Chi2 {
    /// The statistic.
    pub stat: f64,
    /// Degrees of freedom.
    pub dof: usize,
    /// p-value.
    pub p: f64,
    /// ∫ pdf over the sphere by quadrature.
    pub pdf_integral: f64,
}

/// Pearson's χ² test of `n` draws of `sample` against the density `pdf` on `grid`.
///
/// Samples that fail (`None`) are a cell of their own with expectation n(1 − ∫pdf), so that a
/// pdf that over- or under-counts the mass the sampler produces is detected too. Cells with an
/// expected count below 5 are pooled into one (the χ² approximation needs ≳ 5 per cell).
pub fn chi2_test(
    grid: &Grid,
    n: usize,
    seed: u64,
    mut sample: impl FnMut(Vec2) -> Option<Vec3>,
    pdf: &dyn Fn(Vec3) -> f32,
) -> Chi2 {
    let expected_p = grid.integrate(pdf);
    let mut obs = vec![0.0f64; expected_p.len() + 1];
    let mut rng = Pcg32::new(seed);
    for _ in 0..n {
        match sample(rng.vec2()) {
            Some(w) if w.is_finite() => obs[grid.bin(w)] += 1.0,
            _ => *obs.last_mut().unwrap() += 1.0,
        }
    }
    let total: f64 = expected_p.iter().sum();
    let mut exp: Vec<f64> = expected_p.iter().map(|p| p * n as f64).collect();
    exp.push(((1.0 - total) * n as f64).max(0.0));
    let mut cells: Vec<(f64, f64)> = exp.into_iter().zip(obs).collect();
    cells.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap());
    let (mut pool_e, mut pool_o) = (0.0, 0.0);
    let mut stat = 0.0;
    let mut dof = 0usize;
    for (e, o) in cells {
        if e < 5.0 {
            pool_e += e;
            pool_o += o;
            continue;
        }
        stat += (o - e) * (o - e) / e;
        dof += 1;
    }
    if pool_e > 0.0 {
        stat += (pool_o - pool_e) * (pool_o - pool_e) / pool_e;
        dof += 1;
    } else if pool_o > 0.0 {
        // Samples where the pdf claims there is no mass at all.
        stat = f64::INFINITY;
    }
    let dof = dof.saturating_sub(1).max(1);
    let p = if stat.is_finite() {
        gamma_q(dof as f64 / 2.0, stat / 2.0)
    } else {
        0.0
    };
    Chi2 {
        stat,
        dof,
        p,
        pdf_integral: total,
    }
}

/// The Šidák-corrected per-test significance for `tests` tests at overall level `alpha`.
pub fn sidak(alpha: f64, tests: usize) -> f64 {
    1.0 - (1.0 - alpha).powf(1.0 / tests as f64)
}
