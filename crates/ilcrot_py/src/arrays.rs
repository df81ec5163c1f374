//! Argument conversion shared by every binding: array-likes to real float64 arrays, arrays to
//! row-major values (borrowed when they already are, copied otherwise), shape and finiteness
//! checks, and Python numbers to Rust scalars, with a `TypeError` (wrong kind) or `ValueError`
//! (out of range) that names the argument instead of numpy's or pyo3's anonymous message.

use numpy::{PyArrayDescrMethods, PyArrayDyn, PyReadonlyArrayDyn, PyUntypedArray};
use numpy::{PyArrayMethods, PyReadonlyArray, PyUntypedArrayMethods};
use pyo3::exceptions::{PyOverflowError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyString};
use std::borrow::Cow;

/// The Python type name of `obj`, for messages.
fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into())
}

/// Prefixes a conversion error with the argument name, keeping TypeError as TypeError and
/// turning ValueError / OverflowError into ValueError; other exceptions pass through unchanged.
fn named(py: Python<'_>, name: &str, e: PyErr, what: &str) -> PyErr {
    if e.is_instance_of::<PyTypeError>(py) {
        PyTypeError::new_err(format!("{name}: expected {what}, {e}"))
    } else if e.is_instance_of::<PyValueError>(py) || e.is_instance_of::<PyOverflowError>(py) {
        PyValueError::new_err(format!("{name}: expected {what}, {e}"))
    } else {
        e
    }
}

/// Converts an array-like to a read-only float64 array: a float64 ndarray is borrowed as is;
/// bool, integer and float arrays are cast (values beyond float64 become ±inf, which the
/// callers' finiteness checks reject); complex, string, bytes, datetime and structured arrays
/// raise `TypeError: <name>: expected real numbers, got <dtype>`; an object array is cast
/// element by element and fails with a `TypeError` naming `name` if any element is not a
/// real number.
pub fn real_array<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
) -> PyResult<PyReadonlyArrayDyn<'py, f64>> {
    let py = obj.py();
    let borrow = |a: &Bound<'py, PyArrayDyn<f64>>| {
        a.try_readonly()
            .map_err(|e| PyValueError::new_err(format!("{name}: cannot read the array: {e}")))
    };
    if let Ok(a) = obj.cast::<PyArrayDyn<f64>>() {
        return borrow(a);
    }
    let what = "an array of real numbers";
    let arr = py
        .import("numpy")?
        .call_method1("asarray", (obj,))
        .map_err(|e| named(py, name, e, what))?;
    let untyped = arr
        .cast::<PyUntypedArray>()
        .map_err(|_| PyTypeError::new_err(format!("{name}: expected {what}")))?;
    let dtype = untyped.dtype();
    match dtype.kind() {
        b'f' | b'i' | b'u' | b'b' | b'O' if !dtype.has_fields() => {}
        _ => {
            return Err(PyTypeError::new_err(format!(
                "{name}: expected real numbers, got {}",
                dtype
                    .str()
                    .map(|s| s.to_string())
                    .unwrap_or_else(|_| "?".into())
            )))
        }
    }
    let cast = arr.call_method1("astype", ("float64",)).map_err(|e| {
        if e.is_instance_of::<PyTypeError>(py) || e.is_instance_of::<PyValueError>(py) {
            PyTypeError::new_err(format!(
                "{name}: expected real numbers, got an object array holding a non-number ({e})"
            ))
        } else {
            e
        }
    })?;
    let cast = cast
        .cast_into::<PyArrayDyn<f64>>()
        .map_err(|_| PyTypeError::new_err(format!("{name}: expected {what}")))?;
    borrow(&cast)
}

