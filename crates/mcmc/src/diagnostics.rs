//! Diagnostics: means with standard errors, autocorrelation, integrated autocorrelation time,
//! effective sample size, and the χ² goodness-of-fit test (with the regularised incomplete gamma
//! function written out here).
//!
//! Per-mutation acceptance counts are in [`crate::metropolis::StepCounts`].

use crate::error::{McmcError, Result};

/// A sample mean with its standard error `s/√n` (`s` the unbiased sample standard deviation).
/// Valid for *independent* samples, e.g. the estimates of independent chains.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeanEstimate {
    /// The mean.
    pub mean: f64,
    /// Its standard error.
    pub std_error: f64,
    /// Number of samples.
    pub count: usize,
}

impl MeanEstimate {
    /// Mean and standard error of independent samples (at least 2).
    pub fn from_samples(xs: &[f64]) -> Result<Self> {
        let n = xs.len();
        if n < 2 {
            return Err(McmcError::InvalidArgument(
                "a standard error needs at least 2 samples".into(),
            ));
        }
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        Ok(MeanEstimate {
            mean,
            std_error: (var / n as f64).sqrt(),
            count: n,
        })
    }
}

/// In-place iterative radix-2 FFT of `(re, im)` (length a power of two); `inverse` omits the
/// 1/n scaling.
fn fft(re: &mut [f64], im: &mut [f64], inverse: bool) {
    let n = re.len();
    let mut j = 0;
    for i in 1..n {
        let mut bit = n >> 1;
        while j & bit != 0 {
            j ^= bit;
            bit >>= 1;
        }
        j |= bit;
        if i < j {
            re.swap(i, j);
            im.swap(i, j);
        }
    }
    let mut len = 2;
    while len <= n {
        let ang = 2.0 * std::f64::consts::PI / len as f64 * if inverse { 1.0 } else { -1.0 };
        let (wr, wi) = (ang.cos(), ang.sin());
        for start in (0..n).step_by(len) {
            let (mut cr, mut ci) = (1.0, 0.0);
            for k in 0..len / 2 {
                let (a, b) = (start + k, start + k + len / 2);
                let tr = re[b] * cr - im[b] * ci;
                let ti = re[b] * ci + im[b] * cr;
                re[b] = re[a] - tr;
                im[b] = im[a] - ti;
                re[a] += tr;
                im[a] += ti;
                let ncr = cr * wr - ci * wi;
                ci = cr * wi + ci * wr;
                cr = ncr;
            }
        }
        len <<= 1;
    }
}

/// The normalised autocorrelation `ρ(t) = C(t)/C(0)` for `t = 0..n`, with the biased
/// autocovariance `C(t) = (1/n) Σ_{i<n−t} (x_i − x̄)(x_{i+t} − x̄)`, computed by FFT in
/// O(n log n). A constant series gives ρ = 1 at lag 0 and 0 elsewhere.
pub fn autocorrelation(xs: &[f64]) -> Vec<f64> {
    let n = xs.len();
    if n == 0 {
        return Vec::new();
    }
    let mean = xs.iter().sum::<f64>() / n as f64;
    let size = (2 * n).next_power_of_two();
    let mut re = vec![0.0; size];
    let mut im = vec![0.0; size];
    for (r, x) in re.iter_mut().zip(xs) {
        *r = x - mean;
    }
    fft(&mut re, &mut im, false);
    for (r, i) in re.iter_mut().zip(im.iter_mut()) {
        *r = *r * *r + *i * *i;
        *i = 0.0;
    }
    fft(&mut re, &mut im, true);
    let c0 = re[0];
    if c0 <= 0.0 {
        let mut out = vec![0.0; n];
        out[0] = 1.0;
        return out;
    }
    re.truncate(n);
    re.iter().map(|c| c / c0).collect()
}

