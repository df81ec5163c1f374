//! The shape of a body along the field: its ends, and the apex where a shaft meets its own
//! mirror image at the zero delay.

use crate::body::{Grid, Point, MIN_BODY};

/// The body's lateral principal direction (unit) and each point's position along it.
fn along(pts: &[Point]) -> Vec<f64> {
    let n = pts.len().max(1) as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.xy[0]).sum::<f64>() / n,
        pts.iter().map(|p| p.xy[1]).sum::<f64>() / n,
    );
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in pts {
        let (dx, dy) = (p.xy[0] - mx, p.xy[1] - my);
        (sxx, sxy, syy) = (sxx + dx * dx, sxy + dx * dy, syy + dy * dy);
    }
    let theta = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let u = [theta.cos(), theta.sin()];
    pts.iter()
        .map(|p| p.xy[0] * u[0] + p.xy[1] * u[1])
        .collect()
}

/// A shaft that rises above the zero delay folds back as its mirror image: the two meet at
/// the top of the field in a V. Split a body whose shallowest point touches the top and whose
/// depth grows away from it on both sides there; otherwise keep it whole.
pub(crate) fn split_at_apex(pts: Vec<Point>, g: &Grid) -> Vec<Vec<Point>> {
    let t = along(&pts);
    let Some(apex) = (0..pts.len()).min_by(|&a, &b| pts[a].z.total_cmp(&pts[b].z)) else {
        return vec![pts];
    };
    let band = 2.0 * g.dxy[0].max(g.dxy[1]);
    let near_top = pts[apex].z <= g.depth_um[0] + g.jump_um;
    let side_depth = |left: bool| {
        let sel: Vec<f64> = (0..pts.len())
            .filter(|&k| {
                if left {
                    t[k] < t[apex] - band
                } else {
                    t[k] > t[apex] + band
                }
            })
            .map(|k| pts[k].z)
            .collect();
        (sel.len(), sel.iter().sum::<f64>() / sel.len().max(1) as f64)
    };
    let ((nl, zl), (nr, zr)) = (side_depth(true), side_depth(false));
    // Both arms deeper than the apex on average (a straight shaft leaving through the top has
    // its shallowest point at one end, so one side is empty).
    let rise = 20.0;
    if !(near_top
        && nl >= MIN_BODY
        && nr >= MIN_BODY
        && zl > pts[apex].z + rise
        && zr > pts[apex].z + rise)
    {
        return vec![pts];
    }
    let t_apex = t[apex];
    let (mut left, mut right) = (Vec::new(), Vec::new());
    for (p, tk) in pts.into_iter().zip(t) {
        if tk <= t_apex {
            left.push(p);
        } else {
            right.push(p);
        }
    }
    vec![left, right]
}

/// How many of the body's two ends (along its lateral principal direction) leave the field.
pub(crate) fn ends_leaving(pts: &[Point], g: &Grid) -> u8 {
    let t = along(pts);
    let band = 2.0 * g.dxy[0].max(g.dxy[1]);
    let lo = t.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = t.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let touches =
        |near: &dyn Fn(f64) -> bool| pts.iter().zip(&t).any(|(p, &tk)| near(tk) && p.edge);
    u8::from(touches(&|tk| tk <= lo + band)) + u8::from(touches(&|tk| tk >= hi - band))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::tests::{point, rows, G};
    use crate::body::Point;

    #[test]
    fn positions_along_a_slanted_body_are_distances_along_its_line() {
        // 15 points 7 um apart on a line 30 degrees from x: the principal direction is the
        // line's, so neighbours are 7 um apart along it (not 7 cos 30 along x)
        let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
        let pts: Vec<Point> = (0..15)
            .map(|k| Point {
                xy: [40.0 + 7.0 * k as f64 * c, 25.0 + 7.0 * k as f64 * s],
                ..point(0, 0, 100.0, false)
            })
            .collect();
        let t = along(&pts);
        for w in t.windows(2) {
            // achieved 1e-14
            assert!(((w[1] - w[0]).abs() - 7.0).abs() < 1e-12, "{t:?}");
        }
        // and through the origin: the projection of each point on the direction
        assert!((t[0] - (40.0 * c + 25.0 * s)).abs() < 1e-12, "{}", t[0]);
    }

    #[test]
    fn a_v_splits_only_when_each_arm_on_its_own_rises_past_the_apex() {
        // two rows of A-scans along x; the apex at i = 10 touching the top; one arm rising
        // 10 um an A-scan, the other 2 um (its mean beyond the band 13 um above the apex, under
        // the 20 um asked): whole, whichever side is the shallow one
        let body = |left: f64, right: f64| {
            rows(move |i| {
                let d = i as f64 - 10.0;
                10.0 + if d < 0.0 { -left * d } else { right * d }
            })
        };
        assert_eq!(split_at_apex(body(10.0, 10.0), &G).len(), 2);
        assert_eq!(split_at_apex(body(2.0, 10.0), &G).len(), 1);
        assert_eq!(split_at_apex(body(10.0, 2.0), &G).len(), 1);
    }

    #[test]
    fn each_arm_counts_only_its_points_beyond_two_pixels_of_the_apex() {
        // two rows along x, the apex at i = k0: the left arm beyond the 20 um band is i < k0 - 2
        let v = |k0: f64| rows(move |i| 10.0 + 10.0 * (i as f64 - k0).abs());
        // apex at 8: 6 A-scans (12 points) left of the band, enough; at 7: 5 (10), too few
        assert_eq!(split_at_apex(v(8.0), &G).len(), 2);
        assert_eq!(split_at_apex(v(7.0), &G).len(), 1);
    }
}
