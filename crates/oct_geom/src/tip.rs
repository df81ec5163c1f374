//! Needle-tip extraction from an OCT volume: the paper's pipeline (Kinematic Loop
//! Implementation: binarize, remove noise, point cloud, PCA on the shaft, cylinder fit with
//! outliers removed, farthest point projected onto the centre line), done robustly, on volumes
//! as scanners write them.
//!
//! 1. Threshold from the noise floor ([`crate::threshold`]), or the caller's; each depth row's
//!    own threshold stands clear of patterns that span the field (DC line, saturated rows).
//! 2. Per A-scan, candidate echoes ([`crate::segment`]), clear of the A-scan's own level
//!    (streaks), each with whether a shadow lies beneath.
//! 3. Noise removal and the tool: the candidates joined over the A-scan grid into bodies; the
//!    tool is the compact, elongated one whose shaft leaves the field ([`crate::body`]).
//! 4. The point cloud in µm (x = i dx, y = j dy, z = sub-voxel echo depth: the top surface),
//!    before any PCA, since voxels are anisotropic.
//! 5. PCA axis, then the robust cylinder fit ([`crate::cylinder`]) started from it.
//! 6. The axis points from the shaft to the tip: the shaft is the end of the cloud cut by the
//!    volume's boundary; when both ends touch it, the deeper end is the tip (needles point
//!    into the tissue).
//! 7. The tip: along the axis, the edge of the tool's echo, blurred by the beam's point
//!    spread: the distance over which the echo's amplitude (the brightest point of each
//!    one-pixel slice) integrates to its level behind the tip, back from the far end of the
//!    points (the farthest position with at least [`TIP_SUPPORT`] points within two lateral
//!    pixels behind it). An edge that does not fade 12 dB at the far end is sharp (a pencil
//!    beam, a binary mask): the far end is the tip. Projected onto the centre line; with a
//!    radius prior, onto the line that prior's radius beneath the visible surface (a real beam flattens the visible arc, so a free
//!    radius comes out too large and the fitted centre line too deep).
//! 8. The result is checked ([`check`]): a tip outside the field, a radius beyond it, a thin
//!    arc, a large residual, a radius off its prior, few inliers or a body that does not leave
//!    the field is [`OctError::ToolNotFound`] with the reason, never a result.

use crate::body::{find_tool, Body, Grid};
use crate::cylinder::Cylinder;
use crate::error::{OctError, Result};
use crate::grow::{absorb, Surface};
use crate::pca::pca;
use crate::plausible::check;
use crate::segment::{find_echoes, Candidates, Levels};
use crate::surface::{cloud, fit, visible_side};
use crate::threshold::{noise_stats, row_thresholds, NoiseStats};
use crate::volume::VolumeView;
use nalgebra::Vector3;

/// Points needed within two lateral pixels behind the far end for it to count as the tip.
pub const TIP_SUPPORT: usize = 3;
/// Fewest points of the tool's surface for a fit.
pub const MIN_POINTS: usize = 12;
/// The drop of the echo at the tip's edge (dB): half the field amplitude.
const EDGE_DROP_DB: f64 = 6.02;
/// The noise spread of unaveraged speckle in dB (mode minus 5th percentile of 10 log10 of an
/// exponential): converts the volume's units to dB for the edge drop.
const SPECKLE_SPREAD_DB: f64 = 12.9;

/// (position along the axis, at the boundary, depth, peak) of a point of the tool's surface.
type SurfaceSample = (f64, bool, f64, f32);
/// The tool's body, its members (with the pieces joined) and its cylinder.
type Tool = (Body, Vec<(usize, usize)>, Cylinder);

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
    /// Points of the tool's surface (one per A-scan of the tool's body).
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
    /// Number of bodies of strong echoes (1 for a clean scan).
    pub n_components: usize,
    /// Fraction of all strong echoes that belong to the chosen body.
    pub component_fraction: f64,
    /// Whether exactly one end of the tool touches the volume's boundary (false: both do, and
    /// the deeper end was taken as the tip).
    pub shaft_at_boundary: bool,
    /// Fraction of the tool's echoes with a shadow beneath (metal is opaque).
    pub shadow_fraction: f64,
}

