//! The local geometry at a ray–surface hit, as pbrt-v3's `SurfaceInteraction`.

use crate::geometry::{Vec2, Vec3};

/// Shading geometry: the interpolated normal and tangent used by BSDFs (may differ from the
/// true surface geometry; thesis §5.3 on the consequences for the adjoint).
#[derive(Clone, Copy, Debug)]
pub struct Shading {
    /// Shading normal (unit; in the same hemisphere as the geometric normal).
    pub n: Vec3,
    /// Shading ∂p/∂u (not necessarily unit or orthogonal to `n`).
    pub dpdu: Vec3,
}

/// The geometry at a point on a surface.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceInteraction {
    /// Position.
    pub p: Vec3,
    /// Geometric normal (unit). Its orientation is the shape's (after `ReverseOrientation` and
    /// handedness flips): area lights emit on this side.
    pub n: Vec3,
    /// Surface parameterisation (texture coordinates).
    pub uv: Vec2,
    /// ∂p/∂u.
    pub dpdu: Vec3,
    /// ∂p/∂v.
    pub dpdv: Vec3,
    /// Shading geometry.
    pub shading: Shading,
    /// Direction towards where the ray came from (unit), or zero for a sampled point.
    pub wo: Vec3,
    /// Ray parameter of the hit.
    pub t: f32,
    /// Index of the primitive in the scene.
    pub prim: u32,
}

impl SurfaceInteraction {
    /// The geometry at `p` of a shape (geometric normal `n`, shading normal `ns`), before a ray
    /// is known: `wo`, `t` and `prim` are filled in by [`crate::shape::Shape::interaction`].
    pub fn on_surface(p: Vec3, n: Vec3, ns: Vec3, uv: Vec2, dpdu: Vec3, dpdv: Vec3) -> SurfaceInteraction {
        SurfaceInteraction {
            p,
            n,
            uv,
            dpdu,
            dpdv,
            shading: Shading { n: ns, dpdu },
            wo: Vec3::ZERO,
            t: 0.0,
            prim: 0,
        }
    }
}
