//! The film: pixel reconstruction of camera samples, splats, images, image files and image
//! comparison. Semantics follow pbrt-v3's `src/core/film.{h,cpp}` (in RGB, accumulated in f64).
//!
//! # Coordinates
//!
//! `p_film` is a continuous raster position in the *full* resolution: pixel `(x, y)` covers
//! `[x, x+1) × [y, y+1)` and its centre is `(x + 0.5, y + 0.5)`; `y` grows downwards, so raster
//! row 0 is the top of the image. The film stores only the pixels of its crop window,
//! [`Film::pixel_bounds`].
//!
//! # Two kinds of contributions
//!
//! * **Camera samples** go through a [`FilmTile`] (one per worker and image tile, no locking
//!   while rendering) with [`FilmTile::add_sample`], which spreads each sample over the pixels
//!   of the filter footprint with pbrt-v3's tabulated filter weights; [`Film::merge_tile`]
//!   then adds the tile into the film under per-row locks. A pixel's value is
//!   `Σ w·L / Σ w`.
//! * **Splats** are added straight into the film from any thread ([`Film::add_splat`],
//!   [`Film::add_splat_filtered`]) with lock-free atomic f64 adds (compare-and-swap on the bit
//!   pattern, as pbrt-v3's `AtomicFloat`). They are not normalised by a weight: the image adds
//!   `splat_scale · splat` to each pixel. Atomic adds were chosen over per-thread splat
//!   buffers because they cost no extra memory per thread (a 1080p film would need 50 MB per
//!   thread otherwise), need no merge step or thread registry, and splats land on random
//!   pixels so contention is negligible; the only cost is that the summation order (and hence
//!   the last bits of a non-integer sum) depends on thread timing.
//!
//! Which splat for which integrator:
//! * pbrt-v3's BDPT light-tracing strategies (t = 1) and its MLT use the *unfiltered*
//!   [`Film::add_splat`] (the pixel containing the point); use it to match pbrt-v3's references.
//! * [`Film::add_splat_filtered`] spreads a splat through the reconstruction filter with
//!   weights normalised to sum to 1 over the footprint; use it for light tracing / BDPT / MLT
//!   when the splatted image should have the same (filtered) look as the camera samples, e.g.
//!   so that `t = 1` strategies and camera strategies of BDPT are filtered alike.
//!
//! # Invalid values
//!
//! A radiance with a NaN or infinite channel, a negative channel, or a non-finite sample
//! weight is never accumulated: it is counted ([`Film::nan_or_inf_samples`]). For camera
//! samples the radiance is replaced by black but the filter weight is still accumulated, which
//! is what pbrt-v3's `SamplerIntegrator` does (it sets such an `L` to 0 before `AddSample`);
//! invalid splats are dropped entirely, as pbrt-v3's `Film::AddSplat` does.

pub mod compare;
pub mod filter;
pub mod image;
pub mod io;
pub mod params;
pub mod partial;

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use glam::{IVec2, Vec2};

use crate::spectrum::Rgb;

pub use compare::{block_means, compare, BlockComparison, CompareOptions, Comparison};
pub use filter::{Filter, FilterTable, FILTER_TABLE_WIDTH};
pub use image::Image;
pub use io::{read_image, write_image, ImageError};
pub use params::FilmSettings;

/// A half-open rectangle of integer pixel coordinates `[min.x, max.x) × [min.y, max.y)`
/// (pbrt-v3's `Bounds2i` as used for pixels).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct PixelBounds {
    /// Inclusive lower corner.
    pub min: IVec2,
    /// Exclusive upper corner.
    pub max: IVec2,
}

