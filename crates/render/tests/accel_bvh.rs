//! The BVHs (our 4-wide one, the default, and `obvhs`'s CWBVH) against brute force on random
//! scenes (two meshes, a shared-edge strip, spheres and disks): same nearest primitive,
//! distance, barycentrics and occlusion answer, for rays from random origins in random
//! directions; and watertightness at a shared vertex.

use crate::common;
use render::accel::{Bvh, Cwbvh};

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

#[test]
fn cwbvh_matches_brute_force() {
    common::accel::matches_brute_force("CWBVH", 7, |s, m| Box::new(Cwbvh::build(s, m)));
}

#[test]
fn cwbvh_shared_edges_are_watertight() {
    common::accel::fan_is_watertight("CWBVH", |s, m| Box::new(Cwbvh::build(s, m)));
}

#[test]
fn cwbvh_hits_near_the_origin_are_found() {
    common::accel::near_hits_are_found("CWBVH", |s, m| Box::new(Cwbvh::build(s, m)));
}
