//! Triangle meshes and the watertight ray–triangle test (Woop, Benthin and Wald 2013, as in
//! pbrt-v3 §3.6.2), written for f32 with a double-precision fallback on edges.

use super::ShapeSample;
use crate::geometry::{Frame, Ray, Vec2, Vec3};
use crate::interaction::SurfaceInteraction;
use crate::sampling::uniform_sample_triangle;
use std::sync::OnceLock;

/// A triangle mesh in world space.
#[derive(Clone, Debug, Default)]
pub struct TriangleMesh {
    /// Vertex positions (world).
    pub p: Vec<Vec3>,
    /// Per-vertex shading normals (world), if given.
    pub n: Option<Vec<Vec3>>,
    /// Per-vertex texture coordinates, if given.
    pub uv: Option<Vec<Vec2>>,
    /// Three vertex indices per triangle.
    pub indices: Vec<u32>,
    /// `ReverseOrientation` XOR a handedness-swapping transform: flips the geometric normal of
    /// meshes without shading normals (pbrt-v3; with normals, the geometric normal follows them).
    pub flip_normals: bool,
    /// Per-triangle quantities that do not depend on the hit point, computed on first use
    /// (so the positions, indices and uvs must not change after the mesh is first queried).
    pub cache: TriangleCache,
}

/// The per-triangle constants of a [`TriangleMesh`] (unit face normal before orientation,
/// ∂p/∂u and ∂p/∂v, area), computed once on first use: a hit then only interpolates.
#[derive(Clone, Debug, Default)]
pub struct TriangleCache(OnceLock<Vec<TriangleConstants>>);

#[derive(Clone, Copy, Debug)]
struct TriangleConstants {
    /// `(p0 − p2) × (p1 − p2)`, normalised (zero if degenerate), before any flip.
    ng: Vec3,
    /// ∂p/∂u and ∂p/∂v from the uvs, when they are usable (else the hit builds a frame).
    dpdu: Vec3,
    dpdv: Vec3,
    dp_ok: bool,
    /// `½ |(p1 − p0) × (p2 − p0)|`.
    area: f32,
}

