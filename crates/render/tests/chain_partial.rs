//! Shards and checkpoints of the Metropolis integrators (mlt, pssmlt, mmlt): four shards
//! merged equal the unsharded render; a render interrupted after its first round of chains (or,
//! for mlt, in its Monte Carlo pass) and resumed from its checkpoint equals the uninterrupted
//! render; merging and resuming refuse partials of another seed, integrator, bootstrap or
//! chain layout, and damaged chain states are errors, not panics.
//!
//! Why equality and not a statistical test: every shard runs the same bootstrap and its chains
//! make exactly the moves they make in the unsharded render (same seed, same random stream per
//! chain index, same mutation share), and a resumed chain continues from its saved state bit
//! for bit, so the merged or resumed image differs from the uninterrupted one only by the order
//! of the f64 splat additions and the partial film's 48-bit storage of the sums (relative
//! ~1e-14), then the f32 rounding of the image (~6e-8). The bound 1e-4 relative per pixel is far
//! above both and far below the noise: a negative control (another seed, an independent render
//! of the same settings) differs by more than 1e-2, so a statistically equal but different
//! render would fail here — the test is stronger than "relMSE at the noise level".

use crate::common;
use common::{cornell, cornell_glass};
use render::film::image::Image;
use render::film::partial::{merge, read_partial, write_partial, PartialFilm, SceneId};
use render::run::{render, render_with, RenderOutput, RenderRequest};
use render::scene::scene_hash;
use render::scene::Scene;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

const CORNELL: &str = include_str!("../../cli/scenes/cornell-box/scene.pbrt");

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mlt-chain-partial-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// A small Metropolis render of `integrator` (32×32): `mpp` mutations per pixel over 16 chains.
fn request(scene: &Scene, integrator: &str, mpp: u64, seed: u64, max_depth: u32) -> RenderRequest {
    RenderRequest {
        integrator: Some(integrator.parse().unwrap()),
        seed,
        max_depth: Some(max_depth),
        mpp: Some(mpp),
        bootstrap: Some(4000),
        chains: Some(16),
        direct_spp: (integrator == "mlt").then_some(2),
        scene_id: SceneId {
            label: "cornell".into(),
            hash: scene_hash(CORNELL.as_bytes(), scene),
        },
        ..Default::default()
    }
}

fn run(scene: &Scene, req: &RenderRequest) -> RenderOutput {
    render(scene, req, &AtomicBool::new(false), &|_, _| {}).expect("render")
}

/// Through the file format, as `mlt merge` and `--resume` see it.
fn through_file(p: &PartialFilm, name: &str) -> PartialFilm {
    let path = tmp(name);
    write_partial(&path, p).unwrap();
    read_partial(&path).unwrap()
}

fn max_rel_diff(a: &Image, b: &Image) -> f64 {
    a.max_relative_difference(b)
}

#[test]
fn four_shards_merged_equal_the_unsharded_render() {
    let scene = cornell();
    for (integrator, mpp) in [("mlt", 64), ("pssmlt", 16), ("mmlt", 32)] {
        let full = run(&scene, &request(&scene, integrator, mpp, 1, 5));
        let mut parts: Vec<PartialFilm> = (0..4)
            .map(|i| {
                let mut req = request(&scene, integrator, mpp, 1, 5);
                req.shard = Some((i, 4));
                let out = run(&scene, &req);
                let c = out.chains.as_ref().unwrap().info.clone();
                assert_eq!((c.first, c.end), (4 * i as u64, 4 * i as u64 + 4));
                through_file(&out.partial(false).unwrap(), &format!("{integrator}-{i}of4.exr"))
            })
            .collect();
        parts.reverse(); // any order
        let merged = merge(&parts).unwrap();
        let c = merged.header.chains.as_ref().unwrap();
        let f = &full.chains.as_ref().unwrap().info;
        assert_eq!((c.first, c.end, c.mutations), (0, 16, f.mutations));
        assert_eq!(c.b.to_bits(), f.b.to_bits(), "every shard runs the same bootstrap");
        let rel_b = (c.image_b() / f.image_b() - 1.0).abs();
        assert!(
            rel_b < 1e-12,
            "{integrator}: merged b {} vs {}",
            c.image_b(),
            f.image_b()
        );
        assert_eq!(merged.header.stats.samples, full.stats.samples);
        let d = max_rel_diff(&merged.image(), &full.image);
        assert!(
            d < 1e-4,
            "{integrator}: merged vs unsharded max relative difference {d}"
        );
        // Negative control: an independent render (another seed) differs far beyond that.
        let other = run(&scene, &request(&scene, integrator, mpp, 2, 5));
        let d_other = max_rel_diff(&merged.image(), &other.image);
        assert!(d_other > 1e-2, "{integrator}: another seed differs only by {d_other}");
    }
}

