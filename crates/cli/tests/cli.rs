//! The `mlt` binary end to end: the built-in job (`mlt render` without a scene) and the
//! built-in scene, output formats by extension, the stats JSON, bit-for-bit determinism, and
//! bad input giving exit status 1 with a located message (never a panic, which would be status
//! 101). Most renders here are of the Cornell box (the scene the built-in one was before).

use crate::CORNELL;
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
fn a_scene_renders_with_stats() {
    let png = tmp("builtin.png");
    let stats = tmp("builtin.json");
    run_ok(&[
        "render",
        CORNELL,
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

/// `mlt render` without a scene: the built-in scene with Veach MLT into mlt.png in the working
/// directory (here for 1 s at 64×48 instead of the default 10 s at 320×240). On a loaded
/// machine the chains may not start within the second (a warning; the image is then the
/// bootstrap's estimate), so only the scene's warnings are ruled out.
#[test]
fn no_scene_renders_the_builtin_scene_with_mlt_into_mlt_png() {
    let work = fresh_dir("builtin-job");
    let out = mlt()
        .current_dir(&work)
        .args(["render", "--time", "1", "--resolution", "64x48", "--stats", "s.json"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let warnings: Vec<&str> = err
        .lines()
        .filter(|l| l.starts_with("warning:") && !l.contains("the Markov chains made no mutation"))
        .collect();
    assert!(warnings.is_empty(), "{err}");
    let img = render::film::io::read_image(work.join("mlt.png")).unwrap();
    assert_eq!((img.width, img.height), (64, 48));
    assert_eq!(img.count_nonfinite(), 0);
    assert!(img.mean_luminance() > 0.01, "mean {}", img.mean_luminance());
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(work.join("s.json")).unwrap()).unwrap();
    assert_eq!(json["integrator"], "mlt", "{json}");
    assert_eq!(json["scene"], "built-in door-ajar", "{json}");
    assert_eq!(json["resolution"], serde_json::json!([64, 48]), "{json}");
    let _ = std::fs::remove_dir_all(&work);
}

/// The built-in scene is scenes/builtin/scene.pbrt, loads without warnings, and names the
/// built-in job's integrator and film.
#[test]
fn the_builtin_scene_parses() {
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/builtin/scene.pbrt");
    let builtin = run_ok(&["info"]);
    let from_file = run_ok(&["info", file]);
    for info in [&builtin, &from_file] {
        for line in [
            "integrator:   mlt",
            "camera:       320x240",
            "warnings:     0",
            "0 infinite",
        ] {
            assert!(info.contains(line), "mlt info lacks \"{line}\": {info}");
        }
    }
    assert!(builtin.contains("scene:        built-in door-ajar"), "{builtin}");
    // The same scene: every line but its name and the load time.
    let rest = |s: &str| -> Vec<String> {
        s.lines()
            .filter(|l| !l.starts_with("scene:") && !l.starts_with("loaded in:"))
            .map(str::to_string)
            .collect()
    };
    assert_eq!(rest(&builtin), rest(&from_file));
}

#[test]
fn mlt_renders_with_its_stats_and_previews() {
    let out = tmp("mlt.pfm");
    let stats = tmp("mlt.json");
    run_ok(&[
        "render",
        CORNELL,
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
                CORNELL,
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
            CORNELL,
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

/// The Cornell box at 16×16, 1 spp, into `f`.
fn render_16x16(f: &Path) {
    run_ok(&[
        "render",
        CORNELL,
        "--spp",
        "1",
        "--resolution",
        "16x16",
        "-o",
        f.to_str().unwrap(),
        "-q",
    ]);
}

#[test]
fn every_output_format_and_diff() {
    let mut paths = Vec::new();
    for ext in ["exr", "pfm", "png"] {
        let f = tmp(&format!("fmt.{ext}"));
        render_16x16(&f);
        paths.push(f);
    }
    // The float formats hold the same image: diff reports zero error.
    let out = run_ok(&["diff", paths[0].to_str().unwrap(), paths[1].to_str().unwrap(), "--json"]);
    let json: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(json["rmse"].as_f64().unwrap(), 0.0, "{json}");
    // The text report has no Rust debug text (`Some((3, 0))`, `None`).
    let text = run_ok(&["diff", paths[0].to_str().unwrap(), paths[1].to_str().unwrap()]);
    assert!(text.contains("at block ("), "{text}");
    assert!(!text.contains("Some(") && !text.contains("None"), "{text}");
    let dark = tmp("dark.pfm");
    render::film::io::write_image(&dark, &render::film::image::Image::new(16, 16)).unwrap();
    let text = run_ok(&["diff", paths[0].to_str().unwrap(), dark.to_str().unwrap()]);
    assert!(text.contains("none of 4 compared"), "{text}");
    assert!(!text.contains("Some(") && !text.contains("None"), "{text}");
}

/// `mlt diff A B | head -0`: stdout closed before the report is written is not a panic (status
/// 101 with "failed printing to stdout: Broken pipe", as `println!` gave).
#[test]
fn diff_into_a_closed_pipe_is_not_a_panic() {
    let f = tmp("pipe.pfm");
    render_16x16(&f);
    for json in [false, true] {
        let mut cmd = mlt();
        cmd.args(["diff", f.to_str().unwrap(), f.to_str().unwrap()]);
        if json {
            cmd.arg("--json");
        }
        let mut child = cmd
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // Close the read end at once: the child is still reading its images.
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "status {:?}: {stderr}", out.status);
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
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

/// A folder of its own for one test (removed first).
fn fresh_dir(name: &str) -> PathBuf {
    let d = tmp(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A render that would take many minutes: an output error must come before it starts.
const LONG: [&str; 6] = ["render", CORNELL, "--spp", "100000", "--resolution", "256x256"];

/// [`expect_error`] for a [`LONG`] render: the error must come within a minute (the render
/// would take far longer), or the render has started and the check came too late.
fn expect_error_before_rendering(args: &[&str], must_contain: &[&str]) {
    use std::io::Read;
    let mut child = mlt()
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let t = std::time::Instant::now();
    let status = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break st;
        }
        if t.elapsed().as_secs() > 60 {
            let _ = child.kill();
            panic!("mlt {args:?} started rendering instead of refusing its outputs");
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    };
    let mut stderr = String::new();
    child.stderr.take().unwrap().read_to_string(&mut stderr).unwrap();
    assert_eq!(status.code(), Some(1), "mlt {args:?}: {status}, stderr {stderr}");
    for s in must_contain {
        assert!(stderr.contains(s), "mlt {args:?}: stderr lacks \"{s}\": {stderr}");
    }
}

#[test]
fn outputs_are_checked_before_the_render_starts() {
    let dir = fresh_dir("outputs-checked");
    let p = |n: &str| dir.join(n).to_str().unwrap().to_string();
    let ok_png = p("ok.png");
    let missing = p("no-such-folder/out.png");
    let not_a_folder = p("ok.png/out.png");
    let (sub, bmp, txt, pfm, same) = (p("sub.png"), p("x.bmp"), p("s.txt"), p("cp.pfm"), p("same.exr"));
    std::fs::write(&ok_png, b"").unwrap();
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        // A missing folder, for each kind of output.
        (vec!["-o", &missing], vec!["-o ", "no-such-folder", "does not exist"]),
        (
            vec!["--stats", "/no/such/folder/s.json"],
            vec!["--stats", "/no/such/folder", "does not exist"],
        ),
        (
            vec!["--checkpoint", "/no/such/folder/cp.exr"],
            vec!["--checkpoint", "does not exist"],
        ),
        // An unwritable folder, a file used as a folder, a directory as the output.
        (vec!["-o", "/proc/x.png"], vec!["/proc", "cannot write into the folder"]),
        (vec!["-o", &not_a_folder], vec!["ok.png", "not a folder"]),
        (
            vec!["-o", dir.to_str().unwrap()],
            vec!["-o", "expected .exr, .pfm or .png"],
        ),
        (vec!["-o", &sub], vec!["sub.png", "is a directory"]),
        // Unknown extensions, and two flags naming one file.
        (vec!["-o", &bmp], vec!["x.bmp", "\".bmp\""]),
        (vec!["--stats", &txt], vec!["--stats", ".json"]),
        (vec!["--checkpoint", &pfm], vec!["--checkpoint", ".exr"]),
        (
            vec!["-o", &same, "--checkpoint", &same],
            vec!["-o and --checkpoint name the same file"],
        ),
    ];
    std::fs::create_dir_all(dir.join("sub.png")).unwrap();
    for (extra, want) in cases {
        let mut args: Vec<&str> = LONG.to_vec();
        args.extend(&extra);
        if !extra.contains(&"-o") {
            args.extend(["-o", &ok_png]);
        }
        expect_error_before_rendering(&args, &want);
    }
    // A scene whose Film filename cannot be written: refused before the render too.
    let scene = dir.join("film-name.pbrt");
    std::fs::write(
        &scene,
        "Film \"image\" \"string filename\" \"/no/such/folder/film.exr\"\nSampler \"random\" \"integer pixelsamples\" 100000\nCamera \"perspective\"\nWorldBegin\nShape \"sphere\"\nWorldEnd\n",
    )
    .unwrap();
    expect_error_before_rendering(
        &["render", scene.to_str().unwrap(), "--resolution", "256x256", "-q"],
        &["Film \"filename\"", "/no/such/folder", "does not exist"],
    );
}

/// Waits (at most a minute) until `path` exists.
fn wait_for_file(path: &Path, child: &mut std::process::Child) {
    let t = std::time::Instant::now();
    while !path.exists() {
        if let Some(st) = child.try_wait().unwrap() {
            panic!("mlt exited ({st}) before writing {}", path.display());
        }
        assert!(t.elapsed().as_secs() < 60, "no {} after a minute", path.display());
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
}

/// Removes a folder that a render may be writing a preview into (retrying while a temporary
/// file appears in it).
fn remove_folder(dir: &Path) {
    for _ in 0..100 {
        if std::fs::remove_dir_all(dir).is_ok() || !dir.exists() {
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    panic!("cannot remove {}", dir.display());
}

/// A 1.5 s render in `work` that writes its output every 0.1 s (outputs still to be added).
fn previewing_render(work: &Path) -> Command {
    let mut c = mlt();
    c.current_dir(work).args([
        "render",
        CORNELL,
        "--resolution",
        "24x24",
        "--time",
        "1.5",
        "--preview-every",
        "0.1",
        "-q",
    ]);
    c
}

#[test]
fn an_output_folder_removed_during_the_render_is_rescued() {
    let work = fresh_dir("rescue");
    let (gone, kept) = (work.join("gone"), work.join("kept"));
    // The image and the statistics lose their folder; the checkpoint is written all the same.
    std::fs::create_dir_all(&gone).unwrap();
    std::fs::create_dir_all(&kept).unwrap();
    let mut child = previewing_render(&work)
        .args([
            "-o",
            "gone/out.pfm",
            "--stats",
            "gone/s.json",
            "--checkpoint",
            "kept/cp.exr",
        ])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // The first preview is written to the output: the render has started.
    wait_for_file(&gone.join("out.pfm"), &mut child);
    remove_folder(&gone);
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    let rescued = work.join("mlt-rescued-out.pfm");
    assert!(
        err.contains("writing the image to gone/out.pfm failed") && err.contains("/mlt-rescued-out.pfm instead"),
        "{err}"
    );
    let img = render::film::io::read_image(&rescued).unwrap();
    assert_eq!((img.width, img.height), (24, 24));
    assert!(img.mean_luminance() > 0.0);
    let stats: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(work.join("mlt-rescued-s.json")).unwrap()).unwrap();
    assert!(
        stats["output"].as_str().unwrap().ends_with("/mlt-rescued-out.pfm"),
        "the statistics name the file written: {stats}"
    );
    assert!(err.contains("mlt-rescued-s.json"), "{err}");
    let cp = render::film::partial::read_partial(kept.join("cp.exr")).unwrap();
    assert_eq!(cp.header.stats.spp, stats["spp"].as_u64().unwrap());

    // The other way round: the checkpoint loses its folder, the image is written.
    std::fs::create_dir_all(&gone).unwrap();
    let mut child = previewing_render(&work)
        .args(["-o", "kept/out.pfm", "--checkpoint", "gone/cp.exr"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    wait_for_file(&kept.join("out.pfm"), &mut child);
    remove_folder(&gone);
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("writing the checkpoint to gone/cp.exr failed") && err.contains("mlt-rescued-cp.exr"),
        "{err}"
    );
    let cp = render::film::partial::read_partial(work.join("mlt-rescued-cp.exr")).unwrap();
    assert!(cp.header.stats.spp > 0);
    let img = render::film::io::read_image(kept.join("out.pfm")).unwrap();
    assert_eq!((img.width, img.height), (24, 24));
    let _ = std::fs::remove_dir_all(&work);
}

#[test]
fn threads_are_bounded_and_flags_are_blamed_for_their_own_mistakes() {
    expect_error(
        &["render", "--threads", "100000", "--resolution", "8x8", "-q"],
        &["--threads 100000", "per core", "at most"],
    );
    expect_error(&["render", "--threads", "0", "-q"], &["--threads 0", "at least 1"]);
    // A too-large --resolution is the flag's fault, not the scene's Film line's.
    let scene = tmp("film-line.pbrt");
    std::fs::write(
        &scene,
        "Film \"image\" \"integer xresolution\" 8 \"integer yresolution\" 8\nCamera \"perspective\"\nWorldBegin\nWorldEnd\n",
    )
    .unwrap();
    let out = mlt()
        .args(["render", scene.to_str().unwrap(), "--resolution", "60000x60000", "-q"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(
        err.contains("--resolution") && err.contains("more than the limit") && !err.contains("film-line.pbrt"),
        "{err}"
    );
    expect_error(
        &["render", "--integrator", "pathh", "-q"],
        &["pathh", "path, bdpt, mlt, pssmlt, mmlt"],
    );
}

#[test]
fn help_describes_every_command_and_lists_the_integrators() {
    let top = run_ok(&["--help"]);
    for word in ["render", "diff", "compare", "merge", "info", "tutorial"] {
        assert!(top.contains(word), "mlt --help lacks {word}: {top}");
    }
    let about = top.lines().next().unwrap();
    assert!(about.contains("compare") && about.contains("merge"), "{about}");
    let render = run_ok(&["render", "-h"]);
    for name in [
        "path",
        "bdpt",
        "mlt",
        "pssmlt",
        "mmlt",
        "--no-warnings",
        "built-in scene",
        "10 s",
    ] {
        assert!(render.contains(name), "mlt render -h lacks {name}: {render}");
    }
}

#[test]
fn time_with_spp_ends_at_whichever_comes_first_and_mutations_name_the_only_ones_that_run() {
    // --time with --spp: whichever comes first (here the 4 samples per pixel), no warning.
    let time_stats = tmp("time-spp.json");
    let out = mlt()
        .args([
            "render",
            CORNELL,
            "--resolution",
            "8x8",
            "--time",
            "30",
            "--spp",
            "4",
            "-q",
            "-o",
        ])
        .arg(tmp("time-spp.pfm"))
        .arg("--stats")
        .arg(&time_stats)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(!err.contains("ignored"), "{err}");
    let st: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&time_stats).unwrap()).unwrap();
    assert_eq!(st["spp"], serde_json::json!(4), "{st}");
    // Naming one mutation runs only that one, and the summary says so.
    let stats = tmp("only-bidir.json");
    let out = mlt()
        .args([
            "render",
            CORNELL,
            "--integrator",
            "mlt",
            "--resolution",
            "16x16",
            "--mpp",
            "4",
        ])
        .args([
            "--bootstrap",
            "1000",
            "--chains",
            "4",
            "--mutations",
            "bidirectional=1",
            "-o",
        ])
        .arg(tmp("only-bidir.pfm"))
        .arg("--stats")
        .arg(&stats)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("mutation weights: bidirectional 1, lens_subpath 0, lens_perturbation 0"),
        "{err}"
    );
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    let m = &json["mlt"];
    assert_eq!(m["mutation_weights"]["bidirectional"], serde_json::json!(1.0), "{m}");
    assert_eq!(
        m["mutation_weights"]["lens_perturbation"],
        serde_json::json!(0.0),
        "{m}"
    );
    for name in [
        "lens_subpath",
        "lens_perturbation",
        "caustic_perturbation",
        "multi_chain_perturbation",
    ] {
        assert_eq!(m["mutations"][name]["proposed"], serde_json::json!(0), "{name}: {m}");
    }
    assert!(m["mutations"]["bidirectional"]["proposed"].as_u64().unwrap() > 0, "{m}");
    // Naming only perturbations leaves the bidirectional mutation at 0: an error that says so.
    expect_error(
        &[
            "render",
            "--integrator",
            "mlt",
            "--resolution",
            "8x8",
            "--mutations",
            "lens_perturbation=1",
            "-q",
        ],
        &["bidirectional", "weight 0", "add bidirectional="],
    );
}

/// Direct light from a large area light on a matte floor: BDPT converges at once (forecast
/// relMSE ~4e-5 at 16×16 in 3 s, 250 times below the threshold; no light above τ).
const EASY_LIGHT: &str = r#"# Direct light from a large area light on a matte floor: BDPT converges in a fraction of a second.
LookAt 0 -3 2  0 0 0  0 0 1
Camera "perspective" "float fov" [ 40 ]
Film "image" "integer xresolution" [ 16 ] "integer yresolution" [ 16 ]
Integrator "bdpt" "integer maxdepth" [ 2 ]
WorldBegin
AttributeBegin
  AreaLightSource "diffuse" "rgb L" [ 2 2 2 ]
  Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point P" [ -2 -2 3  -2 2 3  2 2 3  2 -2 3 ]
AttributeEnd
Material "matte" "rgb Kd" [ 0.5 0.5 0.5 ]
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point P" [ -4 -4 0  4 -4 0  4 4 0  -4 4 0 ]
WorldEnd
"#;

/// A closed room lit through a 4 cm hole in its ceiling: BDPT's forecast relMSE is ~0.1 at
/// 16×16 in 3 s (ten times the threshold) and a third of the pilot's light is above τ.
const LIGHT_THROUGH_A_HOLE: &str = r#"# A closed room lit only through a 4 cm hole in its ceiling by a light above it: the camera
# sees walls lit by light that has entered through the hole and bounced (L D D E and longer).
LookAt 0 -0.9 0.5  0 1 0.5  0 0 1
Camera "perspective" "float fov" [ 70 ]
Film "image" "integer xresolution" [ 16 ] "integer yresolution" [ 16 ]
Integrator "bdpt" "integer maxdepth" [ 5 ]
WorldBegin
AttributeBegin
  AreaLightSource "diffuse" "rgb L" [ 50 50 50 ]
  Shape "trianglemesh" "integer indices" [ 0 2 1 0 3 2 ] "point P" [ -1 -1 1.5  1 -1 1.5  1 1 1.5  -1 1 1.5 ]
AttributeEnd
Material "matte" "rgb Kd" [ 0.7 0.7 0.7 ]
# Floor, walls
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point P" [ -1 -1 0  1 -1 0  1 1 0  -1 1 0 ]
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point P" [ -1 -1 0  -1 1 0  -1 1 1  -1 -1 1 ]
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point P" [ 1 -1 0  1 1 0  1 1 1  1 -1 1 ]
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point P" [ -1 1 0  1 1 0  1 1 1  -1 1 1 ]
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point P" [ -1 -1 0  1 -1 0  1 -1 1  -1 -1 1 ]
# Ceiling at z = 1 with a hole |x|,|y| < 0.02 at its centre (four quads around it)
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point P" [ -1 -1 1  1 -1 1  1 -0.02 1  -1 -0.02 1 ]
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point P" [ -1 0.02 1  1 0.02 1  1 1 1  -1 1 1 ]
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point P" [ -1 -0.02 1  -0.02 -0.02 1  -0.02 0.02 1  -1 0.02 1 ]
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point P" [ 0.02 -0.02 1  1 -0.02 1  1 0.02 1  0.02 0.02 1 ]
WorldEnd
"#;

/// `--selective auto`, the default with `--time`: the BDPT pilot's forecast is in the stats and
/// decides the mode (selective MLT where BDPT converges, the chains over the whole image where
/// the light comes through a small hole; the margins are ten times or more, so a machine
/// several times slower or faster chooses the same); `off`, `--two-stage` and a threshold K
/// are obeyed without a pilot; without `--time` nothing is forecast (the mode stays two-stage).
/// A scene with glass and a light whose glints would be islands (class scene (c)) gets the
/// chains over the whole image whatever the pilot forecasts.
#[test]
fn mlt_chooses_its_mode_from_a_bdpt_forecast_with_a_time_budget() {
    let scenes = [("easy", EASY_LIGHT), ("hole", LIGHT_THROUGH_A_HOLE)].map(|(name, text)| {
        let path = tmp(&format!("mode-{name}.pbrt"));
        std::fs::write(&path, text).unwrap();
        path
    });
    let [easy, hole] = scenes.each_ref().map(|p| p.to_str().unwrap());
    let mode_of = |scene: &str, extra: &[&str]| -> serde_json::Value {
        let stats = tmp(&format!("mode{}.json", extra.join("_").replace(['-', '='], "")));
        let out = tmp("mode.pfm");
        let mut args = vec![
            "render",
            scene,
            "--integrator",
            "mlt",
            "--resolution",
            "16x16",
            "--threads",
            "2",
            "-q",
            "-o",
            out.to_str().unwrap(),
            "--stats",
            stats.to_str().unwrap(),
        ];
        args.extend(extra);
        run_ok(&args);
        let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        json["mlt"].clone()
    };
    let mode = |extra: &[&str]| mode_of(easy, extra);
    let auto = mode(&["--time", "3"]);
    let forecast = &auto["bdpt_forecast"];
    assert_eq!(auto["mode"], "selective", "{auto}");
    assert_eq!(forecast["chose_selective"], true, "{forecast}");
    let rel_mse = forecast["rel_mse"].as_f64().unwrap();
    assert!(rel_mse > 0.0 && rel_mse <= 0.01, "{forecast}");
    assert!(forecast["pilot_spp"].as_u64().unwrap() >= 1, "{forecast}");
    assert!(forecast["pilot_seconds"].as_f64().unwrap() < 0.1 * 3.0, "{forecast}");
    assert!(auto["selective_tau"].is_number(), "{auto}");
    // Light through a hole: BDPT's forecast is poor, the chains go over the whole image.
    let hard = mode_of(hole, &["--time", "3"]);
    let forecast = &hard["bdpt_forecast"];
    assert_eq!(hard["mode"], "two-stage", "{hard}");
    assert_eq!(forecast["chose_selective"], false, "{forecast}");
    assert!(forecast["rel_mse"].as_f64().unwrap() > 0.01, "{forecast}");
    assert_eq!(auto["bdpt_forecast"]["glint_lights"], false, "{auto}");
    // Class scene (c), a 4 mm light through glass: its glints are sub-pixel islands the
    // pilot does not see (BDPT makes them by s = 0 alone), and selective MLT's chains seeded
    // on them stand still; the scene's light and glass choose the chains over the whole image
    // whatever the pilot saw.
    let tiny = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/caustics/tiny-area.pbrt");
    let glints = mode_of(tiny, &["--time", "3"]);
    assert_eq!(glints["bdpt_forecast"]["glint_lights"], true, "{glints}");
    assert_eq!(glints["mode"], "two-stage", "{glints}");
    for (extra, want) in [
        (&["--time", "3", "--selective", "auto"][..], "selective"),
        (&["--time", "1", "--selective", "off"][..], "two-stage"),
        (&["--time", "1", "--two-stage"][..], "two-stage"),
        (&["--time", "1", "--two-stage=false"][..], "plain"),
        (&["--time", "1", "--selective", "2"][..], "selective"),
        (&["--mpp", "1"][..], "two-stage"),
    ] {
        let m = mode(extra);
        assert_eq!(m["mode"], want, "{extra:?}: {m}");
        let forecast_expected = extra.contains(&"auto");
        assert_eq!(!m["bdpt_forecast"].is_null(), forecast_expected, "{extra:?}: {m}");
    }
    // A value that is none of these is a usage error (clap's status 2).
    let out = mlt()
        .args([
            "render",
            CORNELL,
            "--integrator",
            "mlt",
            "--selective",
            "sometimes",
            "-q",
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("expected auto, off or a number"), "{stderr}");
}

/// `--selective` says what it cannot do yet, before rendering: grid media, a threshold that is not
/// positive, no Monte Carlo pass to hand the other paths to.
#[test]
fn selective_mlt_refuses_what_it_cannot_do_yet() {
    let fog = tmp("fog.pbrt");
    std::fs::write(
        &fog,
        "MakeNamedMedium \"haze\" \"string type\" \"homogeneous\"\n\
         MakeNamedMedium \"fog\" \"string type\" \"heterogeneous\" \"integer nx\" 1 \"integer ny\" 1 \"integer nz\" 1 \"float density\" [1]\nMediumInterface \"\" \"fog\"\n\
         Camera \"perspective\"\nWorldBegin\nLightSource \"point\" \"rgb I\" [ 1 1 1 ]\nWorldEnd\n",
    )
    .unwrap();
    let common = ["--integrator", "mlt", "--mpp", "1", "--resolution", "8x8", "-q"];
    let with = |scene: &str, extra: &[&str]| -> Vec<String> {
        let mut v: Vec<String> = ["render", scene].iter().map(|s| s.to_string()).collect();
        v.extend(common.iter().chain(extra).map(|s| s.to_string()));
        v
    };
    let run = |args: Vec<String>, must: &[&str]| {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        expect_error(&args, must);
    };
    run(
        with(fog.to_str().unwrap(), &["--selective", "1"]),
        // The grid's MakeNamedMedium (line 2), not the first one.
        &["fog.pbrt:2:1: ", "--selective", "grid"],
    );
    run(with(CORNELL, &["--selective", "0"]), &["--selective", "> 0"]);
    run(
        with(CORNELL, &["--selective", "1", "--direct-spp", "0"]),
        &["--selective", "--direct-spp"],
    );
}