impl TriangleMesh {
    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }
    #[inline]
    fn idx(&self, tri: usize) -> [usize; 3] {
        let i = 3 * tri;
        [
            self.indices[i] as usize,
            self.indices[i + 1] as usize,
            self.indices[i + 2] as usize,
        ]
    }
    /// The three vertex positions of triangle `tri`.
    #[inline]
    pub fn vertices(&self, tri: usize) -> [Vec3; 3] {
        let [a, b, c] = self.idx(tri);
        [self.p[a], self.p[b], self.p[c]]
    }
    /// Area of triangle `tri`.
    pub fn area(&self, tri: usize) -> f32 {
        self.constants(tri).area
    }
    /// The constants of triangle `tri` (all of them computed on the first call).
    #[inline]
    fn constants(&self, tri: usize) -> &TriangleConstants {
        &self
            .cache
            .0
            .get_or_init(|| (0..self.triangle_count()).map(|t| self.compute_constants(t)).collect())[tri]
    }
    fn compute_constants(&self, tri: usize) -> TriangleConstants {
        let idx = self.idx(tri);
        let [p0, p1, p2] = [self.p[idx[0]], self.p[idx[1]], self.p[idx[2]]];
        let [uv0, uv1, uv2] = self.uvs(idx);
        let duv02 = uv0 - uv2;
        let duv12 = uv1 - uv2;
        let dp02 = p0 - p2;
        let dp12 = p1 - p2;
        let det = duv02.x * duv12.y - duv02.y * duv12.x;
        let (mut dpdu, mut dpdv) = (Vec3::ZERO, Vec3::ZERO);
        let mut dp_ok = det.abs() >= 1e-8;
        if dp_ok {
            let inv = 1.0 / det;
            dpdu = (duv12.y * dp02 - duv02.y * dp12) * inv;
            dpdv = (-duv12.x * dp02 + duv02.x * dp12) * inv;
            dp_ok = dpdu.cross(dpdv).length_squared() > 0.0 && dpdu.is_finite() && dpdv.is_finite();
        }
        TriangleConstants {
            ng: (p0 - p2).cross(p1 - p2).normalize_or_zero(),
            dpdu,
            dpdv,
            dp_ok,
            area: 0.5 * (p1 - p0).cross(p2 - p0).length(),
        }
    }
    fn uvs(&self, idx: [usize; 3]) -> [Vec2; 3] {
        match &self.uv {
            Some(uv) => [uv[idx[0]], uv[idx[1]], uv[idx[2]]],
            None => [Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), Vec2::new(1.0, 1.0)],
        }
    }
    /// The oriented geometric normal at barycentrics (b0, b1, b2) of the triangle with vertex
    /// indices `idx` and unit face normal `ng` (before orientation), with its interpolated shading normal: pbrt-v3's rule
    /// (face-forward to the shading normal if the mesh has normals, else flip if
    /// `flip_normals`).
    #[inline(always)]
    fn normals(&self, idx: [usize; 3], mut ng: Vec3, b: [f32; 3]) -> (Vec3, Vec3) {
        match &self.n {
            Some(n) => {
                let [a, bi, c] = idx;
                let ns = (b[0] * n[a] + b[1] * n[bi] + b[2] * n[c]).normalize_or_zero();
                let ns = if ns == Vec3::ZERO { ng } else { ns };
                if ng.dot(ns) < 0.0 {
                    ng = -ng;
                }
                (ng, ns)
            }
            None => {
                if self.flip_normals {
                    ng = -ng;
                }
                (ng, ng)
            }
        }
    }
    /// The local geometry at barycentrics (b1, b2) of triangle `tri`.
    pub fn interaction(&self, tri: usize, b1: f32, b2: f32) -> SurfaceInteraction {
        let b0 = 1.0 - b1 - b2;
        let c = self.constants(tri);
        let idx = self.idx(tri);
        let [p0, p1, p2] = [self.p[idx[0]], self.p[idx[1]], self.p[idx[2]]];
        let [uv0, uv1, uv2] = self.uvs(idx);
        let (mut ng, ns) = self.normals(idx, c.ng, [b0, b1, b2]);
        if ng == Vec3::ZERO {
            ng = Vec3::Z;
        }
        let (dpdu, dpdv) = if c.dp_ok {
            (c.dpdu, c.dpdv)
        } else {
            let f = Frame::from_normal(ng);
            (f.s, f.t)
        };
        let p = b0 * p0 + b1 * p1 + b2 * p2;
        let uv = b0 * uv0 + b1 * uv1 + b2 * uv2;
        SurfaceInteraction::on_surface(p, ng, ns, uv, dpdu, dpdv)
    }
    /// Samples a point of triangle `tri` uniformly by area.
    pub fn sample(&self, tri: usize, u: Vec2) -> ShapeSample {
        let b = uniform_sample_triangle(u);
        let c = self.constants(tri);
        let idx = self.idx(tri);
        let [p0, p1, p2] = [self.p[idx[0]], self.p[idx[1]], self.p[idx[2]]];
        let b2 = 1.0 - b.x - b.y;
        let p = b.x * p0 + b.y * p1 + b2 * p2;
        let (ng, _) = self.normals(idx, c.ng, [b.x, b.y, b2]);
        ShapeSample {
            p,
            n: ng,
            pdf_area: if c.area > 0.0 { 1.0 / c.area } else { 0.0 },
        }
    }
}

#[inline]
fn max_dim(v: Vec3) -> usize {
    if v.x > v.y {
        if v.x > v.z {
            0
        } else {
            2
        }
    } else if v.y > v.z {
        1
    } else {
        2
    }
}

/// `v` with axis `kz` moved to z and the other two following cyclically (kx = kz + 1 mod 3,
/// ky = kx + 1 mod 3), as pbrt-v3's permutation.
#[inline(always)]
fn permute(v: Vec3, kz: usize) -> Vec3 {
    match kz {
        0 => Vec3::new(v.y, v.z, v.x),
        1 => Vec3::new(v.z, v.x, v.y),
        _ => v,
    }
}

