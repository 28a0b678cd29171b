//! Mutation fuzzing of everything that reads a scene: the pbrt-v3 tokenizer and parser, the PLY
//! reader, the scene loader and a tiny render of whatever loads (`cargo fuzz` needs a nightly
//! toolchain; this is a plain-Rust fuzzer that runs on stable and in CI).
//!
//! Inputs are byte mutations (flips, inserted dictionary tokens, deleted / duplicated ranges,
//! numbers swapped for boundary values, splices, truncation) of real scene files (the Cornell
//! box in the repository, the shared scenes when present) and of generated ASCII and binary PLY meshes.
//! A *finding* is a panic anywhere, a non-finite pixel in the rendered image, or an input that
//! takes longer than [`HANG_SECONDS`] (the watchdog saves it and aborts).
//!
//! - `fuzz_smoke` (CI): a fixed number of executions with a fixed seed.
//! - `corpus_replays` (CI): every input in `crates/pbrt/tests/corpus/` (the regression corpus of
//!   findings, all fixed) loads or fails with an error, never a finding.
//! - `fuzz_long` (ignored): `MLT_FUZZ_SECONDS=600 cargo test --release -p mlt-cli --test main
//!   robust_fuzz -- --ignored --nocapture` fuzzes for that long and writes every new finding
//!   to the corpus directory (`MLT_FUZZ_OUT` overrides it).

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Mutex, Once};
use std::time::{Duration, Instant};

/// An execution longer than this is a finding (a hang or a pathological slowdown).
const HANG_SECONDS: u64 = 20;

/// What an input is fed to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    /// A pbrt-v3 scene file.
    Scene,
    /// A PLY mesh (read directly, then loaded as the mesh of a small scene).
    Ply,
}

impl Kind {
    fn ext(self) -> &'static str {
        match self {
            Kind::Scene => "pbrt",
            Kind::Ply => "ply",
        }
    }
}

/// SplitMix64: a small, fixed-seed generator (no dependency, reproducible runs).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }
}

