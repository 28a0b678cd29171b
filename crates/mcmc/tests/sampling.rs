//! Rejection sampling, Metropolis–Hastings, start-up bias, integrals, threads.
//!
//! Statistical tests use fixed seeds; each tolerance is derived from the estimator's variance
//! (stated beside it). χ² tests need independent samples: they use the end states of
//! independent chains started *exactly* in f (by rejection sampling), which are i.i.d. draws
//! from f if and only if the kernel leaves f invariant — or, for one long chain, samples
//! thinned by 5 integrated autocorrelation times (residual correlation ≈ e⁻⁵, negligible).

use mcmc::diagnostics::{chi_square_test, integrated_autocorrelation_time, thin, MeanEstimate};
use mcmc::examples::{cdf_1d, f1d, mutate1, mutate2, target_1d, INTEGRAL_1D, INTEGRAL_FG};
use mcmc::metropolis::acceptance_probability;
use mcmc::mutations::{IndependentSampler, UniformPerturbation};
use mcmc::record::{NoRecord, TraceRecorder};
use mcmc::rejection::{sample_envelope, sample_uniform_bound};
use mcmc::startup::{estimate_integral, run_chains, with_threads, ChainIntegral};
use mcmc::{
    seed_chain, Acceptance, Histogram, McmcError, MeanRecorder, Metropolis, Mixture, MixtureDensity, Mutation,
    Proposal, RecordMode, Recorder, Rng, Tentative,
};

const P_MIN: f64 = 0.001;

/// Bin probabilities of f/∫f on 20 equal bins of [0, 1].
fn probs20() -> Vec<f64> {
    Histogram::new(0.0, 1.0, 20).unwrap().bin_probabilities(cdf_1d)
}

fn chi2_of(samples: &[f64]) -> mcmc::diagnostics::ChiSquare {
    let mut h = Histogram::new(0.0, 1.0, 20).unwrap();
    for x in samples {
        h.record(x, 1.0);
    }
    assert_eq!(h.outside_weight(), 0.0);
    chi_square_test(h.weights(), &probs20(), 5.0).unwrap()
}

/// One exact draw from f/∫f (acceptance-rejection, variant (a)).
fn exact_draw(rng: &mut Rng) -> f64 {
    sample_uniform_bound(target_1d, 0.0, 1.0, 0.25, 1, rng).unwrap().samples[0]
}

/// Beta(2, 1) on [0, 1]: density 2y, sampled as √ξ. An asymmetric independence proposal.
fn beta21() -> IndependentSampler<impl FnMut(&mut Rng) -> f64, impl Fn(&f64) -> f64> {
    IndependentSampler::new(
        "Beta(2,1)",
        |r: &mut Rng| r.uniform_f64().sqrt(),
        |y: &f64| {
            if (0.0..=1.0).contains(y) {
                2.0 * y
            } else {
                0.0
            }
        },
    )
}

fn boxed<M: Mutation<f64> + Send + 'static>(m: M) -> Box<dyn Mutation<f64> + Send> {
    Box::new(m)
}

/// End states of `chains` chains started exactly in f, after `steps` steps of `make()`.
fn end_states<M: Mutation<f64>>(
    seed: u64,
    chains: usize,
    steps: u64,
    rule: Acceptance,
    make: impl Fn() -> M + Sync,
) -> Vec<f64> {
    run_chains(chains, seed, |_, rng| {
        let x0 = exact_draw(rng);
        let mut c = Metropolis::new(x0, f1d, make())?.with_acceptance(rule);
        c.run(steps, rng, &mut NoRecord, 1.0)?;
        Ok::<_, McmcError>(*c.state())
    })
    .unwrap()
}

// ------------------------------------------------------------------------------ rejection

#[test]
fn rejection_uniform_bound_is_exact() {
    let mut rng = Rng::new(1, 0);
    let r = sample_uniform_bound(target_1d, 0.0, 1.0, 0.25, 20_000, &mut rng).unwrap();
    let chi = chi2_of(&r.samples);
    assert!(chi.p_value > P_MIN, "{chi:?}");
    // Acceptance is Bernoulli(1/3) per proposal: sd sqrt(p(1−p)/n) ≈ 0.0019 for n ≈ 60 000.
    let n = r.proposals as f64;
    let sd = (1.0 / 3.0 * 2.0 / 3.0 / n).sqrt();
    assert!((r.acceptance_rate() - 1.0 / 3.0).abs() < 4.0 * sd);
}