/// Converts a Python int (or anything with `__index__`, e.g. `numpy.int64`; not bool, not
/// float) to `i64`. An int beyond the int64 range is a `ValueError` stating `expected`.
pub fn int_arg(obj: &Bound<'_, PyAny>, name: &str, expected: &str) -> PyResult<i64> {
    if obj.is_instance_of::<PyBool>() {
        return Err(PyTypeError::new_err(format!(
            "{name}: expected an int, got bool"
        )));
    }
    obj.extract::<i64>().map_err(|e| {
        if e.is_instance_of::<PyOverflowError>(obj.py()) {
            let shown = obj.str().map(|s| s.to_string()).unwrap_or_default();
            PyValueError::new_err(format!("{name}: expected {expected}, got {shown}"))
        } else {
            PyTypeError::new_err(format!("{name}: expected an int, got {}", type_name(obj)))
        }
    })
}

/// Converts a real Python number (int, float, numpy scalar; not bool, not str, not complex)
/// to `f64`. Ints beyond float64 are a `ValueError`; range checks are the caller's.
pub fn float_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<f64> {
    if obj.is_instance_of::<PyBool>() || obj.is_instance_of::<PyString>() {
        return Err(PyTypeError::new_err(format!(
            "{name}: expected a real number, got {}",
            type_name(obj)
        )));
    }
    obj.extract::<f64>().map_err(|e| {
        if e.is_instance_of::<PyOverflowError>(obj.py()) {
            PyValueError::new_err(format!("{name}: expected a number within float64, {e}"))
        } else {
            PyTypeError::new_err(format!(
                "{name}: expected a real number, got {}",
                type_name(obj)
            ))
        }
    })
}

/// `float_arg` for an optional argument (`None` stays `None`).
pub fn opt_float_arg(obj: Option<&Bound<'_, PyAny>>, name: &str) -> PyResult<Option<f64>> {
    obj.filter(|o| !o.is_none())
        .map(|o| float_arg(o, name))
        .transpose()
}

/// Converts a Python str to a Rust string; anything else is a `TypeError` naming `name`.
pub fn str_arg(obj: &Bound<'_, PyAny>, name: &str, expected: &str) -> PyResult<String> {
    match obj.cast::<PyString>() {
        Ok(s) => Ok(s.to_str()?.to_string()),
        Err(_) => Err(PyTypeError::new_err(format!(
            "{name}: expected {expected}, got {}",
            type_name(obj)
        ))),
    }
}

/// Fails with a `ValueError` naming `names` when a result holds ±inf or NaN although its
/// inputs were finite: the arithmetic overflowed float64.
pub fn check_finite_output(out: &[f64], names: &str, way_out: &str) -> PyResult<()> {
    if out.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(PyValueError::new_err(format!(
            "{names}: the result overflowed float64 (values too large); {way_out}"
        )))
    }
}

/// The array's values in row-major (C) order: borrowed when the array is C-contiguous, copied
/// otherwise. (`as_slice` alone also accepts Fortran order, whose slice is column-major.)
pub fn row_major<'a, D: numpy::ndarray::Dimension>(
    a: &'a PyReadonlyArray<'_, f64, D>,
) -> Cow<'a, [f64]> {
    match a.as_slice() {
        Ok(s) if a.is_c_contiguous() => Cow::Borrowed(s),
        _ => Cow::Owned(a.as_array().iter().copied().collect()),
    }
}

/// A `ValueError` naming `name`, the shape expected and the shape received.
pub fn shape_err(name: &str, expected: String, got: &[usize]) -> PyErr {
    PyValueError::new_err(format!("{name}: expected shape {expected}, got {got:?}"))
}

/// Fails with a `ValueError` naming `name` when `v` holds NaN or ±inf.
pub fn check_finite(name: &str, v: &[f64]) -> PyResult<()> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(PyValueError::new_err(format!(
            "{name}: expected finite values, found NaN or infinity"
        )))
    }
}

/// Rows of an (N, 3) array as points; another shape is a `ValueError` naming `name`.
pub fn points_of(a: &numpy::PyReadonlyArray2<'_, f64>, name: &str) -> PyResult<Vec<[f64; 3]>> {
    let v = a.as_array();
    if v.ncols() != 3 {
        return Err(shape_err(name, "(N, 3)".into(), v.shape()));
    }
    Ok(v.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect())
}
