//! Segmentation, per A-scan: the bright echoes that may belong to a tool.
//!
//! A voxel is *strong* when it reaches its row's threshold ([`crate::threshold`]: the global
//! one, raised on rows that carry a fixed pattern across the field) and stands clear of its
//! own A-scan's quarter level (a saturation streak lifts a whole A-scan; the tool's echo
//! still stands above it). Each run of strong voxels is a candidate echo; [`MAX_CANDIDATES`]
//! of an A-scan are kept, those with a *shadow* beneath first (and one without at most),
//! each group brightest first. Metal
//! is opaque, so in the [`SHADOW_UM`] below its echo at most [`SHADOW_MAX_FRACTION`] of the
//! voxels stand a noise spread above the A-scan's own noise, while tissue fades gradually.
//! Which candidates form the tool is decided over the whole field ([`crate::body`]).
//!
//! The surface depth of an echo is sub-voxel: the vertex of the parabola through the peak and
//! its two neighbours (exact for a Gaussian point spread in dB); on a plateau (an echo clipped
//! at full scale) the plateau's middle; on a long, flat run (a solid object, a binary mask)
//! the half-level crossing of its leading edge.

use crate::threshold::NoiseStats;
use crate::volume::{Samples, VolumeView};
use rayon::prelude::*;

/// A sample type read as a level (dB or log intensity).
pub trait Level: Copy {
    /// The sample as `f32`.
    fn level(self) -> f32;
}

impl Level for f32 {
    #[inline]
    fn level(self) -> f32 {
        self
    }
}

impl Level for u8 {
    #[inline]
    fn level(self) -> f32 {
        f32::from(self)
    }
}

impl Level for u16 {
    #[inline]
    fn level(self) -> f32 {
        f32::from(self)
    }
}

/// Depth range (µm) below an echo in which the shadow is checked.
pub const SHADOW_UM: f64 = 100.0;
/// At most this fraction of the shadow may stand one noise spread above the floor.
pub const SHADOW_MAX_FRACTION: f64 = 0.25;
/// Candidate echoes kept per A-scan (the brightest).
pub const MAX_CANDIDATES: usize = 3;
/// A run of strong voxels longer than this (µm) is a solid object, not a point-spread echo
/// (a 5 µm source's echo stays above the threshold for about 10 µm).
const SOLID_RUN_UM: f64 = 40.0;
/// Longest run of strong voxels (µm) accepted as one echo (a solid tool up to 0.5 mm thick).
const MAX_RUN_UM: f64 = 1000.0;

/// A candidate echo of one A-scan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Echo {
    /// Sub-voxel depth of the surface (µm).
    pub z_um: f64,
    /// Peak value of the echo (volume units).
    pub peak: f32,
    /// Whether the A-scan is quiet beneath it (an opaque body).
    pub shadow: bool,
}

/// The candidates of one A-scan, brightest first.
pub type Candidates = [Option<Echo>; MAX_CANDIDATES];

/// What every A-scan's search needs.
pub struct Levels<'a> {
    /// Noise statistics of the volume.
    pub stats: &'a NoiseStats,
    /// Per-row extra levels (see [`crate::threshold::row_thresholds`]; -inf: none).
    pub rows: &'a [f32],
    /// Global threshold in force (the caller's or the automatic one).
    pub threshold: f32,
}

