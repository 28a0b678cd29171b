//! Shapes: triangle meshes, spheres and disks, in world space. Each shape intersects rays
//! (returning the local geometry) and samples points on itself by area (and, for spheres, by
//! the solid angle they subtend), which area lights use.

mod sphere;
mod triangle;

pub use sphere::{Disk, Sphere};
pub use triangle::{intersect_triangle, Triangle4, TriangleMesh, TriangleRay};

use crate::geometry::{Bounds3, Ray, Vec2, Vec3};
use crate::interaction::SurfaceInteraction;

/// A point sampled on a shape.
#[derive(Clone, Copy, Debug)]
pub struct ShapeSample {
    /// Position.
    pub p: Vec3,
    /// Surface normal there (the emitting side of an area light).
    pub n: Vec3,
    /// Density with respect to area on the shape.
    pub pdf_area: f32,
}

/// One geometric primitive.
#[derive(Clone, Debug)]
pub enum Shape {
    /// Triangle `tri` of mesh `mesh` (indices into [`crate::scene::Scene::meshes`]).
    Triangle {
        /// Mesh index.
        mesh: u32,
        /// Triangle index within the mesh.
        tri: u32,
    },
    /// A sphere.
    Sphere(Sphere),
    /// A disk.
    Disk(Disk),
}

/// A ray hit before the local geometry is computed: primitive, distance and the shape's own
/// hit coordinates (barycentrics for triangles).
#[derive(Clone, Copy, Debug)]
pub struct RawHit {
    /// Primitive index.
    pub prim: u32,
    /// Ray parameter.
    pub t: f32,
    /// Shape-specific coordinates (triangle barycentrics b1, b2).
    pub uv: Vec2,
}

impl Shape {
    /// World-space bounds.
    pub fn bounds(&self, meshes: &[TriangleMesh]) -> Bounds3 {
        match self {
            Shape::Triangle { mesh, tri } => {
                let [a, b, c] = meshes[*mesh as usize].vertices(*tri as usize);
                Bounds3::from_point(a).union_point(b).union_point(c)
            }
            Shape::Sphere(s) => s.bounds(),
            Shape::Disk(d) => d.bounds(),
        }
    }
    /// Surface area.
    pub fn area(&self, meshes: &[TriangleMesh]) -> f32 {
        match self {
            Shape::Triangle { mesh, tri } => meshes[*mesh as usize].area(*tri as usize),
            Shape::Sphere(s) => s.area(),
            Shape::Disk(d) => d.area(),
        }
    }
    /// The nearest hit in `(0, ray.t_max)`: `(t, shape coordinates)`.
    #[inline]
    pub fn intersect(&self, meshes: &[TriangleMesh], ray: &Ray) -> Option<(f32, Vec2)> {
        match self {
            Shape::Triangle { mesh, tri } => {
                let [a, b, c] = meshes[*mesh as usize].vertices(*tri as usize);
                intersect_triangle(ray, a, b, c).map(|(t, b1, b2)| (t, Vec2::new(b1, b2)))
            }
            Shape::Sphere(s) => s.intersect(ray),
            Shape::Disk(d) => d.intersect(ray),
        }
    }
    /// The local geometry of a hit found by [`Self::intersect`].
    pub fn interaction(&self, meshes: &[TriangleMesh], ray: &Ray, hit: &RawHit) -> SurfaceInteraction {
        let mut si = match self {
            Shape::Triangle { mesh, tri } => meshes[*mesh as usize].interaction(*tri as usize, hit.uv.x, hit.uv.y),
            Shape::Sphere(s) => s.interaction(ray.at(hit.t)),
            Shape::Disk(d) => d.interaction(ray.at(hit.t)),
        };
        si.t = hit.t;
        si.wo = -ray.d;
        si.prim = hit.prim;
        si
    }
    /// Samples a point uniformly by area.
    pub fn sample_area(&self, meshes: &[TriangleMesh], u: Vec2) -> ShapeSample {
        match self {
            Shape::Triangle { mesh, tri } => meshes[*mesh as usize].sample(*tri as usize, u),
            Shape::Sphere(s) => s.sample_area(u),
            Shape::Disk(d) => d.sample_area(u),
        }
    }
    /// Samples a point as seen from `p_ref`, returning the sample and its density with respect
    /// to solid angle at `p_ref` (spheres sample the cone they subtend, as pbrt-v3; other shapes
    /// convert the area density). The caller tests visibility.
    pub fn sample_from(&self, meshes: &[TriangleMesh], p_ref: Vec3, u: Vec2) -> Option<(ShapeSample, f32)> {
        if let Shape::Sphere(s) = self {
            if let Some(r) = s.sample_cone(p_ref, u) {
                return Some(r);
            }
        }
        let s = self.sample_area(meshes, u);
        let pdf = crate::sampling::solid_angle_to_area(1.0, p_ref, s.p, s.n);
        if pdf == 0.0 {
            return None;
        }
        // p_ω = p_A / (|cos θ| / d²)
        let pdf_w = s.pdf_area / pdf;
        if !pdf_w.is_finite() {
            return None;
        }
        Some((s, pdf_w))
    }
    /// The solid-angle density of [`Self::sample_from`] for the direction from `p_ref` to
    /// the point `p` with normal `n` on this shape.
    pub fn pdf_from(&self, meshes: &[TriangleMesh], p_ref: Vec3, p: Vec3, n: Vec3) -> f32 {
        if let Shape::Sphere(s) = self {
            if let Some(pdf) = s.pdf_cone(p_ref) {
                return pdf;
            }
        }
        let g = crate::sampling::solid_angle_to_area(1.0, p_ref, p, n);
        if g == 0.0 {
            return 0.0;
        }
        let pdf = 1.0 / (self.area(meshes) * g);
        if pdf.is_finite() {
            pdf
        } else {
            0.0
        }
    }
}
