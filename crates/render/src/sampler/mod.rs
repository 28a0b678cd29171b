//! Pixel samplers: pbrt-v3's `Sampler` directive (`random`, `stratified`, `halton`, `sobol`,
//! `02sequence` / `lowdiscrepancy`, and `maxmindist` approximated by `02sequence`).
//!
//! # Use
//!
//! ```
//! use render::sampler::{Sampler, SamplerConfig};
//! use glam::IVec2;
//!
//! let config = SamplerConfig::sobol(16);
//! let mut sampler = Sampler::new(&config, IVec2::ZERO, IVec2::new(640, 480), 7);
//! for i in 0..sampler.samples_per_pixel() {
//!     sampler.start_pixel_sample((10, 20), i);
//!     let cs = sampler.get_camera_sample(); // film, then time, then lens
//!     let u = sampler.get_2d();             // e.g. the first BSDF sample
//!     assert!(cs.p_film.x >= 10.0 && cs.p_film.x < 11.0);
//!     assert!(u.x < 1.0 && u.y < 1.0);
//! }
//! ```
//!
//! A parsed `Sampler` directive goes through [`Sampler::from_directive`] (or
//! [`Sampler::from_desc`] with a name and a [`ParamSet`]); [`SamplerConfig`] holds the
//! parameters for building samplers without a scene file.
//!
//! # Dimensions
//!
//! After [`Sampler::start_pixel_sample`], [`Sampler::get_pixel_2d`] returns the film position
//! inside the pixel: dimensions 0 and 1 for the global samplers (`halton`, `sobol`) and the
//! random one, 2D dimension 0 for the pixel samplers (`stratified`, `02sequence`). It can be
//! called at any time without consuming anything. The other requests then follow pbrt-v3's
//! camera-sample order: [`Sampler::get_camera_sample`] is film (above), then time = the first
//! [`Sampler::get_1d`] (dimension 2 / 1D dimension 0), then lens = the first
//! [`Sampler::get_2d`] (dimensions 3–4 / 2D dimension 1); later requests continue from there.
//! As in pbrt-v3, the pixel samplers count 1D and 2D requests separately.
//!
//! # Determinism
//!
//! Every value is a pure function of `(configuration, sample bounds, seed, pixel,
//! sample_index, dimension)`: samplers keep no state that depends on which pixels or samples
//! came before (caches are keyed by the pixel and only save time). So renders do not depend on
//! thread count or scheduling, samplers can be cloned per thread, and a render of sample
//! indices `[0, n)` equals the union of renders of `[0, k)` and `[k, n)`.
//!
//! Sample indices may exceed [`Sampler::samples_per_pixel`] (time-budgeted renders taking
//! passes): `random`, `halton` and `sobol` simply continue their sequences; `stratified` starts
//! a new independent stratification for each block of `samples_per_pixel` indices;
//! `02sequence` continues its per-pixel (0,2)-sequence block by block (each block is a net).
//!
//! All values are in `[0, 1)`.

mod halton;
pub mod lowdiscrepancy;
pub mod primary;
mod random;
pub mod rng;
mod sobol;
mod stratified;
mod zerotwo;

pub use halton::HaltonSampler;
pub use primary::PrimarySampleVector;

/// pbrt-v3's `GlobalSampler`: every dimension of a pixel sample is a pure function of its
/// index (halton, sobol), so 1D and 2D requests just walk the dimensions in order; 0 and 1 are
/// the film position, requests start at 2.
pub trait GlobalSampler {
    /// Dimension `dim` of the current pixel sample, in [0, 1).
    fn dimension(&self, dim: u32) -> f32;
    /// The next unused dimension, reserving `n` of them.
    fn take_dimensions(&mut self, n: u32) -> u32;
    /// The next dimension.
    #[inline]
    fn get_1d(&mut self) -> f32 {
        let d = self.take_dimensions(1);
        self.dimension(d)
    }
    /// The next two dimensions.
    #[inline]
    fn get_2d(&mut self) -> Vec2 {
        let d = self.take_dimensions(2);
        Vec2::new(self.dimension(d), self.dimension(d + 1))
    }
    /// The film position: dimensions 0 and 1 (offsets inside the pixel).
    #[inline]
    fn pixel_2d(&self) -> Vec2 {
        Vec2::new(self.dimension(0), self.dimension(1))
    }
}
pub use random::RandomSampler;
pub use sobol::SobolSampler;
pub use stratified::StratifiedSampler;
pub use zerotwo::ZeroTwoSequenceSampler;

