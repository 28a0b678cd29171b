//! Metropolis–Hastings sampling over any state type: §3.1–3.2 and §5.2 of the notes (Veach
//! 1997, §11.2–11.3; PBRT 3rd ed. §13.4).
//!
//! A [`Mutation`] proposes `y` from the current `x` and reports the *tentative transition
//! densities* `T(x→y)` and `T(y→x)` (or that it is symmetric). [`Metropolis`] accepts `y` with
//! probability (eq. 3.3 / 5.6)
//!
//! ```text
//! a(x→y) = min(1, f(y) T(y→x) / (f(x) T(x→y)))
//! ```
//!
//! which makes the chain satisfy detailed balance `f(x)T(x→y)a(x→y) = f(y)T(y→x)a(y→x)`
//! (eq. 3.2 / 5.5), so `f/∫f` is its stationary density. For a symmetric mutation the ratio of
//! `T`s is 1 and is not computed (eq. 3.4).
//!
//! Conventions and checks:
//! * `f(y) = 0` ⇒ `a = 0` (rejected, no division); otherwise `f(x) = 0` ⇒ `a = 1`;
//!   `T(y→x) = 0` ⇒ `a = 0` (the reverse move is impossible).
//! * `T(x→y) = 0` for the `y` the mutation itself proposed is [`McmcError::ZeroProposalDensity`]
//!   (the mutation's density does not match its sampler).
//! * A negative, NaN or infinite `f` or `T` is an error ([`McmcError::InvalidTarget`],
//!   [`McmcError::InvalidDensity`]).

use crate::error::{check_density, check_target, McmcError, Result};
use crate::record::Recorder;
use crate::rng::Rng;

/// The tentative transition densities of one proposal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Tentative {
    /// `T(x→y) = T(y→x)`: the ratio is 1 and is not computed (eq. 3.4).
    Symmetric,
    /// Explicit densities (with respect to the same measure in both directions).
    Densities {
        /// `T(x→y)`.
        forward: f64,
        /// `T(y→x)`.
        backward: f64,
    },
}

/// A proposed state with its tentative transition densities.
#[derive(Clone, Debug, PartialEq)]
pub struct Proposal<S> {
    /// The proposed state `y`.
    pub state: S,
    /// `T(x→y)` and `T(y→x)`, or [`Tentative::Symmetric`].
    pub tentative: Tentative,
    /// Which component (see [`Mutation::component_names`]) made the proposal; 0 for a simple
    /// mutation.
    pub component: usize,
}

impl<S> Proposal<S> {
    /// A proposal from a symmetric mutation.
    pub fn symmetric(state: S) -> Self {
        Proposal {
            state,
            tentative: Tentative::Symmetric,
            component: 0,
        }
    }
    /// A proposal with explicit `T(x→y)` (`forward`) and `T(y→x)` (`backward`).
    pub fn with_densities(state: S, forward: f64, backward: f64) -> Self {
        Proposal {
            state,
            tentative: Tentative::Densities { forward, backward },
            component: 0,
        }
    }
}

/// A mutation strategy (§3.2): a proposal kernel with a computable tentative transition
/// density `T(x→y)`.
pub trait Mutation<S> {
    /// A short name for diagnostics ("uniform", "perturb ±0.05", …).
    fn name(&self) -> String;

    /// Names of the components whose proposals are counted separately; a simple mutation has
    /// one (its own name), a [`Mixture`] one per component (flattened).
    fn component_names(&self) -> Vec<String> {
        vec![self.name()]
    }

    /// True if `T(x→y) = T(y→x)` for all `x, y`; then proposals may report
    /// [`Tentative::Symmetric`].
    fn is_symmetric(&self) -> bool {
        false
    }

    /// Proposes `y` from `x`, drawing only from `rng`, with `T(x→y)` and `T(y→x)`.
    fn propose(&mut self, x: &S, rng: &mut Rng) -> Proposal<S>;

    /// `T(x→y)` for an arbitrary pair: the density (w.r.t. the measure of the state space) of
    /// proposing `y` from `x`. Must agree with what [`Mutation::propose`] reports. Used by
    /// [`Mixture`] to form `Σ_k p_k T_k(x→y)`.
    fn density(&self, x: &S, y: &S) -> f64;
}

impl<S, M: Mutation<S> + ?Sized> Mutation<S> for Box<M> {
    fn name(&self) -> String {
        (**self).name()
    }
    fn component_names(&self) -> Vec<String> {
        (**self).component_names()
    }
    fn is_symmetric(&self) -> bool {
        (**self).is_symmetric()
    }
    fn propose(&mut self, x: &S, rng: &mut Rng) -> Proposal<S> {
        (**self).propose(x, rng)
    }
    fn density(&self, x: &S, y: &S) -> f64 {
        (**self).density(x, y)
    }
}

