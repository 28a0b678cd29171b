//! `--time T` is the wall time of the whole `mlt render`, for every integrator: the process
//! ends within T + max(5%, 0.5 s), its image mean is within noise of pbrt-v3's reference, a
//! budget smaller than the Metropolis bootstrap still gives an image (the bootstrap's own
//! estimate, with a warning and `chains_not_started` in the stats), and SIGINT during the
//! bootstrap stops the render promptly with `"interrupted": true`.
//!
//! The image-mean tolerance: the image and the reference are cut into 8×8 blocks (the
//! reference is 256×256 and the renders 64×64, so a block covers the same part of the frame in
//! both); the 64 block differences (render − reference) are taken as independent draws, so
//! their standard deviation over √64 is the standard error σ of the difference of the image
//! means. A Metropolis image is scaled by the bootstrap's b as a whole, so b's relative
//! standard error (from the stats) times the mean is added to σ in quadrature (an error common
//! to every block, which the blocks' spread does not see). The test allows 4σ plus 1.5% of the
//! reference mean for what is not noise: the
//! different resolution (the filter's footprint at block edges) and the 0.1–1% by which our
//! integrators and pbrt-v3 agree on this scene (README). A missing light-tracing share, a
//! bootstrap scaled by the wrong candidate count or an empty image are far outside it.
#![cfg(unix)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The tests of this module measure wall times: they run one at a time (the machine has few
/// cores), each holding this lock.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

/// [`shared`], saying that the test is skipped when there is none.
fn shared_or_skip() -> Option<PathBuf> {
    let found = shared();
    if found.is_none() {
        eprintln!("skipped: shared scenes and references not found (set MLT_SHARED_DIR)");
    }
    found
}

/// The lock, the shared cornell-box scene and its reference's block means (`None`: skipped).
fn cornell_or_skip() -> Option<(std::sync::MutexGuard<'static, ()>, PathBuf, Vec<f64>)> {
    let serial = serial();
    let shared = shared_or_skip()?;
    let reference = blocks(&shared.join("references/cornell-box-256x256.pfm"));
    Some((serial, shared.join("scenes/cornell-box/scene.pbrt"), reference))
}

