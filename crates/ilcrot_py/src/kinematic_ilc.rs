//! Bindings of the kinematic ILC area: the batched update over a grid (the paper's inner loop
//! on the nominal chain), the learned Jacobian correction, the convergence condition, the DLS
//! inverse and the table interpolation. Arrays are float64, checked once here; the work runs
//! with the GIL released. The Python layer (`ilcrot.kinematic`) adds the friendly checks.

use ilc_core::broyden::{contraction, fit_jacobian_corrections, update_grid_corrected, SecantPair};
use ilc_core::dls::{dls_inverse, DlsOptions};
use ilc_core::grid::Axis;
use ilc_core::interp::{Method, Table};
use ilc_core::kinematic_ilc::UpdateOptions;
use ilc_core::IlcError;
use nalgebra::{Matrix3, Vector3, Vector4};
use numpy::{
    PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2,
    PyReadonlyArray3, PyUntypedArrayMethods,
};
use pyo3::prelude::*;

use crate::arrays::{check_finite, row_major, shape_err};
use crate::errors::ilc_err;
use crate::kinematics::{jacobian_method, KinematicChain};

fn mat3(v: &[f64]) -> Matrix3<f64> {
    Matrix3::from_row_slice(v)
}

fn push_mat3(out: &mut Vec<f64>, m: &Matrix3<f64>) {
    for r in 0..3 {
        for c in 0..3 {
            out.push(m[(r, c)]);
        }
    }
}

/// Every grid point's update (arrays over points, row-major).
#[pyclass(frozen, name = "KinematicUpdate", module = "ilcrot._core")]
pub struct KinematicUpdate {
    m: usize,
    q: Vec<f64>,
    dq: Vec<f64>,
    gain: Vec<f64>,
    condition: Vec<f64>,
    damping: Vec<f64>,
    inner_iterations: Vec<u64>,
    residual_mm: Vec<f64>,
    converged: Vec<bool>,
}

#[pymethods]
impl KinematicUpdate {
    /// Joints for the next iteration, (m, 4).
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        PyArray1::from_vec(py, self.q.clone()).reshape([self.m, 4])
    }
    /// δq over q1..q3, (m, 3) (rad, rad, mm).
    #[getter]
    fn dq<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        PyArray1::from_vec(py, self.dq.clone()).reshape([self.m, 3])
    }
    /// Linearised learning gain L = α·J⁺ at the starting joints, (m, 3, 3).
    #[getter]
    fn gain<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<f64>>> {
        PyArray1::from_vec(py, self.gain.clone()).reshape([self.m, 3, 3])
    }
    /// Condition number of the Jacobian used, (m,).
    #[getter]
    fn condition<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.condition.clone())
    }
    /// Largest DLS damping used, (m,) (0: exact inverse).
    #[getter]
    fn damping<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.damping.clone())
    }
    /// Inner Newton steps, (m,).
    #[getter]
    fn inner_iterations<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u64>> {
        PyArray1::from_vec(py, self.inner_iterations.clone())
    }
    /// Final inner-loop residual (mm), (m,).
    #[getter]
    fn residual_mm<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.residual_mm.clone())
    }
    /// Whether each inner loop reached its tolerance, (m,).
    #[getter]
    fn converged<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        PyArray1::from_vec(py, self.converged.clone())
    }
    fn __repr__(&self) -> String {
        let worst = self.condition.iter().copied().fold(0.0, f64::max);
        let damped = self.damping.iter().filter(|d| **d > 0.0).count();
        let unconverged = self.converged.iter().filter(|c| !**c).count();
        format!(
            "KinematicUpdate(points={}, max_condition={worst:.3e}, damped={damped}, \
             unconverged={unconverged})",
            self.m
        )
    }
}

/// One kinematic ILC update at every grid point (paper: δq = α·J_nom⁻¹·e, iterated on the
/// nominal model). `correction` (m, 3, 3), if given, is the learned Δ = J* − J_nom per point.
#[pyfunction]
#[pyo3(signature = (robot, q, error_mm, learning_gain, central=true, step=None,
    condition_limit=None, damping=None, tolerance_mm=None, max_inner_iterations=None,
    correction=None))]
