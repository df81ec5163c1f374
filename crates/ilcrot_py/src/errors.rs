//! Mapping of core errors onto Python exceptions, one function a core: every core error is a
//! `ValueError` (or a subclass) whose message names the argument and what was expected.

use pyo3::exceptions::PyValueError;
use pyo3::PyErr;

pyo3::create_exception!(
    ilcrot.oct,
    ToolNotFound,
    PyValueError,
    "No tool is visible in the volume, or what was found is implausible (a ValueError): the message says why."
);

pyo3::create_exception!(
    ilcrot.oct,
    DegenerateFit,
    PyValueError,
    "The points do not determine a cylinder (collinear, planar, or an arc too flat); a ValueError."
);

/// Converts an `ilc_core` error into a Python `ValueError`.
pub fn ilc_err(e: ilc_core::IlcError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// Converts an `oct_geom` error into a Python `ValueError`: `ToolNotFound` and `Degenerate`
/// into their own subclasses (`ilcrot.oct.ToolNotFound`, `ilcrot.oct.DegenerateFit`), so a
/// caller can tell "no tool in this volume" from a wrong argument.
pub fn oct_err(e: oct_geom::OctError) -> PyErr {
    match e {
        oct_geom::OctError::ToolNotFound { .. } => ToolNotFound::new_err(e.to_string()),
        oct_geom::OctError::Degenerate { .. } => DegenerateFit::new_err(e.to_string()),
        other => PyValueError::new_err(other.to_string()),
    }
}

/// Converts an `insertion` error into a Python `ValueError`.
pub fn insertion_err(e: insertion::InsertionError) -> PyErr {
    PyValueError::new_err(e.to_string())
}