/// Tokens worth inserting into scene text: directives, declarations of every type, values at
/// the edges of f32/i32/u32, brackets, quotes, comments, non-UTF-8 bytes, includes.
const SCENE_DICT: &[&str] = &[
    "WorldBegin\n",
    "WorldEnd\n",
    "AttributeBegin\n",
    "AttributeEnd\n",
    "TransformBegin ",
    "TransformEnd ",
    "ObjectBegin \"o\" ",
    "ObjectEnd ",
    "ObjectInstance \"o\" ",
    "Shape \"sphere\" ",
    "Shape \"disk\" ",
    "Shape \"trianglemesh\" ",
    "Shape \"plymesh\" \"string filename\" \"mesh.ply\" ",
    "Material \"matte\" ",
    "Material \"glass\" ",
    "Material \"mix\" ",
    "Material \"metal\" ",
    "Material \"plastic\" ",
    "Material \"uber\" ",
    "Material \"substrate\" ",
    "Material \"mirror\" ",
    "Material \"none\" ",
    "MakeNamedMaterial \"m\" \"string type\" \"matte\" ",
    "NamedMaterial \"m\" ",
    "Texture \"t\" \"spectrum\" \"imagemap\" \"string filename\" \"tex.tga\" ",
    "Texture \"t\" \"float\" \"checkerboard\" ",
    "Texture \"t\" \"spectrum\" \"scale\" \"texture tex1\" \"t\" ",
    "\"texture Kd\" \"t\" ",
    "\"texture bumpmap\" \"t\" ",
    "LightSource \"point\" ",
    "LightSource \"spot\" ",
    "LightSource \"distant\" ",
    "LightSource \"infinite\" ",
    "LightSource \"infinite\" \"string mapname\" \"tex.tga\" ",
    "AreaLightSource \"diffuse\" ",
    "Camera \"perspective\" ",
    "Film \"image\" ",
    "Sampler \"stratified\" ",
    "Sampler \"sobol\" ",
    "Sampler \"halton\" ",
    "Sampler \"random\" ",
    "Sampler \"02sequence\" ",
    "PixelFilter \"gaussian\" ",
    "PixelFilter \"mitchell\" ",
    "PixelFilter \"box\" ",
    "PixelFilter \"triangle\" ",
    "PixelFilter \"sinc\" ",
    "Integrator \"bdpt\" ",
    "Integrator \"path\" ",
    "Integrator \"mlt\" ",
    "Transform ",
    "ConcatTransform ",
    "Translate ",
    "Scale ",
    "Scale 0 0 0 ",
    "Rotate ",
    "LookAt ",
    "LookAt 0 0 0 0 0 0 0 1 0 ",
    "Identity ",
    "ReverseOrientation ",
    "CoordinateSystem \"c\" ",
    "CoordSysTransform \"c\" ",
    "CoordSysTransform \"camera\" ",
    "Include \"fuzz.pbrt\" ",
    "Include \"other.pbrt\" ",
    "Import \"other.pbrt\" ",
    "\"float radius\" ",
    "\"float fov\" ",
    "\"float scale\" ",
    "\"float roughness\" ",
    "\"float uroughness\" ",
    "\"float eta\" ",
    "\"float index\" ",
    "\"float coneangle\" ",
    "\"float conedelta\" ",
    "\"float lensradius\" ",
    "\"float xwidth\" ",
    "\"float alpha\" ",
    "\"float B\" ",
    "\"float screenwindow\" ",
    "\"float cropwindow\" ",
    "\"float innerradius\" ",
    "\"float height\" ",
    "\"float phimax\" ",
    "\"integer maxdepth\" ",
    "\"integer pixelsamples\" ",
    "\"integer xsamples\" ",
    "\"integer ysamples\" ",
    "\"integer xresolution\" ",
    "\"integer yresolution\" ",
    "\"integer indices\" ",
    "\"integer dimensions\" ",
    "\"point P\" ",
    "\"point from\" ",
    "\"point to\" ",
    "\"normal N\" ",
    "\"float uv\" ",
    "\"point2 uv\" ",
    "\"vector3 S\" ",
    "\"rgb Kd\" ",
    "\"rgb Ks\" ",
    "\"rgb Kr\" ",
    "\"rgb L\" ",
    "\"rgb I\" ",
    "\"rgb scale\" ",
    "\"color Kd\" ",
    "\"xyz Kd\" ",
    "\"blackbody L\" ",
    "\"blackbody I\" ",
    "\"spectrum Kd\" ",
    "\"spectrum Kd\" \"metal-Cu-eta\" ",
    "\"spectrum eta\" [ 300 1.5 800 1.5 ] ",
    "\"bool twosided\" ",
    "\"bool remaproughness\" ",
    "\"string type\" ",
    "\"string filename\" ",
    "\"string namedmaterial1\" ",
    "\"string namedmaterial2\" ",
    "\"string mapping\" ",
    "\"string wrap\" ",
    "\"true\" ",
    "\"false\" ",
    "true ",
    "false ",
    "[ ",
    " ]",
    "[ ] ",
    "[ 0 0 0 ] ",
    "[ 1 1 1 ] ",
    "[ -1 -1 -1 ] ",
    "[ 0 1 2 ] ",
    "[ 0 1 2 3 ] ",
    "[ 0 0 0 1 0 0 0 1 0 ] ",
    "[ 0 0 0 0 0 0 0 0 0 ] ",
    "[ 1e39 0 0 0 1e39 0 0 0 1e39 ] ",
    "[ 5000 1 ] ",
    "[ 0 0 ] ",
    "0 ",
    "1 ",
    "-1 ",
    "2 ",
    "3 ",
    "0.5 ",
    "-0 ",
    "1e-45 ",
    "1e-39 ",
    "3.4e38 ",
    "1e39 ",
    "-1e39 ",
    "1e300 ",
    "1e-300 ",
    "16777217 ",
    "2147483647 ",
    "2147483648 ",
    "-2147483649 ",
    "4294967295 ",
    "4294967296 ",
    "9223372036854775807 ",
    "1e19 ",
    "1e20 ",
    "65536 ",
    "65537 ",
    "100000 ",
    "16777216 ",
    "180 ",
    "360 ",
    "90 ",
    "1.5 ",
    "\"",
    "\"\" ",
    "\\",
    "#",
    "\n",
    "\r\n",
    "\t",
    "\u{feff}",
    "\u{e9}",
    "\u{1F600}",
];

/// Raw byte fragments for both kinds (non-UTF-8, NUL, float bit patterns of inf / NaN / -0).
const BYTE_DICT: &[&[u8]] = &[
    b"\xff",
    b"\xc3",
    b"\xc3\x28",
    b"\xed\xa0\x80",
    b"\x00",
    b"\x80",
    &[0, 0, 0x80, 0x7f],
    &[0, 0, 0xc0, 0x7f],
    &[0, 0, 0, 0x80],
    &[0xff, 0xff, 0xff, 0xff],
    &[0xff, 0xff, 0xff, 0x7f],
    &[0, 0, 0, 0],
];

