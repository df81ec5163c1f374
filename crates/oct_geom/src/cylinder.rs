//! Robust least-squares cylinder fit, built for the partial arcs that OCT sees.
//!
//! Only the top (at most 180°) of a needle's shaft faces the beam, so an algebraic fit is
//! biased and RANSAC on three points (pyransac3d) is unstable. Here the geometric residual of
//! point p to the cylinder (point c, unit axis a, radius R) is
//!
//! `r(p) = |(p - c) - ((p - c) . a) a| - R`                                        (1)
//!
//! minimised by iteratively reweighted Gauss-Newton over the five free parameters (two axis
//! tilts, two offsets of c normal to a, R) with Tukey's biweight on a MAD scale, so that
//! outliers get zero weight. Starting points: each principal axis of the cloud (the PCA of the
//! paper), with a least-median circle in the plane normal to it; the start with the smallest
//! median residual wins. An optional radius prior (mean, sigma) adds `(R - R0)^2 / sigma^2`;
//! sigma 0 holds the radius at R0 (a tool of known radius).
//!
//! Degenerate points are refused ([`OctError::Degenerate`]), not fitted: points on a line
//! (the second principal variance vanishes against the first), points that a plane fits about
//! as well as the cylinder (no curvature to fit; without a radius prior), and a radius so
//! large against the points' spread across the axis that the arc is flat.

use crate::error::{OctError, Result};
use crate::pca::{check_points, fix_sign, pca, Pca};
use crate::speckle::{mix, open_unit, Stream};
use nalgebra::{Matrix5, Vector3, Vector5};

/// Tukey's biweight constant (95 % efficiency under Gaussian noise), in MAD-scale units.
const TUKEY_C: f64 = 4.685;
/// A point is an inlier when its residual is within this many robust scales.
pub const INLIER_SCALES: f64 = 3.0;
const ITERATIONS: usize = 25;
const CIRCLE_TRIALS: u64 = 96;
/// Starts whose least-median circle is worse than this factor times the best are not refined.
const START_SLACK: f64 = 3.0;
/// Collinear: the second principal variance below this fraction of the first.
const COLLINEAR: f64 = 1e-10;
/// Planar: the inliers' RMS distance from their best plane within this factor of the
/// cylinder's RMS residual.
const PLANAR: f64 = 1.5;
/// Flat arc: a radius beyond this many times the inliers' extent across the axis (an arc of
/// under ~3°).
const FLAT_ARC: f64 = 20.0;

/// Options of [`fit_cylinder`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FitOptions {
    /// Prior on the radius: (mean, standard deviation), the points' unit; a deviation of 0
    /// holds the radius at the mean.
    pub radius_prior: Option<(f64, f64)>,
    /// A known approximate axis to start from (tried first, besides the principal axes).
    pub axis_hint: Option<[f64; 3]>,
}

/// A fitted cylinder.
#[derive(Debug, Clone, PartialEq)]
pub struct Cylinder {
    /// The axis point nearest the inliers' centroid.
    pub point: Vector3<f64>,
    /// Unit axis, sign fixed so that its largest-magnitude component is positive.
    pub axis: Vector3<f64>,
    /// Radius (the points' unit).
    pub radius: f64,
    /// RMS of the inliers' residuals (1).
    pub rms: f64,
    /// Robust scale of the residuals (1.4826 MAD).
    pub scale: f64,
    /// Per point: within [`INLIER_SCALES`] robust scales of the surface.
    pub inliers: Vec<bool>,
    /// Angular coverage of the inliers about the axis (degrees, 360 minus the largest gap).
    pub arc_deg: f64,
}

struct State {
    c: Vector3<f64>,
    a: Vector3<f64>,
    r: f64,
}

/// Two unit vectors completing `a` to an orthonormal frame.
fn frame(a: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let helper = if a.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let e1 = a.cross(&helper).normalize();
    (e1, a.cross(&e1))
}

#[inline]
fn residual(p: &Vector3<f64>, s: &State) -> f64 {
    let d = p - s.c;
    (d - s.a * d.dot(&s.a)).norm() - s.r
}

fn median_abs(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.iter_mut().for_each(|x| *x = x.abs());
    let m = v.len() / 2;
    *v.select_nth_unstable_by(m, f64::total_cmp).1
}