use glam::{IVec2, Vec2};
use pbrt::{Error, ParamSet};

/// The hash key of one pixel sample, for [`fallback_value`].
#[inline]
pub(crate) fn sample_key(seed: u64, pixel: IVec2, sample_index: u64) -> u64 {
    rng::hash_words(&[seed ^ 0xfa11_bac4, rng::pixel_word(pixel.x, pixel.y), sample_index])
}

/// Uniform value number `counter` in `[0, 1)` of the sample with key `key`: the samplers'
/// answer for dimensions their structured part does not cover.
#[inline]
pub(crate) fn fallback_value(key: u64, counter: u64) -> f32 {
    rng::unit_f32((rng::hash_combine(key, counter) >> 32) as u32)
}

/// The dimension bookkeeping of pbrt-v3's per-pixel samplers (`stratified`, `02sequence`): 1D
/// and 2D requests are counted separately, the first `dims` of each come from the sampler's
/// own pattern (2D dimension 0 is the film position, so 2D requests start at 1), and later
/// requests fall back to uniform values keyed by the pixel sample.
#[derive(Clone, Debug)]
pub(crate) struct PixelDimensions {
    dims: u32,
    dim1: u32,
    dim2: u32,
    extra: u32,
    sample_key: u64,
}

impl PixelDimensions {
    /// Bookkeeping that stratifies the first `dims` 1D and 2D requests.
    pub(crate) fn new(dims: u32) -> PixelDimensions {
        PixelDimensions {
            dims,
            dim1: 0,
            dim2: 1,
            extra: 0,
            sample_key: 0,
        }
    }
    /// Restarts the counters for the pixel sample with key `sample_key`.
    #[inline]
    pub(crate) fn start(&mut self, sample_key: u64) {
        self.dim1 = 0;
        self.dim2 = 1;
        self.extra = 0;
        self.sample_key = sample_key;
    }
    /// The pattern dimension of the next 1D request, or `None` if it falls back.
    #[inline]
    pub(crate) fn take_1d(&mut self) -> Option<u32> {
        (self.dim1 < self.dims).then(|| {
            self.dim1 += 1;
            self.dim1 - 1
        })
    }
    /// The pattern dimension of the next 2D request, or `None` if it falls back.
    #[inline]
    pub(crate) fn take_2d(&mut self) -> Option<u32> {
        (self.dim2 < self.dims).then(|| {
            self.dim2 += 1;
            self.dim2 - 1
        })
    }
    /// The next uniform fallback value.
    #[inline]
    pub(crate) fn fallback(&mut self) -> f32 {
        let v = fallback_value(self.sample_key, self.extra as u64);
        self.extra += 1;
        v
    }
    /// Two fallback values.
    #[inline]
    pub(crate) fn fallback_2d(&mut self) -> glam::Vec2 {
        let x = self.fallback();
        let y = self.fallback();
        glam::Vec2::new(x, y)
    }
}

/// A uniform value in `[0, 1)` that is a pure function of its arguments.
#[inline]
pub(crate) fn uniform_fallback(seed: u64, pixel: IVec2, sample_index: u64, counter: u64) -> f32 {
    fallback_value(sample_key(seed, pixel, sample_index), counter)
}

/// `pixel + offset` in f32, kept below `pixel + 1` (for large coordinates the sum can round
/// up to the next pixel).
#[inline]
fn raster_coordinate(pixel: i32, offset: f32) -> f32 {
    let v = pixel as f32 + offset;
    let next = (pixel as f64 + 1.0) as f32;
    if v >= next {
        f32::from_bits(if next > 0.0 {
            next.to_bits() - 1
        } else if next == 0.0 {
            (-0.0f32).to_bits() + 1
        } else {
            next.to_bits() + 1
        })
    } else {
        v
    }
}

