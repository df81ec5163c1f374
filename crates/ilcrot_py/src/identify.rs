//! Bindings of the identification area (`ilc_core::identify`): the robust fit of the IRISS
//! error model to scans, the greedy design of the next scans and the predicted table's
//! uncertainty. Arrays are float64, checked once here; the work runs with the GIL released.
//! The Python layer (`ilcrot.kinematic.identify`) adds names, units and friendly checks.
//!
//! Over 400 lines for one reason: `IdentifiedModel` is one class whose getters (one per field
//! of the core's `Identification`) and methods belong together.

use ilc_core::identify::{
    greedy_design, identify, table_uncertainty, whitened_jacobians, Criterion, ErrorModel,
    Identification, IdentifyOptions, Loss, Sample,
};
use ilc_core::IlcError;
use nalgebra::{DMatrix, Vector3, Vector4};
use numpy::{
    PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::ilc_err;
use crate::kinematics::errors_dict;

/// The rows of an (m, N) float64 array as N-vectors, checked for shape and finiteness.
fn rows<const N: usize>(name: &str, a: &PyReadonlyArray2<'_, f64>) -> PyResult<Vec<[f64; N]>> {
    let shape = a.shape();
    if shape[1] != N {
        return Err(PyValueError::new_err(format!(
            "{name}: expected shape (m, {N}), got {shape:?}"
        )));
    }
    let view = a.as_array();
    let mut out = Vec::with_capacity(shape[0]);
    for row in view.rows() {
        let mut r = [0.0; N];
        for (dst, src) in r.iter_mut().zip(row.iter()) {
            if !src.is_finite() {
                return Err(PyValueError::new_err(format!(
                    "{name}: expected finite values, found NaN or infinity"
                )));
            }
            *dst = *src;
        }
        out.push(r);
    }
    Ok(out)
}

fn poses(name: &str, a: &PyReadonlyArray2<'_, f64>) -> PyResult<Vec<Vector4<f64>>> {
    Ok(rows::<4>(name, a)?
        .iter()
        .map(|r| Vector4::from_row_slice(r))
        .collect())
}

fn times(t: Option<PyReadonlyArray1<'_, f64>>, n: usize) -> PyResult<Vec<f64>> {
    match t {
        None => Ok(vec![0.0; n]),
        Some(t) => {
            let v: Vec<f64> = t.as_array().iter().copied().collect();
            if v.len() != n || v.iter().any(|x| !x.is_finite()) {
                return Err(PyValueError::new_err(format!(
                    "time: expected {n} finite values, one per pose, got {}",
                    v.len()
                )));
            }
            Ok(v)
        }
    }
}

fn square(name: &str, a: &PyReadonlyArray2<'_, f64>, p: usize) -> PyResult<DMatrix<f64>> {
    if a.shape() != [p, p] {
        return Err(PyValueError::new_err(format!(
            "{name}: expected shape ({p}, {p}), got {:?}",
            a.shape()
        )));
    }
    let v = a.as_array();
    if v.iter().any(|x| !x.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{name}: expected finite values"
        )));
    }
    Ok(DMatrix::from_fn(p, p, |r, c| v[[r, c]]))
}

fn matrix<'py>(py: Python<'py>, m: &DMatrix<f64>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let v: Vec<f64> = (0..m.nrows())
        .flat_map(|r| (0..m.ncols()).map(move |c| (r, c)))
        .map(|(r, c)| m[(r, c)])
        .collect();
    PyArray1::from_vec(py, v).reshape([m.nrows(), m.ncols()])
}

fn vectors<'py>(py: Python<'py>, v: &[Vector3<f64>]) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let flat: Vec<f64> = v.iter().flat_map(|x| x.iter().copied()).collect();
    PyArray1::from_vec(py, flat).reshape([v.len(), 3])
}

/// An identified (or nominal) IRISS error model with its uncertainty.
#[pyclass(frozen, name = "IdentifiedModel", module = "ilcrot._core")]
pub struct IdentifiedModel {
    fit: Identification,
    prior_scale: f64,
}

impl IdentifiedModel {
    fn prior_information(&self) -> DMatrix<f64> {
        let p = self.fit.theta.len();
        &self.fit.information + DMatrix::identity(p, p) / (self.prior_scale * self.prior_scale)
    }
}

