//! The default mode of a time-budgeted Veach MLT render: selective MLT where BDPT alone is
//! forecast to converge in the budget, the chains over the whole image otherwise.
//!
//! Where BDPT is good but for rare bright samples (caustics from point and spot lights that
//! light tracing renders well, glossy scenes such as pbrt-v3's coffee maker), chains over the
//! whole image spend their mutations on paths BDPT renders better, and come out 4–30× noisier
//! than BDPT; selective MLT there is BDPT with chains for its fireflies. Where BDPT's noise is
//! everywhere (light through a door ajar), the chains over the whole image are the better
//! estimator. [`forecast_bdpt`] tells the two apart before the render: two independent BDPT
//! images give each pixel's variance per sample, and so the relMSE a BDPT render of the budget
//! would reach. They also give the light in rare samples above selective MLT's threshold: where
//! that is much of the image (glints of a millimetre-sized light seen through glass), selective
//! MLT's chains are confined to its few bright islands and the chains over the whole image are
//! better, however good BDPT looks in the pilot. Where those glints are too rare for the pilot
//! to see any, the scene itself tells: glass or mirrors and a light bright enough that MLT's
//! Monte Carlo pass leaves its glints to the chains ([`has_glint_lights`]). The pilot's samples
//! are not used by the render
//! (a choice made from samples that then also enter the image would bias it), and its seeds are
//! not the render's.

use super::super::bdpt::{BdptIntegrator, LightSplats};
use super::super::passes::{render_samples, RenderOptions};
use crate::film::image::Image;
use crate::film::Film;
use crate::sampler::{Sampler, SamplerConfig};
use crate::scene::Scene;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Selective MLT is the default when BDPT's forecast relMSE for the budget is at most this:
/// a per-pixel relative error of about 10% (on the shared and class scenes the forecasts at
/// 60 s are 2e-5–4e-3 where selective MLT is as good as BDPT or better, and 0.05–0.09 on
/// veach-ajar, where the chains over the whole image halve BDPT's error).
pub const SELECTIVE_WHEN_BDPT_REL_MSE: f64 = 0.01;

/// … and when the pilot's samples above selective MLT's threshold τ, the light its chains
/// would render, hold at most this share of the image's light. Above it the chains' domain is
/// a few very bright islands (glints of a millimetre-sized light seen through glass) on which
/// chains confined to it stand still, while chains over the whole image move on and off them.
pub const SELECTIVE_WHEN_CHAINS_SHARE: f64 = 0.01;

/// The threshold κ of the selective MLT that `auto` chooses ([`super::MltSettings::selective`]).
pub const AUTO_KAPPA: f64 = 1.0;

/// The pilot takes about this share of the budget; it is given up (the render keeps the chains
/// over the whole image) when its first image of one sample per pixel took more than a third
/// of it.
pub const PILOT_SHARE: f64 = 0.05;

/// The most samples per pixel of each of the pilot's two images.
const MAX_PILOT_SPP: u32 = 256;

/// Dark pixels count in the forecast as if they had this share of the image's mean luminance
/// (as `mlt diff`'s relMSE adds 0.01 to the reference's square, relative to the image here).
const DARK: f64 = 0.1;

/// What [`forecast_bdpt`] measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BdptForecast {
    /// The relMSE a BDPT render of the rest of the budget would have: [`Self::per_sample`]
    /// over [`Self::spp`].
    pub rel_mse: f64,
    /// BDPT's variance of one sample per pixel over the pixel's squared mean, averaged over
    /// pixels and channels (pixels darker than a tenth of the image's mean count as that
    /// bright).
    pub per_sample: f64,
    /// The samples per pixel BDPT would take in the rest of the budget, at the pilot's rate.
    pub spp: f64,
    /// The share of the pilot's light in samples above selective MLT's τ for the budget
    /// ([`firefly_share`]): the light its chains would render.
    pub chains_share: f64,
    /// True if the scene has glint lights ([`has_glint_lights`], from the pilot's image mean).
    pub glint_lights: bool,
    /// Samples per pixel of each of the pilot's two images.
    pub pilot_spp: u32,
    /// The pilot's seconds.
    pub seconds: f64,
}

