//! Bindings of the kinematics area: `ilcrot._core.KinematicChain` (a frozen serial chain with
//! batched pose, tip, Jacobian and roll excursion) and the IRISS constants.
//!
//! Joint arrays arrive as `(m, n)` float64 (the Python layer turns `(n,)` into `(1, n)`); they
//! are borrowed when C-contiguous and copied otherwise, checked once, and the work runs with
//! the GIL released.

use std::borrow::Cow;

use ilc_core::{
    rigid_from_row_major, Chain, DhConvention, DhLink, IrissErrors, JacobianMethod, JointKind,
    Link, Step, IRISS_HOME, IRISS_TIP_DISTANCE_MM,
};
use numpy::{
    PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray2, PyReadonlyArray3,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::row_major;
use crate::errors::ilc_err;

fn kind(code: &str, i: usize) -> PyResult<JointKind> {
    match code {
        "R" => Ok(JointKind::Revolute),
        "P" => Ok(JointKind::Prismatic),
        other => Err(PyValueError::new_err(format!(
            "kinds[{i}]: expected \"R\" or \"P\", got {other:?}"
        ))),
    }
}

fn transform(
    name: &'static str,
    a: &PyReadonlyArray2<'_, f64>,
) -> PyResult<nalgebra::IsometryMatrix3<f64>> {
    if a.shape() != [4, 4] {
        return Err(PyValueError::new_err(format!(
            "{name}: expected shape (4, 4), got {:?}",
            a.shape()
        )));
    }
    rigid_from_row_major(name, &row_major(a)).map_err(ilc_err)
}

fn transforms(
    name: &'static str,
    a: &PyReadonlyArray3<'_, f64>,
    n: usize,
) -> PyResult<Vec<nalgebra::IsometryMatrix3<f64>>> {
    if a.shape() != [n, 4, 4] {
        return Err(PyValueError::new_err(format!(
            "{name}: expected shape ({n}, 4, 4), got {:?}",
            a.shape()
        )));
    }
    let v: Vec<f64> = a.as_array().iter().copied().collect();
    v.chunks_exact(16)
        .map(|m| rigid_from_row_major(name, m))
        .collect::<Result<_, _>>()
        .map_err(ilc_err)
}

/// A serial chain `T(q) = base · Π (A_i · M_i(s_i q_i + o_i) · B_i) · tool` (mm, rad).
#[pyclass(frozen, name = "KinematicChain", module = "ilcrot._core")]
pub struct KinematicChain {
    chain: Chain,
    label: String,
}

impl KinematicChain {
    /// The wrapped chain (used by the kinematic ILC bindings as their nominal tip model).
    pub(crate) fn chain(&self) -> &Chain {
        &self.chain
    }

    fn q_rows<'a>(&self, q: &'a PyReadonlyArray2<'_, f64>) -> PyResult<(usize, Cow<'a, [f64]>)> {
        let n = self.chain.n_joints();
        let shape = q.shape();
        if shape[1] != n {
            return Err(PyValueError::new_err(format!(
                "q: expected shape (m, {n}), got ({}, {})",
                shape[0], shape[1]
            )));
        }
        Ok((shape[0], row_major(q)))
    }

    fn method(&self, central: bool, step: Option<Vec<f64>>) -> PyResult<JacobianMethod> {
        let method = jacobian_method(central, step)?;
        method.check(self.chain.n_joints()).map_err(ilc_err)?;
        Ok(method)
    }
}

/// The Jacobian method a binding's `(central, step)` arguments ask for: analytic, or the
/// central difference with the automatic step, one step for every joint (`[h]`) or one per
/// joint. Shared by the kinematics and kinematic-ILC bindings.
pub(crate) fn jacobian_method(central: bool, step: Option<Vec<f64>>) -> PyResult<JacobianMethod> {
    Ok(match (central, step) {
        (false, None) => JacobianMethod::Analytic,
        (false, Some(_)) => {
            return Err(PyValueError::new_err(
                "step: only the central-difference Jacobian takes a step",
            ))
        }
        (true, None) => JacobianMethod::Central(Step::Auto),
        (true, Some(h)) if h.len() == 1 => JacobianMethod::Central(Step::Uniform(h[0])),
        (true, Some(h)) => JacobianMethod::Central(Step::PerJoint(h)),
    })
}

