//! The computations behind `mlt tutorial`: the examples of the seed notes, returning plain
//! data (printing and plotting live in the command-line crate).
//!
//! All examples use fixed seeds passed in by the caller; chains run in parallel with
//! [`run_chains`], so the results do not depend on the number of threads.

use crate::chain::{self, TransitionMatrix};
use crate::diagnostics::{
    histogram_chi_square, integrated_autocorrelation_time, AutocorrelationTime, ChiSquare, MeanEstimate,
};
use crate::error::Result;
use crate::metropolis::{Metropolis, Mixture, Mutation, RecordMode, StepCounts};
use crate::mutations::{UniformIndependent, UniformPerturbation};
use crate::record::{Histogram, MeanRecorder, Recorder, TraceRecorder};
use crate::rejection;
use crate::rng::Rng;
use crate::startup::{estimate_integral, run_chains, seed_chain, ChainIntegral, IntegralEstimate};

/// The 1D target of §3.4 (eq. 3.8): `f(x) = (x − 0.5)²` on `[0, 1]`, 0 elsewhere.
pub fn target_1d(x: f64) -> f64 {
    if (0.0..=1.0).contains(&x) {
        (x - 0.5) * (x - 0.5)
    } else {
        0.0
    }
}

/// [`target_1d`] taking its argument by reference, as [`Metropolis`] wants.
pub fn f1d(x: &f64) -> f64 {
    target_1d(*x)
}

/// `∫₀¹ (x − 0.5)² dx = 1/12`.
pub const INTEGRAL_1D: f64 = 1.0 / 12.0;

/// The normalised density of [`target_1d`]: `12 (x − 0.5)²` on `[0, 1]`.
pub fn density_1d(x: f64) -> f64 {
    12.0 * target_1d(x)
}

/// The CDF of [`density_1d`]: `4 (x − 0.5)³ + 0.5` on `[0, 1]`.
pub fn cdf_1d(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    4.0 * (x - 0.5).powi(3) + 0.5
}

// ---------------------------------------------------------------------------------------------
// sleep

/// The early-sleep / late-night chain of §2.2: state 0 = early, 1 = late.
pub fn sleep_matrix() -> TransitionMatrix {
    TransitionMatrix::new(vec![vec![0.7, 0.3], vec![0.1, 0.9]]).expect("valid matrix")
}

/// Results of the sleep example.
#[derive(Clone, Debug)]
pub struct SleepExample {
    /// The transition matrix.
    pub matrix: TransitionMatrix,
    /// Exact distribution `[early, late]` on day `d` (index `d − 1`), starting early on day 1:
    /// day 2 = `[0.7, 0.3]`, day 3 = `[0.52, 0.48]` (eq. 5.4).
    pub days: Vec<[f64; 2]>,
    /// Fraction of `ensemble_chains` simulated sleepers in each state on each day.
    pub ensemble: Vec<[f64; 2]>,
    /// Number of simulated sleepers.
    pub ensemble_chains: usize,
    /// The stationary distribution (exact linear solve).
    pub stationary: Vec<f64>,
    /// `max |π_i p_ij − π_j p_ji|`.
    pub detailed_balance_violation: f64,
    /// Irreducible?
    pub irreducible: bool,
    /// Period (1 = aperiodic).
    pub period: usize,
    /// One long trajectory: `(day, fraction of late nights up to that day)` at checkpoints.
    pub trajectory_checkpoints: Vec<(usize, f64)>,
    /// The running late-night frequency of that trajectory on every day.
    pub running_late: Vec<f64>,
}

