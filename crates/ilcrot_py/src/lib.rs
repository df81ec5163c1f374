//! PyO3 bindings of `ilc_core`, `oct_geom` and `insertion`, built by maturin into `ilcrot._core`.
//!
//! Bindings only: each Python entry point checks its arguments, converts arrays, releases the GIL
//! around heavy work and maps core errors onto Python exceptions. No numerics live here.
//! Each area registers its functions from its own module.

use pyo3::prelude::*;

mod arrays;
mod dynamic;
mod envelope;
mod errors;
mod filters;
mod identify;
mod kinematic_ilc;
mod kinematics;
mod oct;
mod oct_results;
mod trials;

/// The native core of ilcrot.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    kinematics::register(m)?;
    filters::register(m)?;
    dynamic::register(m)?;
    kinematic_ilc::register(m)?;
    identify::register(m)?;
    envelope::register(m)?;
    oct::register(m)?;
    trials::register(m)?;
    Ok(())
}