/// Finds the candidate echoes of every A-scan, in parallel. Index `i * ny + j`.
///
/// Returns `None` if any sample is NaN or +inf (-inf samples are "no signal" and read as the
/// smallest finite level); the check rides on the same pass over the memory.
pub fn find_echoes(vol: &VolumeView<'_>, lv: &Levels<'_>) -> Option<Vec<Candidates>> {
    let [nx, ny, nz] = vol.shape();
    let dz = vol.voxel_um()[2];
    let shadow_len = ((SHADOW_UM / dz).ceil() as usize).max(6);
    let max_run = ((MAX_RUN_UM / dz).ceil() as usize).max(4);
    let float = vol.is_float();
    let one = |col: &[f32], clean: &mut Vec<f32>, win: &mut Vec<f32>| -> Result<Candidates, ()> {
        let col = if float && !all_finite(col) {
            if col.iter().any(|v| v.is_nan() || *v == f32::INFINITY) {
                return Err(());
            }
            clean.clear();
            clean.extend(col.iter().map(|&v| v.max(lv.stats.min)));
            &clean[..]
        } else {
            col
        };
        Ok(echoes_in(col, dz, lv, shadow_len, max_run, win))
    };
    if vol.z_contiguous() {
        // Integer A-scans are read as they are, converted only around a run.
        return (0..nx * ny)
            .into_par_iter()
            .map_init(
                || (Vec::new(), Vec::new(), Vec::new()),
                |(scratch, clean, win), a| {
                    let (i, j) = (a / ny, a % ny);
                    match vol.raw_ascan(i, j) {
                        Some(Samples::U8(col)) => {
                            Ok(echoes_in(col, dz, lv, shadow_len, max_run, win))
                        }
                        Some(Samples::U16(col)) => {
                            Ok(echoes_in(col, dz, lv, shadow_len, max_run, win))
                        }
                        _ => one(vol.ascan(i, j, scratch), clean, win),
                    }
                },
            )
            .collect::<Result<Vec<_>, ()>>()
            .ok();
    }
    // Strided A-scans: work in tiles of TILE neighbours along the fast lateral axis.
    const TILE: usize = 16;
    let f = vol.fast_lateral_axis();
    let (n_fast, n_slow) = if f == 0 { (nx, ny) } else { (ny, nx) };
    let tiles_per_line = n_fast.div_ceil(TILE);
    let tiles: Vec<Vec<Candidates>> = (0..n_slow * tiles_per_line)
        .into_par_iter()
        .map_init(
            || (Vec::new(), Vec::new(), Vec::new()),
            |(scratch, clean, win), t| {
                let (slow, f0) = (t / tiles_per_line, (t % tiles_per_line) * TILE);
                let len = TILE.min(n_fast - f0);
                let (i, j) = if f == 0 { (f0, slow) } else { (slow, f0) };
                vol.gather_tile(i, j, len, scratch);
                scratch
                    .chunks(nz)
                    .map(|c| one(c, clean, win))
                    .collect::<Result<Vec<_>, ()>>()
            },
        )
        .collect::<Result<Vec<_>, ()>>()
        .ok()?;
    let mut out = vec![[None; MAX_CANDIDATES]; nx * ny];
    for (t, tile) in tiles.into_iter().enumerate() {
        let (slow, f0) = (t / tiles_per_line, (t % tiles_per_line) * TILE);
        for (m, e) in tile.into_iter().enumerate() {
            let (i, j) = if f == 0 {
                (f0 + m, slow)
            } else {
                (slow, f0 + m)
            };
            out[i * ny + j] = e;
        }
    }
    Some(out)
}

/// Whether every sample is finite: an exponent-bits test folded with OR, which vectorises.
#[inline]
fn all_finite(col: &[f32]) -> bool {
    col.iter().fold(0u32, |acc, v| {
        acc | u32::from(v.to_bits() & 0x7F80_0000 == 0x7F80_0000)
    }) == 0
}

/// The A-scan's quarter level: the 4th smallest of 16 samples spread over it (a streak lifts
/// all of it), kept in a sorted array of four rather than selected.
#[inline]
fn quarter_level<T: Level>(col: &[T]) -> f32 {
    let mut low = [f32::INFINITY; 4];
    for &v in col.iter().step_by((col.len() / 16).max(1)).take(16) {
        let v = v.level();
        if v < low[3] {
            let mut k = 3;
            while k > 0 && low[k - 1] > v {
                low[k] = low[k - 1];
                k -= 1;
            }
            low[k] = v;
        }
    }
    if low[3].is_finite() {
        low[3]
    } else {
        low.iter()
            .copied()
            .filter(|v| v.is_finite())
            .fold(f32::NEG_INFINITY, f32::max)
    }
}

