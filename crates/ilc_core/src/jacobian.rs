//! Position Jacobians `J = ∂tip/∂q` (3 × n, base frame): analytic and the paper's central
//! difference.
//!
//! **Analytic.** With `z_i`, `p_i` the axis and origin of joint `i`'s frame `F_i` (see
//! [`crate::chain`]) and `s_i` its scale, column `i` is `s_i · z_i × (p_tip − p_i)` for a
//! revolute joint and `s_i · z_i` for a prismatic one. Units: mm/rad and mm/mm.
//!
//! **Central difference** ("Kinematic Loop Implementation", the paper's gradient equation):
//! `∂FK/∂q_i ≈ (FK(q + Δq_i) − FK(q − Δq_i)) / (2 Δq_i)`.
//!
//! *Default step.* The truncation error of the central difference is `h²/6 · |FK'''|` and the
//! rounding error about `ε·|FK|/h` (ε = 2.2e-16, f64). Minimising the sum gives
//! `h* = (3ε |FK| / |FK'''|)^(1/3)`; for kinematics `|FK|/|FK'''|` is of order one in the joint's
//! own unit (a reach of r mm has `|FK'''| ≈ r` per rad³), so `h = ∛ε · max(1, |q_i|) ≈ 6.1e-6`
//! rad or mm, scaled with `|q_i|` so that `q_i ± h` stays well apart in floating point. The
//! quotient divides by the difference actually represented, `(q_i + h) − (q_i − h)`, not by
//! `2h`. The resulting error is about `ε^(2/3) ≈ 4e-11` relative: far below any OCT
//! measurement, and the reason both methods agree to ~1e-9 in the tests.

use nalgebra::{Matrix3xX, Vector3};

use crate::chain::{Chain, JointKind};
use crate::error::{IlcError, Result};

/// Step `Δq_i` of the central difference, in each joint's unit (rad or mm).
#[derive(Debug, Clone, PartialEq)]
pub enum Step {
    /// `∛ε · max(1, |q_i|)` (derivation in the module docs).
    Auto,
    /// The same step for every joint.
    Uniform(f64),
    /// One step per joint.
    PerJoint(Vec<f64>),
}

/// How to compute a Jacobian.
#[derive(Debug, Clone, PartialEq)]
pub enum JacobianMethod {
    /// Exact, from the joint axes: one forward pass.
    Analytic,
    /// The paper's central difference: `2n` forward passes.
    Central(Step),
}

/// Smallest central-difference step accepted (rad or mm): far below any useful step (the
/// default is ~6e-6), large enough that `q ± h` differ for every joint value a robot reaches.
pub const MIN_STEP: f64 = 1e-12;

/// `∛ε` for f64: the relative step of the default central difference.
pub const CBRT_EPS: f64 = 6.055_454_452_393_343e-6;

impl JacobianMethod {
    /// Checks the step against a chain of `n` joints: positive, finite, one per joint.
    pub fn check(&self, n: usize) -> Result<()> {
        // A step below MIN_STEP is lost in rounding ((q + h) - (q - h) = 0 for h = 5e-324 and
        // q = 1, giving 0/0): such a step is an error, not a NaN Jacobian.
        let bad = |v: f64| !(v.is_finite() && v >= MIN_STEP);
        match self {
            JacobianMethod::Analytic | JacobianMethod::Central(Step::Auto) => Ok(()),
            JacobianMethod::Central(Step::Uniform(h)) if bad(*h) => Err(IlcError::Value {
                name: "step",
                reason: format!("expected a finite step >= {MIN_STEP:e}, got {h}"),
            }),
            JacobianMethod::Central(Step::Uniform(_)) => Ok(()),
            JacobianMethod::Central(Step::PerJoint(h)) => {
                if h.len() != n {
                    return Err(IlcError::Shape {
                        name: "step",
                        expected: format!("a scalar or {n} per-joint steps"),
                        got: format!("{} steps", h.len()),
                    });
                }
                match h.iter().position(|&v| bad(v)) {
                    Some(i) => Err(IlcError::Value {
                        name: "step",
                        reason: format!(
                            "joint {i}: expected a finite step >= {MIN_STEP:e}, got {}",
                            h[i]
                        ),
                    }),
                    None => Ok(()),
                }
            }
        }
    }
}