/// The sleep example: exact `m·Pⁿ` for `days` days, 2000 simulated sleepers, one trajectory of
/// `trajectory_days` days.
pub fn sleep(seed: u64, days: usize, trajectory_days: usize) -> Result<SleepExample> {
    let matrix = sleep_matrix();
    let dists = matrix.distributions(&[1.0, 0.0], days.saturating_sub(1))?;
    let days_v: Vec<[f64; 2]> = dists.iter().map(|d| [d[0], d[1]]).collect();
    let stationary = matrix.stationary()?;
    let class = matrix.classify();
    let ensemble_chains = 2000;
    let trajectories: Vec<Vec<usize>> = run_chains(ensemble_chains, seed, |_, rng| {
        matrix.sample_trajectory(0, days.saturating_sub(1), rng)
    })?;
    let ensemble = (0..days)
        .map(|d| {
            let late = trajectories.iter().filter(|t| t[d] == 1).count() as f64;
            let f = late / ensemble_chains as f64;
            [1.0 - f, f]
        })
        .collect();
    let mut rng = Rng::new(seed, u64::MAX);
    let traj = matrix.sample_trajectory(0, trajectory_days.saturating_sub(1), &mut rng)?;
    let running_late = chain::running_frequency(&traj, 1);
    let mut trajectory_checkpoints = Vec::new();
    let mut d = 10;
    while d <= trajectory_days {
        trajectory_checkpoints.push((d, running_late[d - 1]));
        d *= 10;
    }
    Ok(SleepExample {
        detailed_balance_violation: matrix.detailed_balance_violation(&stationary)?,
        irreducible: class.is_irreducible(),
        period: class.periods[0],
        matrix,
        days: days_v,
        ensemble,
        ensemble_chains,
        stationary,
        trajectory_checkpoints,
        running_late,
    })
}

// ---------------------------------------------------------------------------------------------
// grid

/// Convergence of the torus walk for one grid size.
#[derive(Clone, Debug)]
pub struct GridConvergence {
    /// Grid side `n` (`n²` states).
    pub n: usize,
    /// Total-variation distance between `p_i` (started at vertex 0) and the uniform `p*`, for
    /// `i = 0..=steps`.
    pub tv: Vec<f64>,
    /// `max_v |π_v − 1/n²|` for the exactly solved stationary distribution.
    pub stationary_deviation: f64,
    /// Detailed-balance violation of the uniform distribution.
    pub detailed_balance_violation: f64,
    /// First step with TV < 10⁻³.
    pub steps_to_1e_3: Option<usize>,
}

/// Results of the grid example.
#[derive(Clone, Debug)]
pub struct GridExample {
    /// Side of the grid used for the reachability counts.
    pub reach_n: usize,
    /// Vertices with non-zero probability after `k = 0, 1, 2, …` steps (1, 5, 13, 25, …).
    pub reachable: Vec<usize>,
    /// Convergence for each grid size.
    pub sizes: Vec<GridConvergence>,
}

/// The torus walk of §5.1: reachable vertices on a 9×9 grid, and convergence to the uniform
/// `p*` for each of `sizes`.
pub fn grid(sizes: &[usize], steps: usize) -> Result<GridExample> {
    let reach_n = 9;
    let m = TransitionMatrix::torus_walk(reach_n)?;
    let mut start = vec![0.0; reach_n * reach_n];
    start[0] = 1.0;
    let reachable = m
        .distributions(&start, 4)?
        .iter()
        .map(|d| chain::support_size(d))
        .collect();
    let mut out = Vec::new();
    for &n in sizes {
        let m = TransitionMatrix::torus_walk(n)?;
        let states = n * n;
        let uniform = vec![1.0 / states as f64; states];
        let mut start = vec![0.0; states];
        start[0] = 1.0;
        let tv: Vec<f64> = m
            .distributions(&start, steps)?
            .iter()
            .map(|d| chain::total_variation(d, &uniform))
            .collect();
        let pi = m.stationary()?;
        let stationary_deviation = pi.iter().map(|p| (p - 1.0 / states as f64).abs()).fold(0.0, f64::max);
        out.push(GridConvergence {
            n,
            steps_to_1e_3: tv.iter().position(|&t| t < 1e-3),
            tv,
            stationary_deviation,
            detailed_balance_violation: m.detailed_balance_violation(&uniform)?,
        });
    }
    Ok(GridExample {
        reach_n,
        reachable,
        sizes: out,
    })
}

