//! Needle-tip extraction from an OCT volume: the paper's pipeline (Kinematic Loop
//! Implementation: binarize, remove noise, point cloud, PCA on the shaft, cylinder fit with
//! outliers removed, farthest point projected onto the centre line), done robustly.
//!
//! 1. Threshold from the noise floor ([`crate::threshold`]), or the caller's.
//! 2. Per A-scan, the tool's echo: a strong echo with a shadow beneath ([`crate::segment`]).
//! 3. Noise removal: the largest connected surface of echoes on the A-scan grid.
//! 4. The point cloud in µm (x = i dx, y = j dy, z = sub-voxel echo depth), before any PCA,
//!    since voxels are anisotropic.
//! 5. PCA axis, then the robust cylinder fit ([`crate::cylinder`]) started from it.
//! 6. The axis points from the shaft to the tip: the shaft is the end of the cloud cut by the
//!    volume's boundary; when neither or both ends touch it, the deeper end is the tip
//!    (needles point into the tissue).
//! 7. The tip: the far end of the inliers along the axis, robust to stray points (the farthest
//!    position with at least [`TIP_SUPPORT`] inliers within one lateral pixel behind it),
//!    projected onto the centre line.

use crate::cylinder::{fit_cylinder, FitOptions};
use crate::error::{OctError, Result};
use crate::pca::pca;
use crate::segment::{find_echoes, largest_component};
use crate::threshold::noise_stats;
use crate::volume::VolumeView;
use nalgebra::Vector3;

/// Points needed within one lateral pixel behind the far end for it to count as the tip.
pub const TIP_SUPPORT: usize = 3;
/// Fewest points of the tool's surface for a fit.
pub const MIN_POINTS: usize = 12;

/// Options of [`extract_tip`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TipOptions {
    /// Strong-echo threshold in the volume's units (dB); `None`: automatic.
    pub threshold: Option<f32>,
    /// Prior on the shaft radius (mean, sigma) in µm.
    pub radius_prior_um: Option<(f64, f64)>,
}

/// The needle tip and the figures that say how far to trust it.
#[derive(Debug, Clone, PartialEq)]
pub struct TipResult {
    /// Tip position (µm, scan frame): the far end projected onto the centre line.
    pub tip_um: [f64; 3],
    /// Unit axis, pointing from the shaft to the tip.
    pub axis: [f64; 3],
    /// Fitted shaft radius (µm).
    pub radius_um: f64,
    /// Points of the tool's surface (the largest component).
    pub n_points: usize,
    /// RMS distance of the inliers from the fitted cylinder (µm).
    pub residual_um: f64,
    /// Fraction of the tool's points within 3 robust scales of the cylinder.
    pub inlier_fraction: f64,
    /// Threshold used (volume units).
    pub threshold: f64,
    /// Noise floor (mode of the histogram) and its spread (volume units).
    pub noise_floor: f64,
    /// Spread of the noise floor: mode minus 5th percentile.
    pub noise_spread: f64,
    /// Angular coverage of the visible arc (degrees).
    pub arc_deg: f64,
    /// Extent of the inliers along the axis (µm).
    pub length_um: f64,
    /// Number of connected components of tool echoes (1 for a clean scan).
    pub n_components: usize,
    /// Fraction of all tool echoes that belong to the chosen component.
    pub component_fraction: f64,
    /// Whether the shaft end touches the volume's boundary (false: the deeper end was taken
    /// as the tip).
    pub shaft_at_boundary: bool,
}