/// Fragments worth inserting into PLY data.
const PLY_DICT: &[&str] = &[
    "ply\n",
    "format ascii 1.0\n",
    "format binary_little_endian 1.0\n",
    "format binary_big_endian 1.0\n",
    "format utf8 1.0\n",
    "element vertex 0\n",
    "element vertex 4294967295\n",
    "element vertex 18446744073709551615\n",
    "element face 3\n",
    "element face 1000000000\n",
    "element normals 2\n",
    "property float x\n",
    "property double y\n",
    "property uchar z\n",
    "property float nx\n",
    "property float u\n",
    "property float s\n",
    "property list uchar int vertex_indices\n",
    "property list int uint vertex_index\n",
    "property list float int vertex_indices\n",
    "property list uint64 int vertex_indices\n",
    "property list uchar float vertex_indices\n",
    "property int64 x\n",
    "property foo x\n",
    "comment hi\n",
    "obj_info x\n",
    "end_header\n",
    "end_header\r\n",
    "\n",
    " ",
    "nan ",
    "inf ",
    "-inf ",
    "1e39 ",
    "-1 ",
    "0 ",
    "1 ",
    "2 ",
    "3 ",
    "255 ",
    "4294967295 ",
    "4294967296 ",
    "1e300 ",
    "0.5 ",
];

/// The Cornell box in the repository (the built-in scene until issue 18) and the shared scenes
/// when they are present.
fn scene_seeds() -> Vec<(String, Vec<u8>)> {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut out = vec![(
        "cornell-box (repository)".to_string(),
        std::fs::read(manifest.join("scenes/cornell-box/scene.pbrt")).unwrap(),
    )];
    let shared = std::env::var_os("MLT_SHARED_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| manifest.join("../../../shared"));
    for name in ["veach-mis", "veach-bidir", "veach-ajar", "cornell-box"] {
        if let Ok(b) = std::fs::read(shared.join("scenes").join(name).join("scene.pbrt")) {
            out.push((name.to_string(), b));
        }
    }
    // A small scene of every shape, light and material kind the loader knows.
    out.push((
        "kitchen sink".to_string(),
        br#"LookAt 0 0 -5 0 0 0 0 1 0
Camera "perspective" "float fov" 45
Sampler "stratified" "integer xsamples" 2 "integer ysamples" 2
Film "image" "integer xresolution" 16 "integer yresolution" 16
Integrator "bdpt" "integer maxdepth" 4
WorldBegin
LightSource "point" "point from" [ 0 3 0 ] "rgb I" [ 5 5 5 ]
LightSource "spot" "point from" [ 0 3 -3 ] "point to" [ 0 0 0 ] "float coneangle" 30
LightSource "distant" "point from" [ 0 1 0 ] "point to" [ 0 0 0 ] "blackbody L" [ 5000 1 ]
LightSource "infinite" "rgb L" [ 0.1 0.1 0.1 ]
Texture "checks" "spectrum" "checkerboard" "float uscale" 4 "float vscale" 4 "rgb tex1" [ 1 0 0 ] "rgb tex2" [ 0 0 1 ]
Texture "rough" "float" "constant" "float value" 0.1
MakeNamedMaterial "a" "string type" "matte" "texture Kd" "checks"
MakeNamedMaterial "b" "string type" "metal" "texture roughness" "rough"
AttributeBegin
  Material "mix" "string namedmaterial1" "a" "string namedmaterial2" "b" "rgb amount" [ 0.5 0.5 0.5 ]
  Shape "sphere" "float radius" 1
AttributeEnd
AttributeBegin
  Translate 0 -1 0
  Material "glass" "float index" 1.5
  Shape "disk" "float radius" 3 "float innerradius" 0.5
AttributeEnd
AttributeBegin
  AreaLightSource "diffuse" "rgb L" [ 4 4 4 ] "bool twosided" "true"
  NamedMaterial "a"
  Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point P" [ -1 2 -1 1 2 -1 1 2 1 -1 2 1 ]
    "normal N" [ 0 -1 0 0 -1 0 0 -1 0 0 -1 0 ] "float uv" [ 0 0 1 0 1 1 0 1 ]
AttributeEnd
ObjectBegin "o"
  Material "plastic" "rgb Kd" [ 0.2 0.5 0.2 ] "float roughness" 0.05
  Shape "plymesh" "string filename" "mesh.ply"
ObjectEnd
ObjectInstance "o"
Translate 2 0 0
ObjectInstance "o"
WorldEnd
"#
        .to_vec(),
    ));
    out
}

/// A valid PLY mesh: a quad (two faces, one a polygon) with normals and uvs, ASCII or binary.
fn ply_bytes(format: &str, with_extras: bool) -> Vec<u8> {
    let p: [[f32; 3]; 4] = [[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]];
    let mut h = format!("ply\nformat {format} 1.0\ncomment fuzz seed\nelement vertex 4\n");
    h += "property float x\nproperty float y\nproperty float z\n";
    if with_extras {
        h += "property float nx\nproperty float ny\nproperty float nz\nproperty float u\nproperty float v\n";
    }
    h += "element face 2\nproperty list uchar int vertex_indices\n";
    if with_extras {
        h += "element edge 1\nproperty int vertex1\nproperty int vertex2\n";
    }
    h += "end_header\n";
    let mut out = h.into_bytes();
    let faces: [&[i32]; 2] = [&[0, 1, 2], &[0, 2, 3]];
    let put_f = |out: &mut Vec<u8>, v: f32| match format {
        "ascii" => out.extend_from_slice(format!("{v} ").as_bytes()),
        "binary_big_endian" => out.extend_from_slice(&v.to_be_bytes()),
        _ => out.extend_from_slice(&v.to_le_bytes()),
    };
    let put_i = |out: &mut Vec<u8>, v: i32| match format {
        "ascii" => out.extend_from_slice(format!("{v} ").as_bytes()),
        "binary_big_endian" => out.extend_from_slice(&v.to_be_bytes()),
        _ => out.extend_from_slice(&v.to_le_bytes()),
    };
    for (i, v) in p.iter().enumerate() {
        for &c in v {
            put_f(&mut out, c);
        }
        if with_extras {
            for c in [0.0, 0.0, -1.0, (i % 2) as f32, (i / 2) as f32] {
                put_f(&mut out, c);
            }
        }
        if format == "ascii" {
            out.push(b'\n');
        }
    }
    for f in faces {
        if format == "ascii" {
            out.extend_from_slice(format!("{} ", f.len()).as_bytes());
        } else {
            out.push(f.len() as u8);
        }
        for &i in f {
            put_i(&mut out, i);
        }
        if format == "ascii" {
            out.push(b'\n');
        }
    }
    if with_extras {
        put_i(&mut out, 0);
        put_i(&mut out, 1);
    }
    out
}

fn ply_seeds() -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    for f in ["ascii", "binary_little_endian", "binary_big_endian"] {
        for extras in [false, true] {
            out.push((format!("{f} extras={extras}"), ply_bytes(f, extras)));
        }
    }
    out
}

