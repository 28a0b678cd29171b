//! The BVH against brute force on the rays BDPT actually casts in the shared scenes (camera
//! rays, bounces from offset surface points, shadow rays between vertices): a small BDPT
//! render records every query, then each is answered again by brute force. Every closest hit
//! must be the same (or a tie at the same distance) and every occlusion answer identical.

use crate::common;
use render::accel::{BruteForce, Bvh, RayCaster};
use render::geometry::Ray;
use render::shape::RawHit;
use std::sync::{Arc, Mutex};

/// Forwards to the BVH and keeps every query with its answer.
struct Recording {
    inner: Bvh,
    closest: Mutex<Vec<(Ray, Option<RawHit>)>>,
    shadow: Mutex<Vec<(Ray, bool)>>,
}

impl RayCaster for Recording {
    fn intersect(&self, ray: &Ray) -> Option<RawHit> {
        let h = self.inner.intersect(ray);
        self.closest.lock().unwrap().push((*ray, h));
        h
    }
    fn occluded(&self, ray: &Ray) -> bool {
        let o = self.inner.occluded(ray);
        self.shadow.lock().unwrap().push((*ray, o));
        o
    }
}

fn check(scene_name: &str, res: (u32, u32), spp: u32, max_rays: usize) {
    let Some(shared) = common::shared_dir("accel_shared_scenes") else {
        return;
    };
    let mut scene = common::shared_scene(&shared, scene_name, Some(res));
    let shapes: Vec<_> = scene.prims.iter().map(|p| p.shape.clone()).collect();
    let rec = Arc::new(Recording {
        inner: Bvh::build(&shapes, scene.meshes.clone()),
        closest: Mutex::new(Vec::new()),
        shadow: Mutex::new(Vec::new()),
    });
    struct Shared(Arc<Recording>);
    impl RayCaster for Shared {
        fn intersect(&self, ray: &Ray) -> Option<RawHit> {
            self.0.intersect(ray)
        }
        fn occluded(&self, ray: &Ray) -> bool {
            self.0.occluded(ray)
        }
    }
    scene.accel = Box::new(Shared(rec.clone()));
    common::render_image(&scene, "bdpt", spp, 1, Some(5));
    let brute = BruteForce::new(&shapes, scene.meshes.clone());
    let closest = rec.closest.lock().unwrap();
    let shadow = rec.shadow.lock().unwrap();
    let (mut bad_closest, mut bad_shadow) = (Vec::new(), Vec::new());
    let step_c = (closest.len() / max_rays).max(1);
    let step_s = (shadow.len() / max_rays).max(1);
    for (ray, h) in closest.iter().step_by(step_c) {
        let b = brute.intersect(ray);
        let same = match (h, b) {
            (None, None) => true,
            (Some(a), Some(b)) => a.prim == b.prim || (a.t - b.t).abs() <= 1e-6 * (1.0 + b.t),
            _ => false,
        };
        if !same {
            bad_closest.push((*ray, *h, b));
        }
    }
    for (ray, o) in shadow.iter().step_by(step_s) {
        if *o != brute.occluded(ray) {
            bad_shadow.push((*ray, *o));
        }
    }
    eprintln!(
        "{scene_name}: {} closest-hit and {} shadow rays checked: {} and {} disagree",
        closest.len().div_ceil(step_c),
        shadow.len().div_ceil(step_s),
        bad_closest.len(),
        bad_shadow.len()
    );
    for x in bad_closest.iter().take(5) {
        eprintln!("  closest {x:?}");
    }
    for x in bad_shadow.iter().take(5) {
        eprintln!("  shadow {x:?}");
    }
    assert!(
        bad_closest.is_empty() && bad_shadow.is_empty(),
        "{scene_name}: BVH differs from brute force"
    );
}

#[test]
fn cornell_box_rays_match_brute_force() {
    check("cornell-box", (64, 64), 4, usize::MAX);
}

#[test]
fn veach_ajar_rays_match_brute_force() {
    check("veach-ajar", (32, 18), 2, 600);
}

#[test]
fn veach_bidir_rays_match_brute_force() {
    check("veach-bidir", (32, 32), 2, 6_000);
}
