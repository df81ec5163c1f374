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
}

/// Shorthand for results of this crate.
pub type Result<T> = std::result::Result<T, IlcError>;
