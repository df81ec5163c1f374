//! A Jacobian learned from the measurements, and the convergence condition ‖I − J*·L‖ < 1.
//!
//! The paper's update converges when ‖I − L·J*‖ < 1, J* being the *true* Jacobian, which the
//! nominal model only approximates. Every ILC iteration measures how the tip really moved
//! (Δr, from two OCT scans) for the joint change that was applied (Δq): a secant pair. Here
//!
//! * [`fit_jacobian_correction`] estimates the correction Δ = J* − J_nom from such pairs as a
//!   regularised multi-secant least-squares problem (the many-pair form of Broyden's update,
//!   Eyert 1996), with the pairs of neighbouring grid points pooled by a kernel weight. It works
//!   on Δr − ΔFK_nom, the part of the motion the nominal model did not predict, so the pooled
//!   quantity is the model error, which varies slowly over the grid.
//! * [`SecantCorrected`] is the nominal model plus that linear correction around a grid
//!   point's joints, itself a [`TipModel`], so the paper's inner loop runs on it unchanged.
//! * [`contraction`] evaluates ‖I − J*·L‖₂, the task-space form of the paper's condition
//!   (e_{k+1} = (I − J*·L)·e_k for a linear plant, so it bounds the error's fall per iteration).

use nalgebra::{Matrix3, Vector3, Vector4};

use crate::dls::spectral_norm;
use crate::error::{IlcError, Result};
use crate::jacobian::JacobianMethod;
use crate::kinematic_ilc::{update_grid, update_point, PointUpdate, TipModel, UpdateOptions};
use rayon::prelude::*;

/// The nominal model plus a linear Jacobian correction around `anchor`:
/// FK(q) = FK_nom(q) + Δ·(q − anchor)₁..₃, so J(q) = J_nom(q) + Δ.
#[derive(Debug, Clone, Copy)]
pub struct SecantCorrected<'a, M: ?Sized> {
    /// The nominal model.
    pub base: &'a M,
    /// The joints the correction is taken about (usually the grid point's current joints).
    pub anchor: Vector4<f64>,
    /// Δ = J_learned − J_nom (3×3, columns mm/rad, mm/rad, mm/mm).
    pub delta: Matrix3<f64>,
}

impl<M: TipModel + ?Sized> SecantCorrected<'_, M> {
    fn offset(&self, q: &Vector4<f64>) -> Vector3<f64> {
        let d = Vector3::new(
            q[0] - self.anchor[0],
            q[1] - self.anchor[1],
            q[2] - self.anchor[2],
        );
        self.delta * d
    }
}

impl<M: TipModel + ?Sized> TipModel for SecantCorrected<'_, M> {
    fn tip(&self, q: &Vector4<f64>) -> Result<Vector3<f64>> {
        Ok(self.base.tip(q)? + self.offset(q))
    }
    fn analytic_jacobian3(&self, q: &Vector4<f64>) -> Result<Matrix3<f64>> {
        Ok(self.base.analytic_jacobian3(q)? + self.delta)
    }
    fn jacobian3(&self, q: &Vector4<f64>, method: &JacobianMethod) -> Result<Matrix3<f64>> {
        Ok(self.base.jacobian3(q, method)? + self.delta)
    }
}

/// [`crate::kinematic_ilc::update_grid`] with a learned correction per grid point: point `i`
/// runs the paper's inner loop on [`SecantCorrected`] about its own joints `q[i]` with
/// `delta[i]`; without corrections, on the nominal model.
///
/// # Errors
/// [`IlcError::Shape`] naming `correction` if it has not one matrix per point; otherwise as
/// [`update_grid`].
pub fn update_grid_corrected<M: TipModel + Sync + ?Sized>(
    model: &M,
    q: &[Vector4<f64>],
    error_mm: &[Vector3<f64>],
    correction: Option<&[Matrix3<f64>]>,
    options: &UpdateOptions,
) -> Result<Vec<PointUpdate>> {
    let Some(delta) = correction else {
        return update_grid(model, q, error_mm, options);
    };
    if delta.len() != q.len() || error_mm.len() != q.len() {
        let (name, got) = if delta.len() != q.len() {
            ("correction", delta.len())
        } else {
            ("error_mm", error_mm.len())
        };
        return Err(IlcError::Shape {
            name,
            expected: format!("{} rows, one per row of q", q.len()),
            got: format!("{got} rows"),
        });
    }
    options.validate()?;
    (0..q.len())
        .into_par_iter()
        .map(|i| {
            let local = SecantCorrected {
                base: model,
                anchor: q[i],
                delta: delta[i],
            };
            update_point(&local, &q[i], &error_mm[i], options)
        })
        .collect()
}

/// One secant pair: the applied joint change and the unpredicted part of the tip motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SecantPair {
    /// Δq over q1..q3 (rad, rad, mm) applied between two measurements.
    pub dq: Vector3<f64>,
    /// Δr_measured − (FK_nom(q_new) − FK_nom(q_old)) (mm).
    pub residual_mm: Vector3<f64>,
}