impl BdptForecast {
    /// Whether selective MLT is the better default ([`SELECTIVE_WHEN_BDPT_REL_MSE`],
    /// [`SELECTIVE_WHEN_CHAINS_SHARE`], and no glint lights).
    pub fn prefers_selective(&self) -> bool {
        self.rel_mse <= SELECTIVE_WHEN_BDPT_REL_MSE
            && self.chains_share <= SELECTIVE_WHEN_CHAINS_SHARE
            && !self.glint_lights
    }
}

/// BDPT's forecast for a render of `budget` seconds of `film` (its resolution, crop and
/// filter): a probe image of one sample per pixel gives the rate, then two independent images
/// of n samples per pixel (n such that the pilot takes about [`PILOT_SHARE`] of the budget)
/// give each pixel's variance and the light in rare bright samples; seeds derived from `seed`
/// (none of the render's own). `None` when the probe takes more than a third of
/// [`PILOT_SHARE`] of the budget (it is stopped there) or either image more than the share,
/// when interrupted, or when the image is black. `direct_spp` and `chains` are the MLT
/// render's, for [`has_glint_lights`].
#[allow(clippy::too_many_arguments)]
pub fn forecast_bdpt(
    scene: &Scene,
    max_depth: u32,
    film: &Film,
    seed: u64,
    budget: f64,
    direct_spp: u32,
    chains: usize,
    stop: &AtomicBool,
) -> Option<BdptForecast> {
    let start = Instant::now();
    let bdpt = BdptIntegrator {
        light: LightSplats::of(film),
        ..BdptIntegrator::new(max_depth)
    };
    let pixels = film.pixel_bounds().area().max(1) as u64;
    // Each image is interrupted (and the pilot given up) when it runs past `limit` seconds:
    // on a slow machine or a heavy scene the probe itself could otherwise eat the budget.
    let render = |spp: u32, k: u64, limit: f64| -> Option<Image> {
        let config = SamplerConfig::random(spp.into());
        let opts = RenderOptions {
            spp,
            time: None,
            first_sample: 0,
            max_spp: None,
        };
        let f = film.blank();
        let sampler = Sampler::new(
            &config,
            f.sample_bounds().min,
            f.sample_bounds().max,
            pilot_seed(seed, k),
        );
        let st = with_deadline(stop, limit, |stop| {
            render_samples(scene, &bdpt, &sampler, &f, &opts, stop, &|_, _| {})
        });
        (!st.interrupted && st.samples > 0).then(|| f.image(st.splat_scale(pixels)))
    };
    let probe_limit = PILOT_SHARE * budget / 3.0;
    render(1, 0, probe_limit)?;
    let probe = start.elapsed().as_secs_f64();
    if probe > probe_limit {
        return None;
    }
    let n = ((PILOT_SHARE * budget - probe) / (2.0 * probe.max(1e-9))).clamp(1.0, MAX_PILOT_SPP as f64) as u32;
    // (Each image is forecast to take half of the rest of the pilot's share: twice that at most.)
    let limit = PILOT_SHARE * budget;
    let (a, b) = (render(n, 1, limit)?, render(n, 2, limit)?);
    let seconds = start.elapsed().as_secs_f64();
    let per_sample = n as f64 * relative_variance(&a, &b)?;
    let rate = (1 + 2 * n as u64) as f64 * pixels as f64 / seconds.max(1e-9);
    let spp = ((budget - seconds) * rate / pixels as f64).max(1.0);
    // Selective MLT's τ = κ N L̄ with N its pass's samples per pixel in its first share of the
    // budget (`selective_split`).
    let mean = mean_luminance(&a, &b);
    let tau = AUTO_KAPPA * (super::SELECTIVE_SHARE * spp).max(1.0) * mean;
    Some(BdptForecast {
        rel_mse: per_sample / spp,
        per_sample,
        spp,
        chains_share: firefly_share(&a, &b, n, tau),
        glint_lights: has_glint_lights(scene, mean, direct_spp, pixels, chains),
        pilot_spp: n,
        seconds,
    })
}

