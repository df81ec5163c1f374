//! Bindings of the OCT area: tip extraction, cylinder fit, PCA, registration, forward model.
//!
//! Volumes arrive as float32 arrays in any memory order. A volume whose axes are a permutation
//! of a dense buffer (C order, Fortran order, the (x, y, z) view of Thorlabs' Z-fastest data)
//! is borrowed without a copy; anything else (negative or gapped strides) is copied once.

use crate::arrays::points_of;
use crate::errors::{oct_err, DegenerateFit, ToolNotFound};
use crate::oct_results::{PyCylinder, PyRigid, PyTipResult};
use numpy::ndarray::{Array2, ArrayView3};
use numpy::{Element, IntoPyArray, PyArray1, PyArray2, PyReadonlyArray2, PyReadonlyArray3};
use oct_geom::{OctError, Samples};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use std::collections::HashMap;

/// Sample types a volume may arrive in without a conversion.
trait Sample: Element + Copy {
    fn samples(data: &[Self]) -> Samples<'_>;
}

impl Sample for f32 {
    fn samples(data: &[Self]) -> Samples<'_> {
        Samples::F32(data)
    }
}

impl Sample for u8 {
    fn samples(data: &[Self]) -> Samples<'_> {
        Samples::U8(data)
    }
}

impl Sample for u16 {
    fn samples(data: &[Self]) -> Samples<'_> {
        Samples::U16(data)
    }
}

/// The core's error with its argument names (`src`, `dst`) replaced by the caller's.
fn renamed(e: OctError, names: &[(&'static str, &'static str)]) -> OctError {
    let rename = |name: &'static str| {
        names
            .iter()
            .find(|(core, _)| *core == name)
            .map_or(name, |&(_, ours)| ours)
    };
    match e {
        OctError::Shape {
            name,
            expected,
            got,
        } => OctError::Shape {
            name: rename(name),
            expected: expected.replace("src", names.first().map_or("src", |n| n.1)),
            got,
        },
        OctError::Value { name, reason } => OctError::Value {
            name: rename(name),
            reason,
        },
        other => other,
    }
}

/// Runs `f` on a borrowed (or, for gapped strides, copied) view of `vol`.
fn with_volume<T: Sample, R>(
    vol: ArrayView3<'_, T>,
    voxel_um: [f64; 3],
    f: impl FnOnce(&oct_geom::VolumeView<'_>) -> R,
) -> PyResult<R> {
    let shape = [vol.shape()[0], vol.shape()[1], vol.shape()[2]];
    let strides = vol.strides();
    let mut order = [0usize, 1, 2];
    order.sort_by_key(|&d| std::cmp::Reverse(strides[d]));
    let permuted = vol.permuted_axes(order);
    let owned;
    let (data, mem_shape, perm) = match permuted.to_slice() {
        Some(s) => (
            s,
            [shape[order[0]], shape[order[1]], shape[order[2]]],
            order,
        ),
        None => {
            owned = vol.as_standard_layout().into_owned();
            let s = owned
                .as_slice()
                .ok_or_else(|| PyValueError::new_err("volume: could not lay out the array"))?;
            (s, shape, [0, 1, 2])
        }
    };
    let mut axis_strides = [0usize; 3];
    let c_strides = [mem_shape[1] * mem_shape[2], mem_shape[2], 1];
    for (p, &d) in perm.iter().enumerate() {
        axis_strides[d] = c_strides[p];
    }
    let view = oct_geom::VolumeView::of(T::samples(data), shape, axis_strides, voxel_um)
        .map_err(oct_err)?;
    Ok(f(&view))
}

/// Needle tip of a volume (x, y, z) of float32, uint8 or uint16 samples with voxel size
/// `voxel_um` (dx, dy, dz).
#[pyfunction]
#[pyo3(signature = (volume, voxel_um, threshold=None, radius_prior_um=None))]
fn oct_extract_tip(
    py: Python<'_>,
    volume: &Bound<'_, PyAny>,
    voxel_um: [f64; 3],
    threshold: Option<f32>,
    radius_prior_um: Option<(f64, f64)>,
) -> PyResult<PyTipResult> {
    let opts = oct_geom::TipOptions {
        threshold,
        radius_prior_um,
    };
    let run = |v: &oct_geom::VolumeView<'_>| oct_geom::extract_tip(v, &opts);
    let res = if let Ok(a) = volume.extract::<PyReadonlyArray3<'_, f32>>() {
        let view = a.as_array();
        py.detach(|| with_volume(view, voxel_um, run))?
    } else if let Ok(a) = volume.extract::<PyReadonlyArray3<'_, u8>>() {
        let view = a.as_array();
        py.detach(|| with_volume(view, voxel_um, run))?
    } else if let Ok(a) = volume.extract::<PyReadonlyArray3<'_, u16>>() {
        let view = a.as_array();
        py.detach(|| with_volume(view, voxel_um, run))?
    } else {
        return Err(pyo3::exceptions::PyTypeError::new_err(
            "volume: expected a 3-D float32, uint8 or uint16 array",
        ));
    };
    res.map(PyTipResult).map_err(oct_err)
}

