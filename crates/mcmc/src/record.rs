//! Recording the samples of a chain (§3.1): a [`Recorder`] receives `(state, weight)` pairs.
//!
//! The basic Metropolis loop records the current state with weight 1 each step; the
//! expected-values loop records `(x, 1 − a)` and `(y, a)`; a start-up weight `w̄` (§3.3)
//! multiplies every weight. Anything that accumulates weighted states — a [`Histogram`], a
//! scalar mean ([`MeanRecorder`]), and later an image (splatting a path's contribution) — is a
//! `Recorder`, so all are fed the same way. [`Project`] maps states before recording (e.g. a
//! path to its pixel, a vector to one coordinate), and a pair `(A, B)` records into both.

use crate::error::{McmcError, Result};

/// Accumulates weighted samples of states of type `S`.
pub trait Recorder<S: ?Sized> {
    /// Adds `state` with `weight` (≥ 0).
    fn record(&mut self, state: &S, weight: f64);
}

impl<S: ?Sized, R: Recorder<S> + ?Sized> Recorder<S> for &mut R {
    fn record(&mut self, state: &S, weight: f64) {
        (**self).record(state, weight);
    }
}

impl<S: ?Sized, A: Recorder<S>, B: Recorder<S>> Recorder<S> for (A, B) {
    fn record(&mut self, state: &S, weight: f64) {
        self.0.record(state, weight);
        self.1.record(state, weight);
    }
}

/// Records nothing (for burn-in or when only the end state matters).
#[derive(Clone, Copy, Debug, Default)]
pub struct NoRecord;

impl<S: ?Sized> Recorder<S> for NoRecord {
    fn record(&mut self, _state: &S, _weight: f64) {}
}

/// Records `project(state)` into `inner`.
#[derive(Clone, Debug)]
pub struct Project<P, R> {
    project: P,
    inner: R,
}

impl<P, R> Project<P, R> {
    /// Wraps `inner`, recording `project(state)`.
    pub fn new(project: P, inner: R) -> Self {
        Project { project, inner }
    }
    /// The wrapped recorder.
    pub fn inner(&self) -> &R {
        &self.inner
    }
    /// Unwraps.
    pub fn into_inner(self) -> R {
        self.inner
    }
}

impl<S: ?Sized, T, P: Fn(&S) -> T, R: Recorder<T>> Recorder<S> for Project<P, R> {
    fn record(&mut self, state: &S, weight: f64) {
        let t = (self.project)(state);
        self.inner.record(&t, weight);
    }
}

/// A weighted histogram of scalar states on `[lo, hi)` with equal-width bins. Weight falling
/// outside the range (or on NaN) is counted in [`Histogram::outside_weight`]; the last bin
/// includes `hi` itself.
#[derive(Clone, Debug, PartialEq)]
pub struct Histogram {
    lo: f64,
    hi: f64,
    bins: Vec<f64>,
    total_weight: f64,
    outside_weight: f64,
    records: u64,
}

impl Histogram {
    /// `bins` equal bins on `[lo, hi]`.
    pub fn new(lo: f64, hi: f64, bins: usize) -> Result<Self> {
        if !(lo.is_finite() && hi.is_finite() && lo < hi) || bins == 0 {
            return Err(McmcError::InvalidArgument(format!(
                "histogram needs finite lo < hi and ≥ 1 bin (got [{lo}, {hi}], {bins})"
            )));
        }
        Ok(Histogram {
            lo,
            hi,
            bins: vec![0.0; bins],
            total_weight: 0.0,
            outside_weight: 0.0,
            records: 0,
        })
    }

    /// Number of bins.
    pub fn len(&self) -> usize {
        self.bins.len()
    }

    /// True if there are no bins (never: at least one is required).
    pub fn is_empty(&self) -> bool {
        self.bins.is_empty()
    }

    /// Lower end of the range.
    pub fn lo(&self) -> f64 {
        self.lo
    }

    /// Upper end of the range.
    pub fn hi(&self) -> f64 {
        self.hi
    }

    /// Width of one bin.
    pub fn bin_width(&self) -> f64 {
        (self.hi - self.lo) / self.bins.len() as f64
    }

    /// `[left, right)` edges of bin `i`.
    pub fn bin_edges(&self, i: usize) -> (f64, f64) {
        let w = self.bin_width();
        (self.lo + w * i as f64, self.lo + w * (i + 1) as f64)
    }

    /// Centre of bin `i`.
    pub fn bin_center(&self, i: usize) -> f64 {
        let (a, b) = self.bin_edges(i);
        0.5 * (a + b)
    }

    /// The bin containing `x`, if any.
    pub fn bin_of(&self, x: f64) -> Option<usize> {
        if !(x >= self.lo && x <= self.hi) {
            return None;
        }
        let i = ((x - self.lo) / self.bin_width()) as usize;
        Some(i.min(self.bins.len() - 1))
    }

    /// Accumulated weight per bin.
    pub fn weights(&self) -> &[f64] {
        &self.bins
    }

    /// Total weight recorded (inside and outside the range).
    pub fn total_weight(&self) -> f64 {
        self.total_weight
    }

    /// Weight recorded outside `[lo, hi]`.
    pub fn outside_weight(&self) -> f64 {
        self.outside_weight
    }

    /// Number of `record` calls.
    pub fn records(&self) -> u64 {
        self.records
    }

