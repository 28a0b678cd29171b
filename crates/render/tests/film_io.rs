//! Image files: PFM, EXR and PNG writing and reading, atomic writes, and the shared pbrt-v3
//! reference images.

use std::path::{Path, PathBuf};

use render::film::io::{decode_pfm, encode_pfm, to_srgb8};
use render::film::{read_image, write_image, Image};
use render::Rgb;

fn tmp_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("film_io-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn test_image(w: usize, h: usize) -> Image {
    let mut img = Image::new(w, h);
    for y in 0..h {
        for x in 0..w {
            img.set(
                x,
                y,
                Rgb::new(x as f32 * 0.37 + 0.001, y as f32 * 1.5e3, (x * y) as f32 * 1e-4),
            );
        }
    }
    img.set(0, 0, Rgb::new(1.0, 0.0, 0.0));
    img
}

#[test]
fn pfm_bytes_of_a_2x1_image() {
    let img = Image::from_pixels(2, 1, vec![Rgb::new(1.0, 0.0, 0.0), Rgb::new(0.0, 0.5, 2.0)]);
    let bytes = encode_pfm(&img);
    let mut expected = b"PF\n2 1\n-1\n".to_vec();
    for v in [1.0f32, 0.0, 0.0, 0.0, 0.5, 2.0] {
        expected.extend_from_slice(&v.to_le_bytes());
    }
    assert_eq!(bytes, expected);
    // 1.0f32 little-endian is 00 00 80 3F.
    assert_eq!(&bytes[10..14], &[0x00, 0x00, 0x80, 0x3f]);
    assert_eq!(decode_pfm(&bytes).unwrap(), img);
}

#[test]
fn pfm_round_trip_and_orientation() {
    let dir = tmp_dir("pfm");
    let path = dir.join("a.pfm");
    let img = test_image(3, 2);
    write_image(&path, &img).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let header = b"PF\n3 2\n-1\n".len();
    // Rows are stored bottom to top: the top-left red pixel opens the second stored row.
    let red: Vec<u8> = [1.0f32, 0.0, 0.0].iter().flat_map(|v| v.to_le_bytes()).collect();
    assert_eq!(&bytes[header + 36..header + 48], &red[..]);
    let back = read_image(&path).unwrap();
    assert_eq!(back, img);
    assert_eq!(back.get(0, 0), Rgb::new(1.0, 0.0, 0.0));
    // No temporary file is left behind.
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("a.pfm")]);
}

#[test]
fn pfm_reads_big_endian_grey_and_scaled_files() {
    let mut be = b"PF\n1 2\n1.0\n".to_vec();
    for v in [1.0f32, 2.0, 3.0, 4.0, 5.0, 6.0] {
        be.extend_from_slice(&v.to_be_bytes());
    }
    let img = decode_pfm(&be).unwrap();
    // The first stored row is the bottom one.
    assert_eq!(img.get(0, 1), Rgb::new(1.0, 2.0, 3.0));
    assert_eq!(img.get(0, 0), Rgb::new(4.0, 5.0, 6.0));

    let mut grey = b"Pf\n2 1\n-1.000000\n".to_vec();
    for v in [0.25f32, 8.0] {
        grey.extend_from_slice(&v.to_le_bytes());
    }
    let img = decode_pfm(&grey).unwrap();
    assert_eq!(img.pixels, vec![Rgb::splat(0.25), Rgb::splat(8.0)]);

    // |scale| ≠ 1 multiplies the values, as pbrt-v3's ReadPFM does.
    let mut scaled = b"PF\n1 1\n-2\n".to_vec();
    for v in [1.0f32, 2.0, 3.0] {
        scaled.extend_from_slice(&v.to_le_bytes());
    }
    assert_eq!(decode_pfm(&scaled).unwrap().get(0, 0), Rgb::new(2.0, 4.0, 6.0));

    assert!(decode_pfm(b"P6\n1 1\n255\n").is_err());
    assert!(decode_pfm(b"PF\n2 2\n-1\n\0\0\0\0").is_err());
}

#[test]
fn exr_round_trip_and_half_rgba() {
    let dir = tmp_dir("exr");
    let path = dir.join("a.exr");
    let img = test_image(7, 5);
    write_image(&path, &img).unwrap();
    let back = read_image(&path).unwrap();
    assert_eq!(back, img);

    // A half-float RGBA file written by the exr crate itself.
    let half = dir.join("half.exr");
    exr::prelude::write_rgba_file(&half, 2, 2, |x, y| {
        let v = exr::prelude::f16::from_f32((x + 2 * y) as f32 * 0.5);
        (v, v, exr::prelude::f16::from_f32(1.0), exr::prelude::f16::from_f32(0.5))
    })
    .unwrap();
    let back = read_image(&half).unwrap();
    assert_eq!((back.width, back.height), (2, 2));
    assert_eq!(back.get(1, 1), Rgb::new(1.5, 1.5, 1.0));
    assert_eq!(back.get(1, 0), Rgb::new(0.5, 0.5, 1.0));
}

