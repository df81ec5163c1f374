//! Bindings of the dynamic ILC filters: FIR identification, phase-only inversion, zero-phase
//! Butterworth, the update, the norm-optimal step and the frequency-domain certificate.
//!
//! Signals keep time on the last axis; any leading axes are rows (joints). Arrays are borrowed
//! when C-contiguous float64 and copied otherwise (bool, int and float dtypes are cast; complex,
//! str and object-of-non-numbers are a `TypeError` naming the argument, see `arrays.rs`); the GIL
//! is released around the numerics. Scalars are converted by hand so that a wrong type names its
//! argument, and every result is checked once for float64 overflow (finite but huge inputs).

use crate::arrays::{
    check_finite_output, float_arg, int_arg, opt_float_arg, real_array, row_major, str_arg,
};
use crate::errors::ilc_err;
use ilc_core::certificate::{certificate, Learning};
use ilc_core::dynamic_ilc::{ilc_update, phase_only_rows, zero_phase_rows, QFilter, Rows};
use ilc_core::fir::{fir_from_step, Window};
use ilc_core::norm_optimal::norm_optimal_step;
use ilc_core::IlcError;
use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{IntoPyArray, PyArray1, PyArrayDyn, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use std::borrow::Cow;

pub(crate) type ArrayIn<'py> = PyReadonlyArrayDyn<'py, f64>;

/// A signal array seen as rows of samples (time on the last axis).
pub(crate) struct Signal<'a> {
    pub(crate) data: Cow<'a, [f64]>,
    pub(crate) shape: Vec<usize>,
    pub(crate) rows: usize,
    pub(crate) cols: usize,
}

impl Signal<'_> {
    pub(crate) fn rows(&self, name: &'static str) -> PyResult<Rows<'_>> {
        Rows::new(name, &self.data, self.rows, self.cols).map_err(ilc_err)
    }
}

/// Views `arr` as rows; `max_ndim` bounds the accepted number of axes.
pub(crate) fn signal<'a>(
    arr: &'a ArrayIn<'_>,
    name: &str,
    max_ndim: usize,
) -> PyResult<Signal<'a>> {
    let shape = arr.shape().to_vec();
    if shape.is_empty() || shape.len() > max_ndim {
        let expected = if max_ndim == 2 {
            "shape (n,) or (rows, n)".to_string()
        } else {
            format!("1 to {max_ndim} axes, time on the last")
        };
        return Err(PyValueError::new_err(format!(
            "{name}: expected {expected}, got shape {shape:?}"
        )));
    }
    let cols = shape[shape.len() - 1];
    let rows = shape[..shape.len() - 1].iter().product();
    let data = row_major(arr);
    Ok(Signal {
        data,
        shape,
        rows,
        cols,
    })
}

pub(crate) fn to_py<'py>(
    py: Python<'py>,
    shape: &[usize],
    data: Vec<f64>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let arr = ArrayD::from_shape_vec(IxDyn(shape), data)
        .map_err(|e| PyValueError::new_err(format!("internal shape error: {e}")))?;
    Ok(arr.into_pyarray(py))
}

fn order_arg(order: &Bound<'_, PyAny>) -> PyResult<usize> {
    let order = int_arg(order, "order", "a Butterworth order of at least 1")?;
    if order < 1 {
        return Err(PyValueError::new_err(format!(
            "order: expected a Butterworth order of at least 1, got {order}"
        )));
    }
    usize::try_from(order).map_err(|_| PyValueError::new_err("order: too large"))
}

/// Designs `q`, which refuses (naming `cutoff_hz` and the order, with the cutoffs the order
/// allows) a Butterworth float64 cannot represent: `ilc_core::butterworth::check_representable`
/// (F6 of RELIABILITY.md).
fn checked_design(q: &QFilter) -> PyResult<()> {
    q.design().map(|_| ()).map_err(ilc_err)
}

fn q_filter(
    cutoff_hz: Option<f64>,
    fs_hz: Option<f64>,
    order: Option<&Bound<'_, PyAny>>,
) -> PyResult<Option<QFilter>> {
    let order = order_or_default(order)?;
    match (cutoff_hz, fs_hz) {
        (None, _) => Ok(None),
        (Some(_), None) => Err(PyValueError::new_err(
            "fs_hz: a Q filter cutoff_hz needs the sampling rate fs_hz (e.g. fs_hz=1000.0)",
        )),
        (Some(cutoff_hz), Some(fs_hz)) => {
            let q = QFilter {
                cutoff_hz,
                fs_hz,
                order,
            };
            checked_design(&q)?;
            Ok(Some(q))
        }
    }
}

