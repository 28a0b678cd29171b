//! A medium whose density is a voxel grid (pbrt-v3's `GridDensityMedium`, PBRT 3rd ed.
//! §15.2.2): σa and σs scaled by a trilinearly interpolated density, sampled by delta
//! tracking and its transmittance estimated by ratio tracking, both against the majorant
//! `max density × max σt`.

use super::MediumSample;
use crate::geometry::{Ray, Transform, Vec3};
use crate::spectrum::Rgb;

/// A density grid in the unit cube of its own space (pbrt-v3's "data space": `p0`–`p1` of the
/// file mapped to `[0, 1]³`), with constant coefficients it scales.
#[derive(Clone, Debug, PartialEq)]
pub struct GridDensityMedium {
    /// Absorption coefficient at density 1.
    pub sigma_a: Rgb,
    /// Scattering coefficient at density 1.
    pub sigma_s: Rgb,
    /// Extinction coefficient at density 1 (σa + σs).
    pub sigma_t: Rgb,
    /// Samples along x, y, z.
    pub n: [usize; 3],
    /// `nx · ny · nz` densities, x fastest (pbrt-v3's layout: index `(z ny + y) nx + x`).
    pub density: Vec<f32>,
    /// World → the grid's unit cube.
    pub world_to_grid: Transform,
    /// The majorant: the largest density times the largest channel of σt.
    pub majorant: f32,
}

impl GridDensityMedium {
    /// The grid medium; `None` unless `density` holds `n[0] n[1] n[2]` finite non-negative
    /// values. `grid_to_world` maps the unit cube to the world.
    pub fn new(sigma_a: Rgb, sigma_s: Rgb, n: [usize; 3], density: Vec<f32>, grid_to_world: Transform) -> Option<Self> {
        if n.contains(&0) || density.len() != n[0] * n[1] * n[2] {
            return None;
        }
        if density.iter().any(|d| !(d.is_finite() && *d >= 0.0)) {
            return None;
        }
        let sigma_t = sigma_a + sigma_s;
        let max_density = density.iter().fold(0.0f32, |m, &d| m.max(d));
        Some(GridDensityMedium {
            sigma_a,
            sigma_s,
            sigma_t,
            n,
            density,
            world_to_grid: grid_to_world.inverse(),
            majorant: max_density * sigma_t.max_component(),
        })
    }

    /// The density at voxel sample `(x, y, z)`; 0 outside the grid (as pbrt-v3).
    #[inline]
    fn d(&self, x: i64, y: i64, z: i64) -> f32 {
        let [nx, ny, nz] = self.n.map(|v| v as i64);
        if x < 0 || y < 0 || z < 0 || x >= nx || y >= ny || z >= nz {
            return 0.0;
        }
        self.density[((z * ny + y) * nx + x) as usize]
    }

    /// The density at a point `p` of grid space: samples sit at voxel centres and are
    /// interpolated trilinearly (so within half a voxel of the cube's faces it falls towards 0,
    /// as in pbrt-v3); 0 outside the unit cube (where pbrt-v3 never looks it up).
    pub fn density_at(&self, p: Vec3) -> f32 {
        if !(p.cmpge(Vec3::ZERO).all() && p.cmple(Vec3::ONE).all()) {
            return 0.0;
        }
        let s = Vec3::new(
            p.x * self.n[0] as f32 - 0.5,
            p.y * self.n[1] as f32 - 0.5,
            p.z * self.n[2] as f32 - 0.5,
        );
        let f = s.floor();
        let (x, y, z) = (f.x as i64, f.y as i64, f.z as i64);
        let w = s - f;
        let lerp = |t: f32, a: f32, b: f32| a + t * (b - a);
        let d00 = lerp(w.x, self.d(x, y, z), self.d(x + 1, y, z));
        let d10 = lerp(w.x, self.d(x, y + 1, z), self.d(x + 1, y + 1, z));
        let d01 = lerp(w.x, self.d(x, y, z + 1), self.d(x + 1, y, z + 1));
        let d11 = lerp(w.x, self.d(x, y + 1, z + 1), self.d(x + 1, y + 1, z + 1));
        lerp(w.z, lerp(w.y, d00, d10), lerp(w.y, d01, d11))
    }

    /// The part of `ray` (unit direction) within `(0, t_max)` inside the grid's cube, as world
    /// distances `(t0, t1)` with the ray in grid space (`o`, `d`); `None` if it misses.
    fn clip(&self, ray: &Ray, t_max: f32) -> Option<(f32, f32, Vec3, Vec3)> {
        let o = self.world_to_grid.point(ray.o);
        let d = self.world_to_grid.vector(ray.d);
        let (mut t0, mut t1) = (0.0f32, t_max);
        for a in 0..3 {
            let inv = 1.0 / d[a];
            let (mut near, mut far) = ((0.0 - o[a]) * inv, (1.0 - o[a]) * inv);
            if near > far {
                std::mem::swap(&mut near, &mut far);
            }
            // NaN (a ray in the plane of a face) leaves the bound unchanged.
            if near > t0 {
                t0 = near;
            }
            if far < t1 {
                t1 = far;
            }
            if t0 > t1 {
                return None;
            }
        }
        Some((t0, t1, o, d))
    }

