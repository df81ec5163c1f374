//! Robust identification: the error model fitted to every accepted scan.
//!
//! θ minimises, in units of each parameter's typical size σᵢ (z = θ/σ),
//!
//! Σₖ ρ(uₖ) + ½ |z|² / λ²,   uₖ = |diag(1/s) (mₖ − m(qₖ, τₖ; θ))|
//!
//! with ρ the Huber or Cauchy loss of the scan's whitened residual norm (a whole scan is an
//! outlier or not), s the per-axis noise, estimated robustly from the residuals (1.4826 · median
//! absolute residual) at every iteration, and a weak Gaussian prior of width λ typical sizes.
//! The prior matters only where the scans say nothing: it keeps combinations the grid cannot
//! separate (the module docs of [`crate::identify`]) at the nominal model instead of letting
//! them wander, and gives them an honest, large uncertainty. The solver is Levenberg-Marquardt
//! on the iteratively reweighted normal equations (p ≤ 26, so the p × p normal matrix is formed
//! by accumulating 3 × p blocks, never the 3n × p Jacobian), warm-started at the nominal model.
//!
//! At the solution the covariance is `(JᵀWJ + I/λ²)⁻¹` (W the robust weights over the noise
//! variance; the noise re-estimated with the degrees of freedom the fit used), and the
//! identifiability is read from the singular values of the whitened data Jacobian W^½J: a
//! singular value below 1 is a combination of parameters the scans resolve no better than one
//! typical error.

use nalgebra::{DMatrix, DVector, Matrix3xX, Vector3};

use crate::error::{IlcError, Result};
use crate::identify::covariance::finish;
use crate::identify::loss::Loss;
use crate::identify::model::Sample;
use crate::identify::params::ErrorModel;
use crate::iriss::IrissErrors;

/// Settings of [`identify`].
#[derive(Debug, Clone, PartialEq)]
pub struct IdentifyOptions {
    /// The robust loss (default Huber 2.8).
    pub loss: Loss,
    /// Width λ of the prior, in typical sizes (default 3: a set-up within three times the
    /// typical spread of real ones; the scans decide wherever they can).
    pub prior_scale: f64,
    /// Largest number of Levenberg-Marquardt iterations (default 50).
    pub max_iterations: usize,
    /// Stop when a step moves θ by less than this many typical sizes (default 1e-7).
    pub tolerance: f64,
    /// One noise level per robot axis (default) or one for all three.
    pub per_axis_noise: bool,
    /// Smallest noise level assumed (mm; default 1e-6): keeps exact data finite.
    pub min_noise_mm: f64,
    /// Where to start (θ, the model's units); default the nominal model θ = 0.
    pub start: Option<Vec<f64>>,
}

impl Default for IdentifyOptions {
    fn default() -> Self {
        Self {
            loss: Loss::Huber(super::loss::HUBER_K),
            prior_scale: 3.0,
            max_iterations: 50,
            tolerance: 1e-7,
            per_axis_noise: true,
            min_noise_mm: 1e-6,
            start: None,
        }
    }
}

impl IdentifyOptions {
    fn check(&self, model: &ErrorModel) -> Result<()> {
        self.loss.check()?;
        let positive = |name: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(IlcError::Value {
                    name,
                    reason: format!("expected a finite number > 0, got {v}"),
                })
            }
        };
        positive("prior_scale", self.prior_scale)?;
        positive("tolerance", self.tolerance)?;
        positive("min_noise_mm", self.min_noise_mm)?;
        if self.max_iterations == 0 {
            return Err(IlcError::Value {
                name: "max_iterations",
                reason: "expected at least 1".into(),
            });
        }
        if let Some(s) = &self.start {
            model.check_theta(s)?;
        }
        Ok(())
    }
}

/// What [`identify`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct Identification {
    /// The model that was fitted.
    pub model: ErrorModel,
    /// The estimate θ̂ (the parameters' own units).
    pub theta: Vec<f64>,
    /// Covariance of θ̂ (p × p, the parameters' units).
    pub covariance: DMatrix<f64>,
    /// Information of the scans alone in typical-size units, `(W^½ J S)ᵀ (W^½ J S)` (p × p).
    pub information: DMatrix<f64>,
    /// Residuals measured − model (mm), one per scan.
    pub residuals_mm: Vec<Vector3<f64>>,
    /// Robust weight of each scan (1: fully used).
    pub weights: Vec<f64>,
    /// Noise per robot axis (mm), from the weighted residuals and the fit's degrees of freedom.
    pub noise_mm: Vector3<f64>,
    /// Singular values of the whitened data Jacobian W^½ J S (falling).
    pub singular_values: Vec<f64>,
    /// The matching right singular vectors, columns of p × p (in typical-size units).
    pub directions: DMatrix<f64>,
    /// Degrees of freedom the scans determine, tr(JᵀWJ · Cov) in typical units.
    pub effective_params: f64,
    /// Levenberg-Marquardt iterations taken.
    pub iterations: usize,
    /// Whether the step fell below the tolerance.
    pub converged: bool,
    /// Final value of the robust cost.
    pub cost: f64,
}