/// Renders `req` with checkpoints, stopping it at the first report `when` accepts; returns its
/// final checkpoint (through the file format).
fn interrupted(scene: &Scene, req: &RenderRequest, when: impl Fn(&render::run::PassReport) -> bool) -> PartialFilm {
    let mut req = req.clone();
    req.checkpoints = true;
    let stop = AtomicBool::new(false);
    let out = render_with(scene, &req, &stop, &|_, _| {}, &mut |pass| {
        if when(pass) {
            stop.store(true, Ordering::Relaxed);
        }
    })
    .unwrap();
    assert!(out.stats.interrupted);
    let name = format!("cp-{}-{}.exr", out.integrator, std::process::id());
    through_file(&out.partial(true).unwrap(), &name)
}

fn resume(scene: &Scene, req: &RenderRequest, cp: PartialFilm) -> RenderOutput {
    let mut req = req.clone();
    req.resume = Some(Arc::new(cp));
    run(scene, &req)
}

#[test]
fn interrupted_renders_resume_to_the_uninterrupted_render() {
    // 32×32 pixels × 1088 mutations per pixel = 17 × 2¹⁶: two rounds of the chain driver, the
    // first of 2²⁰ mutations (2¹⁶ per chain), the second of 2¹⁶ (2¹² per chain). The render is
    // stopped after the first round, so the checkpoint holds exactly 2²⁰ mutations.
    // MLT on the glass Cornell box: the saved paths have delta vertices; on the gas box with
    // smoke in its glass sphere: medium vertices, and surface vertices in media.
    let glass = cornell_glass();
    let plain = cornell();
    let gas = crate::medium::gas_box_scene(32, true, 1.0);
    for (integrator, scene, depth) in [
        ("mlt", &glass, 5),
        ("mlt", &gas, 5),
        ("pssmlt", &plain, 3),
        ("mmlt", &plain, 3),
    ] {
        let req = request(scene, integrator, 1088, 7, depth);
        let full = run(scene, &req);
        let cp = interrupted(scene, &req, |p| {
            p.chains.and_then(|c| c.info.as_ref()).is_some_and(|c| c.mutations > 0)
        });
        let c = cp.header.chains.as_ref().unwrap();
        assert_eq!(c.mutations, 1 << 20, "{integrator}: the first round");
        assert!(cp.chain_state.is_some() && !cp.is_complete());
        let resumed = resume(scene, &req, cp);
        assert!(!resumed.stats.interrupted);
        assert_eq!(resumed.stats.samples, full.stats.samples);
        if integrator == "mlt" {
            assert_eq!(
                resumed.integrator_stats["resume_reseeded"], 0,
                "every saved path rebuilt"
            );
            assert_eq!(
                resumed.integrator_stats["mutations"],
                full.integrator_stats["mutations"]
            );
        } else {
            assert_eq!(
                resumed.integrator_stats["large_steps"],
                full.integrator_stats["large_steps"]
            );
        }
        let d = max_rel_diff(&resumed.image, &full.image);
        assert!(
            d < 1e-4,
            "{integrator}: resumed vs uninterrupted max relative difference {d}"
        );
    }
}

#[test]
fn mlt_interrupted_in_its_monte_carlo_pass_resumes() {
    let scene = cornell();
    let mut req = request(&scene, "mlt", 16, 3, 5);
    req.direct_spp = Some(64);
    let full = run(&scene, &req);
    // The first report comes after the Monte Carlo pass's first pass (1 spp): stop there.
    let cp = interrupted(&scene, &req, |p| p.chains.is_some_and(|c| c.info.is_none()));
    assert!(cp.header.chains.is_none() && cp.chain_state.is_none());
    let s = cp.header.samples.unwrap();
    assert!(s.done >= 1 && s.done < 64, "{s:?}");
    let resumed = resume(&scene, &req, cp);
    assert_eq!(resumed.samples.unwrap().done, 64);
    let d = max_rel_diff(&resumed.image, &full.image);
    assert!(d < 1e-4, "resumed vs uninterrupted max relative difference {d}");
}

