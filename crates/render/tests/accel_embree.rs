//! The Embree back-end against brute force on random scenes (triangles, a shared-edge strip and
//! spheres): same nearest primitive (ties allowed), same distance, same occlusion answer; and
//! watertightness at shared edges and vertices. Needs `--features embree`.
#![cfg(feature = "embree")]

use crate::common;
use common::Gen;
use render::accel::{Embree, RayCaster};
use render::geometry::{Ray, Transform, Vec3};
use render::shape::{Shape, Sphere, TriangleMesh};
use std::sync::Arc;

#[test]
fn embree_matches_brute_force() {
    common::accel::matches_brute_force("Embree", 11, |s, m| Box::new(Embree::build(s, m).unwrap()));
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
    // Just short of the hit: none. (Not t_max = 1 exactly: on some CPUs Embree's kernels give
    // this hit's t as 1 − 1 ULP, so a range open at 1 still contains it.)
    ray.t_max = 1.0 - 1e-5;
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
    let (shapes, meshes) = common::accel::random_scene(&mut g, 2000, 10);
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
    common::accel::fan_is_watertight("Embree", |s, m| Box::new(Embree::build(s, m).unwrap()));
}

#[test]
fn hits_near_the_origin_are_found() {
    common::accel::near_hits_are_found("Embree", |s, m| Box::new(Embree::build(s, m).unwrap()));
}