/// Extracts the needle tip from `vol`.
///
/// Errors: [`OctError::Value`] for NaN or +inf samples or a bad threshold;
/// [`OctError::ToolNotFound`] when no tool-like body is present or the result fails its own
/// plausibility checks.
pub fn extract_tip(vol: &VolumeView<'_>, opts: &TipOptions) -> Result<TipResult> {
    let (stats, threshold) = levels(vol, opts)?;
    let [nx, ny, nz] = vol.shape();
    let [dx, dy, dz] = vol.voxel_um();
    let rows = row_thresholds(vol, &stats);
    let levels = Levels {
        stats: &stats,
        rows: &rows,
        threshold,
    };
    let cands = find_echoes(vol, &levels).ok_or_else(nonfinite)?;
    let grid = field_grid(vol, &rows, stats.max.max(threshold));
    let (body, members, cyl) = tool_cylinder(&cands, &grid, opts, dz)?;
    let (points, extra) = cloud(&members, &cands, &grid);
    let n_inliers = cyl.inliers.iter().filter(|&&b| b).count();
    if n_inliers < MIN_POINTS {
        return Err(not_found(format!("only {n_inliers} points fit a cylinder")));
    }
    let mut s = surface_samples(&points, &extra, &cyl, dz)?;
    let (axis, shaft_at_boundary) = orient(&mut s, cyl.axis, 3.0 * dx.max(dy) + cyl.radius);
    let units_per_db = f64::from(stats.spread) / SPECKLE_SPREAD_DB;
    let tip_s = tip_end(&s, dx.max(dy), EDGE_DROP_DB * units_per_db);
    let mut tip = cyl.point + axis * tip_s;
    if let Some((r0, _)) = opts.radius_prior_um {
        // A known radius: the centre line lies r0 beneath the visible surface (the beam's blur
        // flattens the visible arc and biases a free radius).
        tip += visible_side(&points, &cyl) * (cyl.radius - r0);
    }
    let res = TipResult {
        tip_um: tip.into(),
        axis: axis.into(),
        radius_um: cyl.radius,
        n_points: points.len(),
        residual_um: cyl.rms,
        inlier_fraction: n_inliers as f64 / points.len() as f64,
        threshold: f64::from(threshold),
        noise_floor: f64::from(stats.floor),
        noise_spread: f64::from(stats.spread),
        arc_deg: cyl.arc_deg,
        length_um: s[s.len() - 1].0 - s[0].0,
        n_components: body.n_bodies,
        component_fraction: body.fraction,
        shaft_at_boundary,
        shadow_fraction: body.shadow_fraction,
    };
    let field = [
        (nx - 1) as f64 * dx,
        (ny - 1) as f64 * dy,
        (nz - 1) as f64 * dz,
    ];
    // The shaft leaves the field somewhere (its top may leave through the top of the field
    // while its flanks, deeper, end inside; near a saturated zero delay its echoes may not fit).
    let leaves = extra.iter().any(|t| t.0);
    check(&res, field, [dx, dy, dz], opts, leaves).map_err(not_found)?;
    Ok(res)
}

fn nonfinite() -> OctError {
    OctError::Value {
        name: "volume",
        reason: "contains NaN or +infinite samples (-inf is read as no signal)".into(),
    }
}

fn not_found(reason: String) -> OctError {
    OctError::ToolNotFound { reason }
}

/// The volume's noise statistics and the strong-echo threshold (given, or automatic); a flat
/// volume, where nothing rises above the floor, has no tool.
fn levels(vol: &VolumeView<'_>, opts: &TipOptions) -> Result<(NoiseStats, f32)> {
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
        if vol.has_invalid() {
            return Err(nonfinite());
        }
        return Err(not_found(
            "the volume is flat: nothing rises above its noise floor but rows that span the whole \
             field (a DC line, saturated rows)"
                .into(),
        ));
    }
    Ok((stats, threshold))
}

