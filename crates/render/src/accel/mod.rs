//! Ray casting against the scene's primitives behind a small trait: closest hit and occlusion.
//!
//! The default back-end is our own 4-wide BVH ([`Bvh`]), collapsed from the binary BVH that
//! `obvhs`'s PLOC builder makes; `obvhs`'s compressed wide BVH ([`Cwbvh`]), which was the
//! default before, stays for comparisons. The primitive tests (watertight triangles, quadrics)
//! are ours. A brute-force back-end serves as the oracle in tests.

use crate::geometry::Ray;
use crate::shape::{RawHit, Shape, TriangleMesh};
use glam::Vec3A;
use obvhs::aabb::Aabb;
use obvhs::splits::split_aabbs_preset;
use obvhs::triangle::Triangle;
use obvhs::BvhBuildParams;

mod bvh;
mod cwbvh;
pub use bvh::Bvh;
pub use cwbvh::Cwbvh;
#[cfg(feature = "embree")]
mod embree;
#[cfg(feature = "embree")]
pub use embree::Embree;

/// What the integrators need from a ray-casting back-end.
pub trait RayCaster: Send + Sync {
    /// The nearest hit in `(0, ray.t_max)`.
    fn intersect(&self, ray: &Ray) -> Option<RawHit>;
    /// True if anything is hit in `(0, ray.t_max)`.
    fn occluded(&self, ray: &Ray) -> bool;
}

/// The binary BVH both back-ends start from: `obvhs`'s PLOC build with reinsertion, over the
/// shapes' boxes (padded so that flat, axis-aligned triangles are never culled), with spatial
/// pre-splits when the scene is made of triangles only. `None` for no shapes.
fn build_bvh2(shapes: &[Shape], meshes: &[TriangleMesh]) -> Option<obvhs::bvh2::Bvh2> {
    // Pad flat boxes so that axis-aligned triangles are never culled.
    let pad = |b: Aabb| {
        let pad = Vec3A::splat(1e-6) * (1.0 + b.max.abs().max(b.min.abs()).max_element());
        Aabb::new(b.min - pad, b.max + pad)
    };
    let mut aabbs: Vec<Aabb> = shapes
        .iter()
        .map(|s| {
            let b = s.bounds(meshes);
            Aabb::new(b.min.into(), b.max.into())
        })
        .collect();
    if aabbs.is_empty() {
        return None;
    }
    let mut indices: Vec<u32> = (0..aabbs.len() as u32).collect();
    // Spatial pre-splits (obvhs's preset, as its `pre_split` build option): large triangles
    // (the walls of a room) get several tighter boxes, so rays test them less often. The
    // splits clip triangles, so only scenes of triangles alone are split.
    let all_triangles = shapes.iter().all(|s| matches!(s, Shape::Triangle { .. }));
    if all_triangles {
        let triangles: Vec<Triangle> = shapes
            .iter()
            .map(|s| match s {
                Shape::Triangle { mesh, tri } => {
                    let [v0, v1, v2] = meshes[*mesh as usize].vertices(*tri as usize);
                    Triangle {
                        v0: v0.into(),
                        v1: v1.into(),
                        v2: v2.into(),
                    }
                }
                _ => unreachable!("only triangles are split"),
            })
            .collect();
        let largest = aabbs.iter().map(|b| b.half_area()).fold(0.0f32, f32::max);
        let average = aabbs.iter().map(|b| b.half_area()).sum::<f32>() / aabbs.len() as f32;
        split_aabbs_preset(&mut aabbs, &mut indices, &triangles, average, largest);
    }
    let aabbs: Vec<Aabb> = aabbs.into_iter().map(pad).collect();
    let params = BvhBuildParams::medium_build();
    let mut bvh2 = obvhs::ploc::PlocBuilder::with_capacity(aabbs.len()).build(
        params.ploc_search_distance,
        &aabbs,
        indices,
        params.sort_precision,
        params.search_depth_threshold,
    );
    bvh2.uses_spatial_splits = all_triangles;
    obvhs::bvh2::reinsertion::ReinsertionOptimizer::default().run(&mut bvh2, params.reinsertion_batch_ratio, None);
    Some(bvh2)
}

/// The oracle: tests every primitive.
pub struct BruteForce {
    shapes: Vec<Shape>,
    meshes: std::sync::Arc<Vec<TriangleMesh>>,
}

impl BruteForce {
    /// Over `shapes`.
    pub fn new(shapes: &[Shape], meshes: std::sync::Arc<Vec<TriangleMesh>>) -> BruteForce {
        BruteForce {
            shapes: shapes.to_vec(),
            meshes,
        }
    }
}

impl RayCaster for BruteForce {
    fn intersect(&self, ray: &Ray) -> Option<RawHit> {
        let mut r = *ray;
        let mut best = None;
        for (i, s) in self.shapes.iter().enumerate() {
            if let Some((t, uv)) = s.intersect(&self.meshes, &r) {
                r.t_max = t;
                best = Some(RawHit { prim: i as u32, t, uv });
            }
        }
        best
    }
    fn occluded(&self, ray: &Ray) -> bool {
        self.shapes.iter().any(|s| s.intersect(&self.meshes, ray).is_some())
    }
}