#[pymethods]
impl KinematicChain {
    /// A chain from Denavit-Hartenberg parameters (`modified=False`: standard, else Craig).
    #[staticmethod]
    #[pyo3(signature = (kinds, theta, d, a, alpha, modified, base, tool))]
    #[allow(clippy::too_many_arguments)]
    fn from_dh(
        kinds: Vec<String>,
        theta: Vec<f64>,
        d: Vec<f64>,
        a: Vec<f64>,
        alpha: Vec<f64>,
        modified: bool,
        base: PyReadonlyArray2<'_, f64>,
        tool: PyReadonlyArray2<'_, f64>,
    ) -> PyResult<Self> {
        let n = kinds.len();
        if [theta.len(), d.len(), a.len(), alpha.len()] != [n; 4] {
            return Err(PyValueError::new_err(format!(
                "theta, d, a, alpha: expected {n} values each, one per joint"
            )));
        }
        let mut links = Vec::with_capacity(n);
        for i in 0..n {
            links.push(DhLink {
                kind: kind(&kinds[i], i)?,
                theta: theta[i],
                d: d[i],
                a: a[i],
                alpha: alpha[i],
            });
        }
        let conv = if modified {
            DhConvention::Modified
        } else {
            DhConvention::Standard
        };
        let chain = Chain::from_dh(
            &links,
            conv,
            transform("base", &base)?,
            transform("tool", &tool)?,
        )
        .map_err(ilc_err)?;
        let label = format!("{} DH", if modified { "modified" } else { "standard" });
        Ok(KinematicChain { chain, label })
    }

    /// A chain in the general form: `before`/`after` are `(n, 4, 4)` rigid transforms.
    #[staticmethod]
    #[pyo3(signature = (kinds, before, after, scale, offset, base, tool))]
    fn from_links(
        kinds: Vec<String>,
        before: PyReadonlyArray3<'_, f64>,
        after: PyReadonlyArray3<'_, f64>,
        scale: Vec<f64>,
        offset: Vec<f64>,
        base: PyReadonlyArray2<'_, f64>,
        tool: PyReadonlyArray2<'_, f64>,
    ) -> PyResult<Self> {
        let n = kinds.len();
        if scale.len() != n || offset.len() != n {
            return Err(PyValueError::new_err(format!(
                "scale, offset: expected {n} values each, one per joint"
            )));
        }
        let (b, a) = (
            transforms("before", &before, n)?,
            transforms("after", &after, n)?,
        );
        let mut links = Vec::with_capacity(n);
        for (i, k) in kinds.iter().enumerate() {
            let mut l = Link::new(kind(k, i)?, b[i], a[i]);
            l.scale = scale[i];
            l.offset = offset[i];
            links.push(l);
        }
        let chain = Chain::new(links, transform("base", &base)?, transform("tool", &tool)?)
            .map_err(ilc_err)?;
        Ok(KinematicChain {
            chain,
            label: "general".into(),
        })
    }

    /// The IRISS: nominal when `errors` is None, else the true robot. `errors` maps each
    /// `IrissErrors` field name to its values (mm, rad).
    #[staticmethod]
    #[pyo3(signature = (tip_distance_mm, errors=None))]
    fn iriss(tip_distance_mm: f64, errors: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let (chain, label) = match errors {
            None => (Chain::iriss(tip_distance_mm), "IRISS nominal"),
            Some(d) => {
                let get = |k: &str| -> PyResult<Bound<'_, PyAny>> {
                    d.get_item(k)?.ok_or_else(|| {
                        PyValueError::new_err(format!("errors: missing field {k:?}"))
                    })
                };
                let e = IrissErrors {
                    joint_offsets: get("joint_offsets")?.extract()?,
                    q1_axis_offset_mm: get("q1_axis_offset_mm")?.extract()?,
                    q2_axis_offset_mm: get("q2_axis_offset_mm")?.extract()?,
                    q3_scale: get("q3_scale")?.extract()?,
                    q4_axis_offset_mm: get("q4_axis_offset_mm")?.extract()?,
                    q4_axis_tilt_rad: get("q4_axis_tilt_rad")?.extract()?,
                    tool_tip_offset_mm: get("tool_tip_offset_mm")?.extract()?,
                    tool_tilt_rad: get("tool_tilt_rad")?.extract()?,
                };
                (Chain::iriss_true(tip_distance_mm, &e), "IRISS true")
            }
        };
        let chain = chain.map_err(ilc_err)?;
        Ok(KinematicChain {
            chain,
            label: format!("{label}, tip {tip_distance_mm} mm beyond the RCM"),
        })
    }

    /// Number of joints.
    #[getter]
    fn n_joints(&self) -> usize {
        self.chain.n_joints()
    }

    /// Joint kinds, `"R"` or `"P"`, from the base.
    #[getter]
    fn joint_types(&self) -> Vec<&'static str> {
        self.chain.joint_kinds().map(JointKind::code).collect()
    }

    /// Tool poses, `(m, n)` → `(m, 4, 4)`.
    fn poses<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let (m, q) = self.q_rows(&q)?;
        let mut out = vec![0.0; 16 * m];
        py.detach(|| self.chain.poses_into(&q, &mut out))
            .map_err(ilc_err)?;
        PyArray1::from_vec(py, out).reshape([m, 4, 4])
    }

    /// Tips (tool frame origins, mm), `(m, n)` → `(m, 3)`.
    fn tips<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (m, q) = self.q_rows(&q)?;
        let mut out = vec![0.0; 3 * m];
        py.detach(|| self.chain.tips_into(&q, &mut out))
            .map_err(ilc_err)?;
        PyArray1::from_vec(py, out).reshape([m, 3])
    }

    /// Position Jacobians, `(m, n)` → `(m, 3, n)`; `central` picks the paper's central
    /// difference, with `step` (n,) per joint or the default `∛ε·max(1, |q_i|)`.
    #[pyo3(signature = (q, central=false, step=None))]
    fn jacobians<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray2<'py, f64>,
        central: bool,
        step: Option<Vec<f64>>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        Ok(self.tips_jacobians(py, q, central, step)?.1)
    }

    /// Tips and Jacobians in one pass: `((m, 3), (m, 3, n))`.
    #[pyo3(signature = (q, central=false, step=None))]
    #[allow(clippy::type_complexity)]
    fn tips_jacobians<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray2<'py, f64>,
        central: bool,
        step: Option<Vec<f64>>,
    ) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray3<f64>>)> {
        let method = self.method(central, step)?;
        let n = self.chain.n_joints();
        let (m, q) = self.q_rows(&q)?;
        let mut tips = vec![0.0; 3 * m];
        let mut jac = vec![0.0; 3 * n * m];
        py.detach(|| {
            self.chain
                .tips_jacobians_into(&q, &method, Some(&mut tips), &mut jac)
        })
        .map_err(ilc_err)?;
        Ok((
            PyArray1::from_vec(py, tips).reshape([m, 3])?,
            PyArray1::from_vec(py, jac).reshape([m, 3, n])?,
        ))
    }

    /// Peak tip displacement (mm) over a roll of revolute joint `joint` by `[0, range_rad]`
    /// from each pose, `(m, n)` → `(m,)` (exact: twice the distance from tip to the axis).
    fn roll_excursion<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray2<'py, f64>,
        joint: usize,
        range_rad: f64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let n = self.chain.n_joints();
        let (_, q) = self.q_rows(&q)?;
        self.chain.check_batch(&q).map_err(ilc_err)?;
        let out = py
            .detach(|| {
                q.chunks_exact(n)
                    .map(|qk| self.chain.roll_excursion(qk, joint, range_rad))
                    .collect::<Result<Vec<_>, _>>()
            })
            .map_err(ilc_err)?;
        Ok(PyArray1::from_vec(py, out))
    }

    fn __repr__(&self) -> String {
        format!(
            "KinematicChain({}, joints {:?})",
            self.label,
            self.joint_types().concat()
        )
    }
}