impl Chain {
    /// Position Jacobian `∂tip/∂q` (3 × n) in the base frame at `q`.
    pub fn jacobian(&self, q: &[f64], method: &JacobianMethod) -> Result<Matrix3xX<f64>> {
        Ok(self.tip_jacobian(q, method)?.1)
    }

    /// Tip (mm) and position Jacobian together, for the price of one analytic pass.
    pub fn tip_jacobian(
        &self,
        q: &[f64],
        method: &JacobianMethod,
    ) -> Result<(Vector3<f64>, Matrix3xX<f64>)> {
        self.check_q(q)?;
        method.check(self.n_joints())?;
        let mut jac = Matrix3xX::zeros(self.n_joints());
        let tip = self.tip_jacobian_unchecked(q, method, jac.as_mut_slice());
        crate::batch::check_finite_out(tip.as_slice(), 3)?;
        crate::batch::check_finite_out(jac.as_slice(), 3 * self.n_joints())?;
        Ok((tip, jac))
    }

    /// Tip and Jacobian without checks. `jac` (len `3n`) receives the Jacobian column-major
    /// (column `i` at `jac[3i..3i+3]`). Allocation-free.
    pub(crate) fn tip_jacobian_unchecked(
        &self,
        q: &[f64],
        method: &JacobianMethod,
        jac: &mut [f64],
    ) -> Vector3<f64> {
        match method {
            JacobianMethod::Analytic => self.analytic_unchecked(q, jac),
            JacobianMethod::Central(step) => {
                for (i, col) in jac.chunks_exact_mut(3).enumerate() {
                    let qi = q[i];
                    let h = match step {
                        Step::Auto => CBRT_EPS * qi.abs().max(1.0),
                        Step::Uniform(h) => *h,
                        Step::PerJoint(h) => h[i],
                    };
                    let (hi, lo) = (qi + h, qi - h);
                    let plus = self.pose_unchecked(q, Some((i, hi)), |_, _| {});
                    let minus = self.pose_unchecked(q, Some((i, lo)), |_, _| {});
                    let d = (plus.translation.vector - minus.translation.vector) / (hi - lo);
                    col.copy_from_slice(d.as_slice());
                }
                self.pose_unchecked(q, None, |_, _| {}).translation.vector
            }
        }
    }

    /// One forward pass: each joint's `z_i` goes into its column and `p_i` into a small
    /// buffer; once the tip is known, revolute columns become `s·z × (p_tip − p)`.
    fn analytic_unchecked(&self, q: &[f64], jac: &mut [f64]) -> Vector3<f64> {
        const STACK: usize = 12;
        let n = self.n_joints();
        let mut stack = [Vector3::zeros(); STACK];
        let mut heap = Vec::new();
        let origins: &mut [Vector3<f64>] = if n <= STACK {
            &mut stack[..n]
        } else {
            heap.resize(n, Vector3::zeros());
            &mut heap
        };
        let pose = self.pose_unchecked(q, None, |i, frame| {
            let z = frame.rotation.matrix().column(2);
            jac[3 * i..3 * i + 3].copy_from_slice(&[z[0], z[1], z[2]]);
            origins[i] = frame.translation.vector;
        });
        let tip = pose.translation.vector;
        for ((link, col), p) in self
            .links
            .iter()
            .zip(jac.chunks_exact_mut(3))
            .zip(origins.iter())
        {
            let z = Vector3::new(col[0], col[1], col[2]);
            let c = match link.kind {
                JointKind::Revolute => z.cross(&(tip - p)) * link.scale,
                JointKind::Prismatic => z * link.scale,
            };
            col.copy_from_slice(c.as_slice());
        }
        tip
    }
}
