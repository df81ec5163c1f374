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