/// The candidate echoes of one A-scan (see the module documentation).
fn echoes_in<T: Level>(
    col: &[T],
    dz: f64,
    lv: &Levels<'_>,
    shadow_len: usize,
    max_run: usize,
    win: &mut Vec<f32>,
) -> Candidates {
    let st = lv.stats;
    let mut out: Candidates = [None; MAX_CANDIDATES];
    // The A-scan's own background: its quarter level against the noise's.
    let lift = (quarter_level(col) - st.q25).max(0.0);
    let own = st.q25 + lift + SPREADS_FROM_QUARTER * st.spread;
    let quiet = st.floor + lift + st.spread;
    // The row thresholds already include the global one; the A-scan's own level is one more.
    let own = own.max(lv.threshold);
    let strong = |k: usize, v: T| {
        let v = v.level();
        v >= lv.rows[k] && v >= own
    };
    // Skip 16 samples at a time while none is strong (most of an A-scan is noise).
    let n = col.len();
    let mut k = 0;
    while k < n {
        let end = (k + 16).min(n);
        let any = col[k..end]
            .iter()
            .zip(&lv.rows[k..end])
            .fold(false, |acc, (&v, &t)| {
                let v = v.level();
                acc | ((v >= t) & (v >= own))
            });
        if !any {
            k = end;
            continue;
        }
        while k < end && !strong(k, col[k]) {
            k += 1;
        }
        if k == end {
            continue;
        }
        let top = k;
        while k < n && strong(k, col[k]) {
            k += 1;
        }
        let last = k - 1;
        if last - top > max_run {
            continue;
        }
        // A run dimmer than every candidate kept (each with a shadow) is not worth its test.
        let peak = col[top..=last]
            .iter()
            .map(|v| v.level())
            .fold(f32::NEG_INFINITY, f32::max);
        if out[MAX_CANDIDATES - 1].is_some_and(|c| c.shadow && c.peak >= peak) {
            continue;
        }
        // Without a shadow it can only replace a brighter candidate of its kind: none (most of
        // tissue's runs end here, after a few samples of the shadow test).
        let shadow = has_shadow(col, last, quiet, shadow_len);
        if !shadow && out.iter().flatten().any(|c| !c.shadow && c.peak >= peak) {
            continue;
        }
        // The run and a sample before and after it, as f32, for its sub-voxel surface.
        let w0 = top.saturating_sub(1);
        let w1 = (last + 2).min(n);
        win.clear();
        win.extend(col[w0..w1].iter().map(|v| v.level()));
        let levels = [st.floor, lv.threshold];
        if let Some(z) = surface_of(win, top - w0, last - w0, dz, levels) {
            let z_um = z + w0 as f64 * dz;
            insert(&mut out, Echo { z_um, peak, shadow });
        }
    }
    out
}

/// The A-scan's own level must be cleared by this many noise spreads above its quarter level
/// (the quarter level of unaveraged noise lies 5.6 dB below its mode, so noise A-scans keep
/// the global threshold).
const SPREADS_FROM_QUARTER: f32 = 1.6;

/// Keeps the candidates that cast a shadow before those that do not (of which one at most:
/// tissue fills an A-scan with them), each group brightest first.
fn insert(out: &mut Candidates, e: Echo) {
    let key = |c: &Echo| (c.shadow, c.peak);
    if !e.shadow {
        if let Some(k) = out.iter().position(|c| c.is_some_and(|c| !c.shadow)) {
            if out[k].is_some_and(|c| c.peak < e.peak) {
                out[k] = Some(e);
            }
            return;
        }
    }
    let pos = out
        .iter()
        .position(|c| c.is_none_or(|c| key(&e) > key(&c)))
        .unwrap_or(MAX_CANDIDATES);
    if pos < MAX_CANDIDATES {
        out.copy_within(pos..MAX_CANDIDATES - 1, pos + 1);
        out[pos] = Some(e);
    }
}

