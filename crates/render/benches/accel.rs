//! Ray-casting back-ends: build time, and closest-hit and occlusion throughput (one thread,
//! through `dyn RayCaster` as the integrators call it) for coherent primary rays, incoherent
//! random rays and shadow rays. Criterion reports rays/s as elements/s.
//!
//! Scenes: a procedural one of about 500k triangles (a displaced grid with random triangles
//! floating above it), and veach-ajar, veach-bidir and cornell-box when the shared scenes are there (`MLT_SHARED_DIR`, or
//! `../shared` beside the checkout). The Embree back-end is measured too with
//! `--features embree`:
//!
//! ```text
//! cargo bench -p render --features embree --bench accel
//! ```

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use render::accel::{Bvh, Cwbvh, RayCaster};
use render::geometry::{Ray, Vec2, Vec3};
use render::scene::{load_scene, LoadOptions};
use render::shape::{Shape, TriangleMesh};
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

/// A tiny deterministic generator (splitmix64).
struct Gen(u64);
impl Gen {
    fn next(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(0x9e3779b97f4a7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
        ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
    }
    fn v(&mut self) -> Vec3 {
        Vec3::new(
            self.next() * 2.0 - 1.0,
            self.next() * 2.0 - 1.0,
            self.next() * 2.0 - 1.0,
        )
    }
    fn dir(&mut self) -> Vec3 {
        loop {
            let v = self.v();
            let l = v.length_squared();
            if l > 1e-4 && l <= 1.0 {
                return v / l.sqrt();
            }
        }
    }
    fn in_box(&mut self, lo: Vec3, hi: Vec3) -> Vec3 {
        lo + (hi - lo) * Vec3::new(self.next(), self.next(), self.next())
    }
}

/// A scene to measure: its shapes, and the three ray sets.
struct Case {
    name: String,
    shapes: Vec<Shape>,
    meshes: Arc<Vec<TriangleMesh>>,
    primary: Vec<Ray>,
    random: Vec<Ray>,
    shadow: Vec<Ray>,
}

/// A scene's shapes, its meshes and its primary rays.
type Geometry = (Vec<Shape>, Arc<Vec<TriangleMesh>>, Vec<Ray>);

/// Side of the image of primary rays (and so 65536 rays per set).
const RES: u32 = 256;

/// A 400×400-quad grid displaced by waves (320k triangles) with 180k random small triangles
/// above it, seen by a pinhole camera from above at an angle.
fn procedural() -> Geometry {
    let mut g = Gen(1);
    let mut grid = TriangleMesh::default();
    let n = 400u32;
    let h = |x: f32, z: f32| 2.0 * (0.3 * x).sin() * (0.25 * z).cos() + 0.5 * (1.7 * x + 0.9 * z).sin();
    for j in 0..=n {
        for i in 0..=n {
            let x = -50.0 + 100.0 * i as f32 / n as f32;
            let z = -50.0 + 100.0 * j as f32 / n as f32;
            grid.p.push(Vec3::new(x, h(x, z), z));
        }
    }
    for j in 0..n {
        for i in 0..n {
            let a = j * (n + 1) + i;
            let (b, c, d) = (a + 1, a + n + 1, a + n + 2);
            grid.indices.extend_from_slice(&[a, b, d, a, d, c]);
        }
    }
    let mut soup = TriangleMesh::default();
    for k in 0..180_000u32 {
        let c = g.in_box(Vec3::new(-50.0, 2.0, -50.0), Vec3::new(50.0, 12.0, 50.0));
        for _ in 0..3 {
            soup.p.push(c + g.v() * 0.4);
        }
        soup.indices.extend_from_slice(&[3 * k, 3 * k + 1, 3 * k + 2]);
    }
    let mut shapes = Vec::new();
    for (m, mesh) in [&grid, &soup].into_iter().enumerate() {
        shapes.extend((0..mesh.triangle_count()).map(|t| Shape::Triangle {
            mesh: m as u32,
            tri: t as u32,
        }));
    }
    // Pinhole camera at `eye` looking at the origin, 50° field of view.
    let eye = Vec3::new(0.0, 35.0, -70.0);
    let fwd = (-eye).normalize();
    let right = fwd.cross(Vec3::Y).normalize();
    let up = right.cross(fwd);
    let s = (25f32).to_radians().tan();
    let mut primary = Vec::new();
    for y in 0..RES {
        for x in 0..RES {
            let u = (2.0 * (x as f32 + 0.5) / RES as f32 - 1.0) * s;
            let v = (1.0 - 2.0 * (y as f32 + 0.5) / RES as f32) * s;
            primary.push(Ray::new(eye, (fwd + right * u + up * v).normalize()));
        }
    }
    (shapes, Arc::new(vec![grid, soup]), primary)
}

/// A shared scene (`scenes/NAME/scene.pbrt`) with its camera, if the shared scenes are there.
fn shared_scene(name: &str) -> Option<Geometry> {
    let candidates = [
        std::env::var_os("MLT_SHARED_DIR").map(PathBuf::from),
        Some(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared")),
    ];
    let path = candidates
        .into_iter()
        .flatten()
        .map(|d| d.join(format!("scenes/{name}/scene.pbrt")))
        .find(|p| p.is_file());
    let Some(path) = path else {
        eprintln!("accel bench: {name} skipped: shared scenes not found (set MLT_SHARED_DIR)");
        return None;
    };
    let opts = LoadOptions {
        resolution: Some((RES, RES)),
        ..Default::default()
    };
    let scene = match load_scene(&path, &opts) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("accel bench: {name} skipped: {e}");
            return None;
        }
    };
    let mut primary = Vec::new();
    for y in 0..RES {
        for x in 0..RES {
            let p = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
            primary.push(scene.camera.generate_ray(p, Vec2::splat(0.5)));
        }
    }
    let shapes = scene.prims.iter().map(|p| p.shape.clone()).collect();
    Some((shapes, scene.meshes.clone(), primary))
}

