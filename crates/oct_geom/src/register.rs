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

#[cfg(test)]
mod tests {
    use super::*;

    const SRC: [[f64; 3]; 4] = [
        [0.0, 0.0, 0.0],
        [10.0, 0.0, 0.0],
        [0.0, 20.0, 0.0],
        [0.0, 0.0, 30.0],
    ];

    #[test]
    fn three_points_spanning_a_plane_are_enough() {
        let r = Matrix3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
        let t = Vector3::new(1.0, 2.0, 3.0);
        let dst: Vec<[f64; 3]> = SRC[..3]
            .iter()
            .map(|p| (r * Vector3::from(*p) + t).into())
            .collect();
        let reg = register(&SRC[..3], &dst).unwrap();
        assert!((reg.rotation - r).norm() < 1e-12 && (reg.translation - t).norm() < 1e-12);
        let err = register(&SRC[..2], &dst[..2]).unwrap_err();
        assert!(matches!(err, OctError::Shape { name: "src", .. }), "{err}");
    }

    #[test]
    fn the_rms_is_that_of_the_residuals_left() {
        // the four points moved by +-1 along z alternately: no rigid motion undoes it
        let dst: Vec<[f64; 3]> = SRC
            .iter()
            .enumerate()
            .map(|(k, p)| [p[0], p[1], p[2] + if k % 2 == 0 { 1.0 } else { -1.0 }])
            .collect();
        let reg = register(&SRC, &dst).unwrap();
        let sq: f64 = SRC
            .iter()
            .zip(&dst)
            .map(|(s, d)| {
                (reg.rotation * Vector3::from(*s) + reg.translation - Vector3::from(*d))
                    .norm_squared()
            })
            .sum();
        assert!((reg.rms - (sq / 4.0).sqrt()).abs() < 1e-12, "{}", reg.rms);
        assert!(reg.rms > 0.1 && reg.rms < 1.0, "{}", reg.rms);
        // a small turn of the answer only makes it worse
        let nudge = nalgebra::Rotation3::from_euler_angles(1e-3, -1e-3, 1e-3).into_inner();
        let worse: f64 = SRC
            .iter()
            .zip(&dst)
            .map(|(s, d)| {
                (nudge * reg.rotation * Vector3::from(*s) + reg.translation - Vector3::from(*d))
                    .norm_squared()
            })
            .sum();
        assert!(worse > sq);
    }

    #[test]
    fn a_scale_applies_to_the_source_before_the_fit() {
        let dst: Vec<[f64; 3]> = SRC
            .iter()
            .map(|p| [p[0] * 1e-3 + 5.0, p[1] * 1e-3, p[2] * 1e-3 - 2.0])
            .collect();
        let reg = register_scaled(&SRC, &dst, 1e-3).unwrap();
        assert!((reg.rotation - Matrix3::identity()).norm() < 1e-9);
        assert!((reg.translation - Vector3::new(5.0, 0.0, -2.0)).norm() < 1e-12 && reg.rms < 1e-12);
    }

    #[test]
    fn bad_point_sets_are_refused_by_name() {
        let mut dst = SRC.to_vec();
        dst[2][1] = f64::NAN;
        let err = register(&SRC, &dst).unwrap_err();
        assert!(matches!(err, OctError::Value { name: "dst", .. }), "{err}");
        let err = register(&SRC, &SRC[..3]).unwrap_err();
        assert!(matches!(err, OctError::Shape { name: "dst", .. }), "{err}");
        assert!(
            err.to_string().contains("as many points as src (4)"),
            "{err}"
        );
        let same = [[1.0, 2.0, 3.0]; 4];
        let err = register(&same, &SRC).unwrap_err();
        assert!(err.to_string().contains("collinear or coincident"), "{err}");
    }
}
