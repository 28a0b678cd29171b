//! Triangle meshes and the watertight ray–triangle test (Woop, Benthin and Wald 2013, as in
//! pbrt-v3 §3.6.2), written for f32 with a double-precision fallback on edges.

use super::ShapeSample;
use crate::geometry::{Frame, Ray, Vec2, Vec3};
use crate::interaction::SurfaceInteraction;
use crate::sampling::uniform_sample_triangle;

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
        let [a, b, c] = self.vertices(tri);
        0.5 * (b - a).cross(c - a).length()
    }
    fn uvs(&self, tri: usize) -> [Vec2; 3] {
        match &self.uv {
            Some(uv) => {
                let [a, b, c] = self.idx(tri);
                [uv[a], uv[b], uv[c]]
            }
            None => [Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), Vec2::new(1.0, 1.0)],
        }
    }
    /// The oriented geometric normal at barycentrics (b0, b1, b2) with its interpolated
    /// shading normal: pbrt-v3's rule (face-forward to the shading normal if the mesh has
    /// normals, else flip if `flip_normals`).
    fn normals(&self, tri: usize, b: [f32; 3]) -> (Vec3, Vec3) {
        let [p0, p1, p2] = self.vertices(tri);
        let mut ng = (p0 - p2).cross(p1 - p2).normalize_or_zero();
        match &self.n {
            Some(n) => {
                let [a, bi, c] = self.idx(tri);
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
        let [p0, p1, p2] = self.vertices(tri);
        let [uv0, uv1, uv2] = self.uvs(tri);
        let duv02 = uv0 - uv2;
        let duv12 = uv1 - uv2;
        let dp02 = p0 - p2;
        let dp12 = p1 - p2;
        let det = duv02.x * duv12.y - duv02.y * duv12.x;
        let (mut ng, ns) = self.normals(tri, [b0, b1, b2]);
        if ng == Vec3::ZERO {
            ng = Vec3::Z;
        }
        let (mut dpdu, mut dpdv) = (Vec3::ZERO, Vec3::ZERO);
        let mut ok = det.abs() >= 1e-8;
        if ok {
            let inv = 1.0 / det;
            dpdu = (duv12.y * dp02 - duv02.y * dp12) * inv;
            dpdv = (-duv12.x * dp02 + duv02.x * dp12) * inv;
            ok = dpdu.cross(dpdv).length_squared() > 0.0 && dpdu.is_finite() && dpdv.is_finite();
        }
        if !ok {
            let f = Frame::from_normal(ng);
            dpdu = f.s;
            dpdv = f.t;
        }
        let p = b0 * p0 + b1 * p1 + b2 * p2;
        let uv = b0 * uv0 + b1 * uv1 + b2 * uv2;
        SurfaceInteraction::on_surface(p, ng, ns, uv, dpdu, dpdv)
    }
    /// Samples a point of triangle `tri` uniformly by area.
    pub fn sample(&self, tri: usize, u: Vec2) -> ShapeSample {
        let b = uniform_sample_triangle(u);
        let [p0, p1, p2] = self.vertices(tri);
        let b2 = 1.0 - b.x - b.y;
        let p = b.x * p0 + b.y * p1 + b2 * p2;
        let (ng, _) = self.normals(tri, [b.x, b.y, b2]);
        let area = self.area(tri);
        ShapeSample {
            p,
            n: ng,
            pdf_area: if area > 0.0 { 1.0 / area } else { 0.0 },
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

#[inline]
fn permute(v: Vec3, kx: usize, ky: usize, kz: usize) -> Vec3 {
    Vec3::new(v[kx], v[ky], v[kz])
}

/// Watertight ray–triangle intersection: `(t, b1, b2)` for a hit in `(0, ray.t_max)`, where
/// the hit point is `(1 − b1 − b2) p0 + b1 p1 + b2 p2`. Rays through shared edges hit exactly
/// one of the two triangles (no cracks), which the BVH-versus-brute-force tests rely on.
#[inline]
pub fn intersect_triangle(ray: &Ray, p0: Vec3, p1: Vec3, p2: Vec3) -> Option<(f32, f32, f32)> {
    let mut p0t = p0 - ray.o;
    let mut p1t = p1 - ray.o;
    let mut p2t = p2 - ray.o;
    let kz = max_dim(ray.d.abs());
    let kx = if kz == 2 { 0 } else { kz + 1 };
    let ky = if kx == 2 { 0 } else { kx + 1 };
    let d = permute(ray.d, kx, ky, kz);
    p0t = permute(p0t, kx, ky, kz);
    p1t = permute(p1t, kx, ky, kz);
    p2t = permute(p2t, kx, ky, kz);
    let sx = -d.x / d.z;
    let sy = -d.y / d.z;
    let sz = 1.0 / d.z;
    p0t.x += sx * p0t.z;
    p0t.y += sy * p0t.z;
    p1t.x += sx * p1t.z;
    p1t.y += sy * p1t.z;
    p2t.x += sx * p2t.z;
    p2t.y += sy * p2t.z;
    let mut e0 = p1t.x * p2t.y - p1t.y * p2t.x;
    let mut e1 = p2t.x * p0t.y - p2t.y * p0t.x;
    let mut e2 = p0t.x * p1t.y - p0t.y * p1t.x;
    if e0 == 0.0 || e1 == 0.0 || e2 == 0.0 {
        e0 = (p1t.x as f64 * p2t.y as f64 - p1t.y as f64 * p2t.x as f64) as f32;
        e1 = (p2t.x as f64 * p0t.y as f64 - p2t.y as f64 * p0t.x as f64) as f32;
        e2 = (p0t.x as f64 * p1t.y as f64 - p0t.y as f64 * p1t.x as f64) as f32;
    }
    if (e0 < 0.0 || e1 < 0.0 || e2 < 0.0) && (e0 > 0.0 || e1 > 0.0 || e2 > 0.0) {
        return None;
    }
    let det = e0 + e1 + e2;
    if det == 0.0 {
        return None;
    }
    p0t.z *= sz;
    p1t.z *= sz;
    p2t.z *= sz;
    let t_scaled = e0 * p0t.z + e1 * p1t.z + e2 * p2t.z;
    if det < 0.0 && (t_scaled >= 0.0 || t_scaled < ray.t_max * det) {
        return None;
    }
    if det > 0.0 && (t_scaled <= 0.0 || t_scaled > ray.t_max * det) {
        return None;
    }
    let inv_det = 1.0 / det;
    let b1 = e1 * inv_det;
    let b2 = e2 * inv_det;
    let t = t_scaled * inv_det;
    // Conservative t > 0 (pbrt-v3's error bound, simplified to a relative epsilon).
    let max_zt = p0t.z.abs().max(p1t.z.abs()).max(p2t.z.abs());
    if t <= max_zt * 4.0 * f32::EPSILON || !(t < ray.t_max) {
        return None;
    }
    Some((t, b1, b2))
}
