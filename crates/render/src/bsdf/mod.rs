//! BSDFs: pbrt-v3's scattering lobes ([`Bxdf`]) combined in a shading frame ([`Bsdf`]).
//!
//! Conventions (as pbrt-v3): both directions point away from the surface; `wo` is the
//! direction the path arrived from, `wi` the one sampled or connected to. Whether a pair of
//! directions is reflection or transmission is decided by the **geometric** normal, while
//! lobes are evaluated in the **shading** frame. The values returned never include the
//! cosine |wi·n_s|: integrators multiply by it themselves.
//!
//! For light paths ([`TransportMode::Importance`]) the BSDF returned is the adjoint including
//! Veach's shading-normal correction (thesis §5.3, pbrt-v3's `CorrectShadingNormal`), so the
//! same |wi·n_s| factor is right in both directions.

mod bxdf;
mod fresnel;
mod microfacet;

pub use bxdf::{Bxdf, LocalSample};
pub use fresnel::{fr_conductor, fr_dielectric, Fresnel};
pub use microfacet::{roughness_to_alpha, TrowbridgeReitz, MIN_ALPHA};

use crate::geometry::{Frame, Vec2, Vec3};
use crate::interaction::SurfaceInteraction;
use crate::sampling::ONE_MINUS_EPSILON;
use crate::spectrum::Rgb;
use std::ops::{BitAnd, BitOr, BitOrAssign};

/// Which quantity a path carries: radiance (camera paths) or importance (light paths).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum TransportMode {
    /// Camera subpaths: the BSDF as written, transmission scaled by (η_i/η_t)².
    #[default]
    Radiance,
    /// Light subpaths: the adjoint BSDF with the shading-normal correction.
    Importance,
}

/// A set of lobe properties (pbrt-v3's `BxDFType` bits).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct BxdfFlags(pub u8);

impl BxdfFlags {
    /// No flag.
    pub const NONE: BxdfFlags = BxdfFlags(0);
    /// Scatters into the hemisphere of `wo`.
    pub const REFLECTION: BxdfFlags = BxdfFlags(1);
    /// Scatters into the opposite hemisphere.
    pub const TRANSMISSION: BxdfFlags = BxdfFlags(2);
    /// A smooth, wide lobe.
    pub const DIFFUSE: BxdfFlags = BxdfFlags(4);
    /// A non-delta but peaked lobe.
    pub const GLOSSY: BxdfFlags = BxdfFlags(8);
    /// A Dirac delta in direction.
    pub const SPECULAR: BxdfFlags = BxdfFlags(16);
    /// Every flag.
    pub const ALL: BxdfFlags = BxdfFlags(31);

    /// True if every flag of `other` is set.
    pub fn contains(self, other: BxdfFlags) -> bool {
        self.0 & other.0 == other.0
    }
    /// True if any flag of `other` is set.
    pub fn intersects(self, other: BxdfFlags) -> bool {
        self.0 & other.0 != 0
    }
    /// True if no flag is set.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }
    /// The specular flag is set.
    pub fn is_specular(self) -> bool {
        self.intersects(BxdfFlags::SPECULAR)
    }
    /// The reflection flag is set.
    pub fn is_reflection(self) -> bool {
        self.intersects(BxdfFlags::REFLECTION)
    }
    /// The transmission flag is set.
    pub fn is_transmission(self) -> bool {
        self.intersects(BxdfFlags::TRANSMISSION)
    }
}

impl BitOr for BxdfFlags {
    type Output = BxdfFlags;
    fn bitor(self, o: BxdfFlags) -> BxdfFlags {
        BxdfFlags(self.0 | o.0)
    }
}
impl BitOrAssign for BxdfFlags {
    fn bitor_assign(&mut self, o: BxdfFlags) {
        self.0 |= o.0;
    }
}
impl BitAnd for BxdfFlags {
    type Output = BxdfFlags;
    fn bitand(self, o: BxdfFlags) -> BxdfFlags {
        BxdfFlags(self.0 & o.0)
    }
}

/// A direction sampled from a [`Bsdf`].
#[derive(Clone, Copy, Debug)]
pub struct BsdfSample {
    /// The sampled direction (world space, unit, pointing away from the surface).
    pub wi: Vec3,
    /// The BSDF value for (wo, wi): for a non-specular sample the sum over all lobes, for a
    /// specular one the delta's weight (as pbrt-v3); includes the importance-mode correction.
    pub f: Rgb,
    /// Solid-angle density for a non-specular sample (averaged over all lobes as pbrt-v3), the
    /// discrete probability of the chosen delta for a specular one.
    pub pdf: f32,
    /// The kind of lobe sampled.
    pub flags: BxdfFlags,
    /// The relative index of refraction η_t/η_i crossed (1 for reflection).
    pub eta: f32,
}