/// Robust cylinder fit of points (N, 3).
#[pyfunction]
#[pyo3(signature = (points, radius_prior=None, axis_hint=None))]
fn oct_fit_cylinder(
    py: Python<'_>,
    points: PyReadonlyArray2<'_, f64>,
    radius_prior: Option<(f64, f64)>,
    axis_hint: Option<[f64; 3]>,
) -> PyResult<PyCylinder> {
    let pts = points_of(&points, "points")?;
    let opts = oct_geom::FitOptions {
        radius_prior,
        axis_hint,
    };
    py.detach(|| oct_geom::fit_cylinder(&pts, &opts))
        .map(PyCylinder)
        .map_err(oct_err)
}

/// PCA of points (N, 3): (mean (3,), axes (3, 3) rows by falling variance, variances (3,)).
#[pyfunction]
#[allow(clippy::type_complexity)]
fn oct_pca<'py>(
    py: Python<'py>,
    points: PyReadonlyArray2<'py, f64>,
) -> PyResult<(
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<f64>>,
)> {
    let pts = points_of(&points, "points")?;
    let p = oct_geom::pca(&pts).map_err(oct_err)?;
    let axes = Array2::from_shape_fn((3, 3), |(i, j)| p.axes[(i, j)]);
    Ok((
        PyArray1::from_slice(py, p.mean.as_slice()),
        axes.into_pyarray(py),
        PyArray1::from_slice(py, p.variances.as_slice()),
    ))
}

/// Rigid registration `dst ~ src @ R.T + t` (Kabsch with a reflection guard).
#[pyfunction]
fn oct_register(
    src: PyReadonlyArray2<'_, f64>,
    dst: PyReadonlyArray2<'_, f64>,
) -> PyResult<PyRigid> {
    let (s, d) = (points_of(&src, "src")?, points_of(&dst, "dst")?);
    oct_geom::register(&s, &d)
        .map(|inner| PyRigid {
            inner,
            src_scale: 1.0,
        })
        .map_err(oct_err)
}

/// OCT-to-robot registration: `p_mm ~ 1e-3 * p_um @ R.T + t_mm`.
#[pyfunction]
fn oct_register_oct_to_robot(
    points_um: PyReadonlyArray2<'_, f64>,
    points_mm: PyReadonlyArray2<'_, f64>,
) -> PyResult<PyRigid> {
    let (s, d) = (
        points_of(&points_um, "points_um")?,
        points_of(&points_mm, "points_mm")?,
    );
    oct_geom::register_oct_to_robot(&s, &d)
        .map(|inner| PyRigid {
            inner,
            src_scale: 1e-3,
        })
        .map_err(|e| oct_err(renamed(e, &[("src", "points_um"), ("dst", "points_mm")])))
}

/// Renders a tool volume: dB as float32, or 8-bit log intensity, shape (nx, ny, nz). See
/// `ilcrot.oct.simulate_volume`.
#[pyfunction]
#[pyo3(signature = (tip_um, axis, shape, voxel_um, seed, params, as_uint8=false))]
#[allow(clippy::too_many_arguments)]
fn oct_simulate_volume<'py>(
    py: Python<'py>,
    tip_um: [f64; 3],
    axis: [f64; 3],
    shape: [usize; 3],
    voxel_um: [f64; 3],
    seed: u64,
    params: HashMap<String, f64>,
    as_uint8: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let named: Vec<(&str, f64)> = params.iter().map(|(k, &v)| (k.as_str(), v)).collect();
    let model = oct_geom::ScanModel::from_params(shape, voxel_um, seed, &named).map_err(oct_err)?;
    let needle = oct_geom::needle_in_volume(tip_um, axis, shape, voxel_um, &named);
    let data = py
        .detach(|| oct_geom::simulate(&needle, &model))
        .map_err(oct_err)?;
    let dims = (shape[0], shape[1], shape[2]);
    let bad_shape = |e: numpy::ndarray::ShapeError| PyValueError::new_err(format!("shape: {e}"));
    if as_uint8 {
        let a = &model.artefacts;
        let lo = model.noise_floor_db + a.window_low_db;
        let hi = model.noise_floor_db + a.full_scale_db;
        if !hi.is_finite() {
            return Err(PyValueError::new_err(
                "full_scale_db: 8-bit output needs a finite full scale (the window's top)",
            ));
        }
        let q = py.detach(|| oct_geom::artefacts::quantize_u8(&data, lo, hi));
        let arr = numpy::ndarray::Array1::from_vec(q)
            .into_shape_with_order(dims)
            .map_err(bad_shape)?;
        return Ok(arr.into_pyarray(py).into_any());
    }
    let arr = numpy::ndarray::Array1::from_vec(data)
        .into_shape_with_order(dims)
        .map_err(bad_shape)?;
    Ok(arr.into_pyarray(py).into_any())
}

/// Adds this area's functions and classes to the `_core` module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ToolNotFound", m.py().get_type::<ToolNotFound>())?;
    m.add("DegenerateFit", m.py().get_type::<DegenerateFit>())?;
    m.add_class::<PyTipResult>()?;
    m.add_class::<PyCylinder>()?;
    m.add_class::<PyRigid>()?;
    m.add_function(wrap_pyfunction!(oct_extract_tip, m)?)?;
    m.add_function(wrap_pyfunction!(oct_fit_cylinder, m)?)?;
    m.add_function(wrap_pyfunction!(oct_pca, m)?)?;
    m.add_function(wrap_pyfunction!(oct_register, m)?)?;
    m.add_function(wrap_pyfunction!(oct_register_oct_to_robot, m)?)?;
    m.add_function(wrap_pyfunction!(oct_simulate_volume, m)?)?;
    Ok(())
}