fn check_taps_match(e: &Signal<'_>, h: &Signal<'_>) -> PyResult<()> {
    let ok = h.shape.len() == 1 || (e.shape.len() == 2 && (h.rows == e.rows || h.rows == 1));
    if !ok {
        return Err(PyValueError::new_err(format!(
            "h: expected taps of shape (taps,) or ({}, taps) for e of shape {:?}, got {:?}",
            e.rows, e.shape, h.shape
        )));
    }
    Ok(())
}

/// FIR taps from a step response (paper: `h(n) = g(n) − g(n−1)`), optionally tapered.
#[pyfunction(name = "fir_from_step", signature = (g, taps, window=None))]
fn fir_from_step_py<'py>(
    py: Python<'py>,
    g: &Bound<'py, PyAny>,
    taps: &Bound<'py, PyAny>,
    window: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let expected_window = "None or \"blackmanharris\"";
    let window = match window.filter(|w| !w.is_none()) {
        None => Window::None,
        Some(w) => match str_arg(w, "window", expected_window)? {
            w if w.eq_ignore_ascii_case("blackmanharris") => Window::BlackmanHarris,
            w => {
                return Err(PyValueError::new_err(format!(
                    "window: expected {expected_window}, got {w:?}"
                )))
            }
        },
    };
    let taps = int_arg(
        taps,
        "taps",
        "a tap count of at least 1, at most the length of g",
    )?;
    if taps < 1 {
        return Err(PyValueError::new_err(format!(
            "taps: expected at least 1 tap, got {taps}"
        )));
    }
    let taps = usize::try_from(taps).map_err(|_| PyValueError::new_err("taps: too large"))?;
    let g = real_array(g, "g")?;
    let g = signal(&g, "g", 2)?;
    let rows = g.rows("g")?;
    let out: Result<Vec<Vec<f64>>, _> = (0..rows.rows)
        .map(|i| fir_from_step(rows.row(i), taps, window))
        .collect();
    let out = out.map_err(ilc_err)?.concat();
    check_finite_output(&out, "g", "scale the step response g down")?;
    let mut shape = g.shape.clone();
    let last = shape.len() - 1;
    shape[last] = taps;
    to_py(py, &shape, out)
}

/// The phase-only learning filter `f[k] = Σ_n h[n]·e[k+n]` (`f = Hᵀe`, `F(z) = H(z⁻¹)`).
#[pyfunction(name = "phase_only_filter")]
fn phase_only_filter_py<'py>(
    py: Python<'py>,
    e: &Bound<'py, PyAny>,
    h: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let (e, h) = (real_array(e, "e")?, real_array(h, "h")?);
    let (e, h) = (signal(&e, "e", 2)?, signal(&h, "h", 2)?);
    check_taps_match(&e, &h)?;
    let (er, hr) = (e.rows("e")?, h.rows("h")?);
    let out = py.detach(|| phase_only_rows(er, hr)).map_err(ilc_err)?;
    check_finite_output(&out, "e, h", "scale e or h down")?;
    to_py(py, &e.shape, out)
}

