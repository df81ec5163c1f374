//! The kinematic ILC's grid: insertion depths × roll angles (paper, "Kinematic Loop
//! Implementation": roll 0-200° in 10° steps, depth 0-2 mm in 0.5 mm steps).
//!
//! An [`Axis`] is a strictly increasing list of nodes; it locates a query in its interval
//! and refuses to extrapolate. The table of corrected joints lives on a [`crate::interp::Table`].

use crate::error::{IlcError, Result};

/// Strictly increasing, finite nodes along one grid direction (mm for depth, rad for roll).
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    name: &'static str,
    nodes: Vec<f64>,
}

impl Axis {
    /// Builds an axis named `name` (used in error messages, e.g. "depth_mm").
    ///
    /// # Errors
    /// [`IlcError::Value`] if `nodes` is empty, holds a non-finite value or is not strictly
    /// increasing.
    pub fn new(name: &'static str, nodes: Vec<f64>) -> Result<Self> {
        if nodes.is_empty() {
            return Err(IlcError::Value {
                name,
                reason: "expected at least one grid node, got none".into(),
            });
        }
        if let Some(bad) = nodes.iter().find(|v| !v.is_finite()) {
            return Err(IlcError::Value {
                name,
                reason: format!("grid nodes must be finite, got {bad}"),
            });
        }
        if let Some(w) = nodes.windows(2).find(|w| w[1] <= w[0]) {
            return Err(IlcError::Value {
                name,
                reason: format!(
                    "grid nodes must be strictly increasing, got {} followed by {}",
                    w[0], w[1]
                ),
            });
        }
        Ok(Self { name, nodes })
    }

    /// The nodes.
    pub fn nodes(&self) -> &[f64] {
        &self.nodes
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Always false: an axis has at least one node.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The name used in error messages.
    pub fn name(&self) -> &'static str {
        self.name
    }

    /// (first, last) node.
    pub fn range(&self) -> (f64, f64) {
        let lo = self.nodes.first().copied().unwrap_or(f64::NAN);
        let hi = self.nodes.last().copied().unwrap_or(f64::NAN);
        (lo, hi)
    }

    /// Interval index k and local coordinate t ∈ [0, 1] with x = x_k + t·(x_{k+1} − x_k).
    ///
    /// A one-node axis answers (0, 0) for its node only. Queries within 1e-9 of the span past
    /// an end (rounding of a computed depth, say) are clamped onto it.
    ///
    /// # Errors
    /// [`IlcError::OutOfRange`] naming the value and the range; [`IlcError::Value`] for NaN.
    pub fn locate(&self, x: f64) -> Result<(usize, f64)> {
        if !x.is_finite() {
            return Err(IlcError::Value {
                name: self.name,
                reason: format!("expected a finite query, got {x}"),
            });
        }
        let (lo, hi) = self.range();
        let slack = 1e-9 * (hi - lo).max(1.0);
        if x < lo - slack || x > hi + slack {
            return Err(IlcError::OutOfRange {
                name: self.name,
                value: x,
                lo,
                hi,
            });
        }
        let n = self.nodes.len();
        if n == 1 {
            return Ok((0, 0.0));
        }
        let x = x.clamp(lo, hi);
        // Index of the last node <= x, capped so that k + 1 exists.
        let k = self
            .nodes
            .partition_point(|&v| v <= x)
            .saturating_sub(1)
            .min(n - 2);
        let (a, b) = (self.nodes[k], self.nodes[k + 1]);
        Ok((k, ((x - a) / (b - a)).clamp(0.0, 1.0)))
    }
}
