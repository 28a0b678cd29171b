//! Finite Markov chains: the exact numbers of the notes and the validation errors.

use mcmc::chain::{self, TransitionMatrix};
use mcmc::{McmcError, Rng};

fn sleep() -> TransitionMatrix {
    TransitionMatrix::new(vec![vec![0.7, 0.3], vec![0.1, 0.9]]).unwrap()
}

#[test]
fn sleep_days_match_eq_5_4() {
    let p = sleep();
    let day2 = p.step(&[1.0, 0.0]).unwrap();
    assert!((day2[0] - 0.7).abs() < 1e-15 && (day2[1] - 0.3).abs() < 1e-15);
    let day3 = p.n_step(&[1.0, 0.0], 2).unwrap();
    assert!((day3[0] - 0.52).abs() < 1e-15 && (day3[1] - 0.48).abs() < 1e-15);
    // "From day 4 on, late nights are more likely than early nights."
    let day4 = p.n_step(&[1.0, 0.0], 3).unwrap();
    assert!(day4[1] > day4[0]);
}

#[test]
fn sleep_stationary_and_detailed_balance() {
    let p = sleep();
    let pi = p.stationary().unwrap();
    assert!((pi[0] - 0.25).abs() < 1e-12 && (pi[1] - 0.75).abs() < 1e-12);
    // Two-state chains are always reversible: 0.25·0.3 = 0.75·0.1.
    assert!(p.detailed_balance_violation(&pi).unwrap() < 1e-15);
    let c = p.classify();
    assert!(c.is_irreducible() && c.is_ergodic());
    assert_eq!(c.periods, vec![1]);
    // π P = π.
    let next = p.step(&pi).unwrap();
    assert!(chain::total_variation(&next, &pi) < 1e-15);
    // m·Pⁿ converges to π from any start.
    let far = p.n_step(&[0.0, 1.0], 200).unwrap();
    assert!(chain::total_variation(&far, &pi) < 1e-12);
}

#[test]
fn sleep_trajectory_frequency_converges() {
    let p = sleep();
    let mut rng = Rng::new(42, 0);
    let n = 100_000;
    let t = p.sample_trajectory(0, n, &mut rng).unwrap();
    let freq = chain::running_frequency(&t, 1);
    // The frequency of "late" has asymptotic variance π(1−π)(1+λ)/(1−λ)/n, λ = 1 − 0.3 − 0.1
    // = 0.6 the second eigenvalue: 0.1875·4/1e5, sd ≈ 0.0027; allow 4 sd.
    let sd = (0.1875f64 * 4.0 / n as f64).sqrt();
    assert!((freq[n] - 0.75).abs() < 4.0 * sd, "freq = {}", freq[n]);
}

#[test]
fn grid_reachable_vertices_and_convergence() {
    let p = TransitionMatrix::torus_walk(9).unwrap();
    let mut m = vec![0.0; 81];
    m[40] = 1.0;
    let d = p.distributions(&m, 2).unwrap();
    assert_eq!(chain::support_size(&d[1]), 5);
    assert_eq!(chain::support_size(&d[2]), 13);
    // One step: 1/5 on the vertex and each neighbour.
    assert!(d[1].iter().all(|&v| v == 0.0 || (v - 0.2).abs() < 1e-15));
    // After two steps: the start 5/25, each neighbour 2/25 (stay+move, move+stay), each diagonal
    // also 2/25 (two move orders), each vertex two apart in a line 1/25. (The notes say the
    // neighbours are more likely than all others; they tie with the diagonals.)
    let close = |a: f64, b: f64| (a - b).abs() < 1e-15;
    assert!(close(d[2][40], 5.0 / 25.0));
    assert!(close(d[2][41], 2.0 / 25.0) && close(d[2][50], 2.0 / 25.0));
    assert!(close(d[2][42], 1.0 / 25.0));
    let pi = p.stationary().unwrap();
    assert!(pi.iter().all(|&v| (v - 1.0 / 81.0).abs() < 1e-13));
    let uniform = vec![1.0 / 81.0; 81];
    assert!(p.detailed_balance_violation(&uniform).unwrap() < 1e-16);
    assert!(p.is_ergodic());
    let tv: Vec<f64> = p
        .distributions(&m, 400)
        .unwrap()
        .iter()
        .map(|d| chain::total_variation(d, &uniform))
        .collect();
    assert!(tv.windows(2).all(|w| w[1] <= w[0] + 1e-15), "TV is non-increasing");
    assert!(tv[400] < 1e-8, "tv[400] = {}", tv[400]);
}

