//! `mlt tutorial <example>`: the examples of the seed notes, runnable. The computations are in
//! [`mcmc::examples`]; this module prints their tables and draws their figures.

pub(crate) mod plots;

use anyhow::{bail, Context, Result};
use clap::Args;
use mcmc::examples as ex;
use plots::{curve, Hist, HistPanel, BLUE_C, GREEN_C, ORANGE_C, RED_C};
use plotters::prelude::SeriesLabelPosition;
use std::path::Path;

/// The example names, in the order `all` runs them.
pub const EXAMPLES: [&str; 6] = [
    "sleep",
    "grid",
    "rejection",
    "metropolis-1d",
    "startup-bias",
    "integral",
];

/// Arguments of `mlt tutorial`.
#[derive(Args, Debug)]
pub struct TutorialArgs {
    /// Which example: sleep, grid, rejection, metropolis-1d, startup-bias, integral, all.
    pub example: String,
    /// Output folder for the plots (created if missing).
    #[arg(short = 'o', long = "out", default_value = "out")]
    pub out: std::path::PathBuf,
    /// Seed of every random stream (results are reproducible for a given seed, whatever the
    /// number of threads).
    #[arg(long, default_value_t = 2022)]
    pub seed: u64,
}

/// Runs one example (or all).
pub fn run(args: &TutorialArgs) -> Result<()> {
    let names: Vec<&str> = if args.example == "all" {
        EXAMPLES.to_vec()
    } else if EXAMPLES.contains(&args.example.as_str()) {
        vec![args.example.as_str()]
    } else {
        bail!(
            "unknown tutorial example '{}'; valid names: {}, all",
            args.example,
            EXAMPLES.join(", ")
        );
    };
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating output folder {}", args.out.display()))?;
    for name in names {
        match name {
            "sleep" => sleep(args)?,
            "grid" => grid(args)?,
            "rejection" => rejection(args)?,
            "metropolis-1d" => metropolis_1d(args)?,
            "startup-bias" => startup_bias(args)?,
            "integral" => integral(args)?,
            _ => unreachable!(),
        }
        println!();
    }
    Ok(())
}

/// Prints a table with right-aligned columns.
fn table(header: &[&str], rows: &[Vec<String>]) {
    let mut w: Vec<usize> = header.iter().map(|h| h.chars().count()).collect();
    for r in rows {
        for (i, c) in r.iter().enumerate() {
            w[i] = w[i].max(c.chars().count());
        }
    }
    let line = |cells: Vec<String>| {
        let s: Vec<String> = cells
            .iter()
            .enumerate()
            .map(|(i, c)| format!("{:>width$}", c, width = w[i]))
            .collect();
        println!("  {}", s.join("  "));
    };
    line(header.iter().map(|s| s.to_string()).collect());
    println!("  {}", "-".repeat(w.iter().sum::<usize>() + 2 * (w.len() - 1)));
    for r in rows {
        line(r.clone());
    }
}

fn wrote(path: &Path) {
    println!("  wrote {}", path.display());
}

fn sleep(args: &TutorialArgs) -> Result<()> {
    println!("== sleep: the early-sleep / late-night chain (§2.2, eq. 5.4) ==");
    let r = ex::sleep(args.seed, 30, 100_000)?;
    println!("  P = [[0.7, 0.3], [0.1, 0.9]]  (state 0 = early, 1 = late), start: early on day 1");
    let rows: Vec<Vec<String>> = r
        .days
        .iter()
        .enumerate()
        .take(8)
        .map(|(d, p)| {
            vec![
                format!("{}", d + 1),
                format!("{:.6}", p[0]),
                format!("{:.6}", p[1]),
                format!("{:.4}", r.ensemble[d][0]),
                format!("{:.4}", r.ensemble[d][1]),
            ]
        })
        .collect();
    table(&["day", "P(early)", "P(late)", "sim early", "sim late"], &rows);
    println!(
        "  (sim: fraction of {} independent simulated sleepers)",
        r.ensemble_chains
    );
    println!(
        "  stationary π = [{:.12}, {:.12}]  (exact [0.25, 0.75])",
        r.stationary[0], r.stationary[1]
    );
    println!(
        "  irreducible: {}, period: {} (aperiodic: {}), detailed balance max|π_i p_ij − π_j p_ji| = {:.3e}",
        r.irreducible,
        r.period,
        r.period == 1,
        r.detailed_balance_violation
    );
    let rows: Vec<Vec<String>> = r
        .trajectory_checkpoints
        .iter()
        .map(|(d, f)| vec![format!("{d}"), format!("{f:.5}"), format!("{:+.5}", f - 0.75)])
        .collect();
    println!("  one simulated trajectory:");
    table(&["days", "fraction late", "minus 0.75"], &rows);
    let path = args.out.join("sleep.png");
    plots::sleep_figure(&path, &r)?;
    wrote(&path);
    Ok(())
}

