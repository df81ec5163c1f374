//! The kinematic ILC update over q1..q3 (paper, "Compensating Kinematic Errors" and "Kinematic
//! Loop Implementation").
//!
//! At grid point g with joints q and measured tip error e = r* − r (mm, robot frame) the paper
//! corrects the first three joints by
//!
//! δq = α · L · e,   L = J_nom⁻¹(q),   q ← q + δq            (Eqs. "δq = L·e", "δq = α·J⁻¹·e")
//!
//! with J_nom the Jacobian of the *nominal* kinematics over q1..q3 (central differences in the
//! paper, analytic as an option) and α ∈ (0, 1]. The paper does not apply one linear step: it
//! "performs multiple iterations of this loop using the nominal forward kinematics as feedback,
//! until the error converges", and then applies the result to the robot once. That inner loop is
//! a Newton solve on the nominal model,
//!
//! find q' (q4' = q4) with FK_nom(q') = FK_nom(q) + α·e,
//!
//! whose first step is exactly α·J⁻¹·e. [`update_point`] does it with a damped least-squares
//! inverse ([`crate::dls`]) and step halving, so it is safe near singular poses; one inner
//! iteration gives the paper's linear update. The model is anything implementing [`TipModel`].

use nalgebra::{Matrix3, Vector3, Vector4};
use rayon::prelude::*;

use crate::chain::Chain;
use crate::dls::{dls_inverse, DlsOptions};
use crate::error::{IlcError, Result};
use crate::jacobian::{JacobianMethod, Step, CBRT_EPS};

/// A forward model of the needle tip: the nominal kinematics the learning gain comes from.
///
/// Joints are (q1 yaw rad, q2 pitch rad, q3 insertion mm, q4 roll rad); the tip is in mm in
/// the robot frame. Implement [`TipModel::tip`]; the analytic Jacobian is optional.
pub trait TipModel {
    /// Tip position FK(q) (mm).
    fn tip(&self, q: &Vector4<f64>) -> Result<Vector3<f64>>;

    /// ∂FK/∂(q1, q2, q3), columns in mm/rad, mm/rad, mm/mm. The default says it is unsupported.
    fn analytic_jacobian3(&self, _q: &Vector4<f64>) -> Result<Matrix3<f64>> {
        Err(IlcError::Unsupported {
            what: "an analytic Jacobian",
            way_out: "use method=\"central\"",
        })
    }

    /// The Jacobian over q1..q3 by the chosen method.
    /// `Central` is the paper's central difference (`Step::Auto`: ∛ε·max(1, |qᵢ|) ≈ 6e-6 in
    /// the joint's unit, balancing truncation against rounding; see [`crate::jacobian`]).
    fn jacobian3(&self, q: &Vector4<f64>, method: &JacobianMethod) -> Result<Matrix3<f64>> {
        match method {
            JacobianMethod::Analytic => self.analytic_jacobian3(q),
            JacobianMethod::Central(step) => central_jacobian3(self, q, step),
        }
    }
}

/// The IRISS chain of the kinematics area (4 joints: q1, q2, q3, q4) is a tip model.
impl TipModel for Chain {
    fn tip(&self, q: &Vector4<f64>) -> Result<Vector3<f64>> {
        Chain::tip(self, q.as_slice())
    }
    fn analytic_jacobian3(&self, q: &Vector4<f64>) -> Result<Matrix3<f64>> {
        self.jacobian3(q, &JacobianMethod::Analytic)
    }
    fn jacobian3(&self, q: &Vector4<f64>, method: &JacobianMethod) -> Result<Matrix3<f64>> {
        let j = self.jacobian(q.as_slice(), method)?;
        if j.ncols() < 3 {
            return Err(IlcError::Shape {
                name: "robot",
                expected: "a chain of 4 joints (q1 yaw, q2 pitch, q3 insertion, q4 roll)".into(),
                got: format!("{} joints", j.ncols()),
            });
        }
        Ok(j.fixed_columns::<3>(0).into_owned())
    }
}

impl<T: TipModel + ?Sized> TipModel for &T {
    fn tip(&self, q: &Vector4<f64>) -> Result<Vector3<f64>> {
        (**self).tip(q)
    }
    fn analytic_jacobian3(&self, q: &Vector4<f64>) -> Result<Matrix3<f64>> {
        (**self).analytic_jacobian3(q)
    }
    fn jacobian3(&self, q: &Vector4<f64>, method: &JacobianMethod) -> Result<Matrix3<f64>> {
        (**self).jacobian3(q, method)
    }
}