#[test]
fn merge_and_resume_refuse_other_renders() {
    let scene = cornell();
    let shard = |integrator: &str, seed: u64, i: u32| {
        let mut req = request(&scene, integrator, 4, seed, 3);
        req.shard = Some((i, 4));
        run(&scene, &req).partial(false).unwrap()
    };
    let parts: Vec<PartialFilm> = (0..4).map(|i| shard("pssmlt", 1, i)).collect();
    let expect_err = |ps: Vec<PartialFilm>, want: &str| {
        let e = merge(&ps).unwrap_err().to_string();
        assert!(e.contains(want), "expected \"{want}\" in: {e}");
    };
    assert!(merge(&parts).is_ok());
    let p = |i: usize| parts[i].clone();
    expect_err(vec![p(0), p(1), p(3)], "missing shard 2/4");
    expect_err(vec![p(0), p(1), p(1), p(2), p(3)], "given twice");
    expect_err(vec![p(0), p(1), shard("pssmlt", 2, 2), p(3)], "seed");
    expect_err(vec![p(0), p(1), shard("mmlt", 1, 2), p(3)], "integrator");
    let mut other_b = p(2);
    other_b.header.chains.as_mut().unwrap().b *= 1.5;
    expect_err(vec![p(0), p(1), other_b, p(3)], "not the same bootstrap");

    // Shards: not more than chains, not with a time budget.
    let mut req = request(&scene, "mlt", 4, 1, 3);
    req.shard = Some((0, 17));
    let e = render(&scene, &req, &AtomicBool::new(false), &|_, _| {})
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("gets no chains"), "{e}");
    req.shard = Some((0, 2));
    req.time = Some(1.0);
    let e = render(&scene, &req, &AtomicBool::new(false), &|_, _| {})
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("--time"), "{e}");

    // A checkpoint resumes only the render that wrote it.
    let base = request(&scene, "pssmlt", 4, 1, 3);
    let mut cq = base.clone();
    cq.checkpoints = true;
    let cp = run(&scene, &cq).partial(true).unwrap();
    assert!(cp.chain_state.is_some());
    let refuse = |req: RenderRequest, cp: &PartialFilm, want: &str| {
        let mut req = req;
        req.resume = Some(Arc::new(cp.clone()));
        let e = render(&scene, &req, &AtomicBool::new(false), &|_, _| {})
            .err()
            .expect("refused")
            .to_string();
        assert!(e.contains(want), "expected \"{want}\" in: {e}");
    };
    refuse(request(&scene, "mmlt", 4, 1, 3), &cp, "integrator");
    refuse(request(&scene, "pssmlt", 4, 9, 3), &cp, "seed");
    refuse(
        RenderRequest {
            chains: Some(32),
            ..base.clone()
        },
        &cp,
        "chains",
    );
    let bdpt = RenderRequest {
        integrator: Some("bdpt".parse().unwrap()),
        spp: Some(4),
        ..base.clone()
    };
    refuse(bdpt, &cp, "integrator");
    // A chain state of another bootstrap (its b altered: after the magic, the name and three
    // counts) or a damaged one is an error naming the checkpoint.
    let state = cp.chain_state.clone().unwrap();
    let b_at = 8 + 8 + "pssmlt".len() + 24;
    let mut other = cp.clone();
    let mut s = state.clone();
    s[b_at] ^= 1;
    other.chain_state = Some(s);
    refuse(base.clone(), &other, "not the same bootstrap");
    for cut in [0, 30, state.len() / 2, state.len() - 1] {
        let mut damaged = cp.clone();
        damaged.chain_state = Some(state[..cut].to_vec());
        refuse(base.clone(), &damaged, "cannot resume");
    }
    // A time-budgeted checkpoint resumes only under a time budget.
    let mut timed = cq.clone();
    timed.time = Some(0.5);
    let tcp = run(&scene, &timed).partial(true).unwrap();
    refuse(base.clone(), &tcp, "--time");
    // The untouched checkpoint resumes (nothing left to do: same image).
    let mut ok = base.clone();
    ok.resume = Some(Arc::new(cp.clone()));
    let again = run(&scene, &ok);
    assert!(max_rel_diff(&again.image, &cp.image()) < 1e-4);
}