    /// The optical depth at density scale 1, ∫ρ(o + t d) dt over `(0, t_max)` of `ray` (unit
    /// direction), exactly: within one cell of the interpolation lattice (between voxel
    /// centres) the trilinear density restricted to a line is a cubic in t, which two-point
    /// Gauss–Legendre quadrature integrates exactly, so the ray is cut at every lattice plane
    /// it crosses (at most `nx + ny + nz + 1` pieces). Path-space MLT's transmittance and
    /// free-flight densities need it in closed form; delta tracking samples σ̄ρ(t)·exp(−σ̄ ∫ρ)
    /// exactly (σ̄ = avg σt), and this gives that density's value.
    pub fn optical_depth(&self, ray: &Ray, t_max: f32) -> f32 {
        let Some((t0, t1, o, d)) = self.clip(ray, t_max) else {
            return 0.0;
        };
        let (t0, t1) = (t0 as f64, t1 as f64);
        if !(t1 > t0) {
            return 0.0;
        }
        // Lattice coordinates s = p n − 1/2: cells lie between integer s.
        let n = self.n.map(|v| v as f64);
        let os = [0, 1, 2].map(|a| o[a] as f64 * n[a] - 0.5);
        let ds = [0, 1, 2].map(|a| d[a] as f64 * n[a]);
        // Per axis: the next lattice plane crossed (as an integer s) and where.
        let mut plane = [0.0f64; 3];
        let mut next = [f64::INFINITY; 3];
        for a in 0..3 {
            if ds[a] != 0.0 {
                let s0 = os[a] + ds[a] * t0;
                plane[a] = if ds[a] > 0.0 { s0.floor() + 1.0 } else { s0.ceil() - 1.0 };
                next[a] = (plane[a] - os[a]) / ds[a];
            }
        }
        let at = |t: f64| -> f64 {
            let p = Vec3::new(
                (o.x as f64 + d.x as f64 * t) as f32,
                (o.y as f64 + d.y as f64 * t) as f32,
                (o.z as f64 + d.z as f64 * t) as f32,
            );
            self.density_at(p) as f64
        };
        let gauss = 0.5 / 3f64.sqrt();
        let mut sum = 0.0f64;
        let mut ta = t0;
        loop {
            let a = (0..3).min_by(|&i, &j| next[i].total_cmp(&next[j])).unwrap_or(0);
            let tb = next[a].min(t1);
            if tb > ta {
                let (m, h) = (0.5 * (ta + tb), tb - ta);
                sum += 0.5 * h * (at(m - gauss * h) + at(m + gauss * h));
            }
            if tb >= t1 {
                return sum as f32;
            }
            ta = tb;
            plane[a] += ds[a].signum();
            next[a] = (plane[a] - os[a]) / ds[a];
        }
    }

    /// The density scale ρ at the world point `p` (0 outside the grid).
    #[inline]
    pub fn density_at_world(&self, p: Vec3) -> f32 {
        self.density_at(self.world_to_grid.point(p))
    }

    /// The ratio-tracking estimate of the transmittance over `(0, t_max)` of `ray` (Novák et
    /// al. 2014): tentative collisions at rate μ (the majorant), each multiplying the estimate by
    /// the null-collision probability `1 − σt ρ / μ` per channel. Unbiased; in `[0, 1]`.
    pub fn tr(&self, ray: &Ray, t_max: f32, u: &mut impl FnMut() -> f32) -> Rgb {
        let Some((t0, t1, o, d)) = self.clip(ray, t_max) else {
            return Rgb::WHITE;
        };
        if !(self.majorant > 0.0) {
            return Rgb::WHITE;
        }
        let inv_mu = 1.0 / self.majorant;
        let mut tr = Rgb::WHITE;
        let mut t = t0;
        loop {
            t -= (1.0 - u()).ln() * inv_mu;
            if t >= t1 {
                return tr;
            }
            let rho = self.density_at(o + d * t);
            tr *= Rgb::WHITE - self.sigma_t * (rho * inv_mu);
            if tr.is_black() {
                return tr;
            }
        }
    }

    /// Delta tracking with per-channel weights (Kutz et al. 2017's spectral tracking, which is
    /// pbrt-v3's delta tracking when σt is grey): tentative collisions at rate μ; at each, a
    /// real collision with probability `P = avg(σt ρ) / μ`, weighted `σs ρ / (μ P)` (it scatters:
    /// absorption is the part of the weight that is missing), otherwise a null one weighted
    /// `(μ − σt ρ) / (μ (1 − P))`. For grey σt the weights are the albedo and 1.
    pub fn sample(&self, ray: &Ray, t_max: f32, u: &mut impl FnMut() -> f32) -> MediumSample {
        let pass = MediumSample {
            t: t_max,
            scattered: false,
            beta: Rgb::WHITE,
        };
        let Some((t0, t1, o, d)) = self.clip(ray, t_max) else {
            return pass;
        };
        if !(self.majorant > 0.0) {
            return pass;
        }
        let mu = self.majorant;
        let mut beta = Rgb::WHITE;
        let mut t = t0;
        loop {
            t -= (1.0 - u()).ln() / mu;
            if t >= t1 {
                return MediumSample { beta, ..pass };
            }
            let rho = self.density_at(o + d * t);
            let sigma_t = self.sigma_t * rho;
            let p_real = (sigma_t.average() / mu).min(1.0);
            if u() < p_real {
                return MediumSample {
                    t,
                    scattered: true,
                    beta: beta * self.sigma_s * (rho / (mu * p_real)),
                };
            }
            beta = beta * (Rgb::splat(mu) - sigma_t) / (mu * (1.0 - p_real));
        }
    }
}