// ---------------------------------------------------------------------------------------------
// rejection

/// One acceptance-rejection run.
#[derive(Clone, Debug)]
pub struct RejectionRun {
    /// What was done.
    pub label: String,
    /// The bound used, in words.
    pub bound: String,
    /// Candidates drawn.
    pub proposals: u64,
    /// Accepted / proposed.
    pub acceptance_rate: f64,
    /// The exact acceptance rate (`∫f / bound mass`).
    pub expected_acceptance: f64,
    /// Histogram of the accepted samples.
    pub histogram: Histogram,
    /// χ² against the exact bin probabilities (the samples are independent).
    pub chi_square: ChiSquare,
    /// L1 error of the histogram density.
    pub l1: f64,
}

/// The envelope density of variant (b): `g(x) = 4|x − 0.5|` on `[0, 1]`; with `c = 1/8`,
/// `c·g(x) = |x − 0.5|/2 ≥ (x − 0.5)²` there.
pub fn envelope_density(x: f64) -> f64 {
    if (0.0..=1.0).contains(&x) {
        4.0 * (x - 0.5).abs()
    } else {
        0.0
    }
}

/// Draws from [`envelope_density`]: `|x − 0.5| = 0.5 √ξ₁` (density `8u` on `[0, 0.5]`), sign by ξ₂.
pub fn sample_envelope_density(rng: &mut Rng) -> f64 {
    let u = 0.5 * rng.uniform_f64().sqrt();
    if rng.uniform_f64() < 0.5 {
        0.5 - u
    } else {
        0.5 + u
    }
}

/// Both variants of §2.1 on `f(x) = (x − 0.5)²`, `count` samples each, `bins` histogram bins.
pub fn rejection_example(seed: u64, count: usize, bins: usize) -> Result<Vec<RejectionRun>> {
    let mut out = Vec::new();
    let mut rng = Rng::new(seed, 0);
    let a = rejection::sample_uniform_bound(target_1d, 0.0, 1.0, 0.25, count, &mut rng)?;
    let mut rng = Rng::new(seed, 1);
    let c = 0.125;
    let b = rejection::sample_envelope(
        |x: &f64| target_1d(*x),
        sample_envelope_density,
        |x: &f64| envelope_density(*x),
        c,
        count,
        &mut rng,
    )?;
    for (label, bound, res, expected) in [
        ("(a) X ~ U(0,1), Y ~ U(0, f_max)", "f_max = 0.25", a, INTEGRAL_1D / 0.25),
        (
            "(b) X ~ g = 4|x-0.5|, accept f/(c g)",
            "c = 1/8, c·g = |x-0.5|/2",
            b,
            INTEGRAL_1D / c,
        ),
    ] {
        let mut h = Histogram::new(0.0, 1.0, bins)?;
        for x in &res.samples {
            h.record(x, 1.0);
        }
        let probs = h.bin_probabilities(cdf_1d);
        out.push(RejectionRun {
            label: label.into(),
            bound: bound.into(),
            proposals: res.proposals,
            acceptance_rate: res.acceptance_rate(),
            expected_acceptance: expected,
            chi_square: histogram_chi_square(&h, &probs, 1.0)?,
            l1: h.l1_error(&probs),
            histogram: h,
        });
    }
    Ok(out)
}

// ---------------------------------------------------------------------------------------------
// metropolis-1d

/// mutate₁ of §3.4: a fresh uniform sample, `T = 1`.
pub fn mutate1() -> UniformIndependent {
    UniformIndependent::unit()
}

/// mutate₂ of §3.4: `x + 0.1(ξ − 0.5)`, `T = 10` within ±0.05.
pub fn mutate2() -> UniformPerturbation {
    UniformPerturbation { width: 0.1 }
}

