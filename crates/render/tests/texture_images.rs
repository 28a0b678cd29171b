//! Image textures: 8-bit sRGB decoding and the vertical flip (PNG and TGA, both TGA origins),
//! wrap modes, the cache, missing files; checkerboard, scale and mix. All checks are exact
//! (deterministic arithmetic), with tolerances of f32 rounding only.

use glam::{Vec2, Vec3};
use render::interaction::{Shading, SurfaceInteraction};
use render::spectrum::srgb_to_linear;
use render::texture::{ImageCache, Mapping2D, Texture, Wrap};
use render::Rgb;
use std::path::{Path, PathBuf};
use std::sync::Arc;

fn si_at(u: f32, v: f32) -> SurfaceInteraction {
    SurfaceInteraction {
        p: Vec3::ZERO,
        n: Vec3::Z,
        uv: Vec2::new(u, v),
        dpdu: Vec3::X,
        dpdv: Vec3::Y,
        shading: Shading {
            n: Vec3::Z,
            dpdu: Vec3::X,
        },
        wo: Vec3::Z,
        t: 1.0,
        prim: 0,
    }
}

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("texture_tests_{}_{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

// The 2×2 test image, top row first: red, green / blue, grey 128.
const TOP_LEFT: [u8; 3] = [255, 0, 0];
const TOP_RIGHT: [u8; 3] = [0, 255, 0];
const BOTTOM_LEFT: [u8; 3] = [0, 0, 255];
const BOTTOM_RIGHT: [u8; 3] = [128, 128, 128];

fn write_png(path: &Path) {
    let mut img = image::RgbImage::new(2, 2);
    img.put_pixel(0, 0, image::Rgb(TOP_LEFT));
    img.put_pixel(1, 0, image::Rgb(TOP_RIGHT));
    img.put_pixel(0, 1, image::Rgb(BOTTOM_LEFT));
    img.put_pixel(1, 1, image::Rgb(BOTTOM_RIGHT));
    img.save(path).unwrap();
}

/// An uncompressed 24-bit BGR TGA with a TGA 2.0 footer, stored top-down (descriptor bit 5)
/// like veach-ajar's, or bottom-up.
fn write_tga(path: &Path, top_down: bool) {
    let mut b = vec![0u8, 0, 2, 0, 0, 0, 0, 0, 0, 0, 0, 0, 2, 0, 2, 0, 24];
    b.push(if top_down { 0x20 } else { 0x00 });
    let rows: [[[u8; 3]; 2]; 2] = if top_down {
        [[TOP_LEFT, TOP_RIGHT], [BOTTOM_LEFT, BOTTOM_RIGHT]]
    } else {
        [[BOTTOM_LEFT, BOTTOM_RIGHT], [TOP_LEFT, TOP_RIGHT]]
    };
    for row in rows {
        for px in row {
            b.extend_from_slice(&[px[2], px[1], px[0]]);
        }
    }
    b.extend_from_slice(&[0u8; 8]);
    b.extend_from_slice(b"TRUEVISION-XFILE.\0");
    std::fs::write(path, b).unwrap();
}

fn lin(c: [u8; 3]) -> Rgb {
    Rgb::new(
        srgb_to_linear(c[0] as f32 / 255.0),
        srgb_to_linear(c[1] as f32 / 255.0),
        srgb_to_linear(c[2] as f32 / 255.0),
    )
}

fn close(a: Rgb, b: Rgb) -> bool {
    (a.r - b.r).abs() < 1e-5 && (a.g - b.g).abs() < 1e-5 && (a.b - b.b).abs() < 1e-5
}

fn check_orientation(path: &Path, cache: &mut ImageCache) {
    let img = cache.get::<Rgb>(path, true, 1.0, false).unwrap();
    let tex = Texture::Image {
        mapping: Mapping2D::default(),
        image: img,
        wrap: Wrap::Repeat,
    };
    // Texel centres: uv (0.25, 0.25) is the lower-left texel.
    let at = |u, v| tex.evaluate(&si_at(u, v));
    assert!(close(at(0.25, 0.25), lin(BOTTOM_LEFT)), "{}", path.display());
    assert!(close(at(0.75, 0.25), lin(BOTTOM_RIGHT)), "{}", path.display());
    assert!(close(at(0.25, 0.75), lin(TOP_LEFT)), "{}", path.display());
    assert!(close(at(0.75, 0.75), lin(TOP_RIGHT)), "{}", path.display());
    // sRGB decode of 128: 0.2158605.
    assert!((at(0.75, 0.25).g - 0.215_860_5).abs() < 1e-5);
    // Bilinear halfway between the two bottom texels.
    let mid = at(0.5, 0.25);
    let e = (lin(BOTTOM_LEFT) + lin(BOTTOM_RIGHT)) * 0.5;
    assert!(close(mid, e), "{mid:?} vs {e:?}");
}

#[test]
fn png_and_tga_decode_as_srgb_with_lower_left_origin() {
    let d = tmpdir("orient");
    let mut cache = ImageCache::new();
    let png = d.join("a.png");
    write_png(&png);
    check_orientation(&png, &mut cache);
    let tga_td = d.join("top down.tga");
    write_tga(&tga_td, true);
    check_orientation(&tga_td, &mut cache);
    let tga_bu = d.join("b.tga");
    write_tga(&tga_bu, false);
    check_orientation(&tga_bu, &mut cache);
    // Linear (gamma false), scaled, and float (luminance) conversions.
    let raw = cache.get::<Rgb>(&png, false, 2.0, false).unwrap();
    assert!((raw.texels[0].b - 2.0).abs() < 1e-6); // bottom-left blue, scale 2
    let f = cache.get::<f32>(&png, true, 1.0, false).unwrap();
    // pbrt-v3 takes the luminance of the stored values, then decodes it.
    assert!((f.texels[0] - srgb_to_linear(Rgb::new(0.0, 0.0, 1.0).luminance())).abs() < 1e-6);
    let inv = cache.get::<Rgb>(&png, false, 1.0, true).unwrap();
    assert!((inv.texels[0].b - 0.0).abs() < 1e-6 && (inv.texels[0].r - 1.0).abs() < 1e-6);
    // Each file decoded once despite several conversions.
    assert_eq!(cache.files_read, 3);
}

#[test]
fn wrap_modes() {
    let d = tmpdir("wrap");
    let png = d.join("w.png");
    write_png(&png);
    let mut cache = ImageCache::new();
    let img = cache.get::<Rgb>(&png, true, 1.0, false).unwrap();
    let tex = |wrap| Texture::Image {
        mapping: Mapping2D::default(),
        image: img.clone(),
        wrap,
    };
    let ev = |t: &Texture<Rgb>, u, v| t.evaluate(&si_at(u, v));
    // s = 1.25 → repeat gives the texel at 0.25; clamp the right column; black nothing.
    assert!(close(ev(&tex(Wrap::Repeat), 1.25, 0.25), lin(BOTTOM_LEFT)));
    assert!(close(ev(&tex(Wrap::Clamp), 1.25, 0.25), lin(BOTTOM_RIGHT)));
    assert!(close(ev(&tex(Wrap::Clamp), -3.0, 5.0), lin(TOP_LEFT)));
    assert!(ev(&tex(Wrap::Black), -0.75, 0.25).is_black());
    assert!(close(ev(&tex(Wrap::Repeat), -0.75, 0.25), lin(BOTTOM_LEFT)));
    // Black at the edge: half of the border texel blends with zero.
    let e = ev(&tex(Wrap::Black), 0.0, 0.25);
    assert!(close(e, lin(BOTTOM_LEFT) * 0.5), "{e:?}");
}

#[test]
fn missing_and_bad_files_are_errors_naming_the_path() {
    let mut cache = ImageCache::new();
    let p = Path::new("/nonexistent/dir/missing texture.png");
    let e = cache.get::<Rgb>(p, true, 1.0, false).unwrap_err();
    assert!(e.contains("/nonexistent/dir/missing texture.png"), "{e}");
    let d = tmpdir("bad");
    let bad = d.join("bad.tga");
    std::fs::write(&bad, b"not an image").unwrap();
    let e = cache.get::<Rgb>(&bad, true, 1.0, false).unwrap_err();
    assert!(e.contains("bad.tga"), "{e}");
    let pfm = d.join("bad.pfm");
    std::fs::write(&pfm, b"PF\n2 2\n-1\n\0\0").unwrap();
    assert!(cache
        .get::<Rgb>(&pfm, false, 1.0, false)
        .unwrap_err()
        .contains("bad.pfm"));
}

#[test]
fn pfm_is_linear_and_bottom_up() {
    let d = tmpdir("pfm");
    let p = d.join("a.pfm");
    let mut b = b"PF\n2 1\n-1.0\n".to_vec();
    for v in [0.5f32, 2.0, 3.0, 4.0, 5.0, 6.0] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    std::fs::write(&p, b).unwrap();
    let mut cache = ImageCache::new();
    let img = cache.get::<Rgb>(&p, false, 1.0, false).unwrap();
    assert_eq!((img.width, img.height), (2, 1));
    assert_eq!(img.texels[0], Rgb::new(0.5, 2.0, 3.0));
    // 1×2: PFM stores the bottom row first, which must stay row 0 (uv v = 0 at the bottom).
    let p = d.join("b.pfm");
    let mut b = b"PF\n1 2\n-1.0\n".to_vec();
    for v in [1.0f32, 1.0, 1.0, 7.0, 7.0, 7.0] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    std::fs::write(&p, b).unwrap();
    let img = cache.get::<Rgb>(&p, false, 1.0, false).unwrap();
    assert_eq!(img.texels[0], Rgb::splat(1.0), "bottom row");
    assert_eq!(img.texels[1], Rgb::splat(7.0), "top row");
}

#[test]
fn checkerboard_scale_mix() {
    let a = Texture::constant(Rgb::new(1.0, 0.5, 0.25));
    let b = Texture::constant(Rgb::splat(0.0));
    let cb = Texture::Checkerboard {
        mapping: Mapping2D::Uv {
            su: 4.0,
            sv: 4.0,
            du: 0.0,
            dv: 0.0,
        },
        tex1: a.clone(),
        tex2: b.clone(),
    };
    assert_eq!(cb.evaluate(&si_at(0.1, 0.1)), a.evaluate(&si_at(0.0, 0.0)));
    assert!(cb.evaluate(&si_at(0.3, 0.1)).is_black());
    assert!(!cb.evaluate(&si_at(0.3, 0.3)).is_black());
    assert!(cb.evaluate(&si_at(-0.1, 0.1)).is_black()); // ⌊−0.4⌋ + ⌊0.4⌋ = −1: odd
    let s = Texture::Scale(a.clone(), Texture::constant(Rgb::splat(2.0)));
    assert_eq!(s.evaluate(&si_at(0.0, 0.0)), Rgb::new(2.0, 1.0, 0.5));
    let m = Texture::Mix {
        tex1: a.clone(),
        tex2: Texture::constant(Rgb::WHITE),
        amount: Texture::constant(0.25f32),
    };
    let v = m.evaluate(&si_at(0.0, 0.0));
    assert!(close(v, Rgb::new(1.0, 0.625, 0.4375)), "{v:?}");
    let f: Arc<Texture<f32>> = Texture::constant(0.5);
    assert_eq!(Texture::Scale(f.clone(), f).evaluate(&si_at(0.0, 0.0)), 0.25);
}

/// veach-ajar's textures decode (24-bit BGR, top-left origin, TGA 2.0 footer, a space in one
/// file name) to finite values in [0, 1]; skipped if the scene is not present.
#[test]
fn veach_ajar_tgas_decode() {
    let dir = Path::new("/work/shared/scenes/veach-ajar/textures");
    if !dir.exists() {
        return;
    }
    let mut cache = ImageCache::new();
    for name in [
        "Good Textures_005844.tga",
        "cherry-wood-texture.tga",
        "landscape-with-a-lake.tga",
    ] {
        let img = cache.get::<Rgb>(&dir.join(name), true, 1.0, false).unwrap();
        assert!(img.width > 1 && img.height > 1);
        assert!(img
            .texels
            .iter()
            .all(|c| c.is_finite() && !c.has_negative() && c.max_component() <= 1.0));
    }
}
