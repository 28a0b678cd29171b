//! Random input never panics the parser or the PLY reader.

use std::path::Path;

use proptest::prelude::*;

const WORDS: &[&str] = &[
    "WorldBegin",
    "WorldEnd",
    "AttributeBegin",
    "AttributeEnd",
    "TransformBegin",
    "TransformEnd",
    "Shape",
    "Material",
    "MakeNamedMaterial",
    "NamedMaterial",
    "Texture",
    "LightSource",
    "AreaLightSource",
    "ObjectBegin",
    "ObjectEnd",
    "ObjectInstance",
    "Camera",
    "Film",
    "Sampler",
    "Integrator",
    "PixelFilter",
    "Accelerator",
    "Transform",
    "ConcatTransform",
    "Translate",
    "Scale",
    "Rotate",
    "LookAt",
    "Identity",
    "CoordinateSystem",
    "CoordSysTransform",
    "ReverseOrientation",
    "ActiveTransform",
    "StartTime",
    "EndTime",
    "All",
    "TransformTimes",
    "MakeNamedMedium",
    "MediumInterface",
    "ColorSpace",
    "Option",
    "Include",
    "Import",
    "\"float fov\"",
    "\"integer indices\"",
    "\"point P\"",
    "\"rgb Kd\"",
    "\"string type\"",
    "\"bool b\"",
    "\"texture Kd\"",
    "\"spectrum s\"",
    "\"blackbody L\"",
    "\"floaty x\"",
    "\"float\"",
    "\"matte\"",
    "\"mix\"",
    "\"a\"",
    "\"true\"",
    "\"false\"",
    "true",
    "[",
    "]",
    "[",
    "]",
    "0",
    "1",
    "-.5",
    "1e-007",
    "3",
    "90",
    "1e999",
    "#c\n",
    "\n",
    "\"unterminated",
    "\"esc\\q\"",
    "\"nonexistent-include.pbrt\"",
];

fn soup() -> impl Strategy<Value = String> {
    prop::collection::vec(prop::sample::select(WORDS), 0..80).prop_map(|w| w.join(" "))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_do_not_panic(bytes in prop::collection::vec(any::<u8>(), 0..300)) {
        let _ = pbrt::parse_bytes(&bytes, Path::new("/nonexistent/fuzz.pbrt"));
        let _ = pbrt::ply::read_ply_bytes(&bytes);
    }

    #[test]
    fn token_soup_does_not_panic(text in soup()) {
        if let Ok(s) = pbrt::parse_str(&text, Path::new("/nonexistent/fuzz.pbrt")) {
            // Lookups on whatever parsed do not panic either.
            for sh in &s.shapes {
                let p = &sh.params;
                let _ = (p.points3("P"), p.ints("indices"), p.uvs(), p.rgb("Kd"), p.float("fov", 1.0));
                let _ = (p.bool("b", false), p.string("type", ""), p.rgb("L"), p.rgb("s"), p.unused());
            }
            let _ = s.world_shapes();
        }
    }

    #[test]
    fn mutated_ply_does_not_panic(pos in 0usize..400, byte in any::<u8>(), cut in 0usize..400) {
        let mut data = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
        for i in 0..9u32 { data.extend_from_slice(&(i as f32).to_le_bytes()); }
        data.push(3);
        for i in 0..3i32 { data.extend_from_slice(&i.to_le_bytes()); }
        assert!(pbrt::ply::read_ply_bytes(&data).is_ok());
        if pos < data.len() { data[pos] = byte; }
        data.truncate(cut.max(1).min(data.len()));
        let _ = pbrt::ply::read_ply_bytes(&data);
    }
}

/// The built-in Cornell box of the `mlt` binary: a real scene to mutate.
fn cornell_box() -> Vec<u8> {
    std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("../cli/scenes/cornell-box/scene.pbrt")).unwrap()
}

const ASCII_PLY: &str = "ply\nformat ascii 1.0\ncomment c\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\nproperty float nz\nproperty float u\nproperty float v\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n0 0 0 0 0 1 0 0\n1 0 0 0 0 1 1 0\n1 1 0 0 0 1 1 1\n0 1 0 0 0 1 0 1\n3 0 1 2\n4 0 1 2 3\n";

/// Up to 8 edits of `data`: (position, byte, kind) with kind 0 = overwrite, 1 = insert,
/// 2 = delete, 3 = truncate.
fn edit(mut data: Vec<u8>, edits: &[(usize, u8, u8)]) -> Vec<u8> {
    for &(pos, byte, kind) in edits {
        let p = pos % (data.len() + 1);
        match kind % 4 {
            0 if p < data.len() => data[p] = byte,
            1 => data.insert(p, byte),
            2 if p < data.len() => {
                data.remove(p);
            }
            3 => data.truncate(p),
            _ => {}
        }
    }
    data
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn mutated_real_scene_does_not_panic(edits in prop::collection::vec((any::<usize>(), any::<u8>(), any::<u8>()), 1..8)) {
        let data = edit(cornell_box(), &edits);
        if let Ok(s) = pbrt::parse_bytes(&data, Path::new("/nonexistent/cornell.pbrt")) {
            for (sh, _) in s.world_shapes() {
                let p = &sh.params;
                let _ = (p.points3("P"), p.ints("indices"), p.normals("N"), p.uvs());
            }
        }
    }

    #[test]
    fn mutated_ascii_ply_does_not_panic(edits in prop::collection::vec((any::<usize>(), any::<u8>(), any::<u8>()), 1..8)) {
        let ok = pbrt::ply::read_ply_bytes(ASCII_PLY.as_bytes());
        prop_assert!(ok.is_ok(), "{:?}", ok);
        let data = edit(ASCII_PLY.as_bytes().to_vec(), &edits);
        if let Ok(m) = pbrt::ply::read_ply_bytes(&data) {
            // Whatever is accepted is consistent: every index names a vertex.
            prop_assert!(m.indices.iter().all(|&i| (i as usize) < m.positions.len()));
            prop_assert_eq!(m.indices.len() % 3, 0);
        }
    }
}

/// Every input of the regression corpus (findings of the fuzzer in `mlt-cli`'s
/// `robust_fuzz` test, which also replays them through the loader and a render) parses or fails
/// with an error, without panicking.
#[test]
fn regression_corpus_does_not_panic() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        let data = std::fs::read(&p).unwrap();
        match p.extension().and_then(|e| e.to_str()) {
            Some("pbrt") => drop(pbrt::parse_bytes(&data, &p)),
            Some("ply") => drop(pbrt::ply::read_ply_bytes(&data)),
            _ => continue,
        }
        n += 1;
    }
    assert!(n > 0, "empty corpus in {}", dir.display());
}

/// Found by `mutated_ascii_ply_does_not_panic`: an ASCII face list near the end of the file
/// was rejected as "more than the rest of the file holds" (the check used the binary size of
/// the index type, 4 bytes, for ASCII values of 2).
#[test]
fn ascii_face_list_at_the_end_of_the_file_is_read() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus/ascii-quad-at-end-of-file.ply");
    let m = pbrt::ply::read_ply(&p).unwrap();
    assert_eq!((m.positions.len(), m.triangle_count()), (4, 2));
}