/// The kinds of sampler of pbrt-v3's `Sampler` directive.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SamplerKind {
    /// `random`: independent uniform values.
    Random,
    /// `stratified`: jittered strata shuffled per dimension.
    Stratified,
    /// `halton`: the global Halton sequence with random digit permutations.
    Halton,
    /// `sobol`: the global Sobol' sequence, XOR-scrambled.
    Sobol,
    /// `02sequence` / `lowdiscrepancy`: a per-pixel scrambled (0,2)-sequence.
    ZeroTwoSequence,
    /// The primary-sample vector of a PSSMLT / MMLT chain (not a `Sampler` directive).
    Primary,
}

impl SamplerKind {
    /// The kind for a directive name (`maxmindist` maps to [`SamplerKind::ZeroTwoSequence`]).
    pub fn from_name(name: &str) -> Option<SamplerKind> {
        Some(match name {
            "random" => SamplerKind::Random,
            "stratified" => SamplerKind::Stratified,
            "halton" => SamplerKind::Halton,
            "sobol" => SamplerKind::Sobol,
            "02sequence" | "lowdiscrepancy" | "maxmindist" => SamplerKind::ZeroTwoSequence,
            _ => return None,
        })
    }

    /// The canonical directive name.
    pub fn name(self) -> &'static str {
        match self {
            SamplerKind::Random => "random",
            SamplerKind::Stratified => "stratified",
            SamplerKind::Halton => "halton",
            SamplerKind::Sobol => "sobol",
            SamplerKind::ZeroTwoSequence => "02sequence",
            SamplerKind::Primary => "primary",
        }
    }
}

/// The parameters of a `Sampler` directive, with pbrt-v3's defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct SamplerConfig {
    /// Which sampler.
    pub kind: SamplerKind,
    /// `pixelsamples` (random: 4, halton/sobol/02sequence: 16). For `stratified` this is
    /// `xsamples * ysamples` and is ignored by [`Sampler::new`].
    pub pixel_samples: u64,
    /// Stratified `xsamples` (4).
    pub x_samples: u32,
    /// Stratified `ysamples` (4).
    pub y_samples: u32,
    /// Stratified `jitter` (true).
    pub jitter: bool,
    /// Stratified / 02sequence `dimensions` (4): how many 1D and how many 2D requests per
    /// sample are stratified; later ones are uniform random.
    pub dimensions: u32,
    /// Halton `samplepixelcenter` (false).
    pub sample_pixel_center: bool,
    /// The directive's `seed` (random / stratified in later pbrt-v3), mixed into the render
    /// seed given to [`Sampler::new`].
    pub seed: Option<u64>,
}

impl SamplerConfig {
    /// The configuration of `kind` with pbrt-v3's defaults.
    pub fn new(kind: SamplerKind) -> SamplerConfig {
        SamplerConfig {
            kind,
            pixel_samples: match kind {
                SamplerKind::Random => 4,
                SamplerKind::Stratified => 16,
                _ => 16,
            },
            x_samples: 4,
            y_samples: 4,
            jitter: true,
            dimensions: 4,
            sample_pixel_center: false,
            seed: None,
        }
    }

    /// `random` with `spp` samples per pixel.
    pub fn random(spp: u64) -> SamplerConfig {
        SamplerConfig {
            pixel_samples: spp,
            ..SamplerConfig::new(SamplerKind::Random)
        }
    }

    /// `stratified` with `xs × ys` jittered strata.
    pub fn stratified(xs: u32, ys: u32, jitter: bool) -> SamplerConfig {
        SamplerConfig {
            pixel_samples: xs as u64 * ys as u64,
            x_samples: xs,
            y_samples: ys,
            jitter,
            ..SamplerConfig::new(SamplerKind::Stratified)
        }
    }