/// The integrated autocorrelation time of a series, with its window and effective sample size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AutocorrelationTime {
    /// `τ = 1 + 2 Σ_{t=1}^{M} ρ(t)` (so τ = 1 for independent samples).
    pub tau: f64,
    /// The window `M` chosen by Sokal's rule.
    pub window: usize,
    /// `n / τ`.
    pub effective_sample_size: f64,
    /// True if the rule found a window `M ≥ c·τ(M)` shorter than the series; false means the
    /// series is too short for a reliable τ (then `tau` uses the longest window, n/2).
    pub converged: bool,
}

/// Integrated autocorrelation time by Sokal's automatic windowing (Sokal 1997, "Monte Carlo
/// methods in statistical mechanics", §3): the smallest `M` with `M ≥ c·τ(M)`, `c = 5`.
/// The variance of the mean of `n` correlated samples is `τ·σ²/n`.
pub fn integrated_autocorrelation_time(xs: &[f64]) -> Result<AutocorrelationTime> {
    const C: f64 = 5.0;
    let n = xs.len();
    if n < 4 {
        return Err(McmcError::InvalidArgument(
            "autocorrelation time needs at least 4 samples".into(),
        ));
    }
    if xs.iter().any(|x| !x.is_finite()) {
        return Err(McmcError::InvalidArgument(
            "autocorrelation of a series with non-finite values".into(),
        ));
    }
    let rho = autocorrelation(xs);
    let max_window = n / 2;
    let mut tau = 1.0;
    for (m, r) in rho.iter().enumerate().take(max_window + 1).skip(1) {
        tau += 2.0 * r;
        if m as f64 >= C * tau {
            let tau = tau.max(1.0 / n as f64);
            return Ok(AutocorrelationTime {
                tau,
                window: m,
                effective_sample_size: n as f64 / tau,
                converged: true,
            });
        }
    }
    let tau = tau.max(1.0 / n as f64);
    Ok(AutocorrelationTime {
        tau,
        window: max_window,
        effective_sample_size: n as f64 / tau,
        converged: false,
    })
}

/// `n / τ` (see [`integrated_autocorrelation_time`]).
pub fn effective_sample_size(xs: &[f64]) -> Result<f64> {
    Ok(integrated_autocorrelation_time(xs)?.effective_sample_size)
}

/// `ln Γ(x)` for `x > 0` (Lanczos approximation, g = 7, 9 terms; relative error ~1e-15).
pub fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const COEF: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Γ(x)Γ(1−x) = π / sin(πx).
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = COEF[0];
    let t = x + G + 0.5;
    for (i, c) in COEF.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// The regularised lower incomplete gamma function `P(a, x) = γ(a, x)/Γ(a)` (`a > 0, x ≥ 0`):
/// series for `x < a + 1`, continued fraction (modified Lentz) otherwise.
pub fn gamma_p(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x < a + 1.0 {
        gamma_series(a, x)
    } else {
        1.0 - gamma_cf(a, x)
    }
}

/// The regularised upper incomplete gamma function `Q(a, x) = 1 − P(a, x)`, computed without
/// cancellation in the upper tail.
pub fn gamma_q(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 1.0;
    }
    if x < a + 1.0 {
        1.0 - gamma_series(a, x)
    } else {
        gamma_cf(a, x)
    }
}

fn gamma_series(a: f64, x: f64) -> f64 {
    let mut ap = a;
    let mut sum = 1.0 / a;
    let mut del = sum;
    for _ in 0..10_000 {
        ap += 1.0;
        del *= x / ap;
        sum += del;
        if del.abs() < sum.abs() * 1e-16 {
            break;
        }
    }
    (sum.ln() - x + a * x.ln() - ln_gamma(a)).exp()
}

fn gamma_cf(a: f64, x: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let mut b = x + 1.0 - a;
    let mut c = 1.0 / TINY;
    let mut d = 1.0 / b;
    let mut h = d;
    for i in 1..10_000 {
        let an = -(i as f64) * (i as f64 - a);
        b += 2.0;
        d = an * d + b;
        if d.abs() < TINY {
            d = TINY;
        }
        c = b + an / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() < 1e-16 {
            break;
        }
    }
    (-x + a * x.ln() - ln_gamma(a)).exp() * h
}