/// Least-median circle in the plane normal to `a`: the best of seeded three-point circles.
fn circle_start(
    pts: &[Vector3<f64>],
    a: Vector3<f64>,
    centroid: Vector3<f64>,
) -> Option<(f64, State)> {
    let (e1, e2) = frame(&a);
    let uv: Vec<(f64, f64)> = pts
        .iter()
        .map(|p| ((p - centroid).dot(&e1), (p - centroid).dot(&e2)))
        .collect();
    let n = uv.len() as u64;
    let probe: Vec<usize> = (0..uv.len()).step_by((uv.len() / 400).max(1)).collect();
    let mut best: Option<(f64, f64, f64, f64)> = None;
    let mut res = Vec::with_capacity(probe.len());
    for t in 0..CIRCLE_TRIALS {
        let pick = |k: u64| (open_unit(mix(t, Stream::Surface, k)) * n as f64) as usize;
        let (p, q, r) = (
            uv[pick(3 * t) % uv.len()],
            uv[pick(3 * t + 1) % uv.len()],
            uv[pick(3 * t + 2) % uv.len()],
        );
        let det = 2.0 * (p.0 * (q.1 - r.1) + q.0 * (r.1 - p.1) + r.0 * (p.1 - q.1));
        if det.abs() < 1e-12 {
            continue;
        }
        let (sp, sq, sr) = (
            p.0 * p.0 + p.1 * p.1,
            q.0 * q.0 + q.1 * q.1,
            r.0 * r.0 + r.1 * r.1,
        );
        let cx = (sp * (q.1 - r.1) + sq * (r.1 - p.1) + sr * (p.1 - q.1)) / det;
        let cy = (sp * (r.0 - q.0) + sq * (p.0 - r.0) + sr * (q.0 - p.0)) / det;
        let rad = ((p.0 - cx).powi(2) + (p.1 - cy).powi(2)).sqrt();
        res.clear();
        res.extend(
            probe
                .iter()
                .map(|&k| ((uv[k].0 - cx).powi(2) + (uv[k].1 - cy).powi(2)).sqrt() - rad),
        );
        let score = median_abs(&mut res);
        if best.is_none_or(|b| score < b.0) {
            best = Some((score, cx, cy, rad));
        }
    }
    best.map(|(score, cx, cy, r)| {
        let c = centroid + e1 * cx + e2 * cy;
        (score, State { c, a, r })
    })
}

/// Iteratively reweighted Gauss-Newton on (1) from `s`; returns the final robust scale.
fn refine(pts: &[Vector3<f64>], s: &mut State, prior: Option<(f64, f64)>) -> f64 {
    let mut res = vec![0.0; pts.len()];
    let mut scale = f64::INFINITY;
    let extent = pts
        .iter()
        .map(|p| (p - s.c).norm())
        .fold(0.0, f64::max)
        .max(1e-300);
    if let Some((r0, sigma)) = prior {
        if sigma == 0.0 {
            s.r = r0;
        }
    }
    for _ in 0..ITERATIONS {
        for (r, p) in res.iter_mut().zip(pts) {
            *r = residual(p, s);
        }
        let mut tmp = res.clone();
        scale = (1.4826 * median_abs(&mut tmp)).max(1e-12 * extent);
        let cut = TUKEY_C * scale;
        let (e1, e2) = frame(&s.a);
        let mut jtj = Matrix5::<f64>::zeros();
        let mut jtr = Vector5::<f64>::zeros();
        for (p, &r) in pts.iter().zip(&res) {
            if r.abs() >= cut {
                continue;
            }
            let w = (1.0 - (r / cut).powi(2)).powi(2);
            let d = p - s.c;
            let along = d.dot(&s.a);
            let perp = d - s.a * along;
            let rho = perp.norm().max(1e-300);
            let nrm = perp / rho;
            let j = Vector5::new(
                -along * nrm.dot(&e1),
                -along * nrm.dot(&e2),
                -nrm.dot(&e1),
                -nrm.dot(&e2),
                -1.0,
            );
            jtj += j * j.transpose() * w;
            jtr += j * (w * r);
        }
        match prior {
            // sigma 0: the radius is held at r0
            Some((r0, 0.0)) => {
                s.r = r0;
                for d in 0..5 {
                    jtj[(4, d)] = 0.0;
                    jtj[(d, 4)] = 0.0;
                }
                jtj[(4, 4)] = 1.0;
                jtr[4] = 0.0;
            }
            Some((r0, sigma)) => {
                let k = (scale / sigma).powi(2);
                jtj[(4, 4)] += k;
                jtr[4] += k * (s.r - r0);
            }
            None => {}
        }
        let damp = 1e-9 * jtj.trace().max(1e-300);
        for d in 0..5 {
            jtj[(d, d)] += damp;
        }
        let Some(delta) = jtj.cholesky().map(|c| c.solve(&(-jtr))) else {
            break;
        };
        let centroid_shift = e1 * delta[2] + e2 * delta[3];
        let a_new = (s.a + e1 * delta[0] + e2 * delta[1]).normalize();
        s.c += centroid_shift;
        s.a = a_new;
        s.r += delta[4];
        let step = (delta[0].powi(2) + delta[1].powi(2)).sqrt()
            + (delta[2].abs() + delta[3].abs() + delta[4].abs()) / extent;
        if step < 1e-8 {
            break;
        }
    }
    scale
}