/// The mutation of one panel of §3.4.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Panel1d {
    /// mutate₁ only.
    Mutate1,
    /// 10% mutate₁ + 90% mutate₂.
    Mixture,
    /// mutate₂ only.
    Mutate2,
}

impl Panel1d {
    /// The mutation.
    pub fn mutation(self) -> Box<dyn Mutation<f64> + Send> {
        match self {
            Panel1d::Mutate1 => Box::new(mutate1()),
            Panel1d::Mutate2 => Box::new(mutate2()),
            Panel1d::Mixture => Box::new(
                Mixture::new(vec![
                    (0.1, Box::new(mutate1()) as Box<dyn Mutation<f64> + Send>),
                    (0.9, Box::new(mutate2())),
                ])
                .expect("valid mixture"),
            ),
        }
    }
    /// A title for tables and plots.
    pub fn title(self) -> &'static str {
        match self {
            Panel1d::Mutate1 => "mutate1 only",
            Panel1d::Mixture => "10% mutate1 + 90% mutate2",
            Panel1d::Mutate2 => "mutate2 only",
        }
    }
}

/// One panel of the §3.4 figure.
#[derive(Clone, Debug)]
pub struct Metropolis1dPanel {
    /// Title.
    pub title: String,
    /// Which mutation.
    pub panel: Panel1d,
    /// Number of Metropolis steps (= recorded samples of the basic loop).
    pub samples: u64,
    /// The seed state X₀ (uniform).
    pub x0: f64,
    /// Histogram of the basic loop (weight 1 per step).
    pub basic: Histogram,
    /// Histogram of the expected-values loop, same chain.
    pub expected: Histogram,
    /// L1 errors (basic, expected values).
    pub l1: (f64, f64),
    /// χ² of the basic histogram, treating the N correlated samples as N counts (naive).
    pub chi_square_naive: ChiSquare,
    /// χ² with counts scaled by ESS/N (basic, expected values); None when the effective
    /// sample size is too small for a test (fewer than 2 bins with ≥ 5 expected).
    pub chi_square_ess: (Option<ChiSquare>, Option<ChiSquare>),
    /// Integrated autocorrelation time of X (basic loop).
    pub tau: AutocorrelationTime,
    /// Per-mutation counts, with the mutations' names.
    pub stats: Vec<(String, StepCounts)>,
    /// Fraction of the basic samples with X > 0.5.
    pub fraction_above_half: f64,
}

/// One chain of §3.4: X₀ uniform, `samples` steps of `panel`'s mutation, recorded both ways.
///
/// The basic and the expected-values histograms come from *the same* chain: the chain is run
/// twice from the same generator state, and recording draws no random numbers, so both runs
/// visit exactly the same states.
pub fn metropolis_1d_panel(panel: Panel1d, samples: u64, bins: usize, rng: &mut Rng) -> Result<Metropolis1dPanel> {
    let x0 = rng.uniform_f64();
    let start = rng.clone();
    let mut basic = (Histogram::new(0.0, 1.0, bins)?, TraceRecorder::new(|x: &f64| *x));
    let mut chain = Metropolis::new(x0, f1d, panel.mutation())?;
    let mut r = start.clone();
    chain.run(samples, &mut r, &mut basic, 1.0)?;
    let stats = chain
        .component_names()
        .iter()
        .cloned()
        .zip(chain.stats().iter().copied())
        .collect();
    let mut expected = Histogram::new(0.0, 1.0, bins)?;
    let mut chain = Metropolis::new(x0, f1d, panel.mutation())?.with_record_mode(RecordMode::ExpectedValues);
    let mut r2 = start;
    chain.run(samples, &mut r2, &mut expected, 1.0)?;
    *rng = r;
    let (hist, trace) = basic;
    let tau = integrated_autocorrelation_time(&trace.values)?;
    let probs = hist.bin_probabilities(cdf_1d);
    let scale = (tau.effective_sample_size / samples as f64).min(1.0);
    Ok(Metropolis1dPanel {
        title: format!("{}, {} samples", panel.title(), samples),
        panel,
        samples,
        x0,
        l1: (hist.l1_error(&probs), expected.l1_error(&probs)),
        chi_square_naive: histogram_chi_square(&hist, &probs, 1.0)?,
        chi_square_ess: (
            histogram_chi_square(&hist, &probs, scale).ok(),
            histogram_chi_square(&expected, &probs, scale).ok(),
        ),
        tau,
        stats,
        fraction_above_half: trace.values.iter().filter(|&&x| x > 0.5).count() as f64 / samples as f64,
        basic: hist,
        expected,
    })
}