/// Random rays: origins uniform in the bounds, directions uniform on the sphere. Shadow rays:
/// from each primary hit (stepped back along the ray) to a random point in the bounds, stopping
/// just short of it, as a light connection would.
fn case(name: &str, shapes: Vec<Shape>, meshes: Arc<Vec<TriangleMesh>>, primary: Vec<Ray>) -> Case {
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for s in &shapes {
        let b = s.bounds(&meshes);
        lo = lo.min(b.min);
        hi = hi.max(b.max);
    }
    let mut g = Gen(2);
    let random = (0..primary.len())
        .map(|_| Ray::new(g.in_box(lo, hi), g.dir()))
        .collect();
    let bvh = Bvh::build(&shapes, meshes.clone());
    let mut shadow = Vec::new();
    for r in &primary {
        if let Some(h) = bvh.intersect(r) {
            let p = r.at(h.t * (1.0 - 1e-4));
            let d = g.in_box(lo, hi) - p;
            let len = d.length();
            if len > 1e-3 {
                shadow.push(Ray {
                    o: p,
                    d: d / len,
                    t_max: len * (1.0 - 1e-4),
                });
            }
        }
    }
    Case {
        name: name.to_string(),
        shapes,
        meshes,
        primary,
        random,
        shadow,
    }
}

/// The back-ends to compare, with their builders.
type Builder = fn(&[Shape], Arc<Vec<TriangleMesh>>) -> Box<dyn RayCaster>;

fn backends() -> Vec<(&'static str, Builder)> {
    vec![
        ("cwbvh", |s, m| Box::new(Cwbvh::build(s, m)) as Box<dyn RayCaster>),
        ("bvh", |s, m| Box::new(Bvh::build(s, m)) as Box<dyn RayCaster>),
        #[cfg(feature = "embree")]
        ("embree", |s, m| {
            Box::new(render::accel::Embree::build(s, m).expect("Embree build")) as Box<dyn RayCaster>
        }),
    ]
}

fn configure(c: &mut Criterion, name: String) -> criterion::BenchmarkGroup<'_, criterion::measurement::WallTime> {
    let mut g = c.benchmark_group(name);
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    g
}

fn bench_case(c: &mut Criterion, case: &Case) {
    let tris = case
        .shapes
        .iter()
        .filter(|s| matches!(s, Shape::Triangle { .. }))
        .count();
    eprintln!(
        "accel bench: {}: {} primitives ({} triangles); {} primary, {} random, {} shadow rays",
        case.name,
        case.shapes.len(),
        tris,
        case.primary.len(),
        case.random.len(),
        case.shadow.len()
    );
    let mut g = configure(c, format!("{}/build", case.name));
    for (name, build) in backends() {
        g.bench_function(name, |b| b.iter(|| build(black_box(&case.shapes), case.meshes.clone())));
    }
    g.finish();

    let built: Vec<(&str, Box<dyn RayCaster>)> = backends()
        .into_iter()
        .map(|(n, b)| (n, b(&case.shapes, case.meshes.clone())))
        .collect();
    let sets = [
        ("primary", &case.primary),
        ("random", &case.random),
        ("shadow", &case.shadow),
    ];
    for query in ["closest", "occluded"] {
        let mut g = configure(c, format!("{}/{query}", case.name));
        for (set, rays) in sets {
            g.throughput(Throughput::Elements(rays.len() as u64));
            for (name, accel) in &built {
                g.bench_with_input(BenchmarkId::new(*name, set), rays, |b, rays| {
                    b.iter(|| {
                        let mut n = 0u32;
                        if query == "closest" {
                            for r in rays.iter() {
                                n += accel.intersect(black_box(r)).is_some() as u32;
                            }
                        } else {
                            for r in rays.iter() {
                                n += accel.occluded(black_box(r)) as u32;
                            }
                        }
                        n
                    })
                });
            }
        }
        g.finish();
    }
}

fn accel(c: &mut Criterion) {
    let (shapes, meshes, primary) = procedural();
    bench_case(c, &case("procedural-500k", shapes, meshes, primary));
    for name in ["veach-ajar", "veach-bidir", "cornell-box"] {
        if let Some((shapes, meshes, primary)) = shared_scene(name) {
            bench_case(c, &case(name, shapes, meshes, primary));
        }
    }
}

criterion_group!(benches, accel);
criterion_main!(benches);
