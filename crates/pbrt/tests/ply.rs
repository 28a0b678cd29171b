//! PLY reader: ASCII and binary of both endiannesses, property types, polygons, errors.

use crate::common;

use pbrt::ply::{read_ply, read_ply_bytes};

const ASCII_QUAD: &str = "ply\r\nformat ascii 1.0\r\ncomment a quad\r\n\
element vertex 4\r\nproperty float x\r\nproperty float y\r\nproperty float z\r\n\
property uchar red\r\nproperty float nx\r\nproperty float ny\r\nproperty float nz\r\n\
property float s\r\nproperty float t\r\n\
element face 2\r\nproperty list uchar int vertex_indices\r\nproperty int flags\r\n\
element edge 1\r\nproperty int vertex1\r\nproperty int vertex2\r\nend_header\r\n\
0 0 0 255 0 0 1 0 0\n1 0 0 255 0 0 1 1 0\n1 1 0 255 0 0 1 1 1\n0 1 0 255 0 0 1 0 1\n\
4 0 1 2 3 7\n2 0 1 0\n0 1\n";

#[test]
fn ascii_quad_with_normals_st_and_extras() {
    let dir = common::temp_dir("ply");
    let p = common::write(&dir, "quad.ply", ASCII_QUAD.as_bytes());
    let m = read_ply(&p).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        m.positions,
        vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]]
    );
    assert_eq!(m.normals.as_ref().unwrap()[2], [0.0, 0.0, 1.0]);
    assert_eq!(m.uvs.as_ref().unwrap()[2], [1.0, 1.0]);
    // The quad is fanned; the 2-vertex face is dropped.
    assert_eq!(m.indices, vec![0, 1, 2, 0, 2, 3]);
    assert_eq!(m.triangle_count(), 2);
}

/// A binary PLY with a pentagon: positions as double, `texture_u/texture_v` as float, an
/// extra per-vertex list, faces with a uint count and ushort indices, plus a face scalar.
fn binary_pentagon(big: bool) -> Vec<u8> {
    let fmt = if big {
        "binary_big_endian"
    } else {
        "binary_little_endian"
    };
    let mut out = format!(
        "ply\nformat {fmt} 1.0\nelement vertex 5\nproperty float64 x\nproperty float64 y\nproperty double z\n\
         property list uint8 int16 junk\nproperty float32 texture_u\nproperty float32 texture_v\n\
         element face 1\nproperty int8 flag\nproperty list uint32 uint16 vertex_index\nend_header\n"
    )
    .into_bytes();
    fn put<const N: usize>(out: &mut Vec<u8>, le: [u8; N], big: bool) {
        let mut b = le;
        if big {
            b.reverse();
        }
        out.extend_from_slice(&b);
    }
    for i in 0..5 {
        let a = i as f64 * 2.0 * std::f64::consts::PI / 5.0;
        put(&mut out, a.cos().to_le_bytes(), big);
        put(&mut out, a.sin().to_le_bytes(), big);
        put(&mut out, (i as f64).to_le_bytes(), big);
        out.push(2);
        put(&mut out, (-7i16).to_le_bytes(), big);
        put(&mut out, 9i16.to_le_bytes(), big);
        put(&mut out, (i as f32 * 0.25).to_le_bytes(), big);
        put(&mut out, 0.5f32.to_le_bytes(), big);
    }
    out.push(0xff);
    put(&mut out, 5u32.to_le_bytes(), big);
    for i in [4u16, 3, 2, 1, 0] {
        put(&mut out, i.to_le_bytes(), big);
    }
    out
}

#[test]
fn binary_both_endians_agree() {
    let dir = common::temp_dir("ply");
    let le = read_ply(&common::write(&dir, "le.ply", &binary_pentagon(false))).unwrap_or_else(|e| panic!("{e}"));
    let be = read_ply(&common::write(&dir, "be.ply", &binary_pentagon(true))).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(le, be);
    assert_eq!(le.positions.len(), 5);
    assert!((le.positions[1][0] - (0.4 * std::f32::consts::PI).cos()).abs() < 1e-6);
    assert_eq!(le.positions[4][2], 4.0);
    assert!(le.normals.is_none());
    assert_eq!(le.uvs.as_ref().unwrap()[3], [0.75, 0.5]);
    assert_eq!(le.indices, vec![4, 3, 2, 4, 2, 1, 4, 1, 0]);
}

#[test]
fn errors_name_the_path() {
    let dir = common::temp_dir("ply");
    let check = |name: &str, data: &[u8], needle: &str| {
        let p = common::write(&dir, name, data);
        let e = read_ply(&p).unwrap_err().to_string();
        assert!(e.contains(name), "{e}");
        assert!(e.contains(needle), "{name}: {e} (wanted {needle:?})");
    };
    let out_of_range = ASCII_QUAD.replace("4 0 1 2 3 7", "4 0 1 2 4 7");
    check(
        "range.ply",
        out_of_range.as_bytes(),
        "vertex index 4 is out of range (4 vertices)",
    );
    let neg = ASCII_QUAD.replace("4 0 1 2 3 7", "3 0 -1 2 7");
    check("neg.ply", neg.as_bytes(), "invalid vertex index -1");
    let full = binary_pentagon(false);
    check("trunc.ply", &full[..full.len() - 3], "truncated");
    let header_end = full.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
    check("trunc2.ply", &full[..header_end + 10], "truncated");
    let absurd = String::from_utf8_lossy(&full).replace("element vertex 5", "element vertex 4000000000");
    check("absurd.ply", absurd.as_bytes(), "more than the");
    let huge_list = ASCII_QUAD.replace("4 0 1 2 3 7", "4000000000 0 1 2 3 7");
    check("list.ply", huge_list.as_bytes(), "more than the rest");
    check(
        "noheader.ply",
        b"ply\nformat ascii 1.0\nelement vertex 1\n",
        "no 'end_header'",
    );
    check("notply.ply", b"solid cube\n", "not a PLY file");
    check("noformat.ply", b"ply\nelement vertex 0\nend_header\n", "no 'format'");
    check(
        "badtype.ply",
        b"ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\nend_header\n",
        "unknown property type 'quad'",
    );
    check(
        "noxyz.ply",
        b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n",
        "no x, y and z",
    );
    check("badnum.ply", b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 zz\n", "invalid number 'zz'");
    let e = read_ply(&dir.join("missing.ply")).unwrap_err().to_string();
    assert!(e.contains("missing.ply"), "{e}");
}

#[test]
fn in_memory_and_vertex_only() {
    let m = read_ply_bytes(b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nproperty float u\nproperty float v\nend_header\n1 2 3 0.5 0.25\n").unwrap();
    assert_eq!(m.positions, vec![[1.0, 2.0, 3.0]]);
    assert_eq!(m.uvs, Some(vec![[0.5, 0.25]]));
    assert!(m.indices.is_empty());
}