/// Replaces a number of the text with a boundary value of `dict` (its numeric entries).
fn replace_number(rng: &mut Rng, data: &mut Vec<u8>, dict: &[&str]) {
    let len = data.len();
    let starts: Vec<usize> = (0..len)
        .filter(|&i| data[i].is_ascii_digit() && (i == 0 || !data[i - 1].is_ascii_alphanumeric()))
        .collect();
    if let Some(&s) = starts.get(rng.below(starts.len())) {
        let e = (s..len)
            .find(|&i| !(data[i].is_ascii_alphanumeric() || matches!(data[i], b'.' | b'-' | b'+')))
            .unwrap_or(len);
        let nums: Vec<&str> = dict
            .iter()
            .copied()
            .filter(|t| t.as_bytes()[0].is_ascii_digit() || t.starts_with('-') || t.starts_with("nan"))
            .collect();
        let v = nums[rng.below(nums.len())].trim_end();
        data.splice(s..e, v.bytes());
    }
}

/// One random edit of `data`.
fn mutate_once(rng: &mut Rng, data: &mut Vec<u8>, kind: Kind, seeds: &[(String, Vec<u8>)]) {
    let len = data.len();
    let pos = rng.below(len + 1);
    match rng.below(10) {
        0 if len > 0 => data[rng.below(len)] = rng.next() as u8,
        1 if len > 0 => data[rng.below(len)] ^= 1 << rng.below(8),
        2 => {
            let tok: &[u8] = match kind {
                Kind::Scene => SCENE_DICT[rng.below(SCENE_DICT.len())].as_bytes(),
                Kind::Ply => PLY_DICT[rng.below(PLY_DICT.len())].as_bytes(),
            };
            data.splice(pos..pos, tok.iter().copied());
        }
        3 => {
            let tok = BYTE_DICT[rng.below(BYTE_DICT.len())];
            data.splice(pos..pos, tok.iter().copied());
        }
        4 if len > 0 => {
            let n = 1 + rng.below(64.min(len - pos.min(len - 1)));
            let p = pos.min(len - 1);
            data.drain(p..(p + n).min(len));
        }
        5 if len > 0 => {
            // Duplicate a range somewhere else.
            let a = rng.below(len);
            let b = (a + 1 + rng.below(256)).min(len);
            let chunk = data[a..b].to_vec();
            let at = rng.below(len + 1);
            data.splice(at..at, chunk);
        }
        6 => replace_number(
            rng,
            data,
            match kind {
                Kind::Scene => SCENE_DICT,
                Kind::Ply => PLY_DICT,
            },
        ),
        7 => {
            // Splice a piece of another seed in.
            let (_, other) = &seeds[rng.below(seeds.len())];
            if !other.is_empty() {
                let a = rng.below(other.len());
                let b = (a + 1 + rng.below(512)).min(other.len());
                data.splice(pos..pos, other[a..b].iter().copied());
            }
        }
        8 if len > 0 && rng.below(4) == 0 => data.truncate(rng.below(len)),
        _ if len > 1 => {
            // Swap two bytes.
            let (a, b) = (rng.below(len), rng.below(len));
            data.swap(a, b);
        }
        _ => data.push(rng.next() as u8),
    }
}