fn grid(args: &TutorialArgs) -> Result<()> {
    println!("== grid: random walk on the n×n torus, 1/5 per move (§5.1) ==");
    let r = ex::grid(&[4, 8, 12, 16], 600)?;
    let rows: Vec<Vec<String>> = r
        .reachable
        .iter()
        .enumerate()
        .map(|(k, c)| vec![format!("{k}"), format!("{c}"), format!("{}", 2 * k * k + 2 * k + 1)])
        .collect();
    println!("  vertices reachable from X0 on a {0}×{0} grid:", r.reach_n);
    table(&["steps", "reachable", "2k²+2k+1"], &rows);
    let rows: Vec<Vec<String>> = r
        .sizes
        .iter()
        .map(|s| {
            let at = |i: usize| s.tv.get(i).map(|v| format!("{v:.3e}")).unwrap_or_default();
            vec![
                format!("{0}×{0}", s.n),
                format!("{}", s.n * s.n),
                at(10),
                at(100),
                at(600),
                s.steps_to_1e_3.map(|v| v.to_string()).unwrap_or("-".into()),
                format!("{:.1e}", s.stationary_deviation),
                format!("{:.1e}", s.detailed_balance_violation),
            ]
        })
        .collect();
    println!("  total variation ||p_i − p*|| from a point start (p* uniform):");
    table(
        &[
            "grid",
            "states",
            "TV i=10",
            "TV i=100",
            "TV i=600",
            "i: TV<1e-3",
            "max|π−1/n²|",
            "det. bal.",
        ],
        &rows,
    );
    let path = args.out.join("grid.png");
    plots::grid_figure(&path, &r)?;
    wrote(&path);
    Ok(())
}

fn rejection(args: &TutorialArgs) -> Result<()> {
    println!("== rejection: acceptance-rejection sampling of f(x) = (x−0.5)² on [0,1] (§2.1) ==");
    let runs = ex::rejection_example(args.seed, 100_000, 50)?;
    let rows: Vec<Vec<String>> = runs
        .iter()
        .map(|r| {
            vec![
                r.label.clone(),
                r.bound.clone(),
                format!("{}", r.histogram.records()),
                format!("{}", r.proposals),
                format!("{:.4}", r.acceptance_rate),
                format!("{:.4}", r.expected_acceptance),
                format!("{:.4}", r.l1),
                format!("{:.1}/{}", r.chi_square.statistic, r.chi_square.dof),
                format!("{:.3}", r.chi_square.p_value),
            ]
        })
        .collect();
    table(
        &[
            "variant",
            "bound",
            "samples",
            "proposals",
            "accept",
            "exact",
            "L1",
            "χ²/dof",
            "p",
        ],
        &rows,
    );
    let dens: Vec<Vec<f64>> = runs.iter().map(|r| r.histogram.density()).collect();
    let panels: Vec<HistPanel> = runs
        .iter()
        .zip(&dens)
        .enumerate()
        .map(|(k, (r, dens))| {
            let envelope: (String, Vec<(f64, f64)>) = if k == 0 {
                ("bound f_max/∫f = 3".into(), curve(|_| 3.0, 0.0, 1.0, 2))
            } else {
                (
                    "envelope c·g/∫f = 6|x−0.5|".into(),
                    curve(|x| 12.0 * 0.125 * ex::envelope_density(x), 0.0, 1.0, 200),
                )
            };
            HistPanel {
                title: format!("{}  (acceptance {:.3})", r.label, r.acceptance_rate),
                x_label: "x",
                y_label: "density",
                bars: Some((
                    "histogram of 100 000 samples",
                    Hist {
                        lo: 0.0,
                        hi: 1.0,
                        values: dens,
                    },
                )),
                steps: vec![],
                curves: vec![
                    (
                        "exact 12(x−0.5)²".into(),
                        curve(ex::density_1d, 0.0, 1.0, 200),
                        plots::RED_C,
                        false,
                    ),
                    (envelope.0, envelope.1, BLACK_C, true),
                ],
                y_max: 3.6,
                legend: SeriesLabelPosition::UpperMiddle,
            }
        })
        .collect();
    let path = args.out.join("rejection.png");
    plots::hist_figure(&path, (1400, 560), (1, 2), &panels)?;
    wrote(&path);
    Ok(())
}

