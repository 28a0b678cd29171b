//! Bidirectional path tracing throughput: camera samples per second of whole BDPT renders
//! (subpaths, every (s, t) connection with its shadow ray and MIS weight, film splats), on one
//! thread, as issue 4's comparison with pbrt-v3 counts them. Criterion reports samples/s as
//! elements/s.
//!
//! Scenes, each at a small resolution and 1 sample per pixel per iteration: the Cornell box the
//! `mlt` binary has built in (maximum depth 5, as in the pbrt-v3 comparison), and veach-ajar and
//! veach-bidir at their own maximum depths when the shared scenes are there (`MLT_SHARED_DIR`, or
//! `../shared` beside the checkout):
//!
//! ```text
//! cargo bench -p render --bench bdpt
//! ```

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use render::run::{render, RenderRequest};
use render::scene::{load_scene, load_scene_str, LoadOptions, Scene};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Duration;

/// The built-in scene of the `mlt` binary (Bitterli's Cornell box, CC0).
const CORNELL: &str = include_str!("../../cli/scenes/cornell-box/scene.pbrt");

/// A scene to render: name, scene, maximum depth override.
type Case = (&'static str, Scene, Option<u32>);

fn shared_dir() -> Option<PathBuf> {
    let candidates = [
        std::env::var_os("MLT_SHARED_DIR").map(PathBuf::from),
        Some(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared")),
    ];
    candidates.into_iter().flatten().find(|d| d.join("scenes").is_dir())
}

fn cases() -> Vec<Case> {
    let mut out = Vec::new();
    let opts = |res| LoadOptions {
        resolution: Some(res),
        ..Default::default()
    };
    let cornell_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../cli/scenes/cornell-box/scene.pbrt");
    match load_scene_str(CORNELL, &cornell_path, &opts((64, 64))) {
        Ok(s) => out.push(("cornell-box", s, Some(5))),
        Err(e) => eprintln!("bdpt bench: cornell-box skipped: {e}"),
    }
    let Some(shared) = shared_dir() else {
        eprintln!("bdpt bench: veach-ajar, veach-bidir skipped: shared scenes not found (set MLT_SHARED_DIR)");
        return out;
    };
    for (name, res) in [("veach-ajar", (80, 45)), ("veach-bidir", (64, 64))] {
        match load_scene(&shared.join("scenes").join(name).join("scene.pbrt"), &opts(res)) {
            Ok(s) => out.push((name, s, None)),
            Err(e) => eprintln!("bdpt bench: {name} skipped: {e}"),
        }
    }
    out
}

fn bdpt(c: &mut Criterion) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("thread pool");
    let stop = AtomicBool::new(false);
    let mut g = c.benchmark_group("bdpt");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(10))
        .warm_up_time(Duration::from_secs(2));
    for (name, scene, max_depth) in cases() {
        let (w, h) = scene.settings.resolution;
        g.throughput(Throughput::Elements(w as u64 * h as u64));
        let mut seed = 0;
        g.bench_function(name, |b| {
            b.iter(|| {
                // A new seed per iteration: every iteration traces different paths.
                seed += 1;
                let req = RenderRequest {
                    integrator: Some("bdpt".parse().unwrap()),
                    spp: Some(1),
                    seed,
                    max_depth,
                    ..Default::default()
                };
                pool.install(|| render(&scene, &req, &stop, &|_, _| {}).expect("render").stats.samples)
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bdpt);
criterion_main!(benches);
