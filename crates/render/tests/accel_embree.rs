//! The Embree back-end against brute force on random scenes (triangles, a shared-edge strip and
//! spheres): same nearest primitive (ties allowed), same distance, same occlusion answer; and
//! watertightness at shared edges and vertices. Needs `--features embree`.
#![cfg(feature = "embree")]

mod common;
use common::Gen;
use render::accel::{BruteForce, Embree, RayCaster};
use render::geometry::{Ray, Transform, Vec3};
use render::shape::{Disk, Shape, Sphere, TriangleMesh};
use std::sync::Arc;

/// Random triangles (split over two meshes, so that vertex offsets between meshes are
/// exercised), a shared-edge strip, spheres and disks.
fn random_scene(g: &mut Gen, tris: usize, spheres: usize) -> (Vec<Shape>, Arc<Vec<TriangleMesh>>) {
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

#[test]
fn embree_matches_brute_force() {
    let mut g = Gen(11);
    for &(tris, spheres) in &[(1, 0), (0, 1), (10, 3), (500, 20), (3000, 50)] {
        let (shapes, meshes) = random_scene(&mut g, tris, spheres);
        let embree = Embree::build(&shapes, meshes.clone()).unwrap();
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
            let a = embree.intersect(&ray);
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
                (a, b) => panic!("Embree {a:?} vs brute force {b:?} for ray {i} ({tris} triangles)"),
            }
            assert_eq!(
                embree.occluded(&ray),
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

#[test]
fn is_send_and_sync() {
    fn check<T: Send + Sync>() {}
    check::<Embree>();
}

/// The SSE control/status register (flush-to-zero, denormals-are-zero, rounding).
#[cfg(target_arch = "x86_64")]
fn mxcsr() -> u32 {
    let mut v: u32 = 0;
    // SAFETY: `stmxcsr` only stores the 32-bit register into `v`.
    unsafe { std::arch::asm!("stmxcsr [{p}]", p = in(reg) &mut v, options(nostack, preserves_flags)) };
    v
}

#[test]
#[cfg(target_arch = "x86_64")]
fn building_leaves_the_float_control_register_alone() {
    // Embree's device creation turns on FTZ/DAZ on the calling thread; the back-end undoes it.
    let before = mxcsr();
    let _ = Embree::build(&[], Arc::new(Vec::new())).unwrap();
    assert_eq!(mxcsr(), before);
    // Denormals still behave (they would be flushed to zero with FTZ/DAZ on).
    let tiny = std::hint::black_box(f32::MIN_POSITIVE);
    assert!(tiny / 2.0 > 0.0);
}

#[test]
fn ray_range_is_open() {
    // A unit triangle at z = 0 seen from z = 1: t = 1 exactly.
    let mesh = TriangleMesh {
        p: vec![
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ],
        indices: vec![0, 1, 2],
        ..Default::default()
    };
    let shapes = vec![Shape::Triangle { mesh: 0, tri: 0 }];
    let embree = Embree::build(&shapes, Arc::new(vec![mesh])).unwrap();
    let mut ray = Ray::new(Vec3::new(0.0, 0.0, 1.0), Vec3::new(0.0, 0.0, -1.0));
    let hit = embree.intersect(&ray).unwrap();
    assert_eq!(hit.prim, 0);
    assert!((hit.t - 1.0).abs() < 1e-6);
    // Barycentrics: the hit point is (1 - b1 - b2) p0 + b1 p1 + b2 p2 = (0, 0, 0).
    let p = Vec3::new(-1.0, -1.0, 0.0) * (1.0 - hit.uv.x - hit.uv.y)
        + Vec3::new(1.0, -1.0, 0.0) * hit.uv.x
        + Vec3::new(0.0, 1.0, 0.0) * hit.uv.y;
    assert!(p.length() < 1e-6, "{p}");
    ray.t_max = 1.0;
    assert!(embree.intersect(&ray).is_none() && !embree.occluded(&ray));
    ray.t_max = 1.0 + 1e-5;
    assert!(embree.intersect(&ray).is_some() && embree.occluded(&ray));
}

#[test]
fn empty_and_quadric_only_scenes() {
    let ray = Ray::new(Vec3::new(0.0, 0.0, 5.0), Vec3::new(0.0, 0.0, -1.0));
    let empty = Embree::build(&[], Arc::new(Vec::new())).unwrap();
    assert!(empty.intersect(&ray).is_none() && !empty.occluded(&ray));
    let sphere = Shape::Sphere(Sphere::new(Transform::new(glam::Mat4::IDENTITY).unwrap(), 1.0, false));
    let only = Embree::build(&[sphere], Arc::new(Vec::new())).unwrap();
    let hit = only.intersect(&ray).unwrap();
    assert_eq!(hit.prim, 0);
    assert!((hit.t - 4.0).abs() < 1e-5);
    assert!(only.occluded(&ray));
}

#[test]
fn concurrent_queries_agree() {
    let mut g = Gen(3);
    let (shapes, meshes) = random_scene(&mut g, 2000, 10);
    let embree = Embree::build(&shapes, meshes).unwrap();
    let rays: Vec<Ray> = (0..2000).map(|_| Ray::new(g.v(8.0), g.v(1.0).normalize())).collect();
    let serial: Vec<Option<(u32, f32)>> = rays
        .iter()
        .map(|r| embree.intersect(r).map(|h| (h.prim, h.t)))
        .collect();
    std::thread::scope(|s| {
        for _ in 0..4 {
            s.spawn(|| {
                for (r, want) in rays.iter().zip(&serial) {
                    assert_eq!(embree.intersect(r).map(|h| (h.prim, h.t)), *want);
                }
            });
        }
    });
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
    let embree = Embree::build(&shapes, meshes.clone()).unwrap();
    for k in 0..n {
        let a = k as f32 / n as f32 * std::f32::consts::TAU;
        for r in [0.0f32, 0.1, 0.5, 0.9] {
            let o = Vec3::new(r * a.cos(), r * a.sin(), 1.0);
            let ray = Ray::new(o, Vec3::new(0.0, 0.0, -1.0));
            assert!(embree.intersect(&ray).is_some(), "crack at edge {k}, r = {r}");
            assert!(embree.occluded(&ray), "occlusion crack at edge {k}, r = {r}");
        }
    }
    // Oblique rays through the shared vertex and along the edges, from many directions.
    let mut g = Gen(5);
    for i in 0..2000 {
        let k = i % n;
        let a = k as f32 / n as f32 * std::f32::consts::TAU;
        let target = Vec3::new(a.cos(), a.sin(), 0.0) * (g.next() * 0.95);
        let o = target + Vec3::new(g.next() - 0.5, g.next() - 0.5, 1.0);
        let ray = Ray::new(o, (target - o).normalize());
        assert!(
            embree.intersect(&ray).is_some(),
            "crack at edge {k} for oblique ray {i}"
        );
    }
}
