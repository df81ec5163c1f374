//! Mapping of core errors onto Python exceptions: every core error is a `ValueError` whose
//! message names the argument and what was expected.

#![allow(dead_code)] // used by the area modules as they are filled in

use pyo3::exceptions::PyValueError;
use pyo3::PyErr;

/// Converts an `ilc_core` error into a Python `ValueError`.
pub fn ilc_err(e: ilc_core::IlcError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// Converts an `oct_geom` error into a Python `ValueError`.
/// (`ToolNotFound` is re-raised as `ilcrot.oct.ToolNotFound` by the Python layer.)
pub fn oct_err(e: oct_geom::OctError) -> PyErr {
    PyValueError::new_err(e.to_string())
}
