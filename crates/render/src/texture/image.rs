//! Image decoding (8-bit PNG/TGA through the `image` crate, EXR through `exr`, PFM by hand)
//! and the per-scene image cache.

use super::{TexValue, Wrap};
use crate::geometry::Vec2;
use crate::spectrum::{srgb_to_linear, Rgb};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A decoded image file: linear-or-encoded RGB values as stored, row 0 at the **bottom**
/// (flipped from the files' top-down order so that t = 0 is the lower edge, as pbrt-v3).
#[derive(Clone, Debug)]
pub struct RawImage {
    /// Width in texels.
    pub width: usize,
    /// Height in texels.
    pub height: usize,
    /// Texels, `texels[y * width + x]`, y = 0 the bottom row; 8-bit files as value / 255.
    pub texels: Vec<Rgb>,
}

/// Converted texels of one value type, ready for lookups (same layout as [`RawImage`]).
#[derive(Clone, Debug)]
pub struct Image<T> {
    /// Width in texels.
    pub width: usize,
    /// Height in texels.
    pub height: usize,
    /// Texels, y = 0 the bottom row.
    pub texels: Vec<T>,
}

impl<T: TexValue> Image<T> {
    /// The texel at integer coordinates with the wrap mode applied.
    pub fn texel(&self, x: i64, y: i64, wrap: Wrap) -> T {
        let (w, h) = (self.width as i64, self.height as i64);
        let (x, y) = match wrap {
            Wrap::Repeat => (x.rem_euclid(w), y.rem_euclid(h)),
            Wrap::Clamp => (x.clamp(0, w - 1), y.clamp(0, h - 1)),
            Wrap::Black => {
                if x < 0 || x >= w || y < 0 || y >= h {
                    return T::ZERO;
                }
                (x, y)
            }
        };
        self.texels[(y * w + x) as usize]
    }

    /// Bilinear interpolation at (s, t) ∈ [0, 1]² (texel centres at (i + ½)/n), as pbrt-v3's
    /// `MIPMap::Bilerp` on level 0.
    pub fn bilerp(&self, st: Vec2, wrap: Wrap) -> T {
        if !st.is_finite() {
            return T::ZERO;
        }
        let s = st.x * self.width as f32 - 0.5;
        let t = st.y * self.height as f32 - 0.5;
        let (s0, t0) = (s.floor(), t.floor());
        let (ds, dt) = (s - s0, t - t0);
        let (x, y) = (s0 as i64, t0 as i64);
        self.texel(x, y, wrap) * ((1.0 - ds) * (1.0 - dt))
            + self.texel(x, y + 1, wrap) * ((1.0 - ds) * dt)
            + self.texel(x + 1, y, wrap) * (ds * (1.0 - dt))
            + self.texel(x + 1, y + 1, wrap) * (ds * dt)
    }
}

/// Key of a converted image: path and conversion parameters (as pbrt-v3's `TexInfo`).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct ImageKey {
    path: PathBuf,
    gamma: bool,
    scale_bits: u32,
    invert: bool,
}

/// Decoded images by path, and their conversions by (path, gamma, scale, invert), so that a
/// file used by several textures is read once. Create one per scene load.
#[derive(Default, Debug)]
pub struct ImageCache {
    raw: HashMap<PathBuf, Arc<RawImage>>,
    pub(super) rgb: HashMap<ImageKey, Arc<Image<Rgb>>>,
    pub(super) float: HashMap<ImageKey, Arc<Image<f32>>>,
    /// How many files were decoded (for tests and statistics).
    pub files_read: usize,
}

impl ImageCache {
    /// An empty cache.
    pub fn new() -> ImageCache {
        ImageCache::default()
    }

    /// The decoded file at `path` (read on first use). Errors name the path.
    pub fn raw(&mut self, path: &Path) -> Result<Arc<RawImage>, String> {
        if let Some(r) = self.raw.get(path) {
            return Ok(r.clone());
        }
        let img = Arc::new(read_image(path)?);
        self.files_read += 1;
        self.raw.insert(path.to_path_buf(), img.clone());
        Ok(img)
    }

    /// The texels of `path` converted to `T` as pbrt-v3's `ImageTexture` does:
    /// v ← scale · (gamma ? sRGB⁻¹(v) : v) per channel (floats: of the luminance), then
    /// `invert` (pbrt-v4's option, not in v3) maps v ← max(0, 1 − v).
    pub fn get<T: TexValue>(
        &mut self,
        path: &Path,
        gamma: bool,
        scale: f32,
        invert: bool,
    ) -> Result<Arc<Image<T>>, String> {
        let key = ImageKey {
            path: path.to_path_buf(),
            gamma,
            scale_bits: scale.to_bits(),
            invert,
        };
        if let Some(i) = T::table(self).get(&key) {
            return Ok(i.clone());
        }
        let raw = self.raw(path)?;
        let srgb = Srgb8::new();
        let texels = raw
            .texels
            .iter()
            .map(|&c| {
                let v = T::from_rgb(c);
                let v = if gamma { v.map(|x| srgb.to_linear(x)) } else { v };
                let v = v * scale;
                if invert {
                    v.map(|x| (1.0 - x).max(0.0))
                } else {
                    v
                }
            })
            .collect();
        let img = Arc::new(Image {
            width: raw.width,
            height: raw.height,
            texels,
        });
        T::table(self).insert(key, img.clone());
        Ok(img)
    }
}

/// [`srgb_to_linear`] with the 256 levels of 8-bit files (which decode to k / 255) looked up:
/// the same values, without a `powf` per channel of every texel.
struct Srgb8 {
    linear: [f32; 256],
}

impl Srgb8 {
    fn new() -> Srgb8 {
        Srgb8 {
            linear: std::array::from_fn(|k| srgb_to_linear(k as f32 / 255.0)),
        }
    }
    #[inline]
    fn to_linear(&self, v: f32) -> f32 {
        let k = (v * 255.0).round();
        if (0.0..=255.0).contains(&k) && k / 255.0 == v {
            self.linear[k as usize]
        } else {
            srgb_to_linear(v)
        }
    }
}

/// Reads an image file by extension: `.exr` (linear half/float), `.pfm` (linear float), and
/// anything the `image` crate decodes (PNG, TGA: 8 or 16 bits per channel, as value / max).
/// The result has row 0 at the bottom.
pub fn read_image(path: &Path) -> Result<RawImage, String> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    let (w, h, mut texels) = match ext.as_str() {
        // Float formats: the film's readers (row 0 at the top, like the 8-bit path below).
        "exr" | "pfm" => {
            let img = crate::film::io::read_image(path).map_err(|e| format!("cannot read image {e}"))?;
            (img.width, img.height, img.pixels)
        }
        _ => {
            let img = ::image::open(path).map_err(|e| format!("cannot read image '{}': {e}", path.display()))?;
            let rgb = img.to_rgb32f();
            let (w, h) = (rgb.width() as usize, rgb.height() as usize);
            let texels = rgb.pixels().map(|p| Rgb::new(p[0], p[1], p[2])).collect::<Vec<_>>();
            (w, h, texels)
        }
    };
    if w == 0 || h == 0 || texels.len() != w * h {
        return Err(format!("image '{}' is empty or truncated", path.display()));
    }
    // Top-down → bottom-up.
    for y in 0..h / 2 {
        for x in 0..w {
            texels.swap(y * w + x, (h - 1 - y) * w + x);
        }
    }
    Ok(RawImage {
        width: w,
        height: h,
        texels,
    })
}
