//! χ² tests of the directions that lights and the camera sample against the densities they
//! report (as pbrt-v4's and Mitsuba's test suites do for BSDFs): next-event directions of
//! triangle and sphere lights (cone sampling from outside, area sampling from inside), emitted
//! directions of area and spot lights, and camera ray directions for uniform film positions
//! against `pdf_we`. Each test: 2·10⁵ samples, 16×32 bins in (cos θ, φ), Šidák-corrected level
//! 0.01 over the tests of the file; a negative control (a cone density off by 10%) must fail.

use crate::bsdf_common;
use bsdf_common::{chi2_test, sidak, Grid};
use render::camera::Camera;
use render::geometry::{Frame, Ray, Transform, Vec2, Vec3};
use render::light::Light;
use render::shape::{Shape, Sphere, TriangleMesh};
use render::spectrum::Rgb;

const N: usize = 200_000;
const TESTS: usize = 7;

fn grid() -> Grid {
    Grid { nc: 16, np: 32 }
}

fn assert_pass(name: &str, c: bsdf_common::Chi2) {
    let alpha = sidak(0.01, TESTS);
    eprintln!(
        "{name}: χ² {:.1} / {} dof, p = {:.3e}, ∫pdf = {:.4}",
        c.stat, c.dof, c.p, c.pdf_integral
    );
    assert!(
        c.p > alpha,
        "{name}: χ² {} with {} dof, p = {} < {alpha}",
        c.stat,
        c.dof,
        c.p
    );
    assert!(
        c.pdf_integral <= 1.0 + 1e-3,
        "{name}: pdf integrates to {}",
        c.pdf_integral
    );
}

fn area_light(shape: Shape, meshes: &[TriangleMesh], two_sided: bool) -> Light {
    let area = shape.area(meshes);
    Light::Area {
        prim: 0,
        shape,
        l_emit: Rgb::WHITE,
        two_sided,
        area,
    }
}

/// Next-event directions from `p` against `pdf_li` (which needs the point the direction hits).
fn li_test(name: &str, light: &Light, meshes: &[TriangleMesh], shape: &Shape, p: Vec3) -> bsdf_common::Chi2 {
    let hit = |w: Vec3| shape.intersect(meshes, &Ray::new(p, w)).map(|(t, _)| p + w * t);
    let normal = |q: Vec3| match shape {
        Shape::Sphere(s) => (q - s.center()).normalize(),
        _ => shape.sample_area(meshes, Vec2::splat(0.3)).n,
    };
    let _ = name;
    chi2_test(
        &grid(),
        N,
        11,
        |u| light.sample_li(meshes, p, u).map(|s| s.wi),
        &|w| match hit(w) {
            Some(q) => light.pdf_li(meshes, p, w, q, normal(q)),
            None => 0.0,
        },
    )
}

fn triangle() -> (Vec<TriangleMesh>, Shape) {
    let mesh = TriangleMesh {
        p: vec![
            Vec3::new(-1.0, -0.5, 1.0),
            Vec3::new(1.5, -0.3, 1.2),
            Vec3::new(0.2, 1.0, 0.6),
        ],
        indices: vec![0, 1, 2],
        ..Default::default()
    };
    (vec![mesh], Shape::Triangle { mesh: 0, tri: 0 })
}

fn sphere(center: Vec3, r: f32) -> Shape {
    Shape::Sphere(Sphere::new(
        Transform::new(glam::Mat4::from_translation(center)).unwrap(),
        r,
        false,
    ))
}

#[test]
fn triangle_light_next_event() {
    let (meshes, shape) = triangle();
    let light = area_light(shape.clone(), &meshes, true);
    assert_pass("triangle Li", li_test("triangle", &light, &meshes, &shape, Vec3::ZERO));
}

#[test]
fn sphere_light_cone_and_inside() {
    let meshes = vec![];
    let outside = sphere(Vec3::new(0.3, 0.2, 2.0), 0.8);
    let light = area_light(outside.clone(), &meshes, false);
    assert_pass(
        "sphere Li (cone)",
        li_test("cone", &light, &meshes, &outside, Vec3::ZERO),
    );
    let around = sphere(Vec3::new(0.1, 0.0, 0.2), 1.0);
    let light = area_light(around.clone(), &meshes, false);
    assert_pass(
        "sphere Li (inside)",
        li_test("inside", &light, &meshes, &around, Vec3::ZERO),
    );
}

#[test]
#[should_panic(expected = "χ²")]
fn negative_control_wrong_cone_density() {
    let meshes = vec![];
    let s = sphere(Vec3::new(0.3, 0.2, 2.0), 0.8);
    let light = area_light(s.clone(), &meshes, false);
    let p = Vec3::ZERO;
    let c = chi2_test(
        &grid(),
        N,
        11,
        |u| light.sample_li(&meshes, p, u).map(|x| x.wi),
        &|w| match s.intersect(&meshes, &Ray::new(p, w)) {
            Some((t, _)) => {
                let q = p + w * t;
                // 10% too much where the cone is narrow: a mis-stated density.
                let k = if w.z > 0.96 { 1.1 } else { 1.0 };
                k * light.pdf_li(&meshes, p, w, q, q.normalize())
            }
            None => 0.0,
        },
    );
    assert_pass("wrong cone density", c);
}

#[test]
fn emitted_directions_of_area_and_spot_lights() {
    let (meshes, shape) = triangle();
    for two_sided in [false, true] {
        let light = area_light(shape.clone(), &meshes, two_sided);
        // Fix the origin's sample so the emitted direction is drawn at one point and normal.
        let u1 = Vec2::new(0.3, 0.4);
        let n = light.sample_le(&meshes, u1, Vec2::new(0.3, 0.7)).unwrap().n;
        let c = chi2_test(
            &grid(),
            N,
            12,
            |u| light.sample_le(&meshes, u1, u).map(|s| s.ray.d),
            &|w| light.pdf_le(&meshes, &Ray::new(Vec3::ZERO, w), n).1,
        );
        assert_pass(if two_sided { "area Le (two-sided)" } else { "area Le" }, c);
    }
    let spot = Light::Spot {
        pos: Vec3::ZERO,
        frame: Frame::from_normal(Vec3::new(0.2, 0.3, 0.9).normalize()),
        intensity: Rgb::WHITE,
        cos_total_width: 30f32.to_radians().cos(),
        cos_falloff_start: 25f32.to_radians().cos(),
    };
    let c = chi2_test(
        &grid(),
        N,
        13,
        |u| spot.sample_le(&[], u, Vec2::splat(0.5)).map(|s| s.ray.d),
        &|w| spot.pdf_le(&[], &Ray::new(Vec3::ZERO, w), Vec3::ZERO).1,
    );
    assert_pass("spot Le", c);
}

#[test]
fn camera_ray_directions_follow_pdf_we() {
    let t = Transform::new(glam::Mat4::from_rotation_y(0.4)).unwrap();
    let cam = Camera::perspective(t, (64, 48), 50.0, None, 0.0, 1.0, (Vec2::ZERO, Vec2::new(64.0, 48.0)));
    let c = chi2_test(
        &grid(),
        N,
        14,
        |u| Some(cam.generate_ray(Vec2::new(u.x * 64.0, u.y * 48.0), Vec2::splat(0.5)).d),
        &|w| cam.pdf_we(&Ray::new(cam.camera_to_world.point(Vec3::ZERO), w)).1,
    );
    assert_pass("camera directions", c);
}