/// How a [`Mixture`] reports the tentative densities of a proposal.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum MixtureDensity {
    /// One Metropolis–Hastings kernel whose proposal is the mixture: `T_mix(x→y) =
    /// Σ_k p_k T_k(x→y)` and likewise `T_mix(y→x)`, summed over *all* components, because
    /// several components can propose the same `y` (in §3.4, mutate₁ can propose every `y`
    /// that mutate₂ can). Requires every component's `T` to be a density with respect to the
    /// same measure. This is the default.
    #[default]
    Sum,
    /// A mixture of Metropolis–Hastings kernels: the chosen component's own `T_k(x→y)`,
    /// `T_k(y→x)` are used. Also valid (each component kernel satisfies detailed balance on its
    /// own and the choice probabilities do not depend on the state), usually with a lower
    /// acceptance than [`MixtureDensity::Sum`]; it is what PBRT does for its large/small steps.
    ChosenComponent,
}

/// Mutations chosen with fixed probabilities `p_k` (§3.2: "同时使用多种变异策略").
///
/// `T_mix(x→y) = Σ_k p_k T_k(x→y)` ([`Mutation::density`]); see [`MixtureDensity`] for which
/// densities the proposals report.
pub struct Mixture<S> {
    probabilities: Vec<f64>,
    components: Vec<Box<dyn Mutation<S> + Send>>,
    offsets: Vec<usize>,
    mode: MixtureDensity,
}

impl<S> std::fmt::Debug for Mixture<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Mixture")
            .field("probabilities", &self.probabilities)
            .field("components", &self.component_names())
            .field("mode", &self.mode)
            .finish()
    }
}

impl<S> Mixture<S> {
    /// A mixture of `(probability, mutation)` pairs. Probabilities must be finite, ≥ 0 and sum
    /// to 1 within 1e-9.
    pub fn new(components: Vec<(f64, Box<dyn Mutation<S> + Send>)>) -> Result<Self> {
        if components.is_empty() {
            return Err(McmcError::InvalidArgument("empty mutation mixture".into()));
        }
        let sum: f64 = components.iter().map(|c| c.0).sum();
        if components.iter().any(|c| !(c.0.is_finite() && c.0 >= 0.0)) || (sum - 1.0).abs() > 1e-9 {
            return Err(McmcError::InvalidArgument(format!(
                "mixture probabilities {:?} must be ≥ 0 and sum to 1",
                components.iter().map(|c| c.0).collect::<Vec<_>>()
            )));
        }
        let mut offsets = Vec::with_capacity(components.len());
        let mut off = 0;
        for c in &components {
            offsets.push(off);
            off += c.1.component_names().len();
        }
        let (probabilities, components) = components.into_iter().unzip();
        Ok(Mixture {
            probabilities,
            components,
            offsets,
            mode: MixtureDensity::Sum,
        })
    }

    /// Chooses how proposals report their densities (default [`MixtureDensity::Sum`]).
    pub fn with_density_mode(mut self, mode: MixtureDensity) -> Self {
        self.mode = mode;
        self
    }

    /// The selection probabilities `p_k`.
    pub fn probabilities(&self) -> &[f64] {
        &self.probabilities
    }

    /// `Σ_k p_k T_k(x→y)`.
    pub fn mixture_density(&self, x: &S, y: &S) -> f64 {
        self.probabilities
            .iter()
            .zip(&self.components)
            .filter(|(p, _)| **p > 0.0)
            .map(|(p, c)| p * c.density(x, y))
            .sum()
    }
}

impl<S> Mutation<S> for Mixture<S> {
    fn name(&self) -> String {
        let parts: Vec<String> = self
            .probabilities
            .iter()
            .zip(&self.components)
            .map(|(p, c)| format!("{:.0}% {}", 100.0 * p, c.name()))
            .collect();
        parts.join(" + ")
    }
    fn component_names(&self) -> Vec<String> {
        self.components.iter().flat_map(|c| c.component_names()).collect()
    }
    fn is_symmetric(&self) -> bool {
        self.components.iter().all(|c| c.is_symmetric())
    }
    fn propose(&mut self, x: &S, rng: &mut Rng) -> Proposal<S> {
        let k = rng.choose_weighted(&self.probabilities);
        let inner = self.components[k].propose(x, rng);
        let component = self.offsets[k] + inner.component;
        // A mixture of symmetric kernels is symmetric, whatever the mode.
        let tentative = if self.is_symmetric() {
            Tentative::Symmetric
        } else {
            match self.mode {
                MixtureDensity::Sum => Tentative::Densities {
                    forward: self.mixture_density(x, &inner.state),
                    backward: self.mixture_density(&inner.state, x),
                },
                MixtureDensity::ChosenComponent => inner.tentative,
            }
        };
        Proposal {
            state: inner.state,
            tentative,
            component,
        }
    }
    fn density(&self, x: &S, y: &S) -> f64 {
        self.mixture_density(x, y)
    }
}

