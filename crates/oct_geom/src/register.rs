//! Rigid registration of corresponding point sets: Kabsch / Umeyama without scale.
//!
//! Finds the rotation R and translation t minimising `sum |R s_i + t - d_i|^2`: with centred
//! sets and `H = sum (s_i - s_mean)(d_i - d_mean)^T = U S V^T`, `R = V diag(1, 1, sign) U^T`
//! where `sign = sign(det(V U^T))` is the reflection guard (Umeyama 1991, eq. 39-40): R is
//! always a proper rotation, even when the best orthogonal map would be a mirror.

use crate::error::{OctError, Result};
use crate::pca::check_points;
use nalgebra::{Matrix3, Vector3};

/// A rigid transform `d = R s + t`, with the RMS of its residuals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rigid {
    /// Proper rotation (det +1).
    pub rotation: Matrix3<f64>,
    /// Translation (units of `dst`).
    pub translation: Vector3<f64>,
    /// Root mean square of `|R s_i + t - d_i|` (units of `dst`).
    pub rms: f64,
}

/// Registers `src` onto `dst` (same length, at least 3 non-collinear points), each point of
/// `src` scaled by `src_scale` first (1e-3 maps µm onto mm).
pub fn register_scaled(src: &[[f64; 3]], dst: &[[f64; 3]], src_scale: f64) -> Result<Rigid> {
    check_points(src, "src", 3)?;
    check_points(dst, "dst", 3)?;
    if src.len() != dst.len() {
        return Err(OctError::Shape {
            name: "dst",
            expected: format!("as many points as src ({})", src.len()),
            got: format!("{} points", dst.len()),
        });
    }
    let n = src.len() as f64;
    let s: Vec<Vector3<f64>> = src.iter().map(|p| Vector3::from(*p) * src_scale).collect();
    let d: Vec<Vector3<f64>> = dst.iter().map(|p| Vector3::from(*p)).collect();
    let sm = s.iter().sum::<Vector3<f64>>() / n;
    let dm = d.iter().sum::<Vector3<f64>>() / n;
    let mut h = Matrix3::zeros();
    for (a, b) in s.iter().zip(&d) {
        h += (a - sm) * (b - dm).transpose();
    }
    let svd = h.svd(true, true);
    let (Some(u), Some(vt)) = (svd.u, svd.v_t) else {
        return Err(OctError::Value {
            name: "src",
            reason: "SVD of the cross-covariance failed".into(),
        });
    };
    let sv = svd.singular_values;
    let spread = s.iter().map(|p| (p - sm).norm_squared()).sum::<f64>();
    if sv[1].is_nan() || sv[1] <= 1e-10 * sv[0].max(f64::MIN_POSITIVE) || spread <= 0.0 {
        return Err(OctError::Value {
            name: "src",
            reason:
                "the points are collinear or coincident; give at least 3 points that span a plane"
                    .into(),
        });
    }
    let v = vt.transpose();
    let sign = (v * u.transpose()).determinant().signum();
    let r = v * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, sign)) * u.transpose();
    let t = dm - r * sm;
    let sq = s
        .iter()
        .zip(&d)
        .map(|(a, b)| (r * a + t - b).norm_squared())
        .sum::<f64>();
    Ok(Rigid {
        rotation: r,
        translation: t,
        rms: (sq / n).sqrt(),
    })
}

/// Registers `src` onto `dst`: `dst ~ src @ R.T + t`.
pub fn register(src: &[[f64; 3]], dst: &[[f64; 3]]) -> Result<Rigid> {
    register_scaled(src, dst, 1.0)
}

/// The OCT-to-robot registration, the one place where µm meets mm: from tip positions seen by
/// the OCT (`points_um`, µm, scan frame) and the same tips in the robot frame (`points_mm`),
/// the transform with `p_mm = R (1e-3 p_um) + t_mm`; `rms` is in mm.
pub fn register_oct_to_robot(points_um: &[[f64; 3]], points_mm: &[[f64; 3]]) -> Result<Rigid> {
    register_scaled(points_um, points_mm, 1e-3)
}
