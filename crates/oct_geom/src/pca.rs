//! Principal component analysis of a 3-D point cloud.
//!
//! The covariance is the unbiased sample covariance, `C = sum (p - m)(p - m)^T / (N - 1)`
//! (as `numpy.cov`), decomposed as `C = A^T diag(var) A` with the rows of `A` the principal
//! axes by falling variance. Signs are fixed so results are reproducible: the first two axes
//! have their largest-magnitude component positive and the third is their cross product
//! (a right-handed frame).

use crate::error::{OctError, Result};
use nalgebra::{Matrix3, Vector3};

/// Mean, principal axes (rows, by falling variance) and variances of a point cloud.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pca {
    /// Centroid of the points.
    pub mean: Vector3<f64>,
    /// Principal axes as rows, unit, by falling variance; a right-handed frame.
    pub axes: Matrix3<f64>,
    /// Variances along the axes (units squared), falling.
    pub variances: Vector3<f64>,
}

/// Checks a point list: at least `min` points, all finite.
pub fn check_points(points: &[[f64; 3]], name: &'static str, min: usize) -> Result<()> {
    if points.len() < min {
        return Err(OctError::Shape {
            name,
            expected: format!("at least {min} points of shape (N, 3)"),
            got: format!("{} points", points.len()),
        });
    }
    if let Some(i) = points.iter().position(|p| p.iter().any(|v| !v.is_finite())) {
        return Err(OctError::Value {
            name,
            reason: format!("point {i} is not finite: {:?}", points[i]),
        });
    }
    Ok(())
}

/// The PCA of `points` (at least 2, finite).
pub fn pca(points: &[[f64; 3]]) -> Result<Pca> {
    check_points(points, "points", 2)?;
    let n = points.len() as f64;
    let mean = points
        .iter()
        .fold(Vector3::zeros(), |m, p| m + Vector3::from(*p))
        / n;
    let mut cov = Matrix3::zeros();
    for p in points {
        let d = Vector3::from(*p) - mean;
        cov += d * d.transpose();
    }
    cov /= n - 1.0;
    let eig = cov.symmetric_eigen();
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let mut rows = [Vector3::zeros(); 3];
    for (r, &o) in order.iter().enumerate().take(2) {
        let v: Vector3<f64> = eig.eigenvectors.column(o).into_owned();
        rows[r] = fix_sign(v.normalize());
    }
    rows[2] = rows[0].cross(&rows[1]).normalize();
    let axes = Matrix3::from_rows(&[
        rows[0].transpose(),
        rows[1].transpose(),
        rows[2].transpose(),
    ]);
    let variances = Vector3::new(
        eig.eigenvalues[order[0]].max(0.0),
        eig.eigenvalues[order[1]].max(0.0),
        eig.eigenvalues[order[2]].max(0.0),
    );
    Ok(Pca {
        mean,
        axes,
        variances,
    })
}

/// Flips `v` so that its largest-magnitude component is positive.
pub fn fix_sign(v: Vector3<f64>) -> Vector3<f64> {
    let k = v.iamax();
    if v[k] < 0.0 {
        -v
    } else {
        v
    }
}
