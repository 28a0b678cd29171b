//! The malformed-scene catalogue: every kind of broken scene we could think of, each run
//! through the `mlt` binary, must fail with exit status 1 and a message naming the place
//! (`file:line:column`, or the path of the missing or broken file) — never a panic (101), a
//! hang or an out-of-memory. The second half: degenerate but well-formed scenes (zero-area
//! triangles, zero-length normals, zero-power lights, no lights) render a finite image with a
//! warning.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

/// A minimal valid frame around a world block: camera, small film, one light.
fn scene(world: &str) -> String {
    format!(
        "LookAt 0 0 -5 0 0 0 0 1 0\nCamera \"perspective\" \"float fov\" 45\n\
         Film \"image\" \"integer xresolution\" 8 \"integer yresolution\" 8\n\
         WorldBegin\nLightSource \"point\" \"point from\" [ 0 0 -3 ] \"rgb I\" [ 10 10 10 ]\n{world}\nWorldEnd\n"
    )
}

/// [`scene`] around raw bytes (which need not be UTF-8).
fn scene_bytes(world: &[u8]) -> Vec<u8> {
    let s = scene("@");
    let (a, b) = s.split_once('@').unwrap();
    [a.as_bytes(), world, b.as_bytes()].concat()
}

/// Line 6 is the first line of `world` in [`scene`].
const W: u32 = 6;

