//! Bindings of the insertion model (`insertion` crate): every eye through every arm's path, and
//! one insertion with its trace. Arguments are checked for shape here; the core checks values
//! and names the first bad one. The GIL is released around the simulation.

use std::borrow::Cow;

use insertion::{eye_from_row, simulate, simulate_all, Path, Procedure};
use insertion::{EYE_COLUMNS, METRICS, MODES, TRACE};
use numpy::{
    PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2,
    PyReadonlyArray3, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{row_major, shape_err};
use crate::errors::insertion_err;

/// Mode codes (eyes, paths) and metrics (eyes, paths, metrics).
type RunOut<'py> = (Bound<'py, PyArray2<i64>>, Bound<'py, PyArray3<f64>>);
/// Mode code, metrics (m,) and trace (n, columns).
type TraceOut<'py> = (i64, Bound<'py, PyArray1<f64>>, Bound<'py, PyArray2<f64>>);

/// The column names of eye rows, outcome metrics, modes (by code) and trace rows.
#[pyfunction]
fn insertion_columns(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("eye", EYE_COLUMNS.to_vec())?;
    d.set_item("metrics", METRICS.to_vec())?;
    d.set_item("modes", MODES.to_vec())?;
    d.set_item("trace", TRACE.to_vec())?;
    Ok(d)
}

struct Paths<'a> {
    n: usize,
    axial: Cow<'a, [f64]>,
    commanded: Cow<'a, [f64]>,
    lateral: Cow<'a, [f64]>,
    roll: Cow<'a, [f64]>,
}

impl Paths<'_> {
    fn path(&self, i: usize, dt_s: f64) -> Path<'_> {
        let n = self.n;
        Path {
            dt_s,
            axial_um: &self.axial[i * n..(i + 1) * n],
            commanded_um: &self.commanded[i * n..(i + 1) * n],
            lateral_um: &self.lateral[2 * i * n..2 * (i + 1) * n],
            roll_rate_rad_s: &self.roll[i * n..(i + 1) * n],
        }
    }
}

/// Every eye (rows of `insertion_columns()["eye"]`) through every path; returns the mode codes
/// (eyes, paths) and the metrics (eyes, paths, metrics).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
#[pyo3(signature = (eyes, axial_um, commanded_um, lateral_um, roll_rate_rad_s, *, dt_s, tip_radius_um, slicing_share, karnopp_band_um_s, stop_latency_s, overtravel_um))]
fn insertion_run<'py>(
    py: Python<'py>,
    eyes: PyReadonlyArray2<'py, f64>,
    axial_um: PyReadonlyArray2<'py, f64>,
    commanded_um: PyReadonlyArray2<'py, f64>,
    lateral_um: PyReadonlyArray3<'py, f64>,
    roll_rate_rad_s: PyReadonlyArray2<'py, f64>,
    dt_s: f64,
    tip_radius_um: f64,
    slicing_share: f64,
    karnopp_band_um_s: f64,
    stop_latency_s: f64,
    overtravel_um: f64,
) -> PyResult<RunOut<'py>> {
    let (ne, ncol) = (eyes.shape()[0], eyes.shape()[1]);
    if ncol != EYE_COLUMNS.len() {
        return Err(shape_err(
            "eyes",
            format!("(eyes, {})", EYE_COLUMNS.len()),
            eyes.shape(),
        ));
    }
    let (np, n) = (axial_um.shape()[0], axial_um.shape()[1]);
    for (name, shape) in [
        ("commanded_um", commanded_um.shape()),
        ("roll_rate_rad_s", roll_rate_rad_s.shape()),
    ] {
        if shape != [np, n] {
            return Err(shape_err(name, format!("({np}, {n}) like axial_um"), shape));
        }
    }
    if lateral_um.shape() != [np, n, 2] {
        return Err(shape_err(
            "lateral_um",
            format!("({np}, {n}, 2)"),
            lateral_um.shape(),
        ));
    }
    let procedure = Procedure {
        tip_radius_um,
        slicing_share,
        karnopp_band_um_s,
        stop_latency_s,
        overtravel_um,
    };
    let rows = row_major(&eyes);
    let eyes = rows
        .chunks(ncol.max(1))
        .take(ne)
        .map(|r| eye_from_row(r, tip_radius_um))
        .collect::<Result<Vec<_>, _>>()
        .map_err(insertion_err)?;
    let data = Paths {
        n,
        axial: row_major(&axial_um),
        commanded: row_major(&commanded_um),
        lateral: row_major(&lateral_um),
        roll: row_major(&roll_rate_rad_s),
    };
    let paths: Vec<Path<'_>> = (0..np).map(|i| data.path(i, dt_s)).collect();
    let out = py
        .detach(|| simulate_all(&eyes, &paths, &procedure))
        .map_err(insertion_err)?;
    let codes: Vec<i64> = out.iter().map(|o| o.mode as i64).collect();
    let metrics: Vec<f64> = out.iter().flat_map(|o| o.metrics()).collect();
    Ok((
        PyArray1::from_vec(py, codes)
            .reshape([ne, np])?
            .into_any()
            .cast_into()?,
        PyArray1::from_vec(py, metrics)
            .reshape([ne, np, METRICS.len()])?
            .into_any()
            .cast_into()?,
    ))
}