impl Identification {
    /// Standard deviation of each parameter (its unit).
    pub fn std(&self) -> Vec<f64> {
        (0..self.theta.len())
            .map(|i| self.covariance[(i, i)].max(0.0).sqrt())
            .collect()
    }

    /// The identified kinematic errors.
    pub fn errors(&self) -> Result<IrissErrors> {
        self.model.errors(&self.theta)
    }
}

/// Per-axis (or pooled) robust noise from residuals: 1.4826 · median |r| (per axis), or the
/// median norm over 1.5382 (the median of a 3-D standard normal's norm) when pooled.
pub(crate) fn robust_noise(res: &[Vector3<f64>], per_axis: bool, floor: f64) -> Vector3<f64> {
    let median = |mut v: Vec<f64>| -> f64 {
        v.sort_by(f64::total_cmp);
        let n = v.len();
        if n == 0 {
            0.0
        } else if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        }
    };
    if per_axis {
        Vector3::from_fn(|a, _| {
            (1.4826 * median(res.iter().map(|r| r[a].abs()).collect())).max(floor)
        })
    } else {
        let s = (median(res.iter().map(|r| r.norm()).collect()) / 1.5382).max(floor);
        Vector3::repeat(s)
    }
}

/// The robust noise per axis (scaled by `inflate`) and the loss's weight of each scan.
pub(crate) fn robust_weights(
    step: &Step,
    options: &IdentifyOptions,
    inflate: f64,
) -> (Vector3<f64>, Vec<f64>) {
    let noise = robust_noise(
        &step.residuals,
        options.per_axis_noise,
        options.min_noise_mm,
    ) * inflate;
    let weights = step
        .residuals
        .iter()
        .map(|r| options.loss.weight(r.component_div(&noise).norm()))
        .collect();
    (noise, weights)
}

pub(crate) struct Step {
    pub(crate) residuals: Vec<Vector3<f64>>,
    pub(crate) jacobians: Vec<Matrix3xX<f64>>,
}

pub(crate) fn evaluate(
    model: &ErrorModel,
    theta: &[f64],
    samples: &[Sample],
    jac: bool,
) -> Result<Step> {
    let q: Vec<_> = samples.iter().map(|s| s.q).collect();
    let t: Vec<_> = samples.iter().map(|s| s.time).collect();
    let pred = model.predict(theta, &q, &t)?;
    let residuals = samples
        .iter()
        .zip(&pred)
        .map(|(s, p)| s.tip_mm - p)
        .collect();
    let jacobians = if jac {
        model.measurement_jacobians(theta, &q, &t)?
    } else {
        Vec::new()
    };
    Ok(Step {
        residuals,
        jacobians,
    })
}

pub(crate) fn cost(
    loss: &Loss,
    res: &[Vector3<f64>],
    noise: &Vector3<f64>,
    z: &DVector<f64>,
    lambda: f64,
) -> f64 {
    res.iter()
        .map(|r| loss.rho(r.component_div(noise).norm()))
        .sum::<f64>()
        + 0.5 * z.norm_squared() / (lambda * lambda)
}

/// `Σ w JᵀWJ` and `Σ w JᵀW r` in typical-size units (J's columns scaled by σ).
pub(crate) fn normal_equations(
    step: &Step,
    weights: &[f64],
    noise: &Vector3<f64>,
    typical: &DVector<f64>,
) -> (DMatrix<f64>, DVector<f64>) {
    let p = typical.len();
    let mut h = DMatrix::zeros(p, p);
    let mut g = DVector::zeros(p);
    for ((j, r), &w) in step.jacobians.iter().zip(&step.residuals).zip(weights) {
        let mut js = j.clone();
        for c in 0..p {
            let mut col = js.column_mut(c);
            col *= typical[c];
            for a in 0..3 {
                col[a] /= noise[a];
            }
        }
        let rs = r.component_div(noise);
        h += (js.transpose() * &js) * w;
        g += (js.transpose() * rs) * w;
    }
    (h, g)
}

/// The inverse of a symmetric positive (semi-)definite matrix. A matrix that rounding has
/// made slightly indefinite (a very weak prior over combinations the scans cannot see) gets a
/// jitter of 1e-12 × its largest diagonal, then 1e-9.
pub(crate) fn spd_inverse(what: &'static str, m: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    if let Some(c) = m.clone().cholesky() {
        return Ok(c.inverse());
    }
    let scale = m.diagonal().amax();
    for jitter in [1e-12, 1e-9] {
        let mut j = m.clone();
        for i in 0..j.nrows() {
            j[(i, i)] += jitter * scale;
        }
        if let Some(c) = j.cholesky() {
            return Ok(c.inverse());
        }
    }
    Err(IlcError::Numerical {
        what,
        reason: "the normal matrix is not positive definite (non-finite scans?)".into(),
    })
}