/// The paper's central-difference Jacobian over q1..q3 of any [`TipModel`]:
/// ∂FK/∂qᵢ ≈ (FK(q+Δqᵢ) − FK(q−Δqᵢ)) / 2Δqᵢ, divided by the difference actually represented.
///
/// # Errors
/// [`IlcError::Value`] for a step that is not finite and positive, [`IlcError::Shape`] for a
/// per-joint step with fewer than 3 values; the model's own errors.
pub fn central_jacobian3<M: TipModel + ?Sized>(
    model: &M,
    q: &Vector4<f64>,
    step: &Step,
) -> Result<Matrix3<f64>> {
    let mut j = Matrix3::zeros();
    for i in 0..3 {
        let h = match step {
            Step::Auto => CBRT_EPS * q[i].abs().max(1.0),
            Step::Uniform(h) => *h,
            Step::PerJoint(v) => *v.get(i).ok_or_else(|| IlcError::Shape {
                name: "step",
                expected: "at least 3 per-joint steps (q1, q2, q3)".into(),
                got: format!("{} steps", v.len()),
            })?,
        };
        if !(h.is_finite() && h > 0.0) {
            return Err(IlcError::Value {
                name: "step",
                reason: format!("expected a finite step > 0, got {h}"),
            });
        }
        let (mut qp, mut qm) = (*q, *q);
        qp[i] += h;
        qm[i] -= h;
        let col = (model.tip(&qp)? - model.tip(&qm)?) / (qp[i] - qm[i]);
        j.set_column(i, &col);
    }
    Ok(j)
}

/// Settings of one kinematic ILC update.
#[derive(Debug, Clone, PartialEq)]
pub struct UpdateOptions {
    /// α, the paper's scaling of the learning gain; (0, 1] is the paper's range, values in
    /// (1, 2) can still converge, ≥ 2 cannot even on an exact model (|1 − α| ≥ 1).
    pub learning_gain: f64,
    /// How J_nom is obtained (the paper: central differences).
    pub method: JacobianMethod,
    /// Damped least-squares inverse near singular poses.
    pub dls: DlsOptions,
    /// Inner loop stops when ‖FK_nom(q') − target‖ ≤ this (mm; default 1e-9 mm = 1 pm).
    pub tolerance_mm: f64,
    /// Largest number of inner Newton steps (default 50); 1 gives the linear δq = α·L·e.
    pub max_inner_iterations: usize,
}

impl Default for UpdateOptions {
    fn default() -> Self {
        Self {
            learning_gain: 1.0,
            method: JacobianMethod::Central(Step::Auto),
            dls: DlsOptions::default(),
            tolerance_mm: 1e-9,
            max_inner_iterations: 50,
        }
    }
}

impl UpdateOptions {
    /// Checks every field; errors name the field.
    pub fn validate(&self) -> Result<()> {
        self.dls.validate()?;
        if !(self.learning_gain.is_finite() && self.learning_gain > 0.0) {
            return Err(IlcError::Value {
                name: "learning_gain",
                reason: format!("expected a finite gain > 0, got {}", self.learning_gain),
            });
        }
        if !(self.tolerance_mm.is_finite() && self.tolerance_mm > 0.0) {
            return Err(IlcError::Value {
                name: "tolerance_mm",
                reason: format!("expected a finite tolerance > 0, got {}", self.tolerance_mm),
            });
        }
        if self.max_inner_iterations == 0 {
            return Err(IlcError::Value {
                name: "max_inner_iterations",
                reason: "expected at least 1".into(),
            });
        }
        Ok(())
    }
}

/// The outcome of one update at one grid point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointUpdate {
    /// The joints for the next ILC iteration (q4 unchanged).
    pub q: Vector4<f64>,
    /// δq over q1..q3 (rad, rad, mm): `q − q_before`.
    pub dq: Vector3<f64>,
    /// The linearised learning gain L = α·J⁺(q) at the starting joints (3×3); δq ≈ L·e.
    pub gain: Matrix3<f64>,
    /// Condition number of J_nom at the starting joints.
    pub condition: f64,
    /// Largest DLS damping used in the inner loop (0: never damped).
    pub damping: f64,
    /// Inner Newton steps taken.
    pub inner_iterations: usize,
    /// ‖FK_nom(q') − (FK_nom(q) + α·e)‖ at the end (mm).
    pub residual_mm: f64,
    /// Whether the residual reached `tolerance_mm`.
    pub converged: bool,
}

fn check_finite3(name: &'static str, v: &Vector3<f64>) -> Result<()> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(IlcError::Value {
            name,
            reason: format!("expected finite values, got {:?}", v.as_slice()),
        })
    }
}