impl PixelBounds {
    /// The bounds `[x0, x1) × [y0, y1)`.
    pub fn new(x0: i32, y0: i32, x1: i32, y1: i32) -> PixelBounds {
        PixelBounds {
            min: IVec2::new(x0, y0),
            max: IVec2::new(x1, y1),
        }
    }
    /// Width in pixels (0 if empty).
    pub fn width(&self) -> usize {
        (self.max.x - self.min.x).max(0) as usize
    }
    /// Height in pixels (0 if empty).
    pub fn height(&self) -> usize {
        (self.max.y - self.min.y).max(0) as usize
    }
    /// Number of pixels (0 if empty).
    pub fn area(&self) -> usize {
        self.width() * self.height()
    }
    /// True if the bounds hold no pixel.
    pub fn is_empty(&self) -> bool {
        self.area() == 0
    }
    /// True if pixel `p` is inside (pbrt-v3's `InsideExclusive`).
    pub fn contains(&self, p: IVec2) -> bool {
        p.x >= self.min.x && p.x < self.max.x && p.y >= self.min.y && p.y < self.max.y
    }
    /// The intersection (possibly empty) of two bounds.
    pub fn intersect(&self, o: &PixelBounds) -> PixelBounds {
        PixelBounds {
            min: self.min.max(o.min),
            max: self.max.min(o.max),
        }
    }
}

/// The raw sums of one film pixel, as stored for checkpoints and for merging shards.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PixelAccumulator {
    /// `Σ w·L` over camera samples (RGB).
    pub rgb_sum: [f64; 3],
    /// `Σ w` over camera samples (filter weights only, as pbrt-v3).
    pub weight_sum: f64,
    /// Sum of splats (RGB), unnormalised.
    pub splat: [f64; 3],
}

impl PixelAccumulator {
    /// The pixel's value, as pbrt-v3's `WriteImage`: `max(0, Σ w·L / Σ w)` (only where
    /// `Σ w ≠ 0`) plus `splat_scale · splat`, all times `scale`.
    pub fn value(&self, splat_scale: f64, scale: f64) -> Rgb {
        let mut rgb = [0.0f64; 3];
        if self.weight_sum != 0.0 {
            let inv = 1.0 / self.weight_sum;
            rgb = self.rgb_sum.map(|v| (v * inv).max(0.0));
        }
        for (v, s) in rgb.iter_mut().zip(self.splat) {
            *v = (*v + splat_scale * s) * scale;
        }
        Rgb::new(rgb[0] as f32, rgb[1] as f32, rgb[2] as f32)
    }
}

/// Errors of film accumulator operations.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum FilmError {
    /// Two films (or a film and a set of accumulators) do not describe the same pixels.
    #[error("film geometry mismatch: {0}")]
    GeometryMismatch(String),
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct SampleSums {
    rgb: [f64; 3],
    weight: f64,
}

/// True if a radiance value may be accumulated: finite and non-negative in every channel.
fn valid_radiance(l: Rgb) -> bool {
    l.is_finite() && !l.has_negative()
}

fn clamp_luminance(l: Rgb, max_luminance: f32) -> Rgb {
    let y = l.luminance();
    if y > max_luminance {
        l * (max_luminance / y)
    } else {
        l
    }
}

fn atomic_add_f64(a: &AtomicU64, v: f64) {
    if v == 0.0 {
        return;
    }
    let mut cur = a.load(Ordering::Relaxed);
    loop {
        let new = (f64::from_bits(cur) + v).to_bits();
        match a.compare_exchange_weak(cur, new, Ordering::Relaxed, Ordering::Relaxed) {
            Ok(_) => return,
            Err(actual) => cur = actual,
        }
    }
}

/// The range of pixels `[p0, p1)` along one axis whose centres are within `radius` of the
/// discrete position `d` (pbrt-v3: `ceil(d - r)`, `floor(d + r) + 1`).
#[inline]
fn footprint(d: f32, radius: f32) -> (i32, i32) {
    ((d - radius).ceil() as i32, (d + radius).floor() as i32 + 1)
}

/// A film: the reconstruction of an image from camera samples and splats.
///
/// `Film` is `Sync`: share it by reference between rendering threads.
#[derive(Debug)]
pub struct Film {
    full_resolution: (u32, u32),
    crop_window: [f32; 4],
    pixel_bounds: PixelBounds,
    filter: Filter,
    table: Arc<FilterTable>,
    scale: f32,
    max_sample_luminance: f32,
    /// Camera-sample sums, one lock per row of `pixel_bounds`.
    rows: Vec<Mutex<Vec<SampleSums>>>,
    /// Splat sums as f64 bit patterns, row-major over `pixel_bounds`.
    splats: Vec<[AtomicU64; 3]>,
    rejected: AtomicU64,
}

