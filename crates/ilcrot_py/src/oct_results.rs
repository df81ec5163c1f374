//! The OCT bindings' result classes: the tip, the fitted cylinder and the rigid transform,
//! frozen and owning their data, with readable reprs.

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray2};

use crate::arrays::points_of;
use pyo3::prelude::*;

/// The needle tip found in a volume, with the figures that say how far to trust it.
#[pyclass(frozen, name = "TipResult", module = "ilcrot.oct")]
pub struct PyTipResult(pub(crate) oct_geom::TipResult);

#[pymethods]
impl PyTipResult {
    /// Tip position (µm, scan frame), shape (3,).
    #[getter]
    fn tip_um<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.0.tip_um)
    }
    /// Unit axis pointing from the shaft to the tip, shape (3,).
    #[getter]
    fn axis<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.0.axis)
    }
    /// Fitted shaft radius (µm).
    #[getter]
    fn radius_um(&self) -> f64 {
        self.0.radius_um
    }
    /// Points of the tool's surface used.
    #[getter]
    fn n_points(&self) -> usize {
        self.0.n_points
    }
    /// RMS distance of the inliers from the cylinder (µm).
    #[getter]
    fn residual_um(&self) -> f64 {
        self.0.residual_um
    }
    /// Fraction of the tool's points that fit the cylinder.
    #[getter]
    fn inlier_fraction(&self) -> f64 {
        self.0.inlier_fraction
    }
    /// Strong-echo threshold used (the volume's units, dB).
    #[getter]
    fn threshold(&self) -> f64 {
        self.0.threshold
    }
    /// Noise floor: mode of the volume's histogram (dB).
    #[getter]
    fn noise_floor(&self) -> f64 {
        self.0.noise_floor
    }
    /// Noise spread: mode minus 5th percentile (dB).
    #[getter]
    fn noise_spread(&self) -> f64 {
        self.0.noise_spread
    }
    /// Angular coverage of the visible arc about the axis (degrees).
    #[getter]
    fn arc_deg(&self) -> f64 {
        self.0.arc_deg
    }
    /// Extent of the fitted points along the axis (µm).
    #[getter]
    fn length_um(&self) -> f64 {
        self.0.length_um
    }
    /// Connected components of tool echoes (1 for a clean scan).
    #[getter]
    fn n_components(&self) -> usize {
        self.0.n_components
    }
    /// Fraction of all tool echoes in the chosen component.
    #[getter]
    fn component_fraction(&self) -> f64 {
        self.0.component_fraction
    }
    /// Whether exactly one end of the tool touches the boundary (else: both, deeper end = tip).
    #[getter]
    fn shaft_at_boundary(&self) -> bool {
        self.0.shaft_at_boundary
    }
    /// Fraction of the tool's echoes with a shadow beneath (metal is opaque).
    #[getter]
    fn shadow_fraction(&self) -> f64 {
        self.0.shadow_fraction
    }
    fn __repr__(&self) -> String {
        let t = &self.0;
        format!(
            "TipResult(tip_um=[{:.2}, {:.2}, {:.2}], axis=[{:.4}, {:.4}, {:.4}], radius_um={:.2}, n_points={}, \
             residual_um={:.2}, inlier_fraction={:.3}, arc_deg={:.0}, threshold={:.2})",
            t.tip_um[0], t.tip_um[1], t.tip_um[2], t.axis[0], t.axis[1], t.axis[2], t.radius_um, t.n_points,
            t.residual_um, t.inlier_fraction, t.arc_deg, t.threshold
        )
    }
}

/// A fitted cylinder: `.inliers` is a boolean mask over the input points.
#[pyclass(frozen, name = "Cylinder", module = "ilcrot.oct")]
pub struct PyCylinder(pub(crate) oct_geom::Cylinder);

#[pymethods]
impl PyCylinder {
    /// Point on the axis nearest the inliers' centroid, shape (3,).
    #[getter]
    fn point<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.0.point.as_slice())
    }
    /// Unit axis (largest-magnitude component positive), shape (3,).
    #[getter]
    fn axis<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.0.axis.as_slice())
    }
    /// Radius (the points' unit).
    #[getter]
    fn radius(&self) -> f64 {
        self.0.radius
    }
    /// RMS residual of the inliers (the points' unit).
    #[getter]
    fn rms(&self) -> f64 {
        self.0.rms
    }
    /// Robust scale of the residuals (1.4826 MAD).
    #[getter]
    fn scale(&self) -> f64 {
        self.0.scale
    }
    /// Boolean mask, shape (N,): points within 3 robust scales of the surface.
    #[getter]
    fn inliers<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        PyArray1::from_slice(py, &self.0.inliers)
    }
    /// Angular coverage of the inliers about the axis (degrees).
    #[getter]
    fn arc_deg(&self) -> f64 {
        self.0.arc_deg
    }
    fn __repr__(&self) -> String {
        let c = &self.0;
        let n_in = c.inliers.iter().filter(|&&b| b).count();
        format!(
            "Cylinder(point=[{:.4}, {:.4}, {:.4}], axis=[{:.5}, {:.5}, {:.5}], radius={:.4}, rms={:.4}, inliers={}/{})",
            c.point[0], c.point[1], c.point[2], c.axis[0], c.axis[1], c.axis[2], c.radius, c.rms, n_in, c.inliers.len()
        )
    }
}

/// A rigid transform `dst ~ src @ rotation.T + translation`.
#[pyclass(frozen, name = "Rigid", module = "ilcrot.oct")]
pub struct PyRigid {
    pub(crate) inner: oct_geom::Rigid,
    pub(crate) src_scale: f64,
}

#[pymethods]
impl PyRigid {
    /// Proper rotation (det +1), shape (3, 3).
    #[getter]
    fn rotation<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let r = &self.inner.rotation;
        Array2::from_shape_fn((3, 3), |(i, j)| r[(i, j)]).into_pyarray(py)
    }
    /// Translation (units of dst), shape (3,).
    #[getter]
    fn translation<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.translation.as_slice())
    }
    /// RMS residual (units of dst).
    #[getter]
    fn rms(&self) -> f64 {
        self.inner.rms
    }
    /// Scale applied to src before the rotation (1, or 1e-3 for µm -> mm).
    #[getter]
    fn scale(&self) -> f64 {
        self.src_scale
    }
    /// Maps points (N, 3) or (3,) of the source frame: `scale * p @ R.T + t`.
    fn apply<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let pts = points_of(&points, "points")?;
        let (r, t, k) = (
            &self.inner.rotation,
            &self.inner.translation,
            self.src_scale,
        );
        let out = Array2::from_shape_fn((pts.len(), 3), |(i, d)| {
            let p = nalgebra::Vector3::from(pts[i]) * k;
            (r * p + t)[d]
        });
        Ok(out.into_pyarray(py))
    }
    fn __repr__(&self) -> String {
        let r = &self.inner.rotation;
        let t = &self.inner.translation;
        format!(
            "Rigid(rotation=[[{:.5}, {:.5}, {:.5}], [{:.5}, {:.5}, {:.5}], [{:.5}, {:.5}, {:.5}]], translation=[{:.5}, {:.5}, {:.5}], rms={:.4e}, scale={})",
            r[(0, 0)], r[(0, 1)], r[(0, 2)], r[(1, 0)], r[(1, 1)], r[(1, 2)], r[(2, 0)], r[(2, 1)], r[(2, 2)], t[0], t[1], t[2], self.inner.rms, self.src_scale
        )
    }
}
