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