impl Film {
    /// A film of `full_resolution` (width, height) pixels, keeping only the pixels of
    /// `crop_window = [x0, x1, y0, y1]` in NDC (pbrt-v3's `"cropwindow"`; values are clamped to
    /// `[0, 1]` and each pair is ordered, as pbrt-v3's `CreateFilm` does), reconstructing with
    /// `filter` and multiplying the final image by `scale` (pbrt-v3's `"scale"`).
    pub fn new(full_resolution: (u32, u32), crop_window: [f32; 4], filter: Filter, scale: f32) -> Film {
        let c = |v: f32| v.clamp(0.0, 1.0);
        let crop = [
            c(crop_window[0].min(crop_window[1])),
            c(crop_window[0].max(crop_window[1])),
            c(crop_window[2].min(crop_window[3])),
            c(crop_window[2].max(crop_window[3])),
        ];
        let (w, h) = (full_resolution.0 as f32, full_resolution.1 as f32);
        let pixel_bounds = PixelBounds::new(
            (w * crop[0]).ceil() as i32,
            (h * crop[2]).ceil() as i32,
            (w * crop[1]).ceil() as i32,
            (h * crop[3]).ceil() as i32,
        );
        let (pw, ph) = (pixel_bounds.width(), pixel_bounds.height());
        Film {
            full_resolution,
            crop_window: crop,
            pixel_bounds,
            filter,
            table: Arc::new(filter.table()),
            scale,
            max_sample_luminance: f32::INFINITY,
            rows: (0..ph).map(|_| Mutex::new(vec![SampleSums::default(); pw])).collect(),
            splats: (0..pw * ph).map(|_| Default::default()).collect(),
            rejected: AtomicU64::new(0),
        }
    }

    /// A film of the same pixels, filter, scale and luminance clamp, holding nothing (for a
    /// second estimate of the same image, e.g. a Metropolis bootstrap's).
    pub fn blank(&self) -> Film {
        Film::new(self.full_resolution, self.crop_window, self.filter, self.scale)
            .with_max_sample_luminance(self.max_sample_luminance)
    }

    /// Sets pbrt-v3's `"maxsampleluminance"`: samples and splats brighter than this (in
    /// luminance) are scaled down to it. Default: infinity (no clamping).
    pub fn with_max_sample_luminance(mut self, max_luminance: f32) -> Film {
        self.max_sample_luminance = max_luminance;
        self
    }

    /// The full resolution (width, height).
    pub fn full_resolution(&self) -> (u32, u32) {
        self.full_resolution
    }
    /// The crop window `[x0, x1, y0, y1]` (clamped and ordered).
    pub fn crop_window(&self) -> [f32; 4] {
        self.crop_window
    }
    /// The pixels the film stores: `ceil(res · crop)` per corner, as pbrt-v3's
    /// `croppedPixelBounds`.
    pub fn pixel_bounds(&self) -> PixelBounds {
        self.pixel_bounds
    }
    /// The reconstruction filter.
    pub fn filter(&self) -> &Filter {
        &self.filter
    }
    /// The tabulated filter used for all weights.
    pub fn filter_table(&self) -> &FilterTable {
        &self.table
    }
    /// The image scale factor.
    pub fn scale(&self) -> f32 {
        self.scale
    }
    /// The maximum sample luminance (infinity unless set).
    pub fn max_sample_luminance(&self) -> f32 {
        self.max_sample_luminance
    }

    /// The pixels in which camera samples must be taken so that every stored pixel receives
    /// its full filter footprint (pbrt-v3's `GetSampleBounds`): the pixel bounds grown by the
    /// filter radius minus half a pixel, rounded outwards.
    pub fn sample_bounds(&self) -> PixelBounds {
        let r = self.filter.radius();
        let b = self.pixel_bounds;
        PixelBounds::new(
            (b.min.x as f32 + 0.5 - r.x).floor() as i32,
            (b.min.y as f32 + 0.5 - r.y).floor() as i32,
            (b.max.x as f32 - 0.5 + r.x).ceil() as i32,
            (b.max.y as f32 - 0.5 + r.y).ceil() as i32,
        )
    }