/// The best of the refined starting axes (the hint, then the principal axes), by the median
/// absolute residual: (score, state, robust scale), or None if no start converges.
fn best_start(pts: &[Vector3<f64>], p: &Pca, opts: &FitOptions) -> Option<(f64, State, f64)> {
    let mut starts: Vec<Vector3<f64>> = Vec::new();
    if let Some(h) = opts.axis_hint {
        let h = Vector3::from(h);
        if h.norm().is_finite() && h.norm() > 0.0 {
            starts.push(h.normalize());
        }
    }
    starts.extend((0..3).map(|k| p.axes.row(k).transpose()));
    // Each start's least-median circle ranks it; only starts whose circle is within
    // START_SLACK of the best one are refined (a wrong axis gives a far worse circle).
    let mut circles: Vec<(f64, State)> = starts
        .into_iter()
        .filter_map(|a| circle_start(pts, a, p.mean))
        .collect();
    circles.sort_by(|a, b| a.0.total_cmp(&b.0));
    let best_circle = circles.first().map_or(0.0, |c| c.0);
    let mut best: Option<(f64, State, f64)> = None;
    let mut res = vec![0.0; pts.len()];
    for (circle_score, mut s) in circles {
        if best.is_some() && circle_score > START_SLACK * best_circle {
            continue;
        }
        let scale = refine(pts, &mut s, opts.radius_prior);
        if !(s.r.is_finite() && s.r > 0.0 && s.a.iter().all(|v| v.is_finite())) {
            continue;
        }
        for (r, q) in res.iter_mut().zip(pts) {
            *r = residual(q, &s);
        }
        let score = median_abs(&mut res);
        if best.as_ref().is_none_or(|b| score < b.0) {
            best = Some((score, s, scale));
        }
    }
    best
}

/// Fits a cylinder to `points` (at least 6, finite, in any consistent unit).
///
/// Returns [`OctError::Degenerate`] when the points do not determine a cylinder: collinear,
/// planar (without a radius prior), or an arc too flat; [`OctError::Shape`] / `Value` for too
/// few or non-finite points.
pub fn fit_cylinder(points: &[[f64; 3]], opts: &FitOptions) -> Result<Cylinder> {
    check_points(points, "points", 6)?;
    let pts: Vec<Vector3<f64>> = points.iter().map(|p| Vector3::from(*p)).collect();
    let p = pca(points)?;
    let degenerate = |reason: String| OctError::Degenerate {
        name: "points",
        reason,
    };
    // NaN-proof: a spread that is not clearly above zero is collinear
    if p.variances[1].partial_cmp(&(COLLINEAR * p.variances[0]))
        != Some(std::cmp::Ordering::Greater)
    {
        return Err(degenerate(format!(
            "the {} points are collinear or coincident (principal variances {:.3e}, {:.3e}, {:.3e}); \
             a cylinder needs points spread around its axis",
            points.len(),
            p.variances[0],
            p.variances[1],
            p.variances[2]
        )));
    }
    let best = best_start(&pts, &p, opts);
    let Some((_, s, scale)) = best else {
        return Err(degenerate(
            "no cylinder fits: the points are collinear or coincident".into(),
        ));
    };
    let inliers: Vec<bool> = pts
        .iter()
        .map(|q| residual(q, &s).abs() <= INLIER_SCALES * scale)
        .collect();
    let n_in = inliers.iter().filter(|&&b| b).count().max(1);
    let mut sq = 0.0;
    let mut centroid = Vector3::zeros();
    let (e1, e2) = frame(&s.a);
    let mut angles = Vec::with_capacity(n_in);
    for (q, _) in pts.iter().zip(&inliers).filter(|(_, &b)| b) {
        sq += residual(q, &s).powi(2);
        centroid += q;
        let d = q - s.c;
        angles.push(d.dot(&e2).atan2(d.dot(&e1)));
    }
    centroid /= n_in as f64;
    let axis = fix_sign(s.a);
    let point = s.c + axis * (centroid - s.c).dot(&axis);
    let rms = (sq / n_in as f64).sqrt();
    check_shape(&pts, &inliers, &s, rms, opts.radius_prior.is_some()).map_err(degenerate)?;
    Ok(Cylinder {
        point,
        axis,
        radius: s.r,
        rms,
        scale,
        inliers,
        arc_deg: coverage_deg(&mut angles),
    })
}

