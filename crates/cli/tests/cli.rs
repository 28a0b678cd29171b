//! The `mlt` binary end to end: the built-in scene renders, output formats by extension, the
//! stats JSON, bit-for-bit determinism, and bad input giving exit status 1 with a located
//! message (never a panic, which would be status 101).

use std::path::{Path, PathBuf};
use std::process::Command;

fn mlt() -> Command {
    Command::new(env!("CARGO_BIN_EXE_mlt"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mlt-cli-test-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn run_ok(args: &[&str]) -> String {
    let out = mlt().args(args).output().unwrap();
    assert!(
        out.status.success(),
        "mlt {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn builtin_scene_renders_with_stats() {
    let png = tmp("builtin.png");
    let stats = tmp("builtin.json");
    run_ok(&[
        "render",
        "--spp",
        "2",
        "--resolution",
        "48x32",
        "-o",
        png.to_str().unwrap(),
        "--stats",
        stats.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(std::fs::metadata(&png).unwrap().len() > 100);
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    for key in [
        "integrator",
        "scene",
        "resolution",
        "threads",
        "seed",
        "elapsed_seconds",
        "samples",
        "rays",
        "nan_or_inf_samples",
    ] {
        assert!(json.get(key).is_some(), "stats lack \"{key}\": {json}");
    }
    assert_eq!(json["resolution"], serde_json::json!([48, 32]));
    assert_eq!(json["samples"], serde_json::json!(48 * 32 * 2));
    assert!(json["path"].is_object(), "integrator-specific object missing: {json}");
}

#[test]
fn mlt_renders_with_its_stats_and_previews() {
    let out = tmp("mlt.pfm");
    let stats = tmp("mlt.json");
    run_ok(&[
        "render",
        "--integrator",
        "mlt",
        "--resolution",
        "32x32",
        "--mpp",
        "8",
        "--bootstrap",
        "2000",
        "--chains",
        "16",
        "--preview-every",
        "0.01",
        "-o",
        out.to_str().unwrap(),
        "--stats",
        stats.to_str().unwrap(),
        "--quiet",
    ]);
    let img = render::film::io::read_image(&out).unwrap();
    assert_eq!(img.count_nonfinite(), 0);
    assert!(img.mean_luminance() > 0.01, "mean {}", img.mean_luminance());
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    let m = &json["mlt"];
    assert!(m["b"].as_f64().unwrap() > 0.0, "{m}");
    assert_eq!(m["bootstrap_samples"], serde_json::json!(2000));
    assert_eq!(m["total_mutations"], serde_json::json!(8 * 32 * 32));
    for name in [
        "bidirectional",
        "lens_subpath",
        "lens_perturbation",
        "caustic_perturbation",
        "multi_chain_perturbation",
    ] {
        let c = &m["mutations"][name];
        assert!(c["proposed"].is_u64() && c["accepted"].is_u64(), "{name}: {m}");
    }
    assert!(m["mutations"]["bidirectional"]["accepted"].as_u64().unwrap() > 0);
    assert!(m["path_lengths"].is_array());
    // A wrong mutation name is a clear error.
    let bad = mlt()
        .args([
            "render",
            "--integrator",
            "mlt",
            "--resolution",
            "8x8",
            "--mutations",
            "lens=1",
            "-o",
        ])
        .arg(tmp("bad.pfm"))
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("unknown mutation"));
}

#[test]
fn same_seed_same_image_bit_for_bit() {
    for integrator in ["path", "bdpt"] {
        let mut files = Vec::new();
        for (k, threads) in ["1", "2", "2"].iter().enumerate() {
            let f = tmp(&format!("det-{integrator}-{k}.pfm"));
            run_ok(&[
                "render",
                "--integrator",
                integrator,
                "--spp",
                "3",
                "--resolution",
                "40x40",
                "--threads",
                threads,
                "--seed",
                "5",
                "-o",
                f.to_str().unwrap(),
                "-q",
            ]);
            files.push(std::fs::read(&f).unwrap());
        }
        assert_eq!(
            files[1], files[2],
            "{integrator}: two runs with the same seed and threads differ"
        );
        assert_eq!(files[0], files[1], "{integrator}: 1 and 2 threads differ");
        let other = tmp(&format!("det-{integrator}-seed.pfm"));
        run_ok(&[
            "render",
            "--integrator",
            integrator,
            "--spp",
            "3",
            "--resolution",
            "40x40",
            "--seed",
            "6",
            "-o",
            other.to_str().unwrap(),
            "-q",
        ]);
        assert_ne!(
            std::fs::read(&other).unwrap(),
            files[0],
            "{integrator}: another seed gives the same image"
        );
    }
}

#[test]
fn every_output_format_and_diff() {
    let mut paths = Vec::new();
    for ext in ["exr", "pfm", "png"] {
        let f = tmp(&format!("fmt.{ext}"));
        run_ok(&[
            "render",
            "--spp",
            "1",
            "--resolution",
            "16x16",
            "-o",
            f.to_str().unwrap(),
            "-q",
        ]);
        paths.push(f);
    }
    // The float formats hold the same image: diff reports zero error.
    let out = run_ok(&["diff", paths[0].to_str().unwrap(), paths[1].to_str().unwrap(), "--json"]);
    let json: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(json["rmse"].as_f64().unwrap(), 0.0, "{json}");
}

fn expect_error(args: &[&str], must_contain: &[&str]) {
    let out = mlt().args(args).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        out.status.code(),
        Some(1),
        "mlt {args:?}: status {:?}, stderr {stderr}",
        out.status.code()
    );
    for s in must_contain {
        assert!(stderr.contains(s), "mlt {args:?}: stderr lacks \"{s}\": {stderr}");
    }
}

#[test]
fn bad_input_is_a_located_error_with_status_1() {
    let bad = tmp("bad.pbrt");
    std::fs::write(&bad, "WorldBegin\nShape \"sphere\" \"float radius\" [ 1 \n").unwrap();
    expect_error(&["render", bad.to_str().unwrap(), "-q"], &["bad.pbrt:"]);
    let bad2 = tmp("bad2.pbrt");
    std::fs::write(
        &bad2,
        "WorldBegin\n  Shape \"plymesh\" \"string filename\" \"missing.ply\"\nWorldEnd\n",
    )
    .unwrap();
    expect_error(
        &["render", bad2.to_str().unwrap(), "-q"],
        &["bad2.pbrt:2:", "missing.ply"],
    );
    expect_error(&["render", "no/such/scene.pbrt"], &["no/such/scene.pbrt"]);
    expect_error(
        &[
            "render",
            "--integrator",
            "nope",
            "--spp",
            "1",
            "--resolution",
            "8x8",
            "-q",
        ],
        &["nope"],
    );
    expect_error(
        &["render", "-o", Path::new("x.bmp").to_str().unwrap(), "-q"],
        &["x.bmp"],
    );
    expect_error(&["diff", "no-a.pfm", "no-b.pfm"], &["no-a.pfm"]);
    expect_error(&["tutorial", "nonsense"], &["sleep"]);
}
