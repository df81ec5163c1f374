//! Interpolation of the corrected joint table over (depth, roll).
//!
//! The paper interpolates the learned joints "through bilinear interpolation over the
//! insertion value and the rotation angle". Bilinear is continuous but its slope jumps at every
//! node, which the dynamic ILC then has to track as a velocity step. [`Method::Hermite`] is the
//! C¹ alternative: the tensor product of cubic Hermite splines whose node slopes are the
//! three-point finite differences (exact for quadratics, one-sided at the ends), i.e. a
//! Catmull-Rom spline on a non-uniform grid. Both are linear in the table, reproduce it at the
//! nodes, reproduce linear functions exactly (so q4 = roll stays exact) and never extrapolate.

use rayon::prelude::*;

use crate::error::{IlcError, Result};
use crate::grid::Axis;

/// Interpolation scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Method {
    /// Piecewise bilinear (the paper): C⁰.
    #[default]
    Bilinear,
    /// Bicubic Hermite with finite-difference slopes: C¹.
    Hermite,
}

/// The 1-D interpolation weights at `x`: value = Σ w_i f_{idx_i}. At most four are non-zero.
fn weights(axis: &Axis, x: f64, method: Method) -> Result<[(usize, f64); 4]> {
    let (k, t) = axis.locate(x)?;
    let nodes = axis.nodes();
    let n = nodes.len();
    let mut w = [(0usize, 0.0f64); 4];
    if n == 1 {
        w[0] = (0, 1.0);
        return Ok(w);
    }
    if method == Method::Bilinear {
        w[0] = (k, 1.0 - t);
        w[1] = (k + 1, t);
        return Ok(w);
    }
    // Local weights over node indices k-1, k, k+1, k+2 (slot s <-> index k + s - 1).
    let mut local = [0.0f64; 4];
    let h = |j: usize| nodes[j + 1] - nodes[j];
    // Adds c * (slope at node j) to `local`, the slope written as a combination of values.
    let add_slope = |j: usize, c: f64, local: &mut [f64; 4]| {
        let mut put = |idx: usize, v: f64| {
            // idx is within k-1..=k+2 by construction (j is k or k+1).
            let s = idx + 1 - k;
            if let Some(slot) = local.get_mut(s) {
                *slot += c * v;
            }
        };
        if j == 0 {
            let h0 = h(0);
            put(0, -1.0 / h0);
            put(1, 1.0 / h0);
        } else if j == n - 1 {
            let hl = h(n - 2);
            put(n - 2, -1.0 / hl);
            put(n - 1, 1.0 / hl);
        } else {
            let (hm, hp) = (h(j - 1), h(j));
            let s = hm + hp;
            put(j - 1, -hp / (hm * s));
            put(j, hp / (hm * s) - hm / (hp * s));
            put(j + 1, hm / (hp * s));
        }
    };
    let hk = h(k);
    let (t2, t3) = (t * t, t * t * t);
    let h00 = 2.0 * t3 - 3.0 * t2 + 1.0;
    let h10 = t3 - 2.0 * t2 + t;
    let h01 = -2.0 * t3 + 3.0 * t2;
    let h11 = t3 - t2;
    local[1] += h00;
    local[2] += h01;
    add_slope(k, h10 * hk, &mut local);
    add_slope(k + 1, h11 * hk, &mut local);
    let mut out = 0;
    for (s, &v) in local.iter().enumerate() {
        let idx = k + s;
        if idx == 0 || idx > n || v == 0.0 {
            continue;
        }
        w[out] = (idx - 1, v);
        out += 1;
    }
    Ok(w)
}

/// A table of `channels` values at every (depth, roll) node, e.g. the corrected joints.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    depth: Axis,
    roll: Axis,
    channels: usize,
    /// Row-major (depth, roll, channel).
    values: Vec<f64>,
}

impl Table {
    /// Builds a table; `values` is (n_depth, n_roll, channels) in row-major order.
    ///
    /// # Errors
    /// [`IlcError::Shape`] if the length does not match, [`IlcError::Value`] for non-finite
    /// values or zero channels.
    pub fn new(depth: Axis, roll: Axis, channels: usize, values: Vec<f64>) -> Result<Self> {
        if channels == 0 {
            return Err(IlcError::Value {
                name: "table",
                reason: "expected at least one channel".into(),
            });
        }
        let want = depth.len() * roll.len() * channels;
        if values.len() != want {
            return Err(IlcError::Shape {
                name: "table",
                expected: format!(
                    "({}, {}, {}) = {want} values",
                    depth.len(),
                    roll.len(),
                    channels
                ),
                got: format!("{} values", values.len()),
            });
        }
        if values.iter().any(|v| !v.is_finite()) {
            return Err(IlcError::Value {
                name: "table",
                reason: "holds NaN or infinity".into(),
            });
        }
        Ok(Self {
            depth,
            roll,
            channels,
            values,
        })
    }

    /// Number of channels per node.
    pub fn channels(&self) -> usize {
        self.channels
    }

    /// Writes the interpolated channels at (depth, roll) into `out` (length `channels`).
    ///
    /// # Errors
    /// [`IlcError::OutOfRange`] naming the query that left the grid; [`IlcError::Shape`] if
    /// `out` has the wrong length.
    pub fn eval_into(&self, depth: f64, roll: f64, method: Method, out: &mut [f64]) -> Result<()> {
        if out.len() != self.channels {
            return Err(IlcError::Shape {
                name: "out",
                expected: format!("{} values", self.channels),
                got: format!("{}", out.len()),
            });
        }
        let wd = weights(&self.depth, depth, method)?;
        let wr = weights(&self.roll, roll, method)?;
        out.fill(0.0);
        let nr = self.roll.len();
        for &(i, a) in wd.iter().filter(|p| p.1 != 0.0) {
            for &(j, b) in wr.iter().filter(|p| p.1 != 0.0) {
                let base = (i * nr + j) * self.channels;
                if let Some(row) = self.values.get(base..base + self.channels) {
                    for (o, v) in out.iter_mut().zip(row) {
                        *o += a * b * v;
                    }
                }
            }
        }
        Ok(())
    }

    /// Interpolates at many (depth, roll) pairs; returns (channels, n) row-major, time last.
    ///
    /// # Errors
    /// [`IlcError::Shape`] if the query lengths differ; the first out-of-range query's error.
    pub fn eval_many(&self, depth: &[f64], roll: &[f64], method: Method) -> Result<Vec<f64>> {
        if depth.len() != roll.len() {
            return Err(IlcError::Shape {
                name: "roll",
                expected: format!("{} values, as many as depth", depth.len()),
                got: format!("{}", roll.len()),
            });
        }
        let n = depth.len();
        let c = self.channels;
        let mut per_sample = vec![0.0; n * c];
        per_sample
            .par_chunks_mut(c)
            .zip(depth.par_iter().zip(roll.par_iter()))
            .try_for_each(|(out, (&d, &r))| self.eval_into(d, r, method, out))?;
        // Transpose to time on the last axis.
        let mut out = vec![0.0; n * c];
        for (s, row) in per_sample.chunks(c).enumerate() {
            for (ch, &v) in row.iter().enumerate() {
                out[ch * n + s] = v;
            }
        }
        Ok(out)
    }
}