/// `scipy.signal.filtfilt(*scipy.signal.butter(order, cutoff_hz, fs=fs_hz), x)`, along the last
/// axis.
///
/// Raises `ValueError` naming `cutoff_hz` and the order where float64 cannot represent the
/// design (rounding its denominator could move a pole by over 1e-5 of its distance to the unit
/// circle, or its DC gain is off by over 1e-6: order 2 below `cutoff_hz/fs_hz` ≈ 2e-6, order 4
/// outside [1.1e-3, 0.4989], order 8 outside [0.024, 0.476], order 12 outside [0.068, 0.432]),
/// naming `x` when the result overflows float64; `TypeError` naming the argument for a complex,
/// str or object array or a wrongly typed scalar.
// `None` defaults stand for the documented ones (shown by `text_signature`), so that every
// argument arrives unconverted and a wrong type is reported under its name.
#[pyfunction(
    name = "zero_phase_lowpass",
    signature = (x, cutoff_hz, fs_hz, order=None),
    text_signature = "(x, cutoff_hz, fs_hz, order=2)"
)]
fn zero_phase_lowpass_py<'py>(
    py: Python<'py>,
    x: &Bound<'py, PyAny>,
    cutoff_hz: &Bound<'py, PyAny>,
    fs_hz: &Bound<'py, PyAny>,
    order: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let q = QFilter {
        cutoff_hz: float_arg(cutoff_hz, "cutoff_hz")?,
        fs_hz: float_arg(fs_hz, "fs_hz")?,
        order: order_or_default(order)?,
    };
    checked_design(&q)?;
    let x = real_array(x, "x")?;
    let x = signal(&x, "x", 32)?;
    if x.data.iter().any(|v| !v.is_finite()) {
        return Err(PyValueError::new_err(
            "x: expected finite samples, got NaN or infinity",
        ));
    }
    let xr = x.rows("x")?;
    let out = py.detach(|| zero_phase_rows(xr, q)).map_err(ilc_err)?;
    check_finite_output(&out, "x", "scale x down")?;
    to_py(py, &x.shape, out)
}

/// The Butterworth order, 2 when not given.
fn order_or_default(order: Option<&Bound<'_, PyAny>>) -> PyResult<usize> {
    match order.filter(|o| !o.is_none()) {
        None => Ok(2),
        Some(o) => order_arg(o),
    }
}

/// One dynamic ILC update `Q(u + gain·Hᵀe)` (paper, "Compensating Motor Dynamic").
///
/// Raises `TypeError` naming the argument for non-real arrays or wrongly typed scalars,
/// `ValueError` for bad shapes, non-finite values, an unusable Q design (see
/// `zero_phase_lowpass`) or a result that overflows float64.
#[pyfunction(
    name = "ilc_update",
    signature = (u, e, h, gain=None, cutoff_hz=None, fs_hz=None, order=None),
    text_signature = "(u, e, h, gain=1.0, cutoff_hz=None, fs_hz=None, order=2)"
)]
#[allow(clippy::too_many_arguments)]
fn ilc_update_py<'py>(
    py: Python<'py>,
    u: &Bound<'py, PyAny>,
    e: &Bound<'py, PyAny>,
    h: &Bound<'py, PyAny>,
    gain: Option<&Bound<'py, PyAny>>,
    cutoff_hz: Option<&Bound<'py, PyAny>>,
    fs_hz: Option<&Bound<'py, PyAny>>,
    order: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let gain = opt_float_arg(gain, "gain")?.unwrap_or(1.0);
    let (cutoff_hz, fs_hz) = (
        opt_float_arg(cutoff_hz, "cutoff_hz")?,
        opt_float_arg(fs_hz, "fs_hz")?,
    );
    let q = q_filter(cutoff_hz, fs_hz, order)?;
    let (u, e, h) = (
        real_array(u, "u")?,
        real_array(e, "e")?,
        real_array(h, "h")?,
    );
    let (u, e, h) = (
        signal(&u, "u", 2)?,
        signal(&e, "e", 2)?,
        signal(&h, "h", 2)?,
    );
    if u.shape != e.shape {
        return Err(PyValueError::new_err(format!(
            "e: expected the shape of u {:?}, got {:?}",
            u.shape, e.shape
        )));
    }
    check_taps_match(&e, &h)?;
    let (ur, er, hr) = (u.rows("u")?, e.rows("e")?, h.rows("h")?);
    let out = py
        .detach(|| ilc_update(ur, er, hr, gain, q))
        .map_err(|err| match err {
            // The Q filter runs on `u + gain·Hᵀe`, which has the length of u.
            IlcError::Value { name: "x", reason } => PyValueError::new_err(format!("u: {reason}")),
            other => ilc_err(other),
        })?;
    check_finite_output(&out, "u, e, h, gain", "scale u, e, h or gain down")?;
    to_py(py, &u.shape, out)
}

