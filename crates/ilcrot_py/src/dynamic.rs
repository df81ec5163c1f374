//! Bindings of the servo simulation, the projection onto actuator limits and the path error.
//!
//! Signals keep time on the last axis, one row a joint; per-joint parameters are 1-D arrays of
//! one value a row. Arguments are checked and converted here, the numerics run in `ilc_core`
//! with the GIL released, and core errors become `ValueError`s naming the argument.

use crate::arrays::{check_finite_output, float_arg, real_array};
use crate::errors::ilc_err;
use crate::filters::{signal, to_py, Signal};
use ilc_core::dynamic_ilc::simulate_joints;
use ilc_core::path::path_error;
use ilc_core::saturation::project;
use ilc_core::servo::{discretise, Servo};
use ilc_core::IlcError;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyBool;

/// A per-row parameter: a number (the same for every row) or one value a row.
fn per_row(obj: &Bound<'_, PyAny>, name: &str, rows: usize) -> PyResult<Vec<f64>> {
    let arr = real_array(obj, name)?;
    let values: Vec<f64> = arr.as_array().iter().copied().collect();
    match (arr.shape().len(), values.len()) {
        (0, 1) => Ok(vec![values[0]; rows]),
        (1, n) if n == rows => Ok(values),
        _ => Err(PyValueError::new_err(format!(
            "{name}: expected a number or one value per row ({rows}), got shape {:?}",
            arr.shape()
        ))),
    }
}

fn flag(obj: Option<&Bound<'_, PyAny>>, name: &str, default: bool) -> PyResult<bool> {
    match obj.filter(|o| !o.is_none()) {
        None => Ok(default),
        Some(o) if o.is_instance_of::<PyBool>() => o.extract::<bool>(),
        Some(o) => Err(pyo3::exceptions::PyTypeError::new_err(format!(
            "{name}: expected a bool, got {}",
            o.get_type()
                .name()
                .map(|n| n.to_string())
                .unwrap_or_default()
        ))),
    }
}

fn commands<'a>(u: &'a crate::filters::ArrayIn<'_>) -> PyResult<Signal<'a>> {
    let s = signal(u, "u", 2)?;
    if s.data.iter().any(|v| !v.is_finite()) {
        return Err(PyValueError::new_err(
            "u: expected finite commands, got NaN or infinity",
        ));
    }
    Ok(s)
}

/// The servos' outputs for the commands `u` (see `ilc_core::servo`).
#[pyfunction(
    name = "servo_simulate",
    signature = (u, natural_freq_hz, damping, delay_samples, rate_limit, position_min,
                 position_max, friction, stiction, backlash, fs_hz, nonlinear=None, start=None),
    text_signature = "(u, natural_freq_hz, damping, delay_samples, rate_limit, position_min, \
                      position_max, friction, stiction, backlash, fs_hz, nonlinear=True, start=None)"
)]
#[allow(clippy::too_many_arguments)]
fn servo_simulate_py<'py>(
    py: Python<'py>,
    u: &Bound<'py, PyAny>,
    natural_freq_hz: &Bound<'py, PyAny>,
    damping: &Bound<'py, PyAny>,
    delay_samples: &Bound<'py, PyAny>,
    rate_limit: &Bound<'py, PyAny>,
    position_min: &Bound<'py, PyAny>,
    position_max: &Bound<'py, PyAny>,
    friction: &Bound<'py, PyAny>,
    stiction: &Bound<'py, PyAny>,
    backlash: &Bound<'py, PyAny>,
    fs_hz: &Bound<'py, PyAny>,
    nonlinear: Option<&Bound<'py, PyAny>>,
    start: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let nonlinear = flag(nonlinear, "nonlinear", true)?;
    let fs_hz = float_arg(fs_hz, "fs_hz")?;
    let u = real_array(u, "u")?;
    let u = commands(&u)?;
    let n = u.rows;
    let col = |obj: &Bound<'py, PyAny>, name: &str| per_row(obj, name, n);
    let (wn, zeta, delay) = (
        col(natural_freq_hz, "natural_freq_hz")?,
        col(damping, "damping")?,
        col(delay_samples, "delay_samples")?,
    );
    let (rate, lo, hi) = (
        col(rate_limit, "rate_limit")?,
        col(position_min, "position_min")?,
        col(position_max, "position_max")?,
    );
    let (fric, stic, gap) = (
        col(friction, "friction")?,
        col(stiction, "stiction")?,
        col(backlash, "backlash")?,
    );
    let start = match start.filter(|s| !s.is_none()) {
        None => vec![None; n],
        Some(s) => col(s, "start")?.into_iter().map(Some).collect(),
    };
    let servos: Vec<Servo> = (0..n)
        .map(|j| Servo {
            natural_freq_hz: wn[j],
            damping: zeta[j],
            delay_samples: delay[j],
            rate_limit: rate[j],
            position_min: lo[j],
            position_max: hi[j],
            friction: fric[j],
            stiction: stic[j],
            backlash: gap[j],
            fs_hz,
        })
        .collect();
    let rows = u.rows("u")?;
    let out = py
        .detach(|| simulate_joints(&servos, &rows, &start, nonlinear))
        .map_err(ilc_err)?;
    check_finite_output(&out, "u", "scale the commands down")?;
    to_py(py, &u.shape, out)
}