/// Refuses a fit the points do not support: too few inliers, a plane as good as the cylinder
/// (unless a radius prior pins the radius), or an arc flatter than [`FLAT_ARC`] allows.
fn check_shape(
    pts: &[Vector3<f64>],
    inliers: &[bool],
    s: &State,
    rms: f64,
    prior: bool,
) -> std::result::Result<(), String> {
    let inl: Vec<[f64; 3]> = pts
        .iter()
        .zip(inliers)
        .filter(|(_, &b)| b)
        .map(|(q, _)| [q.x, q.y, q.z])
        .collect();
    if inl.len() < 6 {
        return Err(format!(
            "only {} of {} points fit the cylinder; at least 6 are needed",
            inl.len(),
            pts.len()
        ));
    }
    let (e1, e2) = frame(&s.a);
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for q in &inl {
        let d = Vector3::from(*q) - s.c;
        let (u, v) = (d.dot(&e1), d.dot(&e2));
        lo = [lo[0].min(u), lo[1].min(v)];
        hi = [hi[0].max(u), hi[1].max(v)];
    }
    let across = (hi[0] - lo[0]).hypot(hi[1] - lo[1]);
    if s.r > FLAT_ARC * across {
        return Err(format!(
            "radius {:.4e} is over {FLAT_ARC} times the points' extent across the axis ({across:.4e}):              the arc is too flat to tell a cylinder from a plane",
            s.r
        ));
    }
    if !prior {
        if let Ok(plane) = pca(&inl) {
            let n = inl.len() as f64;
            let plane_rms = (plane.variances[2].max(0.0) * (n - 1.0) / n).sqrt();
            if plane_rms <= PLANAR * rms {
                return Err(format!(
                    "the points are planar: a plane fits them to {plane_rms:.4e} RMS, the cylinder \
                     (radius {:.4e}) only to {rms:.4e}; give a radius prior if the arc is this flat",
                    s.r
                ));
            }
        }
    }
    Ok(())
}