/// Whole directives (valid syntax, odd values) to insert as lines of a scene.
const SCENE_LINES: &[&str] = &[
    "Shape \"sphere\" \"float radius\" 0.5",
    "Shape \"disk\" \"float radius\" 1 \"float innerradius\" 1",
    "Shape \"trianglemesh\" \"integer indices\" [ 0 1 2 ] \"point P\" [ 0 0 0 0 0 0 1 1 1 ]",
    "Shape \"trianglemesh\" \"integer indices\" [ 0 1 2 ] \"point P\" [ 0 0 0 1 0 0 0 1 0 ] \"normal N\" [ 0 0 0 0 0 0 0 0 0 ]",
    "Shape \"plymesh\" \"string filename\" \"mesh.ply\"",
    "Material \"glass\" \"float index\" 1",
    "Material \"metal\" \"float roughness\" 0",
    "Material \"plastic\" \"float roughness\" 0 \"rgb Ks\" [ 1 1 1 ]",
    "Material \"uber\" \"rgb opacity\" [ 0 0 0 ]",
    "Material \"mirror\" \"rgb Kr\" [ 2 2 2 ]",
    "Material \"none\"",
    "Material \"mix\" \"string namedmaterial1\" \"a\" \"string namedmaterial2\" \"b\"",
    "MakeNamedMaterial \"a\" \"string type\" \"substrate\"",
    "MakeNamedMaterial \"b\" \"string type\" \"translucent\"",
    "AreaLightSource \"diffuse\" \"rgb L\" [ 0 0 0 ]",
    "AreaLightSource \"diffuse\" \"rgb L\" [ 1e30 1e30 1e30 ]",
    "LightSource \"spot\" \"float coneangle\" 0 \"float conedelta\" 0",
    "LightSource \"point\" \"rgb I\" [ 0 0 0 ]",
    "LightSource \"distant\" \"point from\" [ 0 0 0 ] \"point to\" [ 0 0 1e-30 ]",
    "LightSource \"infinite\" \"string mapname\" \"tex.tga\"",
    "Texture \"t\" \"spectrum\" \"imagemap\" \"string filename\" \"tex.tga\" \"float uscale\" 0",
    "Texture \"f\" \"float\" \"scale\" \"float tex1\" 0",
    "Scale -1 1 1",
    "Scale 1e-30 1e-30 1e-30",
    "Scale 1e30 1 1",
    "Translate 0 1e30 0",
    "Rotate 90 0 0 1",
    "Rotate 1e30 1 1 1",
    "LookAt 0 0 0 0 0 1 0 0 1",
    "ReverseOrientation",
    "AttributeBegin",
    "AttributeEnd",
    "TransformBegin",
    "TransformEnd",
    "ObjectBegin \"o\"",
    "ObjectEnd",
    "ObjectInstance \"o\"",
    "CoordinateSystem \"c\"",
    "CoordSysTransform \"c\"",
    "Include \"other.pbrt\"",
    "Camera \"perspective\" \"float fov\" 179.999",
    "Camera \"perspective\" \"float lensradius\" 1 \"float focaldistance\" 0",
    "Camera \"perspective\" \"float screenwindow\" [ 0 0 0 0 ]",
    "Film \"image\" \"float cropwindow\" [ 0.5 0.5 0.5 0.5 ]",
    "Sampler \"stratified\" \"integer xsamples\" 1 \"integer ysamples\" 1 \"bool jitter\" \"false\"",
    "Sampler \"02sequence\" \"integer pixelsamples\" 3",
    "PixelFilter \"gaussian\" \"float xwidth\" 0.001",
    "PixelFilter \"mitchell\" \"float B\" 10 \"float C\" -10",
    "PixelFilter \"sinc\" \"float tau\" 0",
    "Integrator \"path\" \"integer maxdepth\" 0",
    "WorldBegin",
    "WorldEnd",
];

/// A syntax-preserving edit of scene text: a line deleted, duplicated, swapped or inserted
/// (from [`SCENE_LINES`]), or a number replaced by a boundary value.
fn mutate_lines(rng: &mut Rng, data: &mut Vec<u8>) {
    let mut lines: Vec<Vec<u8>> = data.split(|&b| b == b'\n').map(|l| l.to_vec()).collect();
    let n = lines.len();
    match rng.below(5) {
        0 if n > 1 => {
            lines.remove(rng.below(n));
        }
        1 => {
            let l = lines[rng.below(n)].clone();
            lines.insert(rng.below(n + 1), l);
        }
        2 if n > 1 => {
            let (a, b) = (rng.below(n), rng.below(n));
            lines.swap(a, b);
        }
        3 => lines.insert(
            rng.below(n + 1),
            SCENE_LINES[rng.below(SCENE_LINES.len())].as_bytes().to_vec(),
        ),
        _ => {
            *data = lines.join(&b'\n');
            replace_number(rng, data, SCENE_DICT);
            return;
        }
    }
    *data = lines.join(&b'\n');
}

