//! Participating media (PBRT 3rd ed. ch. 11 and §15.2): what a medium must provide (free-flight
//! sampling, transmittance, a phase function), pbrt-v3's homogeneous and grid media, the
//! Henyey–Greenstein phase function, and the interface a surface puts between two media.
//!
//! Distances are world distances along rays with unit directions, as everywhere in the
//! renderer. Random numbers come from the caller (`u`, a stream of uniform numbers in [0, 1)):
//! delta and ratio tracking use as many as their tentative collisions need.

mod grid;
mod homogeneous;
mod phase;
mod preset;

pub use grid::GridDensityMedium;
pub use homogeneous::HomogeneousMedium;
pub use phase::{phase_hg, HenyeyGreenstein, PhaseSample};
pub use preset::{measured_medium, MEASURED_MEDIA};

use crate::geometry::{Ray, Vec3};
use crate::spectrum::Rgb;

/// The outcome of free-flight sampling along a ray segment.
#[derive(Clone, Copy, Debug)]
pub struct MediumSample {
    /// Distance to the sampled scattering point, or the segment's end if none.
    pub t: f32,
    /// True if a scattering event was sampled inside the segment.
    pub scattered: bool,
    /// The throughput weight: transmittance (times σs at a scattering point) over the density
    /// of what was sampled. Multiply the path throughput by it.
    pub beta: Rgb,
}

/// Which kind of medium, with its data.
#[derive(Clone, Debug, PartialEq)]
pub enum MediumKind {
    /// Constant coefficients.
    Homogeneous(HomogeneousMedium),
    /// A density grid.
    Grid(GridDensityMedium),
}

/// A participating medium: its coefficients and its phase function.
#[derive(Clone, Debug, PartialEq)]
pub struct Medium {
    /// The coefficients.
    pub kind: MediumKind,
    /// The phase function.
    pub phase: HenyeyGreenstein,
}

impl Medium {
    /// A homogeneous medium.
    pub fn homogeneous(sigma_a: Rgb, sigma_s: Rgb, g: f32) -> Medium {
        Medium {
            kind: MediumKind::Homogeneous(HomogeneousMedium::new(sigma_a, sigma_s)),
            phase: HenyeyGreenstein::new(g),
        }
    }

    /// The transmittance `Tr` along `ray` (unit direction) over `(0, t_max)`: exact for a
    /// homogeneous medium, an unbiased ratio-tracking estimate for a grid.
    #[inline]
    pub fn tr(&self, ray: &Ray, t_max: f32, u: &mut impl FnMut() -> f32) -> Rgb {
        match &self.kind {
            MediumKind::Homogeneous(m) => m.tr(t_max),
            MediumKind::Grid(m) => m.tr(ray, t_max, u),
        }
    }

    /// Samples a scattering point along `ray` within `(0, t_max)` (free-flight sampling for a
    /// homogeneous medium, delta tracking for a grid); see [`MediumSample`].
    #[inline]
    pub fn sample(&self, ray: &Ray, t_max: f32, u: &mut impl FnMut() -> f32) -> MediumSample {
        match &self.kind {
            MediumKind::Homogeneous(m) => m.sample(t_max, u),
            MediumKind::Grid(m) => m.sample(ray, t_max, u),
        }
    }
}

/// The densities of pbrt-v3's free-flight sampling in a homogeneous medium, as path-space MLT
/// needs them in its tentative densities: [`Medium::sample`] chooses a channel uniformly and
/// draws the distance with density σt_c exp(−σt_c t), so a scattering point at t has density
/// avg_c σt_c exp(−σt_c t) (per unit length) and a segment of length ℓ is passed with
/// probability avg_c exp(−σt_c ℓ).
impl HomogeneousMedium {
    /// The density of sampling a scattering point at distance `t` along a ray.
    #[inline]
    pub fn scatter_density(&self, t: f32) -> f32 {
        (self.sigma_t * self.tr(t)).average()
    }
    /// The probability of passing a segment of length `len` without scattering.
    #[inline]
    pub fn pass_probability(&self, len: f32) -> f32 {
        self.tr(len).average()
    }
}

impl Medium {
    /// The medium's coefficients if it is homogeneous (`None` for a grid).
    pub fn as_homogeneous(&self) -> Option<&HomogeneousMedium> {
        match &self.kind {
            MediumKind::Homogeneous(m) => Some(m),
            MediumKind::Grid(_) => None,
        }
    }
}

/// The media on the two sides of a surface, as indices into the scene's media (`None`:
/// vacuum). `inside` is on the side opposite the geometric normal.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MediumInterface {
    /// The medium against the normal.
    pub inside: Option<u32>,
    /// The medium along the normal.
    pub outside: Option<u32>,
}

impl MediumInterface {
    /// The same medium on both sides.
    pub fn uniform(m: Option<u32>) -> MediumInterface {
        MediumInterface { inside: m, outside: m }
    }

    /// True if the sides differ (only then does crossing the surface change the medium).
    pub fn is_transition(&self) -> bool {
        self.inside != self.outside
    }

    /// The medium a ray leaving the surface in direction `w` enters (`n`: the geometric normal).
    #[inline]
    pub fn towards(&self, n: Vec3, w: Vec3) -> Option<u32> {
        if w.dot(n) > 0.0 {
            self.outside
        } else {
            self.inside
        }
    }
}