/// The upper tail `P(χ²_k ≥ x) = Q(k/2, x/2)`.
pub fn chi_square_sf(x: f64, dof: usize) -> f64 {
    gamma_q(dof as f64 / 2.0, x / 2.0)
}

/// The result of a χ² goodness-of-fit test.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChiSquare {
    /// `Σ (O_i − E_i)² / E_i` over the (pooled) bins.
    pub statistic: f64,
    /// Degrees of freedom: pooled bins − 1.
    pub dof: usize,
    /// `P(χ²_dof ≥ statistic)`.
    pub p_value: f64,
    /// Number of bins after pooling.
    pub bins: usize,
}

/// Pearson's χ² test of observed counts against expected bin probabilities.
///
/// `observed` are counts of **independent** samples (for MCMC output: thin by the integrated
/// autocorrelation time, or use the end states of independent chains); `probabilities` must sum
/// to 1 within 1e-6 (include a bin for "outside" if needed). Adjacent bins are pooled, left to
/// right, until each expected count `N·p` is at least `min_expected` (5 is the usual rule).
pub fn chi_square_test(observed: &[f64], probabilities: &[f64], min_expected: f64) -> Result<ChiSquare> {
    if observed.len() != probabilities.len() || observed.is_empty() {
        return Err(McmcError::InvalidArgument(format!(
            "χ² test: {} observed bins vs {} probabilities",
            observed.len(),
            probabilities.len()
        )));
    }
    if observed
        .iter()
        .chain(probabilities)
        .any(|v| !(v.is_finite() && *v >= 0.0))
    {
        return Err(McmcError::InvalidArgument(
            "χ² test: counts and probabilities must be finite and ≥ 0".into(),
        ));
    }
    let psum: f64 = probabilities.iter().sum();
    if (psum - 1.0).abs() > 1e-6 {
        return Err(McmcError::InvalidArgument(format!(
            "χ² test: probabilities sum to {psum}, not 1"
        )));
    }
    let n: f64 = observed.iter().sum();
    if n <= 0.0 {
        return Err(McmcError::InvalidArgument("χ² test: no observations".into()));
    }
    let mut pooled: Vec<(f64, f64)> = Vec::new();
    let (mut o, mut e) = (0.0, 0.0);
    for (ob, p) in observed.iter().zip(probabilities) {
        o += ob;
        e += n * p;
        if e >= min_expected {
            pooled.push((o, e));
            o = 0.0;
            e = 0.0;
        }
    }
    if e > 0.0 || o > 0.0 {
        match pooled.last_mut() {
            Some(last) => {
                last.0 += o;
                last.1 += e;
            }
            None => pooled.push((o, e)),
        }
    }
    if pooled.len() < 2 {
        return Err(McmcError::InvalidArgument(
            "χ² test: fewer than 2 bins after pooling (too few samples)".into(),
        ));
    }
    let mut statistic = 0.0;
    for &(o, e) in &pooled {
        if e == 0.0 {
            if o > 0.0 {
                statistic = f64::INFINITY;
            }
            continue;
        }
        statistic += (o - e).powi(2) / e;
    }
    let dof = pooled.len() - 1;
    let p_value = if statistic.is_finite() {
        chi_square_sf(statistic, dof)
    } else {
        0.0
    };
    Ok(ChiSquare {
        statistic,
        dof,
        p_value,
        bins: pooled.len(),
    })
}