/// The four panels of §3.4: mutate₁ only (10 000 samples, as in PBRT's figure), 10%/90%
/// (10 000), mutate₂ only with 10 000 and with 30 000 samples. Panel `k` uses stream `k`.
pub fn metropolis_1d(seed: u64, bins: usize) -> Result<Vec<Metropolis1dPanel>> {
    let specs = [
        (Panel1d::Mutate1, 10_000),
        (Panel1d::Mixture, 10_000),
        (Panel1d::Mutate2, 10_000),
        (Panel1d::Mutate2, 30_000),
    ];
    run_chains(specs.len(), seed, |k, rng| {
        metropolis_1d_panel(specs[k].0, specs[k].1, bins, rng)
    })
}

// ---------------------------------------------------------------------------------------------
// startup-bias

/// One way of starting the chains.
#[derive(Clone, Debug)]
pub struct StartupMethod {
    /// Description.
    pub label: String,
    /// Estimate of `f(x)` per bin, averaged over all chains' first `steps` samples.
    pub f_estimate: Vec<f64>,
    /// `Σ |f̂ − f̄_bin| · width` (L1 error against the exact bin-averaged f).
    pub l1: f64,
    /// Estimated `∫_{0.4}^{0.6} f` (exact 1/1500 ≈ 0.000667): where a start at 0.5 piles up.
    pub center_mass: f64,
    /// Estimate of `∫ f` (exact 1/12) with its standard error over chains (None for a fixed
    /// start, which has no weight).
    pub integral_f: Option<MeanEstimate>,
}

/// Results of the start-up bias example.
#[derive(Clone, Debug)]
pub struct StartupBiasExample {
    /// Independent chains per method.
    pub chains: usize,
    /// Recorded steps per chain.
    pub steps: u64,
    /// The fixed start.
    pub fixed_start: f64,
    /// Histogram bin layout.
    pub bins: usize,
    /// Exact bin-averaged f.
    pub exact: Vec<f64>,
    /// The methods compared.
    pub methods: Vec<StartupMethod>,
}

