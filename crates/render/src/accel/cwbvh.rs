//! The compressed wide BVH (CWBVH, Ylitie et al. 2017) of the `obvhs` crate, built from the
//! same binary BVH as [`super::Bvh`]: the default back-end until our own 4-wide BVH replaced
//! it; kept as `--accel cwbvh` for comparisons (`benches/accel.rs`). The primitive tests are ours.

use super::{build_bvh2, RayCaster};
use crate::geometry::{Ray, Vec2, Vec3};
use crate::shape::{RawHit, Shape, TriangleMesh, TriangleRay};
use obvhs::cwbvh::CwBvh;
use obvhs::BvhBuildParams;

/// The vertices of a primitive that is not a triangle, in [`Cwbvh::tris`]: NaN, so that the
/// triangle test fails on them without a branch of its own.
const NOT_A_TRIANGLE: [Vec3; 3] = [Vec3::NAN; 3];

/// The CWBVH back-end.
pub struct Cwbvh {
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

impl Cwbvh {
    /// Builds the BVH over `shapes` (which index into `meshes`).
    pub fn build(shapes: &[Shape], meshes: std::sync::Arc<Vec<TriangleMesh>>) -> Cwbvh {
        let params = BvhBuildParams::medium_build();
        let bvh = match build_bvh2(shapes, &meshes) {
            None => CwBvh::default(),
            Some(bvh2) => {
                obvhs::cwbvh::bvh2_to_cwbvh::bvh2_to_cwbvh(&bvh2, params.max_prims_per_leaf.clamp(1, 3), true, false)
            }
        };
        let ids: Vec<u32> = bvh.primitive_indices.clone();
        let tris = ids
            .iter()
            .map(|&i| match &shapes[i as usize] {
                Shape::Triangle { mesh, tri } => meshes[*mesh as usize].vertices(*tri as usize),
                _ => NOT_A_TRIANGLE,
            })
            .collect();
        Cwbvh {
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

impl RayCaster for Cwbvh {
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
