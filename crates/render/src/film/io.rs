//! Reading and writing [`Image`]s: PFM, OpenEXR and PNG, chosen by the file extension.
//!
//! * `.pfm`: three (`PF`) or one (`Pf`) float channels. Written little-endian (scale −1), rows
//!   bottom to top as the format specifies. Read in either byte order; like pbrt-v3's
//!   `ReadPFM`, values are multiplied by `|scale|` when it is not 1, and a grey (`Pf`) image is
//!   replicated into the three channels.
//! * `.exr`: written as float (f32) RGB; read from the first layer with R, G, B channels (any
//!   sample type: half, float or u32; alpha, if present, is ignored).
//! * `.png`: written as 8-bit sRGB (`round(255 · srgb(clamp(v, 0, 1)))`, NaN → 0); read from 8-
//!   or 16-bit PNGs and decoded from sRGB to linear.
//!
//! Writes are atomic: the file is written to a temporary file in the same directory and then
//! renamed over the destination, so a crash never leaves a partial image behind.

use std::fs;
use std::io::{Cursor, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::film::image::Image;
use crate::spectrum::{linear_to_srgb, srgb_to_linear, Rgb};

/// An error reading or writing an image; it always names the file.
#[derive(Debug, thiserror::Error)]
#[error("{}: {message}", path.display())]
pub struct ImageError {
    /// The file.
    pub path: PathBuf,
    /// What went wrong.
    pub message: String,
}

impl ImageError {
    fn new(path: &Path, message: impl Into<String>) -> ImageError {
        ImageError {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }
}

/// The image file formats we know.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageFormat {
    /// Portable float map.
    Pfm,
    /// OpenEXR.
    Exr,
    /// 8-bit sRGB PNG.
    Png,
}

impl ImageFormat {
    /// The format for a path's extension (case-insensitive), or an error naming it.
    pub fn from_path(path: &Path) -> Result<ImageFormat, ImageError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
            .unwrap_or_default();
        match ext.as_str() {
            "pfm" => Ok(ImageFormat::Pfm),
            "exr" => Ok(ImageFormat::Exr),
            "png" => Ok(ImageFormat::Png),
            "" => Err(ImageError::new(path, "no file extension: expected .exr, .pfm or .png")),
            other => Err(ImageError::new(
                path,
                format!("unsupported image extension \".{other}\": expected .exr, .pfm or .png"),
            )),
        }
    }
}

/// Writes `image` to `path` in the format of its extension (`.exr`, `.pfm`, `.png`),
/// atomically.
pub fn write_image(path: impl AsRef<Path>, image: &Image) -> Result<(), ImageError> {
    let path = path.as_ref();
    let bytes = encode_image(path, image)?;
    write_atomic(path, &bytes)
}

/// Encodes `image` in the format of `path`'s extension, without writing anything.
pub fn encode_image(path: &Path, image: &Image) -> Result<Vec<u8>, ImageError> {
    match ImageFormat::from_path(path)? {
        ImageFormat::Pfm => Ok(encode_pfm(image)),
        ImageFormat::Exr => encode_exr(image).map_err(|m| ImageError::new(path, m)),
        ImageFormat::Png => encode_png(image).map_err(|m| ImageError::new(path, m)),
    }
}

/// Reads the image at `path`, in the format of its extension (`.exr`, `.pfm`, `.png`).
pub fn read_image(path: impl AsRef<Path>) -> Result<Image, ImageError> {
    let path = path.as_ref();
    match ImageFormat::from_path(path)? {
        ImageFormat::Pfm => {
            let bytes = fs::read(path).map_err(|e| ImageError::new(path, e.to_string()))?;
            decode_pfm(&bytes).map_err(|m| ImageError::new(path, format!("malformed PFM: {m}")))
        }
        ImageFormat::Exr => read_exr(path).map_err(|m| ImageError::new(path, m)),
        ImageFormat::Png => {
            let bytes = fs::read(path).map_err(|e| ImageError::new(path, e.to_string()))?;
            decode_png(&bytes).map_err(|m| ImageError::new(path, m))
        }
    }
}

/// Writes `bytes` to a temporary file next to `path`, flushes it, and renames it to `path`.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ImageError> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .ok_or_else(|| ImageError::new(path, "not a file path"))?
        .to_string_lossy();
    let tmp = dir.join(format!(
        ".{name}.tmp-{}-{}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let result = (|| -> std::io::Result<()> {
        let mut f = fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = fs::remove_file(&tmp);
        return Err(ImageError::new(path, e.to_string()));
    }
    Ok(())
}

