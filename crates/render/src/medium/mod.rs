//! Participating media (PBRT 3rd ed. ch. 11 and §15.2): what a medium must provide (free-flight
//! sampling, transmittance, a phase function), pbrt-v3's homogeneous and grid media, the
//! Henyey–Greenstein phase function, and the interface a surface puts between two media.
//!
//! Distances are world distances along rays with unit directions, as everywhere in the
//! renderer. Random numbers come from the caller (`u`, a stream of uniform numbers in [0, 1)):
//! delta and ratio tracking use as many as their tentative collisions need. Path-space MLT
//! needs the transmittance and the samplers' densities in closed form ([`FreeFlight`]); for a
//! grid they come from its exact optical depth ([`GridDensityMedium::optical_depth`]).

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

/// What a medium does along one piece of a path's edge, in closed form, for path-space MLT
/// (its f and its tentative densities): the transmittance, and the densities of the sampler of
/// [`Medium::sample`] along the piece — passing it, or scattering at either of its ends after
/// crossing it from the other.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FreeFlight {
    /// Tr over the piece.
    pub tr: Rgb,
    /// The probability of passing the piece without scattering.
    pub pass: f32,
    /// The density (per unit length) of scattering at the ray's origin, sampled from the far end.
    pub scatter_near: f32,
    /// The density (per unit length) of scattering at the far end, sampled from the origin.
    pub scatter_far: f32,
}

impl FreeFlight {
    /// A piece in vacuum.
    pub const VACUUM: FreeFlight = FreeFlight {
        tr: Rgb::WHITE,
        pass: 1.0,
        scatter_near: 0.0,
        scatter_far: 0.0,
    };
}

impl Medium {
    /// [`FreeFlight`] along the piece of `ray` (unit direction) of length `len`; a homogeneous
    /// medium's transmittance is taken up to `t` (the ray's parameter of the piece's end: `len`
    /// but for the ray offsets at a surface), a grid's over `len`, like its densities (one
    /// optical depth serves both). Homogeneous: pbrt-v3's free-flight sampling (see
    /// [`HomogeneousMedium::scatter_density`]). Grid: delta tracking draws the analogue
    /// process of extinction σ̄ρ (σ̄ = avg σt, ρ the density scale), so with the exact optical
    /// depth D ([`GridDensityMedium::optical_depth`]) a piece is passed with probability
    /// exp(−σ̄D) and an end is scattered at with density σ̄ρ(end) exp(−σ̄D).
    pub fn free_flight(&self, ray: &Ray, t: f32, len: f32) -> FreeFlight {
        match &self.kind {
            MediumKind::Homogeneous(h) => {
                let scatter = h.scatter_density(len);
                FreeFlight {
                    tr: h.tr(t),
                    pass: h.pass_probability(len),
                    scatter_near: scatter,
                    scatter_far: scatter,
                }
            }
            MediumKind::Grid(g) => {
                let depth = g.optical_depth(ray, len);
                let sigma = g.sigma_t.average();
                let pass = (-sigma * depth).exp();
                FreeFlight {
                    tr: homogeneous::beer_lambert(g.sigma_t, depth),
                    pass,
                    scatter_near: sigma * g.density_at_world(ray.o) * pass,
                    scatter_far: sigma * g.density_at_world(ray.at(len)) * pass,
                }
            }
        }
    }

    /// True for a homogeneous medium (whose transmittance BDPT evaluates exactly).
    pub fn is_homogeneous(&self) -> bool {
        matches!(self.kind, MediumKind::Homogeneous(_))
    }

    /// The scattering coefficient σs at the point `p`.
    pub fn sigma_s_at(&self, p: Vec3) -> Rgb {
        match &self.kind {
            MediumKind::Homogeneous(h) => h.sigma_s,
            MediumKind::Grid(g) => g.sigma_s * g.density_at_world(p),
        }
    }

    /// The largest extinction coefficient anywhere in the medium (its majorant).
    pub fn max_sigma_t(&self) -> f32 {
        match &self.kind {
            MediumKind::Homogeneous(h) => h.sigma_t.max_component(),
            MediumKind::Grid(g) => g.majorant,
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