/// Extracts the needle tip from `vol`.
///
/// Errors: [`OctError::Value`] for non-finite samples; [`OctError::ToolNotFound`] when no
/// tool-like echo surface is present.
pub fn extract_tip(vol: &VolumeView<'_>, opts: &TipOptions) -> Result<TipResult> {
    let nonfinite = || OctError::Value {
        name: "volume",
        reason: "contains NaN or infinite samples".into(),
    };
    let stats = noise_stats(vol);
    if !stats.floor.is_finite() || !stats.spread.is_finite() {
        return Err(nonfinite());
    }
    let threshold = match opts.threshold {
        Some(t) if !t.is_finite() => {
            return Err(OctError::Value {
                name: "threshold",
                reason: format!("expected a finite level, got {t}"),
            })
        }
        Some(t) => t,
        None => stats.threshold,
    };
    if threshold > stats.max && opts.threshold.is_none() {
        if !vol.all_finite() {
            return Err(nonfinite());
        }
        return Err(OctError::ToolNotFound {
            reason: "the volume is flat: nothing rises above its noise floor".into(),
        });
    }
    let [nx, ny, nz] = vol.shape();
    let [dx, dy, dz] = vol.voxel_um();
    let echoes = find_echoes(vol, &stats, threshold).ok_or_else(nonfinite)?;
    let n_echoes = echoes.iter().filter(|e| e.is_some()).count();
    let jump = 3.0 * dx.max(dy) + 2.0 * dz;
    let (members, n_components) = largest_component(&echoes, nx, ny, jump);
    if members.len() < MIN_POINTS {
        return Err(OctError::ToolNotFound {
            reason: format!(
                "{n_echoes} A-scans show a strong echo with a shadow (threshold {threshold:.2}), the largest \
                 connected surface has {} points, at least {MIN_POINTS} are needed; check that the tool is in \
                 the field of view, or pass a lower threshold",
                members.len()
            ),
        });
    }
    let mut points = Vec::with_capacity(members.len());
    let mut at_edge = Vec::with_capacity(members.len());
    for &a in &members {
        let (i, j) = (a / ny, a % ny);
        let z = echoes[a].map_or(0.0, |e| e.z_um);
        points.push([i as f64 * dx, j as f64 * dy, z]);
        let kz = z / dz;
        at_edge.push(
            i <= 1 || j <= 1 || i + 2 >= nx || j + 2 >= ny || kz <= 1.5 || kz >= nz as f64 - 2.5,
        );
    }
    let p = pca(&points)?;
    let fit_opts = FitOptions {
        radius_prior: opts.radius_prior_um,
        axis_hint: Some(p.axes.row(0).transpose().into()),
    };
    let cyl = fit_cylinder(&points, &fit_opts)?;
    let mut axis = cyl.axis;
    let mut s: Vec<(f64, bool, f64)> = points
        .iter()
        .zip(&cyl.inliers)
        .zip(&at_edge)
        .filter(|((_, &inl), _)| inl)
        .map(|((q, _), &e)| ((Vector3::from(*q) - cyl.point).dot(&axis), e, q[2]))
        .collect();
    if s.len() < MIN_POINTS {
        return Err(OctError::ToolNotFound {
            reason: format!("only {} points fit a cylinder", s.len()),
        });
    }
    s.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (lo, hi) = (s[0].0, s[s.len() - 1].0);
    let band = 3.0 * dx.max(dy);
    let touches = |from_hi: bool| -> (bool, f64) {
        let sel: Vec<&(f64, bool, f64)> = s
            .iter()
            .filter(|t| {
                if from_hi {
                    t.0 >= hi - band
                } else {
                    t.0 <= lo + band
                }
            })
            .collect();
        let z = sel.iter().map(|t| t.2).sum::<f64>() / sel.len().max(1) as f64;
        (sel.iter().any(|t| t.1), z)
    };
    let ((edge_lo, z_lo), (edge_hi, z_hi)) = (touches(false), touches(true));
    let tip_is_hi = match (edge_lo, edge_hi) {
        (true, false) => true,
        (false, true) => false,
        _ => z_hi >= z_lo,
    };
    if !tip_is_hi {
        axis = -axis;
        s.iter_mut().for_each(|t| t.0 = -t.0);
        s.reverse();
    }
    // Far end: the largest s with TIP_SUPPORT inliers within one lateral pixel behind it.
    let pixel = dx.max(dy);
    let mut tip_s = s[s.len() - 1].0;
    for k in (0..s.len()).rev() {
        let behind = s[..=k]
            .iter()
            .rev()
            .take_while(|t| t.0 >= s[k].0 - pixel)
            .count();
        if behind >= TIP_SUPPORT {
            tip_s = s[k].0;
            break;
        }
    }
    let tip = cyl.point + axis * tip_s;
    Ok(TipResult {
        tip_um: tip.into(),
        axis: axis.into(),
        radius_um: cyl.radius,
        n_points: points.len(),
        residual_um: cyl.rms,
        inlier_fraction: s.len() as f64 / points.len() as f64,
        threshold: f64::from(threshold),
        noise_floor: f64::from(stats.floor),
        noise_spread: f64::from(stats.spread),
        arc_deg: cyl.arc_deg,
        length_um: s[s.len() - 1].0 - s[0].0,
        n_components,
        component_fraction: members.len() as f64 / n_echoes.max(1) as f64,
        shaft_at_boundary: edge_lo != edge_hi,
    })
}