struct Case {
    name: &'static str,
    /// The main scene file's bytes.
    main: Vec<u8>,
    /// Other files in the scene directory.
    files: Vec<(&'static str, Vec<u8>)>,
    /// What the error message must contain (`{dir}` is replaced by the scene directory).
    expect: Vec<String>,
}

fn case(name: &'static str, main: impl Into<Vec<u8>>, expect: &[&str]) -> Case {
    Case {
        name,
        main: main.into(),
        files: Vec::new(),
        expect: expect.iter().map(|s| s.to_string()).collect(),
    }
}

fn at(line: u32, col: u32) -> String {
    format!("scene.pbrt:{line}:{col}: ")
}

fn ply_header(vertices: u64, faces: u64) -> String {
    format!(
        "ply\nformat binary_little_endian 1.0\nelement vertex {vertices}\nproperty float x\nproperty float y\n\
         property float z\nelement face {faces}\nproperty list uchar int vertex_indices\nend_header\n"
    )
}

fn ply_triangle(indices: [i32; 3]) -> Vec<u8> {
    let mut b = ply_header(3, 1).into_bytes();
    for v in [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b.push(3);
    for i in indices {
        b.extend_from_slice(&i.to_le_bytes());
    }
    b
}

fn catalogue() -> Vec<Case> {
    let sphere = "Shape \"sphere\"";
    let mut v = vec![
        // --- Lexical.
        case("empty parameter array never closed (truncated file)", scene("Shape \"sphere\" \"float radius\" [ 1").split("\nWorldEnd").next().unwrap(), &["scene.pbrt:6:31: ", "unterminated array"]),
        case("truncated in the middle of a directive", "WorldBegin\nShape", &["scene.pbrt:", "end of the file"]),
        case("truncated after a parameter name", "WorldBegin\nShape \"sphere\" \"float radius\"", &["scene.pbrt:", "end of the file"]),
        case("unterminated string", scene("Shape \"sphere"), &[&at(W, 7), "unterminated string"]),
        case("unterminated string at end of file", "WorldBegin\nShape \"sph", &["scene.pbrt:2:7: ", "unterminated string"]),
        case("unknown escape in a string", scene("Shape \"sp\\qhere\""), &[&at(W, 10), "escape"]),
        case("non-UTF-8 bytes in a string", scene_bytes(b"Shape \"sph\xff\xfeere\""), &[&at(W, 7), "UTF-8"]),
        case("non-UTF-8 bytes in a bare word", scene_bytes(b"Sha\xc3\x28pe \"sphere\""), &[&at(W, 1), "UTF-8"]),
        case("NUL bytes", scene_bytes(b"Shape \x00\x00 \"sphere\""), &[&at(W, 7)]),
        case("number with letters", scene("Translate 1 2 3x"), &[&at(W, 15), "invalid number"]),
        case("number out of range (1e999)", scene("Translate 1 2 1e999"), &[&at(W, 15), "invalid number"]),
        case("nan as a number", scene("Shape \"sphere\" \"float radius\" nan"), &[&at(W, 31), "nan"]),
        case("inf in an array", scene("Shape \"sphere\" \"float radius\" [ inf ]"), &[&at(W, 33)]),
        case("lone closing bracket", scene("] Shape \"sphere\""), &[&at(W, 1)]),
        // --- Directives and blocks.
        case("Shape before WorldBegin", format!("{sphere}\nWorldBegin\n"), &["scene.pbrt:1:1: ", "WorldBegin"]),
        case("typo'd directive", scene("AreaLightSourc \"diffuse\" \"rgb L\" [ 1 1 1 ]\nShape \"sphere\""), &[&at(W, 1), "unknown directive 'AreaLightSourc'", "did you mean 'AreaLightSource'?"]),
        case("unknown directive far from any known one", scene("Frobnicate 1 2 3"), &[&at(W, 1), "unknown directive 'Frobnicate'", "nearest known directive"]),
        case("empty file", "", &["scene.pbrt:1:1: ", "the scene is empty"]),
        case("only comments", "# nothing here\n\n", &["scene.pbrt:", "the scene is empty"]),
        case("no WorldBegin", "LookAt 0 0 -5 0 0 0 0 1 0\nCamera \"perspective\"\n", &["scene.pbrt:3:1: ", "no WorldBegin"]),
        case("AttributeEnd without AttributeBegin", scene("AttributeEnd"), &[&at(W, 1), "AttributeEnd"]),
        case("mismatched block end", scene("AttributeBegin\nTransformEnd"), &[&at(W + 1, 1)]),
        case("second WorldBegin", scene("WorldBegin"), &[&at(W, 1), "WorldBegin"]),
        case("Transform with too few numbers", scene("Transform [ 1 0 0 ]"), &[&at(W, 19)]),
        case("Translate with a string", scene("Translate 1 \"two\" 3"), &[&at(W, 13), "number"]),
        case("singular transform", scene("Scale 0 0 0\nShape \"sphere\""), &[&at(W + 1, 1), "transform"]),
        case("ObjectInstance of an undefined object", scene("ObjectInstance \"ghost\""), &[&at(W, 1), "ghost"]),
        case("nested ObjectBegin", scene("ObjectBegin \"a\"\nObjectBegin \"b\""), &[&at(W + 1, 1)]),
        // --- Parameters.
        case("unknown parameter type", scene("Shape \"sphere\" \"floaty radius\" 1"), &[&at(W, 16), "floaty"]),
        case("parameter declaration without a name", scene("Shape \"sphere\" \"float\" 1"), &[&at(W, 16)]),
        case("wrong value type: string for float", scene("Shape \"sphere\" \"float radius\" \"big\""), &[&at(W, 16), "radius"]),
        case("wrong value type: number for string", scene("Material \"matte\" \"string type\" 3"), &[&at(W, 18), "string"]),
        case("mixed numbers and strings", scene("Shape \"sphere\" \"float radius\" [ 1 \"a\" ]"), &[&at(W, 35), "mixed"]),
        case("parameter declared with the wrong type", scene("Shape \"sphere\" \"string radius\" \"1\""), &[&at(W, 16), "radius"]),
        case("two values for a single float", scene("Shape \"sphere\" \"float radius\" [ 1 2 ]"), &[&at(W, 16), "radius"]),
        case("bad bool value", scene("AreaLightSource \"diffuse\" \"bool twosided\" \"maybe\"\nShape \"sphere\""), &[&at(W, 27), "maybe"]),
        case("point array not a multiple of 3", scene("Shape \"trianglemesh\" \"integer indices\" [ 0 1 2 ] \"point P\" [ 0 0 0 1 0 0 0 1 ]"), &[&at(W, 50), "P"]),
        case("rgb with 2 values", scene("Material \"matte\" \"rgb Kd\" [ 0.5 0.5 ]"), &[&at(W, 18), "Kd"]),
        case("texture parameter with two names", scene("Material \"matte\" \"texture Kd\" [ \"a\" \"b\" ]"), &[&at(W, 18)]),
        // --- Meshes.
        case("indices not a multiple of 3", scene("Shape \"trianglemesh\" \"integer indices\" [ 0 1 2 0 ] \"point P\" [ 0 0 0 1 0 0 0 1 0 ]"), &[&at(W, 1), "multiple of 3"]),
        case("index out of range", scene("Shape \"trianglemesh\" \"integer indices\" [ 0 1 3 ] \"point P\" [ 0 0 0 1 0 0 0 1 0 ]"), &[&at(W, 1), "out of range"]),
        case("negative index", scene("Shape \"trianglemesh\" \"integer indices\" [ 0 -1 2 ] \"point P\" [ 0 0 0 1 0 0 0 1 0 ]"), &[&at(W, 1), "out of range"]),
        case("index beyond 32 bits", scene("Shape \"trianglemesh\" \"integer indices\" [ 0 1 4294967298 ] \"point P\" [ 0 0 0 1 0 0 0 1 0 ]"), &[&at(W, 1), "out of range"]),
        case("trianglemesh without P", scene("Shape \"trianglemesh\" \"integer indices\" [ 0 1 2 ]"), &[&at(W, 1), "P"]),
        case("normals count differs from points", scene("Shape \"trianglemesh\" \"point P\" [ 0 0 0 1 0 0 0 1 0 ] \"normal N\" [ 0 0 1 ]"), &[&at(W, 1), "N"]),
        case("too few uvs", scene("Shape \"trianglemesh\" \"point P\" [ 0 0 0 1 0 0 0 1 0 ] \"float uv\" [ 0 0 ]"), &[&at(W, 1), "uv"]),
        case("odd-length float uv", scene("Shape \"trianglemesh\" \"point P\" [ 0 0 0 1 0 0 0 1 0 ] \"float uv\" [ 0 0 1 0 1 ]"), &[&at(W, 54), "uv"]),
        case("plymesh without filename", scene("Shape \"plymesh\""), &[&at(W, 1), "filename"]),
        case("missing PLY file", scene("Shape \"plymesh\" \"string filename\" \"missing.ply\""), &[&at(W, 1), "missing.ply"]),
        // --- Shapes and lights with impossible values.
        case("negative sphere radius", scene("Shape \"sphere\" \"float radius\" -1"), &[&at(W, 1), "radius"]),
        case("negative disk radius", scene("Shape \"disk\" \"float radius\" -2"), &[&at(W, 1), "radius"]),
        case("disk inner radius beyond the radius", scene("Shape \"disk\" \"float radius\" 1 \"float innerradius\" 2"), &[&at(W, 1), "radius"]),
        case("negative emission", scene("AreaLightSource \"diffuse\" \"rgb L\" [ -1 1 1 ]\nShape \"sphere\""), &[&at(W, 1), "negative"]),
        case("emission overflowing single precision", scene("LightSource \"point\" \"rgb I\" [ 1e39 1 1 ]"), &[&at(W, 1), "finite"]),
        case("spot light pointing nowhere", scene("LightSource \"spot\" \"point from\" [ 1 1 1 ] \"point to\" [ 1 1 1 ]"), &[&at(W, 1), "spot"]),
        case("unknown light type", scene("LightSource \"laser\""), &[&at(W, 1), "laser"]),
        case("unknown shape type", scene("Shape \"blob\""), &[&at(W, 1), "blob"]),
        // --- Materials and textures.
        case("undefined named material", scene("NamedMaterial \"nope\""), &[&at(W, 1), "nope"]),
        case("unknown material type", scene("Material \"velvet\"\nShape \"sphere\""), &[&at(W, 1), "velvet"]),
        case("MakeNamedMaterial without a type", scene("MakeNamedMaterial \"m\" \"rgb Kd\" [ 1 1 1 ]"), &[&at(W, 1), "type"]),
        case("mix of an undefined material", scene("Material \"mix\" \"string namedmaterial1\" \"a\" \"string namedmaterial2\" \"b\""), &[&at(W, 1), "\"a\""]),
        case("undefined texture", scene("Material \"matte\" \"texture Kd\" \"nope\"\nShape \"sphere\""), &[&at(W, 18), "nope"]),
        case("undefined texture in a texture", scene("Texture \"t\" \"spectrum\" \"scale\" \"texture tex1\" \"nope\"\nMaterial \"matte\" \"texture Kd\" \"t\"\nShape \"sphere\""), &[&at(W, 32), "nope"]),
        case("unknown texture type", scene("Texture \"t\" \"vector\" \"constant\""), &[&at(W, 13), "vector"]),
        case("unknown texture class", scene("Texture \"t\" \"spectrum\" \"plaid\""), &[&at(W, 1), "plaid"]),
        case("missing texture image", scene("Texture \"t\" \"spectrum\" \"imagemap\" \"string filename\" \"nope.png\"\nMaterial \"matte\" \"texture Kd\" \"t\"\nShape \"sphere\""), &["nope.png"]),
        case("missing environment map", scene("LightSource \"infinite\" \"string mapname\" \"sky.exr\""), &[&at(W, 1), "sky.exr"]),
        // --- Film, sampler, camera, integrator.
        case("absurd resolution", "Film \"image\" \"integer xresolution\" 1000000 \"integer yresolution\" 1000000\nWorldBegin\n", &["scene.pbrt:1:1: ", "resolution"]),
        case("resolution within the per-side limit but too many pixels", "Film \"image\" \"integer xresolution\" 60000 \"integer yresolution\" 60000\nWorldBegin\n", &["scene.pbrt:1:1: ", "pixels"]),
        case("zero resolution", "Film \"image\" \"integer xresolution\" 0\nWorldBegin\n", &["scene.pbrt:1:"]),
        case("negative resolution", "Film \"image\" \"integer yresolution\" -4\nWorldBegin\n", &["scene.pbrt:1:"]),
        case("absurd pixel samples", "Sampler \"halton\" \"integer pixelsamples\" 1000000000000\nWorldBegin\n", &["scene.pbrt:1:", "samples"]),
        case("absurd stratified samples", "Sampler \"stratified\" \"integer xsamples\" 100000 \"integer ysamples\" 100000\nWorldBegin\n", &["scene.pbrt:1:", "samples"]),
        case("negative maxdepth", "Integrator \"path\" \"integer maxdepth\" -1\nWorldBegin\n", &["scene.pbrt:1:1: ", "maxdepth"]),
        case("unknown integrator", "Integrator \"photonmap\"\nWorldBegin\n", &["scene.pbrt:1:1: ", "photonmap"]),
        case("fov out of range", "Camera \"perspective\" \"float fov\" 200\nWorldBegin\n", &["scene.pbrt:1:1: ", "fov"]),
        // --- Includes.
        case("missing include", scene("Include \"nope.pbrt\""), &[&at(W, 9), "nope.pbrt"]),
        case("include of itself", scene("Include \"scene.pbrt\""), &[&at(W, 9), "loop"]),
        case("include of a directory", scene("Include \".\""), &[&at(W, 9), "not a regular file"]),
        case("include of a device", scene("Include \"/dev/zero\""), &[&at(W, 9), "/dev/zero", "not a regular file"]),
    ];
    let mut with_files = |name, main: String, files: Vec<(&'static str, Vec<u8>)>, expect: &[&str]| {
        let mut c = case(name, main, expect);
        c.files = files;
        v.push(c);
    };
    with_files(
        "include loop through two files",
        scene("Include \"a.pbrt\""),
        vec![
            ("a.pbrt", b"\n\nInclude \"b.pbrt\"\n".to_vec()),
            ("b.pbrt", b"Include \"a.pbrt\"\n".to_vec()),
        ],
        &["b.pbrt:1:9: ", "loop"],
    );
    with_files(
        "error inside an included file names that file",
        scene("Include \"inc.pbrt\""),
        vec![(
            "inc.pbrt",
            b"AttributeBegin\nShape \"sphere\" \"float radius\" [ 1\n".to_vec(),
        )],
        &["inc.pbrt:2:31: "],
    );
    with_files(
        "PLY index out of range",
        scene("Shape \"plymesh\" \"string filename\" \"m.ply\""),
        vec![("m.ply", ply_triangle([0, 1, 7]))],
        &[&at(W, 1), "m.ply", "out of range"],
    );
    with_files(
        "PLY negative index",
        scene("Shape \"plymesh\" \"string filename\" \"m.ply\""),
        vec![("m.ply", ply_triangle([0, -1, 2]))],
        &[&at(W, 1), "m.ply"],
    );
    let full = ply_triangle([0, 1, 2]);
    with_files(
        "truncated PLY",
        scene("Shape \"plymesh\" \"string filename\" \"m.ply\""),
        vec![("m.ply", full[..full.len() - 5].to_vec())],
        &[&at(W, 1), "m.ply", "truncated"],
    );
    with_files(
        "PLY with an absurd vertex count",
        scene("Shape \"plymesh\" \"string filename\" \"m.ply\""),
        vec![("m.ply", [ply_header(4_000_000_000, 1).as_bytes(), &[0u8; 64]].concat())],
        &[&at(W, 1), "m.ply", "4000000000"],
    );
    with_files(
        "PLY with an absurd face count",
        scene("Shape \"plymesh\" \"string filename\" \"m.ply\""),
        vec![("m.ply", [ply_header(3, u64::MAX).as_bytes(), &[0u8; 64]].concat())],
        &[&at(W, 1), "m.ply"],
    );
    with_files(
        "PLY with a bad header",
        scene("Shape \"plymesh\" \"string filename\" \"m.ply\""),
        vec![(
            "m.ply",
            b"ply\nformat ascii 1.0\nelement vertex three\nend_header\n".to_vec(),
        )],
        &[&at(W, 1), "m.ply", "header"],
    );
    with_files(
        "not a PLY file",
        scene("Shape \"plymesh\" \"string filename\" \"m.ply\""),
        vec![("m.ply", b"solid cube\nfacet normal 0 0 1\n".to_vec())],
        &[&at(W, 1), "m.ply"],
    );
    with_files(
        "corrupt texture image",
        scene("Texture \"t\" \"spectrum\" \"imagemap\" \"string filename\" \"t.png\"\nMaterial \"matte\" \"texture Kd\" \"t\"\nShape \"sphere\""),
        vec![("t.png", b"\x89PNG\r\n\x1a\nnot really".to_vec())],
        &["t.png"],
    );
    with_files(
        "corrupt environment map",
        scene("LightSource \"infinite\" \"string mapname\" \"sky.pfm\""),
        vec![("sky.pfm", b"PF\n4 4\n-1\n\x00\x00".to_vec())],
        &[&at(W, 1), "sky.pfm"],
    );
    v
}

fn dir_for(name: &str) -> PathBuf {
    let slug: String = name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
        .collect();
    let d = std::env::temp_dir()
        .join(format!("mlt-malformed-{}", std::process::id()))
        .join(slug);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(dir: &Path, extra: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mlt"))
        .arg("render")
        .arg(dir.join("scene.pbrt"))
        .arg("-o")
        .arg(dir.join("out.pfm"))
        .args(["--spp", "1", "--threads", "1"])
        .args(extra)
        .stdin(Stdio::null())
        .output()
        .unwrap()
}

#[test]
fn every_malformed_scene_fails_with_a_located_error() {
    let mut failures = Vec::new();
    let cases = catalogue();
    for c in &cases {
        let dir = dir_for(c.name);
        std::fs::write(dir.join("scene.pbrt"), &c.main).unwrap();
        for (n, b) in &c.files {
            std::fs::write(dir.join(n), b).unwrap();
        }
        let out = run(&dir, &[]);
        let err = String::from_utf8_lossy(&out.stderr).into_owned();
        let code = out.status.code();
        let missing: Vec<&String> = c.expect.iter().filter(|e| !err.contains(e.as_str())).collect();
        if code != Some(1) || !missing.is_empty() {
            failures.push(format!(
                "{}: exit {code:?}, missing {missing:?} in:\n    {}",
                c.name,
                err.trim().replace('\n', "\n    ")
            ));
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
    eprintln!("{} malformed scenes checked", cases.len());
    assert!(
        failures.is_empty(),
        "{} of {} cases wrong:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

/// A degenerate but well-formed scene renders: exit 0, a warning containing `warning`, and an
/// image without NaN or infinity (and without NaN samples).
fn renders_with_warning(name: &str, text: &str, warning: &str) -> render::film::image::Image {
    let dir = dir_for(name);
    std::fs::write(dir.join("scene.pbrt"), text).unwrap();
    let stats = dir.join("stats.json");
    let out = run(&dir, &["--integrator", "bdpt", "--stats", stats.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{name}: {}\n{err}", out.status);
    assert!(err.contains(warning), "{name}: no warning \"{warning}\" in:\n{err}");
    let img = render::film::io::read_image(dir.join("out.pfm")).unwrap();
    assert_eq!(img.count_nonfinite(), 0, "{name}: non-finite pixels");
    let st: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    assert_eq!(st["nan_or_inf_samples"], serde_json::json!(0), "{name}: {st}");
    img
}

#[test]
fn degenerate_scenes_render_finite_images_with_warnings() {
    let quad = "Shape \"trianglemesh\" \"integer indices\" [ 0 1 2 0 2 3 ] \"point P\" [ -1 -1 0 1 -1 0 1 1 0 -1 1 0 ]";
    let img = renders_with_warning(
        "zero-area triangles",
        &scene(&format!(
            "{quad}\nShape \"trianglemesh\" \"integer indices\" [ 0 1 2 0 0 0 ] \"point P\" [ 0 0 0 1 1 1 2 2 2 ]"
        )),
        "degenerate (zero-area) triangles skipped",
    );
    assert!(img.mean_luminance() > 0.0, "the valid quad is lit");
    renders_with_warning(
        "zero-length normals",
        &scene(&format!("{quad} \"normal N\" [ 0 0 0 0 0 -1 0 0 0 0 0 -1 ]")),
        "zero-length normals",
    );
    renders_with_warning(
        "zero-radius sphere",
        &scene("Shape \"sphere\" \"float radius\" 0"),
        "radius 0",
    );
    let black = renders_with_warning(
        "zero-power lights",
        &scene(&format!(
            "AttributeBegin\nAreaLightSource \"diffuse\" \"rgb L\" [ 0 0 0 ]\n{quad}\nAttributeEnd\n\
             LightSource \"spot\" \"rgb I\" [ 0 0 0 ]"
        ))
        .replace("\"rgb I\" [ 10 10 10 ]", "\"rgb I\" [ 0 0 0 ]"),
        "every light has zero power",
    );
    assert_eq!(black.mean_luminance(), 0.0);
    let black = renders_with_warning(
        "no lights",
        &format!(
            "LookAt 0 0 -5 0 0 0 0 1 0\nCamera \"perspective\"\nFilm \"image\" \"integer xresolution\" 8 \
             \"integer yresolution\" 8\nWorldBegin\n{quad}\nWorldEnd\n"
        ),
        "no lights",
    );
    assert_eq!(black.mean_luminance(), 0.0);
    renders_with_warning(
        "geometry beyond single precision",
        &scene(&format!(
            "{quad}\nAttributeBegin\nTranslate 1e39 0 0\nShape \"sphere\"\nAttributeEnd"
        )),
        "non-finite",
    );
    renders_with_warning("empty world", &scene(""), "");
}

#[test]
fn overflowing_samples_are_counted_described_and_dropped() {
    // Emission and reflectance of 1e30 overflow single precision on the first bounce: every
    // such sample is infinite. They are counted, the first few described with -v, and the
    // image stays finite (the other pixels see the black background).
    let dir = dir_for("overflowing samples");
    let text = scene("Material \"matte\" \"rgb Kd\" [ 1e30 1e30 1e30 ]\nShape \"trianglemesh\" \"integer indices\" [ 0 1 2 0 2 3 ] \"point P\" [ -1 -1 0 1 -1 0 1 1 0 -1 1 0 ]")
        .replace("[ 10 10 10 ]", "[ 1e30 1e30 1e30 ]");
    std::fs::write(dir.join("scene.pbrt"), text).unwrap();
    let stats = dir.join("stats.json");
    let out = run(
        &dir,
        &["--integrator", "path", "-v", "--stats", stats.to_str().unwrap()],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let st: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    let bad = st["nan_or_inf_samples"].as_u64().unwrap();
    assert!(bad > 0, "{st}");
    let examples = st["nan_or_inf_examples"].as_array().unwrap();
    assert_eq!(examples.len() as u64, bad.min(8), "{st}");
    assert!(err.contains("NaN/Inf/negative samples were dropped"), "{err}");
    assert!(
        err.contains("  pixel (") && err.contains("inf"),
        "-v describes them: {err}"
    );
    let img = render::film::io::read_image(dir.join("out.pfm")).unwrap();
    assert_eq!(img.count_nonfinite(), 0);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn warnings_survive_quiet_once_each_and_no_warnings_silences_them() {
    let dir = dir_for("quiet lightless scene");
    let quad = "Shape \"trianglemesh\" \"integer indices\" [ 0 1 2 0 2 3 ] \"point P\" [ -1 -1 0 1 -1 0 1 1 0 -1 1 0 ]";
    std::fs::write(
        dir.join("scene.pbrt"),
        format!(
            "LookAt 0 0 -5 0 0 0 0 1 0\nCamera \"perspective\"\nFilm \"image\" \"integer xresolution\" 8 \
             \"integer yresolution\" 8\nColorSpace \"srgb\"\nWorldBegin\n{quad}\nWorldEnd\n"
        ),
    )
    .unwrap();
    // -q: no summary, but the warnings, each said to be one once.
    let out = run(&dir, &["-q"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("warning: the scene has no lights: the image will be black"),
        "-q hid the warning: {err}"
    );
    assert!(
        err.contains("warning: ") && err.contains("scene.pbrt:4:1: ColorSpace"),
        "{err}"
    );
    for line in err.lines() {
        assert!(line.starts_with("warning: "), "only warnings with -q: {err}");
        assert_eq!(line.matches("warning").count(), 1, "doubled: {line}");
    }
    assert!(!err.contains(" spp, "), "-q printed the summary: {err}");
    assert!(dir.join("out.pfm").exists());
    // --no-warnings: nothing at all.
    let out = run(&dir, &["-q", "--no-warnings"]);
    assert!(out.status.success());
    assert_eq!(String::from_utf8_lossy(&out.stderr), "", "--no-warnings printed");
    let _ = std::fs::remove_dir_all(&dir);
}