    /// A tile for the camera samples taken in the pixels `sample_bounds`: it covers the film
    /// pixels those samples can reach (the sample bounds grown by the filter radius, clipped to
    /// the film), as pbrt-v3's `GetFilmTile`. The tile owns its pixels; add it back with
    /// [`Film::merge_tile`].
    pub fn tile(&self, sample_bounds: PixelBounds) -> FilmTile {
        let r = self.filter.radius();
        let p0 = (sample_bounds.min.as_vec2() - Vec2::splat(0.5) - r).ceil();
        let p1 = (sample_bounds.max.as_vec2() - Vec2::splat(0.5) + r).floor() + Vec2::ONE;
        let bounds = PixelBounds {
            min: p0.as_ivec2(),
            max: p1.as_ivec2(),
        }
        .intersect(&self.pixel_bounds);
        FilmTile {
            bounds,
            table: Arc::clone(&self.table),
            max_sample_luminance: self.max_sample_luminance,
            pixels: vec![SampleSums::default(); bounds.area()],
            rejected: 0,
        }
    }

    /// Adds a tile's sums into the film (thread-safe; locks one film row at a time) and its
    /// count of rejected samples into [`Film::nan_or_inf_samples`].
    pub fn merge_tile(&self, tile: FilmTile) {
        self.rejected.fetch_add(tile.rejected, Ordering::Relaxed);
        let b = tile.bounds;
        let tw = b.width();
        if tw == 0 {
            return;
        }
        for (ty, src) in tile.pixels.chunks_exact(tw).enumerate() {
            let fy = (b.min.y - self.pixel_bounds.min.y) as usize + ty;
            let fx0 = (b.min.x - self.pixel_bounds.min.x) as usize;
            let mut row = self.rows[fy].lock().unwrap_or_else(|e| e.into_inner());
            for (dst, s) in row[fx0..fx0 + tw].iter_mut().zip(src) {
                for c in 0..3 {
                    dst.rgb[c] += s.rgb[c];
                }
                dst.weight += s.weight;
            }
        }
    }

    fn splat_index(&self, p: IVec2) -> Option<usize> {
        if !self.pixel_bounds.contains(p) {
            return None;
        }
        let b = self.pixel_bounds;
        Some((p.y - b.min.y) as usize * b.width() + (p.x - b.min.x) as usize)
    }

    fn splat_at(&self, i: usize, v: [f64; 3]) {
        for (c, &vc) in v.iter().enumerate() {
            atomic_add_f64(&self.splats[i][c], vc);
        }
    }

    /// Adds `v` to the splat sum of the pixel containing `p_film` (pbrt-v3's `AddSplat`: no
    /// filter; a position outside the film's pixels is ignored). Thread-safe and lock-free.
    /// Unlike pbrt-v3, which truncates towards zero, the pixel is `floor(p_film)`, so positions
    /// in `(-1, 0)` are outside. Invalid values are counted and dropped.
    pub fn add_splat(&self, p_film: Vec2, v: Rgb) {
        if !valid_radiance(v) {
            self.rejected.fetch_add(1, Ordering::Relaxed);
            return;
        }
        if !(p_film.x.is_finite() && p_film.y.is_finite()) {
            return;
        }
        let v = clamp_luminance(v, self.max_sample_luminance);
        if let Some(i) = self.splat_index(p_film.floor().as_ivec2()) {
            self.splat_at(i, [v.r as f64, v.g as f64, v.b as f64]);
        }
    }