#[test]
fn rejection_envelope_is_exact() {
    let mut rng = Rng::new(2, 0);
    let r = sample_envelope(
        |x: &f64| target_1d(*x),
        mcmc::examples::sample_envelope_density,
        |x: &f64| mcmc::examples::envelope_density(*x),
        0.125,
        20_000,
        &mut rng,
    )
    .unwrap();
    let chi = chi2_of(&r.samples);
    assert!(chi.p_value > P_MIN, "{chi:?}");
    // Acceptance ∫f/c = 2/3, binomial sd as above.
    let sd = (2.0 / 3.0 / 3.0 / r.proposals as f64).sqrt();
    assert!((r.acceptance_rate() - 2.0 / 3.0).abs() < 4.0 * sd);
}

#[test]
fn rejection_errors() {
    let mut rng = Rng::new(3, 0);
    // f_max too small: f reaches 0.25.
    let e = sample_uniform_bound(target_1d, 0.0, 1.0, 0.2, 1000, &mut rng).unwrap_err();
    assert!(matches!(e, McmcError::BoundExceeded { .. }), "{e}");
    assert!(e.to_string().contains("exceeds the claimed bound"));
    let e = sample_uniform_bound(|x| x - 0.5, 0.0, 1.0, 1.0, 1000, &mut rng).unwrap_err();
    assert!(matches!(e, McmcError::InvalidTarget { .. }), "{e}");
    let e = sample_uniform_bound(|_| f64::NAN, 0.0, 1.0, 1.0, 10, &mut rng).unwrap_err();
    assert!(matches!(e, McmcError::InvalidTarget { .. }));
    assert!(sample_uniform_bound(target_1d, 1.0, 0.0, 1.0, 10, &mut rng).is_err());
    // c·g < f somewhere (c too small).
    let e = sample_envelope(
        |x: &f64| target_1d(*x),
        mcmc::examples::sample_envelope_density,
        |x: &f64| mcmc::examples::envelope_density(*x),
        0.05,
        1000,
        &mut rng,
    )
    .unwrap_err();
    assert!(matches!(e, McmcError::BoundExceeded { .. }));
}

// ------------------------------------------------------------------------------ Metropolis

#[test]
fn mh_keeps_f_invariant_for_symmetric_mutations() {
    // 2000 chains × 20 steps: end states are i.i.d. from f if the kernel is right.
    let m1 = end_states(10, 2000, 20, Acceptance::MetropolisHastings, mutate1);
    let chi = chi2_of(&m1);
    assert!(chi.p_value > P_MIN, "mutate1: {chi:?}");
    let mix = end_states(11, 2000, 20, Acceptance::MetropolisHastings, || {
        Mixture::new(vec![(0.1, boxed(mutate1())), (0.9, boxed(mutate2()))]).unwrap()
    });
    let chi = chi2_of(&mix);
    assert!(chi.p_value > P_MIN, "mixture: {chi:?}");
}

#[test]
fn mh_with_asymmetric_proposal_passes_and_negative_control_fails() {
    // Correct rule: T ratio p(x)/p(y) of the Beta(2,1) independence sampler.
    let ok = end_states(20, 4000, 10, Acceptance::MetropolisHastings, beta21);
    let chi = chi2_of(&ok);
    assert!(chi.p_value > P_MIN, "correct MH: {chi:?}");
    // Negative control: the same chains with the T ratio dropped converge to ∝ f·p instead
    // of f; ten steps from f are enough for the χ² test to see it.
    let bad = end_states(20, 4000, 10, Acceptance::IgnoreTransitionDensities, beta21);
    let chi = chi2_of(&bad);
    eprintln!(
        "negative control χ² = {:.1}/{} dof, p = {:.3e}",
        chi.statistic, chi.dof, chi.p_value
    );
    assert!(chi.p_value < 1e-6, "negative control should fail: {chi:?}");
}

#[test]
fn mixture_of_asymmetric_components_both_modes_and_negative_control() {
    let make = |mode| {
        move || {
            Mixture::new(vec![(0.5, boxed(beta21())), (0.5, boxed(mutate2()))])
                .unwrap()
                .with_density_mode(mode)
        }
    };
    for mode in [MixtureDensity::Sum, MixtureDensity::ChosenComponent] {
        let xs = end_states(30, 4000, 10, Acceptance::MetropolisHastings, make(mode));
        let chi = chi2_of(&xs);
        assert!(chi.p_value > P_MIN, "{mode:?}: {chi:?}");
    }
    let bad = end_states(
        30,
        4000,
        10,
        Acceptance::IgnoreTransitionDensities,
        make(MixtureDensity::Sum),
    );
    let chi = chi2_of(&bad);
    eprintln!(
        "negative control χ² = {:.1}/{} dof, p = {:.3e}",
        chi.statistic, chi.dof, chi.p_value
    );
    assert!(chi.p_value < 1e-6, "negative control should fail: {chi:?}");
}