/// The exact discretisation of the servo's lag: `(A (2, 2), b_prev (2,), b_cur (2,))`.
#[pyfunction(
    name = "servo_discretise",
    signature = (natural_freq_hz, damping, fs_hz, fraction=None),
    text_signature = "(natural_freq_hz, damping, fs_hz, fraction=0.0)"
)]
#[allow(clippy::type_complexity)]
fn servo_discretise_py<'py>(
    py: Python<'py>,
    natural_freq_hz: &Bound<'py, PyAny>,
    damping: &Bound<'py, PyAny>,
    fs_hz: &Bound<'py, PyAny>,
    fraction: Option<&Bound<'py, PyAny>>,
) -> PyResult<(
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
)> {
    let fraction = match fraction.filter(|f| !f.is_none()) {
        None => 0.0,
        Some(f) => float_arg(f, "fraction")?,
    };
    let d = discretise(
        float_arg(natural_freq_hz, "natural_freq_hz")?,
        float_arg(damping, "damping")?,
        float_arg(fs_hz, "fs_hz")?,
        fraction,
    )
    .map_err(ilc_err)?;
    let a = Array2::from_shape_fn((2, 2), |(i, j)| d.a[(i, j)]);
    Ok((
        a.into_pyarray(py),
        vec![d.b_prev[0], d.b_prev[1]].into_pyarray(py),
        vec![d.b_cur[0], d.b_cur[1]].into_pyarray(py),
    ))
}

/// Every row of `u` clipped into its position range, then its increments to `±max_step`.
#[pyfunction(name = "project_limits")]
fn project_limits_py<'py>(
    py: Python<'py>,
    u: &Bound<'py, PyAny>,
    position_min: &Bound<'py, PyAny>,
    position_max: &Bound<'py, PyAny>,
    max_step: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let u = real_array(u, "u")?;
    let u = commands(&u)?;
    let n = u.rows;
    let (lo, hi, step) = (
        per_row(position_min, "position_min", n)?,
        per_row(position_max, "position_max", n)?,
        per_row(max_step, "max_step", n)?,
    );
    let rows = u.rows("u")?;
    let out = py
        .detach(|| -> Result<Vec<Vec<f64>>, IlcError> {
            (0..n)
                .map(|j| project(rows.row(j), lo[j], hi[j], step[j]))
                .collect()
        })
        .map_err(ilc_err)?;
    to_py(py, &u.shape, out.concat())
}

/// Distance from every point of `actual` (m, 3) to the polyline through `desired` (n, 3).
#[pyfunction(name = "path_error")]
fn path_error_py<'py>(
    py: Python<'py>,
    desired: &Bound<'py, PyAny>,
    actual: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let path = |obj: &Bound<'py, PyAny>, name: &'static str| -> PyResult<Vec<f64>> {
        let arr = real_array(obj, name)?;
        let shape = arr.shape().to_vec();
        if shape.len() != 2 || shape[1] != 3 || shape[0] == 0 {
            return Err(PyValueError::new_err(format!(
                "{name}: expected a path of shape (n, 3) with n >= 1, got {shape:?}"
            )));
        }
        Ok(arr.as_array().iter().copied().collect())
    };
    let (d, a) = (path(desired, "desired")?, path(actual, "actual")?);
    let out = py.detach(|| path_error(&d, &a)).map_err(ilc_err)?;
    check_finite_output(
        &out,
        "desired, actual",
        "scale the paths down (|x| below 1e150)",
    )?;
    Ok(out.into_pyarray(py))
}

/// Adds this area's functions to the `_core` module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(servo_simulate_py, m)?)?;
    m.add_function(wrap_pyfunction!(servo_discretise_py, m)?)?;
    m.add_function(wrap_pyfunction!(project_limits_py, m)?)?;
    m.add_function(wrap_pyfunction!(path_error_py, m)?)?;
    Ok(())
}
