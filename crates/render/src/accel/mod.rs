//! Ray casting against the scene's primitives behind a small trait: closest hit and occlusion.
//!
//! The default back-end is the compressed wide BVH (CWBVH, Ylitie et al. 2017) of the `obvhs`
//! crate, built with PLOC: measured here it beats a plain SAH BVH2 on incoherent and shadow
//! rays (see the table), and a BVH of our own would have to be clearly faster to be
//! worth writing. The primitive tests (watertight triangles, quadrics) are ours. A brute-force
//! back-end serves as the oracle in tests.

use crate::geometry::{Ray, Vec2, Vec3};
use crate::shape::{RawHit, Shape, TriangleMesh, TriangleRay};
use glam::Vec3A;
use obvhs::aabb::Aabb;
use obvhs::cwbvh::CwBvh;
use obvhs::splits::split_aabbs_preset;
use obvhs::triangle::Triangle;
use obvhs::BvhBuildParams;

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

/// The vertices of a primitive that is not a triangle, in [`Bvh::tris`]: NaN, so that the
/// triangle test fails on them without a branch of its own.
const NOT_A_TRIANGLE: [Vec3; 3] = [Vec3::NAN; 3];

/// The CWBVH back-end.
pub struct Bvh {
    bvh: CwBvh,
    /// The triangles' vertices in traversal order, inline for cache locality
    /// ([`NOT_A_TRIANGLE`] for spheres and disks).
    tris: Vec<[Vec3; 3]>,
    /// Some primitive is not a triangle.
    any_other: bool,
    /// Scene primitive index of each packed primitive.
    ids: Vec<u32>,
    shapes: Vec<Shape>,
    meshes: std::sync::Arc<Vec<TriangleMesh>>,
}

impl Bvh {
    /// Builds the BVH over `shapes` (which index into `meshes`).
    pub fn build(shapes: &[Shape], meshes: std::sync::Arc<Vec<TriangleMesh>>) -> Bvh {
        // Pad flat boxes so that axis-aligned triangles are never culled.
        let pad = |b: Aabb| {
            let pad = Vec3A::splat(1e-6) * (1.0 + b.max.abs().max(b.min.abs()).max_element());
            Aabb::new(b.min - pad, b.max + pad)
        };
        let mut aabbs: Vec<Aabb> = shapes
            .iter()
            .map(|s| {
                let b = s.bounds(&meshes);
                Aabb::new(b.min.into(), b.max.into())
            })
            .collect();
        let mut indices: Vec<u32> = (0..aabbs.len() as u32).collect();
        // Spatial pre-splits (obvhs's preset, as its `pre_split` build option): large triangles
        // (the walls of a room) get several tighter boxes, so rays test them less often. The
        // splits clip triangles, so only scenes of triangles alone are split.
        let all_triangles = !aabbs.is_empty() && shapes.iter().all(|s| matches!(s, Shape::Triangle { .. }));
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
        let bvh = if aabbs.is_empty() {
            CwBvh::default()
        } else {
            let mut bvh2 = obvhs::ploc::PlocBuilder::with_capacity(aabbs.len()).build(
                params.ploc_search_distance,
                &aabbs,
                indices,
                params.sort_precision,
                params.search_depth_threshold,
            );
            bvh2.uses_spatial_splits = all_triangles;
            obvhs::bvh2::reinsertion::ReinsertionOptimizer::default().run(
                &mut bvh2,
                params.reinsertion_batch_ratio,
                None,
            );
            obvhs::cwbvh::bvh2_to_cwbvh::bvh2_to_cwbvh(&bvh2, params.max_prims_per_leaf.clamp(1, 3), true, false)
        };
        let ids: Vec<u32> = bvh.primitive_indices.clone();
        let tris = ids
            .iter()
            .map(|&i| match &shapes[i as usize] {
                Shape::Triangle { mesh, tri } => meshes[*mesh as usize].vertices(*tri as usize),
                _ => NOT_A_TRIANGLE,
            })
            .collect();
        Bvh {
            bvh,
            tris,
            any_other: shapes.iter().any(|s| !matches!(s, Shape::Triangle { .. })),
            ids,
            shapes: shapes.to_vec(),
            meshes,
        }
    }

    /// Tests the primitive in `slot`; `tri` is `ray`'s triangle setup (same `t_max`).
    #[inline(always)]
    fn test(&self, ray: &Ray, tri: &TriangleRay, slot: usize) -> Option<(f32, Vec2)> {
        let [a, b, c] = self.tris[slot];
        if self.any_other && a.x.is_nan() {
            return self.shapes[self.ids[slot] as usize].intersect(&self.meshes, ray);
        }
        tri.intersect(a, b, c).map(|(t, b1, b2)| (t, Vec2::new(b1, b2)))
    }
}

/// How far back along the ray the origin handed to `obvhs` is moved. Its node test clamps a
/// box's entry distance to an absolute 1e-4 (`obvhs::cwbvh::node::EPSILON`) instead of using
/// the ray's `tmin`, so boxes left before t = 1e-4 were culled: hits closer than that to the
/// origin, as in a corner where a bounce leaves one wall and meets the next, were lost (2 of
/// 129 k closest-hit queries of a small BDPT render of the Cornell box). With the origin moved
/// back by this much, the clamp falls at t = 0 of the actual ray. Distances handed back to
/// the traversal are in its parametrisation (ours + `TRAVERSAL_SHIFT`).
const TRAVERSAL_SHIFT: f32 = 1e-4;

fn to_obvhs(ray: &Ray) -> obvhs::ray::Ray {
    let o = ray.o - ray.d * TRAVERSAL_SHIFT;
    obvhs::ray::Ray::new(o.into(), ray.d.into(), 0.0, ray.t_max + TRAVERSAL_SHIFT)
}

/// A hit distance of ours as the traversal's shortened `tmax`, rounded up so that boxes
/// entered at the hit itself are still visited (ties).
#[inline]
fn traversal_t(t: f32) -> f32 {
    (t + TRAVERSAL_SHIFT) * (1.0 + 4.0 * f32::EPSILON)
}

impl RayCaster for Bvh {
    fn intersect(&self, ray: &Ray) -> Option<RawHit> {
        if self.tris.is_empty() {
            return None;
        }
        let mut best: Option<RawHit> = None;
        let mut hit = obvhs::ray::RayHit::none();
        let mut r = *ray;
        let mut tri = TriangleRay::new(ray);
        self.bvh
            .ray_traverse(to_obvhs(ray), &mut hit, |_, slot| match self.test(&r, &tri, slot) {
                Some((t, uv)) => {
                    r.t_max = t;
                    tri.t_max = t;
                    best = Some(RawHit {
                        prim: self.ids[slot],
                        t,
                        uv,
                    });
                    traversal_t(t)
                }
                None => f32::INFINITY,
            });
        best
    }

    fn occluded(&self, ray: &Ray) -> bool {
        if self.tris.is_empty() {
            return false;
        }
        let tri = TriangleRay::new(ray);
        !self
            .bvh
            .ray_traverse_miss(to_obvhs(ray), |_, slot| match self.test(ray, &tri, slot) {
                // Any hit in our range ends the traversal (t < t_max ≤ the traversal's tmax).
                Some((t, _)) => t,
                None => f32::INFINITY,
            })
    }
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
