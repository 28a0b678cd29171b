//! The BVH against brute force on random scenes (two meshes, a shared-edge strip, spheres and
//! disks): same nearest primitive, distance, barycentrics and occlusion answer, for rays from
//! random origins in random directions; and watertightness at a shared vertex.

mod common;
use render::accel::{Bvh, RayCaster};
use render::geometry::{Ray, Vec3};
use render::shape::{Shape, TriangleMesh};
use std::sync::Arc;

#[test]
fn bvh_matches_brute_force() {
    common::accel::matches_brute_force("BVH", 7, |s, m| Box::new(Bvh::build(s, m)));
}

#[test]
fn shared_edges_are_watertight() {
    // A fan of triangles around a vertex: rays through edges and the vertex itself must hit.
    let mut mesh = TriangleMesh::default();
    let n = 12;
    mesh.p.push(Vec3::ZERO);
    for k in 0..n {
        let a = k as f32 / n as f32 * std::f32::consts::TAU;
        mesh.p.push(Vec3::new(a.cos(), a.sin(), 0.0));
    }
    for k in 0..n {
        mesh.indices.extend_from_slice(&[0, 1 + k, 1 + (k + 1) % n]);
    }
    let shapes: Vec<Shape> = (0..n).map(|t| Shape::Triangle { mesh: 0, tri: t }).collect();
    let meshes = Arc::new(vec![mesh]);
    let bvh = Bvh::build(&shapes, meshes.clone());
    for k in 0..n {
        let a = k as f32 / n as f32 * std::f32::consts::TAU;
        for r in [0.0f32, 0.1, 0.5, 0.9] {
            let o = Vec3::new(r * a.cos(), r * a.sin(), 1.0);
            let ray = Ray::new(o, Vec3::new(0.0, 0.0, -1.0));
            assert!(bvh.intersect(&ray).is_some(), "crack at edge {k}, r = {r}");
        }
    }
}
