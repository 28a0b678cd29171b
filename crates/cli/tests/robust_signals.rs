//! Interrupting `mlt render` with real signals sent to a child process: the first SIGINT (or
//! SIGTERM) stops the workers promptly and writes the image of the samples taken, correctly
//! normalised, with `"interrupted": true` in the stats; a second SIGINT aborts with status 130.
#![cfg(unix)]

use crate::CORNELL;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mlt-robust-signals-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// A BDPT render of the Cornell box at 48×48: BDPT so that the light-tracing splats
/// (normalised by the samples taken, not the samples asked for) carry part of the image.
fn render_cmd(spp: u32, seed: u64, out: &Path, stats: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_mlt"));
    c.args([
        "render",
        CORNELL,
        "--integrator",
        "bdpt",
        "--resolution",
        "48x48",
        "--threads",
        "2",
    ])
    .args(["--spp", &spp.to_string(), "--seed", &seed.to_string()])
    .arg("-o")
    .arg(out)
    .arg("--stats")
    .arg(stats)
    .stdin(Stdio::null())
    .stdout(Stdio::null())
    .stderr(Stdio::piped());
    c
}

fn signal(child: &Child, sig: &str) {
    let st = Command::new("kill")
        .args([sig, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success(), "kill {sig} failed");
}

/// Waits for the child to exit, at most `limit`; returns its status and the time it took.
fn wait_for(child: &mut Child, limit: Duration) -> (std::process::ExitStatus, Duration) {
    let t = Instant::now();
    loop {
        if let Some(st) = child.try_wait().unwrap() {
            return (st, t.elapsed());
        }
        if t.elapsed() > limit {
            let _ = child.kill();
            panic!("mlt did not exit within {limit:?} of the signal");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn stderr_of(child: &mut Child) -> String {
    use std::io::Read;
    let mut s = String::new();
    if let Some(mut e) = child.stderr.take() {
        let _ = e.read_to_string(&mut s);
    }
    s
}

fn mean_luminance(path: &Path) -> f64 {
    let img = render::film::io::read_image(path).unwrap();
    assert_eq!(img.count_nonfinite(), 0, "{} has non-finite pixels", path.display());
    img.mean_luminance()
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn sigint_writes_the_image_so_far_normalised_for_the_samples_taken() {
    // Reference: 4 short uninterrupted renders with different seeds; their spread gives the
    // standard deviation of one 4-spp image mean.
    const REF_SPP: u32 = 4;
    let means: Vec<f64> = (1..=4u64)
        .map(|seed| {
            let (out, stats) = (tmp(&format!("ref{seed}.pfm")), tmp(&format!("ref{seed}.json")));
            let o = render_cmd(REF_SPP, seed, &out, &stats).output().unwrap();
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            assert_eq!(json(&stats)["interrupted"], serde_json::json!(false));
            mean_luminance(&out)
        })
        .collect();
    let n = means.len() as f64;
    let ref_mean = means.iter().sum::<f64>() / n;
    let sd_one = (means.iter().map(|m| (m - ref_mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();

    // A render asked for far more samples than it can take, interrupted after ~2.5 s.
    let (out, stats) = (tmp("interrupted.pfm"), tmp("interrupted.json"));
    let mut child = render_cmd(1_000_000, 99, &out, &stats).spawn().unwrap();
    std::thread::sleep(Duration::from_millis(2500));
    signal(&child, "-INT");
    let (status, took) = wait_for(&mut child, Duration::from_secs(20));
    let err = stderr_of(&mut child);
    eprintln!("exited {took:?} after SIGINT with {status}; stderr:\n{err}");
    assert!(status.success(), "interrupted render should exit 0: {status}\n{err}");
    // The workers check the flag before every sample; writing a 48×48 image is instant. The
    // bound is loose for a loaded machine (the measured time is printed above).
    assert!(took < Duration::from_secs(5), "took {took:?} to stop");
    let st = json(&stats);
    assert_eq!(st["interrupted"], serde_json::json!(true), "{st}");
    let samples = st["samples"].as_u64().unwrap();
    let avg_spp = samples as f64 / (48.0 * 48.0);
    assert!(avg_spp >= 1.0, "no complete pass before the interruption: {st}");
    assert!(st["spp"].as_u64().unwrap() as f64 <= avg_spp, "{st}");
    assert!(st["peak_rss_bytes"].as_u64().unwrap() > 0, "{st}");
    let m = mean_luminance(&out);
    // Both means estimate the same image mean. The interrupted image's standard deviation is
    // that of a 4-spp image times sqrt(4 / avg_spp) (independent samples); the reference mean's
    // is sd_one / 2. A mean off by the light-tracing share (splats normalised by the samples
    // asked for) or by a cut-short pass (tiles counted but not merged) is far outside 5 sigma.
    let sigma = ((sd_one / n.sqrt()).powi(2) + (sd_one * (REF_SPP as f64 / avg_spp).sqrt()).powi(2)).sqrt();
    eprintln!("interrupted mean {m:.5} ({avg_spp:.1} spp) vs reference {ref_mean:.5} ± {sigma:.5}");
    assert!(
        (m - ref_mean).abs() < 5.0 * sigma + 1e-3 * ref_mean,
        "interrupted mean {m} vs {ref_mean} ± {sigma}"
    );
}

#[test]
fn sigterm_also_stops_the_render_gracefully() {
    let (out, stats) = (tmp("term.pfm"), tmp("term.json"));
    let mut child = render_cmd(1_000_000, 5, &out, &stats).spawn().unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    signal(&child, "-TERM");
    let (status, took) = wait_for(&mut child, Duration::from_secs(20));
    let err = stderr_of(&mut child);
    assert!(status.success(), "{status}\n{err}");
    eprintln!("stopped {took:?} after SIGTERM");
    assert_eq!(json(&stats)["interrupted"], serde_json::json!(true));
    mean_luminance(&out);
}

#[test]
fn second_sigint_aborts_with_status_130() {
    // The stats path is a FIFO with no reader: after the first SIGINT the render stops, writes
    // the image and blocks opening the stats file, so the second SIGINT always finds it busy.
    let (out, stats) = (tmp("abort.pfm"), tmp("abort-fifo.json"));
    let _ = std::fs::remove_file(&stats);
    let _ = std::fs::remove_file(&out);
    let st = Command::new("mkfifo").arg(&stats).status().unwrap();
    assert!(st.success(), "mkfifo failed");
    let mut child = render_cmd(1_000_000, 7, &out, &stats).spawn().unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    signal(&child, "-INT");
    // Wait until the image is written (the first signal was handled gracefully).
    let t = Instant::now();
    while !out.exists() {
        assert!(t.elapsed() < Duration::from_secs(20), "no image after the first SIGINT");
        assert!(child.try_wait().unwrap().is_none(), "exited after the first SIGINT");
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(Duration::from_millis(200));
    signal(&child, "-INT");
    let (status, _) = wait_for(&mut child, Duration::from_secs(20));
    let err = stderr_of(&mut child);
    assert_eq!(status.code(), Some(130), "{status}\n{err}");
    assert!(err.contains("aborted"), "{err}");
    let _ = std::fs::remove_file(&stats);
}