#[test]
fn mixture_density_is_the_weighted_sum() {
    // §3.4: T_mix(x→y) = 0.1·T₁ + 0.9·T₂.
    let mix = Mixture::new(vec![(0.1, boxed(mutate1())), (0.9, boxed(mutate2()))]).unwrap();
    assert!((mix.density(&0.5, &0.52) - (0.1 * 1.0 + 0.9 * 10.0)).abs() < 1e-12);
    assert!((mix.density(&0.5, &0.9) - 0.1).abs() < 1e-12);
    assert!(mix.is_symmetric());
    assert_eq!(mix.component_names().len(), 2);
    // An asymmetric mixture reports the summed densities for its proposals.
    let mut mix = Mixture::new(vec![(0.5, boxed(beta21())), (0.5, boxed(mutate2()))]).unwrap();
    let mut rng = Rng::new(5, 0);
    for _ in 0..100 {
        let x = 0.3;
        let p = mix.propose(&x, &mut rng);
        let y = p.state;
        let expect_fwd = 0.5 * 2.0 * y.clamp(0.0, 1.0) * f64::from(u8::from((0.0..=1.0).contains(&y)))
            + 0.5 * if (x - y).abs() <= 0.05 { 10.0 } else { 0.0 };
        let expect_bwd = 0.5 * 2.0 * x + 0.5 * if (x - y).abs() <= 0.05 { 10.0 } else { 0.0 };
        match p.tentative {
            Tentative::Densities { forward, backward } => {
                assert!((forward - expect_fwd).abs() < 1e-12);
                assert!((backward - expect_bwd).abs() < 1e-12);
            }
            Tentative::Symmetric => panic!("asymmetric mixture reported symmetric"),
        }
    }
    // Invalid probabilities.
    assert!(Mixture::new(vec![(0.5, boxed(mutate1())), (0.6, boxed(mutate2()))]).is_err());
    assert!(Mixture::<f64>::new(vec![]).is_err());
}

#[test]
fn long_chain_thinned_by_autocorrelation_time() {
    // One chain of the 10%/90% mixture from a uniform X₀; χ² on samples thinned by 5 τ_int.
    let mut rng = Rng::new(40, 0);
    let x0 = rng.uniform_f64();
    let mix = Mixture::new(vec![(0.1, boxed(mutate1())), (0.9, boxed(mutate2()))]).unwrap();
    let mut chain = Metropolis::new(x0, f1d, mix).unwrap();
    let mut trace = TraceRecorder::new(|x: &f64| *x);
    chain.run(300_000, &mut rng, &mut trace, 1.0).unwrap();
    let tau = integrated_autocorrelation_time(&trace.values).unwrap();
    assert!(tau.converged && tau.tau > 1.0, "{tau:?}");
    let step = (5.0 * tau.tau).ceil() as usize;
    let thinned = thin(&trace.values[1000..], step);
    assert!(thinned.len() > 500, "{} samples after thinning", thinned.len());
    let chi = chi2_of(&thinned);
    assert!(chi.p_value > P_MIN, "{chi:?}, tau = {}", tau.tau);
    // Per-mutation counts add up.
    let s = chain.stats();
    assert_eq!(s.iter().map(|s| s.proposed).sum::<u64>(), 300_000);
    // mutate1 is chosen with probability 0.1: binomial sd sqrt(n·0.09) ≈ 164; allow 4 sd.
    assert!((s[0].proposed as f64 - 30_000.0).abs() < 4.0 * (300_000.0f64 * 0.09).sqrt());
    assert!(s.iter().all(|s| s.accepted <= s.proposed && s.mean_acceptance() <= 1.0));
}

#[test]
fn expected_values_are_unbiased() {
    // Chains started in f: each step's expected-values records have expectation E_f[g] exactly.
    // E_f[x²] = ∫ 12 (x−0.5)² x² = 12/30 = 0.4. Standard error from 1000 independent chains.
    for mode in [RecordMode::Basic, RecordMode::ExpectedValues] {
        let means: Vec<f64> = run_chains(1000, 50, |_, rng| {
            let x0 = exact_draw(rng);
            let mix = Mixture::new(vec![(0.1, boxed(mutate1())), (0.9, boxed(mutate2()))])?;
            let mut m = MeanRecorder::new(|x: &f64| x * x);
            Metropolis::new(x0, f1d, mix)?
                .with_record_mode(mode)
                .run(100, rng, &mut m, 1.0)?;
            assert!((m.total_weight() - 100.0).abs() < 1e-9);
            Ok::<_, McmcError>(m.mean())
        })
        .unwrap();
        let e = MeanEstimate::from_samples(&means).unwrap();
        assert!((e.mean - 0.4).abs() < 4.0 * e.std_error, "{mode:?}: {e:?}");
    }
}

