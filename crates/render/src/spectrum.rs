//! RGB "spectra": pbrt-v3 renders in RGB by default, and so do we.

use std::ops::{Add, AddAssign, Div, DivAssign, Index, Mul, MulAssign, Sub};

/// A linear RGB triple (radiance, reflectance, importance, throughput).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Rgb {
    /// Red.
    pub r: f32,
    /// Green.
    pub g: f32,
    /// Blue.
    pub b: f32,
}

/// The spectrum type of the renderer.
pub type Spectrum = Rgb;

impl Rgb {
    /// Black.
    pub const BLACK: Rgb = Rgb::splat(0.0);
    /// White (1, 1, 1).
    pub const WHITE: Rgb = Rgb::splat(1.0);

    /// A new triple.
    pub const fn new(r: f32, g: f32, b: f32) -> Rgb {
        Rgb { r, g, b }
    }
    /// The same value in every channel.
    pub const fn splat(v: f32) -> Rgb {
        Rgb { r: v, g: v, b: v }
    }
    /// From an `[r, g, b]` array of f64 (the parser's values).
    pub fn from_f64(v: [f64; 3]) -> Rgb {
        Rgb::new(v[0] as f32, v[1] as f32, v[2] as f32)
    }
    /// True if every channel is exactly zero.
    pub fn is_black(&self) -> bool {
        self.r == 0.0 && self.g == 0.0 && self.b == 0.0
    }
    /// True if every channel is finite.
    pub fn is_finite(&self) -> bool {
        self.r.is_finite() && self.g.is_finite() && self.b.is_finite()
    }
    /// True if any channel is negative.
    pub fn has_negative(&self) -> bool {
        self.r < 0.0 || self.g < 0.0 || self.b < 0.0
    }
    /// Luminance Y of linear sRGB primaries (the weights pbrt-v3 uses for `y()`).
    pub fn luminance(&self) -> f32 {
        0.212671 * self.r + 0.715160 * self.g + 0.072169 * self.b
    }
    /// Largest channel.
    pub fn max_component(&self) -> f32 {
        self.r.max(self.g).max(self.b)
    }
    /// Mean of the channels.
    pub fn average(&self) -> f32 {
        (self.r + self.g + self.b) / 3.0
    }
    /// Channel-wise map.
    pub fn map(self, f: impl Fn(f32) -> f32) -> Rgb {
        Rgb::new(f(self.r), f(self.g), f(self.b))
    }
    /// Channel-wise square root.
    pub fn sqrt(self) -> Rgb {
        self.map(f32::sqrt)
    }
    /// Channel-wise exponential.
    pub fn exp(self) -> Rgb {
        self.map(f32::exp)
    }
    /// Channel-wise clamp to `[lo, hi]`.
    pub fn clamp(self, lo: f32, hi: f32) -> Rgb {
        self.map(|v| v.clamp(lo, hi))
    }
    /// As an array.
    pub fn to_array(self) -> [f32; 3] {
        [self.r, self.g, self.b]
    }
}

impl Index<usize> for Rgb {
    type Output = f32;
    fn index(&self, i: usize) -> &f32 {
        match i {
            0 => &self.r,
            1 => &self.g,
            _ => &self.b,
        }
    }
}

impl Add for Rgb {
    type Output = Rgb;
    fn add(self, o: Rgb) -> Rgb {
        Rgb::new(self.r + o.r, self.g + o.g, self.b + o.b)
    }
}
impl AddAssign for Rgb {
    fn add_assign(&mut self, o: Rgb) {
        *self = *self + o;
    }
}
impl Sub for Rgb {
    type Output = Rgb;
    fn sub(self, o: Rgb) -> Rgb {
        Rgb::new(self.r - o.r, self.g - o.g, self.b - o.b)
    }
}
impl Mul for Rgb {
    type Output = Rgb;
    fn mul(self, o: Rgb) -> Rgb {
        Rgb::new(self.r * o.r, self.g * o.g, self.b * o.b)
    }
}
impl MulAssign for Rgb {
    fn mul_assign(&mut self, o: Rgb) {
        *self = *self * o;
    }
}
impl Mul<f32> for Rgb {
    type Output = Rgb;
    fn mul(self, s: f32) -> Rgb {
        Rgb::new(self.r * s, self.g * s, self.b * s)
    }
}
impl Mul<Rgb> for f32 {
    type Output = Rgb;
    fn mul(self, c: Rgb) -> Rgb {
        c * self
    }
}
impl MulAssign<f32> for Rgb {
    fn mul_assign(&mut self, s: f32) {
        *self = *self * s;
    }
}
impl Div for Rgb {
    type Output = Rgb;
    fn div(self, o: Rgb) -> Rgb {
        let d = |a: f32, b: f32| if b != 0.0 { a / b } else { 0.0 };
        Rgb::new(d(self.r, o.r), d(self.g, o.g), d(self.b, o.b))
    }
}
impl Div<f32> for Rgb {
    type Output = Rgb;
    fn div(self, s: f32) -> Rgb {
        let inv = 1.0 / s;
        self * inv
    }
}
impl DivAssign<f32> for Rgb {
    fn div_assign(&mut self, s: f32) {
        *self = *self / s;
    }
}

/// The sRGB transfer function (linear → encoded), for 8-bit output.
pub fn linear_to_srgb(v: f32) -> f32 {
    if v <= 0.0031308 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// The inverse sRGB transfer function (encoded → linear), for 8-bit textures.
pub fn srgb_to_linear(v: f32) -> f32 {
    if v <= 0.04045 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}