/// 360° minus the largest gap between sorted angles (radians in, degrees out).
fn coverage_deg(angles: &mut [f64]) -> f64 {
    if angles.len() < 2 {
        return 0.0;
    }
    angles.sort_by(f64::total_cmp);
    let mut gap = angles[0] + std::f64::consts::TAU - angles[angles.len() - 1];
    for w in angles.windows(2) {
        gap = gap.max(w[1] - w[0]);
    }
    (std::f64::consts::TAU - gap).to_degrees()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points on a cylinder along `axis` through `c`, radius `r` times (1 + `wobble`) and
    /// (1 - `wobble`) alternately, on a grid of `n_phi` angles over `arc_deg` (centred on the
    /// frame's second vector) by 10 positions along 200 units.
    fn arc(
        c: [f64; 3],
        axis: [f64; 3],
        r: f64,
        arc_deg: f64,
        n_phi: usize,
        wobble: f64,
    ) -> Vec<[f64; 3]> {
        let a = Vector3::from(axis).normalize();
        let (e1, e2) = frame(&a);
        let mut out = Vec::new();
        for k in 0..n_phi {
            let phi = (arc_deg * (k as f64 / (n_phi - 1) as f64 - 0.5)).to_radians();
            for m in 0..10 {
                let sign = if (k + m) % 2 == 0 { 1.0 } else { -1.0 };
                let rr = r * (1.0 + sign * wobble);
                let p = Vector3::from(c)
                    + a * (20.0 * m as f64 - 90.0)
                    + (e1 * phi.sin() + e2 * phi.cos()) * rr;
                out.push(p.into());
            }
        }
        out
    }

    #[test]
    fn a_partial_arc_gives_its_radius_residual_scale_and_coverage() {
        // 61 angles over 120 deg, residuals +-0.05 (0.1 % of 50)
        let pts = arc([5.0, -3.0, 7.0], [0.0, 0.0, 1.0], 50.0, 120.0, 61, 0.001);
        let c = fit_cylinder(&pts, &FitOptions::default()).unwrap();
        assert!((c.radius - 50.0).abs() < 1e-6, "{c:?}");
        assert!((c.rms - 0.05).abs() < 1e-6, "{}", c.rms);
        // the scale of the last step but one (achieved 1.4e-5 off)
        assert!((c.scale - 1.4826 * 0.05).abs() < 5e-5, "{}", c.scale);
        // the angles about the fitted axis point (achieved 3.4e-4 deg off)
        assert!((c.arc_deg - 120.0).abs() < 1e-3, "{}", c.arc_deg);
        assert!(c.inliers.iter().all(|&b| b));
        // achieved 1.9e-6
        assert!((c.axis - Vector3::z()).norm() < 1e-5, "{}", c.axis);
        // the axis point nearest the centroid (achieved 7.7e-5 off, along the axis)
        assert!(
            (c.point - Vector3::new(5.0, -3.0, 7.0)).norm() < 3e-4,
            "{}",
            c.point
        );
    }

    #[test]
    fn the_axis_points_with_its_largest_component_positive() {
        for axis in [[-1.0, 0.2, 0.1], [0.1, -0.3, -1.0], [0.2, -1.0, 0.3]] {
            let pts = arc([0.0; 3], axis, 40.0, 150.0, 31, 0.0);
            let c = fit_cylinder(&pts, &FitOptions::default()).unwrap();
            let a = Vector3::from(axis).normalize();
            let big = c.axis.iamax();
            assert!(
                c.axis[big] > 0.0 && (c.axis.dot(&a).abs() - 1.0).abs() < 1e-9,
                "{}",
                c.axis
            );
            assert!((c.radius - 40.0).abs() < 1e-6);
        }
    }

    #[test]
    fn far_points_are_outliers_and_leave_the_fit_alone() {
        let mut pts = arc([0.0; 3], [0.0, 1.0, 0.0], 50.0, 140.0, 41, 0.001);
        let n = pts.len();
        // 20 points 30 units outside the surface
        pts.extend(arc([0.0; 3], [0.0, 1.0, 0.0], 80.0, 100.0, 2, 0.0));
        let c = fit_cylinder(&pts, &FitOptions::default()).unwrap();
        assert!((c.radius - 50.0).abs() < 1e-6, "{}", c.radius);
        assert!(c.inliers[..n].iter().all(|&b| b) && c.inliers[n..].iter().all(|&b| !b));
        assert!((c.rms - 0.05).abs() < 1e-6, "{}", c.rms);
    }

    #[test]
    fn a_radius_prior_pulls_the_radius_as_its_sigma_shrinks() {
        let pts = arc([0.0; 3], [1.0, 0.0, 0.0], 50.0, 120.0, 21, 0.001);
        let fit = |prior| {
            fit_cylinder(
                &pts,
                &FitOptions {
                    radius_prior: Some(prior),
                    axis_hint: None,
                },
            )
            .unwrap()
            .radius
        };
        // sigma 0 holds the radius
        assert_eq!(fit((55.0, 0.0)), 55.0);
        // a wide prior leaves it; narrower ones pull it towards 55
        let wide = fit((55.0, 1e3));
        let (mid, narrow) = (fit((55.0, 0.01)), fit((55.0, 0.001)));
        assert!((wide - 50.0).abs() < 1e-4, "{wide}");
        assert!(
            50.01 < mid && mid < narrow && narrow < 55.0,
            "{mid} {narrow}"
        );
        let below = fit((45.0, 0.01));
        assert!(45.0 < below && below < 49.99, "{below}");
    }

    #[test]
    fn an_arc_flatter_than_20_radii_per_extent_is_degenerate() {
        // a held radius of 1000 over the half-angle where the radius is 19 or 21 times the arc's
        // extent across the axis (2 R sin(theta), nearly)
        let flat = |ratio: f64| {
            let half = (1.0f64 / (2.0 * ratio)).asin().to_degrees();
            let pts = arc([0.0; 3], [0.0, 0.0, 1.0], 1000.0, 2.0 * half, 41, 0.0);
            fit_cylinder(
                &pts,
                &FitOptions {
                    radius_prior: Some((1000.0, 0.0)),
                    axis_hint: None,
                },
            )
        };
        assert!(flat(19.0).is_ok());
        let err = flat(21.0).unwrap_err();
        assert!(
            matches!(err, OctError::Degenerate { .. }) && err.to_string().contains("too flat"),
            "{err}"
        );
    }

    #[test]
    fn a_fit_needs_six_finite_points() {
        let pts = arc([0.0; 3], [0.0, 0.0, 1.0], 50.0, 180.0, 3, 0.0);
        let err = fit_cylinder(&pts[..5], &FitOptions::default()).unwrap_err();
        assert!(
            matches!(err, OctError::Shape { name: "points", .. }),
            "{err}"
        );
        assert!(err.to_string().contains("at least 6 points"), "{err}");
        let mut bad = pts.clone();
        bad[3][1] = f64::INFINITY;
        let err = fit_cylinder(&bad, &FitOptions::default()).unwrap_err();
        assert!(err.to_string().contains("point 3 is not finite"), "{err}");
    }

    #[test]
    fn the_least_median_circle_passes_through_the_inliers_whatever_the_outliers() {
        // 60 points on a circle of radius 7 about (3, -2), at heights along z; the first and
        // every third point after it far off (a third of the points)
        let pts: Vec<Vector3<f64>> = (0..60)
            .map(|k| {
                let phi = 0.1 * k as f64;
                let r = if k % 3 == 0 {
                    7.0 + 5.0 + k as f64 * 0.1
                } else {
                    7.0
                };
                Vector3::new(3.0 + r * phi.cos(), -2.0 + r * phi.sin(), 0.5 * k as f64)
            })
            .collect();
        let centroid = pts.iter().sum::<Vector3<f64>>() / 60.0;
        let (score, s) = circle_start(&pts, Vector3::z(), centroid).unwrap();
        assert!(score < 1e-9, "{score}");
        assert!((s.r - 7.0).abs() < 1e-9, "{}", s.r);
        assert!(
            (s.c.x - 3.0).abs() < 1e-9 && (s.c.y + 2.0).abs() < 1e-9,
            "{}",
            s.c
        );
        assert_eq!(s.a, Vector3::z());
        // points all on one line across the axis give no circle
        let line: Vec<Vector3<f64>> = (0..10)
            .map(|k| Vector3::new(k as f64, 0.0, k as f64))
            .collect();
        assert!(circle_start(&line, Vector3::z(), Vector3::zeros()).is_none());
    }

    #[test]
    fn coverage_is_360_minus_the_largest_gap_across_the_wrap() {
        assert_eq!(coverage_deg(&mut []), 0.0);
        assert_eq!(coverage_deg(&mut [1.0]), 0.0);
        let q = std::f64::consts::FRAC_PI_2;
        assert!((coverage_deg(&mut [q, 0.0]) - 90.0).abs() < 1e-12);
        assert!((coverage_deg(&mut [0.0, q, -q]) - 180.0).abs() < 1e-12);
        // across +-pi: the two points are 0.283 rad apart the short way
        let c = coverage_deg(&mut [3.0, -3.0]);
        assert!(
            (c - (std::f64::consts::TAU - 6.0).to_degrees()).abs() < 1e-12,
            "{c}"
        );
    }

    #[test]
    fn the_frame_completes_any_axis_right_handed() {
        for a in [
            Vector3::x(),
            Vector3::y(),
            Vector3::z(),
            Vector3::new(0.89, 0.3, -0.2).normalize(),
            Vector3::new(-0.95, 0.1, 0.3).normalize(),
        ] {
            let (e1, e2) = frame(&a);
            assert!((e1.norm() - 1.0).abs() < 1e-12 && (e2.norm() - 1.0).abs() < 1e-12);
            assert!(
                e1.dot(&a).abs() < 1e-12 && e2.dot(&a).abs() < 1e-12 && e1.dot(&e2).abs() < 1e-12
            );
            assert!((e1.cross(&e2) - a).norm() < 1e-12, "{a}");
        }
    }

    #[test]
    fn the_median_of_absolute_values_takes_the_upper_middle() {
        assert_eq!(median_abs(&mut []), 0.0);
        assert_eq!(median_abs(&mut [-3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median_abs(&mut [4.0, -1.0, -3.0, 2.0]), 3.0);
        let s = State {
            c: Vector3::new(1.0, 0.0, 0.0),
            a: Vector3::z(),
            r: 2.0,
        };
        assert!((residual(&Vector3::new(1.0, 3.0, 9.0), &s) - 1.0).abs() < 1e-12);
        assert!((residual(&Vector3::new(2.0, 0.0, -4.0), &s) + 1.0).abs() < 1e-12);
    }
}

#[cfg(test)]
#[path = "unit/cylinder.rs"]
mod unit;