/// Whether the A-scan is quiet beneath the run ending at `last`: in the `shadow_len` samples
/// from two past its end (the point spread's tail), at most [`SHADOW_MAX_FRACTION`] above
/// `quiet`. An echo too near the bottom to show its shadow has none. The count stops as soon
/// as too many are loud (in tissue, within a few samples).
fn has_shadow<T: Level>(col: &[T], last: usize, quiet: f32, shadow_len: usize) -> bool {
    let start = (last + 3).min(col.len());
    let end = (start + shadow_len).min(col.len());
    let allowed = (SHADOW_MAX_FRACTION * (end - start) as f64) as usize;
    let mut loud = 0;
    end - start >= shadow_len.min(8)
        && col[start..end].iter().all(|&v| {
            loud += usize::from(v.level() > quiet);
            loud <= allowed
        })
}

/// The sub-voxel depth (µm) of the surface of the run `top..=last` of `col` (see the module
/// documentation); `col` holds the run and, if there is one, the sample before it and after.
fn surface_of(
    col: &[f32],
    top: usize,
    last: usize,
    dz: f64,
    [floor, threshold]: [f32; 2],
) -> Option<f64> {
    let (mut k, mut peak) = (top, col[top]);
    for (kk, &v) in col.iter().enumerate().take(last + 1).skip(top) {
        if v > peak {
            (k, peak) = (kk, v);
        }
    }
    let prev_of = |k: usize| if k > 0 { col[k - 1] } else { floor };
    let (prev, next) = (prev_of(k), col.get(k + 1).copied().unwrap_or(floor));
    let plateau = next >= peak - 1e-6 * (peak - floor).abs().max(1e-30);
    // A solid object is long and as bright at its far end as near its peak (a binary mask, a
    // rod). A tilted surface seen through a wide spot is long too, but fades on both sides.
    let run = &col[top..=last];
    let third = run.len().div_ceil(3);
    let far_end = run[run.len() - third..]
        .iter()
        .map(|&v| f64::from(v))
        .sum::<f64>()
        / third as f64;
    let solid = far_end >= f64::from(peak) - 0.4 * f64::from(peak - threshold);
    let pos = if (last - top + 1) as f64 * dz > SOLID_RUN_UM && solid {
        // A solid object: the surface is its leading edge, where the profile crosses halfway
        // from the floor to the run's mean level.
        let level = run.iter().map(|&v| f64::from(v)).sum::<f64>() / run.len() as f64;
        let half = 0.5 * (level + f64::from(floor));
        let (before, first) = (f64::from(prev_of(top)), f64::from(col[top]));
        if top > 0 && first > before {
            (top as f64 - 1.0) + ((half - before) / (first - before)).clamp(0.0, 1.0)
        } else {
            top as f64 - 0.5
        }
    } else if plateau {
        // A thin flat-topped echo (clipped at the detector's full scale): the point spread is
        // symmetric, so its centre is the middle of the plateau.
        let eps = 1e-6 * (peak - floor).abs().max(1e-30);
        let end = (k..=last)
            .take_while(|&kk| col[kk] >= peak - eps)
            .last()
            .unwrap_or(k);
        0.5 * (k + end) as f64
    } else {
        // A point-spread echo: the vertex of the parabola through the peak and neighbours.
        let den = f64::from(prev) - 2.0 * f64::from(peak) + f64::from(next);
        let off = if den < 0.0 {
            0.5 * f64::from(prev - next) / den
        } else {
            0.0
        };
        k as f64 + off.clamp(-0.5, 0.5)
    };
    pos.is_finite().then_some(pos * dz)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A Gaussian point spread in dB is a parabola: `peak - a (k - k0)^2`, floored at 0.
    pub(super) fn parabola(n: usize, k0: f64, peak: f32, a: f32) -> Vec<f32> {
        (0..n)
            .map(|k| (peak - a * ((k as f64 - k0) as f32).powi(2)).max(0.0))
            .collect()
    }

    #[test]
    fn a_point_spread_echo_sits_at_its_parabolas_vertex() {
        // samples 1..=5 above the floor; the vertex at 3.3 samples, dz 4 um
        let col = parabola(7, 3.3, 10.0, 1.0);
        let z = surface_of(&col, 1, 5, 4.0, [0.0, 2.0]).unwrap();
        assert!((z - 13.2).abs() < 1e-5, "{z}");
        let z = surface_of(&parabola(7, 2.7, 10.0, 1.0), 1, 5, 2.0, [0.0, 2.0]).unwrap();
        assert!((z - 5.4).abs() < 1e-5, "{z}");
    }

    #[test]
    fn a_clipped_echo_sits_at_its_plateaus_middle() {
        let col = [0.0, 5.0, 10.0, 10.0, 10.0, 5.0, 0.0];
        let z = surface_of(&col, 1, 5, 4.0, [0.0, 2.0]).unwrap();
        assert_eq!(z, 12.0);
        // a plateau reaching the end of the window: its next sample is the floor's
        let col = [0.0, 6.0, 10.0, 10.0];
        assert_eq!(surface_of(&col, 1, 3, 2.0, [0.0, 2.0]), Some(5.0));
    }

    #[test]
    fn a_solid_run_longer_than_40_um_sits_at_its_leading_edges_half_level() {
        // 15 samples of 4 um (60 um), the first at 6, the rest at 10, the floor at 0 before it:
        // half level 0.5 * (146 / 15) crossed 0.811 of the way from the sample before
        let mut col = vec![0.0f32; 3];
        col.extend([6.0f32].iter().chain(&[10.0; 14]));
        col.push(0.0);
        let z = surface_of(&col, 3, 17, 4.0, [0.0, 2.0]).unwrap();
        let expect = (2.0 + (0.5 * 146.0 / 15.0) / 6.0) * 4.0;
        assert!((z - expect).abs() < 1e-9, "{z} vs {expect}");
        // no sample before it: half a sample before the run
        let z = surface_of(&col[3..], 0, 14, 4.0, [0.0, 2.0]).unwrap();
        assert_eq!(z, -2.0);
    }

    #[test]
    fn a_flat_run_of_exactly_40_um_is_a_plateau_and_one_sample_more_is_solid() {
        let mut col = vec![0.0f32];
        col.extend([10.0f32; 10]);
        col.push(0.0);
        // 10 x 4 um: not longer than 40 um, a plateau from sample 1 to 10
        assert_eq!(surface_of(&col, 1, 10, 4.0, [0.0, 2.0]), Some(22.0));
        col.insert(1, 10.0);
        // 11 x 4 um: solid, the edge halfway between the floor and the run's level
        assert_eq!(surface_of(&col, 1, 11, 4.0, [0.0, 2.0]), Some(2.0));
    }

    #[test]
    fn a_long_run_fading_towards_its_far_end_is_not_solid() {
        // a tilted surface through a wide spot: 20 samples, the peak near the top, the far third
        // down to the threshold
        let mut col = vec![0.0f32];
        col.extend((0..20).map(|k| 10.0 - 8.0 * ((k as f32 - 2.0).abs() / 18.0)));
        col.push(0.0);
        // the peak at sample 3, neighbours symmetric: the vertex on it
        let z = surface_of(&col, 1, 20, 4.0, [0.0, 2.0]).unwrap();
        assert!((z - 12.0).abs() < 1e-5, "{z}");
    }

    #[test]
    fn the_quarter_level_is_the_4th_smallest_of_16_spread_samples() {
        // 64 samples, every 4th read: values 100 - k, the 16 read are 100, 96, ..., 40
        let col: Vec<f32> = (0..64).map(|k| 100.0 - k as f32).collect();
        assert_eq!(quarter_level(&col), 52.0);
        // 16 or fewer samples: all read
        let col = [9.0f32, 1.0, 7.0, 3.0, 5.0, 2.0, 8.0];
        assert_eq!(quarter_level(&col), 5.0);
        let col = [9u8, 1, 7, 3, 5, 2, 8];
        assert_eq!(quarter_level(&col), 5.0);
        let col = [900u16, 100, 700, 300, 500, 200, 800];
        assert_eq!(quarter_level(&col), 500.0);
        // fewer than four: the largest
        assert_eq!(quarter_level(&[5.0f32, 1.0, 3.0]), 5.0);
        assert_eq!(quarter_level::<f32>(&[]), f32::NEG_INFINITY);
        // ties kept: two equal lows and two others
        assert_eq!(quarter_level(&[4.0f32, 1.0, 1.0, 6.0, 2.0]), 4.0);
    }

    #[test]
    fn a_shadow_allows_a_quarter_of_its_samples_loud() {
        // echo ends at 5: the shadow is samples 8..20 (12), at most 3 above the quiet level
        let mut col = vec![0.0f32; 40];
        col[6] = 9.0;
        col[7] = 9.0; // within the point spread's tail: not counted
        col[20] = 9.0; // past the shadow
        assert!(has_shadow(&col, 5, 1.0, 12));
        for k in [8, 12, 19] {
            col[k] = 9.0;
        }
        assert!(has_shadow(&col, 5, 1.0, 12));
        col[15] = 1.0; // at the quiet level: not loud
        assert!(has_shadow(&col, 5, 1.0, 12));
        col[15] = 1.01;
        assert!(!has_shadow(&col, 5, 1.0, 12));
    }

    #[test]
    fn an_echo_too_near_the_bottom_has_no_shadow() {
        let col = vec![0.0f32; 20];
        // 8 samples left below (12..20): enough, whatever the shadow's length beyond 8
        assert!(has_shadow(&col, 9, 1.0, 12));
        // 7 left: too few
        assert!(!has_shadow(&col, 10, 1.0, 12));
        // a shadow of 6: 6 samples do
        assert!(has_shadow(&col, 11, 1.0, 6));
        assert!(!has_shadow(&col, 12, 1.0, 6));
        assert!(!has_shadow(&col, 19, 1.0, 6));
    }

    #[test]
    fn the_finite_test_refuses_nan_and_both_infinities() {
        assert!(all_finite(&[
            0.0,
            -1.0,
            f32::MAX,
            f32::MIN,
            f32::MIN_POSITIVE
        ]));
        assert!(all_finite(&[]));
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            assert!(!all_finite(&[1.0, bad, 2.0]), "{bad}");
        }
    }

    fn echo(peak: f32, shadow: bool) -> Echo {
        Echo {
            z_um: f64::from(peak),
            peak,
            shadow,
        }
    }

    #[test]
    fn candidates_keep_shadows_first_brightest_first_and_one_without() {
        let mut out: Candidates = [None; MAX_CANDIDATES];
        insert(&mut out, echo(5.0, false));
        insert(&mut out, echo(3.0, true));
        assert_eq!(out, [Some(echo(3.0, true)), Some(echo(5.0, false)), None]);
        // a dimmer echo without a shadow does not replace the one kept; a brighter one does
        insert(&mut out, echo(4.0, false));
        assert_eq!(out[1], Some(echo(5.0, false)));
        insert(&mut out, echo(6.0, false));
        assert_eq!(out, [Some(echo(3.0, true)), Some(echo(6.0, false)), None]);
        insert(&mut out, echo(7.0, true));
        insert(&mut out, echo(2.0, true));
        assert_eq!(
            out,
            [
                Some(echo(7.0, true)),
                Some(echo(3.0, true)),
                Some(echo(2.0, true))
            ]
        );
        // full: the brightest shadows stay, the dimmest falls off; dimmer ones are not kept
        insert(&mut out, echo(4.0, true));
        assert_eq!(
            out,
            [
                Some(echo(7.0, true)),
                Some(echo(4.0, true)),
                Some(echo(3.0, true))
            ]
        );
        insert(&mut out, echo(1.0, true));
        insert(&mut out, echo(9.0, false));
        assert_eq!(out[2], Some(echo(3.0, true)));
    }

    /// Noise at 0 with spread 1 and its 25th percentile at 0: an A-scan at 0 keeps the
    /// threshold 2 (its own level is 1.6) and its quiet level is 1.
    const STATS: NoiseStats = NoiseStats {
        floor: 0.0,
        spread: 1.0,
        threshold: 2.0,
        max: 20.0,
        min: -5.0,
        q25: 0.0,
    };

    fn run(col: &[f32], rows: &[f32], max_run: usize) -> Candidates {
        run_with(&STATS, col, rows, max_run)
    }

    /// The candidates of `col` (4 µm rows, a 12-sample shadow) under the noise of `stats`.
    pub(super) fn run_with(
        stats: &NoiseStats,
        col: &[f32],
        rows: &[f32],
        max_run: usize,
    ) -> Candidates {
        let lv = Levels {
            stats,
            rows,
            threshold: stats.threshold,
        };
        echoes_in(col, 4.0, &lv, 12, max_run, &mut Vec::new())
    }

    pub(super) fn add(col: &mut [f32], k0: f64, peak: f32) {
        for (k, v) in col.iter_mut().enumerate() {
            *v = v.max(peak - 2.0 * ((k as f64 - k0) as f32).powi(2));
        }
    }

    #[test]
    fn an_echo_with_quiet_beneath_is_found_at_its_vertex_with_a_shadow() {
        let mut col = vec![0.0f32; 64];
        // straddling the 16-sample blocks the search skips by
        add(&mut col, 15.6, 10.0);
        let rows = vec![f32::NEG_INFINITY; 64];
        let c = run(&col, &rows, 250);
        let e = c[0].unwrap();
        assert!((e.z_um - 15.6 * 4.0).abs() < 1e-4, "{e:?}");
        assert!(e.shadow && c[1].is_none());
        assert_eq!(e.peak, col[16]);
    }

    #[test]
    fn an_echo_over_loud_samples_has_no_shadow_and_one_such_is_kept() {
        let mut col = vec![0.0f32; 64];
        add(&mut col, 10.0, 8.0);
        add(&mut col, 30.0, 12.0);
        // tissue beneath both: above the A-scan's quiet level (1), under the threshold
        for v in col.iter_mut().skip(13) {
            *v = v.max(1.5);
        }
        let rows = vec![f32::NEG_INFINITY; 64];
        let c = run(&col, &rows, 250);
        let e = c[0].unwrap();
        assert!(!e.shadow && (e.z_um - 120.0).abs() < 1e-4, "{c:?}");
        assert!(c[1].is_none());
    }

    #[test]
    fn a_rows_own_threshold_hides_an_echo_at_its_depth() {
        let mut col = vec![0.0f32; 64];
        add(&mut col, 20.0, 10.0);
        add(&mut col, 40.0, 10.0);
        let mut rows = vec![f32::NEG_INFINITY; 64];
        rows[18..23].fill(10.5);
        let c = run(&col, &rows, 250);
        assert!((c[0].unwrap().z_um - 160.0).abs() < 1e-4, "{c:?}");
        assert!(c[1].is_none());
        // at the row's level exactly, the echo's peak passes
        rows[20] = 10.0;
        let c = run(&col, &rows, 250);
        assert!(c[1].is_some(), "{c:?}");
    }

    #[test]
    fn a_streak_lifting_the_whole_ascan_is_no_echo_but_an_echo_on_it_is() {
        // the A-scan at 3 (above the threshold 2): its own level is 0 + 3 + 1.6 = 4.6
        let mut col = vec![3.0f32; 64];
        let rows = vec![f32::NEG_INFINITY; 64];
        assert_eq!(run(&col, &rows, 250), [None; MAX_CANDIDATES]);
        col[30] = 4.6;
        let c = run(&col, &rows, 250);
        assert!((c[0].unwrap().z_um - 120.0).abs() < 1e-9, "{c:?}");
        col[30] = 4.59;
        assert_eq!(run(&col, &rows, 250), [None; MAX_CANDIDATES]);
    }

    #[test]
    fn every_layout_finds_each_ascans_echo_at_its_own_index() {
        // 5 x 3 A-scans of 40 samples, A-scan (i, j) with an echo at row 8 + 4 i + 2 j + 0.3
        let (nx, ny, nz) = (5, 3, 40);
        let depth = |i: usize, j: usize| 8.0 + 4.0 * i as f64 + 2.0 * j as f64 + 0.3;
        let mut c_order = vec![0.0f32; nx * ny * nz];
        let mut x_fast = vec![0.0f32; nx * ny * nz];
        let mut y_fast = vec![0.0f32; nx * ny * nz];
        for i in 0..nx {
            for j in 0..ny {
                let mut col = vec![0.0f32; nz];
                add(&mut col, depth(i, j), 10.0);
                for (k, &v) in col.iter().enumerate() {
                    c_order[(i * ny + j) * nz + k] = v;
                    x_fast[i + nx * (j + ny * k)] = v;
                    y_fast[j + ny * (i + nx * k)] = v;
                }
            }
        }
        let rows = vec![f32::NEG_INFINITY; nz];
        let lv = Levels {
            stats: &STATS,
            rows: &rows,
            threshold: STATS.threshold,
        };
        let u8s: Vec<u8> = c_order.iter().map(|&v| v as u8).collect();
        let views = [
            VolumeView::c_order(&c_order, [nx, ny, nz], [8.0, 8.0, 4.0]).unwrap(),
            VolumeView::new(&x_fast, [nx, ny, nz], [1, nx, nx * ny], [8.0, 8.0, 4.0]).unwrap(),
            VolumeView::new(&y_fast, [nx, ny, nz], [ny, 1, nx * ny], [8.0, 8.0, 4.0]).unwrap(),
        ];
        for (v, view) in views.iter().enumerate() {
            let out = find_echoes(view, &lv).unwrap();
            assert_eq!(out.len(), nx * ny);
            for i in 0..nx {
                for j in 0..ny {
                    let e = out[i * ny + j][0].unwrap();
                    assert!(
                        (e.z_um - 4.0 * depth(i, j)).abs() < 1e-3,
                        "view {v} ({i}, {j}): {e:?}"
                    );
                }
            }
        }
        // 8-bit samples: each A-scan's echo within the rounding of its samples
        let view =
            VolumeView::c_order_of(Samples::U8(&u8s), [nx, ny, nz], [8.0, 8.0, 4.0]).unwrap();
        let out = find_echoes(&view, &lv).unwrap();
        for i in 0..nx {
            for j in 0..ny {
                let e = out[i * ny + j][0].unwrap();
                assert!(
                    (e.z_um - 4.0 * depth(i, j)).abs() < 1.0,
                    "u8 ({i}, {j}): {e:?}"
                );
            }
        }
        // a NaN anywhere: no candidates at all
        let mut bad = x_fast.clone();
        bad[77] = f32::NAN;
        let view = VolumeView::new(&bad, [nx, ny, nz], [1, nx, nx * ny], [8.0, 8.0, 4.0]).unwrap();
        assert!(find_echoes(&view, &lv).is_none());
    }

    #[test]
    fn a_fourth_shadowed_echo_brighter_than_the_three_kept_displaces_the_dimmest() {
        let mut col = vec![0.0f32; 80];
        for (k0, peak) in [(10.0, 8.0), (25.0, 7.0), (40.0, 9.0), (55.0, 12.0)] {
            add(&mut col, k0, peak);
        }
        let rows = vec![f32::NEG_INFINITY; 80];
        let c = run(&col, &rows, 250);
        let peaks: Vec<f32> = c.iter().map(|e| e.unwrap().peak).collect();
        assert_eq!(peaks, [12.0, 9.0, 8.0]);
        assert!(c.iter().all(|e| e.unwrap().shadow));
        // a dimmer fourth one changes nothing
        add(&mut col, 70.0, 5.0);
        assert_eq!(run(&col, &rows, 250), c);
    }

    #[test]
    fn a_run_longer_than_the_longest_echo_is_skipped() {
        let mut col = vec![0.0f32; 64];
        col[10..16].fill(10.0);
        let rows = vec![f32::NEG_INFINITY; 64];
        // 6 samples: last - top = 5
        assert!(run(&col, &rows, 5)[0].is_some());
        assert!(run(&col, &rows, 4)[0].is_none());
    }
}

#[cfg(test)]
#[path = "unit/segment.rs"]
mod unit;