/// One insertion of one eye row with its trace: (mode code, metrics (m,), trace (n, 7)).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
#[pyo3(signature = (eye, axial_um, commanded_um, lateral_um, roll_rate_rad_s, *, dt_s, tip_radius_um, slicing_share, karnopp_band_um_s, stop_latency_s, overtravel_um))]
fn insertion_trace<'py>(
    py: Python<'py>,
    eye: PyReadonlyArray1<'py, f64>,
    axial_um: PyReadonlyArray1<'py, f64>,
    commanded_um: PyReadonlyArray1<'py, f64>,
    lateral_um: PyReadonlyArray2<'py, f64>,
    roll_rate_rad_s: PyReadonlyArray1<'py, f64>,
    dt_s: f64,
    tip_radius_um: f64,
    slicing_share: f64,
    karnopp_band_um_s: f64,
    stop_latency_s: f64,
    overtravel_um: f64,
) -> PyResult<TraceOut<'py>> {
    let n = axial_um.len();
    if lateral_um.shape() != [n, 2] {
        return Err(shape_err(
            "lateral_um",
            format!("({n}, 2)"),
            lateral_um.shape(),
        ));
    }
    let procedure = Procedure {
        tip_radius_um,
        slicing_share,
        karnopp_band_um_s,
        stop_latency_s,
        overtravel_um,
    };
    let e = eye_from_row(&row_major(&eye), tip_radius_um).map_err(insertion_err)?;
    let (a, c, l, r) = (
        row_major(&axial_um),
        row_major(&commanded_um),
        row_major(&lateral_um),
        row_major(&roll_rate_rad_s),
    );
    let path = Path {
        dt_s,
        axial_um: &a,
        commanded_um: &c,
        lateral_um: &l,
        roll_rate_rad_s: &r,
    };
    let mut rows = Vec::with_capacity(n);
    let out = py
        .detach(|| simulate(&e, &procedure, &path, Some(&mut rows)))
        .map_err(insertion_err)?;
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    let nrows = rows.len();
    Ok((
        out.mode as i64,
        PyArray1::from_vec(py, out.metrics().to_vec()),
        PyArray1::from_vec(py, flat)
            .reshape([nrows, TRACE.len()])?
            .into_any()
            .cast_into()?,
    ))
}

/// Adds this area's functions to the `_core` module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(insertion_columns, m)?)?;
    m.add_function(wrap_pyfunction!(insertion_run, m)?)?;
    m.add_function(wrap_pyfunction!(insertion_trace, m)?)?;
    Ok(())
}
