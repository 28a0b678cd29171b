//! Pixel reconstruction filters, as pbrt-v3's `src/filters/*`.
//!
//! Every filter is separable-in-shape with a rectangular support `[-radius.x, radius.x] ×
//! [-radius.y, radius.y]`, evaluated at an offset `p` from the pixel centre. The film never
//! evaluates the filter directly: like pbrt-v3 it uses a [`FilterTable`] of 16 × 16 values over
//! the positive quadrant, sampled at cell centres, and looks offsets up by truncation, so that
//! our weights are bit-for-bit the ones pbrt-v3 uses (up to the f32 evaluation of the filter).

use glam::Vec2;

/// Width (and height) of the precomputed filter table, as pbrt-v3's `filterTableWidth`.
pub const FILTER_TABLE_WIDTH: usize = 16;

/// A pixel reconstruction filter (pbrt-v3's `Filter` subclasses).
///
/// `radius` is pbrt-v3's `xwidth`/`ywidth` (a half-width, despite the name).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Filter {
    /// `"box"`: 1 everywhere inside the support (default radius 0.5).
    Box {
        /// Half-widths of the support.
        radius: Vec2,
    },
    /// `"triangle"`: `max(0, rx - |x|) · max(0, ry - |y|)` (default radius 2).
    Triangle {
        /// Half-widths of the support.
        radius: Vec2,
    },
    /// `"gaussian"`: `max(0, e^{-α x²} - e^{-α rx²}) · (same in y)` (default radius 2, α 2).
    Gaussian {
        /// Half-widths of the support.
        radius: Vec2,
        /// Falloff rate α.
        alpha: f32,
    },
    /// `"mitchell"`: the Mitchell–Netravali cubic with parameters B and C, scaled so that its
    /// support `[-2, 2]` maps to `[-radius, radius]` (default radius 2, B = C = 1/3).
    Mitchell {
        /// Half-widths of the support.
        radius: Vec2,
        /// Mitchell–Netravali B.
        b: f32,
        /// Mitchell–Netravali C.
        c: f32,
    },
    /// `"sinc"`: the Lanczos-windowed sinc `sinc(x) · sinc(x / τ)` for `|x| ≤ radius`
    /// (default radius 4, τ 3).
    LanczosSinc {
        /// Half-widths of the support.
        radius: Vec2,
        /// Number of sinc lobes of the window, τ.
        tau: f32,
    },
}

impl Default for Filter {
    /// pbrt-v3's default filter when a scene has no `PixelFilter`: a box of radius 0.5.
    fn default() -> Filter {
        Filter::box_filter(Vec2::splat(0.5))
    }
}

fn sinc(x: f32) -> f32 {
    let x = x.abs();
    if x < 1e-5 {
        1.0
    } else {
        (std::f32::consts::PI * x).sin() / (std::f32::consts::PI * x)
    }
}

fn windowed_sinc(x: f32, radius: f32, tau: f32) -> f32 {
    let x = x.abs();
    if x > radius {
        0.0
    } else {
        sinc(x) * sinc(x / tau)
    }
}

fn mitchell_1d(x: f32, b: f32, c: f32) -> f32 {
    let x = (2.0 * x).abs();
    if x > 1.0 {
        ((-b - 6.0 * c) * x * x * x + (6.0 * b + 30.0 * c) * x * x + (-12.0 * b - 48.0 * c) * x + (8.0 * b + 24.0 * c))
            * (1.0 / 6.0)
    } else {
        ((12.0 - 9.0 * b - 6.0 * c) * x * x * x + (-18.0 + 12.0 * b + 6.0 * c) * x * x + (6.0 - 2.0 * b)) * (1.0 / 6.0)
    }
}

fn gaussian_1d(d: f32, alpha: f32, radius: f32) -> f32 {
    let expv = (-alpha * radius * radius).exp();
    ((-alpha * d * d).exp() - expv).max(0.0)
}

impl Filter {
    /// A box filter.
    pub fn box_filter(radius: Vec2) -> Filter {
        Filter::Box { radius }
    }
    /// A triangle (tent) filter.
    pub fn triangle(radius: Vec2) -> Filter {
        Filter::Triangle { radius }
    }
    /// A truncated Gaussian with its value at the radius subtracted (so it reaches 0 there).
    pub fn gaussian(radius: Vec2, alpha: f32) -> Filter {
        Filter::Gaussian { radius, alpha }
    }
    /// A Mitchell–Netravali filter.
    pub fn mitchell(radius: Vec2, b: f32, c: f32) -> Filter {
        Filter::Mitchell { radius, b, c }
    }
    /// A Lanczos-windowed sinc filter (pbrt-v3's `"sinc"`).
    pub fn lanczos_sinc(radius: Vec2, tau: f32) -> Filter {
        Filter::LanczosSinc { radius, tau }
    }