fn mutate(rng: &mut Rng, seed: &[u8], kind: Kind, seeds: &[(String, Vec<u8>)]) -> Vec<u8> {
    let mut data = seed.to_vec();
    if kind == Kind::Scene && rng.below(4) != 0 {
        // Mostly edits that keep the syntax valid, so that the loader and renderer are reached.
        for _ in 0..1 + rng.below(3) {
            mutate_lines(rng, &mut data);
        }
        return data;
    }
    if kind == Kind::Ply && rng.below(2) == 0 {
        // Byte overwrites and number swaps keep a binary (or ASCII) PLY's layout.
        for _ in 0..1 + rng.below(3) {
            match rng.below(3) {
                0 if !data.is_empty() => {
                    let i = rng.below(data.len());
                    data[i] = rng.next() as u8;
                }
                _ => replace_number(rng, &mut data, PLY_DICT),
            }
        }
        return data;
    }
    let n = 1 + rng.below(4) + if rng.below(8) == 0 { rng.below(16) } else { 0 };
    for _ in 0..n {
        mutate_once(rng, &mut data, kind, seeds);
    }
    data.truncate(1 << 20);
    data
}

/// The panic message and location of the last panic on any thread (the hook records it).
static LAST_PANIC: Mutex<Option<String>> = Mutex::new(None);
static QUIET: AtomicBool = AtomicBool::new(false);

fn install_hook() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let default = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            let loc = info
                .location()
                .map(|l| format!("{}:{}", l.file(), l.line()))
                .unwrap_or_default();
            let msg = info
                .payload()
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| info.payload().downcast_ref::<String>().cloned())
                .unwrap_or_default();
            // The other tests of this binary share the hook: their panics (failed asserts on
            // their own test threads) are shown as usual and not taken for the fuzzer's.
            let other_test = std::thread::current()
                .name()
                .is_some_and(|n| n != "main" && !n.contains("robust_fuzz::"));
            if other_test {
                default(info);
                return;
            }
            if let Ok(mut g) = LAST_PANIC.lock() {
                *g = Some(format!("panic at {loc}: {msg}"));
            }
            if !QUIET.load(Ordering::Relaxed) {
                default(info);
            }
        }));
    });
}

/// A 2x2 uncompressed true-colour TGA, for the textures the fuzzed scenes name.
fn tiny_tga() -> Vec<u8> {
    let mut t = vec![0u8, 0, 2, 0, 0, 0, 0, 0, 0, 0, 0, 0, 2, 0, 2, 0, 24, 0];
    t.extend_from_slice(&[200, 100, 50, 10, 20, 30, 0, 0, 0, 255, 255, 255]);
    t
}

/// A work directory holding what the fuzzed scenes may reference: `mesh.ply`, the shared
/// scenes' mesh names (tiny quads), `tex.tga` and the shared scenes' texture names.
fn work_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mlt-fuzz-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.join("models")).unwrap();
    std::fs::create_dir_all(d.join("textures")).unwrap();
    let ply = ply_bytes("binary_little_endian", true);
    std::fs::write(d.join("mesh.ply"), &ply).unwrap();
    for i in 0..32 {
        std::fs::write(d.join(format!("models/Mesh{i:03}.ply")), &ply).unwrap();
    }
    std::fs::write(d.join("tex.tga"), tiny_tga()).unwrap();
    for (_, text) in scene_seeds() {
        let text = String::from_utf8_lossy(&text).into_owned();
        for part in text.split('"') {
            if part.starts_with("textures/") && !part.contains("..") {
                std::fs::write(d.join(part), tiny_tga()).unwrap();
            }
        }
    }
    std::fs::write(
        d.join("other.pbrt"),
        b"AttributeBegin\nShape \"sphere\"\nAttributeEnd\n",
    )
    .unwrap();
    d
}

/// The integrators every loaded input is rendered with: `path` and `bdpt`, or the
/// comma-separated list in `MLT_FUZZ_INTEGRATORS` (e.g. `path,bdpt,mlt`).
fn integrators() -> Vec<String> {
    std::env::var("MLT_FUZZ_INTEGRATORS")
        .map(|s| s.split(',').map(str::to_string).collect())
        .unwrap_or_else(|_| vec!["path".into(), "bdpt".into()])
}

