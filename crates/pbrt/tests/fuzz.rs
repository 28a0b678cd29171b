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
