//! A plain float RGB image.

use crate::spectrum::Rgb;

/// A linear RGB image, row-major with row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width · height` pixels, row-major, top row first.
    pub pixels: Vec<Rgb>,
}

impl Image {
    /// A black image.
    pub fn new(width: usize, height: usize) -> Image {
        Image {
            width,
            height,
            pixels: vec![Rgb::BLACK; width * height],
        }
    }

    /// An image from its pixels (row-major, top row first).
    ///
    /// # Panics
    /// If `pixels.len() != width · height`.
    pub fn from_pixels(width: usize, height: usize, pixels: Vec<Rgb>) -> Image {
        assert_eq!(
            pixels.len(),
            width * height,
            "Image::from_pixels: {} pixels for {width}×{height}",
            pixels.len()
        );
        Image { width, height, pixels }
    }

    /// The pixel at column `x`, row `y` (row 0 = top).
    pub fn get(&self, x: usize, y: usize) -> Rgb {
        self.pixels[y * self.width + x]
    }

    /// Sets the pixel at column `x`, row `y`.
    pub fn set(&mut self, x: usize, y: usize, v: Rgb) {
        self.pixels[y * self.width + x] = v;
    }

    /// True if the image has no pixel.
    pub fn is_empty(&self) -> bool {
        self.pixels.is_empty()
    }

    /// The sub-image `[x0, x1) × [y0, y1)`, clipped to the image.
    pub fn crop(&self, x0: usize, y0: usize, x1: usize, y1: usize) -> Image {
        let (x1, y1) = (x1.min(self.width), y1.min(self.height));
        let (x0, y0) = (x0.min(x1), y0.min(y1));
        let mut pixels = Vec::with_capacity((x1 - x0) * (y1 - y0));
        for y in y0..y1 {
            pixels.extend_from_slice(&self.pixels[y * self.width + x0..y * self.width + x1]);
        }
        Image::from_pixels(x1 - x0, y1 - y0, pixels)
    }

    /// Mean of each channel, in f64 (zeros for an empty image).
    pub fn mean(&self) -> [f64; 3] {
        let mut s = [0.0f64; 3];
        for p in &self.pixels {
            s[0] += p.r as f64;
            s[1] += p.g as f64;
            s[2] += p.b as f64;
        }
        let n = self.pixels.len().max(1) as f64;
        s.map(|v| v / n)
    }

    /// Mean luminance ([`Rgb::luminance`] weights), in f64.
    pub fn mean_luminance(&self) -> f64 {
        luminance64(self.mean())
    }

    /// Number of pixels with a NaN or infinite channel.
    pub fn count_nonfinite(&self) -> usize {
        self.pixels.iter().filter(|p| !p.is_finite()).count()
    }

    /// The largest `|self − reference| / |reference|` over every pixel and channel (a channel
    /// equal in both counts 0, a nonzero difference from 0 as huge, a NaN as infinite): how far two images
    /// that should agree to rounding are apart.
    ///
    /// # Panics
    /// If the sizes differ.
    pub fn max_relative_difference(&self, reference: &Image) -> f64 {
        assert_eq!(
            (self.width, self.height),
            (reference.width, reference.height),
            "image sizes differ"
        );
        let mut worst = 0.0f64;
        for (pa, pb) in self.pixels.iter().zip(&reference.pixels) {
            for (x, y) in [(pa.r, pb.r), (pa.g, pb.g), (pa.b, pb.b)] {
                let d = (x as f64 - y as f64).abs();
                if d.is_nan() {
                    return f64::INFINITY;
                }
                if d > 0.0 {
                    worst = worst.max(d / (y as f64).abs().max(f32::MIN_POSITIVE as f64));
                }
            }
        }
        worst
    }

    /// Every pixel multiplied by `s`.
    pub fn scaled(&self, s: f32) -> Image {
        Image::from_pixels(self.width, self.height, self.pixels.iter().map(|&p| p * s).collect())
    }
}

/// Luminance of an f64 RGB triple, with the weights of [`Rgb::luminance`].
pub fn luminance64(c: [f64; 3]) -> f64 {
    0.212671 * c[0] + 0.715160 * c[1] + 0.072169 * c[2]
}