/// The per-ray part of the watertight test (the axis permutation and the shear), computed once
/// per ray and reused for every triangle the ray is tested against.
#[derive(Clone, Copy, Debug)]
pub struct TriangleRay {
    o: Vec3,
    /// The ray's dominant axis, which the permutation makes z.
    kz: u8,
    sx: f32,
    sy: f32,
    sz: f32,
    /// The ray's current `t_max` (closest-hit traversals shorten it as hits are found).
    pub t_max: f32,
}

impl TriangleRay {
    /// The precomputation for `ray`.
    #[inline]
    pub fn new(ray: &Ray) -> TriangleRay {
        let kz = max_dim(ray.d.abs());
        let d = permute(ray.d, kz);
        TriangleRay {
            o: ray.o,
            kz: kz as u8,
            sx: -d.x / d.z,
            sy: -d.y / d.z,
            sz: 1.0 / d.z,
            t_max: ray.t_max,
        }
    }

    /// A triangle vertex translated to the ray origin, permuted so that the ray's dominant
    /// axis is z, and sheared in x and y (z is scaled later, only if the edge tests pass).
    #[inline(always)]
    fn transform(&self, p: Vec3) -> (f32, f32, f32) {
        let p = permute(p - self.o, self.kz as usize);
        (p.x + self.sx * p.z, p.y + self.sy * p.z, p.z)
    }

    /// [`intersect_triangle`] for this ray.
    #[inline(always)]
    pub fn intersect(&self, p0: Vec3, p1: Vec3, p2: Vec3) -> Option<(f32, f32, f32)> {
        let (p0x, p0y, p0z) = self.transform(p0);
        let (p1x, p1y, p1z) = self.transform(p1);
        let (p2x, p2y, p2z) = self.transform(p2);
        let mut e0 = p1x * p2y - p1y * p2x;
        let mut e1 = p2x * p0y - p2y * p0x;
        let mut e2 = p0x * p1y - p0y * p1x;
        if e0 == 0.0 || e1 == 0.0 || e2 == 0.0 {
            e0 = (p1x as f64 * p2y as f64 - p1y as f64 * p2x as f64) as f32;
            e1 = (p2x as f64 * p0y as f64 - p2y as f64 * p0x as f64) as f32;
            e2 = (p0x as f64 * p1y as f64 - p0y as f64 * p1x as f64) as f32;
        }
        if (e0 < 0.0 || e1 < 0.0 || e2 < 0.0) && (e0 > 0.0 || e1 > 0.0 || e2 > 0.0) {
            return None;
        }
        let det = e0 + e1 + e2;
        if det == 0.0 {
            return None;
        }
        let (p0z, p1z, p2z) = (p0z * self.sz, p1z * self.sz, p2z * self.sz);
        let t_scaled = e0 * p0z + e1 * p1z + e2 * p2z;
        let t_max = self.t_max;
        if det < 0.0 && (t_scaled >= 0.0 || t_scaled < t_max * det) {
            return None;
        }
        if det > 0.0 && (t_scaled <= 0.0 || t_scaled > t_max * det) {
            return None;
        }
        let inv_det = 1.0 / det;
        let b1 = e1 * inv_det;
        let b2 = e2 * inv_det;
        let t = t_scaled * inv_det;
        // Conservative t > 0 (pbrt-v3's error bound, simplified to a relative epsilon).
        let max_zt = p0z.abs().max(p1z.abs()).max(p2z.abs());
        if t <= max_zt * 4.0 * f32::EPSILON || !(t < t_max) {
            return None;
        }
        Some((t, b1, b2))
    }
}

