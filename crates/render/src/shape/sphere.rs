//! Quadrics: full spheres and disks, placed by an object-to-world transform.

use super::ShapeSample;
use crate::geometry::{spherical_phi, Bounds3, Frame, Ray, Transform, Vec2, Vec3};
use crate::interaction::SurfaceInteraction;
use crate::sampling::{concentric_sample_disk, uniform_cone_pdf, uniform_sample_cone, uniform_sample_sphere};
use std::f32::consts::PI;

/// A full sphere of radius `radius` about the object-space origin. Its normal points outwards
/// unless `flip_normals` (ReverseOrientation XOR a handedness swap).
#[derive(Clone, Debug)]
pub struct Sphere {
    /// Object → world.
    pub object_to_world: Transform,
    /// Object-space radius.
    pub radius: f32,
    /// Flip the normal to point inwards.
    pub flip_normals: bool,
    center: Vec3,
    world_radius: f32,
}

impl Sphere {
    /// A sphere; the transform is expected to be a similarity (rotation, translation, uniform
    /// scale) for the solid-angle sampling to be exact.
    pub fn new(object_to_world: Transform, radius: f32, flip_normals: bool) -> Sphere {
        let center = object_to_world.point(Vec3::ZERO);
        let world_radius = object_to_world.vector(Vec3::new(radius, 0.0, 0.0)).length();
        Sphere {
            object_to_world,
            radius,
            flip_normals,
            center,
            world_radius,
        }
    }
    /// Centre in world space.
    pub fn center(&self) -> Vec3 {
        self.center
    }
    /// Radius in world space.
    pub fn world_radius(&self) -> f32 {
        self.world_radius
    }
    /// World-space bounds.
    pub fn bounds(&self) -> Bounds3 {
        let r = Vec3::splat(self.world_radius);
        Bounds3 {
            min: self.center - r,
            max: self.center + r,
        }
    }
    /// Surface area (world).
    pub fn area(&self) -> f32 {
        4.0 * PI * self.world_radius * self.world_radius
    }
    /// Nearest hit in `(0, t_max)`, intersecting in object space (in f64 for robustness).
    pub fn intersect(&self, ray: &Ray) -> Option<(f32, Vec2)> {
        let inv = self.object_to_world.inverse();
        let o = inv.point(ray.o).as_dvec3();
        let d = inv.vector(ray.d).as_dvec3();
        let r = self.radius as f64;
        let a = d.length_squared();
        let b = 2.0 * d.dot(o);
        let c = o.length_squared() - r * r;
        let disc = b * b - 4.0 * a * c;
        if disc < 0.0 {
            return None;
        }
        let root = disc.sqrt();
        let q = if b < 0.0 { -0.5 * (b - root) } else { -0.5 * (b + root) };
        let (mut t0, mut t1) = (q / a, c / q);
        if t0 > t1 {
            std::mem::swap(&mut t0, &mut t1);
        }
        let eps = 1e-5 * (1.0 + o.length()) / a.sqrt();
        let t_max = ray.t_max as f64;
        let t = if t0 > eps && t0 < t_max {
            t0
        } else if t1 > eps && t1 < t_max {
            t1
        } else {
            return None;
        };
        Some((t as f32, Vec2::ZERO))
    }
    fn oriented(&self, n: Vec3) -> Vec3 {
        if self.flip_normals {
            -n
        } else {
            n
        }
    }
    /// Local geometry at a world point on the sphere (pbrt-v3's (φ, θ) parameterisation).
    pub fn interaction(&self, p_world: Vec3) -> SurfaceInteraction {
        let inv = self.object_to_world.inverse();
        let mut p = inv.point(p_world);
        p *= self.radius / p.length().max(f32::MIN_POSITIVE);
        if p.x == 0.0 && p.y == 0.0 {
            p.x = 1e-5 * self.radius;
        }
        let phi = spherical_phi(p);
        let cos_theta = (p.z / self.radius).clamp(-1.0, 1.0);
        let theta = cos_theta.acos();
        let u = phi / (2.0 * PI);
        let v = (theta - PI) / (0.0 - PI);
        let z_radius = (p.x * p.x + p.y * p.y).sqrt();
        let (cos_phi, sin_phi) = (p.x / z_radius, p.y / z_radius);
        let dpdu_o = Vec3::new(-2.0 * PI * p.y, 2.0 * PI * p.x, 0.0);
        let dpdv_o = -PI * Vec3::new(p.z * cos_phi, p.z * sin_phi, -self.radius * theta.sin());
        let n = self.oriented(self.object_to_world.normal(p).normalize());
        let dpdu = self.object_to_world.vector(dpdu_o);
        let dpdv = self.object_to_world.vector(dpdv_o);
        SurfaceInteraction::on_surface(self.object_to_world.point(p), n, n, Vec2::new(u, v), dpdu, dpdv)
    }
    /// Uniform point by area.
    pub fn sample_area(&self, u: Vec2) -> ShapeSample {
        let d = uniform_sample_sphere(u);
        ShapeSample {
            p: self.center + self.world_radius * d,
            n: self.oriented(d),
            pdf_area: 1.0 / self.area(),
        }
    }
    /// Samples the cone of directions the sphere subtends from `p_ref` (pbrt-v3's
    /// Sphere::Sample(ref)); `None` if `p_ref` is inside, where area sampling is used instead.
    pub fn sample_cone(&self, p_ref: Vec3, u: Vec2) -> Option<(ShapeSample, f32)> {
        let to_c = self.center - p_ref;
        let dc2 = to_c.length_squared();
        let r2 = self.world_radius * self.world_radius;
        if dc2 <= r2 * 1.0001 {
            return None;
        }
        let dc = dc2.sqrt();
        let sin2_max = r2 / dc2;
        let cos_max = (1.0 - sin2_max).max(0.0).sqrt();
        let frame = Frame::from_normal(to_c / dc);
        let local = uniform_sample_cone(u, cos_max);
        let w = frame.to_world(local);
        // Nearest intersection of p_ref + t w with the sphere (clamped for grazing samples).
        let cos_t = local.z;
        let sin2_t = (1.0 - cos_t * cos_t).max(0.0);
        let t = dc * cos_t - (r2 - dc2 * sin2_t).max(0.0).sqrt();
        let p = p_ref + w * t;
        let n = (p - self.center).normalize_or_zero();
        let p = self.center + n * self.world_radius;
        Some((
            ShapeSample {
                p,
                n: self.oriented(n),
                pdf_area: 1.0 / self.area(),
            },
            uniform_cone_pdf(cos_max),
        ))
    }
    /// The solid-angle density of [`Self::sample_cone`]; `None` if `p_ref` is inside.
    pub fn pdf_cone(&self, p_ref: Vec3) -> Option<f32> {
        let dc2 = (self.center - p_ref).length_squared();
        let r2 = self.world_radius * self.world_radius;
        if dc2 <= r2 * 1.0001 {
            return None;
        }
        let cos_max = (1.0 - r2 / dc2).max(0.0).sqrt();
        Some(uniform_cone_pdf(cos_max))
    }
}

