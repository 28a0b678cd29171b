//! `mlt render --shard` and `mlt merge` end to end: four shards rendered as four concurrent
//! processes (their indices from SLURM_ARRAY_TASK_ID / JOB_COMPLETION_INDEX) and merged equal
//! the unsharded render within 1e-4 relative (the same samples summed in another order; see
//! crates/render/tests/film_partial.rs); `mlt merge` refuses missing, duplicated, other-seed
//! and other-scene partials with exit status 1; `--checkpoint` / `--resume` continue a render
//! and refuse another one.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The built-in scene's text: with a comment added, another scene of the same settings.
const BUILTIN: &str = include_str!("../../../scenes/builtin/scene.pbrt");

fn mlt() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_mlt"));
    for v in ["SLURM_ARRAY_TASK_ID", "JOB_COMPLETION_INDEX"] {
        c.env_remove(v);
    }
    c
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mlt-shard-test-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn check_ok(args: &[&str], out: Output) -> Output {
    assert!(
        out.status.success(),
        "mlt {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn run_ok(args: &[&str]) -> Output {
    check_ok(args, mlt().args(args).output().unwrap())
}

/// Runs `mlt args`, expects exit status 1 (an error, not a panic) with `want` in the message.
fn run_err(args: &[&str], want: &str) {
    let out = mlt().args(args).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "mlt {args:?}: {err}");
    assert!(err.contains(want), "mlt {args:?}: expected \"{want}\" in: {err}");
}

const COMMON: [&str; 7] = ["render", "--integrator", "bdpt", "--spp", "8", "--resolution", "48x48"];

fn render_shard(index: u32, count: u32, seed: &str, out: &Path, scene: Option<&Path>) {
    let shard = format!("{index}/{count}");
    let mut args: Vec<&str> = COMMON.to_vec();
    args.extend(["--seed", seed, "--shard", &shard, "-o", s(out), "-q"]);
    if let Some(p) = scene {
        args.push(s(p));
    }
    run_ok(&args);
}

fn max_rel_diff(a: &Path, b: &Path) -> f64 {
    let read = |p: &Path| render::film::io::read_image(p).unwrap();
    read(a).max_relative_difference(&read(b))
}

