//! Bindings of the kinematic ILC's safety envelope: the row gate's robust fit over roll and the
//! trust-region projection of an update (numerics in `ilc_core::row_fit` and
//! `ilc_core::trust_region`).

use ilc_core::row_fit::row_fit as core_row_fit;
use ilc_core::trust_region::{limit_step as core_limit_step, TrustRegion};
use nalgebra::{Matrix3, Vector3};
use numpy::{
    PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::arrays::shape_err;
use crate::errors::ilc_err;

fn array4(name: &str, v: Vec<f64>) -> PyResult<[f64; 4]> {
    <[f64; 4]>::try_from(v.as_slice())
        .map_err(|_| PyValueError::new_err(format!("{name}: expected 4 values, got {}", v.len())))
}

/// A row fit as Python sees it: (prediction (n, 3), sigma (n,)).
type RowFitArrays<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>);

/// The row gate's fit of one depth's tips over roll: `(prediction (n, 3), sigma (n,))`, or
/// None with fewer than six valid points. `tips` (n, 3) mm may hold NaN where `valid` is False.
#[pyfunction]
fn row_fit<'py>(
    py: Python<'py>,
    roll_rad: PyReadonlyArray1<'py, f64>,
    tips: PyReadonlyArray2<'py, f64>,
    valid: PyReadonlyArray1<'py, bool>,
    noise_mm: f64,
) -> PyResult<Option<RowFitArrays<'py>>> {
    let n = roll_rad.shape()[0];
    if tips.shape() != [n, 3] {
        return Err(shape_err("tips", format!("({n}, 3)"), tips.shape()));
    }
    if valid.shape() != [n] {
        return Err(shape_err("valid", format!("({n},)"), valid.shape()));
    }
    let rolls: Vec<f64> = roll_rad.as_array().iter().copied().collect();
    let t = tips.as_array();
    let points: Vec<Vector3<f64>> = (0..n)
        .map(|i| Vector3::new(t[[i, 0]], t[[i, 1]], t[[i, 2]]))
        .collect();
    let flags: Vec<bool> = valid.as_array().iter().copied().collect();
    let fit = core_row_fit(&rolls, &points, &flags, noise_mm).map_err(ilc_err)?;
    let Some(fit) = fit else { return Ok(None) };
    let pred: Vec<f64> = fit
        .prediction
        .iter()
        .flat_map(|p| p.iter().copied())
        .collect();
    Ok(Some((
        PyArray1::from_vec(py, pred).reshape([n, 3])?,
        PyArray1::from_vec(py, fit.sigma),
    )))
}

/// Brings the updates `q` → `q_new` (m, 4) inside the joint limits and the trust region
/// (`jac` (m, 3, 3) predicts the tip motion): `(q_safe (m, 4), scale (m,), clipped (m,))`.
#[pyfunction]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn limit_step<'py>(
    py: Python<'py>,
    q: PyReadonlyArray2<'py, f64>,
    q_new: PyReadonlyArray2<'py, f64>,
    jac: PyReadonlyArray3<'py, f64>,
    joint_min: Vec<f64>,
    joint_max: Vec<f64>,
    max_step: Vec<f64>,
    max_tip_step_mm: f64,
) -> PyResult<(
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<bool>>,
)> {
    let m = q.shape()[0];
    if q.shape()[1] != 4 {
        return Err(shape_err("q", "(m, 4)".into(), q.shape()));
    }
    if q_new.shape() != [m, 4] {
        return Err(shape_err("q_new", format!("({m}, 4)"), q_new.shape()));
    }
    if jac.shape() != [m, 3, 3] {
        return Err(shape_err("jac", format!("({m}, 3, 3)"), jac.shape()));
    }
    let max_step = <[f64; 3]>::try_from(max_step.as_slice()).map_err(|_| {
        PyValueError::new_err(format!(
            "max_step: expected 3 values, got {}",
            max_step.len()
        ))
    })?;
    let region = TrustRegion {
        joint_min: array4("joint_min", joint_min)?,
        joint_max: array4("joint_max", joint_max)?,
        max_step,
        max_tip_step_mm,
    };
    region.validate().map_err(ilc_err)?;
    let (qa, qn, ja) = (q.as_array(), q_new.as_array(), jac.as_array());
    let mut out = Vec::with_capacity(4 * m);
    let mut scale = Vec::with_capacity(m);
    let mut clipped = Vec::with_capacity(m);
    for i in 0..m {
        let row =
            |a: &numpy::ndarray::ArrayView2<'_, f64>| [a[[i, 0]], a[[i, 1]], a[[i, 2]], a[[i, 3]]];
        let j = Matrix3::from_fn(|r, c| ja[[i, r, c]]);
        let s = core_limit_step(&row(&qa), &row(&qn), &j, &region);
        out.extend_from_slice(&s.q);
        scale.push(s.scale);
        clipped.push(s.clipped);
    }
    Ok((
        PyArray1::from_vec(py, out).reshape([m, 4])?,
        PyArray1::from_vec(py, scale),
        PyArray1::from_vec(py, clipped),
    ))
}

/// Adds this area's functions to the `_core` module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(row_fit, m)?)?;
    m.add_function(wrap_pyfunction!(limit_step, m)?)?;
    Ok(())
}
