//! Camera importance and light sampling: densities integrate to one, sampled values agree with
//! the evaluated ones, and projection inverts ray generation.
//!
//! Tolerances: Monte Carlo integrals with N uniform sphere directions of an indicator-weighted
//! density p have standard error ≤ sqrt(E[(4π p)²]/N); we allow 4 standard errors, computed
//! from the samples themselves.

use crate::common;
use common::Gen;
use render::camera::Camera;
use render::geometry::{Ray, Transform, Vec2, Vec3};
use render::light::Light;
use render::sampling::uniform_sample_sphere;
use render::shape::{Shape, Sphere, TriangleMesh};
use render::spectrum::Rgb;

/// Mean and standard error of samples.
fn mean_se(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let m = xs.iter().sum::<f64>() / n;
    let v = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
    (m, (v / n).sqrt())
}

fn camera(lens_radius: f32) -> Camera {
    // Camera at (0, 1, -5) looking down +z (pbrt-v3's camera space: x right, y up, z forward).
    let look = Transform::new(glam::Mat4::from_translation(Vec3::new(0.0, 1.0, -5.0))).unwrap();
    Camera::perspective(
        look,
        (64, 48),
        40.0,
        None,
        lens_radius,
        5.0,
        (Vec2::ZERO, Vec2::new(64.0, 48.0)),
    )
}

#[test]
fn projection_inverts_generate_ray() {
    let cam = camera(0.0);
    let mut g = Gen(1);
    for _ in 0..1000 {
        let p = Vec2::new(g.next() * 64.0, g.next() * 48.0);
        let ray = cam.generate_ray(p, g.v2());
        let q = cam.raster_of_ray(&ray).expect("on film");
        assert!((p - q).length() < 2e-3, "{p} vs {q}");
    }
}

/// The ray through a raster point from a given lens point (the perturbations keep a path's lens
/// point): from the lens point `generate_ray` drew, it is `generate_ray`'s ray, and it lands on
/// its raster point; from the lens centre, and for a pinhole, it is the centre ray.
#[test]
fn the_ray_through_a_lens_point_is_the_generated_one() {
    for lens in [0.0, 0.2] {
        let cam = camera(lens);
        let mut g = Gen(7);
        for _ in 0..1000 {
            let p = Vec2::new(g.next() * 64.0, g.next() * 48.0);
            let ray = cam.generate_ray(p, g.v2());
            let again = cam.ray_through_lens_point(p, ray.o);
            assert!(
                (again.o - ray.o).length() < 1e-5 && (again.d - ray.d).length() < 1e-4,
                "lens {lens}: {ray:?} vs {again:?}"
            );
            let q = cam.raster_of_ray(&again).expect("on film");
            assert!((p - q).length() < 2e-3, "lens {lens}: {p} vs {q}");
            let centre = cam.ray_through_lens_point(p, cam.camera_to_world.point(Vec3::ZERO));
            let pinhole = camera(0.0).generate_ray(p, Vec2::splat(0.5));
            assert!(
                (centre.d - pinhole.d).length() < 1e-4,
                "lens {lens}: {centre:?} vs {pinhole:?}"
            );
        }
    }
}

#[test]
fn direction_density_integrates_to_one() {
    for lens in [0.0, 0.2] {
        let cam = camera(lens);
        let mut g = Gen(2);
        let o = cam.camera_to_world.point(Vec3::ZERO);
        let xs: Vec<f64> = (0..200_000)
            .map(|_| {
                let d = uniform_sample_sphere(g.v2());
                let (_, pdf_dir) = cam.pdf_we(&Ray::new(o, d));
                (pdf_dir * 4.0 * std::f32::consts::PI) as f64
            })
            .collect();
        let (m, se) = mean_se(&xs);
        assert!((m - 1.0).abs() < 4.0 * se + 1e-3, "∫ pdf_dir dω = {m} ± {se}");
    }
}

#[test]
fn sample_wi_agrees_with_we() {
    let cam = camera(0.1);
    let mut g = Gen(3);
    let mut n = 0;
    for _ in 0..2000 {
        let p = Vec3::new(g.next() * 2.0 - 1.0, g.next() * 2.0, g.next() * 3.0);
        if let Some(s) = cam.sample_wi(p, g.v2()) {
            n += 1;
            let (we, raster) = cam.we(&Ray::new(s.p_lens, -s.wi)).unwrap();
            assert!((we.r - s.we.r).abs() <= 1e-4 * we.r);
            assert!((raster - s.p_raster).length() < 1e-3);
            assert!(s.pdf > 0.0 && s.pdf.is_finite());
        }
    }
    assert!(n > 500);
}

fn check_area_light(
    light: &Light,
    meshes: &[TriangleMesh],
    p_ref: Vec3,
    prim_hit: impl Fn(&Ray) -> Option<(Vec3, Vec3)>,
) {
    let mut g = Gen(4);
    // ∫ pdf_li dω over the directions that hit the light = 1.
    let xs: Vec<f64> = (0..200_000)
        .map(|_| {
            let d = uniform_sample_sphere(g.v2());
            match prim_hit(&Ray::new(p_ref, d)) {
                Some((p, n)) => (light.pdf_li(meshes, p_ref, d, p, n) * 4.0 * std::f32::consts::PI) as f64,
                None => 0.0,
            }
        })
        .collect();
    let (m, se) = mean_se(&xs);
    assert!((m - 1.0).abs() < 4.0 * se + 2e-3, "∫ pdf_li dω = {m} ± {se}");
    // Sampled densities equal evaluated ones.
    for _ in 0..1000 {
        let s = light.sample_li(meshes, p_ref, g.v2()).expect("sample");
        let pdf = light.pdf_li(meshes, p_ref, s.wi, s.p, s.n);
        assert!((pdf - s.pdf).abs() <= 1e-3 * s.pdf, "{pdf} vs {}", s.pdf);
    }
}