impl BsdfSample {
    /// True if the sampled lobe is a delta.
    pub fn is_specular(&self) -> bool {
        self.flags.is_specular()
    }
}

/// The largest number of lobes in one BSDF (pbrt-v3's `MaxBxDFs`).
pub const MAX_BXDFS: usize = 8;

/// A BSDF at a surface point: up to [`MAX_BXDFS`] lobes, each with a colour scale (the
/// scale implements pbrt-v3's `ScaledBxDF`, used by `mix`), in the shading frame.
///
/// Only the first `n` lobes and scales mean anything: [`Bsdf::init_in`] reuses a BSDF's
/// storage without clearing the rest (nothing reads past `n`; `Debug` shows the live ones).
#[derive(Clone, Copy)]
pub struct Bsdf {
    frame: Frame,
    ng: Vec3,
    /// Relative index of refraction of the surface (pbrt-v3's `BSDF::eta`; 1 if opaque).
    pub eta: f32,
    n: usize,
    /// Some lobe is not a delta (kept up to date by `add_scaled`).
    non_specular: bool,
    bxdfs: [Bxdf; MAX_BXDFS],
    scales: [Rgb; MAX_BXDFS],
}

impl std::fmt::Debug for Bsdf {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Bsdf")
            .field("frame", &self.frame)
            .field("ng", &self.ng)
            .field("eta", &self.eta)
            .field("non_specular", &self.non_specular)
            .field("bxdfs", &&self.bxdfs[..self.n])
            .field("scales", &&self.scales[..self.n])
            .finish()
    }
}

