//! The error type of `oct_geom`: every failure states its cause and the way out.

use thiserror::Error;

/// Everything that can go wrong in `oct_geom`.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum OctError {
    /// An argument had the wrong length or shape.
    #[error("{name}: expected {expected}, got {got}")]
    Shape {
        /// Name of the offending argument.
        name: &'static str,
        /// What was expected, e.g. "points of shape (N, 3)".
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
    /// The points do not determine a cylinder (collinear, planar, or curved too little).
    #[error("{name}: degenerate fit: {reason}")]
    Degenerate {
        /// Name of the offending argument.
        name: &'static str,
        /// What makes the points degenerate and what would do.
        reason: String,
    },
    /// No tool could be found in the volume (or the result found was implausible).
    #[error("no tool found in the volume: {reason}")]
    ToolNotFound {
        /// What the segmentation saw instead (e.g. how many voxels passed the threshold).
        reason: String,
    },
}

/// Shorthand for results of this crate.
pub type Result<T> = std::result::Result<T, OctError>;
