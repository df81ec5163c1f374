//! Damped least-squares (DLS) inverse of the 3×3 position Jacobian over q1..q3.
//!
//! The kinematic ILC's learning gain is L = α·J⁻¹ (paper, Eq. "δq = α·J⁻¹·e"); the paper notes
//! that "if the Jacobian is poorly conditioned or unknown, an approximate inverse or
//! pseudoinverse can be used". Here the inverse is taken through the SVD J = U Σ Vᵀ:
//!
//! J⁺_λ = V · diag(σᵢ / (σᵢ² + λ²)) · Uᵀ,
//!
//! with λ = 0 (the exact inverse) while the condition number σ_max/σ_min stays below a limit,
//! and the adaptive damping of Maciejewski & Klein beyond it: with ε = σ_max / limit,
//! λ² = λ_max² · (1 − (σ_min/ε)²) for σ_min < ε. Near a singular pose (tip at the remote centre
//! of motion, where yaw and pitch no longer move it) the correction along the lost direction is
//! thus bounded instead of exploding. The condition number is always reported.

use nalgebra::{Matrix3, Vector3};

use crate::error::{IlcError, Result};

/// When and how strongly the inverse is damped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DlsOptions {
    /// Condition number σ_max/σ_min above which damping starts (default 1e4). Must be ≥ 1.
    pub condition_limit: f64,
    /// Largest damping λ_max, in the Jacobian's units (mm per joint unit; default 1e-2).
    /// λ_max = 0 disables damping: the exact inverse everywhere (a singular J is then an error).
    pub max_damping: f64,
}

impl Default for DlsOptions {
    fn default() -> Self {
        Self {
            condition_limit: 1e4,
            max_damping: 1e-2,
        }
    }
}

impl DlsOptions {
    /// Checks the options: a finite limit ≥ 1 and a finite, non-negative damping.
    pub fn validate(&self) -> Result<()> {
        if !(self.condition_limit.is_finite() && self.condition_limit >= 1.0) {
            return Err(IlcError::Value {
                name: "condition_limit",
                reason: format!(
                    "expected a finite number >= 1, got {}",
                    self.condition_limit
                ),
            });
        }
        if !(self.max_damping.is_finite() && self.max_damping >= 0.0) {
            return Err(IlcError::Value {
                name: "damping",
                reason: format!("expected a finite number >= 0, got {}", self.max_damping),
            });
        }
        Ok(())
    }
}

/// A (possibly damped) inverse of a 3×3 Jacobian, with the figures that explain it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DlsInverse {
    /// J⁺_λ (3×3): joint correction per mm of tip error.
    pub inverse: Matrix3<f64>,
    /// Condition number σ_max/σ_min of J (infinite when J is exactly singular).
    pub condition: f64,
    /// The damping λ that was applied (0 when J is well conditioned).
    pub damping: f64,
    /// Singular values of J, falling.
    pub singular_values: Vector3<f64>,
}

/// Damped least-squares inverse of `j` (see the module documentation).
///
/// # Errors
/// [`IlcError::Value`] for a non-finite Jacobian or invalid options, [`IlcError::Numerical`]
/// if the SVD does not converge, or if `j` is exactly singular and `max_damping` is 0.
///
/// ```
/// use ilc_core::dls::{dls_inverse, DlsOptions};
/// use nalgebra::Matrix3;
/// let j = Matrix3::new(2.0, 0.0, 0.0, 0.0, 4.0, 0.0, 0.0, 0.0, 1.0);
/// let inv = dls_inverse(&j, &DlsOptions::default()).unwrap();
/// assert!((inv.inverse * j - Matrix3::identity()).norm() < 1e-12);
/// assert_eq!(inv.damping, 0.0);
/// assert!((inv.condition - 4.0).abs() < 1e-12);
/// ```
pub fn dls_inverse(j: &Matrix3<f64>, options: &DlsOptions) -> Result<DlsInverse> {
    options.validate()?;
    if !j.iter().all(|v| v.is_finite()) {
        return Err(IlcError::Value {
            name: "jacobian",
            reason: "contains NaN or infinity; check the joint values and the model".into(),
        });
    }
    let svd = nalgebra::linalg::SVD::try_new(*j, true, true, f64::EPSILON, 200).ok_or(
        IlcError::Numerical {
            what: "SVD of the nominal Jacobian",
            reason: "did not converge in 200 sweeps; check the model for extreme values".into(),
        },
    )?;
    let (u, v_t) = match (svd.u, svd.v_t) {
        (Some(u), Some(v_t)) => (u, v_t),
        _ => {
            return Err(IlcError::Numerical {
                what: "SVD of the nominal Jacobian",
                reason: "singular vectors were not computed".into(),
            })
        }
    };
    // nalgebra does not promise an order: sort the singular values (and vectors) falling.
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| svd.singular_values[b].total_cmp(&svd.singular_values[a]));
    let s = Vector3::from_fn(|i, _| svd.singular_values[order[i]]);
    let (s_max, s_min) = (s[0], s[2]);
    let condition = if s_min > 0.0 {
        s_max / s_min
    } else {
        f64::INFINITY
    };
    let eps = s_max / options.condition_limit;
    let damping = if s_min < eps && eps > 0.0 {
        options.max_damping * (1.0 - (s_min / eps).powi(2)).max(0.0).sqrt()
    } else {
        0.0
    };
    if s_min <= 0.0 && damping == 0.0 {
        return Err(IlcError::Numerical {
            what: "inverse of the nominal Jacobian",
            reason: format!(
                "the Jacobian is singular (singular values {:.3e}, {:.3e}, {:.3e}); \
                 set a damping > 0 or move away from the singular pose",
                s[0], s[1], s[2]
            ),
        });
    }
    let lam2 = damping * damping;
    let mut inverse = Matrix3::zeros();
    for (k, &idx) in order.iter().enumerate() {
        let sigma = s[k];
        let gain = if sigma == 0.0 && lam2 == 0.0 {
            0.0
        } else {
            sigma / (sigma * sigma + lam2)
        };
        inverse += v_t.row(idx).transpose() * u.column(idx).transpose() * gain;
    }
    Ok(DlsInverse {
        inverse,
        condition,
        damping,
        singular_values: s,
    })
}

/// Spectral norm ‖A‖₂ (largest singular value) of a 3×3 matrix; used for the convergence
/// condition ‖I − J*·L‖ < 1.
///
/// # Errors
/// [`IlcError::Value`] for a non-finite matrix.
pub fn spectral_norm(a: &Matrix3<f64>) -> Result<f64> {
    if !a.iter().all(|v| v.is_finite()) {
        return Err(IlcError::Value {
            name: "matrix",
            reason: "contains NaN or infinity".into(),
        });
    }
    let s = a.singular_values();
    Ok(s.iter().copied().fold(0.0, f64::max))
}
