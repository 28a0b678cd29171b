//! The BVH against brute force on random scenes (two meshes, a shared-edge strip, spheres and
//! disks): same nearest primitive, distance, barycentrics and occlusion answer, for rays from
//! random origins in random directions; and watertightness at a shared vertex.

mod common;
use render::accel::Bvh;

#[test]
fn bvh_matches_brute_force() {
    common::accel::matches_brute_force("BVH", 7, |s, m| Box::new(Bvh::build(s, m)));
}

#[test]
fn shared_edges_are_watertight() {
    common::accel::fan_is_watertight("BVH", |s, m| Box::new(Bvh::build(s, m)));
}

#[test]
fn hits_near_the_origin_are_found() {
    common::accel::near_hits_are_found("BVH", |s, m| Box::new(Bvh::build(s, m)));
}
