//! The Intel Embree 3 back-end (cargo feature `embree`), through the `embree3` crate, which
//! links the system's `libembree3` (Debian: `libembree-dev`).
//!
//! Every triangle goes into one Embree triangle geometry (the vertices of the meshes it uses,
//! copied, so shared vertices stay shared and Embree's robust mode keeps shared edges
//! watertight). Spheres and disks, which Embree has no exact primitive for and which scenes
//! have few of (mostly area lights), go into a small BVH of our own ([`Bvh`]) that is queried
//! after Embree with the range cut at Embree's hit, so the nearer of the two hits wins.
//!
//! Embree's triangle hit coordinates `(u, v)` are the barycentrics of the second and third
//! vertices in index order, with the hit point `(1 - u - v) p0 + u p1 + v p2`: exactly
//! [`RawHit::uv`]'s convention, so they are passed on unchanged.

use super::{Bvh, RayCaster};
use crate::error::{Error, Result};
use crate::geometry::{Ray, Vec2};
use crate::shape::{RawHit, Shape, TriangleMesh};
use embree3::{
    BufferUsage, BuildQuality, Device, Format, GeometryKind, IntersectContext, Ray as ERay, RayHit, Scene, SceneFlags,
    INVALID_ID,
};
use std::sync::Arc;

/// The Embree 3 back-end.
///
/// It is `Send + Sync` without an `unsafe impl` of ours: `embree3::Device` and `embree3::Scene`
/// carry the crate's own `unsafe impl Send + Sync`, which are sound for the way this type uses
/// them. Embree documents that a committed scene may be traversed (`rtcIntersect1`,
/// `rtcOccluded1`) by any number of threads at once; the scene is committed once in
/// [`Embree::build`] and never mutated afterwards (no method here takes `&mut self`); its
/// geometry buffers are Embree-allocated (`rtcSetNewGeometryBuffer`) and owned by the scene, so
/// nothing it reads during traversal can be freed or written while a query runs; and the device
/// and scene handles are reference-counted by Embree with atomic counts. The only per-query
/// state (`RTCRayHit`, `RTCIntersectContext`) lives on the calling thread's stack.
pub struct Embree {
    /// The committed scene (it retains its device).
    scene: Scene<'static>,
    /// Scene primitive index of each Embree triangle (`primID`).
    tri_prims: Vec<u32>,
    /// Spheres and disks, in a BVH of our own.
    others: Bvh,
    /// Scene primitive index of each primitive of `others`.
    other_prims: Vec<u32>,
}

/// Reads the SSE control/status register (rounding mode, flush-to-zero, denormals-are-zero).
#[cfg(target_arch = "x86_64")]
fn mxcsr() -> u32 {
    let mut v: u32 = 0;
    // SAFETY: `stmxcsr` only stores the 32-bit register into `v`, a valid, aligned u32.
    unsafe { std::arch::asm!("stmxcsr [{p}]", p = in(reg) &mut v, options(nostack, preserves_flags)) };
    v
}

/// Restores a value read by [`mxcsr`].
#[cfg(target_arch = "x86_64")]
fn set_mxcsr(v: u32) {
    // SAFETY: `ldmxcsr` loads a value that `stmxcsr` produced on this thread, so every reserved
    // bit is as the CPU had it; it only changes this thread's floating-point control state.
    unsafe { std::arch::asm!("ldmxcsr [{p}]", p = in(reg) &v, options(nostack, readonly, preserves_flags)) };
}

/// `embree3::Device::new` turns on flush-to-zero and denormals-are-zero on the calling thread
/// (a speed recommendation of Embree's). That would silently change the floating-point results
/// of whatever the loading thread computes afterwards, so the register is put back: Embree's
/// queries are correct either way.
fn new_device() -> std::result::Result<Device, embree3::Error> {
    #[cfg(target_arch = "x86_64")]
    let saved = mxcsr();
    let device = Device::new();
    #[cfg(target_arch = "x86_64")]
    set_mxcsr(saved);
    device
}

/// The largest float below `x` (for finite positive `x`): Embree accepts hits at `t == tfar`,
/// our rays' range is open at `t_max`.
#[inline]
fn below(x: f32) -> f32 {
    if x.is_finite() && x > 0.0 {
        f32::from_bits(x.to_bits() - 1)
    } else {
        x
    }
}

#[inline]
fn to_embree(ray: &Ray) -> ERay {
    ERay::segment(ray.o.to_array(), ray.d.to_array(), 0.0, below(ray.t_max))
}