impl Bsdf {
    /// Makes `out` the empty BSDF [`Bsdf::new`] builds and returns it, reusing the storage of
    /// a BSDF `out` already holds (only its frame, normals and lobe count are rewritten: a BSDF
    /// is large, and path vertices are rebuilt for every sample).
    #[inline]
    pub fn init_in<'a>(out: &'a mut Option<Bsdf>, si: &SurfaceInteraction, eta: f32) -> &'a mut Bsdf {
        let frame = Frame::from_normal_tangent(si.shading.n, si.shading.dpdu);
        match out {
            Some(b) => {
                b.frame = frame;
                b.ng = si.n;
                b.eta = eta;
                b.n = 0;
                b.non_specular = false;
                b
            }
            None => out.insert(Bsdf::from_frame(frame, si.n, eta)),
        }
    }

    /// An empty BSDF at the interaction: the shading frame is built from the shading normal
    /// and the shading ∂p/∂u (Gram–Schmidt), `ng` is the geometric normal.
    #[inline]
    pub fn new(si: &SurfaceInteraction, eta: f32) -> Bsdf {
        Bsdf::from_frame(Frame::from_normal_tangent(si.shading.n, si.shading.dpdu), si.n, eta)
    }

    /// An empty BSDF with an explicit shading frame and geometric normal.
    #[inline]
    pub fn from_frame(frame: Frame, ng: Vec3, eta: f32) -> Bsdf {
        Bsdf {
            frame,
            ng,
            eta,
            n: 0,
            non_specular: false,
            bxdfs: [Bxdf::Lambertian { r: Rgb::BLACK }; MAX_BXDFS],
            scales: [Rgb::WHITE; MAX_BXDFS],
        }
    }

    /// Adds a lobe (ignored beyond [`MAX_BXDFS`], where pbrt-v3 aborts).
    pub fn add(&mut self, b: Bxdf) {
        self.add_scaled(b, Rgb::WHITE);
    }

    /// Adds a lobe multiplied by `scale` (pbrt-v3's `ScaledBxDF`).
    #[inline]
    pub fn add_scaled(&mut self, b: Bxdf, scale: Rgb) {
        debug_assert!(self.n < MAX_BXDFS, "too many BxDFs");
        if self.n < MAX_BXDFS {
            self.bxdfs[self.n] = b;
            self.scales[self.n] = scale;
            self.n += 1;
            self.non_specular |= !b.flags().is_specular();
        }
    }

    /// Multiplies every lobe's scale by `s` (for `mix`).
    pub fn scale_all(&mut self, s: Rgb) {
        for sc in &mut self.scales[..self.n] {
            *sc *= s;
        }
    }

    /// The lobes and their scales.
    pub fn lobes(&self) -> impl Iterator<Item = (&Bxdf, Rgb)> + '_ {
        self.bxdfs[..self.n].iter().zip(self.scales[..self.n].iter().copied())
    }

    /// The shading frame (z = shading normal).
    pub fn frame(&self) -> &Frame {
        &self.frame
    }
    /// The shading normal.
    pub fn ns(&self) -> Vec3 {
        self.frame.n
    }
    /// The geometric normal.
    pub fn ng(&self) -> Vec3 {
        self.ng
    }

    /// The number of lobes.
    pub fn num_components(&self) -> usize {
        self.n
    }
    /// The union of the lobes' flags.
    pub fn flags(&self) -> BxdfFlags {
        self.bxdfs[..self.n].iter().fold(BxdfFlags::NONE, |a, b| a | b.flags())
    }
    /// True if some lobe is not a delta (light sampling / connections can contribute).
    #[inline]
    pub fn has_non_specular(&self) -> bool {
        self.non_specular
    }
    /// True if the BSDF has lobes and every one is a delta.
    pub fn is_specular(&self) -> bool {
        self.n > 0 && !self.has_non_specular()
    }

    /// World → shading frame.
    pub fn to_local(&self, v: Vec3) -> Vec3 {
        self.frame.to_local(v)
    }
    /// Shading frame → world.
    pub fn to_world(&self, v: Vec3) -> Vec3 {
        self.frame.to_world(v)
    }

    /// Veach's shading-normal correction |wo·n_s||wi·n_g| / (|wo·n_g||wi·n_s|) for
    /// importance transport (1 for radiance; 0 when the denominator vanishes).
    pub fn shading_correction(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> f32 {
        match mode {
            TransportMode::Radiance => 1.0,
            TransportMode::Importance => {
                let num = wo.dot(self.frame.n).abs() * wi.dot(self.ng).abs();
                let den = wo.dot(self.ng).abs() * wi.dot(self.frame.n).abs();
                if den == 0.0 || !num.is_finite() || !den.is_finite() {
                    0.0
                } else {
                    num / den
                }
            }
        }
    }

    fn valid_dir(v: Vec3) -> bool {
        v.is_finite() && v.length_squared() > 0.0
    }

    /// Sum of the non-delta lobes matching the geometric reflect/transmit decision (local
    /// directions given, world ones for the decision).
    fn f_local(&self, wo: Vec3, wi: Vec3, wo_w: Vec3, wi_w: Vec3, mode: TransportMode) -> Rgb {
        let reflect = wi_w.dot(self.ng) * wo_w.dot(self.ng) > 0.0;
        let want = if reflect {
            BxdfFlags::REFLECTION
        } else {
            BxdfFlags::TRANSMISSION
        };
        let mut f = Rgb::BLACK;
        for (b, s) in self.lobes() {
            let fl = b.flags();
            if !fl.is_specular() && fl.intersects(want) {
                f += b.f(wo, wi, mode) * s;
            }
        }
        f
    }

    /// The BSDF value f(wo, wi) of the non-specular lobes (world directions; see the module
    /// documentation for the conventions and the importance-mode adjoint).
    pub fn f(&self, wo_w: Vec3, wi_w: Vec3, mode: TransportMode) -> Rgb {
        if self.n == 0 || !Self::valid_dir(wo_w) || !Self::valid_dir(wi_w) {
            return Rgb::BLACK;
        }
        let wo = self.to_local(wo_w);
        let wi = self.to_local(wi_w);
        if wo.z == 0.0 || wi.z == 0.0 {
            return Rgb::BLACK;
        }
        let mut f = self.f_local(wo, wi, wo_w, wi_w, mode);
        if mode == TransportMode::Importance {
            f *= self.shading_correction(wo_w, wi_w, mode);
        }
        if f.is_finite() && !f.has_negative() {
            f
        } else {
            Rgb::BLACK
        }
    }

    /// Samples wi for `wo` as pbrt-v3's `BSDF::Sample_f` over all lobes: `u.x` picks a lobe
    /// uniformly and is remapped for it; for a non-specular lobe the returned `f` and `pdf`
    /// are those of the whole BSDF ([`f`](Self::f), [`pdf`](Self::pdf)). `None` if nothing
    /// was sampled or the result carries no energy.
    pub fn sample_f(&self, wo_w: Vec3, u: Vec2, mode: TransportMode) -> Option<BsdfSample> {
        let n = self.n;
        if n == 0 || !Self::valid_dir(wo_w) || !u.is_finite() {
            return None;
        }
        let wo = self.to_local(wo_w);
        if wo.z == 0.0 {
            return None;
        }
        let comp = ((u.x * n as f32).floor() as usize).min(n - 1);
        let u_re = Vec2::new((u.x * n as f32 - comp as f32).min(ONE_MINUS_EPSILON), u.y);
        let bxdf = &self.bxdfs[comp];
        let s = bxdf.sample_f(wo, u_re, mode)?;
        if s.pdf.is_nan() || s.pdf <= 0.0 || s.wi.z == 0.0 {
            return None;
        }
        let wi_w = self.to_world(s.wi);
        let mut pdf = s.pdf;
        let mut f = s.f * self.scales[comp];
        if !s.flags.is_specular() {
            if n > 1 {
                for (i, b) in self.bxdfs[..n].iter().enumerate() {
                    if i != comp {
                        pdf += b.pdf(wo, s.wi);
                    }
                }
                f = self.f_local(wo, s.wi, wo_w, wi_w, mode);
            } else {
                // One lobe: still apply the geometric reflect/transmit test (as f() does).
                f = self.f_local(wo, s.wi, wo_w, wi_w, mode);
            }
        }
        if n > 1 {
            pdf /= n as f32;
        }
        if mode == TransportMode::Importance {
            f *= self.shading_correction(wo_w, wi_w, mode);
        }
        if !f.is_finite() || f.has_negative() || f.is_black() || pdf.is_nan() || pdf <= 0.0 || !pdf.is_finite() {
            return None;
        }
        Some(BsdfSample {
            wi: wi_w,
            f,
            pdf,
            flags: s.flags,
            eta: bxdf.relative_eta(wo, s.wi),
        })
    }

    /// The delta lobes' samples for `wo` (each specular lobe's direction, both branches of a
    /// Fresnel-weighted dielectric), each with `f` and `pdf` exactly as [`sample_f`](Self::sample_f)
    /// reports them when it picks that lobe: the specular scattering events a path through
    /// this point can contain, for evaluating paths whose directions are given.
    pub fn specular_samples(&self, wo_w: Vec3, mode: TransportMode) -> impl Iterator<Item = BsdfSample> + '_ {
        let n = self.n;
        (0..n).flat_map(move |c| {
            // u.x just above c/n picks lobe c with remapped u ≈ 0 (reflection of a dielectric),
            // just below (c+1)/n the same lobe with u ≈ 1 (its transmission).
            let lo = (c as f32 + 1e-4) / n as f32;
            let hi = ((c as f32 + 1.0 - 1e-4) / n as f32).min(ONE_MINUS_EPSILON);
            let first = self
                .sample_f(wo_w, Vec2::new(lo, 0.5), mode)
                .filter(|s| s.is_specular());
            let second = self
                .sample_f(wo_w, Vec2::new(hi, 0.5), mode)
                .filter(|s| s.is_specular() && first.is_none_or(|f| f.flags != s.flags));
            first.into_iter().chain(second)
        })
    }

    /// The solid-angle density of [`sample_f`](Self::sample_f) choosing `wi` through a
    /// non-specular lobe (0 for delta lobes), averaged over lobes as pbrt-v3's `BSDF::Pdf`.
    pub fn pdf(&self, wo_w: Vec3, wi_w: Vec3) -> f32 {
        if !Self::valid_dir(wo_w) || !Self::valid_dir(wi_w) {
            return 0.0;
        }
        self.pdf_unit(wo_w, wi_w)
    }

    /// `(pdf_unit(wa, wb), pdf_unit(wb, wa))`, bit for bit, taking each direction to the
    /// shading frame once.
    #[inline]
    pub(crate) fn pdf_unit_pair(&self, wa_w: Vec3, wb_w: Vec3) -> (f32, f32) {
        if self.n == 0 {
            return (0.0, 0.0);
        }
        let wa = self.to_local(wa_w);
        let wb = self.to_local(wb_w);
        if wa.z == 0.0 || wb.z == 0.0 {
            return (0.0, 0.0);
        }
        let (ab, ba) = if self.n == 1 {
            self.bxdfs[0].pdf_pair(wa, wb)
        } else {
            let (mut ab, mut ba) = (0.0f32, 0.0f32);
            for b in &self.bxdfs[..self.n] {
                ab += b.pdf(wa, wb);
                ba += b.pdf(wb, wa);
            }
            (ab / self.n as f32, ba / self.n as f32)
        };
        let valid = |p: f32| if p.is_finite() && p > 0.0 { p } else { 0.0 };
        (valid(ab), valid(ba))
    }

    /// [`pdf`](Self::pdf) for directions known to be finite and non-zero (the path core's,
    /// normalised from vertex positions), without testing them again.
    #[inline]
    pub(crate) fn pdf_unit(&self, wo_w: Vec3, wi_w: Vec3) -> f32 {
        if self.n == 0 {
            return 0.0;
        }
        let wo = self.to_local(wo_w);
        let wi = self.to_local(wi_w);
        if wo.z == 0.0 || wi.z == 0.0 {
            return 0.0;
        }
        // One lobe (the common case): its density as is (the division by 1 is exact).
        let p = if self.n == 1 {
            self.bxdfs[0].pdf(wo, wi)
        } else {
            let sum: f32 = self.bxdfs[..self.n].iter().map(|b| b.pdf(wo, wi)).sum();
            sum / self.n as f32
        };
        if p.is_finite() && p > 0.0 {
            p
        } else {
            0.0
        }
    }
}
