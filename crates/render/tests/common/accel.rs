//! Shared by the ray-casting tests: random scenes and the comparison of a back-end with the
//! brute-force oracle.
#![allow(dead_code)]

use super::Gen;
use render::accel::{BruteForce, RayCaster};
use render::geometry::{Ray, Transform, Vec3};
use render::shape::{Disk, Shape, Sphere, TriangleMesh};
use std::sync::Arc;

/// Random triangles (split over two meshes, so that vertex offsets between meshes are
/// exercised), a shared-edge strip, spheres and disks.
pub fn random_scene(g: &mut Gen, tris: usize, spheres: usize) -> (Vec<Shape>, Arc<Vec<TriangleMesh>>) {
    let mut meshes = vec![TriangleMesh::default(), TriangleMesh::default()];
    for i in 0..tris {
        let mesh = &mut meshes[i % 2];
        let c = g.v(5.0);
        let size = 0.05 + 0.5 * g.next();
        let b = mesh.p.len() as u32;
        for _ in 0..3 {
            mesh.p.push(c + g.v(size));
        }
        mesh.indices.extend_from_slice(&[b, b + 1, b + 2]);
    }
    // A shared-edge strip: rays through the common edges must hit exactly one triangle.
    let mesh = &mut meshes[1];
    let base = mesh.p.len() as u32;
    for k in 0..20 {
        mesh.p.push(Vec3::new(-5.0 + k as f32 * 0.5, -6.0, -2.0));
        mesh.p.push(Vec3::new(-5.0 + k as f32 * 0.5, -6.0, 2.0));
    }
    for k in 0..19u32 {
        let a = base + 2 * k;
        mesh.indices.extend_from_slice(&[a, a + 1, a + 2, a + 1, a + 3, a + 2]);
    }
    let mut shapes: Vec<Shape> = Vec::new();
    // Interleave the meshes' triangles and the quadrics so that primitive ids are not sorted
    // by kind.
    let counts = [meshes[0].triangle_count(), meshes[1].triangle_count()];
    for t in 0..counts[0].max(counts[1]) {
        for (m, &n) in counts.iter().enumerate() {
            if t < n {
                shapes.push(Shape::Triangle {
                    mesh: m as u32,
                    tri: t as u32,
                });
            }
        }
        if t % 7 == 3 && spheres > 0 {
            let at = g.v(5.0);
            let m = glam::Mat4::from_translation(at) * glam::Mat4::from_rotation_x(3.0 * g.next());
            shapes.push(Shape::Disk(Disk {
                object_to_world: Transform::new(m).unwrap(),
                height: 0.0,
                radius: 0.2 + 0.5 * g.next(),
                inner_radius: 0.0,
                flip_normals: false,
            }));
        }
    }
    for _ in 0..spheres {
        let t = Transform::new(glam::Mat4::from_translation(g.v(5.0))).unwrap();
        shapes.push(Shape::Sphere(Sphere::new(t, 0.1 + 0.6 * g.next(), false)));
    }
    (shapes, Arc::new(meshes))
}

/// Compares `caster` with brute force on random scenes built by `build`: the same nearest
/// primitive (ties allowed), distance, barycentrics and occlusion answer for 4000 rays each.
pub fn matches_brute_force(
    name: &str,
    seed: u64,
    build: impl Fn(&[Shape], Arc<Vec<TriangleMesh>>) -> Box<dyn RayCaster>,
) {
    let mut g = Gen(seed);
    // Scenes of triangles alone are built with spatial splits (the BVH's large triangles get
    // several boxes): (2000, 0) covers them.
    for &(tris, spheres) in &[(1, 0), (0, 1), (10, 3), (500, 20), (3000, 50), (2000, 0)] {
        let (shapes, meshes) = random_scene(&mut g, tris, spheres);
        let caster = build(&shapes, meshes.clone());
        let brute = BruteForce::new(&shapes, meshes.clone());
        let (mut hits, mut quadric_hits) = (0, 0);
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
            let a = caster.intersect(&ray);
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
                        assert!((a.t - b.t).abs() <= 1e-6 * (1.0 + b.t), "{a:?} vs {b:?} (ray {i})");
                    } else {
                        // Same triangle: same barycentrics (up to the two tests' rounding).
                        if let Shape::Triangle { .. } = shapes[a.prim as usize] {
                            assert!((a.uv - b.uv).abs().max_element() < 1e-4, "{a:?} vs {b:?}");
                        } else {
                            quadric_hits += 1;
                            assert_eq!(a.uv, b.uv);
                        }
                    }
                }
                (a, b) => panic!("{name} {a:?} vs brute force {b:?} for ray {i} ({tris} triangles)"),
            }
            assert_eq!(
                caster.occluded(&ray),
                brute.occluded(&ray),
                "occlusion differs for ray {i}"
            );
        }
        if tris + spheres > 5 {
            assert!(hits > 100, "too few hits ({hits}) for a meaningful test");
        }
        if spheres > 5 {
            assert!(quadric_hits > 10, "too few sphere/disk hits ({quadric_hits})");
        }
    }
}

