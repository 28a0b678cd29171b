//! The BVH against brute force on random scenes: same nearest primitive, same distance, same
//! occlusion answer, for rays from random origins in random directions.

mod common;
use common::Gen;
use render::accel::{BruteForce, Bvh, RayCaster};
use render::geometry::{Ray, Transform, Vec3};
use render::shape::{Shape, Sphere, TriangleMesh};
use std::sync::Arc;

fn random_scene(g: &mut Gen, tris: usize, spheres: usize) -> (Vec<Shape>, Arc<Vec<TriangleMesh>>) {
    let mut mesh = TriangleMesh::default();
    for i in 0..tris {
        let c = g.v(5.0);
        let size = 0.05 + 0.5 * g.next();
        for _ in 0..3 {
            mesh.p.push(c + g.v(size));
        }
        mesh.indices
            .extend_from_slice(&[3 * i as u32, 3 * i as u32 + 1, 3 * i as u32 + 2]);
    }
    // A shared-edge strip: rays through the common edges must hit exactly one triangle.
    let base = mesh.p.len() as u32;
    for k in 0..20 {
        mesh.p.push(Vec3::new(-5.0 + k as f32 * 0.5, -6.0, -2.0));
        mesh.p.push(Vec3::new(-5.0 + k as f32 * 0.5, -6.0, 2.0));
    }
    for k in 0..19u32 {
        let a = base + 2 * k;
        mesh.indices.extend_from_slice(&[a, a + 1, a + 2, a + 1, a + 3, a + 2]);
    }
    let mut shapes: Vec<Shape> = (0..mesh.triangle_count())
        .map(|t| Shape::Triangle { mesh: 0, tri: t as u32 })
        .collect();
    for _ in 0..spheres {
        let t = Transform::new(glam::Mat4::from_translation(g.v(5.0))).unwrap();
        shapes.push(Shape::Sphere(Sphere::new(t, 0.1 + 0.6 * g.next(), false)));
    }
    (shapes, Arc::new(vec![mesh]))
}

#[test]
fn bvh_matches_brute_force() {
    let mut g = Gen(7);
    for &(tris, spheres) in &[(1, 0), (0, 1), (10, 3), (500, 20), (3000, 50)] {
        let (shapes, meshes) = random_scene(&mut g, tris, spheres);
        let bvh = Bvh::build(&shapes, meshes.clone());
        let brute = BruteForce::new(&shapes, meshes.clone());
        let mut hits = 0;
        for i in 0..4000 {
            let o = g.v(8.0);
            let d = g.v(1.0).normalize_or_zero();
            if d == Vec3::ZERO {
                continue;
            }
            let mut ray = Ray::new(o, d);
            if i % 3 == 0 {
                ray.t_max = 4.0 * g.next();
            }
            let a = bvh.intersect(&ray);
            let b = brute.intersect(&ray);
            match (a, b) {
                (None, None) => {}
                (Some(a), Some(b)) => {
                    hits += 1;
                    assert!(
                        (a.t - b.t).abs() <= 1e-5 * (1.0 + b.t),
                        "t {} vs {} (ray {i})",
                        a.t,
                        b.t
                    );
                    // Equal t at different primitives is a tie (coplanar or shared edges).
                    if a.prim != b.prim {
                        assert!((a.t - b.t).abs() <= 1e-6 * (1.0 + b.t));
                    }
                }
                (a, b) => panic!("BVH {a:?} vs brute force {b:?} for ray {i} ({tris} triangles)"),
            }
            assert_eq!(
                bvh.occluded(&ray),
                brute.occluded(&ray),
                "occlusion differs for ray {i}"
            );
        }
        if tris + spheres > 5 {
            assert!(hits > 100, "too few hits ({hits}) for a meaningful test");
        }
    }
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