/// Watertight ray–triangle intersection: `(t, b1, b2)` for a hit in `(0, ray.t_max)`, where
/// the hit point is `(1 − b1 − b2) p0 + b1 p1 + b2 p2`. Rays through shared edges hit exactly
/// one of the two triangles (no cracks), which the BVH-versus-brute-force tests rely on.
/// Testing one ray against many triangles, [`TriangleRay`] saves the per-ray setup.
#[inline]
pub fn intersect_triangle(ray: &Ray, p0: Vec3, p1: Vec3, p2: Vec3) -> Option<(f32, f32, f32)> {
    TriangleRay::new(ray).intersect(p0, p1, p2)
}

/// Up to four triangles laid out for [`TriangleRay::intersect4`]: row `3 j + axis` holds
/// coordinate `axis` of vertex `j` of the four triangles (one lane each). Unused lanes hold
/// NaN and are masked off by the count the caller passes.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(16))]
pub struct Triangle4 {
    rows: [[f32; 4]; 9],
}

impl Triangle4 {
    /// No triangles (every coordinate NaN).
    pub const EMPTY: Triangle4 = Triangle4 {
        rows: [[f32::NAN; 4]; 9],
    };

    /// Puts triangle `[p0, p1, p2]` into lane `lane`.
    pub fn set(&mut self, lane: usize, tri: [Vec3; 3]) {
        for (j, p) in tri.iter().enumerate() {
            for axis in 0..3 {
                self.rows[3 * j + axis][lane] = p[axis];
            }
        }
    }

    /// The triangle in lane `lane`.
    #[inline]
    pub fn get(&self, lane: usize) -> [Vec3; 3] {
        let v = |j: usize| {
            Vec3::new(
                self.rows[3 * j][lane],
                self.rows[3 * j + 1][lane],
                self.rows[3 * j + 2][lane],
            )
        };
        [v(0), v(1), v(2)]
    }
}