/// Which acceptance rule to apply.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Acceptance {
    /// The correct Metropolis–Hastings rule (eq. 3.3).
    #[default]
    MetropolisHastings,
    /// **Wrong on purpose, for negative controls only**: `a = min(1, f(y)/f(x))` even for an
    /// asymmetric mutation (the `T` ratio is dropped), so the chain converges to the wrong
    /// distribution. Tests use it to prove that they can detect a wrong acceptance rule.
    IgnoreTransitionDensities,
}

/// What is recorded at each step (§3.1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum RecordMode {
    /// The basic algorithm: record the state after the transition with weight 1.
    #[default]
    Basic,
    /// Expected values: record the current `x` with weight `1 − a` and the proposal `y` with
    /// weight `a`, before the accept/reject decision. Zero weights are not passed on.
    ExpectedValues,
}

/// The step counter of a Markov chain (per mutation, per kind of step): proposals, acceptances
/// and the sum of the acceptance probabilities `a`. The one counter of the project: this crate's
/// [`Metropolis`], Veach's MLT (per mutation) and the primary-sample chains (large and small
/// steps; they do not sum `a`, which their checkpoints do not store) all count with it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct StepCounts {
    /// Proposals made (including those that failed to build a state).
    pub proposed: u64,
    /// Proposals accepted.
    pub accepted: u64,
    /// Sum of the acceptance probabilities `a`.
    pub acceptance_sum: f64,
}

impl StepCounts {
    /// Counts one proposal, accepted or not, whose acceptance probability was `a`.
    #[inline]
    pub fn record(&mut self, a: f64, accepted: bool) {
        self.proposed += 1;
        self.acceptance_sum += a;
        self.accepted += u64::from(accepted);
    }

    /// accepted / proposed (0 if nothing was proposed).
    pub fn acceptance_rate(&self) -> f64 {
        if self.proposed > 0 {
            self.accepted as f64 / self.proposed as f64
        } else {
            0.0
        }
    }

    /// Mean acceptance probability `a` (0 if nothing was proposed).
    pub fn mean_acceptance(&self) -> f64 {
        if self.proposed > 0 {
            self.acceptance_sum / self.proposed as f64
        } else {
            0.0
        }
    }
}

impl std::ops::AddAssign<&StepCounts> for StepCounts {
    fn add_assign(&mut self, o: &StepCounts) {
        self.proposed += o.proposed;
        self.accepted += o.accepted;
        self.acceptance_sum += o.acceptance_sum;
    }
}

impl std::ops::AddAssign for StepCounts {
    fn add_assign(&mut self, o: StepCounts) {
        *self += &o;
    }
}

/// The outcome of one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOutcome {
    /// The acceptance probability `a(x→y)`.
    pub acceptance: f64,
    /// Whether the proposal was accepted.
    pub accepted: bool,
    /// The component that proposed.
    pub component: usize,
}

/// The acceptance probability `a(x→y)` of eq. 3.3 from `f(x)`, `f(y)` and the tentative
/// densities, with the conventions of the module docs. `mutation` names the mutation in errors.
pub fn acceptance_probability(fx: f64, fy: f64, tentative: Tentative, rule: Acceptance, mutation: &str) -> Result<f64> {
    let ratio_t = match tentative {
        Tentative::Symmetric => 1.0,
        Tentative::Densities { forward, backward } => {
            let forward = check_density(forward, mutation)?;
            let backward = check_density(backward, mutation)?;
            if forward == 0.0 {
                return Err(McmcError::ZeroProposalDensity {
                    mutation: mutation.to_string(),
                });
            }
            match rule {
                Acceptance::MetropolisHastings => backward / forward,
                Acceptance::IgnoreTransitionDensities => 1.0,
            }
        }
    };
    if fy == 0.0 || ratio_t == 0.0 {
        return Ok(0.0);
    }
    if fx == 0.0 {
        return Ok(1.0);
    }
    Ok(((fy / fx) * ratio_t).min(1.0))
}