#[allow(clippy::too_many_arguments)]
fn kinematic_update<'py>(
    py: Python<'py>,
    robot: PyRef<'py, KinematicChain>,
    q: PyReadonlyArray2<'py, f64>,
    error_mm: PyReadonlyArray2<'py, f64>,
    learning_gain: f64,
    central: bool,
    step: Option<Vec<f64>>,
    condition_limit: Option<f64>,
    damping: Option<f64>,
    tolerance_mm: Option<f64>,
    max_inner_iterations: Option<usize>,
    correction: Option<PyReadonlyArray3<'py, f64>>,
) -> PyResult<KinematicUpdate> {
    let m = q.shape()[0];
    if q.shape()[1] != 4 {
        return Err(shape_err("q", "(m, 4)".into(), q.shape()));
    }
    if error_mm.shape() != [m, 3] {
        return Err(shape_err("error_mm", format!("({m}, 3)"), error_mm.shape()));
    }
    let qv = row_major(&q);
    let ev = row_major(&error_mm);
    check_finite("q", &qv)?;
    check_finite("error_mm", &ev)?;
    let cv = match &correction {
        Some(c) => {
            if c.shape() != [m, 3, 3] {
                return Err(shape_err("correction", format!("({m}, 3, 3)"), c.shape()));
            }
            let v = row_major(c);
            check_finite("correction", &v)?;
            Some(v)
        }
        None => None,
    };
    let method = jacobian_method(central, step)?;
    // Unset options take the core's defaults (`UpdateOptions::default`), defined there only.
    let d = UpdateOptions::default();
    let options = UpdateOptions {
        learning_gain,
        method,
        dls: DlsOptions {
            condition_limit: condition_limit.unwrap_or(d.dls.condition_limit),
            max_damping: damping.unwrap_or(d.dls.max_damping),
        },
        tolerance_mm: tolerance_mm.unwrap_or(d.tolerance_mm),
        max_inner_iterations: max_inner_iterations.unwrap_or(d.max_inner_iterations),
    };
    options.validate().map_err(ilc_err)?;
    let qs: Vec<Vector4<f64>> = qv.chunks_exact(4).map(Vector4::from_row_slice).collect();
    let es: Vec<Vector3<f64>> = ev.chunks_exact(3).map(Vector3::from_row_slice).collect();
    let deltas: Option<Vec<Matrix3<f64>>> = cv.map(|c| c.chunks_exact(9).map(mat3).collect());
    let chain = robot.chain();
    let ups = py
        .detach(|| update_grid_corrected(chain, &qs, &es, deltas.as_deref(), &options))
        .map_err(ilc_err)?;
    let mut out = KinematicUpdate {
        m,
        q: Vec::with_capacity(4 * m),
        dq: Vec::with_capacity(3 * m),
        gain: Vec::with_capacity(9 * m),
        condition: Vec::with_capacity(m),
        damping: Vec::with_capacity(m),
        inner_iterations: Vec::with_capacity(m),
        residual_mm: Vec::with_capacity(m),
        converged: Vec::with_capacity(m),
    };
    for u in &ups {
        out.q.extend_from_slice(u.q.as_slice());
        out.dq.extend_from_slice(u.dq.as_slice());
        push_mat3(&mut out.gain, &u.gain);
        out.condition.push(u.condition);
        out.damping.push(u.damping);
        out.inner_iterations.push(u.inner_iterations as u64);
        out.residual_mm.push(u.residual_mm);
        out.converged.push(u.converged);
    }
    Ok(out)
}

/// Learned Jacobian corrections Δ (m, 3, 3) from secant pairs `dq` (p, 3) and `residual_mm`
/// (p, 3), pooled per grid point with `weights` (m, p); `excitation_floor_mm2` is the per-pair
/// ridge that keeps noise-driven steps from biasing it; see `ilc_core::broyden`.
#[pyfunction]
fn jacobian_correction<'py>(
    py: Python<'py>,
    dq: PyReadonlyArray2<'py, f64>,
    residual_mm: PyReadonlyArray2<'py, f64>,
    weights: PyReadonlyArray2<'py, f64>,
    scale: PyReadonlyArray1<'py, f64>,
    regularization_mm2: f64,
    excitation_floor_mm2: f64,
) -> PyResult<Bound<'py, PyArray3<f64>>> {
    let p = dq.shape()[0];
    if dq.shape()[1] != 3 {
        return Err(shape_err("dq", "(p, 3)".into(), dq.shape()));
    }
    if residual_mm.shape() != [p, 3] {
        return Err(shape_err(
            "residual_mm",
            format!("({p}, 3)"),
            residual_mm.shape(),
        ));
    }
    if weights.shape()[1] != p {
        return Err(shape_err("weights", format!("(m, {p})"), weights.shape()));
    }
    if scale.shape() != [3] {
        return Err(shape_err("scale", "(3,)".into(), scale.shape()));
    }
    let m = weights.shape()[0];
    let (dqv, rv, wv, sv) = (
        row_major(&dq),
        row_major(&residual_mm),
        row_major(&weights),
        row_major(&scale),
    );
    let pairs: Vec<SecantPair> = (0..p)
        .map(|i| SecantPair {
            dq: Vector3::from_row_slice(&dqv[3 * i..3 * i + 3]),
            residual_mm: Vector3::from_row_slice(&rv[3 * i..3 * i + 3]),
        })
        .collect();
    let s = Vector3::from_row_slice(&sv);
    let deltas = py
        .detach(|| {
            fit_jacobian_corrections(m, &pairs, &wv, &s, regularization_mm2, excitation_floor_mm2)
        })
        .map_err(ilc_err)?;
    let mut out = Vec::with_capacity(9 * m);
    for d in &deltas {
        push_mat3(&mut out, d);
    }
    PyArray1::from_vec(py, out).reshape([m, 3, 3])
}