/// How far an input got (for the coverage figures of a run).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Reached {
    /// Rejected by the tokenizer, parser or PLY reader (with an error).
    ParseError,
    /// Parsed, rejected by the loader (with an error).
    LoadError,
    /// Loaded and rendered ([`integrators`], 4x4 at 1 spp or 2 mutations per pixel).
    Rendered,
}

/// Runs one input through everything that reads it. `Err` is a finding.
fn execute(kind: Kind, data: &[u8], dir: &Path) -> Result<Reached, String> {
    let result = catch_unwind(AssertUnwindSafe(|| -> Result<Reached, String> {
        let file = match kind {
            Kind::Scene => {
                if pbrt::parse_bytes(data, &dir.join("fuzz.pbrt")).is_err() {
                    return Ok(Reached::ParseError);
                }
                let f = dir.join("fuzz.pbrt");
                std::fs::write(&f, data).unwrap();
                f
            }
            Kind::Ply => {
                if pbrt::ply::read_ply_bytes(data).is_err() {
                    return Ok(Reached::ParseError);
                }
                std::fs::write(dir.join("fuzz.ply"), data).unwrap();
                let f = dir.join("ply-scene.pbrt");
                std::fs::write(
                    &f,
                    b"LookAt 0 0 -3 0 0 0 0 1 0\nCamera \"perspective\"\nWorldBegin\n\
                      LightSource \"point\" \"point from\" [0 0 -2]\n\
                      AreaLightSource \"diffuse\"\nShape \"plymesh\" \"string filename\" \"fuzz.ply\"\nWorldEnd\n",
                )
                .unwrap();
                f
            }
        };
        let opts = render::scene::LoadOptions {
            resolution: Some((4, 4)),
            ..Default::default()
        };
        let Ok(scene) = render::scene::load_scene(&file, &opts) else {
            return Ok(Reached::LoadError);
        };
        let stop = AtomicBool::new(false);
        for integrator in integrators() {
            let req = render::run::RenderRequest {
                integrator: Some(integrator.parse().unwrap()),
                spp: Some(1),
                max_depth: Some(4),
                mpp: Some(2),
                bootstrap: Some(64),
                chains: Some(2),
                direct_spp: Some(1),
                ..Default::default()
            };
            if let Ok(out) = render::run::render(&scene, &req, &stop, &|_, _| {}) {
                let bad = out.image.count_nonfinite();
                if bad > 0 {
                    return Err(format!("{bad} non-finite pixels ({integrator})"));
                }
            }
        }
        Ok(Reached::Rendered)
    }));
    match result {
        Ok(r) => r,
        Err(_) => Err(LAST_PANIC
            .lock()
            .ok()
            .and_then(|g| g.clone())
            .unwrap_or_else(|| "panic".to_string())),
    }
}

/// The regression corpus of findings (fixed bugs), shared with the `pbrt` crate's tests.
fn corpus_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../pbrt/tests/corpus")
}

fn fnv(data: &[u8]) -> u64 {
    data.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x100_0000_01b3)
    })
}

/// What a fuzzing run did.
#[derive(Default)]
struct Report {
    executions: u64,
    /// Executions per [`Reached`] outcome: parse error, load error, rendered.
    reached: [u64; 3],
    findings: Vec<(String, PathBuf)>,
}