    /// Estimated probability density per bin: `weight_i / (total · width)` (integrates to the
    /// fraction of weight inside the range).
    pub fn density(&self) -> Vec<f64> {
        let norm = self.total_weight * self.bin_width();
        self.bins.iter().map(|w| w / norm).collect()
    }

    /// `weight_i · scale / width`: e.g. with `scale = 1/steps` and start-up weights, an
    /// estimate of the unnormalised `f` itself (§3.3).
    pub fn scaled_density(&self, scale: f64) -> Vec<f64> {
        let w = self.bin_width();
        self.bins.iter().map(|b| b * scale / w).collect()
    }

    /// Adds another histogram with the same bins.
    pub fn merge(&mut self, other: &Histogram) -> Result<()> {
        if other.lo != self.lo || other.hi != self.hi || other.bins.len() != self.bins.len() {
            return Err(McmcError::InvalidArgument(
                "merging histograms with different bins".into(),
            ));
        }
        for (a, b) in self.bins.iter_mut().zip(&other.bins) {
            *a += b;
        }
        self.total_weight += other.total_weight;
        self.outside_weight += other.outside_weight;
        self.records += other.records;
        Ok(())
    }

    /// The exact probability of each bin under a density given by its CDF `cdf` (normalised
    /// on the histogram's range): `cdf(right) − cdf(left)`.
    pub fn bin_probabilities(&self, cdf: impl Fn(f64) -> f64) -> Vec<f64> {
        (0..self.bins.len())
            .map(|i| {
                let (a, b) = self.bin_edges(i);
                cdf(b) - cdf(a)
            })
            .collect()
    }

    /// L1 distance `Σ_i |density_i − exact_i| · width` between the estimated density and the
    /// exact bin-averaged density `probabilities_i / width` (0 = perfect, 2 = disjoint).
    pub fn l1_error(&self, probabilities: &[f64]) -> f64 {
        let w = self.bin_width();
        self.density()
            .iter()
            .zip(probabilities)
            .map(|(d, p)| (d * w - p).abs())
            .sum()
    }
}

impl Recorder<f64> for Histogram {
    fn record(&mut self, x: &f64, weight: f64) {
        self.records += 1;
        self.total_weight += weight;
        match self.bin_of(*x) {
            Some(i) => self.bins[i] += weight,
            None => self.outside_weight += weight,
        }
    }
}

/// Weighted mean of `g(state)`: accumulates `Σ w·g` and `Σ w` (the `(1/N) Σ g(Xᵢ)` of eq. 3.10).
#[derive(Clone, Debug)]
pub struct MeanRecorder<G> {
    g: G,
    weighted_sum: f64,
    total_weight: f64,
    records: u64,
}

impl<G> MeanRecorder<G> {
    /// A recorder of `g(state)`.
    pub fn new(g: G) -> Self {
        MeanRecorder {
            g,
            weighted_sum: 0.0,
            total_weight: 0.0,
            records: 0,
        }
    }
    /// `Σ w·g / Σ w` (NaN before any weight).
    pub fn mean(&self) -> f64 {
        self.weighted_sum / self.total_weight
    }
    /// `Σ w·g`.
    pub fn weighted_sum(&self) -> f64 {
        self.weighted_sum
    }
    /// `Σ w`.
    pub fn total_weight(&self) -> f64 {
        self.total_weight
    }
    /// Number of `record` calls.
    pub fn records(&self) -> u64 {
        self.records
    }
}

impl<S: ?Sized, G: Fn(&S) -> f64> Recorder<S> for MeanRecorder<G> {
    fn record(&mut self, state: &S, weight: f64) {
        self.weighted_sum += weight * (self.g)(state);
        self.total_weight += weight;
        self.records += 1;
    }
}

/// Stores `g(state)` of every record call, ignoring the weight: the time series for
/// autocorrelation diagnostics of the basic algorithm ([`crate::diagnostics`]).
#[derive(Clone, Debug)]
pub struct TraceRecorder<G> {
    g: G,
    /// The recorded values, in order.
    pub values: Vec<f64>,
}

impl<G> TraceRecorder<G> {
    /// A trace of `g(state)`.
    pub fn new(g: G) -> Self {
        TraceRecorder { g, values: Vec::new() }
    }
}

impl<S: ?Sized, G: Fn(&S) -> f64> Recorder<S> for TraceRecorder<G> {
    fn record(&mut self, state: &S, _weight: f64) {
        self.values.push((self.g)(state));
    }
}

/// Weighted counts of discrete states `0..n` (for finite chains).
#[derive(Clone, Debug, PartialEq)]
pub struct StateCounts {
    /// Weight per state.
    pub counts: Vec<f64>,
}

impl StateCounts {
    /// Zero counts for `n` states.
    pub fn new(n: usize) -> Self {
        StateCounts { counts: vec![0.0; n] }
    }
    /// Counts normalised to sum to 1.
    pub fn frequencies(&self) -> Vec<f64> {
        let s: f64 = self.counts.iter().sum();
        self.counts.iter().map(|c| c / s).collect()
    }
}

impl Recorder<usize> for StateCounts {
    fn record(&mut self, state: &usize, weight: f64) {
        if let Some(c) = self.counts.get_mut(*state) {
            *c += weight;
        }
    }
}