#[pymethods]
impl IdentifiedModel {
    /// θ̂, (p,), the parameters' own units.
    #[getter]
    fn theta<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.fit.theta.clone())
    }
    /// Parameter names, in θ's order.
    #[getter]
    fn names(&self) -> Vec<&'static str> {
        self.fit.model.params().iter().map(|i| i.name).collect()
    }
    /// Parameter units, in θ's order.
    #[getter]
    fn units(&self) -> Vec<&'static str> {
        self.fit.model.params().iter().map(|i| i.unit).collect()
    }
    /// Typical size of each parameter's error (its unit).
    #[getter]
    fn typical<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(
            py,
            self.fit.model.params().iter().map(|i| i.typical).collect(),
        )
    }
    /// Covariance of θ̂, (p, p).
    #[getter]
    fn covariance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        matrix(py, &self.fit.covariance)
    }
    /// Information of the scans alone, typical-size units, (p, p).
    #[getter]
    fn information<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        matrix(py, &self.fit.information)
    }
    /// Residuals measured − model, (n, 3) mm.
    #[getter]
    fn residuals_mm<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        vectors(py, &self.fit.residuals_mm)
    }
    /// Robust weight of each scan, (n,).
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.fit.weights.clone())
    }
    /// Noise per robot axis, (3,) mm.
    #[getter]
    fn noise_mm<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.fit.noise_mm.iter().copied().collect())
    }
    /// Singular values of the whitened data Jacobian (falling), (p,).
    #[getter]
    fn singular_values<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.fit.singular_values.clone())
    }
    /// Right singular vectors as columns, typical-size units, (p, p).
    #[getter]
    fn directions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        matrix(py, &self.fit.directions)
    }
    /// Degrees of freedom the scans determine.
    #[getter]
    fn effective_params(&self) -> f64 {
        self.fit.effective_params
    }
    /// Levenberg-Marquardt iterations.
    #[getter]
    fn iterations(&self) -> usize {
        self.fit.iterations
    }
    /// Whether the solver converged.
    #[getter]
    fn converged(&self) -> bool {
        self.fit.converged
    }
    /// Final robust cost.
    #[getter]
    fn cost(&self) -> f64 {
        self.fit.cost
    }
    /// Width of the prior in typical sizes.
    #[getter]
    fn prior_scale(&self) -> f64 {
        self.prior_scale
    }
    /// RCM-to-tip distance of the model (mm).
    #[getter]
    fn tip_distance_mm(&self) -> f64 {
        self.fit.model.tip_distance_mm
    }
    /// Whether the registration's rigid error is part of the model.
    #[getter]
    fn registration(&self) -> bool {
        self.fit.model.registration
    }
    /// Whether the registration's drift is part of the model.
    #[getter]
    fn drift(&self) -> bool {
        self.fit.model.drift
    }
    /// The kinematic errors as the dict `KinematicChain.iriss` takes.
    fn errors<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        errors_dict(py, &self.fit.errors().map_err(ilc_err)?)
    }
    /// The model's measurements of poses `q` (m, 4) at `time` (m,): (m, 3) mm.
    #[pyo3(signature = (q, time=None))]
    fn predict<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray2<'py, f64>,
        time: Option<PyReadonlyArray1<'py, f64>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let qs = poses("q", &q)?;
        let t = times(time, qs.len())?;
        let out = py
            .detach(|| self.fit.model.predict(&self.fit.theta, &qs, &t))
            .map_err(ilc_err)?;
        vectors(py, &out)
    }
    /// Covariance of the true tip error of each table point `q_table` (m, 4) that holds the tip
    /// of its reference pose `q_ref` (m, 4): (covariance (m, 3, 3) mm², expected mean square
    /// mm², its variance mm⁴, the table weight A (p, p)).
    #[allow(clippy::type_complexity)]
    fn table_uncertainty<'py>(
        &self,
        py: Python<'py>,
        q_table: PyReadonlyArray2<'py, f64>,
        q_ref: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<(
        Bound<'py, PyArray3<f64>>,
        f64,
        f64,
        Bound<'py, PyArray2<f64>>,
    )> {
        let qt = poses("q_table", &q_table)?;
        let qr = poses("q_ref", &q_ref)?;
        let u = py
            .detach(|| {
                table_uncertainty(
                    &self.fit.model,
                    &self.fit.theta,
                    &self.fit.covariance,
                    &qt,
                    &qr,
                )
            })
            .map_err(ilc_err)?;
        let flat: Vec<f64> = u
            .covariance
            .iter()
            .flat_map(|c| (0..3).flat_map(move |r| (0..3).map(move |k| c[(r, k)])))
            .collect();
        let cov = PyArray1::from_vec(py, flat).reshape([qt.len(), 3, 3])?;
        Ok((
            cov,
            u.mean_square_mm2,
            u.mean_square_var_mm4,
            matrix(py, &u.weight)?,
        ))
    }
    /// Greedy choice of `k` scans among `candidates` (m, 4) at `time` (m,): criterion
    /// "d_optimal" or "table" (with `table_weight` (p, p) from `table_uncertainty`), starting
    /// from this model's information (scans so far plus prior) and whitened by `noise_mm` (3,)
    /// (default: this model's). Returns (indices (k,), gains (k,)).
    #[pyo3(signature = (candidates, k, criterion="d_optimal", time=None, available=None,
        repeats=false, table_weight=None, noise_mm=None))]
    #[allow(clippy::too_many_arguments, clippy::type_complexity)]
    fn design<'py>(
        &self,
        py: Python<'py>,
        candidates: PyReadonlyArray2<'py, f64>,
        k: usize,
        criterion: &str,
        time: Option<PyReadonlyArray1<'py, f64>>,
        available: Option<Vec<bool>>,
        repeats: bool,
        table_weight: Option<PyReadonlyArray2<'py, f64>>,
        noise_mm: Option<[f64; 3]>,
    ) -> PyResult<(Bound<'py, PyArray1<u64>>, Bound<'py, PyArray1<f64>>)> {
        let qs = poses("candidates", &candidates)?;
        let t = times(time, qs.len())?;
        let p = self.fit.theta.len();
        let crit =
            match (criterion, table_weight) {
                ("d_optimal", _) => Criterion::DOptimal,
                ("table", Some(a)) => Criterion::Table(square("table_weight", &a, p)?),
                ("table", None) => return Err(PyValueError::new_err(
                    "table_weight: the 'table' criterion needs the weight from table_uncertainty",
                )),
                (other, _) => {
                    return Err(PyValueError::new_err(format!(
                        "criterion: expected 'd_optimal' or 'table', got {other:?}"
                    )))
                }
            };
        let avail = available.unwrap_or_else(|| vec![true; qs.len()]);
        let noise = noise_mm
            .map(|n| Vector3::from_row_slice(&n))
            .unwrap_or(self.fit.noise_mm);
        let info = self.prior_information();
        let design = py
            .detach(|| {
                let g = whitened_jacobians(&self.fit.model, &self.fit.theta, &qs, &t, &noise)?;
                greedy_design(&g, &info, k, &crit, &avail, repeats)
            })
            .map_err(ilc_err)?;
        Ok((
            PyArray1::from_vec(py, design.chosen.iter().map(|&c| c as u64).collect()),
            PyArray1::from_vec(py, design.gains),
        ))
    }
    fn __repr__(&self) -> String {
        let worst = self.fit.singular_values.last().copied().unwrap_or(0.0);
        format!(
            "IdentifiedModel(params={}, scans={}, noise_um={:.2?}, smallest_singular_value={worst:.3}, converged={})",
            self.fit.theta.len(),
            self.fit.residuals_mm.len(),
            (self.fit.noise_mm * 1e3).as_slice(),
            self.fit.converged
        )
    }
}

