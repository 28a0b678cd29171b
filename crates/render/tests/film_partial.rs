//! Partial films (`render::film::partial`): N shards merged equal the unsharded render (path and
//! BDPT, same seed) up to the floating-point summation order; a checkpoint interrupted mid-pass
//! and resumed equals the uninterrupted render; the file format round-trips the f64 sums; and
//! merging or resuming refuses partials of another scene, seed, integrator or version, and
//! duplicated, missing or incomplete shards.
//!
//! Tolerance: the images compared are computed from the same samples, so they differ only by
//! the order of the f64 additions (relative ~1e-15) and the final f32 rounding (~6e-8); the
//! bound 1e-4 relative (the issue's) is far above both. A negative control (another seed)
//! shows the comparison would notice a different sample set.

use render::film::image::Image;
use render::film::partial::{
    merge, read_partial, write_partial, ChainsInfo, PartialFilm, PartialHeader, SampleRange, SceneId, Shard,
};
use render::film::PixelAccumulator;
use render::run::{render, render_with, RenderRequest};
use render::scene::{load_scene_str, scene_hash, LoadOptions, Scene};
use render::stats::RenderStats;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

const CORNELL: &str = include_str!("../../cli/scenes/cornell-box/scene.pbrt");

fn cornell(res: (u32, u32)) -> Scene {
    load_scene_str(
        CORNELL,
        Path::new("cornell-box.pbrt"),
        &LoadOptions {
            resolution: Some(res),
            ..Default::default()
        },
    )
    .expect("scene loads")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mlt-film-partial-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn request(integrator: &str, spp: u32, seed: u64) -> RenderRequest {
    let scene = cornell((1, 1));
    RenderRequest {
        integrator: Some(integrator.parse().unwrap()),
        spp: Some(spp),
        seed,
        max_depth: Some(5),
        scene_id: SceneId {
            label: "cornell-box".into(),
            hash: scene_hash(CORNELL.as_bytes(), &scene),
        },
        ..Default::default()
    }
}

/// Renders `req` (possibly a shard, possibly resumed) and returns its partial film.
fn render_partial(scene: &Scene, req: &RenderRequest) -> PartialFilm {
    let out = render(scene, req, &AtomicBool::new(false), &|_, _| {}).expect("render");
    let header = PartialHeader::for_samples(out.identity, out.shard, out.samples.unwrap(), out.stats);
    PartialFilm::from_film(&out.film, header)
}

fn shards(scene: &Scene, integrator: &str, spp: u32, seed: u64, n: u32) -> Vec<PartialFilm> {
    (0..n)
        .map(|i| {
            let mut req = request(integrator, spp, seed);
            req.shard = Some((i, n));
            let p = render_partial(scene, &req);
            // Through the file format, as `mlt merge` sees them.
            let path = tmp(&format!("{integrator}-{seed}-{spp}-{i}of{n}.exr"));
            write_partial(&path, &p).unwrap();
            read_partial(&path).unwrap()
        })
        .collect()
}

fn max_rel_diff(a: &Image, b: &Image) -> f64 {
    a.max_relative_difference(b)
}

#[test]
fn four_shards_merged_equal_the_unsharded_render() {
    let scene = cornell((32, 32));
    // 8 spp in 3 shards: shares of 2, 3 and 3 samples (the sobol sampler rounds the spp to a
    // power of two, so the uneven case is made by the shard count).
    for (integrator, spp, n) in [("path", 8, 4), ("bdpt", 8, 4), ("path", 8, 3)] {
        let full = render(
            &scene,
            &request(integrator, spp, 1),
            &AtomicBool::new(false),
            &|_, _| {},
        )
        .unwrap();
        let mut parts = shards(&scene, integrator, spp, 1, n);
        parts.reverse(); // any order
        let merged = merge(&parts).unwrap();
        assert_eq!(merged.header.samples.unwrap().done, spp as u64);
        assert_eq!(merged.header.stats.spp, spp as u64);
        assert_eq!(merged.header.stats.samples, full.stats.samples);
        let d = max_rel_diff(&merged.image(), &full.image);
        assert!(
            d < 1e-4,
            "{integrator} {spp} spp: merged vs unsharded max relative difference {d}"
        );
        // The f64 sums themselves agree to summation order.
        for (a, b) in merged.pixels.iter().zip(full.film.accumulators()) {
            assert!((a.weight_sum - b.weight_sum).abs() <= 1e-12 * b.weight_sum.abs());
        }
        // Negative control: another seed's render differs far beyond the tolerance.
        let other = render(
            &scene,
            &request(integrator, spp, 2),
            &AtomicBool::new(false),
            &|_, _| {},
        )
        .unwrap();
        let d_other = max_rel_diff(&merged.image(), &other.image);
        assert!(d_other > 1e-2, "{integrator}: another seed differs only by {d_other}");
    }
}

#[test]
fn resumed_checkpoint_equals_uninterrupted_render() {
    // 64×64 = 16 tiles, so that a stop during the second pass leaves tiles undone and the pass
    // must be discarded.
    let scene = cornell((64, 64));
    for integrator in ["path", "bdpt"] {
        let full = render(&scene, &request(integrator, 8, 3), &AtomicBool::new(false), &|_, _| {}).unwrap();
        let mut req = request(integrator, 8, 3);
        req.passes.spp = Some(2);
        let stop = AtomicBool::new(false);
        let pixels = 64 * 64u64;
        let progress = |done: u64, _total: u64| {
            // Stop in the middle of the second pass.
            if done > pixels * 2 + 300 {
                stop.store(true, Ordering::Relaxed);
            }
        };
        let passes = AtomicU64::new(0);
        let out = render_with(&scene, &req, &stop, &progress, &mut |_| {
            passes.fetch_add(1, Ordering::Relaxed);
        })
        .unwrap();
        assert!(out.stats.interrupted);
        let samples = out.samples.unwrap();
        assert_eq!(
            samples.done, 2,
            "the interrupted pass is discarded: only pass 1 is kept"
        );
        assert_eq!(passes.load(Ordering::Relaxed), 1);
        let cp = PartialFilm::from_film(
            &out.film,
            PartialHeader::for_samples(out.identity.clone(), out.shard, samples, out.stats.clone()),
        );
        assert!(!cp.is_complete());
        // The checkpoint holds exactly samples [0, 2): shard 0/4 of 8 spp.
        let mut q = request(integrator, 8, 3);
        q.shard = Some((0, 4));
        let quarter = render_partial(&scene, &q);
        assert!(max_rel_diff(&cp.image(), &quarter.image()) < 1e-4);

        let path = tmp(&format!("checkpoint-{integrator}.exr"));
        write_partial(&path, &cp).unwrap();
        let cp = read_partial(&path).unwrap();
        req.resume = Some(std::sync::Arc::new(cp));
        let resumed = render(&scene, &req, &AtomicBool::new(false), &|_, _| {}).unwrap();
        assert_eq!(resumed.stats.spp, 8);
        assert_eq!(resumed.stats.samples, full.stats.samples);
        assert!(!resumed.stats.interrupted);
        let d = max_rel_diff(&resumed.image, &full.image);
        assert!(
            d < 1e-4,
            "{integrator}: resumed vs uninterrupted max relative difference {d}"
        );
    }
}

#[test]
fn format_round_trips_the_sums() {
    let scene = cornell((24, 16));
    let p = render_partial(&scene, &request("bdpt", 2, 0));
    let path = tmp("roundtrip.exr");
    write_partial(&path, &p).unwrap();
    let q = read_partial(&path).unwrap();
    assert_eq!(q.header, p.header);
    let rel = |a: f64, b: f64| (a - b).abs() <= 2f64.powi(-46) * b.abs();
    for (a, b) in q.pixels.iter().zip(&p.pixels) {
        for c in 0..3 {
            assert!(rel(a.rgb_sum[c], b.rgb_sum[c]) && rel(a.splat[c], b.splat[c]));
        }
        assert!(rel(a.weight_sum, b.weight_sum));
    }
    // The header (JSON in the file) gives its floats back bit for bit (serde_json's default
    // parser can miss by an ulp; this b did, and merged shards then disagreed with the
    // unsharded render's b).
    let mut p = p;
    p.header.chains = Some(ChainsInfo {
        chains: 16,
        first: 0,
        end: 16,
        mutations: 1,
        mutations_requested: None,
        b: f64::from_bits(4606822018506227806),
        b_std_error: 0.1,
        bootstrap_samples: 4000,
        large_steps: None,
        pilot_samples: None,
    });
    let json = serde_json::to_string(&p.header).unwrap();
    let q: PartialHeader = serde_json::from_str(&json).unwrap();
    assert_eq!(q.chains.unwrap().b.to_bits(), 4606822018506227806);
    // A plain image is not a partial film.
    let plain = tmp("plain.exr");
    render::film::io::write_image(&plain, &p.image()).unwrap();
    let e = read_partial(&plain).unwrap_err().to_string();
    assert!(e.contains("not a partial film"), "{e}");
    // The output must be an EXR.
    assert!(write_partial(tmp("x.pfm"), &p).is_err());
}

#[test]
fn merge_refuses_mismatched_partials() {
    let scene = cornell((16, 16));
    let parts = shards(&scene, "path", 4, 5, 4);
    let expect_err = |ps: &[PartialFilm], want: &str| {
        let e = merge(ps).unwrap_err().to_string();
        assert!(e.contains(want), "expected \"{want}\" in: {e}");
    };
    // Missing and duplicated shards are named.
    expect_err(
        &[parts[0].clone(), parts[1].clone(), parts[3].clone()],
        "missing shard 2/4",
    );
    expect_err(
        &[parts[0].clone(), parts[1].clone(), parts[1].clone(), parts[3].clone()],
        "shard 1/4 given twice",
    );
    // Another seed.
    let other_seed = shards(&scene, "path", 4, 6, 4);
    expect_err(
        &[
            parts[0].clone(),
            parts[1].clone(),
            other_seed[2].clone(),
            parts[3].clone(),
        ],
        "seed",
    );
    // Another scene (same settings, other content).
    let mut other_scene = parts[2].clone();
    other_scene.header.identity.scene_hash = scene_hash(b"another scene", &scene);
    expect_err(
        &[parts[0].clone(), parts[1].clone(), other_scene, parts[3].clone()],
        "another scene",
    );
    // Another integrator.
    let mut req = request("bdpt", 4, 5);
    req.shard = Some((2, 4));
    let bdpt = render_partial(&scene, &req);
    expect_err(
        &[parts[0].clone(), parts[1].clone(), bdpt, parts[3].clone()],
        "integrator",
    );
    // Other shard counts.
    let halves = shards(&scene, "path", 4, 5, 2);
    expect_err(&[parts[0].clone(), halves[1].clone()], "different shard counts");
    // An incomplete shard (an interrupted render).
    let mut cut = parts[1].clone();
    cut.header.samples = Some(SampleRange {
        done: 0,
        ..cut.header.samples.unwrap()
    });
    expect_err(
        &[parts[0].clone(), cut, parts[2].clone(), parts[3].clone()],
        "incomplete",
    );
    // Sanity: the right set merges.
    assert!(merge(&parts).is_ok());
}

#[test]
fn resume_refuses_another_render() {
    let scene = cornell((16, 16));
    let cp = std::sync::Arc::new(render_partial(&scene, &request("path", 4, 5)));
    let try_resume = |mut req: RenderRequest| {
        req.resume = Some(cp.clone());
        render(&scene, &req, &AtomicBool::new(false), &|_, _| {}).map(|o| o.stats.spp)
    };
    // The same render resumes (and has nothing left to do).
    assert_eq!(try_resume(request("path", 4, 5)).unwrap(), 4);
    let refuse = |req: RenderRequest, want: &str| {
        let e = try_resume(req).expect_err("refused").to_string();
        assert!(e.contains(want), "expected \"{want}\" in: {e}");
    };
    refuse(request("bdpt", 4, 5), "integrator");
    refuse(request("path", 4, 9), "seed");
    refuse(request("path", 16, 5), "spp");
    let mut other_scene = request("path", 4, 5);
    other_scene.scene_id.hash = "0000000000000000".into();
    refuse(other_scene, "another scene");
    let mut shard = request("path", 4, 5);
    shard.shard = Some((1, 2));
    refuse(shard, "shard");
    // A time-budgeted checkpoint cannot be resumed under a sample budget.
    let mut timed = request("path", 4, 5);
    timed.time = Some(0.05);
    let tcp = std::sync::Arc::new(render_partial(&scene, &timed));
    let mut req = request("path", 4, 5);
    req.resume = Some(tcp);
    let e = render(&scene, &req, &AtomicBool::new(false), &|_, _| {})
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("--time"), "{e}");
    // Another mlt version.
    let mut v = (*cp).clone();
    v.header.identity.mlt_version = "0.0.0-other".into();
    let e = v
        .check_resumable(&cp.header.identity, Shard::WHOLE)
        .unwrap_err()
        .to_string();
    assert!(e.contains("mlt_version"), "{e}");
}