impl TriangleRay {
    /// [`TriangleRay::intersect`] on the first `count` lanes of `tris` at once (SSE on x86_64):
    /// the nearest hit `(lane, t, b1, b2)` with `t < t_max`, the lowest lane on a tie. Each
    /// lane's arithmetic is the scalar test's, operation for operation (no fused multiply-add on
    /// either side), so the values returned are the same bits; lanes whose edge functions need
    /// the scalar test's double-precision retry are handed to it.
    #[inline(always)]
    pub fn intersect4(&self, tris: &Triangle4, count: usize) -> Option<(usize, f32, f32, f32)> {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: SSE2 is part of the x86_64 baseline; the rows are 16-byte aligned.
        unsafe {
            use std::arch::x86_64::*;
            let kz = self.kz as usize;
            let (kx, ky) = ((kz + 1) % 3, (kz + 2) % 3);
            let o = self.o.to_array();
            let (ox, oy, oz) = (_mm_set1_ps(o[kx]), _mm_set1_ps(o[ky]), _mm_set1_ps(o[kz]));
            let (sx, sy, sz) = (_mm_set1_ps(self.sx), _mm_set1_ps(self.sy), _mm_set1_ps(self.sz));
            let row = |r: usize| _mm_load_ps(tris.rows[r].as_ptr());
            // Vertex j translated, permuted and sheared, as `transform`.
            let vertex = |j: usize| {
                let px = _mm_sub_ps(row(3 * j + kx), ox);
                let py = _mm_sub_ps(row(3 * j + ky), oy);
                let pz = _mm_sub_ps(row(3 * j + kz), oz);
                (
                    _mm_add_ps(px, _mm_mul_ps(sx, pz)),
                    _mm_add_ps(py, _mm_mul_ps(sy, pz)),
                    pz,
                )
            };
            let (p0x, p0y, p0z) = vertex(0);
            let (p1x, p1y, p1z) = vertex(1);
            let (p2x, p2y, p2z) = vertex(2);
            let e0 = _mm_sub_ps(_mm_mul_ps(p1x, p2y), _mm_mul_ps(p1y, p2x));
            let e1 = _mm_sub_ps(_mm_mul_ps(p2x, p0y), _mm_mul_ps(p2y, p0x));
            let e2 = _mm_sub_ps(_mm_mul_ps(p0x, p1y), _mm_mul_ps(p0y, p1x));
            let zero = _mm_setzero_ps();
            let lanes = (1u32 << count) - 1;
            // Lanes with a zero edge function: the scalar test retries them in f64.
            let any_zero = _mm_or_ps(
                _mm_or_ps(_mm_cmpeq_ps(e0, zero), _mm_cmpeq_ps(e1, zero)),
                _mm_cmpeq_ps(e2, zero),
            );
            let retry = _mm_movemask_ps(any_zero) as u32 & lanes;
            let any_neg = _mm_or_ps(
                _mm_or_ps(_mm_cmplt_ps(e0, zero), _mm_cmplt_ps(e1, zero)),
                _mm_cmplt_ps(e2, zero),
            );
            let any_pos = _mm_or_ps(
                _mm_or_ps(_mm_cmpgt_ps(e0, zero), _mm_cmpgt_ps(e1, zero)),
                _mm_cmpgt_ps(e2, zero),
            );
            let det = _mm_add_ps(_mm_add_ps(e0, e1), e2);
            let (p0z, p1z, p2z) = (_mm_mul_ps(p0z, sz), _mm_mul_ps(p1z, sz), _mm_mul_ps(p2z, sz));
            let t_scaled = _mm_add_ps(
                _mm_add_ps(_mm_mul_ps(e0, p0z), _mm_mul_ps(e1, p1z)),
                _mm_mul_ps(e2, p2z),
            );
            let t_max = _mm_set1_ps(self.t_max);
            let t_max_det = _mm_mul_ps(t_max, det);
            // Rejections, as the scalar test's: mixed edge signs, det = 0, t out of range.
            let mut reject = _mm_and_ps(any_neg, any_pos);
            reject = _mm_or_ps(reject, _mm_cmpeq_ps(det, zero));
            let neg = _mm_and_ps(
                _mm_cmplt_ps(det, zero),
                _mm_or_ps(_mm_cmpge_ps(t_scaled, zero), _mm_cmplt_ps(t_scaled, t_max_det)),
            );
            let pos = _mm_and_ps(
                _mm_cmpgt_ps(det, zero),
                _mm_or_ps(_mm_cmple_ps(t_scaled, zero), _mm_cmpgt_ps(t_scaled, t_max_det)),
            );
            reject = _mm_or_ps(reject, _mm_or_ps(neg, pos));
            let inv_det = _mm_div_ps(_mm_set1_ps(1.0), det);
            let b1 = _mm_mul_ps(e1, inv_det);
            let b2 = _mm_mul_ps(e2, inv_det);
            let t = _mm_mul_ps(t_scaled, inv_det);
            let abs = |v: __m128| _mm_andnot_ps(_mm_set1_ps(-0.0), v);
            let max_zt = _mm_max_ps(_mm_max_ps(abs(p0z), abs(p1z)), abs(p2z));
            reject = _mm_or_ps(
                reject,
                _mm_cmple_ps(t, _mm_mul_ps(max_zt, _mm_set1_ps(4.0 * f32::EPSILON))),
            );
            // !(t < t_max), NaN included.
            reject = _mm_or_ps(reject, _mm_cmpnlt_ps(t, t_max));
            let mut hits = !(_mm_movemask_ps(reject) as u32) & lanes & !retry;
            if hits == 0 && retry == 0 {
                return None;
            }
            let mut ts = [0f32; 4];
            let mut b1s = [0f32; 4];
            let mut b2s = [0f32; 4];
            _mm_storeu_ps(ts.as_mut_ptr(), t);
            _mm_storeu_ps(b1s.as_mut_ptr(), b1);
            _mm_storeu_ps(b2s.as_mut_ptr(), b2);
            let mut best: Option<(usize, f32, f32, f32)> = None;
            let mut retry = retry;
            while hits | retry != 0 {
                let lane = (hits | retry).trailing_zeros() as usize;
                let hit = if hits & (1 << lane) != 0 {
                    Some((ts[lane], b1s[lane], b2s[lane]))
                } else {
                    let [a, b, c] = tris.get(lane);
                    self.intersect(a, b, c)
                };
                hits &= !(1 << lane);
                retry &= !(1 << lane);
                if let Some((t, b1, b2)) = hit {
                    if best.is_none_or(|(_, bt, _, _)| t < bt) {
                        best = Some((lane, t, b1, b2));
                    }
                }
            }
            best
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            let mut best: Option<(usize, f32, f32, f32)> = None;
            for lane in 0..count {
                let [a, b, c] = tris.get(lane);
                if let Some((t, b1, b2)) = self.intersect(a, b, c) {
                    if best.is_none_or(|(_, bt, _, _)| t < bt) {
                        best = Some((lane, t, b1, b2));
                    }
                }
            }
            best
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points in [−1, 1)³ from the renderer's PCG32.
    struct Gen(crate::sampler::rng::Pcg32);
    impl Gen {
        fn next(&mut self) -> f32 {
            self.0.next_f32()
        }
        fn v(&mut self) -> Vec3 {
            Vec3::new(self.next(), self.next(), self.next()) * 2.0 - Vec3::ONE
        }
    }

    /// The packet test returns, bit for bit, what the scalar test gives for its nearest lane
    /// (the lowest on a tie): on random triangles, on triangles with a vertex or an edge on
    /// the ray (zero edge functions: the double-precision retry) and on degenerate ones, for
    /// every lane count and ranges short enough to cut hits off.
    #[test]
    fn packets_agree_with_the_scalar_test_bit_for_bit() {
        let mut g = Gen(crate::sampler::rng::Pcg32::new(3, 0));
        let (mut hits, mut retried) = (0, 0);
        for i in 0..20000 {
            let o = g.v() * 2.0;
            let d = g.v().normalize_or_zero();
            if d == Vec3::ZERO {
                continue;
            }
            let mut ray = Ray::new(o, d);
            if i % 4 == 0 {
                ray.t_max = 3.0 * g.next();
            }
            let target = o + d * (0.5 + 2.0 * g.next());
            let count = 1 + i % 4;
            let mut packet = Triangle4::EMPTY;
            let mut tris = Vec::new();
            for lane in 0..count {
                let mut tri = [target + g.v(), target + g.v(), target + g.v()];
                match (i / 4 + lane) % 5 {
                    // A vertex on the ray.
                    0 => tri[0] = o + d * (1.0 + g.next()),
                    // An edge through the ray's target point.
                    1 => tri[1] = target * 2.0 - tri[0],
                    // Degenerate: two equal vertices.
                    2 => tri[2] = tri[1],
                    _ => {}
                }
                packet.set(lane, tri);
                tris.push(tri);
            }
            let tr = TriangleRay::new(&ray);
            let mut expected: Option<(usize, f32, f32, f32)> = None;
            for (lane, [a, b, c]) in tris.iter().enumerate() {
                let (p0, p1, p2) = (tr.transform(*a), tr.transform(*b), tr.transform(*c));
                let e = [
                    p1.0 * p2.1 - p1.1 * p2.0,
                    p2.0 * p0.1 - p2.1 * p0.0,
                    p0.0 * p1.1 - p0.1 * p1.0,
                ];
                if e.contains(&0.0) {
                    retried += 1;
                }
                if let Some((t, b1, b2)) = tr.intersect(*a, *b, *c) {
                    if expected.is_none_or(|(_, bt, _, _)| t < bt) {
                        expected = Some((lane, t, b1, b2));
                    }
                }
            }
            let got = tr.intersect4(&packet, count);
            let bits = |h: Option<(usize, f32, f32, f32)>| {
                h.map(|(l, t, b1, b2)| (l, t.to_bits(), b1.to_bits(), b2.to_bits()))
            };
            assert_eq!(bits(got), bits(expected), "ray {i}: {ray:?}, triangles {tris:?}");
            hits += got.is_some() as u32;
        }
        assert!(hits > 2000, "too few hits ({hits}) for a meaningful test");
        assert!(
            retried > 500,
            "too few zero edge functions ({retried}) to test the retry"
        );
    }
}