#[test]
fn png_is_8_bit_srgb() {
    assert_eq!(to_srgb8(0.5), 188);
    assert_eq!(to_srgb8(0.0), 0);
    assert_eq!(to_srgb8(1.0), 255);
    assert_eq!(to_srgb8(7.0), 255);
    assert_eq!(to_srgb8(-1.0), 0);
    assert_eq!(to_srgb8(f32::NAN), 0);
    let dir = tmp_dir("png");
    let path = dir.join("a.png");
    let img = Image::from_pixels(2, 1, vec![Rgb::new(0.5, 0.0, 2.0), Rgb::new(1.0, 0.2, -3.0)]);
    write_image(&path, &img).unwrap();
    let raw = image::open(&path).unwrap().to_rgb8();
    assert_eq!(raw.get_pixel(0, 0).0, [188, 0, 255]);
    assert_eq!(raw.get_pixel(1, 0).0, [255, to_srgb8(0.2), 0]);
    let back = read_image(&path).unwrap();
    assert!((back.get(0, 0).r - 0.5).abs() < 0.005, "{:?}", back.get(0, 0));
    assert_eq!(back.get(1, 0).r, 1.0);
    assert_eq!(back.get(0, 0).g, 0.0);
}

#[test]
fn errors_name_the_file() {
    let dir = tmp_dir("err");
    let img = Image::new(1, 1);
    let e = write_image(dir.join("a.jpg"), &img).unwrap_err().to_string();
    assert!(e.contains("a.jpg") && e.contains(".jpg"), "{e}");
    let e = write_image(dir.join("noext"), &img).unwrap_err().to_string();
    assert!(e.contains("noext"), "{e}");
    let e = read_image(dir.join("missing.pfm")).unwrap_err().to_string();
    assert!(e.contains("missing.pfm"), "{e}");
    let e = write_image(dir.join("no/such/dir/a.pfm"), &img)
        .unwrap_err()
        .to_string();
    assert!(e.contains("a.pfm"), "{e}");
    std::fs::write(dir.join("bad.pfm"), b"hello").unwrap();
    let e = read_image(dir.join("bad.pfm")).unwrap_err().to_string();
    assert!(e.contains("bad.pfm") && e.contains("PFM"), "{e}");
    std::fs::write(dir.join("bad.exr"), b"hello").unwrap();
    assert!(read_image(dir.join("bad.exr"))
        .unwrap_err()
        .to_string()
        .contains("bad.exr"));
}

fn shared_dir() -> Option<PathBuf> {
    let candidates = [
        std::env::var_os("MLT_SHARED_DIR").map(PathBuf::from),
        Some(PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared"))),
    ];
    candidates.into_iter().flatten().find(|d| d.join("references").is_dir())
}

#[test]
fn shared_pbrt_v3_references_read() {
    let Some(dir) = shared_dir() else {
        println!("skipped: shared references not found (set MLT_SHARED_DIR)");
        return;
    };
    let mut read = 0;
    for (name, w, h) in [
        ("cornell-box-256x256.pfm", 256, 256),
        ("veach-mis-320x180.pfm", 320, 180),
        ("veach-ajar-320x180.pfm", 320, 180),
        ("veach-bidir-256x256.pfm", 256, 256),
    ] {
        let path = dir.join("references").join(name);
        if !path.exists() {
            println!("skipped: {} not found", path.display());
            continue;
        }
        let img = read_image(&path).unwrap();
        assert_eq!((img.width, img.height), (w, h), "{name}");
        assert_eq!(img.count_nonfinite(), 0, "{name}");
        let m = img.mean();
        assert!(m.iter().all(|&c| c.is_finite() && c > 0.0), "{name}: {m:?}");
        println!("{name}: mean {m:?}, luminance {}", img.mean_luminance());
        // The 8-bit preview beside it must match our orientation (and not the flipped one).
        let png = path.with_extension("png");
        if png.exists() {
            let preview = image::open(&png).unwrap().to_rgb8();
            assert_eq!(preview.dimensions(), (w as u32, h as u32), "{name}");
            let diff = |flip: bool| {
                let mut d = 0.0f64;
                for y in 0..h {
                    for x in 0..w {
                        let p = img.get(x, if flip { h - 1 - y } else { y });
                        let q = preview.get_pixel(x as u32, y as u32).0;
                        for c in 0..3 {
                            d += (to_srgb8(p[c]) as f64 - q[c] as f64).abs();
                        }
                    }
                }
                d / (3 * w * h) as f64
            };
            let (straight, flipped) = (diff(false), diff(true));
            println!("  vs preview: mean |Δ| {straight:.3} (flipped {flipped:.3}) of 255");
            assert!(straight < 2.0 && straight < flipped, "{name}");
        }
        read += 1;
    }
    println!("read {read} reference images");
}