/// One kinematic ILC update at one grid point: the paper's inner loop on the nominal model.
///
/// `error_mm` is e = r* − r_measured. Returns the new joints and how they were found.
///
/// # Errors
/// [`IlcError::Value`] for invalid options or non-finite inputs; [`IlcError::Numerical`] if the
/// Jacobian is singular and damping is off; the model's own errors.
///
/// ```
/// use ilc_core::kinematic_ilc::{update_point, TipModel, UpdateOptions};
/// use ilc_core::error::Result;
/// use nalgebra::{Matrix3, Vector3, Vector4};
/// struct Linear(Matrix3<f64>);
/// impl TipModel for Linear {
///     fn tip(&self, q: &Vector4<f64>) -> Result<Vector3<f64>> { Ok(self.0 * q.xyz()) }
/// }
/// let model = Linear(Matrix3::new(10.0, 1.0, 0.0, 0.0, 10.0, 0.5, 0.2, 0.0, 1.0));
/// let q = Vector4::new(0.1, -0.2, 3.0, 0.5);
/// let e = Vector3::new(0.3, -0.2, 0.1);
/// let up = update_point(&model, &q, &e, &UpdateOptions::default()).unwrap();
/// assert!((model.tip(&up.q).unwrap() - (model.tip(&q).unwrap() + e)).norm() < 1e-9);
/// assert_eq!(up.q[3], q[3]);
/// ```
pub fn update_point<M: TipModel + ?Sized>(
    model: &M,
    q: &Vector4<f64>,
    error_mm: &Vector3<f64>,
    options: &UpdateOptions,
) -> Result<PointUpdate> {
    options.validate()?;
    if !q.iter().all(|x| x.is_finite()) {
        return Err(IlcError::Value {
            name: "q",
            reason: format!("expected finite joint values, got {:?}", q.as_slice()),
        });
    }
    check_finite3("error_mm", error_mm)?;
    let alpha = options.learning_gain;
    let r0 = model.tip(q)?;
    let target = r0 + error_mm * alpha;

    let j0 = model.jacobian3(q, &options.method)?;
    let inv0 = dls_inverse(&j0, &options.dls)?;
    let gain = inv0.inverse * alpha;

    let mut qk = *q;
    let mut res = target - r0;
    let mut res_norm = res.norm();
    let mut damping = 0.0f64;
    let mut iterations = 0;
    while iterations < options.max_inner_iterations && res_norm > options.tolerance_mm {
        let inv = if iterations == 0 {
            inv0
        } else {
            dls_inverse(&model.jacobian3(&qk, &options.method)?, &options.dls)?
        };
        damping = damping.max(inv.damping);
        let step = inv.inverse * res;
        // Step halving keeps the Newton iteration monotone far from the solution.
        let mut t = 1.0;
        let mut accepted = false;
        for _ in 0..30 {
            let mut trial = qk;
            for i in 0..3 {
                trial[i] += t * step[i];
            }
            let r = model.tip(&trial)?;
            let trial_res = target - r;
            let n = trial_res.norm();
            if n.is_finite() && n < res_norm {
                qk = trial;
                res = trial_res;
                res_norm = n;
                accepted = true;
                break;
            }
            t *= 0.5;
        }
        iterations += 1;
        if !accepted {
            break;
        }
    }
    let dq = Vector3::new(qk[0] - q[0], qk[1] - q[1], qk[2] - q[2]);
    Ok(PointUpdate {
        q: qk,
        dq,
        gain,
        condition: inv0.condition,
        damping,
        inner_iterations: iterations,
        residual_mm: res_norm,
        converged: res_norm <= options.tolerance_mm,
    })
}

/// [`update_point`] at every grid point, in parallel; `q` and `error_mm` pair up by index.
///
/// # Errors
/// [`IlcError::Shape`] if the lengths differ; otherwise the first point's error.
pub fn update_grid<M: TipModel + Sync + ?Sized>(
    model: &M,
    q: &[Vector4<f64>],
    error_mm: &[Vector3<f64>],
    options: &UpdateOptions,
) -> Result<Vec<PointUpdate>> {
    if q.len() != error_mm.len() {
        return Err(IlcError::Shape {
            name: "error_mm",
            expected: format!("{} rows, one per row of q", q.len()),
            got: format!("{} rows", error_mm.len()),
        });
    }
    options.validate()?;
    q.par_iter()
        .zip(error_mm.par_iter())
        .map(|(qi, ei)| update_point(model, qi, ei, options))
        .collect()
}