/// Fuzzes until `budget` (executions or time) is spent; writes findings into `out` if given.
fn fuzz(seed: u64, max_execs: Option<u64>, max_time: Option<Duration>, out: Option<&Path>) -> Report {
    install_hook();
    QUIET.store(true, Ordering::Relaxed);
    let dir = work_dir(&format!("run{seed}"));
    let scenes = scene_seeds();
    let plys = ply_seeds();
    let mut rng = Rng(seed);
    let mut report = Report::default();
    let mut seen: std::collections::HashMap<String, usize> = Default::default();
    let start = Instant::now();
    // Watchdog: an execution longer than HANG_SECONDS is saved and the process aborted.
    static CURRENT: Mutex<Option<(Kind, Vec<u8>)>> = Mutex::new(None);
    static EXEC_START_MS: AtomicU64 = AtomicU64::new(u64::MAX);
    let out_dir = out.map(Path::to_path_buf);
    let watch_start = start;
    std::thread::spawn(move || loop {
        std::thread::sleep(Duration::from_secs(1));
        let s = EXEC_START_MS.load(Ordering::Relaxed);
        let now = watch_start.elapsed().as_millis() as u64;
        if s != u64::MAX && now.saturating_sub(s) > HANG_SECONDS * 1000 {
            if let (Some(dir), Ok(g)) = (&out_dir, CURRENT.lock()) {
                if let Some((kind, data)) = &*g {
                    let p = dir.join(format!("hang-{:016x}.{}", fnv(data), kind.ext()));
                    let _ = std::fs::write(&p, data);
                    eprintln!(
                        "fuzz: an execution took more than {HANG_SECONDS} s; saved {}",
                        p.display()
                    );
                }
            }
            std::process::abort();
        }
    });
    loop {
        if max_execs.is_some_and(|n| report.executions >= n) || max_time.is_some_and(|t| start.elapsed() >= t) {
            break;
        }
        let kind = if rng.below(3) == 0 { Kind::Ply } else { Kind::Scene };
        let seeds = if kind == Kind::Ply { &plys } else { &scenes };
        let pick = rng.below(seeds.len());
        let data = mutate(&mut rng, &seeds[pick].1, kind, seeds);
        if out.is_some() {
            *CURRENT.lock().unwrap() = Some((kind, data.clone()));
        }
        EXEC_START_MS.store(start.elapsed().as_millis() as u64, Ordering::Relaxed);
        let r = execute(kind, &data, &dir);
        EXEC_START_MS.store(u64::MAX, Ordering::Relaxed);
        report.executions += 1;
        if let Ok(how_far) = r {
            report.reached[how_far as usize] += 1;
        }
        if let Err(what) = r {
            // Deduplicate by where it panicked (the message after the location varies).
            let key = what.split(": ").next().unwrap_or("").to_string();
            let n = seen.entry(key).or_default();
            *n += 1;
            if *n <= 3 {
                let name = format!("crash-{:016x}.{}", fnv(&data), kind.ext());
                let path = match out {
                    Some(o) => {
                        let p = o.join(&name);
                        std::fs::write(&p, &data).unwrap();
                        p
                    }
                    None => PathBuf::from(name),
                };
                eprintln!("fuzz finding: {what} ({})", path.display());
                report.findings.push((what, path));
            }
        }
        if report.executions % 5000 == 0 {
            eprintln!(
                "fuzz: {} executions in {:.0} s, {} findings",
                report.executions,
                start.elapsed().as_secs_f64(),
                report.findings.len()
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    report
}

#[test]
fn fuzz_smoke() {
    // Findings are written here for inspection (and for adding to the corpus once fixed).
    let out = std::env::temp_dir().join(format!("mlt-fuzz-smoke-{}", std::process::id()));
    std::fs::create_dir_all(&out).unwrap();
    let r = fuzz(1, Some(1500), None, Some(&out));
    eprintln!(
        "fuzz_smoke: {} executions: {} parse errors, {} load errors, {} rendered",
        r.executions, r.reached[0], r.reached[1], r.reached[2]
    );
    // The mutations must leave many inputs valid, or the loader and renderer go untested.
    assert!(r.reached[2] * 10 > r.executions, "too few inputs got to the render");
    let msgs: Vec<String> = r
        .findings
        .iter()
        .map(|(w, p)| format!("{w} ({})", p.display()))
        .collect();
    assert!(r.findings.is_empty(), "fuzz findings:\n{}", msgs.join("\n"));
}

#[test]
fn corpus_replays() {
    install_hook();
    let dir = work_dir("corpus");
    let mut n = 0;
    let mut failures = Vec::new();
    let mut entries: Vec<PathBuf> = std::fs::read_dir(corpus_dir())
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    entries.sort();
    QUIET.store(true, Ordering::Relaxed);
    for p in entries {
        let kind = match p.extension().and_then(|e| e.to_str()) {
            Some("pbrt") => Kind::Scene,
            Some("ply") => Kind::Ply,
            _ => continue,
        };
        n += 1;
        if let Err(what) = execute(kind, &std::fs::read(&p).unwrap(), &dir) {
            failures.push(format!("{}: {what}", p.display()));
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    eprintln!("replayed {n} corpus inputs");
    assert!(failures.is_empty(), "corpus regressions:\n{}", failures.join("\n"));
}

#[test]
#[ignore = "long-running: MLT_FUZZ_SECONDS=600 cargo test --release -p mlt-cli --test main robust_fuzz:: -- --ignored"]
fn fuzz_long() {
    let secs: u64 = std::env::var("MLT_FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(600);
    let seed: u64 = std::env::var("MLT_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0x5eed);
    let out = std::env::var_os("MLT_FUZZ_OUT")
        .map(PathBuf::from)
        .unwrap_or_else(corpus_dir);
    std::fs::create_dir_all(&out).unwrap();
    let r = fuzz(seed, None, Some(Duration::from_secs(secs)), Some(&out));
    eprintln!(
        "fuzz_long: {} executions in {secs} s (seed {seed}), {} findings; {} parse errors, {} load errors, {} rendered",
        r.executions,
        r.findings.len(),
        r.reached[0],
        r.reached[1],
        r.reached[2]
    );
    for (w, p) in &r.findings {
        eprintln!("  {w} ({})", p.display());
    }
}