fn shared() -> Option<PathBuf> {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    let candidates = [
        std::env::var_os("MLT_SHARED_DIR").map(PathBuf::from),
        Some(manifest.join("../../../shared")),
    ];
    candidates
        .into_iter()
        .flatten()
        .find(|c| c.join("scenes/cornell-box/scene.pbrt").is_file() && c.join("references").is_dir())
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mlt-time-budget-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn render(scene: &Path, integrator: &str, extra: &[&str], tag: &str) -> (Output, Duration, serde_json::Value, PathBuf) {
    let (out, stats) = (tmp(&format!("{tag}.pfm")), tmp(&format!("{tag}.json")));
    let t = Instant::now();
    let o = Command::new(env!("CARGO_BIN_EXE_mlt"))
        .arg("render")
        .arg(scene)
        .args(["--integrator", integrator, "--threads", "2", "--quiet"])
        .args(extra)
        .arg("-o")
        .arg(&out)
        .arg("--stats")
        .arg(&stats)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let took = t.elapsed();
    assert!(o.status.success(), "{tag}: {}", String::from_utf8_lossy(&o.stderr));
    let j = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    (o, took, j, out)
}

/// 8×8 block means of the luminance.
fn blocks(path: &Path) -> Vec<f64> {
    let img = render::film::io::read_image(path).unwrap();
    assert_eq!(img.count_nonfinite(), 0, "{} has non-finite pixels", path.display());
    let (w, h) = (img.width as usize, img.height as usize);
    let mut sums = vec![0.0f64; 64];
    for y in 0..h {
        for x in 0..w {
            sums[(y * 8 / h) * 8 + x * 8 / w] += img.pixels[y * w + x].luminance() as f64;
        }
    }
    sums.iter().map(|s| s / (w * h / 64) as f64).collect()
}

/// The relative standard error of a Metropolis render's b (0 for the others).
fn b_relative_error(st: &serde_json::Value, integrator: &str) -> f64 {
    let s = &st[integrator];
    match integrator {
        // b = 0: no bootstrap ran (an image from the pilot, not scaled by b).
        "mlt" => match s["b"].as_f64().unwrap() {
            b if b > 0.0 => s["b_std_error"].as_f64().unwrap() / b,
            _ => 0.0,
        },
        "pssmlt" | "mmlt" => s["b_bootstrap_relative_std_error"].as_f64().unwrap(),
        _ => 0.0,
    }
}

/// The image mean, and whether it is within noise of the reference's (module docs); `b_rel`
/// is the relative standard error of the image's overall scale.
fn check_mean(path: &Path, reference: &[f64], b_rel: f64, what: &str) {
    let b = blocks(path);
    let d: Vec<f64> = b.iter().zip(reference).map(|(x, r)| x - r).collect();
    let mean_d = d.iter().sum::<f64>() / 64.0;
    let sd = (d.iter().map(|x| (x - mean_d).powi(2)).sum::<f64>() / 63.0).sqrt();
    let ref_mean = reference.iter().sum::<f64>() / 64.0;
    let sigma = ((sd / 8.0).powi(2) + (b_rel * ref_mean).powi(2)).sqrt();
    let mean = b.iter().sum::<f64>() / 64.0;
    eprintln!("{what}: mean {mean:.5} vs reference {ref_mean:.5} (σ {sigma:.5})");
    assert!(mean > 0.0, "{what}: an empty image");
    assert!(
        mean_d.abs() < 4.0 * sigma + 0.015 * ref_mean,
        "{what}: mean {mean} vs reference {ref_mean} ± {sigma}"
    );
}

/// T + max(5%, 0.5 s).
fn allowed(t: f64) -> Duration {
    Duration::from_secs_f64(t + (0.05 * t).max(0.5))
}

#[test]
fn every_integrator_keeps_the_budget_and_its_image_mean() {
    let Some((_serial, scene, reference)) = cornell_or_skip() else {
        return;
    };
    for t in [1.0, 3.0] {
        for integrator in ["path", "bdpt", "mlt", "pssmlt", "mmlt"] {
            let tag = format!("{integrator}-{t}");
            let ts = t.to_string();
            let args = ["--time", &ts, "--resolution", "64x64"];
            let (_, mut took, mut st, mut out) = render(&scene, integrator, &args, &tag);
            eprintln!("{tag}: {took:?}");
            if took > allowed(t) {
                // Once more: this module's tests run one at a time, but beside the binary's
                // other tests, whose processes share the 2 cores (CI, 2026-12-25: path-1 took
                // 1.61 s of its 1.5 s while the others ran). An integrator that overruns its
                // budget overruns it twice.
                (_, took, st, out) = render(&scene, integrator, &args, &tag);
                eprintln!("{tag}, again: {took:?}");
            }
            assert!(took <= allowed(t), "{tag}: took {took:?}");
            // The time decides, not the scene's pixelsamples: the render uses most of it.
            assert!(
                took >= Duration::from_secs_f64(0.8 * t),
                "{tag}: stopped after {took:?}"
            );
            assert_eq!(st["interrupted"], serde_json::json!(false), "{tag}");
            if integrator != "path" && integrator != "bdpt" {
                assert_eq!(st[integrator]["chains_started"], serde_json::json!(true), "{tag}: {st}");
            }
            check_mean(&out, &reference, b_relative_error(&st, integrator), &tag);
        }
    }
}

#[test]
fn spp_or_mpp_with_time_ends_at_whichever_comes_first() {
    let _serial = serial();
    let Some(shared) = shared_or_skip() else {
        return;
    };
    let scene = shared.join("scenes/cornell-box/scene.pbrt");
    let (_, took, st, _) = render(
        &scene,
        "path",
        &["--time", "30", "--spp", "4", "--resolution", "32x32"],
        "spp-cap",
    );
    assert_eq!(st["spp"], serde_json::json!(4), "{st}");
    assert!(took < Duration::from_secs(10), "{took:?}");
    let (_, took, st, _) = render(
        &scene,
        "pssmlt",
        &["--time", "30", "--mpp", "2", "--resolution", "32x32"],
        "mpp-cap",
    );
    assert_eq!(st["pssmlt"]["mutations"], serde_json::json!(2 * 32 * 32), "{st}");
    assert!(took < Duration::from_secs(10), "{took:?}");
}

#[test]
fn mmlt_on_veach_ajar_runs_for_its_budget() {
    // The issue asks for 20 s; 6 s keeps the test cheap and shows the same thing: before, the
    // render stopped at the scene's 64 pixelsamples whatever the budget.
    let _serial = serial();
    let Some(shared) = shared_or_skip() else {
        return;
    };
    let scene = shared.join("scenes/veach-ajar/scene.pbrt");
    if !scene.is_file() {
        eprintln!("skipped: veach-ajar not found");
        return;
    }
    let t = 6.0;
    let (_, took, st, _) = render(&scene, "mmlt", &["--time", "6", "--resolution", "64x36"], "ajar");
    eprintln!(
        "veach-ajar mmlt --time {t}: {took:?}, {} mutations",
        st["mmlt"]["mutations"]
    );
    assert!(took >= Duration::from_secs_f64(0.9 * t), "stopped after {took:?}");
    assert!(took <= allowed(t), "took {took:?}");
    assert_eq!(st["mmlt"]["chains_started"], serde_json::json!(true), "{st}");
}

#[test]
fn a_budget_smaller_than_the_bootstrap_gives_the_bootstraps_image() {
    let Some((_serial, scene, reference)) = cornell_or_skip() else {
        return;
    };
    for integrator in ["mlt", "pssmlt", "mmlt"] {
        // 1 ms: the first chunks of the bootstrap run, the chains get no time at all.
        let tag = format!("{integrator}-tiny");
        let (o, took, st, out) = render(&scene, integrator, &["--time", "0.001", "--resolution", "64x64"], &tag);
        let err = String::from_utf8_lossy(&o.stderr);
        eprintln!("{tag}: {took:?}; {err}");
        assert!(st["chains_not_started"].is_string(), "{tag}: {st}");
        assert!(err.contains("made no mutation"), "{tag}: no warning: {err}");
        assert_eq!(
            st[integrator]["image_from_bootstrap"],
            serde_json::json!(true),
            "{tag}: {st}"
        );
        assert_eq!(
            st[integrator]["bootstrap_truncated"],
            serde_json::json!(true),
            "{tag}: {st}"
        );
        check_mean(&out, &reference, b_relative_error(&st, integrator), &tag);
    }
}

#[test]
fn sigint_during_the_bootstrap_stops_within_a_fifth_of_a_second() {
    let Some((_serial, scene, reference)) = cornell_or_skip() else {
        return;
    };
    // A bootstrap (or pilot) far longer than the 1.5 s before the signal: mmlt's 100 000 × 66
    // depths; mlt's 10⁷ candidates without the Monte Carlo pass, with and without the
    // two-stage pilot (which has as many samples, and is interrupted first).
    let cases: [(&str, &str, &[&str]); 3] = [
        ("mmlt", "mmlt", &[]),
        (
            "mlt",
            "mlt",
            &["--bootstrap", "10000000", "--direct-spp", "0", "--two-stage=false"],
        ),
        ("mlt-pilot", "mlt", &["--bootstrap", "10000000", "--direct-spp", "0"]),
    ];
    for (case, integrator, extra) in cases {
        let (out, stats) = (tmp(&format!("{case}-int.pfm")), tmp(&format!("{case}-int.json")));
        let mut child = Command::new(env!("CARGO_BIN_EXE_mlt"))
            .arg("render")
            .arg(&scene)
            .args([
                "--integrator",
                integrator,
                "--threads",
                "2",
                "--quiet",
                "--resolution",
                "64x64",
            ])
            .args(extra)
            .arg("-o")
            .arg(&out)
            .arg("--stats")
            .arg(&stats)
            .stdin(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(1500));
        let st = Command::new("kill")
            .args(["-INT", &child.id().to_string()])
            .status()
            .unwrap();
        assert!(st.success());
        let t = Instant::now();
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break s;
            }
            assert!(t.elapsed() < Duration::from_secs(20), "{case}: did not stop");
            std::thread::sleep(Duration::from_millis(2));
        };
        let took = t.elapsed();
        eprintln!("{case}: stopped {took:?} after SIGINT");
        assert!(status.success(), "{case}: {status}");
        assert!(took < Duration::from_millis(200), "{case}: took {took:?} to stop");
        let j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        assert_eq!(j["interrupted"], serde_json::json!(true), "{case}: {j}");
        assert!(j["chains_not_started"].is_string(), "{case}: {j}");
        check_mean(
            &out,
            &reference,
            b_relative_error(&j, integrator),
            &format!("{case} interrupted in the bootstrap"),
        );
    }
}

#[test]
fn a_scene_without_light_stays_black_and_is_not_flagged() {
    let _serial = serial();
    let scene = tmp("dark.pbrt");
    std::fs::write(
        &scene,
        "Film \"image\" \"integer xresolution\" 16 \"integer yresolution\" 16 Camera \"perspective\"
         WorldBegin Material \"matte\" Shape \"sphere\" \"float radius\" 1 WorldEnd",
    )
    .unwrap();
    for integrator in ["pssmlt", "mmlt"] {
        let (o, _, st, out) = render(&scene, integrator, &["--time", "0.5"], &format!("dark-{integrator}"));
        let img = render::film::io::read_image(&out).unwrap();
        assert!(
            img.pixels.iter().all(|p| p.is_black()),
            "{integrator}: light from nowhere"
        );
        assert!(st["chains_not_started"].is_null(), "{integrator}: {st}");
        assert!(
            !String::from_utf8_lossy(&o.stderr).contains("made no mutation"),
            "{integrator}: a black scene is not a failed start"
        );
    }
}