    /// `halton` with `spp` samples per pixel.
    pub fn halton(spp: u64) -> SamplerConfig {
        SamplerConfig {
            pixel_samples: spp,
            ..SamplerConfig::new(SamplerKind::Halton)
        }
    }

    /// `sobol` with `spp` samples per pixel (rounded up to a power of two).
    pub fn sobol(spp: u64) -> SamplerConfig {
        SamplerConfig {
            pixel_samples: spp,
            ..SamplerConfig::new(SamplerKind::Sobol)
        }
    }

    /// `02sequence` with `spp` samples per pixel (rounded up to a power of two).
    pub fn zero_two(spp: u64) -> SamplerConfig {
        SamplerConfig {
            pixel_samples: spp,
            ..SamplerConfig::new(SamplerKind::ZeroTwoSequence)
        }
    }

    /// Reads a `Sampler "name" params` directive. Returns the configuration and warnings
    /// (messages without a location: the caller knows where the directive is). Unknown names
    /// and wrongly typed parameters are errors; non-positive counts are clamped to 1.
    pub fn from_params(name: &str, params: &ParamSet) -> Result<(SamplerConfig, Vec<String>), Error> {
        let mut warnings = Vec::new();
        let kind = SamplerKind::from_name(name).ok_or_else(|| Error::msg(format!("Sampler \"{name}\" unknown")))?;
        if name == "maxmindist" {
            warnings.push(
                "sampler \"maxmindist\" is not implemented; using \"02sequence\" with the same \
                 parameters"
                    .to_string(),
            );
        }
        let mut c = SamplerConfig::new(kind);
        let count = |v: i64, what: &str, warnings: &mut Vec<String>| -> u64 {
            if v < 1 {
                warnings.push(format!("{what} {v} is not positive; using 1"));
                1
            } else {
                v as u64
            }
        };
        match kind {
            SamplerKind::Stratified => {
                c.jitter = params.bool("jitter", true)?;
                c.x_samples = count(params.int("xsamples", 4)?, "xsamples", &mut warnings).min(1 << 15) as u32;
                c.y_samples = count(params.int("ysamples", 4)?, "ysamples", &mut warnings).min(1 << 15) as u32;
                c.pixel_samples = c.x_samples as u64 * c.y_samples as u64;
                c.dimensions = params.int("dimensions", 4)?.clamp(0, 1 << 20) as u32;
                if params.has("pixelsamples") {
                    warnings.push(
                        "\"pixelsamples\" is ignored by the stratified sampler: it takes \
                         xsamples * ysamples"
                            .to_string(),
                    );
                    if let Some(p) = params.get("pixelsamples") {
                        p.mark_used();
                    }
                }
            }
            SamplerKind::Random => {
                c.pixel_samples = count(params.int("pixelsamples", 4)?, "pixelsamples", &mut warnings);
            }
            SamplerKind::Halton => {
                c.pixel_samples = count(params.int("pixelsamples", 16)?, "pixelsamples", &mut warnings);
                c.sample_pixel_center = params.bool("samplepixelcenter", false)?;
            }
            SamplerKind::Sobol => {
                c.pixel_samples = count(params.int("pixelsamples", 16)?, "pixelsamples", &mut warnings);
            }
            SamplerKind::ZeroTwoSequence => {
                c.pixel_samples = count(params.int("pixelsamples", 16)?, "pixelsamples", &mut warnings);
                c.dimensions = params.int("dimensions", 4)?.clamp(0, 1 << 20) as u32;
            }
            // Not a directive name (`from_name` never returns it).
            SamplerKind::Primary => {}
        }
        if matches!(kind, SamplerKind::Random | SamplerKind::Stratified) {
            if let Some(s) = params.find_int("seed")? {
                if s < 0 {
                    warnings.push(format!(
                        "negative seed {s} (time-based in pbrt-v3) is used as a fixed seed"
                    ));
                }
                c.seed = Some(s as u64);
            }
        }
        if matches!(kind, SamplerKind::Sobol | SamplerKind::ZeroTwoSequence) && !c.pixel_samples.is_power_of_two() {
            let rounded = c.pixel_samples.next_power_of_two();
            warnings.push(format!(
                "pixel samples being rounded up to power of 2 (from {} to {rounded})",
                c.pixel_samples
            ));
        }
        Ok((c, warnings))
    }
}