/// Fits the IRISS error model to scans: joints `q` (n, 4), measured tips `tips_mm` (n, 3)
/// and, with `drift`, their times (n,). See `ilc_core::identify::solve`.
#[pyfunction]
// The model's arguments are required (their defaults are `ilcrot.kinematic.identify`'s);
// unset solver options take the core's `IdentifyOptions::default`.
#[pyo3(signature = (q, tips_mm, time=None, *, tip_distance_mm, registration,
    drift, loss, loss_parameter=None, prior_scale, max_iterations=None,
    tolerance=None, per_axis_noise=None, min_noise_mm=None, start=None))]
#[allow(clippy::too_many_arguments)]
fn identify_iriss<'py>(
    py: Python<'py>,
    q: PyReadonlyArray2<'py, f64>,
    tips_mm: PyReadonlyArray2<'py, f64>,
    time: Option<PyReadonlyArray1<'py, f64>>,
    tip_distance_mm: f64,
    registration: bool,
    drift: bool,
    loss: &str,
    loss_parameter: Option<f64>,
    prior_scale: f64,
    max_iterations: Option<usize>,
    tolerance: Option<f64>,
    per_axis_noise: Option<bool>,
    min_noise_mm: Option<f64>,
    start: Option<Vec<f64>>,
) -> PyResult<IdentifiedModel> {
    let qs = poses("q", &q)?;
    let tips = rows::<3>("tips_mm", &tips_mm)?;
    if tips.len() != qs.len() {
        return Err(PyValueError::new_err(format!(
            "tips_mm: expected {} rows, one per row of q, got {}",
            qs.len(),
            tips.len()
        )));
    }
    let t = times(time, qs.len())?;
    let model = ErrorModel::new(tip_distance_mm, registration, drift).map_err(ilc_err)?;
    let d = IdentifyOptions::default();
    let options = IdentifyOptions {
        loss: Loss::named(loss, loss_parameter).map_err(ilc_err)?,
        prior_scale,
        max_iterations: max_iterations.unwrap_or(d.max_iterations),
        tolerance: tolerance.unwrap_or(d.tolerance),
        per_axis_noise: per_axis_noise.unwrap_or(d.per_axis_noise),
        min_noise_mm: min_noise_mm.unwrap_or(d.min_noise_mm),
        start,
    };
    let samples: Vec<Sample> = qs
        .iter()
        .zip(&tips)
        .zip(&t)
        .map(|((q, tip), &time)| Sample {
            q: *q,
            tip_mm: Vector3::from_row_slice(tip),
            time,
        })
        .collect();
    let fit = py
        .detach(|| identify(&model, &samples, &options))
        .map_err(ilc_err)?;
    Ok(IdentifiedModel { fit, prior_scale })
}