/// True if the scene, without media and with a material that may scatter by a delta lobe
/// ([`crate::material::Material::may_be_specular`]), has a light a ray can hit whose L S⁺ E
/// paths (the light seen through glass or in mirrors) MLT's Monte Carlo pass would leave to
/// the chains ([`super::state::MonteCarloLights::choose`]: radiance above N·P/M times the
/// image's mean `mean`, for N = `direct_spp`, P = `pixels`, M = `chains`), such as a light of a few
/// millimetres 10⁵ times brighter than the image. Its glints are sub-pixel islands that BDPT
/// makes by s = 0 alone, so the pilot's few million samples see none of them (class scene (c):
/// none), and selective MLT's chains, seeded on the few its pass finds, are confined to them
/// (on (c), relMSE 1.1 against the chains over the whole image's 3.6e-3; they stood still there,
/// 19% of their steps in runs over 1000 rejections, until the lens perturbation's glint range,
/// [`super::lens::LensPerturbation::glint_r1`]: 1.2%; 0.4% since the multi-chain perturbation
/// turns the direction a path's ray took and counts turns under 2.4e-4 rad; bench/README.md).
/// Infinite lights are not counted.
pub fn has_glint_lights(scene: &Scene, mean: f64, direct_spp: u32, pixels: u64, chains: usize) -> bool {
    if scene.has_media() || direct_spp == 0 || !scene.materials.iter().any(|m| m.may_be_specular()) {
        return false;
    }
    let owned = super::state::MonteCarloLights::choose(scene, mean, direct_spp as f64, pixels as f64, chains as f64);
    scene
        .lights
        .iter()
        .enumerate()
        .any(|(i, l)| !l.is_delta() && !l.is_at_infinity() && l.peak_radiance() > 0.0 && !owned.owned[i])
}

/// Runs `f` with a stop flag raised when `stop` is, or once `seconds` have passed.
fn with_deadline<T>(stop: &AtomicBool, seconds: f64, f: impl FnOnce(&AtomicBool) -> T) -> T {
    let (raised, done) = (AtomicBool::new(false), AtomicBool::new(false));
    let end = Instant::now() + Duration::from_secs_f64(seconds.max(0.0));
    std::thread::scope(|s| {
        s.spawn(|| {
            while !done.load(Ordering::Relaxed) {
                if stop.load(Ordering::Relaxed) || Instant::now() >= end {
                    raised.store(true, Ordering::Relaxed);
                    return;
                }
                std::thread::sleep(Duration::from_millis(1));
            }
        });
        let result = f(&raised);
        done.store(true, Ordering::Relaxed);
        result
    })
}

/// The mean luminance of the average of `a` and `b`.
fn mean_luminance(a: &Image, b: &Image) -> f64 {
    let sum: f64 = a.pixels.iter().chain(&b.pixels).map(|p| p.luminance() as f64).sum();
    sum / (a.pixels.len() + b.pixels.len()).max(1) as f64
}

/// The share of the light of two independent images of `n` samples per pixel that is in
/// samples of luminance above `tau`: where a pixel of one image exceeds the same pixel of the
/// other by more than τ / n, the excess counts as one such sample (light seen directly, as
/// bright in both images, does not). 0 for a black image.
pub fn firefly_share(a: &Image, b: &Image, n: u32, tau: f64) -> f64 {
    let (mut above, mut total) = (0.0, 0.0);
    for (p, q) in a.pixels.iter().zip(&b.pixels) {
        let (p, q) = (p.luminance() as f64, q.luminance() as f64);
        total += p + q;
        let excess = (p - q).abs();
        if excess * n as f64 > tau {
            above += excess;
        }
    }
    if total > 0.0 {
        above / total
    } else {
        0.0
    }
}

/// The pilot's k-th seed: apart from the render's seeds (`seed` itself and the streams derived
/// from it), so that the choice and the render's samples are independent.
fn pilot_seed(seed: u64, k: u64) -> u64 {
    (seed ^ 0x9E37_79B9_7F4A_7C15)
        .wrapping_mul(0xD1B5_4A32_D192_ED03)
        .wrapping_add(k)
}