/// A mutation whose density is wrong: it samples U(0,1) but claims T(x→y) = 0.
struct BrokenMutation;

impl Mutation<f64> for BrokenMutation {
    fn name(&self) -> String {
        "broken".into()
    }
    fn propose(&mut self, _x: &f64, rng: &mut Rng) -> Proposal<f64> {
        Proposal::with_densities(rng.uniform_f64(), 0.0, 1.0)
    }
    fn density(&self, _x: &f64, _y: &f64) -> f64 {
        0.0
    }
}

#[test]
fn metropolis_errors_and_edge_cases() {
    let mut rng = Rng::new(60, 0);
    // T(x→y) = 0 for the proposed y.
    let mut c = Metropolis::new(0.2, f1d, BrokenMutation).unwrap();
    let e = c.step(&mut rng, &mut NoRecord, 1.0).unwrap_err();
    assert!(matches!(e, McmcError::ZeroProposalDensity { .. }), "{e}");
    assert!(e.to_string().contains("broken"));
    // Negative and NaN f.
    let mut c = Metropolis::new(0.7, |x: &f64| x - 0.5, mutate1()).unwrap();
    let mut err = None;
    for _ in 0..100 {
        if let Err(e) = c.step(&mut rng, &mut NoRecord, 1.0) {
            err = Some(e);
            break;
        }
    }
    assert!(matches!(err, Some(McmcError::InvalidTarget { .. })));
    assert!(matches!(
        Metropolis::new(0.2, |_: &f64| f64::NAN, mutate1()),
        Err(McmcError::InvalidTarget { .. })
    ));
    // Proposals outside [0, 1] have f = 0 and are rejected without error.
    let mut c = Metropolis::new(0.001, f1d, UniformPerturbation { width: 0.1 }).unwrap();
    for _ in 0..2000 {
        c.step(&mut rng, &mut NoRecord, 1.0).unwrap();
        assert!((0.0..=1.0).contains(c.state()));
    }
    // The acceptance function's conventions.
    let mh = Acceptance::MetropolisHastings;
    assert_eq!(
        acceptance_probability(0.1, 0.0, Tentative::Symmetric, mh, "m").unwrap(),
        0.0
    );
    assert_eq!(
        acceptance_probability(0.0, 0.1, Tentative::Symmetric, mh, "m").unwrap(),
        1.0
    );
    assert_eq!(
        acceptance_probability(0.0, 0.0, Tentative::Symmetric, mh, "m").unwrap(),
        0.0
    );
    let t = Tentative::Densities {
        forward: 2.0,
        backward: 1.0,
    };
    assert!((acceptance_probability(0.1, 0.1, t, mh, "m").unwrap() - 0.5).abs() < 1e-15);
    let t0 = Tentative::Densities {
        forward: 1.0,
        backward: 0.0,
    };
    assert_eq!(acceptance_probability(0.1, 0.2, t0, mh, "m").unwrap(), 0.0);
    let tn = Tentative::Densities {
        forward: f64::NAN,
        backward: 1.0,
    };
    assert!(matches!(
        acceptance_probability(0.1, 0.2, tn, mh, "m"),
        Err(McmcError::InvalidDensity { .. })
    ));
}

// ------------------------------------------------------------------------------ start-up

#[test]
fn startup_errors() {
    let mut rng = Rng::new(70, 0);
    let e = seed_chain(
        10,
        |r: &mut Rng| r.uniform_f64(),
        |_: &f64| 1.0,
        |_: &f64| 0.0,
        &mut rng,
    )
    .unwrap_err();
    assert_eq!(e, McmcError::AllWeightsZero { candidates: 10 });
    assert!(seed_chain(0, |r: &mut Rng| r.uniform_f64(), |_: &f64| 1.0, f1d, &mut rng).is_err());
    assert!(seed_chain(3, |r: &mut Rng| r.uniform_f64(), |_: &f64| 0.0, f1d, &mut rng).is_err());
    assert!(seed_chain(
        3,
        |r: &mut Rng| r.uniform_f64(),
        |_: &f64| 1.0,
        |_: &f64| -1.0,
        &mut rng
    )
    .is_err());
    // N = 1: the weight is f(X₀)/p(X₀).
    let s = seed_chain(1, |r: &mut Rng| r.uniform_f64(), |_: &f64| 1.0, f1d, &mut rng).unwrap();
    assert_eq!(s.weight, target_1d(s.state));
}