/// Fits the error model to the scans (module docs).
///
/// # Errors
/// [`IlcError::Shape`] without scans; [`IlcError::Value`] for non-finite scans or invalid
/// options; [`IlcError::Numerical`] if the normal equations break down.
pub fn identify(
    model: &ErrorModel,
    samples: &[Sample],
    options: &IdentifyOptions,
) -> Result<Identification> {
    options.check(model)?;
    if samples.is_empty() {
        return Err(IlcError::Shape {
            name: "samples",
            expected: "at least one scan".into(),
            got: "none".into(),
        });
    }
    if samples
        .iter()
        .any(|s| !s.tip_mm.iter().all(|v| v.is_finite()))
    {
        return Err(IlcError::Value {
            name: "tips_mm",
            reason: "expected finite measured tips".into(),
        });
    }
    let params = model.params();
    let p = params.len();
    let typical = DVector::from_iterator(p, params.iter().map(|i| i.typical));
    let lambda = options.prior_scale;
    let prior = DMatrix::identity(p, p) / (lambda * lambda);
    let mut z = match &options.start {
        Some(s) => DVector::from_iterator(p, s.iter().zip(typical.iter()).map(|(v, t)| v / t)),
        None => DVector::zeros(p),
    };
    let theta_of =
        |z: &DVector<f64>| -> Vec<f64> { z.component_mul(&typical).iter().copied().collect() };
    let mut mu = 1e-3;
    let mut converged = false;
    let mut iterations = 0;
    let mut step = evaluate(model, &theta_of(&z), samples, true)?;
    // The fit shrinks the residuals by the degrees of freedom it uses: the robust noise is
    // scaled back by sqrt(3n / (3n - p_eff)), p_eff from the previous iteration.
    let n_eq = 3.0 * samples.len() as f64;
    let mut inflate = 1.0;
    while iterations < options.max_iterations {
        iterations += 1;
        let (noise, weights) = robust_weights(&step, options, inflate);
        let (h_data, g) = normal_equations(&step, &weights, &noise, &typical);
        let h = &h_data + &prior;
        let p_eff = (&h_data * spd_inverse("normal equations of the identification", &h)?).trace();
        inflate = (n_eq / (n_eq - p_eff).max(1.0)).sqrt();
        let g = g - &z / (lambda * lambda);
        let c0 = cost(&options.loss, &step.residuals, &noise, &z, lambda);
        let trial = |z_try: &DVector<f64>| -> Result<f64> {
            let t = evaluate(model, &theta_of(z_try), samples, false)?;
            Ok(cost(&options.loss, &t.residuals, &noise, z_try, lambda))
        };
        let Some((new_z, moved)) = lm_step(&h, &g, &z, c0, &mut mu, trial)? else {
            converged = true; // no step lowers the cost: a minimum to working precision
            break;
        };
        z = new_z;
        step = evaluate(model, &theta_of(&z), samples, true)?;
        if moved < options.tolerance {
            converged = true;
            break;
        }
    }
    finish(
        model, options, &typical, &z, step, inflate, iterations, converged,
    )
}

/// One Levenberg-Marquardt step from `z`: solve `(H + μ diag H) δ = g`, accept the first δ
/// that does not raise the cost (`cost_of`), raising μ fourfold after each refusal and
/// lowering it threefold on success. Returns the new point and how far it moved (0 for a
/// step that lowers the cost by less than 1e-12 of itself: converged as well), or None if
/// twelve tries all raise the cost.
pub(super) fn lm_step(
    h: &DMatrix<f64>,
    g: &DVector<f64>,
    z: &DVector<f64>,
    c0: f64,
    mu: &mut f64,
    cost_of: impl Fn(&DVector<f64>) -> Result<f64>,
) -> Result<Option<(DVector<f64>, f64)>> {
    for _ in 0..12 {
        let mut damped = h.clone();
        for i in 0..h.nrows() {
            damped[(i, i)] += *mu * h[(i, i)];
        }
        let Ok(inverse) = spd_inverse("the Levenberg-Marquardt step", &damped) else {
            *mu *= 4.0;
            continue;
        };
        let delta = inverse * g;
        let trial_z = z + &delta;
        let c1 = cost_of(&trial_z)?;
        if c1 <= c0 {
            let flat = c0 - c1 <= 1e-12 * c0.max(1.0);
            *mu = (*mu / 3.0).max(1e-12);
            return Ok(Some((trial_z, if flat { 0.0 } else { delta.norm() })));
        }
        *mu *= 4.0;
    }
    Ok(None)
}