impl Embree {
    /// Builds the Embree scene over `shapes` (which index into `meshes`), with Embree's robust
    /// traversal and high build quality.
    pub fn build(shapes: &[Shape], meshes: Arc<Vec<TriangleMesh>>) -> Result<Embree> {
        let fail = |what: &str, e: embree3::Error| Error::msg(format!("Embree: {what} failed: {e}"));
        let device = new_device().map_err(|e| fail("creating the device", e))?;
        // The scene keeps its own reference to the device.
        let mut scene: Scene<'static> = device.create_scene().map_err(|e| fail("creating the scene", e))?;
        scene.set_flags(SceneFlags::ROBUST);
        scene.set_build_quality(BuildQuality::HIGH);

        // Triangles: the vertices of every mesh used, one after another, and one index triple
        // per triangle shape.
        let mut base: Vec<Option<u32>> = vec![None; meshes.len()];
        let mut vertices: Vec<[f32; 3]> = Vec::new();
        let mut indices: Vec<[u32; 3]> = Vec::new();
        let mut tri_prims = Vec::new();
        let mut other_shapes = Vec::new();
        let mut other_prims = Vec::new();
        for (i, s) in shapes.iter().enumerate() {
            match s {
                Shape::Triangle { mesh, tri } => {
                    let m = &meshes[*mesh as usize];
                    let b = *base[*mesh as usize].get_or_insert_with(|| {
                        let b = vertices.len() as u32;
                        vertices.extend(m.p.iter().map(|p| p.to_array()));
                        b
                    });
                    let t = 3 * *tri as usize;
                    let ix = &m.indices[t..t + 3];
                    indices.push([b + ix[0], b + ix[1], b + ix[2]]);
                    tri_prims.push(i as u32);
                }
                _ => {
                    other_shapes.push(s.clone());
                    other_prims.push(i as u32);
                }
            }
        }
        if vertices.len() >= u32::MAX as usize {
            return Err(Error::msg("Embree: too many vertices (2^32 or more)"));
        }
        if !indices.is_empty() {
            let mut g = device
                .create_geometry(GeometryKind::TRIANGLE)
                .map_err(|e| fail("creating the triangle geometry", e))?;
            g.set_new_buffer::<[f32; 3]>(BufferUsage::VERTEX, 0, Format::FLOAT3, 12, vertices.len())
                .map_err(|e| fail("allocating the vertex buffer", e))?
                .copy_from_slice(&vertices);
            g.set_new_buffer::<[u32; 3]>(BufferUsage::INDEX, 0, Format::UINT3, 12, indices.len())
                .map_err(|e| fail("allocating the index buffer", e))?
                .copy_from_slice(&indices);
            let g = g.commit();
            scene.attach_geometry(&g);
        }
        scene.commit();
        let err = device.get_error();
        if err != embree3::Error::NONE {
            return Err(fail("building the scene", err));
        }
        Ok(Embree {
            scene,
            tri_prims,
            others: Bvh::build(&other_shapes, meshes),
            other_prims,
        })
    }
}

impl RayCaster for Embree {
    fn intersect(&self, ray: &Ray) -> Option<RawHit> {
        let mut best = None;
        let mut r = *ray;
        if !self.tri_prims.is_empty() {
            let mut rh = RayHit::from_ray(to_embree(ray));
            let mut ctx = IntersectContext::incoherent();
            self.scene.intersect(&mut ctx, &mut rh);
            if rh.hit.geomID != INVALID_ID {
                r.t_max = rh.ray.tfar;
                best = Some(RawHit {
                    prim: self.tri_prims[rh.hit.primID as usize],
                    t: rh.ray.tfar,
                    uv: Vec2::new(rh.hit.u, rh.hit.v),
                });
            }
        }
        if !self.other_prims.is_empty() {
            if let Some(h) = self.others.intersect(&r) {
                best = Some(RawHit {
                    prim: self.other_prims[h.prim as usize],
                    ..h
                });
            }
        }
        best
    }

    fn occluded(&self, ray: &Ray) -> bool {
        if !self.tri_prims.is_empty() {
            let mut er = to_embree(ray);
            let mut ctx = IntersectContext::incoherent();
            if self.scene.occluded(&mut ctx, &mut er) {
                return true;
            }
        }
        !self.other_prims.is_empty() && self.others.occluded(ray)
    }
}