    /// Adds `v` to the splat sums of the pixels around `p_film` through the reconstruction
    /// filter (the same footprint and tabulated weights as [`FilmTile::add_sample`]), with the
    /// weights divided by their sum over the whole footprint so that they sum to 1: the splat's
    /// energy is conserved exactly (a partition of unity), except for the part of the
    /// footprint that falls outside the film, which is lost as an unfiltered splat there would
    /// be. (For the box and triangle filters this sum equals the filter's integral; for the
    /// others it is within a fraction of a percent of it.) Thread-safe and lock-free. Invalid
    /// values are counted and dropped.
    pub fn add_splat_filtered(&self, p_film: Vec2, v: Rgb) {
        if !valid_radiance(v) {
            self.rejected.fetch_add(1, Ordering::Relaxed);
            return;
        }
        if !(p_film.x.is_finite() && p_film.y.is_finite()) {
            return;
        }
        let v = clamp_luminance(v, self.max_sample_luminance);
        let t = &*self.table;
        let pd = p_film - Vec2::splat(0.5);
        let (x0, x1) = footprint(pd.x, t.radius.x);
        let (y0, y1) = footprint(pd.y, t.radius.y);
        let mut total = 0.0f64;
        for y in y0..y1 {
            for x in x0..x1 {
                total += t.weight(x as f32 - pd.x, y as f32 - pd.y) as f64;
            }
        }
        if !(total.is_finite() && total.abs() > 1e-12) {
            return;
        }
        let inv = 1.0 / total;
        let b = self.pixel_bounds;
        for y in y0.max(b.min.y)..y1.min(b.max.y) {
            for x in x0.max(b.min.x)..x1.min(b.max.x) {
                let w = t.weight(x as f32 - pd.x, y as f32 - pd.y) as f64 * inv;
                if let Some(i) = self.splat_index(IVec2::new(x, y)) {
                    self.splat_at(i, [v.r as f64 * w, v.g as f64 * w, v.b as f64 * w]);
                }
            }
        }
    }

    /// The number of invalid (NaN, infinite or negative radiance, or non-finite weight)
    /// samples and splats seen so far: splats immediately, tile samples once their tile is
    /// merged.
    pub fn nan_or_inf_samples(&self) -> u64 {
        self.rejected.load(Ordering::Relaxed)
    }

    /// The final image of the film's pixels (row 0 = top row of the pixel bounds), as
    /// pbrt-v3's `WriteImage`: per pixel `max(0, Σ w·L / Σ w)` (only where `Σ w ≠ 0`) plus
    /// `splat_scale · splat`, all times `scale`.
    pub fn image(&self, splat_scale: f64) -> Image {
        let (w, h) = (self.pixel_bounds.width(), self.pixel_bounds.height());
        let scale = self.scale as f64;
        let pixels = self
            .accumulators()
            .iter()
            .map(|a| a.value(splat_scale, scale))
            .collect();
        Image::from_pixels(w, h, pixels)
    }

    /// A snapshot of the raw per-pixel sums, row-major over [`Film::pixel_bounds`].
    pub fn accumulators(&self) -> Vec<PixelAccumulator> {
        let w = self.pixel_bounds.width();
        let mut out = Vec::with_capacity(self.pixel_bounds.area());
        for (y, row) in self.rows.iter().enumerate() {
            let row = row.lock().unwrap_or_else(|e| e.into_inner());
            for (x, s) in row.iter().enumerate() {
                let sp = &self.splats[y * w + x];
                out.push(PixelAccumulator {
                    rgb_sum: s.rgb,
                    weight_sum: s.weight,
                    splat: [0, 1, 2].map(|c| f64::from_bits(sp[c].load(Ordering::Relaxed))),
                });
            }
        }
        out
    }

    /// Adds raw per-pixel sums (e.g. a checkpoint, or another shard's
    /// [`Film::accumulators`]) into this film. `acc` must be row-major over this film's pixel
    /// bounds.
    pub fn add_accumulators(&self, acc: &[PixelAccumulator]) -> Result<(), FilmError> {
        if acc.len() != self.pixel_bounds.area() {
            return Err(FilmError::GeometryMismatch(format!(
                "{} accumulators for a film of {} pixels",
                acc.len(),
                self.pixel_bounds.area()
            )));
        }
        let w = self.pixel_bounds.width();
        if w == 0 {
            return Ok(());
        }
        for (y, (row, src)) in self.rows.iter().zip(acc.chunks_exact(w)).enumerate() {
            let mut row = row.lock().unwrap_or_else(|e| e.into_inner());
            for (x, (dst, a)) in row.iter_mut().zip(src).enumerate() {
                for c in 0..3 {
                    dst.rgb[c] += a.rgb_sum[c];
                    atomic_add_f64(&self.splats[y * w + x][c], a.splat[c]);
                }
                dst.weight += a.weight_sum;
            }
        }
        Ok(())
    }

