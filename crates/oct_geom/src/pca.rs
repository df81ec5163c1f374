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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fix_sign_makes_the_largest_component_positive() {
        let v = fix_sign(Vector3::new(0.2, -0.9, 0.3));
        assert_eq!(v, Vector3::new(-0.2, 0.9, -0.3));
        let u = Vector3::new(-0.2, 0.9, -0.3);
        assert_eq!(fix_sign(u), u);
        // a tie goes to the first largest component (nalgebra's iamax)
        assert_eq!(
            fix_sign(Vector3::new(-1.0, 1.0, 0.0)),
            Vector3::new(1.0, -1.0, 0.0)
        );
    }

    #[test]
    fn check_points_wants_at_least_min_finite_points() {
        let pts = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]];
        assert!(check_points(&pts, "p", 3).is_ok());
        assert!(check_points(&pts[..2], "p", 3).is_err());
        assert!(check_points(&pts[..1], "p", 1).is_ok());
        assert!(check_points(&[], "p", 0).is_ok());
        let bad = [[0.0, 0.0, 0.0], [1.0, f64::NAN, 0.0]];
        let err = check_points(&bad, "p", 2).unwrap_err().to_string();
        assert!(err.contains("point 1"), "{err}");
        assert!(pca(&pts[..1]).is_err());
        assert!(pca(&pts[..2]).is_ok());
    }

    /// Points along x, spread twice as wide along -y as along z: the axes by falling variance,
    /// signs fixed, right-handed; variances as numpy.cov gives them (ddof = 1).
    #[test]
    fn pca_orders_axes_and_fixes_their_signs() {
        let mut pts = Vec::new();
        for i in 0..5 {
            let t = i as f64 - 2.0;
            pts.push([10.0 * t + 1.0, 0.0, 0.0]);
            pts.push([1.0, -2.0 * t, 0.0]);
            pts.push([1.0, 0.0, 0.5 * t]);
        }
        let r = pca(&pts).unwrap();
        assert!(
            (r.mean - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-12,
            "{:?}",
            r.mean
        );
        // sum of squares / (N - 1): 1000/14, 40/14, 2.5/14
        let want = Vector3::new(1000.0 / 14.0, 40.0 / 14.0, 2.5 / 14.0);
        assert!((r.variances - want).norm() < 1e-9, "{:?}", r.variances);
        let x = r.axes.row(0).transpose();
        let y = r.axes.row(1).transpose();
        let z = r.axes.row(2).transpose();
        assert!((x - Vector3::x()).norm() < 1e-9, "{x:?}");
        assert!((y - Vector3::y()).norm() < 1e-9, "{y:?}");
        assert!((z - Vector3::z()).norm() < 1e-9, "{z:?}");
        // the same cloud mirrored: the same axes (the signs do not follow the data)
        let mirrored: Vec<[f64; 3]> = pts.iter().map(|p| [-p[0], -p[1], -p[2]]).collect();
        let m = pca(&mirrored).unwrap();
        assert!((m.axes - r.axes).norm() < 1e-9);
        assert!((m.mean + r.mean).norm() < 1e-12);
    }
}
