//! Markov chain Monte Carlo machinery for the `mlt` project (no rendering code).
//!
//! The names follow Veach's thesis (1997, ch. 11) and the seed notes (DezemingFamily,
//! "马尔科夫链蒙特卡洛方法", 2022), whose equation numbers the docs cite as "eq. 3.3" etc.:
//!
//! * [`rng`]: the project's random number generator ([`Rng`], PCG32 with streams).
//! * [`chain`]: finite Markov chains — transition matrices, `m·Pⁿ`, stationary distributions,
//!   irreducibility, periodicity, detailed balance, trajectories (§2.2–2.3, §5.1).
//! * [`rejection`]: von Neumann acceptance-rejection sampling (§2.1).
//! * [`metropolis`]: Metropolis–Hastings over any state type — [`Mutation`], tentative
//!   transition densities `T`, acceptance `a` (eq. 3.3), mixtures, per-mutation counts (§3.1–3.2).
//! * [`mutations`]: ready-made mutations for scalar states (mutate₁, mutate₂ of §3.4, eq. 3.5, 3.6).
//! * [`record`]: [`Recorder`]s — histograms, means, traces — for the basic and the
//!   expected-values loops (§3.1).
//! * [`startup`]: start-up bias elimination (§3.3), independent parallel chains, and the
//!   integral estimator of eq. 3.10.
//! * [`diagnostics`]: autocorrelation time, effective sample size, χ² goodness of fit.
//! * [`examples`]: the computations behind `mlt tutorial` (the notes' examples).
#![warn(missing_docs)]

pub mod chain;
pub mod diagnostics;
pub mod error;
pub mod examples;
pub mod metropolis;
pub mod mutations;
pub mod record;
pub mod rejection;
pub mod rng;
pub mod startup;

pub use chain::TransitionMatrix;
pub use error::{McmcError, Result};
pub use metropolis::{
    Acceptance, Metropolis, Mixture, MixtureDensity, Mutation, Proposal, RecordMode, StepCounts, Tentative,
};
pub use record::{Histogram, MeanRecorder, Recorder};
pub use rng::Rng;
pub use startup::{run_chains, seed_chain, Seed};