/// χ² test of a [`crate::Histogram`] against exact bin probabilities, treating
/// `weight · count_scale` as counts (use `count_scale = ESS / N` to account, approximately, for
/// autocorrelated MCMC samples; 1 for independent samples). Weight recorded outside the range is
/// an extra bin with probability `1 − Σ probabilities`.
pub fn histogram_chi_square(
    histogram: &crate::Histogram,
    probabilities: &[f64],
    count_scale: f64,
) -> Result<ChiSquare> {
    let mut observed: Vec<f64> = histogram.weights().iter().map(|w| w * count_scale).collect();
    let mut probs = probabilities.to_vec();
    let rest = 1.0 - probs.iter().sum::<f64>();
    if histogram.outside_weight() > 0.0 || rest > 1e-9 {
        observed.push(histogram.outside_weight() * count_scale);
        probs.push(rest.max(0.0));
    }
    chi_square_test(&observed, &probs, 5.0)
}

/// Every `step`-th element starting at index `step − 1` (thinning a correlated series).
pub fn thin<T: Clone>(xs: &[T], step: usize) -> Vec<T> {
    let step = step.max(1);
    xs.iter().skip(step - 1).step_by(step).cloned().collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gamma_functions_match_known_values() {
        // ln Γ(n) = ln (n−1)!
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-12);
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-12);
        // Q(1, x) = e^{-x}
        for x in [0.1, 1.0, 3.0, 10.0, 40.0] {
            assert!((gamma_q(1.0, x) - (-x).exp()).abs() < 1e-13 * (1.0 + (-x).exp()));
            assert!((gamma_p(1.0, x) + gamma_q(1.0, x) - 1.0).abs() < 1e-14);
        }
        // Standard χ² critical values: P(χ²₁ ≥ 3.841459) = 0.05, P(χ²₁₀ ≥ 18.307038) = 0.05,
        // P(χ²₂₀ ≥ 45.314746) = 0.001.
        assert!((chi_square_sf(3.841_458_820_694_124, 1) - 0.05).abs() < 1e-9);
        assert!((chi_square_sf(18.307_038_053_275_146, 10) - 0.05).abs() < 1e-9);
        assert!((chi_square_sf(45.314_746_618_070_16, 20) - 0.001).abs() < 1e-9);
    }

    #[test]
    fn chi_square_pools_and_detects() {
        let p = [0.25; 4];
        let ok = chi_square_test(&[25.0, 24.0, 26.0, 25.0], &p, 5.0).unwrap();
        assert_eq!(ok.dof, 3);
        assert!(ok.p_value > 0.9);
        let bad = chi_square_test(&[100.0, 0.0, 0.0, 0.0], &p, 5.0).unwrap();
        assert!(bad.p_value < 1e-20);
        // Bins of 1% expected with 100 samples are pooled into groups of ≥ 5 expected.
        let pooled = chi_square_test(&vec![1.0; 100], &vec![0.01; 100], 5.0).unwrap();
        assert_eq!(pooled.bins, 20);
        assert!(chi_square_test(&[1.0], &[0.5], 5.0).is_err());
    }

    #[test]
    fn autocorrelation_time_of_ar1() {
        // AR(1): x_{t+1} = φ x_t + ε, τ = (1+φ)/(1−φ) = 3 for φ = 0.5.
        let mut rng = crate::Rng::new(11, 0);
        let phi = 0.5;
        let mut x = 0.0;
        let xs: Vec<f64> = (0..100_000)
            .map(|_| {
                // a centred uniform noise suffices
                x = phi * x + (rng.uniform_f64() - 0.5);
                x
            })
            .collect();
        let t = integrated_autocorrelation_time(&xs).unwrap();
        assert!(t.converged);
        // The windowed estimator has relative sd ≈ sqrt(2(2M+1)/n) ≈ 0.02 for M ≈ 15; allow 10%.
        assert!((t.tau - 3.0).abs() < 0.3, "tau = {}", t.tau);
        let ind: Vec<f64> = (0..10_000).map(|_| rng.uniform_f64()).collect();
        let ti = integrated_autocorrelation_time(&ind).unwrap();
        assert!((ti.tau - 1.0).abs() < 0.2, "tau = {}", ti.tau);
    }
}