/// The default true-robot errors (the 850 µm roll orbit), field name → values.
#[pyfunction]
fn iriss_default_errors(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    errors_dict(py, &IrissErrors::DEFAULT)
}

/// `errors` as the dict `KinematicChain.iriss` takes (and `IrissErrors(**d)` in Python).
pub(crate) fn errors_dict<'py>(py: Python<'py>, e: &IrissErrors) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("joint_offsets", e.joint_offsets.to_vec())?;
    d.set_item("q1_axis_offset_mm", e.q1_axis_offset_mm.to_vec())?;
    d.set_item("q2_axis_offset_mm", e.q2_axis_offset_mm.to_vec())?;
    d.set_item("q3_scale", e.q3_scale)?;
    d.set_item("q4_axis_offset_mm", e.q4_axis_offset_mm.to_vec())?;
    d.set_item("q4_axis_tilt_rad", e.q4_axis_tilt_rad.to_vec())?;
    d.set_item("tool_tip_offset_mm", e.tool_tip_offset_mm.to_vec())?;
    d.set_item("tool_tilt_rad", e.tool_tilt_rad.to_vec())?;
    Ok(d)
}

/// The rotation matrix (3, 3) of a rotation vector `rotvec` (3,) (axis × angle, rad):
/// Rodrigues' formula (`ilc_core::rotation`).
#[pyfunction]
fn rotation_from_rotvec<'py>(
    py: Python<'py>,
    rotvec: numpy::PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    if rotvec.shape() != [3] {
        return Err(PyValueError::new_err(format!(
            "rotvec: expected shape (3,), got {:?}",
            rotvec.shape()
        )));
    }
    let v = rotvec.as_array();
    let r = ilc_core::rotation::rotation_from_rotvec(&nalgebra::Vector3::new(v[0], v[1], v[2]))
        .map_err(ilc_err)?;
    let rows: Vec<f64> = (0..3)
        .flat_map(|i| (0..3).map(move |j| r[(i, j)]))
        .collect();
    PyArray1::from_vec(py, rows).reshape([3, 3])
}

/// Adds this area's functions and classes to the `_core` module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<KinematicChain>()?;
    m.add_function(wrap_pyfunction!(rotation_from_rotvec, m)?)?;
    m.add_function(wrap_pyfunction!(iriss_default_errors, m)?)?;
    m.add("IRISS_HOME", pyo3::types::PyTuple::new(m.py(), IRISS_HOME)?)?;
    m.add("IRISS_TIP_DISTANCE_MM", IRISS_TIP_DISTANCE_MM)?;
    Ok(())
}