/// The norm-optimal step `Δu = (HᵀH + ρI)⁻¹Hᵀe`, row by row, in the frequency domain.
#[pyfunction(name = "norm_optimal_step")]
fn norm_optimal_step_py<'py>(
    py: Python<'py>,
    e: &Bound<'py, PyAny>,
    h: &Bound<'py, PyAny>,
    rho: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let rho = float_arg(rho, "rho")?;
    let (e, h) = (real_array(e, "e")?, real_array(h, "h")?);
    let (e, h) = (signal(&e, "e", 2)?, signal(&h, "h", 2)?);
    check_taps_match(&e, &h)?;
    let (er, hr) = (e.rows("e")?, h.rows("h")?);
    let out = py
        .detach(|| -> Result<Vec<f64>, ilc_core::IlcError> {
            let mut out = Vec::with_capacity(er.data.len());
            for i in 0..er.rows {
                let hi = if hr.rows == 1 { hr.row(0) } else { hr.row(i) };
                out.extend(norm_optimal_step(er.row(i), hi, rho)?);
            }
            Ok(out)
        })
        .map_err(ilc_err)?;
    check_finite_output(&out, "e, h, rho", "scale e or h down, or raise rho")?;
    to_py(py, &e.shape, out)
}

/// Frequency-domain convergence certificate; returns `(freq_hz, q_gain, contraction,
/// max_safe_gain)`. Every argument is required: the defaults are `ilcrot.dynamic.certify`'s
/// (`cutoff_hz=None` is no Q filter).
#[pyfunction(
    name = "convergence_certificate",
    signature = (h, g_plant, gain, method, rho, cutoff_hz, fs_hz, order, n_freq)
)]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn convergence_certificate_py<'py>(
    py: Python<'py>,
    h: &Bound<'py, PyAny>,
    g_plant: &Bound<'py, PyAny>,
    gain: &Bound<'py, PyAny>,
    method: &Bound<'py, PyAny>,
    rho: &Bound<'py, PyAny>,
    cutoff_hz: Option<&Bound<'py, PyAny>>,
    fs_hz: &Bound<'py, PyAny>,
    order: &Bound<'py, PyAny>,
    n_freq: &Bound<'py, PyAny>,
) -> PyResult<(
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    f64,
)> {
    let gain = float_arg(gain, "gain")?;
    let rho = float_arg(rho, "rho")?;
    let expected_method = "\"phase_only\" or \"norm_optimal\"";
    let method = str_arg(method, "method", expected_method)?;
    let learning = match method.as_str() {
        "phase_only" => Learning::PhaseOnly,
        "norm_optimal" => Learning::NormOptimal { rho },
        other => {
            return Err(PyValueError::new_err(format!(
                "method: expected {expected_method}, got {other:?}"
            )))
        }
    };
    let cutoff_hz = opt_float_arg(cutoff_hz, "cutoff_hz")?;
    let fs_hz = float_arg(fs_hz, "fs_hz")?;
    let q = q_filter(cutoff_hz, Some(fs_hz), Some(order))?;
    let expected = "a frequency count of at least 2";
    let n = int_arg(n_freq, "n_freq", expected)?;
    let n_freq = usize::try_from(n)
        .map_err(|_| PyValueError::new_err(format!("n_freq: expected {expected}, got {n}")))?;
    let (h, g_plant) = (real_array(h, "h")?, real_array(g_plant, "g_plant")?);
    let (h, g) = (signal(&h, "h", 1)?, signal(&g_plant, "g_plant", 1)?);
    let (hd, gd) = (&*h.data, &*g.data);
    let cert = py
        .detach(|| certificate(hd, gd, gain, learning, q, fs_hz, n_freq))
        .map_err(ilc_err)?;
    Ok((
        cert.freq_hz.clone().into_pyarray(py),
        cert.q_gain.clone().into_pyarray(py),
        cert.contraction.clone().into_pyarray(py),
        cert.max_safe_gain,
    ))
}

/// Adds this area's functions and classes to the `_core` module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(fir_from_step_py, m)?)?;
    m.add_function(wrap_pyfunction!(phase_only_filter_py, m)?)?;
    m.add_function(wrap_pyfunction!(zero_phase_lowpass_py, m)?)?;
    m.add_function(wrap_pyfunction!(ilc_update_py, m)?)?;
    m.add_function(wrap_pyfunction!(norm_optimal_step_py, m)?)?;
    m.add_function(wrap_pyfunction!(convergence_certificate_py, m)?)?;
    Ok(())
}