/// ‖I − J*·L‖₂ per point for `j_star` and `gain`, both (m, 3, 3): < 1 converges.
#[pyfunction]
fn convergence_contraction<'py>(
    py: Python<'py>,
    j_star: PyReadonlyArray3<'py, f64>,
    gain: PyReadonlyArray3<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let m = j_star.shape()[0];
    if j_star.shape()[1..] != [3, 3] {
        return Err(shape_err("j_star", "(m, 3, 3)".into(), j_star.shape()));
    }
    if gain.shape() != [m, 3, 3] {
        return Err(shape_err("gain", format!("({m}, 3, 3)"), gain.shape()));
    }
    let (jv, gv) = (row_major(&j_star), row_major(&gain));
    let out = (0..m)
        .map(|i| contraction(&mat3(&jv[9 * i..9 * i + 9]), &mat3(&gv[9 * i..9 * i + 9])))
        .collect::<Result<Vec<_>, IlcError>>()
        .map_err(ilc_err)?;
    Ok(PyArray1::from_vec(py, out))
}

/// Damped least-squares inverses of `j` (m, 3, 3): (inverse (m, 3, 3), condition (m,),
/// damping (m,)).
#[pyfunction]
#[pyo3(signature = (j, condition_limit=None, damping=None))]
#[allow(clippy::type_complexity)]
fn dls_inverse_batch<'py>(
    py: Python<'py>,
    j: PyReadonlyArray3<'py, f64>,
    condition_limit: Option<f64>,
    damping: Option<f64>,
) -> PyResult<(
    Bound<'py, PyArray3<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
)> {
    let m = j.shape()[0];
    if j.shape()[1..] != [3, 3] {
        return Err(shape_err("j", "(m, 3, 3)".into(), j.shape()));
    }
    let jv = row_major(&j);
    let d = DlsOptions::default();
    let opts = DlsOptions {
        condition_limit: condition_limit.unwrap_or(d.condition_limit),
        max_damping: damping.unwrap_or(d.max_damping),
    };
    let res = (0..m)
        .map(|i| dls_inverse(&mat3(&jv[9 * i..9 * i + 9]), &opts))
        .collect::<Result<Vec<_>, IlcError>>()
        .map_err(ilc_err)?;
    let mut inv = Vec::with_capacity(9 * m);
    for r in &res {
        push_mat3(&mut inv, &r.inverse);
    }
    Ok((
        PyArray1::from_vec(py, inv).reshape([m, 3, 3])?,
        PyArray1::from_vec(py, res.iter().map(|r| r.condition).collect()),
        PyArray1::from_vec(py, res.iter().map(|r| r.damping).collect()),
    ))
}

/// Interpolates `values` (n_depth, n_roll, c) on the grid at the pairs (`depth_mm`, `roll_rad`)
/// (n,) each; returns (c, n). `hermite` picks the C¹ bicubic Hermite, else bilinear.
#[pyfunction]
#[pyo3(signature = (depth_nodes_mm, roll_nodes_rad, values, depth_mm, roll_rad, hermite=false))]
fn interpolate_table<'py>(
    py: Python<'py>,
    depth_nodes_mm: Vec<f64>,
    roll_nodes_rad: Vec<f64>,
    values: PyReadonlyArray3<'py, f64>,
    depth_mm: PyReadonlyArray1<'py, f64>,
    roll_rad: PyReadonlyArray1<'py, f64>,
    hermite: bool,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (nd, nr) = (depth_nodes_mm.len(), roll_nodes_rad.len());
    let c = values.shape()[2];
    if values.shape()[..2] != [nd, nr] {
        return Err(shape_err(
            "values",
            format!("({nd}, {nr}, c)"),
            values.shape(),
        ));
    }
    let depth = Axis::new("depth_mm", depth_nodes_mm).map_err(ilc_err)?;
    let roll = Axis::new("roll_rad", roll_nodes_rad).map_err(ilc_err)?;
    let table = Table::new(depth, roll, c, row_major(&values).into_owned()).map_err(ilc_err)?;
    let (d, r) = (row_major(&depth_mm), row_major(&roll_rad));
    let method = if hermite {
        Method::Hermite
    } else {
        Method::Bilinear
    };
    let n = d.len();
    let out = py
        .detach(|| table.eval_many(&d, &r, method))
        .map_err(ilc_err)?;
    PyArray1::from_vec(py, out).reshape([c, n])
}

/// Adds this area's functions and classes to the `_core` module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<KinematicUpdate>()?;
    m.add_function(wrap_pyfunction!(kinematic_update, m)?)?;
    m.add_function(wrap_pyfunction!(jacobian_correction, m)?)?;
    m.add_function(wrap_pyfunction!(convergence_contraction, m)?)?;
    m.add_function(wrap_pyfunction!(dls_inverse_batch, m)?)?;
    m.add_function(wrap_pyfunction!(interpolate_table, m)?)?;
    Ok(())
}