/// A disk (or annulus) at height `height` on the object-space z axis, facing +z unless
/// `flip_normals`.
#[derive(Clone, Debug)]
pub struct Disk {
    /// Object → world.
    pub object_to_world: Transform,
    /// z of the disk plane.
    pub height: f32,
    /// Outer radius.
    pub radius: f32,
    /// Inner radius (annulus).
    pub inner_radius: f32,
    /// Flip the normal to −z.
    pub flip_normals: bool,
}

impl Disk {
    /// World-space bounds.
    pub fn bounds(&self) -> Bounds3 {
        let mut b = Bounds3::EMPTY;
        for &(x, y) in &[(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
            b = b.union_point(
                self.object_to_world
                    .point(Vec3::new(x * self.radius, y * self.radius, self.height)),
            );
        }
        b
    }
    /// Area in world space (assumes a similarity transform).
    pub fn area(&self) -> f32 {
        let s = self.object_to_world.vector(Vec3::X).length();
        PI * (self.radius * self.radius - self.inner_radius * self.inner_radius) * s * s
    }
    /// Nearest hit in `(0, t_max)`.
    pub fn intersect(&self, ray: &Ray) -> Option<(f32, Vec2)> {
        let inv = self.object_to_world.inverse();
        let o = inv.point(ray.o);
        let d = inv.vector(ray.d);
        if d.z == 0.0 {
            return None;
        }
        let t = (self.height - o.z) / d.z;
        if !(t > 0.0 && t < ray.t_max) {
            return None;
        }
        let p = o + d * t;
        let r2 = p.x * p.x + p.y * p.y;
        if r2 > self.radius * self.radius || r2 < self.inner_radius * self.inner_radius {
            return None;
        }
        Some((t, Vec2::ZERO))
    }
    fn normal(&self) -> Vec3 {
        let n = self.object_to_world.normal(Vec3::Z).normalize();
        if self.flip_normals {
            -n
        } else {
            n
        }
    }
    /// Local geometry at a world point on the disk.
    pub fn interaction(&self, p_world: Vec3) -> SurfaceInteraction {
        let inv = self.object_to_world.inverse();
        let mut p = inv.point(p_world);
        p.z = self.height;
        let r_hit = (p.x * p.x + p.y * p.y).sqrt().max(1e-7);
        let phi = spherical_phi(p);
        let u = phi / (2.0 * PI);
        let v = (self.radius - r_hit) / (self.radius - self.inner_radius);
        let dpdu = self
            .object_to_world
            .vector(Vec3::new(-2.0 * PI * p.y, 2.0 * PI * p.x, 0.0));
        let dpdv = self
            .object_to_world
            .vector(Vec3::new(p.x, p.y, 0.0) * (self.inner_radius - self.radius) / r_hit);
        let n = self.normal();
        SurfaceInteraction::on_surface(self.object_to_world.point(p), n, n, Vec2::new(u, v), dpdu, dpdv)
    }
    /// Uniform point by area (the inner radius is ignored, as in pbrt-v3).
    pub fn sample_area(&self, u: Vec2) -> ShapeSample {
        let d = concentric_sample_disk(u);
        let p = self
            .object_to_world
            .point(Vec3::new(d.x * self.radius, d.y * self.radius, self.height));
        ShapeSample {
            p,
            n: self.normal(),
            pdf_area: 1.0 / self.area(),
        }
    }
}
