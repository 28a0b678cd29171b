//! Start-up bias elimination (§3.3 of the notes; Veach 1997 §11.3.1), independent chains in
//! parallel, and the integral estimator of eq. 3.10.
//!
//! Instead of discarding a burn-in, draw `N` candidates `Yᵢ ~ p`, compute
//! `wᵢ = f(Yᵢ)/p(Yᵢ)` (eq. 3.7), choose the seed `X₀ = Yᵢ` with probability `wᵢ / Σ wᵢ`, and
//! weight every recorded sample of the chain by `w̄ = (1/N) Σ wᵢ`. Then for every step `t` and
//! every function `h`, `E[w̄ · h(X_t)] = ∫ f h`: the weighted chain has no start-up bias at all,
//! and `w̄` itself is an unbiased estimate of `∫ f`. `N = 1` is the plain `f(X₀)/p(X₀)` weight.

use crate::error::{check_density, check_target, McmcError, Result};
use crate::rng::Rng;
use rayon::prelude::*;

/// A seed state chosen by start-up resampling.
#[derive(Clone, Debug, PartialEq)]
pub struct Seed<S> {
    /// The chosen `X₀`.
    pub state: S,
    /// `f(X₀)`.
    pub f: f64,
    /// `w̄ = (1/N) Σ wᵢ`, the weight of every sample recorded from this chain and an unbiased
    /// estimate of `∫ f` (eq. 3.7 and its N-candidate form).
    pub weight: f64,
    /// The candidate weights `wᵢ = f(Yᵢ)/p(Yᵢ)`.
    pub candidate_weights: Vec<f64>,
}

/// Draws `candidates` states `Yᵢ ~ p` (by `sample_p`, with density `pdf_p`), and chooses the seed
/// with probability `∝ f(Yᵢ)/p(Yᵢ)` (§3.3).
///
/// Errors: `candidates == 0`; `p(Yᵢ) ≤ 0` or non-finite for a drawn `Yᵢ`; a negative/NaN `f`;
/// [`McmcError::AllWeightsZero`] when every `wᵢ` is 0.
pub fn seed_chain<S, P, D, F>(candidates: usize, mut sample_p: P, pdf_p: D, mut f: F, rng: &mut Rng) -> Result<Seed<S>>
where
    P: FnMut(&mut Rng) -> S,
    D: Fn(&S) -> f64,
    F: FnMut(&S) -> f64,
{
    if candidates == 0 {
        return Err(McmcError::InvalidArgument(
            "start-up resampling needs at least one candidate".into(),
        ));
    }
    let mut states = Vec::with_capacity(candidates);
    let mut fs = Vec::with_capacity(candidates);
    let mut weights = Vec::with_capacity(candidates);
    for i in 0..candidates {
        let y = sample_p(rng);
        let p = check_density(pdf_p(&y), "start-up density p")?;
        if p == 0.0 {
            return Err(McmcError::InvalidDensity {
                value: p,
                source_name: "start-up density p (zero at a state it sampled)".into(),
            });
        }
        let fy = check_target(f(&y), || format!("start-up candidate {i}"))?;
        states.push(y);
        fs.push(fy);
        weights.push(fy / p);
    }
    let sum: f64 = weights.iter().sum();
    if sum == 0.0 {
        return Err(McmcError::AllWeightsZero { candidates });
    }
    let k = if candidates == 1 {
        0
    } else {
        rng.choose_weighted(&weights)
    };
    let f_k = fs[k];
    let state = states.swap_remove(k);
    Ok(Seed {
        state,
        f: f_k,
        weight: sum / candidates as f64,
        candidate_weights: weights,
    })
}

/// Runs `chains` independent chains, in parallel on the current rayon pool, and returns their
/// results in chain order.
///
/// Chain `i` gets its own generator `Rng::new(seed, i)` and nothing else random, so its result
/// depends only on `(seed, i)`: the returned vector is bit-identical whatever the number of
/// threads. Combine the results sequentially in this order to keep sums bit-identical too. If
/// several chains fail, the error of the lowest-numbered one is returned.
pub fn run_chains<T, E, C>(chains: usize, seed: u64, chain: C) -> std::result::Result<Vec<T>, E>
where
    T: Send,
    E: Send,
    C: Fn(usize, &mut Rng) -> std::result::Result<T, E> + Sync,
{
    let results: Vec<std::result::Result<T, E>> = (0..chains)
        .into_par_iter()
        .map(|i| {
            let mut rng = Rng::new(seed, i as u64);
            chain(i, &mut rng)
        })
        .collect();
    results.into_iter().collect()
}

/// Runs `work` on a fresh rayon pool of `threads` threads (0 = rayon's default). More than 4
/// threads per core is refused: they only share the cores, and thousands of them take longer
/// to start than the work.
pub fn with_threads<T: Send>(threads: usize, work: impl FnOnce() -> T + Send) -> Result<T> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if threads > 4 * cores {
        return Err(McmcError::ThreadPool(format!(
            "{threads} threads is more than 4 per core ({cores} cores: at most {})",
            4 * cores
        )));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| McmcError::ThreadPool(e.to_string()))?;
    Ok(pool.install(work))
}

/// Per-chain inputs to eq. 3.10.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChainIntegral {
    /// The chain's start-up weight `w̄` (its estimate of `∫ f`).
    pub weight: f64,
    /// The chain's `(1/N) Σ g(Xᵢ)` (weights 1, or expected-values weights).
    pub mean_g: f64,
}

/// An estimate of `∫ f g` from independent chains by eq. 3.10.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IntegralEstimate {
    /// `(1/C) Σ_c w̄_c · mean_g_c`: eq. 3.10, `[(1/N) Σ g(Xᵢ)] · ∫f`, per chain with its own
    /// unbiased `∫f ≈ w̄_c`, averaged over chains.
    pub value: f64,
    /// Standard error of `value` from the spread of the independent chains' estimates.
    pub std_error: f64,
    /// The estimate of `∫ f`, `(1/C) Σ_c w̄_c`.
    pub integral_f: f64,
    /// Standard error of `integral_f`.
    pub integral_f_std_error: f64,
    /// Number of chains.
    pub chains: usize,
}

/// Combines independent chains' `(w̄_c, mean_g_c)` into eq. 3.10's estimate of `∫ f g`, in
/// chain order. Needs at least 2 chains for a standard error.
pub fn estimate_integral(chains: &[ChainIntegral]) -> Result<IntegralEstimate> {
    if chains.len() < 2 {
        return Err(McmcError::InvalidArgument(
            "a standard error needs at least 2 independent chains".into(),
        ));
    }
    let products: Vec<f64> = chains.iter().map(|c| c.weight * c.mean_g).collect();
    let weights: Vec<f64> = chains.iter().map(|c| c.weight).collect();
    let v = crate::diagnostics::MeanEstimate::from_samples(&products)?;
    let w = crate::diagnostics::MeanEstimate::from_samples(&weights)?;
    Ok(IntegralEstimate {
        value: v.mean,
        std_error: v.std_error,
        integral_f: w.mean,
        integral_f_std_error: w.std_error,
        chains: chains.len(),
    })
}