/// A camera sample in pbrt-v3's order: film position, then time, then lens position.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraSample {
    /// Raster position: the pixel's integer coordinates plus the in-pixel offset.
    pub p_film: Vec2,
    /// Time in `[0, 1)` (the camera maps it to its shutter interval).
    pub time: f32,
    /// Lens position in `[0, 1)^2`.
    pub p_lens: Vec2,
}

/// A sampler of any kind (enum dispatch: no trait objects; cheap to clone per thread).
#[derive(Clone, Debug)]
pub enum Sampler {
    /// Independent uniform values.
    Random(RandomSampler),
    /// Jittered stratified.
    Stratified(StratifiedSampler),
    /// Global Halton.
    Halton(HaltonSampler),
    /// Global Sobol'.
    Sobol(SobolSampler),
    /// Per-pixel (0,2)-sequence.
    ZeroTwoSequence(ZeroTwoSequenceSampler),
    /// The primary-sample vector of a Metropolis chain ([`primary`]).
    Primary(PrimarySampleVector),
}

macro_rules! dispatch {
    ($self:expr, $s:ident => $e:expr) => {
        match $self {
            Sampler::Random($s) => $e,
            Sampler::Stratified($s) => $e,
            Sampler::Halton($s) => $e,
            Sampler::Sobol($s) => $e,
            Sampler::ZeroTwoSequence($s) => $e,
            Sampler::Primary($s) => $e,
        }
    };
}

impl Sampler {
    /// A sampler for images whose sample bounds (the pixels that will be sampled, pbrt-v3's
    /// `Film::GetSampleBounds`) are `[bounds_min, bounds_max)`, with render seed `seed`
    /// (mixed with the directive's `seed`, if any). `halton` and `sobol` use the bounds to
    /// lay their sequence over the image; the others ignore them.
    pub fn new(config: &SamplerConfig, bounds_min: IVec2, bounds_max: IVec2, seed: u64) -> Self {
        let seed = match config.seed {
            Some(s) => rng::hash_words(&[seed, s]),
            None => seed,
        };
        let spp = config.pixel_samples.max(1);
        match config.kind {
            SamplerKind::Random => Sampler::Random(RandomSampler::new(spp, seed)),
            SamplerKind::Stratified => Sampler::Stratified(StratifiedSampler::new(
                config.x_samples,
                config.y_samples,
                config.jitter,
                config.dimensions,
                seed,
            )),
            SamplerKind::Halton => Sampler::Halton(HaltonSampler::new(
                spp,
                bounds_min,
                bounds_max,
                config.sample_pixel_center,
                seed,
            )),
            SamplerKind::Sobol => Sampler::Sobol(SobolSampler::new(spp, bounds_min, bounds_max, seed)),
            SamplerKind::ZeroTwoSequence => {
                Sampler::ZeroTwoSequence(ZeroTwoSequenceSampler::new(spp, config.dimensions, seed))
            }
            SamplerKind::Primary => Sampler::Primary(PrimarySampleVector::new(
                mcmc::Rng::new(seed, 0),
                primary::DEFAULT_SIGMA,
                primary::STREAMS,
            )),
        }
    }

    /// Reads a `Sampler "name" params` directive and builds the sampler (see
    /// [`SamplerConfig::from_params`] and [`Sampler::new`]); returns it with any warnings.
    pub fn from_desc(
        name: &str,
        params: &ParamSet,
        bounds_min: IVec2,
        bounds_max: IVec2,
        seed: u64,
    ) -> Result<(Sampler, Vec<String>), Error> {
        let (config, warnings) = SamplerConfig::from_params(name, params)?;
        Ok((Sampler::new(&config, bounds_min, bounds_max, seed), warnings))
    }