#[test]
fn startup_weights_remove_the_bias() {
    // mutate₂ chains of only 50 steps: too short to forget X₀. Weighted seeds (N = 1 and
    // N = 10, uniform p) give unbiased ∫f and ∫fg (eq. 3.10); the fixed start at 0.5 does not.
    // Standard errors from 4000 independent chains.
    for n in [1usize, 10] {
        let per: Vec<ChainIntegral> = run_chains(4000, 80 + n as u64, |_, rng| {
            let s = seed_chain(n, |r: &mut Rng| r.uniform_f64(), |_: &f64| 1.0, f1d, rng)?;
            let mut m = MeanRecorder::new(|x: &f64| x * x);
            Metropolis::new(s.state, f1d, mutate2())?.run(50, rng, &mut m, 1.0)?;
            Ok::<_, McmcError>(ChainIntegral {
                weight: s.weight,
                mean_g: m.mean(),
            })
        })
        .unwrap();
        let e = estimate_integral(&per).unwrap();
        assert!(
            (e.integral_f - INTEGRAL_1D).abs() < 4.0 * e.integral_f_std_error,
            "N={n}: {e:?}"
        );
        assert!((e.value - INTEGRAL_FG).abs() < 4.0 * e.std_error, "N={n}: {e:?}");
    }
    // Fixed start X₀ = 0.5: E[X²] over the first 50 samples is near 0.25, not 0.4; the
    // estimate (1/12)·mean(g) is off by many standard errors.
    let means: Vec<f64> = run_chains(4000, 90, |_, rng| {
        let mut m = MeanRecorder::new(|x: &f64| x * x);
        Metropolis::new(0.5, f1d, mutate2())?.run(50, rng, &mut m, 1.0)?;
        Ok::<_, McmcError>(m.mean() * INTEGRAL_1D)
    })
    .unwrap();
    let e = MeanEstimate::from_samples(&means).unwrap();
    assert!((e.mean - INTEGRAL_FG).abs() > 10.0 * e.std_error, "{e:?}");
}

#[test]
fn integral_estimate_eq_3_10() {
    // 32 chains × 20 000 steps of the mixture, N = 100 candidates: within 4 standard errors.
    let per: Vec<ChainIntegral> = run_chains(32, 100, |_, rng| {
        let s = seed_chain(100, |r: &mut Rng| r.uniform_f64(), |_: &f64| 1.0, f1d, rng)?;
        let mix = Mixture::new(vec![(0.1, boxed(mutate1())), (0.9, boxed(mutate2()))])?;
        let mut m = MeanRecorder::new(|x: &f64| x * x);
        Metropolis::new(s.state, f1d, mix)?
            .with_record_mode(RecordMode::ExpectedValues)
            .run(20_000, rng, &mut m, 1.0)?;
        Ok::<_, McmcError>(ChainIntegral {
            weight: s.weight,
            mean_g: m.mean(),
        })
    })
    .unwrap();
    let e = estimate_integral(&per).unwrap();
    assert!((e.value - INTEGRAL_FG).abs() < 4.0 * e.std_error, "{e:?}");
    assert!(e.std_error < 0.002);
}

// ------------------------------------------------------------------------------ threads

fn multi_chain_result() -> Vec<u64> {
    let hists: Vec<Histogram> = run_chains(16, 7, |_, rng| {
        let s = seed_chain(10, |r: &mut Rng| r.uniform_f64(), |_: &f64| 1.0, f1d, rng)?;
        let mix = Mixture::new(vec![(0.1, boxed(mutate1())), (0.9, boxed(mutate2()))])?;
        let mut h = Histogram::new(0.0, 1.0, 20)?;
        Metropolis::new(s.state, f1d, mix)?
            .with_record_mode(RecordMode::ExpectedValues)
            .run(5000, rng, &mut h, s.weight)?;
        Ok::<_, McmcError>(h)
    })
    .unwrap();
    let mut total = Histogram::new(0.0, 1.0, 20).unwrap();
    for h in &hists {
        total.merge(h).unwrap();
    }
    total.weights().iter().map(|w| w.to_bits()).collect()
}

#[test]
fn multi_chain_results_do_not_depend_on_thread_count() {
    let one = with_threads(1, multi_chain_result).unwrap();
    let two = with_threads(2, multi_chain_result).unwrap();
    assert_eq!(one, two);
    let four = with_threads(4, multi_chain_result).unwrap();
    assert_eq!(one, four);
}