/// Encodes a PFM: `PF\n<w> <h>\n-1\n`, then little-endian f32 RGB, bottom row first.
pub fn encode_pfm(image: &Image) -> Vec<u8> {
    let header = format!("PF\n{} {}\n-1\n", image.width, image.height);
    let mut out = Vec::with_capacity(header.len() + 12 * image.pixels.len());
    out.extend_from_slice(header.as_bytes());
    for y in (0..image.height).rev() {
        for x in 0..image.width {
            let p = image.get(x, y);
            for v in [p.r, p.g, p.b] {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
    out
}

/// Decodes a PFM (`PF` colour or `Pf` grey, either byte order).
pub fn decode_pfm(bytes: &[u8]) -> Result<Image, String> {
    let mut pos = 0usize;
    let mut token = |what: &str| -> Result<String, String> {
        while pos < bytes.len() && bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        let start = pos;
        while pos < bytes.len() && !bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        if start == pos {
            return Err(format!("truncated header: missing {what}"));
        }
        let t = String::from_utf8_lossy(&bytes[start..pos]).into_owned();
        Ok(t)
    };
    let magic = token("magic")?;
    let channels = match magic.as_str() {
        "PF" => 3,
        "Pf" => 1,
        m => return Err(format!("bad magic {m:?} (expected \"PF\" or \"Pf\")")),
    };
    let width: usize = token("width")?.parse().map_err(|e| format!("bad width: {e}"))?;
    let height: usize = token("height")?.parse().map_err(|e| format!("bad height: {e}"))?;
    let scale: f32 = token("scale")?.parse().map_err(|e| format!("bad scale: {e}"))?;
    if scale == 0.0 || !scale.is_finite() {
        return Err(format!("bad scale {scale}"));
    }
    // Exactly one whitespace character separates the header from the raster.
    pos += 1;
    let n = width
        .checked_mul(height)
        .and_then(|n| n.checked_mul(channels))
        .ok_or("image too large")?;
    let data = bytes.get(pos..).unwrap_or(&[]);
    if data.len() < 4 * n {
        return Err(format!(
            "truncated raster: {} bytes for {width}×{height}×{channels} floats",
            data.len()
        ));
    }
    let little = scale < 0.0;
    let abs_scale = scale.abs();
    let value = |i: usize| -> f32 {
        let b = [data[4 * i], data[4 * i + 1], data[4 * i + 2], data[4 * i + 3]];
        let v = if little {
            f32::from_le_bytes(b)
        } else {
            f32::from_be_bytes(b)
        };
        if abs_scale != 1.0 {
            v * abs_scale
        } else {
            v
        }
    };
    let mut img = Image::new(width, height);
    for fy in 0..height {
        // File row fy counts from the bottom.
        let y = height - 1 - fy;
        for x in 0..width {
            let i = (fy * width + x) * channels;
            let p = if channels == 3 {
                Rgb::new(value(i), value(i + 1), value(i + 2))
            } else {
                Rgb::splat(value(i))
            };
            img.set(x, y, p);
        }
    }
    Ok(img)
}

fn encode_exr(image: &Image) -> Result<Vec<u8>, String> {
    use exr::prelude::{SpecificChannels, WritableImage};
    let channels = SpecificChannels::rgb(|p: exr::math::Vec2<usize>| {
        let c = image.get(p.0, p.1);
        (c.r, c.g, c.b)
    });
    let img = exr::prelude::Image::from_channels((image.width, image.height), channels);
    let mut buf = Cursor::new(Vec::new());
    img.write()
        .to_buffered(&mut buf)
        .map_err(|e| format!("EXR encoding failed: {e}"))?;
    Ok(buf.into_inner())
}

fn read_exr(path: &Path) -> Result<Image, String> {
    let img = exr::prelude::read_first_rgba_layer_from_file(
        path,
        |res, _| Image::new(res.width(), res.height()),
        |img: &mut Image, pos, (r, g, b, _a): (f32, f32, f32, f32)| {
            img.set(pos.x(), pos.y(), Rgb::new(r, g, b));
        },
    )
    .map_err(|e| format!("cannot read EXR: {e}"))?;
    Ok(img.layer_data.channel_data.pixels)
}

/// The 8-bit sRGB code of a linear value (clamped to [0, 1]; NaN → 0), as pbrt-v3 writes
/// 8-bit images: `255 · srgb(v) + 0.5`, truncated.
pub fn to_srgb8(v: f32) -> u8 {
    let v = if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) };
    (255.0 * linear_to_srgb(v) + 0.5).clamp(0.0, 255.0) as u8
}

fn encode_png(image: &Image) -> Result<Vec<u8>, String> {
    use image::ImageEncoder;
    let mut raw = Vec::with_capacity(3 * image.pixels.len());
    for p in &image.pixels {
        raw.extend([to_srgb8(p.r), to_srgb8(p.g), to_srgb8(p.b)]);
    }
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(
            &raw,
            image.width as u32,
            image.height as u32,
            image::ExtendedColorType::Rgb8,
        )
        .map_err(|e| format!("PNG encoding failed: {e}"))?;
    Ok(out)
}

fn decode_png(bytes: &[u8]) -> Result<Image, String> {
    let dynimg = image::load_from_memory_with_format(bytes, image::ImageFormat::Png)
        .map_err(|e| format!("cannot read PNG: {e}"))?;
    let rgb = dynimg.into_rgb32f();
    let (w, h) = (rgb.width() as usize, rgb.height() as usize);
    let pixels = rgb
        .pixels()
        .map(|p| Rgb::new(srgb_to_linear(p.0[0]), srgb_to_linear(p.0[1]), srgb_to_linear(p.0[2])))
        .collect();
    Ok(Image::from_pixels(w, h, pixels))
}