#[test]
fn shard_requests_are_checked() {
    let scene = cornell((16, 16));
    let mut req = request("path", 2, 0);
    req.shard = Some((2, 4)); // [⌊2·2/4⌋, ⌊3·2/4⌋) = [1, 1)
    let e = render(&scene, &req, &AtomicBool::new(false), &|_, _| {})
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("no samples"), "{e}");
    req.shard = Some((1, 2));
    req.time = Some(1.0);
    let e = render(&scene, &req, &AtomicBool::new(false), &|_, _| {})
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("--time"), "{e}");
}

/// Synthetic Metropolis partials (the chain integrators fill these for real): chain ranges
/// must tile `[0, chains)` with one `b`; the merged chain splats are summed and scaled by
/// `b · pixels / Σ mutations`.
#[test]
fn chain_partials_merge_by_chain_range() {
    let scene = cornell((4, 4));
    let id = render_partial(&scene, &request("path", 1, 0)).header.identity;
    let part = |first: u64, end: u64, index: u32, b: f64| PartialFilm {
        header: PartialHeader {
            format: render::film::partial::FORMAT_VERSION,
            identity: id.clone(),
            shard: Shard { index, count: 2 },
            samples: None,
            chains: Some(ChainsInfo {
                chains: 10,
                first,
                end,
                mutations: 100 * (end - first),
                mutations_requested: Some(100 * (end - first)),
                b,
                b_std_error: 0.01,
                bootstrap_samples: 1000,
                large_steps: None,
                pilot_samples: None,
            }),
            stats: RenderStats::default(),
        },
        pixels: vec![PixelAccumulator::default(); 16],
        chain_splats: Some(vec![[1.0, 2.0, 3.0]; 16]),
        chain_state: Some(vec![1, 2, 3, 250]),
        source: None,
    };
    let (a, b) = (part(0, 5, 0, 0.5), part(5, 10, 1, 0.5));
    // The chain state survives the file.
    let path = tmp("chains.exr");
    write_partial(&path, &a).unwrap();
    let back = read_partial(&path).unwrap();
    assert_eq!(back.chain_state, a.chain_state);
    assert_eq!(back.chain_splats, a.chain_splats);
    let m = merge(&[b.clone(), a.clone()]).unwrap();
    let c = m.header.chains.as_ref().unwrap();
    assert_eq!((c.first, c.end, c.mutations), (0, 10, 1000));
    let expected = 0.5 * 16.0 / 1000.0;
    assert!((m.chain_splat_scale() - expected).abs() < 1e-15);
    assert!((m.image().pixels[0].r as f64 - 2.0 * expected * id.film_scale as f64).abs() < 1e-6);
    // Another bootstrap, or overlapping chains, is refused.
    let e = merge(&[a.clone(), part(5, 10, 1, 0.25)]).unwrap_err().to_string();
    assert!(e.contains("bootstrap"), "{e}");
    let e = merge(&[a.clone(), part(4, 10, 1, 0.5)]).unwrap_err().to_string();
    assert!(e.contains("overlapping"), "{e}");
}