/// The A-scan grid the bodies grow on; rows above `dead_level` (which nothing can pass, e.g.
/// saturated at zero delay) are not part of the field.
fn field_grid(vol: &VolumeView<'_>, rows: &[f32], dead_level: f32) -> Grid {
    let [nx, ny, nz] = vol.shape();
    let [dx, dy, dz] = vol.voxel_um();
    let dead = |t: &&f32| **t > dead_level;
    let dead_top = rows.iter().take_while(dead).count();
    let dead_bottom = rows.iter().rev().take_while(dead).count();
    Grid {
        nx,
        ny,
        dxy: [dx, dy],
        depth_um: [
            (dead_top as f64 + 1.5) * dz,
            (nz as f64 - dead_bottom as f64 - 2.5) * dz,
        ],
        jump_um: 3.0 * dx.max(dy) + 2.0 * dz,
    }
}

/// The tool's body, its members and its cylinder: pieces of the same tool split off (by the
/// DC line, say) join it, and the fit is redone.
fn tool_cylinder(cands: &[Candidates], grid: &Grid, opts: &TipOptions, dz: f64) -> Result<Tool> {
    let (body, mut labels) = find_tool(cands, grid).map_err(not_found)?;
    if body.members.len() < MIN_POINTS {
        return Err(not_found(format!(
            "the tool's body has {} points, at least {MIN_POINTS} are needed",
            body.members.len()
        )));
    }
    let mut members = body.members.clone();
    let (points, _) = cloud(&members, cands, grid);
    let p = pca(&points)?;
    let mut cyl = fit(&points, opts, p.axes.row(0).transpose().into())?;
    let surface = Surface {
        cyl: &cyl,
        up: visible_side(&points, &cyl),
        tol_um: (3.0 * cyl.scale).max(0.5 * dz).max(2.0),
    };
    let joined = absorb(cands, &mut labels, &mut members, body.root, &surface, grid);
    if joined > 0 {
        let (pts, _) = cloud(&members, cands, grid);
        cyl = fit(&pts, opts, cyl.axis.into())?;
    }
    Ok((body, members, cyl))
}

/// (position along the axis, at the boundary, depth, peak) of the tool's points near its
/// surface, sorted by position: the inliers, and those a little off it (near the tip's blurred
/// edge the echo's depth strays from the surface by more than the fit's scale, yet it is the
/// tool's).
fn surface_samples(
    points: &[[f64; 3]],
    extra: &[(bool, f32)],
    cyl: &Cylinder,
    dz: f64,
) -> Result<Vec<SurfaceSample>> {
    let near = (5.0 * cyl.scale).max(0.3 * cyl.radius).max(2.0 * dz);
    let mut s: Vec<SurfaceSample> = points
        .iter()
        .zip(extra)
        .filter_map(|(q, &(e, pk))| {
            let d = Vector3::from(*q) - cyl.point;
            let t = d.dot(&cyl.axis);
            let off = ((d - cyl.axis * t).norm() - cyl.radius).abs();
            (off <= near).then_some((t, e, q[2], pk))
        })
        .collect();
    if s.len() < MIN_POINTS {
        return Err(not_found(format!("only {} points fit a cylinder", s.len())));
    }
    s.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(s)
}