/// Watertightness at a shared vertex: a fan of 12 triangles around the origin, hit by rays
/// straight down through its edges and vertex (closest hit and occlusion) and by 2000 oblique
/// rays aimed at points of its edges.
pub fn fan_is_watertight(name: &str, build: impl Fn(&[Shape], Arc<Vec<TriangleMesh>>) -> Box<dyn RayCaster>) {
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
    let caster = build(&shapes, Arc::new(vec![mesh]));
    for k in 0..n {
        let a = k as f32 / n as f32 * std::f32::consts::TAU;
        for r in [0.0f32, 0.1, 0.5, 0.9] {
            let o = Vec3::new(r * a.cos(), r * a.sin(), 1.0);
            let ray = Ray::new(o, Vec3::new(0.0, 0.0, -1.0));
            assert!(caster.intersect(&ray).is_some(), "{name}: crack at edge {k}, r = {r}");
            assert!(caster.occluded(&ray), "{name}: occlusion crack at edge {k}, r = {r}");
        }
    }
    let mut g = Gen(5);
    for i in 0..2000 {
        let k = i % n as usize;
        let a = k as f32 / n as f32 * std::f32::consts::TAU;
        let target = Vec3::new(a.cos(), a.sin(), 0.0) * (g.next() * 0.95);
        let o = target + Vec3::new(g.next() - 0.5, g.next() - 0.5, 1.0);
        let ray = Ray::new(o, (target - o).normalize());
        assert!(
            caster.intersect(&ray).is_some(),
            "{name}: crack at edge {k} for oblique ray {i}"
        );
    }
}

/// Hits very close to the ray origin, as at a corner where a bounce leaves one wall (its
/// origin offset by a few 1e-6) and meets the adjoining one: a BVH of many small triangles
/// (so that leaves have small boxes) must find every hit at distances 1e-6 … 1e-3, for closest
/// hits and occlusion, from origins at several distances from the world origin. The `obvhs`
/// traversal culled boxes left before t = 1e-4 (see `TRAVERSAL_SHIFT` in `accel/cwbvh.rs`).
pub fn near_hits_are_found(name: &str, build: impl Fn(&[Shape], Arc<Vec<TriangleMesh>>) -> Box<dyn RayCaster>) {
    // A grid of 16 × 16 quads in the plane y = 0, each of size 0.01, around x = z = c.
    for c in [0.0f32, 1.0, 30.0] {
        let mut mesh = TriangleMesh::default();
        let (n, size) = (16u32, 0.01f32);
        for i in 0..=n {
            for j in 0..=n {
                mesh.p
                    .push(Vec3::new(c + (i as f32 - 8.0) * size, 0.0, c + (j as f32 - 8.0) * size));
            }
        }
        for i in 0..n {
            for j in 0..n {
                let a = i * (n + 1) + j;
                let (b, cc, d) = (a + 1, a + n + 1, a + n + 2);
                mesh.indices.extend_from_slice(&[a, b, d, a, d, cc]);
            }
        }
        let shapes: Vec<Shape> = (0..2 * n * n).map(|t| Shape::Triangle { mesh: 0, tri: t }).collect();
        let caster = build(&shapes, Arc::new(vec![mesh]));
        let mut g = Gen(11);
        for i in 0..400 {
            // Distance of the hit along the ray, log-uniform in [1e-6, 1e-3]: far enough from
            // the plane for the triangle test's own conservative t > 0 at these coordinates.
            let t = 10f32.powf(-6.0 + 3.0 * g.next());
            let d = Vec3::new(g.next() - 0.5, -1.0, g.next() - 0.5).normalize();
            let target = Vec3::new(c + (g.next() - 0.5) * 0.1, 0.0, c + (g.next() - 0.5) * 0.1);
            let o = target - d * t;
            if o.y < 1e-6 * (1.0 + c) {
                continue;
            }
            let ray = Ray::new(o, d);
            let hit = caster.intersect(&ray);
            assert!(
                hit.is_some(),
                "{name}: no hit at t = {t:e} for ray {i} ({ray:?}, c = {c})"
            );
            assert!(caster.occluded(&ray), "{name}: not occluded at t = {t:e} for ray {i}");
        }
    }
}