#[test]
fn triangle_light_sampling() {
    let mesh = TriangleMesh {
        p: vec![
            Vec3::new(-1.0, 2.0, -1.0),
            Vec3::new(1.0, 2.0, -1.0),
            Vec3::new(0.0, 2.0, 1.0),
        ],
        indices: vec![0, 1, 2],
        ..Default::default()
    };
    let meshes = vec![mesh];
    let shape = Shape::Triangle { mesh: 0, tri: 0 };
    let light = Light::Area {
        prim: 0,
        shape: shape.clone(),
        l_emit: Rgb::WHITE,
        two_sided: true,
        area: shape.area(&meshes),
    };
    let ms = meshes.clone();
    check_area_light(&light, &meshes, Vec3::new(0.2, 0.0, 0.1), move |r| {
        shape.intersect(&ms, r).map(|(t, _)| (r.at(t), Vec3::Y))
    });
}

#[test]
fn sphere_light_sampling() {
    let t = Transform::new(glam::Mat4::from_translation(Vec3::new(0.5, 3.0, 0.0))).unwrap();
    let sphere = Sphere::new(t, 0.7, false);
    let shape = Shape::Sphere(sphere.clone());
    let meshes: Vec<TriangleMesh> = vec![];
    let light = Light::Area {
        prim: 0,
        shape: shape.clone(),
        l_emit: Rgb::WHITE,
        two_sided: false,
        area: shape.area(&meshes),
    };
    check_area_light(&light, &meshes, Vec3::ZERO, move |r| {
        sphere.intersect(r).map(|(t, _)| {
            let p = r.at(t);
            (p, (p - sphere.center()).normalize())
        })
    });
}

/// `Light::pixels_covered_by_emitters` (which lights the light-point strategy serves at depth
/// 0): a sphere light of radius 0.1 five units ahead of a 90° camera at 64 × 64 subtends
/// Ω = 2π(1 − cos α), sin α = 0.02, i.e. Ω / (2/64)² = 1.287 pixels at the image's centre; a
/// 0.5 × 0.5 one-sided quad two units ahead covers (0.5/2)² / (2/64)² = 64 pixels with its
/// emitting side towards the camera (each of its two triangles is given the quad's total) and
/// none turned the other way; a light behind the camera none. (The sphere's estimate comes from
/// 64 points on its area, half of them on its far side: 5% allowed; the quad's is exact up to
/// the density's variation over it, 1%.)
#[test]
fn lights_know_how_many_pixels_they_cover() {
    let scene = |shapes: &str| {
        common::scene_from_str(&format!(
            "LookAt 0 0 0 0 0 1 0 1 0\nCamera \"perspective\" \"float fov\" 90\n\
             Film \"image\" \"integer xresolution\" 64 \"integer yresolution\" 64\n\
             WorldBegin\n{shapes}WorldEnd\n"
        ))
    };
    let light = |at: &str, shape: &str| {
        format!("AttributeBegin\n{at}\nAreaLightSource \"diffuse\" \"rgb L\" [1 1 1]\n{shape}\nAttributeEnd\n")
    };
    let sphere = "Shape \"sphere\" \"float radius\" 0.1";
    let s = scene(&(light("Translate 0 0 5", sphere) + &light("Translate 0 0 -5", sphere)));
    let alpha = 0.02f64.asin();
    let expected = 2.0 * std::f64::consts::PI * (1.0 - alpha.cos()) / (2.0f64 / 64.0).powi(2);
    let ahead = s.light_pixels[0] as f64;
    assert!(
        (ahead / expected - 1.0).abs() < 0.05,
        "sphere ahead: {ahead} pixels, expected {expected}"
    );
    assert_eq!(s.light_pixels[1], 0.0, "a sphere behind the camera covers no pixel");
    // The same quad wound both ways: one of them emits towards the camera.
    let quad = |z: f32, towards: bool| {
        let (a, b) = if towards { (-0.25f32, 0.25f32) } else { (0.25, -0.25) };
        format!(
            "Shape \"trianglemesh\" \"integer indices\" [0 1 2 0 2 3] \"point P\" [{a} -0.25 {z} {b} -0.25 {z} {b} 0.25 {z} {a} 0.25 {z}]"
        )
    };
    let s = scene(&(light("", &quad(2.0, true)) + &light("", &quad(2.0, false))));
    // Two triangles each, each given its mesh's total (one emitter on the image).
    let px = &s.light_pixels;
    let (facing, away) = if px[0] > px[2] {
        (&px[..2], &px[2..])
    } else {
        (&px[2..], &px[..2])
    };
    for &p in facing {
        assert!(
            (p / 64.0 - 1.0).abs() < 0.01,
            "quad facing the camera: {p} pixels, expected 64"
        );
    }
    assert_eq!(away, [0.0, 0.0], "a one-sided quad facing away covers no pixel");
}