/// The nominal model before any scan: θ = 0, no information, the prior's covariance, and
/// `noise_mm` (3,) as the expected noise: what the first design starts from.
#[pyfunction]
#[pyo3(signature = (noise_mm, *, tip_distance_mm, registration, drift, prior_scale))]
fn nominal_model(
    noise_mm: [f64; 3],
    tip_distance_mm: f64,
    registration: bool,
    drift: bool,
    prior_scale: f64,
) -> PyResult<IdentifiedModel> {
    let model = ErrorModel::new(tip_distance_mm, registration, drift).map_err(ilc_err)?;
    if !(prior_scale.is_finite() && prior_scale > 0.0) {
        return Err(ilc_err(IlcError::Value {
            name: "prior_scale",
            reason: format!("expected a finite number > 0, got {prior_scale}"),
        }));
    }
    if !noise_mm.iter().all(|v| v.is_finite() && *v > 0.0) {
        return Err(PyValueError::new_err(format!(
            "noise_mm: expected three finite noise levels > 0, got {noise_mm:?}"
        )));
    }
    let params = model.params();
    let p = params.len();
    let var = prior_scale * prior_scale;
    let fit = Identification {
        model,
        theta: vec![0.0; p],
        covariance: DMatrix::from_fn(p, p, |i, j| {
            if i == j {
                var * params[i].typical.powi(2)
            } else {
                0.0
            }
        }),
        information: DMatrix::zeros(p, p),
        residuals_mm: Vec::new(),
        weights: Vec::new(),
        noise_mm: Vector3::from_row_slice(&noise_mm),
        singular_values: vec![0.0; p],
        directions: DMatrix::identity(p, p),
        effective_params: 0.0,
        iterations: 0,
        converged: true,
        cost: 0.0,
    };
    Ok(IdentifiedModel { fit, prior_scale })
}

/// Adds this area's functions and classes to the `_core` module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<IdentifiedModel>()?;
    m.add_function(wrap_pyfunction!(identify_iriss, m)?)?;
    m.add_function(wrap_pyfunction!(nominal_model, m)?)?;
    Ok(())
}
