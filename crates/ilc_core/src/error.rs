//! The error type of `ilc_core`: every failure states its cause and the way out.

use thiserror::Error;

/// Everything that can go wrong in `ilc_core`.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum IlcError {
    /// An argument had the wrong length or shape.
    #[error("{name}: expected {expected}, got {got}")]
    Shape {
        /// Name of the offending argument.
        name: &'static str,
        /// What was expected, e.g. "4 joint values".
        expected: String,
        /// What was received.
        got: String,
    },
    /// An argument held a value outside its domain (NaN, infinity, negative size, ...).
    #[error("{name}: {reason}")]
    Value {
        /// Name of the offending argument.
        name: &'static str,
        /// Why the value is not acceptable and what would be.
        reason: String,
    },
    /// A query fell outside the range a table or grid covers (no extrapolation).
    #[error("{name} = {value} is outside the grid range [{lo}, {hi}]; query within the range or widen the grid")]
    OutOfRange {
        /// Name of the offending query, e.g. "depth_mm".
        name: &'static str,
        /// The value that was asked for.
        value: f64,
        /// Lowest value covered.
        lo: f64,
        /// Highest value covered.
        hi: f64,
    },
    /// A linear-algebra step failed numerically (SVD did not converge, matrix not finite).
    #[error("{what} failed: {reason}")]
    Numerical {
        /// The step that failed, e.g. "SVD of the nominal Jacobian".
        what: &'static str,
        /// What went wrong and what to try.
        reason: String,
    },
    /// The model cannot provide what was asked (e.g. an analytic Jacobian).
    #[error("{what} is not available for this model; {way_out}")]
    Unsupported {
        /// What was asked for.
        what: &'static str,
        /// What to use instead.
        way_out: &'static str,
    },
}

/// Shorthand for results of this crate.
pub type Result<T> = std::result::Result<T, IlcError>;