    /// Adds another film's sums and rejected-sample count into this one. Both must have the
    /// same full resolution and pixel bounds (the filters are not compared).
    pub fn add_film(&self, other: &Film) -> Result<(), FilmError> {
        if other.full_resolution != self.full_resolution || other.pixel_bounds != self.pixel_bounds {
            return Err(FilmError::GeometryMismatch(format!(
                "resolution {:?} pixels {:?} vs resolution {:?} pixels {:?}",
                other.full_resolution, other.pixel_bounds, self.full_resolution, self.pixel_bounds
            )));
        }
        self.add_accumulators(&other.accumulators())?;
        self.add_rejected(other.nan_or_inf_samples());
        Ok(())
    }

    /// Adds `n` to the rejected-sample count (e.g. when restoring a checkpoint).
    pub fn add_rejected(&self, n: u64) {
        self.rejected.fetch_add(n, Ordering::Relaxed);
    }

    /// Resets every sum and the rejected-sample count to zero.
    pub fn clear(&self) {
        for row in &self.rows {
            let mut row = row.lock().unwrap_or_else(|e| e.into_inner());
            row.iter_mut().for_each(|s| *s = SampleSums::default());
        }
        for sp in &self.splats {
            for a in sp {
                a.store(0, Ordering::Relaxed);
            }
        }
        self.rejected.store(0, Ordering::Relaxed);
    }
}

/// The camera-sample sums of one rectangle of film pixels, owned by one worker while it
/// renders (pbrt-v3's `FilmTile`). Made by [`Film::tile`], merged by [`Film::merge_tile`].
#[derive(Clone, Debug)]
pub struct FilmTile {
    bounds: PixelBounds,
    table: Arc<FilterTable>,
    max_sample_luminance: f32,
    pixels: Vec<SampleSums>,
    rejected: u64,
}

impl FilmTile {
    /// The film pixels this tile covers.
    pub fn pixel_bounds(&self) -> PixelBounds {
        self.bounds
    }

    /// The number of invalid samples given to this tile so far.
    pub fn nan_or_inf_samples(&self) -> u64 {
        self.rejected
    }

    /// Adds a camera sample of radiance `l` at raster position `p_film` with the camera's ray
    /// weight `sample_weight`, as pbrt-v3's `FilmTile::AddSample`: every tile pixel whose
    /// centre lies within the filter radius of `p_film` gets `w · sample_weight · L` added to
    /// its sum and `w` to its weight sum, with `w` the tabulated filter weight. An invalid `l`
    /// or `sample_weight` is counted and replaced by black (its filter weights still count, as
    /// in pbrt-v3's `SamplerIntegrator`).
    pub fn add_sample(&mut self, p_film: Vec2, l: Rgb, sample_weight: f32) {
        if !(p_film.x.is_finite() && p_film.y.is_finite()) {
            self.rejected += 1;
            return;
        }
        let lw = if valid_radiance(l) && sample_weight.is_finite() {
            let l = clamp_luminance(l, self.max_sample_luminance);
            [l.r as f64, l.g as f64, l.b as f64].map(|c| c * sample_weight as f64)
        } else {
            self.rejected += 1;
            [0.0; 3]
        };
        let t = &*self.table;
        let pd = p_film - Vec2::splat(0.5);
        let (x0, x1) = footprint(pd.x, t.radius.x);
        let (y0, y1) = footprint(pd.y, t.radius.y);
        let b = self.bounds;
        let (x0, x1) = (x0.max(b.min.x), x1.min(b.max.x));
        let (y0, y1) = (y0.max(b.min.y), y1.min(b.max.y));
        let w = b.width();
        for y in y0..y1 {
            let iy = FilterTable::index(y as f32 - pd.y, t.inv_radius.y);
            let row = (y - b.min.y) as usize * w;
            for x in x0..x1 {
                let ix = FilterTable::index(x as f32 - pd.x, t.inv_radius.x);
                let fw = t.values[iy * FILTER_TABLE_WIDTH + ix] as f64;
                let px = &mut self.pixels[row + (x - b.min.x) as usize];
                for (acc, l) in px.rgb.iter_mut().zip(lw) {
                    *acc += l * fw;
                }
                px.weight += fw;
            }
        }
    }
}