/// The mean over pixels and channels of Var / (μ² + (0.1 L̄)²) for two independent estimates
/// `a`, `b` of one image: (a − b)²/2 estimates each pixel's variance, a 3×3 box blur of
/// (a + b)/2 its mean μ (a pixel's own two samples would make μ² as noisy as the variance), L̄
/// the image's mean luminance. `None` for a black or non-finite image.
pub fn relative_variance(a: &Image, b: &Image) -> Option<f64> {
    let (w, h) = (a.width, a.height);
    debug_assert_eq!((w, h), (b.width, b.height));
    let channels = |p: crate::spectrum::Rgb| [p.r as f64, p.g as f64, p.b as f64];
    let mean: Vec<[f64; 3]> = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(&x, &y)| {
            let (x, y) = (channels(x), channels(y));
            [0.5 * (x[0] + y[0]), 0.5 * (x[1] + y[1]), 0.5 * (x[2] + y[2])]
        })
        .collect();
    let n = (w * h) as f64;
    let image_mean = mean.iter().map(|&m| crate::film::image::luminance64(m)).sum::<f64>() / n;
    if !(image_mean > 0.0) || !image_mean.is_finite() {
        return None;
    }
    let floor = (DARK * image_mean).powi(2);
    let mut sum = 0.0;
    for y in 0..h {
        for x in 0..w {
            let mut mu = [0.0; 3];
            let mut count = 0.0;
            for yy in y.saturating_sub(1)..(y + 2).min(h) {
                for xx in x.saturating_sub(1)..(x + 2).min(w) {
                    let m = mean[yy * w + xx];
                    (0..3).for_each(|c| mu[c] += m[c]);
                    count += 1.0;
                }
            }
            let i = y * w + x;
            let (p, q) = (channels(a.pixels[i]), channels(b.pixels[i]));
            for c in 0..3 {
                let variance = 0.5 * (p[c] - q[c]).powi(2);
                sum += variance / ((mu[c] / count).powi(2) + floor);
            }
        }
    }
    let v = sum / (3.0 * n);
    v.is_finite().then_some(v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spectrum::Rgb;

    #[test]
    fn relative_variance_of_two_images_is_their_half_squared_difference_over_the_mean() {
        // Flat images 1 ± d in every channel: Var = d², μ = 1, floor (0.1)².
        let d = 0.3f32;
        let a = Image::from_pixels(4, 3, vec![Rgb::splat(1.0 + d); 12]);
        let b = Image::from_pixels(4, 3, vec![Rgb::splat(1.0 - d); 12]);
        let v = relative_variance(&a, &b).unwrap();
        let want = (0.5 * (2.0 * d as f64).powi(2)) / (1.0 + 0.01);
        assert!((v - want).abs() < 1e-6, "{v} vs {want}");
        // Equal images: no variance; a black image: nothing to forecast.
        assert_eq!(relative_variance(&a, &a), Some(0.0));
        let black = Image::new(4, 3);
        assert_eq!(relative_variance(&black, &black), None);
    }

    #[test]
    fn a_firefly_is_the_excess_over_the_other_image_above_tau_over_n() {
        // Two images of 4 spp: pixel 0 is a light seen directly (10 in both), pixel 1 holds
        // one sample of 40 in `a` (10 in the 4-spp mean) over 1 in `b`.
        let mut a = Image::from_pixels(2, 1, vec![Rgb::splat(10.0), Rgb::splat(10.0)]);
        let b = Image::from_pixels(2, 1, vec![Rgb::splat(10.0), Rgb::splat(1.0)]);
        let total = 31.0;
        // τ = 30: the excess 9 × 4 = 36 is above it; τ = 40 is not.
        assert!((firefly_share(&a, &b, 4, 30.0) - 9.0 / total).abs() < 1e-6);
        assert_eq!(firefly_share(&a, &b, 4, 40.0), 0.0);
        // Either image may hold it.
        assert!((firefly_share(&b, &a, 4, 30.0) - 9.0 / total).abs() < 1e-6);
        a.pixels[1] = Rgb::splat(1.0);
        assert_eq!(firefly_share(&a, &b, 4, 0.5), 0.0);
        assert_eq!(firefly_share(&Image::new(2, 1), &Image::new(2, 1), 4, 1.0), 0.0);
    }

    #[test]
    fn the_pilot_seeds_are_not_the_renders() {
        for seed in [0, 1, 2, 1234] {
            let s = [0, 1, 2].map(|k| pilot_seed(seed, k));
            assert!(s[0] != s[1] && s[1] != s[2] && s[0] != s[2]);
            assert!(s.iter().all(|&s| s != seed && s != seed + 1));
        }
    }
}