const BLACK_C: plotters::style::RGBColor = plotters::style::RGBColor(0, 0, 0);

fn metropolis_1d(args: &TutorialArgs) -> Result<()> {
    println!("== metropolis-1d: §3.4, f(x) = (x−0.5)², mutate1 = ξ (T=1), mutate2 = x+0.1(ξ−0.5) (T=10) ==");
    println!("  X0 ~ U(0,1); 50 bins; sample counts: 10 000 for the first two panels (as in PBRT's figure).");
    let panels = ex::metropolis_1d(args.seed, 50)?;
    let mut rows = Vec::new();
    for p in &panels {
        for (mode, l1, chi) in [
            ("basic", p.l1.0, p.chi_square_ess.0),
            ("expected values", p.l1.1, p.chi_square_ess.1),
        ] {
            rows.push(vec![
                p.title.clone(),
                mode.to_string(),
                format!("{:.4}", p.x0),
                format!("{:.4}", l1),
                if mode == "basic" {
                    format!("{:.0}", p.chi_square_naive.statistic)
                } else {
                    String::new()
                },
                format!("{:.1}", p.tau.tau),
                chi.map(|c| format!("{:.1}/{}", c.statistic, c.dof))
                    .unwrap_or_else(|| "ESS too small".into()),
                chi.map(|c| format!("{:.2e}", c.p_value)).unwrap_or_default(),
                format!("{:.3}", p.fraction_above_half),
            ]);
        }
    }
    table(
        &[
            "panel",
            "recording",
            "X0",
            "L1",
            "χ² naive",
            "τ_int",
            "χ²/dof (ESS)",
            "p (ESS)",
            "frac X>0.5",
        ],
        &rows,
    );
    println!(
        "  χ² naive: 49 dof, counts = samples (ignores autocorrelation); χ² (ESS): counts scaled by ESS/N = 1/τ_int."
    );
    let mut rows = Vec::new();
    for p in &panels {
        for (name, s) in &p.stats {
            rows.push(vec![
                p.title.clone(),
                name.clone(),
                format!("{}", s.proposed),
                format!("{}", s.accepted),
                format!("{:.4}", s.acceptance_rate()),
                format!("{:.4}", s.mean_acceptance()),
            ]);
        }
    }
    println!("  per-mutation acceptance:");
    table(
        &["panel", "mutation", "proposed", "accepted", "accept rate", "mean a"],
        &rows,
    );
    let dens: Vec<(Vec<f64>, Vec<f64>)> = panels
        .iter()
        .map(|p| (p.basic.density(), p.expected.density()))
        .collect();
    let hp: Vec<HistPanel> = panels
        .iter()
        .zip(&dens)
        .map(|(p, (b, e))| {
            let ymax = b.iter().chain(e).cloned().fold(3.0, f64::max) * 1.1;
            HistPanel {
                title: p.title.clone(),
                x_label: "x",
                y_label: "density",
                bars: Some((
                    "basic (record X each step)",
                    Hist {
                        lo: 0.0,
                        hi: 1.0,
                        values: b,
                    },
                )),
                steps: vec![(
                    "expected values (X: 1−a, X': a)",
                    Hist {
                        lo: 0.0,
                        hi: 1.0,
                        values: e,
                    },
                    ORANGE_C,
                )],
                curves: vec![(
                    "exact 12(x−0.5)²".into(),
                    curve(ex::density_1d, 0.0, 1.0, 200),
                    RED_C,
                    false,
                )],
                y_max: ymax,
                legend: SeriesLabelPosition::UpperMiddle,
            }
        })
        .collect();
    let path = args.out.join("metropolis_1d.png");
    plots::hist_figure(&path, (1400, 1050), (2, 2), &hp)?;
    wrote(&path);
    Ok(())
}

