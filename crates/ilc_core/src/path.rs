//! The paper's *path error* (Fig. 8): the distance from each point of an executed tip path to
//! the closest point of the desired path, "effectively ignoring pure delay effects".

use crate::error::{IlcError, Result};
use rayon::prelude::*;

/// Distance from `p` to the segment `a + t·(b − a)`, `t ∈ [0, 1]` (a point for `a = b`).
fn to_segment(p: [f64; 3], a: [f64; 3], b: [f64; 3]) -> f64 {
    let ab = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let ap = [p[0] - a[0], p[1] - a[1], p[2] - a[2]];
    let len2 = ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2];
    let t = if len2 > 0.0 {
        ((ap[0] * ab[0] + ap[1] * ab[1] + ap[2] * ab[2]) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let d = [ap[0] - t * ab[0], ap[1] - t * ab[1], ap[2] - t * ab[2]];
    (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
}

fn points(name: &'static str, flat: &[f64]) -> Result<Vec<[f64; 3]>> {
    if flat.is_empty() || !flat.len().is_multiple_of(3) {
        return Err(IlcError::Shape {
            name,
            expected: "a path of shape (n, 3) with n >= 1".into(),
            got: format!("{} values", flat.len()),
        });
    }
    if flat.iter().any(|v| !v.is_finite()) {
        return Err(IlcError::Value {
            name,
            reason: "expected finite coordinates, got NaN or infinity".into(),
        });
    }
    Ok(flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
}

/// Distance from every point of `actual` to the polyline through `desired`, both row-major
/// `(n, 3)` in one unit; exhaustive over the segments, so timing plays no part (a path followed
/// late but exactly has zero path error).
///
/// ```
/// use ilc_core::path::path_error;
/// let d = path_error(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0], &[0.5, 2.0, 0.0, 3.0, 0.0, 0.0]).unwrap();
/// assert_eq!(d, vec![2.0, 2.0]);
/// ```
pub fn path_error(desired: &[f64], actual: &[f64]) -> Result<Vec<f64>> {
    let d = points("desired", desired)?;
    let a = points("actual", actual)?;
    let nearest = |p: &[f64; 3]| -> f64 {
        if d.len() == 1 {
            return to_segment(*p, d[0], d[0]);
        }
        d.windows(2)
            .map(|w| to_segment(*p, w[0], w[1]))
            .fold(f64::INFINITY, f64::min)
    };
    Ok(a.par_iter().map(nearest).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance from `p` to the segment `[a, b]` by the independent closed form
    /// `|ap × ab| / |ab|` where the foot of the perpendicular lies inside, else the nearer end.
    fn reference(p: [f64; 3], a: [f64; 3], b: [f64; 3]) -> f64 {
        let sub = |u: [f64; 3], v: [f64; 3]| [u[0] - v[0], u[1] - v[1], u[2] - v[2]];
        let dot = |u: [f64; 3], v: [f64; 3]| u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
        let (ab, ap, bp) = (sub(b, a), sub(p, a), sub(p, b));
        if dot(ap, ab) <= 0.0 {
            return dot(ap, ap).sqrt();
        }
        if dot(bp, ab) >= 0.0 {
            return dot(bp, bp).sqrt();
        }
        let cross = [
            ap[1] * ab[2] - ap[2] * ab[1],
            ap[2] * ab[0] - ap[0] * ab[2],
            ap[0] * ab[1] - ap[1] * ab[0],
        ];
        (dot(cross, cross) / dot(ab, ab)).sqrt()
    }

    #[test]
    fn the_distance_to_a_segment_is_the_perpendicular_inside_and_the_nearer_end_outside() {
        // A skew segment (every coordinate differs) and points whose feet fall before, inside
        // and past it, off-axis in all three coordinates (achieved: agreement ~1e-15).
        let (a, b) = ([0.3, -1.2, 2.5], [2.1, 0.7, -0.4]);
        let points = [
            [1.0, 0.5, 1.5],   // foot inside
            [1.7, -0.9, 0.2],  // foot inside, other side
            [-2.0, -3.0, 4.0], // before a
            [4.0, 2.0, -3.0],  // past b
        ];
        let mut seen_inside = 0;
        for p in points {
            let want = reference(p, a, b);
            let got = to_segment(p, a, b);
            assert!((got - want).abs() < 1e-12, "{p:?}: {got} vs {want}");
            let to_ends = reference(p, a, a).min(reference(p, b, b));
            if want < to_ends - 1e-6 {
                seen_inside += 1;
            }
        }
        assert_eq!(seen_inside, 2, "both interior cases must beat the ends");
        // Hand value: (0, 3, 4) above the middle of the x-axis segment [0, 2]: 5.
        assert_eq!(to_segment([1.0, 3.0, 4.0], [0.0; 3], [2.0, 0.0, 0.0]), 5.0);
        // Past the end: from (5, 0, 4) to b = (2, 0, 0): 5.
        assert_eq!(to_segment([5.0, 0.0, 4.0], [0.0; 3], [2.0, 0.0, 0.0]), 5.0);
        // A degenerate segment is its point.
        assert_eq!(
            to_segment([1.0, 2.0, 2.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
            2.0 * 2f64.sqrt()
        );
    }

    #[test]
    fn path_error_is_the_distance_to_the_nearest_segment_of_the_polyline() {
        // An L-shaped desired path: (0,0,0) → (2,0,0) → (2,2,0).
        let desired = [0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 2.0, 2.0, 0.0];
        let actual = [
            1.0, -0.5, 0.0, // 0.5 below the first leg
            2.5, 1.0, 0.0, // 0.5 right of the second leg
            2.0, 3.0, 0.0, // 1 past the end
            1.0, 1.0, 1.0, // √2 from the interior of either leg
            2.0, 2.0, 0.0, // on the path
        ];
        let d = path_error(&desired, &actual).unwrap();
        let want = [0.5, 0.5, 1.0, 2f64.sqrt(), 0.0];
        assert_eq!(d.len(), want.len());
        for (g, w) in d.iter().zip(want) {
            assert!((g - w).abs() < 1e-15, "{d:?}");
        }
    }

    #[test]
    fn a_single_point_or_repeated_points_are_a_valid_desired_path() {
        // One point: the distance to it.
        let d = path_error(&[1.0, 1.0, 1.0], &[1.0, 4.0, 5.0, 1.0, 1.0, 1.0]).unwrap();
        assert_eq!(d, vec![5.0, 0.0]);
        // A repeated point is a zero-length segment: its distance is still finite and exact.
        let d = path_error(&[1.0, 1.0, 1.0, 1.0, 1.0, 1.0], &[1.0, 4.0, 5.0]).unwrap();
        assert_eq!(d, vec![5.0]);
        // A zero-length segment in a longer path does not poison the others.
        let desired = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3.0, 0.0, 0.0];
        assert_eq!(path_error(&desired, &[2.0, 0.0, 1.0]).unwrap(), vec![1.0]);
    }

    #[test]
    fn malformed_paths_are_refused_naming_the_argument() {
        let ok = [0.0, 0.0, 0.0];
        let cases: [(&[f64], &[f64], &str); 6] = [
            (&[], &ok, "desired"),
            (&ok, &[], "actual"),
            (&[0.0, 0.0], &ok, "desired"),
            (&ok, &[0.0, 0.0, 0.0, 1.0], "actual"),
            (&[0.0, f64::NAN, 0.0], &ok, "desired"),
            (&ok, &[0.0, 0.0, f64::INFINITY], "actual"),
        ];
        for (desired, actual, name) in cases {
            let err = path_error(desired, actual).unwrap_err().to_string();
            assert!(err.starts_with(&format!("{name}:")), "{err}");
        }
        assert_eq!(
            points("desired", &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]).unwrap(),
            vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]
        );
    }
}