/// §3.3: chains of mutate₂ (±0.05) started at `fixed_start` vs. seeded by start-up resampling
/// with N = 1 and N = 100 uniform candidates; `chains` chains of `steps` recorded samples each.
///
/// The fixed-start chains have no weight, so their normalised histogram is scaled by the exact
/// `∫f = 1/12` to be comparable; the weighted chains estimate `f` on their own:
/// `f̂_bin = Σ_chains w̄ · count_bin / (chains · steps · width)`.
pub fn startup_bias(seed: u64, chains: usize, steps: u64, fixed_start: f64) -> Result<StartupBiasExample> {
    let bins = 50;
    let template = Histogram::new(0.0, 1.0, bins)?;
    let probs = template.bin_probabilities(cdf_1d);
    let width = template.bin_width();
    let exact: Vec<f64> = probs.iter().map(|p| p * INTEGRAL_1D / width).collect();
    let mut methods = Vec::new();
    for (m, (label, candidates)) in [
        (format!("fixed start X0 = {fixed_start}"), 0usize),
        ("weighted seed, N = 1".to_string(), 1),
        ("weighted seed, N = 100".to_string(), 100),
    ]
    .into_iter()
    .enumerate()
    {
        let results: Vec<(Histogram, f64)> = run_chains(chains, seed.wrapping_add(m as u64), |_, rng| {
            let (x0, w) = if candidates == 0 {
                (fixed_start, 1.0)
            } else {
                let s = seed_chain(
                    candidates,
                    |r: &mut Rng| r.uniform_f64(),
                    |_: &f64| 1.0,
                    |x: &f64| target_1d(*x),
                    rng,
                )?;
                (s.state, s.weight)
            };
            let mut h = Histogram::new(0.0, 1.0, bins)?;
            Metropolis::new(x0, f1d, mutate2())?.run(steps, rng, &mut h, w)?;
            Ok::<_, crate::McmcError>((h, w))
        })?;
        let mut total = Histogram::new(0.0, 1.0, bins)?;
        for (h, _) in &results {
            total.merge(h)?;
        }
        let f_estimate = if candidates == 0 {
            total.scaled_density(INTEGRAL_1D / total.total_weight())
        } else {
            total.scaled_density(1.0 / (chains as f64 * steps as f64))
        };
        let l1 = f_estimate.iter().zip(&exact).map(|(a, b)| (a - b).abs() * width).sum();
        let center_mass = (0..bins)
            .filter(|&i| {
                let c = total.bin_center(i);
                (0.4..0.6).contains(&c)
            })
            .map(|i| f_estimate[i] * width)
            .sum();
        let integral_f = if candidates == 0 {
            None
        } else {
            let ws: Vec<f64> = results.iter().map(|r| r.1).collect();
            Some(MeanEstimate::from_samples(&ws)?)
        };
        methods.push(StartupMethod {
            label,
            f_estimate,
            l1,
            center_mass,
            integral_f,
        });
    }
    Ok(StartupBiasExample {
        chains,
        steps,
        fixed_start,
        bins,
        exact,
        methods,
    })
}

// ---------------------------------------------------------------------------------------------
// integral

/// `g(x) = x²`, the function integrated against f in the integral example.
pub fn g_integral(x: f64) -> f64 {
    x * x
}

/// `∫₀¹ (x − 0.5)² x² dx = 1/5 − 1/4 + 1/12 = 1/30`.
pub const INTEGRAL_FG: f64 = 1.0 / 30.0;

/// One configuration of the integral example.
#[derive(Clone, Debug)]
pub struct IntegralRow {
    /// Record mode.
    pub mode: RecordMode,
    /// Steps per chain.
    pub steps: u64,
    /// Start-up candidates per chain.
    pub candidates: usize,
    /// The estimate (eq. 3.10) with its standard error over chains.
    pub estimate: IntegralEstimate,
}

/// `∫ f g` by eq. 3.10 with `g(x) = x²`: `chains` independent chains of the 10%/90% mixture,
/// each seeded with `candidates` uniform candidates, for each of `steps_list` and both record
/// modes.
pub fn integral(seed: u64, chains: usize, candidates: usize, steps_list: &[u64]) -> Result<Vec<IntegralRow>> {
    let mut rows = Vec::new();
    for &steps in steps_list {
        for mode in [RecordMode::Basic, RecordMode::ExpectedValues] {
            let per_chain: Vec<ChainIntegral> = run_chains(chains, seed, |_, rng| {
                let s = seed_chain(
                    candidates,
                    |r: &mut Rng| r.uniform_f64(),
                    |_: &f64| 1.0,
                    |x: &f64| target_1d(*x),
                    rng,
                )?;
                let mut mean = MeanRecorder::new(|x: &f64| g_integral(*x));
                Metropolis::new(s.state, f1d, Panel1d::Mixture.mutation())?
                    .with_record_mode(mode)
                    .run(steps, rng, &mut mean, 1.0)?;
                Ok::<_, crate::McmcError>(ChainIntegral {
                    weight: s.weight,
                    mean_g: mean.mean(),
                })
            })?;
            rows.push(IntegralRow {
                mode,
                steps,
                candidates,
                estimate: estimate_integral(&per_chain)?,
            });
        }
    }
    Ok(rows)
}