fn startup_bias(args: &TutorialArgs) -> Result<()> {
    println!("== startup-bias: start-up bias and its elimination (§3.3) ==");
    let r = ex::startup_bias(args.seed, 4000, 1000, 0.5)?;
    println!(
        "  mutate2 only (±0.05); {} independent chains × the first {} samples each; 50 bins",
        r.chains, r.steps
    );
    println!("  fixed start: histogram normalised and scaled by the exact ∫f = 1/12 (it has no weight of its own)");
    let rows: Vec<Vec<String>> = r
        .methods
        .iter()
        .map(|m| {
            vec![
                m.label.clone(),
                format!("{:.5}", m.l1),
                format!("{:.6}", m.center_mass),
                m.integral_f
                    .map(|e| format!("{:.5} ± {:.5}", e.mean, e.std_error))
                    .unwrap_or_else(|| "n/a".into()),
                m.integral_f
                    .map(|e| format!("{:+.2}", (e.mean - ex::INTEGRAL_1D) / e.std_error))
                    .unwrap_or_default(),
            ]
        })
        .collect();
    table(
        &[
            "start",
            "L1 vs f",
            "∫_0.4^0.6 f̂ (exact 0.000667)",
            "∫f estimate ± se (exact 0.08333)",
            "z",
        ],
        &rows,
    );
    let colors = [RED_C, BLUE_C, GREEN_C];
    let steps: Vec<(&str, Hist, plotters::style::RGBColor)> = r
        .methods
        .iter()
        .zip(colors)
        .map(|(m, c)| {
            (
                m.label.as_str(),
                Hist {
                    lo: 0.0,
                    hi: 1.0,
                    values: m.f_estimate.as_slice(),
                },
                c,
            )
        })
        .collect();
    let ymax = r
        .methods
        .iter()
        .flat_map(|m| m.f_estimate.iter())
        .cloned()
        .fold(0.25, f64::max)
        * 1.15;
    let panel = HistPanel {
        title: format!(
            "First {} samples of {} chains (mutate2): estimated f",
            r.steps, r.chains
        ),
        x_label: "x",
        y_label: "f(x) estimate",
        bars: None,
        steps,
        curves: vec![(
            "exact f(x) = (x−0.5)²".into(),
            curve(ex::target_1d, 0.0, 1.0, 200),
            BLACK_C,
            true,
        )],
        y_max: ymax,
        legend: SeriesLabelPosition::UpperMiddle,
    };
    let path = args.out.join("startup_bias.png");
    plots::hist_figure(&path, (1000, 650), (1, 1), &[panel])?;
    wrote(&path);
    Ok(())
}

fn integral(args: &TutorialArgs) -> Result<()> {
    println!("== integral: ∫ f g by eq. 3.10, f = (x−0.5)², g = x², exact 1/30 ==");
    let rows_d = ex::integral(args.seed, 64, 100, &[1_000, 10_000, 100_000])?;
    println!("  64 independent chains, 10% mutate1 + 90% mutate2, seeds by start-up resampling with N = 100 uniform candidates;");
    println!("  per chain: [(1/N) Σ g(Xi)] · w̄  (w̄ = that chain's estimate of ∫f); standard errors from the spread over chains");
    let rows: Vec<Vec<String>> = rows_d
        .iter()
        .map(|r| {
            let e = &r.estimate;
            vec![
                format!("{}", r.steps),
                match r.mode {
                    mcmc::RecordMode::Basic => "basic".into(),
                    mcmc::RecordMode::ExpectedValues => "expected values".into(),
                },
                format!("{:.6} ± {:.6}", e.value, e.std_error),
                format!("{:.6}", ex::INTEGRAL_FG),
                format!("{:+.2}", (e.value - ex::INTEGRAL_FG) / e.std_error),
                format!("{:.5} ± {:.5}", e.integral_f, e.integral_f_std_error),
            ]
        })
        .collect();
    table(
        &[
            "steps/chain",
            "recording",
            "∫fg estimate ± se",
            "exact",
            "z",
            "∫f estimate (1/12 = 0.08333)",
        ],
        &rows,
    );
    Ok(())
}