/// Points `axis` from the shaft to the tip and flips `s` to match: the tip is the end that
/// does not touch the volume's boundary (both or neither: the deeper one). An end is within
/// `band` of the body's axial extreme (where the top of a tilted shaft leaves through the top
/// of the field its flanks, deeper, run on). Returns the axis and whether exactly one end
/// touches the boundary.
fn orient(s: &mut [SurfaceSample], axis: Vector3<f64>, band: f64) -> (Vector3<f64>, bool) {
    let (lo, hi) = (s[0].0, s[s.len() - 1].0);
    let end_of = |from_hi: bool| -> (bool, f64) {
        let sel: Vec<&SurfaceSample> = s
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
    let ((edge_lo, z_lo), (edge_hi, z_hi)) = (end_of(false), end_of(true));
    let tip_is_hi = match (edge_lo, edge_hi) {
        (true, false) => true,
        (false, true) => false,
        _ => z_hi >= z_lo,
    };
    if tip_is_hi {
        return (axis, edge_lo != edge_hi);
    }
    s.iter_mut().for_each(|t| t.0 = -t.0);
    s.reverse();
    (-axis, edge_lo != edge_hi)
}

/// The tip's position along the axis (see the module documentation, step 7): `s` holds the
/// inliers sorted by position, the tip end last; `drop` is the edge drop in volume units.
fn tip_end(s: &[SurfaceSample], pixel: f64, drop: f64) -> f64 {
    // Far end: the largest s with TIP_SUPPORT inliers within two lateral pixels behind it (a
    // thin tool sampled coarsely shows two A-scans a pixel).
    let mut far = s.len() - 1;
    for k in (0..s.len()).rev() {
        let behind = s[..=k]
            .iter()
            .rev()
            .take_while(|t| t.0 >= s[k].0 - 2.0 * pixel)
            .count();
        if behind >= TIP_SUPPORT {
            far = k;
            break;
        }
    }
    let s_far = s[far].0;
    // Slices one pixel long back from the far end: the brightest point of each (its position
    // and peak).
    let n_slices = 24usize;
    let mut slices: Vec<Option<(f64, f64)>> = vec![None; n_slices];
    for t in s[..=far].iter().rev() {
        let m = ((s_far - t.0) / pixel) as usize;
        if m >= n_slices {
            break;
        }
        let pk = f64::from(t.3);
        if slices[m].is_none_or(|(_, p)| pk > p) {
            slices[m] = Some((t.0, pk));
        }
    }
    // The level behind the tip, past the blurred edge (40 µm or 2 pixels), over 10 slices.
    let skip = ((40.0 / pixel).ceil() as usize).max(2);
    let mut behind: Vec<f64> = slices
        .iter()
        .skip(skip)
        .take(10)
        .flatten()
        .map(|v| v.1)
        .collect();
    if behind.len() < 3 {
        return s_far;
    }
    let m = behind.len() / 2;
    let level = *behind.select_nth_unstable_by(m, f64::total_cmp).1 - drop;
    // A blurred edge fades well below the half-amplitude level at the far end; a sharp one
    // (a pencil beam, a binary mask) does not, and its far end is the tip.
    if slices[0].is_none_or(|(_, p)| p >= level - drop) {
        return s_far;
    }
    // The edge from the area under the amplitude profile: for a step blurred by any symmetric
    // spread, the amplitude integrated over a window from s0 to the far end, relative to the
    // level behind (capped at twice it), is the distance from s0 to the edge. It averages the
    // speckle of every slice where a threshold crossing would rest on one or two.
    let per_unit = std::f64::consts::LN_10 / 20.0 * (EDGE_DROP_DB / drop);
    let plateau = level + drop;
    let k = skip + 2;
    let area: f64 = slices[..k]
        .iter()
        .map(|v| v.map_or(0.0, |(_, p)| ((p - plateau) * per_unit).exp().min(2.0)))
        .sum();
    s_far - k as f64 * pixel + area * pixel
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Samples at positions 0..=n-1 (unit steps), depth `z(t)`, peak `pk(t)`, at the boundary
    /// where `edge(t)`.
    pub(super) fn samples(
        n: usize,
        z: impl Fn(f64) -> f64,
        pk: impl Fn(f64) -> f32,
        edge: impl Fn(f64) -> bool,
    ) -> Vec<SurfaceSample> {
        (0..n)
            .map(|k| {
                let t = k as f64;
                (t, edge(t), z(t), pk(t))
            })
            .collect()
    }

    #[test]
    fn the_tip_is_the_end_away_from_the_boundary() {
        let ax = Vector3::new(0.6, 0.0, 0.8);
        // the shaft (low end) leaves: the axis stands
        let mut s = samples(50, |_| 100.0, |_| 1.0, |t| t == 3.0);
        let before = s.clone();
        assert_eq!(orient(&mut s, ax, 3.0), (ax, true));
        assert_eq!(s, before);
        // just past the band: no end touches; equal depths keep the high end
        let mut s = samples(50, |_| 100.0, |_| 1.0, |t| t == 4.0);
        assert_eq!(orient(&mut s, ax, 3.0), (ax, false));
        // the high end leaves: the axis flips and the samples run the other way, still sorted
        let mut s = samples(50, |_| 100.0, |_| 1.0, |t| t == 46.0);
        assert_eq!(orient(&mut s, ax, 3.0), (-ax, true));
        assert_eq!((s[0].0, s[49].0, s[0].1, s[3].1), (-49.0, 0.0, false, true));
        assert!(s.windows(2).all(|w| w[0].0 < w[1].0));
    }

    #[test]
    fn with_both_ends_or_neither_at_the_boundary_the_deeper_end_is_the_tip() {
        let ax = Vector3::x();
        for edge in [false, true] {
            // deeper towards the high end
            let mut s = samples(40, |t| 100.0 + t, |_| 1.0, |_| edge);
            assert_eq!(orient(&mut s, ax, 2.0), (ax, false));
            // deeper towards the low end (only the band's samples count: the middle is
            // deeper still)
            let mut s = samples(
                40,
                |t| {
                    if (10.0..30.0).contains(&t) {
                        900.0
                    } else {
                        200.0 - t
                    }
                },
                |_| 1.0,
                |_| edge,
            );
            assert_eq!(orient(&mut s, ax, 2.0), (-ax, false));
        }
    }

    #[test]
    fn a_sharp_edge_ends_at_the_farthest_supported_point() {
        // 0..=300 every unit, and two strays beyond; pixel 10: the strays lack 3 points within
        // two pixels behind them
        let mut s = samples(301, |_| 0.0, |_| 30.0, |_| false);
        s.push((330.0, false, 0.0, 30.0));
        s.push((345.0, false, 0.0, 30.0));
        assert_eq!(tip_end(&s, 10.0, 6.02), 300.0);
        // three points within 20 of the last: the last is the far end
        s.push((349.0, false, 0.0, 30.0));
        assert_eq!(tip_end(&s, 10.0, 6.02), 349.0);
        // too few slices behind the edge to compare with: the far end
        let short = samples(50, |_| 0.0, |_| 30.0, |_| false);
        assert_eq!(tip_end(&short, 10.0, 6.02), 49.0);
    }

    #[test]
    fn a_blurred_edge_sits_where_the_amplitude_integrates_to_the_level_behind() {
        // 30 dB behind the edge at 265, -30 dB beyond it; pixel 10, 1 unit per dB: slices 0..2
        // (beyond 270) are dark, 3..5 bright, the window 6 slices from the far end 300
        let s = samples(
            301,
            |_| 0.0,
            |t| if t < 265.0 { 30.0 } else { -30.0 },
            |_| false,
        );
        let expect = 300.0 - 60.0 + 10.0 * (3.0 + 3.0 * 10f64.powf(-60.0 / 20.0));
        let got = tip_end(&s, 10.0, 6.02);
        assert!((got - expect).abs() < 1e-9, "{got} vs {expect}");
        // the same profile in units of 2 per dB: the same edge
        let s2: Vec<SurfaceSample> = s.iter().map(|t| (t.0, t.1, t.2, 2.0 * t.3)).collect();
        let got2 = tip_end(&s2, 10.0, 12.04);
        assert!((got2 - expect).abs() < 1e-9, "{got2}");
        // a far end faded by less than 2 drops (12.04) is sharp: the far end
        let s = samples(
            301,
            |_| 0.0,
            |t| if t < 265.0 { 30.0 } else { 30.0 - 12.03 },
            |_| false,
        );
        assert_eq!(tip_end(&s, 10.0, 6.02), 300.0);
        let s = samples(
            301,
            |_| 0.0,
            |t| if t < 265.0 { 30.0 } else { 30.0 - 12.05 },
            |_| false,
        );
        assert!(tip_end(&s, 10.0, 6.02) < 300.0);
    }

    #[test]
    fn a_bright_slice_counts_twice_the_level_at_most() {
        // slice 1 40 dB above the level behind: capped at 2 (slice 0 dark)
        let s = samples(
            301,
            |_| 0.0,
            |t| {
                if t > 290.0 {
                    -30.0
                } else if t > 280.0 {
                    70.0
                } else {
                    30.0
                }
            },
            |_| false,
        );
        let expect = 300.0 - 60.0 + 10.0 * (10f64.powf(-3.0) + 2.0 + 4.0);
        let got = tip_end(&s, 10.0, 6.02);
        assert!((got - expect).abs() < 1e-9, "{got} vs {expect}");
    }

    #[test]
    fn the_grid_leaves_out_dead_rows_and_the_jump_spans_three_pixels_and_two_samples() {
        let v = vec![0.0f32; 4 * 5 * 20];
        let view = VolumeView::c_order(&v, [4, 5, 20], [8.0, 10.0, 4.0]).unwrap();
        let mut rows = vec![0.0f32; 20];
        rows[..3].fill(9.0);
        rows[18..].fill(9.0);
        rows[10] = 9.0; // dead, but inside: part of the field
        let g = field_grid(&view, &rows, 5.0);
        assert_eq!((g.nx, g.ny, g.dxy), (4, 5, [8.0, 10.0]));
        assert_eq!(g.depth_um, [4.5 * 4.0, (20.0 - 2.0 - 2.5) * 4.0]);
        assert_eq!(g.jump_um, 30.0 + 8.0);
        // at the dead level itself a row is alive
        let g = field_grid(&view, &rows, 9.0);
        assert_eq!(g.depth_um, [6.0, 70.0]);
    }

    #[test]
    fn a_given_threshold_must_be_finite_and_a_flat_volume_has_no_tool() {
        // noise 0..6 with a bright sample in every 97
        let mut v: Vec<f32> = (0..16 * 16 * 16)
            .map(|k| if k % 97 == 0 { 50.0 } else { (k % 7) as f32 })
            .collect();
        let view = VolumeView::c_order(&v, [16, 16, 16], [8.0, 8.0, 4.0]).unwrap();
        for t in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let opts = TipOptions {
                threshold: Some(t),
                ..TipOptions::default()
            };
            let err = levels(&view, &opts).unwrap_err();
            assert!(
                matches!(
                    err,
                    OctError::Value {
                        name: "threshold",
                        ..
                    }
                ),
                "{err}"
            );
        }
        // a given threshold is used as it is, even above every sample
        let opts = TipOptions {
            threshold: Some(100.0),
            ..TipOptions::default()
        };
        assert_eq!(levels(&view, &opts).unwrap().1, 100.0);
        let (stats, t) = levels(&view, &TipOptions::default()).unwrap();
        assert_eq!(t, stats.threshold);
        // a constant volume: nothing rises above the floor
        v.fill(3.0);
        let view = VolumeView::c_order(&v, [16, 16, 16], [8.0, 8.0, 4.0]).unwrap();
        let err = levels(&view, &TipOptions::default()).unwrap_err();
        assert!(err.to_string().contains("the volume is flat"), "{err}");
        // ... unless it holds an invalid sample
        v[77] = f32::INFINITY;
        let view = VolumeView::c_order(&v, [16, 16, 16], [8.0, 8.0, 4.0]).unwrap();
        assert!(matches!(
            levels(&view, &TipOptions::default()),
            Err(OctError::Value { name: "volume", .. })
        ));
    }
}

#[cfg(test)]
#[path = "unit/tip.rs"]
mod unit;