#[test]
fn four_concurrent_shard_processes_merge_to_the_unsharded_render() {
    let full = tmp("full.pfm");
    let mut args: Vec<&str> = COMMON.to_vec();
    args.extend(["--seed", "4", "-o", s(&full), "-q"]);
    run_ok(&args);

    // Four processes at once, the index from the environment as Slurm / Kubernetes give it.
    let parts: Vec<PathBuf> = (0..4).map(|i| tmp(&format!("part{i}.exr"))).collect();
    let children: Vec<_> = (0..4)
        .map(|i| {
            let var = if i % 2 == 0 {
                "SLURM_ARRAY_TASK_ID"
            } else {
                "JOB_COMPLETION_INDEX"
            };
            let mut c = mlt();
            c.args(COMMON)
                .args([
                    "--seed",
                    "4",
                    "--threads",
                    "1",
                    "--shard",
                    "env/4",
                    "-o",
                    s(&parts[i]),
                    "-q",
                ])
                .env(var, i.to_string());
            c.spawn().unwrap()
        })
        .collect();
    for c in children {
        let out = c.wait_with_output().unwrap();
        assert!(
            out.status.success(),
            "shard failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }

    let merged = tmp("merged.pfm");
    let stats = tmp("merged.json");
    // Any order.
    run_ok(&[
        "merge",
        s(&parts[2]),
        s(&parts[0]),
        s(&parts[3]),
        s(&parts[1]),
        "-o",
        s(&merged),
        "--stats",
        s(&stats),
        "-q",
    ]);
    let d = max_rel_diff(&merged, &full);
    assert!(d < 1e-4, "merged vs unsharded: max relative difference {d}");
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    assert_eq!(json["shards"], 4);
    assert_eq!(json["spp"], 8);
    assert_eq!(json["samples"], 48 * 48 * 8);
    assert_eq!(json["per_shard"].as_array().unwrap().len(), 4);

    // Refusals: a missing shard, a duplicated one, another seed, another scene.
    let p: Vec<&str> = parts.iter().map(|p| s(p)).collect();
    let out = s(&merged);
    run_err(&["merge", p[0], p[1], p[3], "-o", out], "missing shard 2/4");
    run_err(&["merge", p[0], p[1], p[1], p[2], p[3], "-o", out], "given twice");
    let seed9 = tmp("seed9.exr");
    render_shard(2, 4, "9", &seed9, None);
    run_err(&["merge", p[0], p[1], s(&seed9), p[3], "-o", out], "seed");
    let scene = tmp("other-scene.pbrt");
    std::fs::write(&scene, format!("{BUILTIN}\n# another scene\n")).unwrap();
    let other = tmp("other.exr");
    render_shard(2, 4, "4", &other, Some(&scene));
    run_err(&["merge", p[0], p[1], s(&other), p[3], "-o", out], "another scene");
    // Not a partial film; a shard written to a non-EXR.
    run_err(&["merge", s(&full), "-o", out], "");
    let mut args: Vec<&str> = COMMON.to_vec();
    args.extend(["--shard", "1/4", "-o", out]);
    run_err(&args, ".exr");
    let mut args: Vec<&str> = COMMON.to_vec();
    args.extend(["--shard", "env/4", "-o", s(&other)]);
    run_err(&args, "SLURM_ARRAY_TASK_ID");
}

#[test]
fn checkpoint_and_resume() {
    // A complete checkpoint resumes to the same image with nothing left to do.
    let (a, b, cp) = (tmp("cp-a.pfm"), tmp("cp-b.pfm"), tmp("cp.exr"));
    let mut args: Vec<&str> = COMMON.to_vec();
    args.extend([
        "--seed",
        "2",
        "-q",
        "--checkpoint",
        s(&cp),
        "--checkpoint-every",
        "0.01",
        "-o",
        s(&a),
    ]);
    run_ok(&args);
    let mut args: Vec<&str> = COMMON.to_vec();
    args.extend(["--seed", "2", "-q", "--resume", s(&cp), "-o", s(&b)]);
    run_ok(&args);
    assert!(max_rel_diff(&b, &a) < 1e-4);
    // Another seed or integrator is refused, naming what differs.
    let mut args: Vec<&str> = COMMON.to_vec();
    args.extend(["--seed", "3", "-q", "--resume", s(&cp), "-o", s(&b)]);
    run_err(&args, "seed");
    // Another scene is refused as another scene, naming both.
    let other_scene = tmp("resume-other-scene.pbrt");
    std::fs::write(&other_scene, format!("{BUILTIN}\n# another scene\n")).unwrap();
    let mut args: Vec<&str> = COMMON.to_vec();
    args.extend(["--seed", "2", "-q", "--resume", s(&cp), "-o", s(&b), s(&other_scene)]);
    let out = mlt().args(&args).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("checkpoint of the scene built-in door-ajar")
            && err.contains("resume-other-scene.pbrt")
            && !err.contains("max_depth"),
        "{err}"
    );
    run_err(
        &[
            "render",
            "--integrator",
            "path",
            "--spp",
            "8",
            "--resolution",
            "48x48",
            "--seed",
            "2",
            "--resume",
            s(&cp),
            "-o",
            s(&b),
        ],
        "integrator",
    );

    // A time-budgeted render continues past its checkpoint.
    let (cpt, st1, st2) = (tmp("cpt.exr"), tmp("t1.json"), tmp("t2.json"));
    let base = [
        "render",
        "--integrator",
        "path",
        "--resolution",
        "32x32",
        "-q",
        "-o",
        s(&a),
    ];
    let mut args = base.to_vec();
    args.extend(["--time", "0.3", "--checkpoint", s(&cpt), "--stats", s(&st1)]);
    run_ok(&args);
    let json = |p: &Path| -> serde_json::Value { serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap() };
    let spp = |p: &Path| json(p)["spp"].as_u64().unwrap();
    // The budget counts the checkpoint's time: give it half a second more than that.
    let more = format!("{}", json(&st1)["elapsed_seconds"].as_f64().unwrap() + 0.5);
    let mut args = base.to_vec();
    args.extend(["--time", &more, "--resume", s(&cpt), "--stats", s(&st2)]);
    run_ok(&args);
    assert!(
        spp(&st2) > spp(&st1),
        "resumed {} spp, checkpoint {} spp",
        spp(&st2),
        spp(&st1)
    );
}

/// The Metropolis integrators end to end: four `mlt` shards as four concurrent processes merge
/// to the unsharded render (the same chains from the same bootstrap: equal to summation order,
/// see crates/render/tests/chain_partial.rs), and a pssmlt checkpoint cannot be resumed as
/// mmlt.
#[test]
fn metropolis_shards_as_concurrent_processes_and_checkpoints() {
    let common = [
        "render",
        "--integrator",
        "mlt",
        "--resolution",
        "32x32",
        "--mpp",
        "32",
        "--bootstrap",
        "4000",
        "--chains",
        "16",
        "--max-depth",
        "4",
        "--seed",
        "6",
        "-q",
    ];
    let full = tmp("mlt-full.pfm");
    let mut args = common.to_vec();
    args.extend(["-o", s(&full)]);
    run_ok(&args);
    let parts: Vec<PathBuf> = (0..4).map(|i| tmp(&format!("mlt-part{i}.exr"))).collect();
    let children: Vec<_> = (0..4)
        .map(|i| {
            let shard = format!("{i}/4");
            let mut c = mlt();
            c.args(common)
                .args(["--threads", "1", "--shard", &shard, "-o", s(&parts[i])]);
            c.spawn().unwrap()
        })
        .collect();
    for c in children {
        let out = c.wait_with_output().unwrap();
        assert!(
            out.status.success(),
            "shard failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let merged = tmp("mlt-merged.pfm");
    let p: Vec<&str> = parts.iter().map(|p| s(p)).collect();
    run_ok(&["merge", p[3], p[1], p[0], p[2], "-o", s(&merged), "-q"]);
    let d = max_rel_diff(&merged, &full);
    assert!(d < 1e-4, "mlt merged vs unsharded: max relative difference {d}");
    run_err(&["merge", p[0], p[1], p[2], "-o", s(&merged)], "missing shard 3/4");

    // A checkpoint of one Metropolis integrator is refused by another, naming the difference.
    let (cp, out) = (tmp("pssmlt-cp.exr"), tmp("pssmlt.pfm"));
    let pss = [
        "render",
        "--integrator",
        "pssmlt",
        "--resolution",
        "16x16",
        "--mpp",
        "4",
        "--chains",
        "8",
        "--bootstrap",
        "1000",
        "--max-depth",
        "3",
        "-q",
    ];
    let mut args = pss.to_vec();
    args.extend(["--checkpoint", s(&cp), "-o", s(&out)]);
    run_ok(&args);
    let mut args = pss.to_vec();
    args.extend(["--resume", s(&cp), "-o", s(&out)]);
    run_ok(&args);
    args[2] = "mmlt";
    run_err(&args, "integrator");
}
