//! The error type of the crate: every invalid input is reported as an [`McmcError`], never as a
//! panic or a silently biased result.

use thiserror::Error;

/// Everything that can go wrong in this crate.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum McmcError {
    /// A transition matrix with no states.
    #[error("transition matrix is empty")]
    EmptyMatrix,
    /// A transition matrix that is not square.
    #[error("transition matrix is not square: row {row} has {len} entries, expected {expected}")]
    NotSquare {
        /// The offending row.
        row: usize,
        /// Its length.
        len: usize,
        /// The number of rows.
        expected: usize,
    },
    /// A matrix entry that is not a probability (NaN, infinite, negative or above 1).
    #[error("transition matrix entry p[{row}][{col}] = {value} is not a probability in [0, 1]")]
    InvalidEntry {
        /// Row of the entry.
        row: usize,
        /// Column of the entry.
        col: usize,
        /// The value found.
        value: f64,
    },
    /// A row of a transition matrix that does not sum to 1.
    #[error("transition matrix row {row} sums to {sum}, not 1 (tolerance 1e-9): not row-stochastic")]
    NotStochastic {
        /// The offending row.
        row: usize,
        /// Its sum.
        sum: f64,
    },
    /// A distribution over states that is invalid (wrong length, negative/NaN entries, sum ≠ 1).
    #[error("invalid distribution: {0}")]
    InvalidDistribution(String),
    /// The chain has several (or, numerically, no) stationary distributions.
    #[error(
        "the chain has no unique stationary distribution: it has {closed_classes} closed \
         communicating classes (exactly 1 is needed)"
    )]
    NoUniqueStationary {
        /// Number of closed communicating classes found.
        closed_classes: usize,
    },
    /// The linear system for the stationary distribution was numerically singular.
    #[error("the stationary-distribution system is singular (pivot {pivot:e})")]
    Singular {
        /// The largest pivot available at the failing column.
        pivot: f64,
    },
    /// The target function returned a negative, NaN or infinite value.
    #[error("target function value {value} is invalid (must be finite and ≥ 0) ({context})")]
    InvalidTarget {
        /// The value returned.
        value: f64,
        /// Where it happened.
        context: String,
    },
    /// Acceptance-rejection sampling observed f(x) above its claimed bound: the bound is wrong
    /// and the samples would be biased.
    #[error("f({at}) = {f} exceeds the claimed bound {bound}: samples would be biased")]
    BoundExceeded {
        /// The point (formatted).
        at: String,
        /// f at that point.
        f: f64,
        /// The bound (f_max, or c·g(x)).
        bound: f64,
    },
    /// A mutation reported T(x→y) = 0 for the y it itself proposed: the mutation is wrong.
    #[error(
        "mutation '{mutation}' proposed a state whose tentative transition density \
         T(x→y) is 0: the mutation's density does not match its sampler"
    )]
    ZeroProposalDensity {
        /// Name of the mutation (component).
        mutation: String,
    },
    /// A mutation or proposal density returned a negative, NaN or infinite density.
    #[error("density {value} from '{source_name}' is invalid (must be finite and ≥ 0)")]
    InvalidDensity {
        /// The value returned.
        value: f64,
        /// Which mutation or proposal density.
        source_name: String,
    },
    /// Start-up resampling found only zero weights f(Yᵢ)/p(Yᵢ).
    #[error(
        "all {candidates} start-up candidates have weight f(Y)/p(Y) = 0: no seed state can be \
         chosen (draw more candidates or use a better p)"
    )]
    AllWeightsZero {
        /// Number of candidates drawn.
        candidates: usize,
    },
    /// Rejection sampling gave up after too many consecutive rejections.
    #[error("rejection sampling gave up after {proposals} proposals without an acceptance")]
    TooManyRejections {
        /// Number of proposals made in a row.
        proposals: u64,
    },
    /// Any other invalid argument.
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    /// Building a thread pool failed.
    #[error("thread pool: {0}")]
    ThreadPool(String),
}

/// `Result` with [`McmcError`].
pub type Result<T, E = McmcError> = std::result::Result<T, E>;

/// Checks a target-function value: finite and non-negative.
pub(crate) fn check_target(value: f64, context: impl FnOnce() -> String) -> Result<f64> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(McmcError::InvalidTarget {
            value,
            context: context(),
        })
    }
}

/// Checks a density value: finite and non-negative.
pub(crate) fn check_density(value: f64, source_name: &str) -> Result<f64> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(McmcError::InvalidDensity {
            value,
            source_name: source_name.to_string(),
        })
    }
}
