//! Points, vectors, rays, bounds, orthonormal frames and transforms (f32, as pbrt-v3).
//!
//! Vectors are `glam::Vec3`; points and normals use the same type, the role is in the name.

mod frame;
mod transform;

pub use frame::Frame;
pub use glam::{Mat4, Vec2, Vec3};
pub use transform::Transform;

/// A ray `o + t d` for `t` in `(0, t_max)`. `d` need not be normalised, but the renderer keeps
/// it unit length.
#[derive(Clone, Copy, Debug)]
pub struct Ray {
    /// Origin.
    pub o: Vec3,
    /// Direction.
    pub d: Vec3,
    /// Upper end of the parametric range.
    pub t_max: f32,
}

impl Ray {
    /// A ray with an unbounded range.
    pub fn new(o: Vec3, d: Vec3) -> Ray {
        Ray {
            o,
            d,
            t_max: f32::INFINITY,
        }
    }
    /// The point at parameter `t`.
    pub fn at(&self, t: f32) -> Vec3 {
        self.o + self.d * t
    }
}

/// An axis-aligned bounding box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds3 {
    /// Lower corner.
    pub min: Vec3,
    /// Upper corner.
    pub max: Vec3,
}

impl Bounds3 {
    /// The empty box (inverted, so that any union fixes it).
    pub const EMPTY: Bounds3 = Bounds3 {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };
    /// The box containing one point.
    pub fn from_point(p: Vec3) -> Bounds3 {
        Bounds3 { min: p, max: p }
    }
    /// The union with a point.
    pub fn union_point(self, p: Vec3) -> Bounds3 {
        Bounds3 {
            min: self.min.min(p),
            max: self.max.max(p),
        }
    }
    /// The union with another box.
    pub fn union(self, b: Bounds3) -> Bounds3 {
        Bounds3 {
            min: self.min.min(b.min),
            max: self.max.max(b.max),
        }
    }
    /// True if the box contains no point.
    pub fn is_empty(&self) -> bool {
        self.min.x > self.max.x || self.min.y > self.max.y || self.min.z > self.max.z
    }
    /// Centre of the box.
    pub fn center(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }
    /// Extent along each axis.
    pub fn diagonal(&self) -> Vec3 {
        self.max - self.min
    }
    /// The centre and radius of a sphere that contains the box.
    pub fn bounding_sphere(&self) -> (Vec3, f32) {
        if self.is_empty() {
            return (Vec3::ZERO, 0.0);
        }
        let c = self.center();
        (c, (self.max - c).length())
    }
}

/// `n` flipped, if needed, to lie in the hemisphere of `v`.
#[inline]
pub fn face_forward(n: Vec3, v: Vec3) -> Vec3 {
    if n.dot(v) < 0.0 {
        -n
    } else {
        n
    }
}

/// Mirror reflection of `wo` about `n` (both pointing away from the surface).
#[inline]
pub fn reflect(wo: Vec3, n: Vec3) -> Vec3 {
    -wo + 2.0 * wo.dot(n) * n
}

/// Refraction of `wi` (pointing away from the surface, on the side of `n`) through an interface
/// with relative index `eta = eta_i / eta_t`; `None` on total internal reflection.
#[inline]
pub fn refract(wi: Vec3, n: Vec3, eta: f32) -> Option<Vec3> {
    let cos_i = n.dot(wi);
    let sin2_i = (1.0 - cos_i * cos_i).max(0.0);
    let sin2_t = eta * eta * sin2_i;
    if sin2_t >= 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    Some(eta * -wi + (eta * cos_i - cos_t) * n)
}

/// The unit direction with spherical coordinates `(θ, φ)` about the z axis.
#[inline]
pub fn spherical_direction(sin_theta: f32, cos_theta: f32, phi: f32) -> Vec3 {
    Vec3::new(sin_theta * phi.cos(), sin_theta * phi.sin(), cos_theta)
}

/// The angle between unit vectors `a` and `b`, accurate for small angles: 2 asin(|a − b| / 2)
/// in double precision. (acos of their f32 dot product is 0 below 2.4e-4 rad, where the dot
/// product rounds to 1, and moves in steps of 1e-4 rad above.)
#[inline]
pub fn angle_between(a: Vec3, b: Vec3) -> f64 {
    let d = (a - b).as_dvec3().length();
    2.0 * (0.5 * d).min(1.0).asin()
}

/// Spherical angle θ ∈ [0, π] of a unit vector (about z).
#[inline]
pub fn spherical_theta(v: Vec3) -> f32 {
    v.z.clamp(-1.0, 1.0).acos()
}

/// Spherical angle φ ∈ [0, 2π) of a vector (about z).
#[inline]
pub fn spherical_phi(v: Vec3) -> f32 {
    let p = v.y.atan2(v.x);
    if p < 0.0 {
        p + 2.0 * std::f32::consts::PI
    } else {
        p
    }
}

/// How far [`offset_ray_origin`] moves a ray's origin off a surface point `p` (along its unit
/// normal): scaled by the magnitude of `p`.
#[inline]
pub fn ray_offset(p: Vec3) -> f32 {
    4e-6 * (1.0 + p.abs().max_element())
}

/// An offset origin for rays leaving a surface at `p` with geometric normal `n`, on the side of
/// `w`, far enough to avoid self-intersection ([`ray_offset`]).
#[inline]
pub fn offset_ray_origin(p: Vec3, n: Vec3, w: Vec3) -> Vec3 {
    let off = n * ray_offset(p);
    if w.dot(n) < 0.0 {
        p - off
    } else {
        p + off
    }
}

/// The ray from `p` (normal `n`) towards the point `target`, stopping just short of it.
/// Returns the ray with a unit direction and `t_max` set for an occlusion test.
#[inline]
pub fn spawn_ray_to(p: Vec3, n: Vec3, target: Vec3, target_n: Vec3) -> Ray {
    let d0 = target - p;
    let o = offset_ray_origin(p, n, d0);
    let t = if target_n == Vec3::ZERO {
        target
    } else {
        offset_ray_origin(target, target_n, -d0)
    };
    let d = t - o;
    let len = d.length();
    Ray {
        o,
        d: d / len,
        t_max: len * (1.0 - 1e-4),
    }
}
