//! The tool's surface as the extraction sees it: the point cloud of its body, the cylinder
//! fitted through it, and the side of it the beam sees.

use crate::body::{at_edge, Grid};
use crate::cylinder::{fit_cylinder, Cylinder, FitOptions};
use crate::error::{OctError, Result};
use crate::segment::Candidates;
use crate::tip::TipOptions;
use nalgebra::Vector3;

/// The point cloud of `members` (µm) and, per point, whether it lies at the field's boundary
/// and its echo's peak.
pub(crate) fn cloud(
    members: &[(usize, usize)],
    cands: &[Candidates],
    g: &Grid,
) -> (Vec<[f64; 3]>, Vec<(bool, f32)>) {
    let mut points = Vec::with_capacity(members.len());
    let mut extra = Vec::with_capacity(members.len());
    for &(a, s) in members {
        let (i, j) = (a / g.ny, a % g.ny);
        let Some(e) = cands[a][s] else { continue };
        points.push([i as f64 * g.dxy[0], j as f64 * g.dxy[1], e.z_um]);
        extra.push((at_edge(i, j, e.z_um, g), e.peak));
    }
    (points, extra)
}

/// Points a cylinder is fitted to at most: a larger cloud is thinned evenly (the fit's cost
/// grows with the points, its accuracy hardly beyond this).
const FIT_POINTS: usize = 1500;

/// The robust cylinder fit of the tool's points; a degenerate cloud is no tool. The inliers
/// are those of every point.
pub(crate) fn fit(points: &[[f64; 3]], opts: &TipOptions, hint: [f64; 3]) -> Result<Cylinder> {
    let fit_opts = FitOptions {
        radius_prior: opts.radius_prior_um,
        axis_hint: Some(hint),
    };
    let step = points.len().div_ceil(FIT_POINTS).max(1);
    let thinned: Vec<[f64; 3]> = points.iter().step_by(step).copied().collect();
    let mut cyl = fit_cylinder(&thinned, &fit_opts).map_err(|e| match e {
        OctError::Degenerate { reason, .. } => OctError::ToolNotFound {
            reason: format!("the tool's points do not fit a cylinder: {reason}"),
        },
        other => other,
    })?;
    if step > 1 {
        let cut = crate::cylinder::INLIER_SCALES * cyl.scale;
        cyl.inliers = points
            .iter()
            .map(|q| {
                let d = Vector3::from(*q) - cyl.point;
                ((d - cyl.axis * d.dot(&cyl.axis)).norm() - cyl.radius).abs() <= cut
            })
            .collect();
    }
    Ok(cyl)
}

/// Unit direction, normal to the axis, from the centre line to the inliers' mean: the side
/// of the tool the beam sees.
pub(crate) fn visible_side(points: &[[f64; 3]], cyl: &Cylinder) -> Vector3<f64> {
    let mut sum = Vector3::zeros();
    for (q, _) in points.iter().zip(&cyl.inliers).filter(|(_, &b)| b) {
        let d = Vector3::from(*q) - cyl.point;
        let perp = d - cyl.axis * d.dot(&cyl.axis);
        if let Some(u) = perp.try_normalize(1e-12) {
            sum += u;
        }
    }
    sum.try_normalize(1e-12).unwrap_or_else(Vector3::zeros)
}

#[cfg(test)]
#[path = "unit/surface.rs"]
mod unit;