    /// pbrt-v3's name of the filter (`"box"`, `"triangle"`, `"gaussian"`, `"mitchell"`,
    /// `"sinc"`).
    pub fn name(&self) -> &'static str {
        match self {
            Filter::Box { .. } => "box",
            Filter::Triangle { .. } => "triangle",
            Filter::Gaussian { .. } => "gaussian",
            Filter::Mitchell { .. } => "mitchell",
            Filter::LanczosSinc { .. } => "sinc",
        }
    }

    /// pbrt-v3's default `xwidth` = `ywidth` for a filter name, or `None` for an unknown name.
    pub fn default_radius(name: &str) -> Option<f32> {
        Some(match name {
            "box" => 0.5,
            "triangle" | "gaussian" | "mitchell" => 2.0,
            "sinc" => 4.0,
            _ => return None,
        })
    }

    /// Half-widths of the filter's support.
    pub fn radius(&self) -> Vec2 {
        match *self {
            Filter::Box { radius }
            | Filter::Triangle { radius }
            | Filter::Gaussian { radius, .. }
            | Filter::Mitchell { radius, .. }
            | Filter::LanczosSinc { radius, .. } => radius,
        }
    }

    /// The filter's value at offset `p` from the pixel centre (pbrt-v3's `Evaluate`). Like
    /// pbrt-v3, callers are expected to pass `p` inside the support; outside it the box filter
    /// still returns 1 and the Mitchell filter its polynomial continuation, as pbrt-v3's do.
    pub fn evaluate(&self, p: Vec2) -> f32 {
        match *self {
            Filter::Box { .. } => 1.0,
            Filter::Triangle { radius } => (radius.x - p.x.abs()).max(0.0) * (radius.y - p.y.abs()).max(0.0),
            Filter::Gaussian { radius, alpha } => gaussian_1d(p.x, alpha, radius.x) * gaussian_1d(p.y, alpha, radius.y),
            Filter::Mitchell { radius, b, c } => {
                // pbrt-v3 multiplies by the inverse radius; keep its rounding.
                let inv = Vec2::new(1.0 / radius.x, 1.0 / radius.y);
                mitchell_1d(p.x * inv.x, b, c) * mitchell_1d(p.y * inv.y, b, c)
            }
            Filter::LanczosSinc { radius, tau } => {
                windowed_sinc(p.x, radius.x, tau) * windowed_sinc(p.y, radius.y, tau)
            }
        }
    }

    /// The 16 × 16 table of filter values the film uses (pbrt-v3's `filterTable`).
    pub fn table(&self) -> FilterTable {
        FilterTable::new(self)
    }
}

/// pbrt-v3's precomputed filter table: `values[y * 16 + x]` is the filter at
/// `((x + 0.5) · rx / 16, (y + 0.5) · ry / 16)`, covering the positive quadrant of the support
/// (the filters are symmetric).
#[derive(Clone, Debug, PartialEq)]
pub struct FilterTable {
    /// Half-widths of the filter's support.
    pub radius: Vec2,
    /// `1 / radius`, per axis.
    pub inv_radius: Vec2,
    /// The tabulated values, row-major (`y * 16 + x`).
    pub values: [f32; FILTER_TABLE_WIDTH * FILTER_TABLE_WIDTH],
}

impl FilterTable {
    /// Tabulates `filter` as pbrt-v3's `Film` constructor does.
    pub fn new(filter: &Filter) -> FilterTable {
        let radius = filter.radius();
        let w = FILTER_TABLE_WIDTH;
        let mut values = [0.0; FILTER_TABLE_WIDTH * FILTER_TABLE_WIDTH];
        for y in 0..w {
            for x in 0..w {
                let p = Vec2::new(
                    (x as f32 + 0.5) * radius.x / w as f32,
                    (y as f32 + 0.5) * radius.y / w as f32,
                );
                values[y * w + x] = filter.evaluate(p);
            }
        }
        FilterTable {
            radius,
            inv_radius: Vec2::new(1.0 / radius.x, 1.0 / radius.y),
            values,
        }
    }

    /// Table index along one axis for a signed offset `d` from the pixel centre, in pixels
    /// (pbrt-v3: `min(floor(|d · inv_radius · 16|), 15)`).
    #[inline]
    pub fn index(d: f32, inv_radius: f32) -> usize {
        let f = (d * inv_radius * FILTER_TABLE_WIDTH as f32).abs();
        (f.floor() as usize).min(FILTER_TABLE_WIDTH - 1)
    }

    /// The tabulated weight for an offset `(dx, dy)` from the pixel centre (inside the
    /// support), exactly as pbrt-v3's `FilmTile::AddSample` looks it up.
    #[inline]
    pub fn weight(&self, dx: f32, dy: f32) -> f32 {
        let ix = Self::index(dx, self.inv_radius.x);
        let iy = Self::index(dy, self.inv_radius.y);
        self.values[iy * FILTER_TABLE_WIDTH + ix]
    }

    /// The integral of the piecewise-constant tabulated filter over its whole support
    /// (four quadrants): `4 · Σ values · (rx / 16) · (ry / 16)`.
    pub fn integral(&self) -> f64 {
        let cell =
            (self.radius.x as f64 / FILTER_TABLE_WIDTH as f64) * (self.radius.y as f64 / FILTER_TABLE_WIDTH as f64);
        4.0 * cell * self.values.iter().map(|&v| v as f64).sum::<f64>()
    }
}