/// A Metropolis–Hastings chain: the current state `x`, its `f(x)`, the target `f`, a
/// [`Mutation`], and per-component counts.
///
/// Each [`Metropolis::step`] performs one iteration of the basic or the expected-values loop of
/// §3.1 and passes the recorded `(state, weight)` pairs to a [`Recorder`], every weight
/// multiplied by a caller-given factor (the start-up weight `w̄` of §3.3, or 1).
pub struct Metropolis<S, F, M> {
    target: F,
    mutation: M,
    current: S,
    f_current: f64,
    rule: Acceptance,
    mode: RecordMode,
    stats: Vec<StepCounts>,
    names: Vec<String>,
}

impl<S: std::fmt::Debug, F, M> std::fmt::Debug for Metropolis<S, F, M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Metropolis")
            .field("current", &self.current)
            .field("f_current", &self.f_current)
            .field("rule", &self.rule)
            .field("mode", &self.mode)
            .field("stats", &self.stats)
            .finish()
    }
}

impl<S, F, M> Metropolis<S, F, M>
where
    S: Clone,
    F: FnMut(&S) -> f64,
    M: Mutation<S>,
{
    /// A chain at `x0` (its `f(x0)` is evaluated and checked; it may be 0).
    pub fn new(x0: S, mut target: F, mutation: M) -> Result<Self> {
        let f0 = check_target(target(&x0), || "initial state X₀".to_string())?;
        let names = mutation.component_names();
        let stats = vec![StepCounts::default(); names.len()];
        Ok(Metropolis {
            target,
            mutation,
            current: x0,
            f_current: f0,
            rule: Acceptance::MetropolisHastings,
            mode: RecordMode::Basic,
            stats,
            names,
        })
    }

    /// Sets the acceptance rule (default [`Acceptance::MetropolisHastings`]).
    pub fn with_acceptance(mut self, rule: Acceptance) -> Self {
        self.rule = rule;
        self
    }

    /// Sets the record mode (default [`RecordMode::Basic`]).
    pub fn with_record_mode(mut self, mode: RecordMode) -> Self {
        self.mode = mode;
        self
    }

    /// The current state.
    pub fn state(&self) -> &S {
        &self.current
    }

    /// `f` of the current state.
    pub fn target_value(&self) -> f64 {
        self.f_current
    }

    /// Per-component counts, in the order of [`Mutation::component_names`].
    pub fn stats(&self) -> &[StepCounts] {
        &self.stats
    }

    /// The components' names ([`Mutation::component_names`]), in the order of
    /// [`Metropolis::stats`].
    pub fn component_names(&self) -> &[String] {
        &self.names
    }

    /// The mutation.
    pub fn mutation(&self) -> &M {
        &self.mutation
    }

    /// One iteration: propose, compute `a` (eq. 3.3), record (basic or expected values, every
    /// weight times `weight`), accept with probability `a`.
    pub fn step<R: Recorder<S>>(&mut self, rng: &mut Rng, recorder: &mut R, weight: f64) -> Result<StepOutcome> {
        let proposal = self.mutation.propose(&self.current, rng);
        let component = proposal.component;
        let name = self.names.get(component).map(String::as_str).unwrap_or("?");
        let fy = check_target((self.target)(&proposal.state), || {
            format!("proposal of mutation '{name}'")
        })?;
        let a = acceptance_probability(self.f_current, fy, proposal.tentative, self.rule, name)?;
        if self.mode == RecordMode::ExpectedValues {
            if a < 1.0 {
                recorder.record(&self.current, weight * (1.0 - a));
            }
            if a > 0.0 {
                recorder.record(&proposal.state, weight * a);
            }
        }
        let accepted = rng.uniform_f64() < a;
        if accepted {
            self.current = proposal.state;
            self.f_current = fy;
        }
        if self.mode == RecordMode::Basic {
            recorder.record(&self.current, weight);
        }
        if let Some(s) = self.stats.get_mut(component) {
            s.record(a, accepted);
        }
        Ok(StepOutcome {
            acceptance: a,
            accepted,
            component,
        })
    }

    /// `steps` iterations of [`Metropolis::step`].
    pub fn run<R: Recorder<S>>(&mut self, steps: u64, rng: &mut Rng, recorder: &mut R, weight: f64) -> Result<()> {
        for _ in 0..steps {
            self.step(rng, recorder, weight)?;
        }
        Ok(())
    }
}