    /// [`Sampler::from_desc`] for a parsed `Sampler` directive: errors and warnings carry the
    /// directive's location.
    pub fn from_directive(
        directive: &pbrt::scene::Directive,
        bounds_min: IVec2,
        bounds_max: IVec2,
        seed: u64,
    ) -> Result<(Sampler, Vec<pbrt::Warning>), Error> {
        let d = directive;
        let (sampler, warnings) =
            Sampler::from_desc(&d.name, &d.params, bounds_min, bounds_max, seed).map_err(|e| match e.loc {
                Some(_) => e,
                None => Error::at(&d.loc, e.message),
            })?;
        let warnings = warnings
            .into_iter()
            .map(|message| pbrt::Warning {
                loc: d.loc.clone(),
                message,
            })
            .collect();
        Ok((sampler, warnings))
    }

    /// Which kind of sampler this is.
    pub fn kind(&self) -> SamplerKind {
        match self {
            Sampler::Random(_) => SamplerKind::Random,
            Sampler::Stratified(_) => SamplerKind::Stratified,
            Sampler::Halton(_) => SamplerKind::Halton,
            Sampler::Sobol(_) => SamplerKind::Sobol,
            Sampler::ZeroTwoSequence(_) => SamplerKind::ZeroTwoSequence,
            Sampler::Primary(_) => SamplerKind::Primary,
        }
    }

    /// Samples per pixel (after pbrt-v3's rounding: a power of two for `sobol` and
    /// `02sequence`, `xsamples * ysamples` for `stratified`).
    pub fn samples_per_pixel(&self) -> u64 {
        dispatch!(self, s => s.samples_per_pixel())
    }

    /// Starts sample `sample_index` of `pixel` (raster coordinates): resets the dimension
    /// counters. Any index is valid, including indices `>= samples_per_pixel()`.
    #[inline]
    pub fn start_pixel_sample(&mut self, pixel: impl Into<IVec2>, sample_index: u64) {
        let pixel = pixel.into();
        dispatch!(self, s => s.start_pixel_sample(pixel, sample_index))
    }

    /// The next 1D value in `[0, 1)`.
    #[inline]
    pub fn get_1d(&mut self) -> f32 {
        dispatch!(self, s => s.get_1d())
    }

    /// The next 2D value in `[0, 1)^2`.
    #[inline]
    pub fn get_2d(&mut self) -> Vec2 {
        dispatch!(self, s => s.get_2d())
    }

    /// The film-position dimensions: the sample's offset inside its pixel, in `[0, 1)^2`.
    /// Consumes nothing (see the module documentation for which dimensions these are).
    #[inline]
    pub fn get_pixel_2d(&mut self) -> Vec2 {
        dispatch!(self, s => s.pixel_2d())
    }

    /// pbrt-v3's `GetCameraSample` for the current pixel sample: film position (pixel +
    /// [`Sampler::get_pixel_2d`], always inside the pixel), then time ([`Sampler::get_1d`]),
    /// then lens ([`Sampler::get_2d`]).
    #[inline]
    pub fn get_camera_sample(&mut self) -> CameraSample {
        let pixel = self.current_pixel();
        let offset = self.get_pixel_2d();
        let time = self.get_1d();
        let p_lens = self.get_2d();
        CameraSample {
            p_film: Vec2::new(
                raster_coordinate(pixel.x, offset.x),
                raster_coordinate(pixel.y, offset.y),
            ),
            time,
            p_lens,
        }
    }

    /// Switches to stream `k` of a [`Sampler::Primary`] vector (see [`primary`]); the other
    /// samplers have one sequence per pixel sample and ignore this.
    #[inline]
    pub fn start_stream(&mut self, k: u32) {
        if let Sampler::Primary(p) = self {
            p.start_stream(k);
        }
    }

    /// The sample index given to the last [`Sampler::start_pixel_sample`].
    pub fn current_sample_index(&self) -> u64 {
        dispatch!(self, s => s.sample_index())
    }

    /// The pixel given to the last [`Sampler::start_pixel_sample`].
    pub fn current_pixel(&self) -> IVec2 {
        dispatch!(self, s => s.pixel())
    }
}