#[test]
fn invalid_matrices_are_errors() {
    assert_eq!(TransitionMatrix::new(vec![]), Err(McmcError::EmptyMatrix));
    assert!(matches!(
        TransitionMatrix::new(vec![vec![0.5, 0.4], vec![0.1, 0.9]]),
        Err(McmcError::NotStochastic { row: 0, .. })
    ));
    assert!(matches!(
        TransitionMatrix::new(vec![vec![1.2, -0.2], vec![0.1, 0.9]]),
        Err(McmcError::InvalidEntry { row: 0, col: 0, .. })
    ));
    assert!(matches!(
        TransitionMatrix::new(vec![vec![f64::NAN, 1.0], vec![0.1, 0.9]]),
        Err(McmcError::InvalidEntry { .. })
    ));
    assert!(matches!(
        TransitionMatrix::new(vec![vec![1.0], vec![0.1, 0.9]]),
        Err(McmcError::NotSquare { .. })
    ));
    let err = TransitionMatrix::new(vec![vec![0.5, 0.4], vec![0.1, 0.9]]).unwrap_err();
    assert!(err.to_string().contains("not row-stochastic"));
    // Rows within 1e-9 of 1 are accepted.
    assert!(TransitionMatrix::new(vec![vec![0.5, 0.5 + 1e-10], vec![0.1, 0.9]]).is_ok());
    // Invalid distributions.
    let p = sleep();
    assert!(p.step(&[0.5, 0.6]).is_err());
    assert!(p.step(&[1.0]).is_err());
    assert!(p.step(&[f64::NAN, 1.0]).is_err());
    assert!(p.sample_trajectory(2, 10, &mut Rng::new(0, 0)).is_err());
}

#[test]
fn reducible_and_periodic_chains() {
    // Two closed classes {0}, {1}: no unique stationary distribution.
    let id = TransitionMatrix::new(vec![vec![1.0, 0.0], vec![0.0, 1.0]]).unwrap();
    assert!(!id.is_irreducible());
    assert_eq!(
        id.stationary(),
        Err(McmcError::NoUniqueStationary { closed_classes: 2 })
    );
    // One transient state feeding one closed class: reducible but a unique π = [0, 1].
    let t = TransitionMatrix::new(vec![vec![0.5, 0.5], vec![0.0, 1.0]]).unwrap();
    assert!(!t.is_irreducible());
    let pi = t.stationary().unwrap();
    assert!(pi[0].abs() < 1e-15 && (pi[1] - 1.0).abs() < 1e-15);
    // The flip chain has period 2: unique π but no convergence of m·Pⁿ.
    let flip = TransitionMatrix::new(vec![vec![0.0, 1.0], vec![1.0, 0.0]]).unwrap();
    let c = flip.classify();
    assert!(c.is_irreducible() && !c.is_ergodic());
    assert_eq!(c.periods, vec![2]);
    assert_eq!(flip.stationary().unwrap(), vec![0.5, 0.5]);
    // A 3-cycle has period 3; adding a self-loop makes it aperiodic.
    let cyc = TransitionMatrix::new(vec![vec![0.0, 1.0, 0.0], vec![0.0, 0.0, 1.0], vec![1.0, 0.0, 0.0]]).unwrap();
    assert_eq!(cyc.classify().periods, vec![3]);
    let lazy = TransitionMatrix::new(vec![vec![0.5, 0.5, 0.0], vec![0.0, 0.0, 1.0], vec![1.0, 0.0, 0.0]]).unwrap();
    assert!(lazy.is_ergodic());
    // A non-reversible chain: the 3-cycle with laziness violates detailed balance.
    let pi = lazy.stationary().unwrap();
    assert!(lazy.detailed_balance_violation(&pi).unwrap() > 0.1);
}