/// Estimates Δ = J* − J_nom from weighted secant pairs.
///
/// Minimises Σ_p w_p (‖Δ·Δq_p − ρ_p‖² + c‖Δ·S⁻¹‖²_F) + μ‖Δ·S⁻¹‖²_F over Δ, where
/// S = diag(`scale`) makes the joint units comparable (mm of tip motion per unit of each joint:
/// the column norms of J_nom), μ (`regularization_mm2`, mm²) is the measurement variance over
/// the prior variance of a relative Jacobian error, and c (`excitation_floor_mm2`, mm²) is a
/// ridge that every pair carries: a direction is learned only where the pairs' RMS tip motion
/// exceeds √c. That floor matters in closed loop: a step commanded by a noisy error carries that
/// noise, which reappears in the measured motion, so steps at the noise floor would teach a
/// biased Jacobian however many are pooled. Directions the pairs never excited stay at Δ = 0
/// (the nominal model). With one pair and μ, c → 0 this is Broyden's "good" update in the
/// scaled metric.
///
/// # Errors
/// [`IlcError::Shape`] if `weights` and `pairs` differ in length; [`IlcError::Value`] for
/// negative or non-finite weights, a non-positive scale or μ, or non-finite pairs.
pub fn fit_jacobian_correction(
    pairs: &[SecantPair],
    weights: &[f64],
    scale: &Vector3<f64>,
    regularization_mm2: f64,
    excitation_floor_mm2: f64,
) -> Result<Matrix3<f64>> {
    if pairs.len() != weights.len() {
        return Err(IlcError::Shape {
            name: "weights",
            expected: format!("{} weights, one per secant pair", pairs.len()),
            got: format!("{}", weights.len()),
        });
    }
    if !(regularization_mm2.is_finite() && regularization_mm2 > 0.0) {
        return Err(IlcError::Value {
            name: "regularization_mm2",
            reason: format!("expected a finite value > 0, got {regularization_mm2}"),
        });
    }
    if !(excitation_floor_mm2.is_finite() && excitation_floor_mm2 >= 0.0) {
        return Err(IlcError::Value {
            name: "excitation_floor_mm2",
            reason: format!("expected a finite value >= 0, got {excitation_floor_mm2}"),
        });
    }
    if !scale.iter().all(|s| s.is_finite() && *s > 0.0) {
        return Err(IlcError::Value {
            name: "scale",
            reason: format!(
                "expected three finite values > 0, got {:?}",
                scale.as_slice()
            ),
        });
    }
    let mut a = Matrix3::zeros(); // Σ w ρ q̃ᵀ
    let mut b = Matrix3::identity() * regularization_mm2; // μI + Σ w q̃ q̃ᵀ
    for (p, &w) in pairs.iter().zip(weights) {
        if !(w.is_finite() && w >= 0.0) {
            return Err(IlcError::Value {
                name: "weights",
                reason: format!("expected finite weights >= 0, got {w}"),
            });
        }
        if !(p
            .dq
            .iter()
            .chain(p.residual_mm.iter())
            .all(|v| v.is_finite()))
        {
            return Err(IlcError::Value {
                name: "pairs",
                reason: "a secant pair holds NaN or infinity".into(),
            });
        }
        if w == 0.0 {
            continue;
        }
        let qs = p.dq.component_mul(scale);
        a += p.residual_mm * qs.transpose() * w;
        b += (qs * qs.transpose() + Matrix3::identity() * excitation_floor_mm2) * w;
    }
    // b is symmetric positive definite (μ > 0), so Cholesky always succeeds in exact arithmetic.
    let chol = b.cholesky().ok_or(IlcError::Numerical {
        what: "the multi-secant normal equations",
        reason: "not positive definite; raise regularization_mm2".into(),
    })?;
    // Δ̃ = A B⁻¹ (B symmetric): solve B Δ̃ᵀ = Aᵀ.
    let delta_scaled = chol.solve(&a.transpose()).transpose();
    // Δ = Δ̃ S: the scaled unknowns act on S·Δq.
    Ok(delta_scaled * Matrix3::from_diagonal(scale))
}

/// [`fit_jacobian_correction`] at each of `points` grid points, in parallel: `weights` holds
/// one row of a weight per pair for each point (row-major, `points · pairs.len()` values).
///
/// # Errors
/// [`IlcError::Shape`] naming `weights` if it holds another count; otherwise the first grid
/// point's error.
pub fn fit_jacobian_corrections(
    points: usize,
    pairs: &[SecantPair],
    weights: &[f64],
    scale: &Vector3<f64>,
    regularization_mm2: f64,
    excitation_floor_mm2: f64,
) -> Result<Vec<Matrix3<f64>>> {
    let p = pairs.len();
    if weights.len() != points * p {
        return Err(IlcError::Shape {
            name: "weights",
            expected: format!("{points} rows of {p} weights, one per secant pair"),
            got: format!("{} weights", weights.len()),
        });
    }
    (0..points)
        .into_par_iter()
        .map(|g| {
            let w = &weights[g * p..(g + 1) * p];
            fit_jacobian_correction(pairs, w, scale, regularization_mm2, excitation_floor_mm2)
        })
        .collect()
}

/// ‖I − J*·L‖₂: the convergence condition of the kinematic ILC (< 1 converges).
///
/// `j_star` is the true (or estimated) Jacobian over q1..q3 and `gain` the linearised learning
/// gain L = α·J⁺ (joint change per mm of error).
///
/// # Errors
/// [`IlcError::Value`] for non-finite matrices.
pub fn contraction(j_star: &Matrix3<f64>, gain: &Matrix3<f64>) -> Result<f64> {
    spectral_norm(&(Matrix3::identity() - j_star * gain))
}
