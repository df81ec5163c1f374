//! The automatic threshold: from the noise floor's own statistics, not from a global Otsu.
//!
//! Most voxels of a tool scan are noise (above the tissue, in the tool's shadow, deep in the
//! eye), so the mode of the sample histogram (or the median, if larger: flat-topped noise has
//! no clear mode) is the noise floor whatever the gain, and the distance from the floor down
//! to the 5th percentile measures the noise's spread whatever the
//! scanner's averaging (12.9 dB for the log-exponential law of unaveraged speckle, 1.64 sigma
//! for noise that averaging has made Gaussian in dB). A voxel is a *strong echo* when it stands
//! [`SPREADS_ABOVE_NOISE`] spreads above the floor: 25.8 dB for unaveraged noise, where noise
//! exceeds it with probability e^-380, and 3.3 sigma for Gaussian noise. Tissue may exceed the
//! threshold too; it is told from the tool by the shadow test in [`crate::segment`], so a
//! brighter retina cannot "win" the threshold as it does Otsu's between-class variance.
//!
//! Scanners add fixed patterns at constant depth: the DC/reference line and the saturated rows
//! at zero delay span every A-scan. [`row_thresholds`] raises the threshold of each depth row
//! to stand clear of that row's own typical level across the field (median plus its spread),
//! so a structure spanning the whole field at one depth is never taken for an echo, while a
//! tool crossing such a line still stands above it. Only finite samples enter the statistics
//! (-inf means "no signal").

use crate::volume::VolumeView;

/// A strong echo stands this many noise spreads above the noise floor's mode.
pub const SPREADS_ABOVE_NOISE: f32 = 2.0;

/// About this many A-scans are sampled for the histogram (all their depths are used).
const SAMPLED_ASCANS: usize = 2048;

/// Share of the depth rows (the quietest) the noise statistics are taken from.
const NOISE_ROWS: f64 = 0.4;

/// A-scans sampled for the per-row background (every row's median and spread).
const ROW_ASCANS: usize = 512;

/// Histogram bins across the sampled range.
const BINS: usize = 1024;

/// The noise floor's statistics and the threshold derived from them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseStats {
    /// The noise floor: the larger of the histogram's mode and the median (volume units).
    pub floor: f32,
    /// The noise's spread: max(floor, median) minus the 5th percentile (the same units).
    pub spread: f32,
    /// The strong-echo threshold, `floor + SPREADS_ABOVE_NOISE * spread`.
    pub threshold: f32,
    /// The largest sampled value, for a sanity check against the threshold.
    pub max: f32,
    /// The smallest finite sampled value (stands in for -inf samples).
    pub min: f32,
    /// The 25th percentile of the samples (mostly noise): a column's own quarter level
    /// compares with it.
    pub q25: f32,
}

/// Samples of a regular subsample of about `target` A-scans (all their depths), A-scan after
/// A-scan, with how many A-scans were taken.
fn sample_ascans(vol: &VolumeView<'_>, target: usize) -> (Vec<f32>, usize) {
    let [nx, ny, nz] = vol.shape();
    let mut sample = Vec::new();
    let mut scratch = Vec::new();
    if vol.z_contiguous() {
        let step = ((nx * ny) as f64 / target as f64).sqrt().max(1.0) as usize;
        for i in (step / 2..nx).step_by(step) {
            for j in (step / 2..ny).step_by(step) {
                sample.extend_from_slice(vol.ascan(i, j, &mut scratch));
            }
        }
    } else {
        // Tiles of 16 neighbouring A-scans, read row by row along the fast lateral axis.
        let tiles = (target / 16).max(1);
        let step = ((nx * ny) as f64 / tiles as f64).sqrt().max(1.0) as usize;
        let f = vol.fast_lateral_axis();
        for i in (step / 2..nx).step_by(step) {
            for j in (step / 2..ny).step_by(step) {
                let len = if f == 0 {
                    16.min(nx - i)
                } else {
                    16.min(ny - j)
                };
                vol.gather_tile(i, j, len, &mut scratch);
                sample.extend_from_slice(&scratch);
            }
        }
    }
    let n = sample.len() / nz.max(1);
    (sample, n)
}

/// Estimates the noise floor from a regular subsample of A-scans (finite samples only), on
/// the quieter 40 % of the depth rows (by their median across the field): rows of
/// tissue, of a DC line or of saturation do not enter it.
pub fn noise_stats(vol: &VolumeView<'_>) -> NoiseStats {
    let nz = vol.shape()[2];
    let (sample, n) = sample_ascans(vol, SAMPLED_ASCANS);
    let quiet = quiet_rows(&sample, n, nz);
    let mut values = Vec::with_capacity(n * quiet.len());
    for a in 0..n {
        let col = &sample[a * nz..(a + 1) * nz];
        values.extend(quiet.iter().map(|&k| col[k]).filter(|v| v.is_finite()));
    }
    stats_of(&values)
}

/// The rows whose median across (a quarter of) the sampled A-scans is among the lowest
/// [`NOISE_ROWS`] (at least 8, or all rows of a shallow volume).
fn quiet_rows(sample: &[f32], n: usize, nz: usize) -> Vec<usize> {
    if n == 0 || nz <= 8 {
        return (0..nz).collect();
    }
    let step = (n / 512).max(1);
    let mut row = Vec::with_capacity(n / step + 1);
    let mut medians: Vec<(f32, usize)> = (0..nz)
        .map(|k| {
            row.clear();
            row.extend(
                (0..n)
                    .step_by(step)
                    .map(|a| sample[a * nz + k])
                    .filter(|v| v.is_finite()),
            );
            if row.is_empty() {
                return (f32::INFINITY, k);
            }
            let m = row.len() / 2;
            (*row.select_nth_unstable_by(m, f32::total_cmp).1, k)
        })
        .collect();
    medians.sort_by(|a, b| a.0.total_cmp(&b.0));
    let keep = ((nz as f64 * NOISE_ROWS) as usize).max(8).min(nz);
    let mut rows: Vec<usize> = medians[..keep].iter().map(|m| m.1).collect();
    rows.sort_unstable();
    rows
}

/// Per depth row, the extra level a strong echo must reach there (on top of the global
/// threshold): for a row that carries a fixed pattern (its spread across the field, median
/// minus 5th percentile, under half the noise's: the same level in every A-scan, as a DC line
/// or a saturated row), the row's median plus [`SPREADS_ABOVE_NOISE`] of its own spread plus
/// half a noise spread; for speckled rows (noise, tissue) none (-inf): tissue is told from the
/// tool by its shadow and shape, not by its level.
pub fn row_thresholds(vol: &VolumeView<'_>, stats: &NoiseStats) -> Vec<f32> {
    use rayon::prelude::*;
    let nz = vol.shape()[2];
    let (sample, n) = sample_ascans(vol, ROW_ASCANS);
    if n == 0 {
        return vec![f32::NEG_INFINITY; nz];
    }
    (0..nz)
        .into_par_iter()
        .map_init(Vec::new, |row: &mut Vec<f32>, k| {
            row.clear();
            row.extend((0..n).map(|a| sample[a * nz + k]).filter(|v| v.is_finite()));
            if row.len() < 8 {
                return f32::NEG_INFINITY;
            }
            let m = row.len() / 2;
            let med = *row.select_nth_unstable_by(m, f32::total_cmp).1;
            let q = row.len() / 20;
            let q05 = *row.select_nth_unstable_by(q, f32::total_cmp).1;
            let spread = med - q05;
            if spread >= 0.5 * stats.spread {
                return f32::NEG_INFINITY;
            }
            med + SPREADS_ABOVE_NOISE * spread + 0.5 * stats.spread
        })
        .collect()
}

/// Noise statistics of a sample of values (all finite). A lower tail clipped at the sample's
/// minimum (more than 4 % of the samples on it: an 8-bit window cutting into the noise) is
/// read from the quantiles above it.
pub fn stats_of(sample: &[f32]) -> NoiseStats {
    let (lo, hi) = sample
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    if sample.is_empty() || hi <= lo {
        let v = if sample.is_empty() { 0.0 } else { lo };
        return NoiseStats {
            floor: v,
            spread: 0.0,
            threshold: f32::INFINITY,
            max: v,
            min: v,
            q25: v,
        };
    }
    let width = (hi - lo) / BINS as f32;
    let per_bin = 1.0 / width;
    let mut hist = vec![0u32; BINS];
    for &v in sample {
        let b = (((v - lo) * per_bin) as usize).min(BINS - 1);
        hist[b] += 1;
    }
    // Mode of the histogram smoothed over 5 bins (speckle makes single bins noisy).
    let smooth = |b: usize| -> u64 {
        hist[b.saturating_sub(2)..(b + 3).min(BINS)]
            .iter()
            .map(|&c| u64::from(c))
            .sum()
    };
    let mode_bin = (0..BINS)
        .max_by_key(|&b| (smooth(b), std::cmp::Reverse(b)))
        .unwrap_or(0);
    let floor = lo + (mode_bin as f32 + 0.5) * width;
    let quantile = |q: f64| -> f32 {
        let target = (sample.len() as f64 * q).ceil() as u64;
        let mut acc = 0u64;
        for (b, &c) in hist.iter().enumerate() {
            acc += u64::from(c);
            if acc >= target {
                return lo + b as f32 * width;
            }
        }
        hi
    };
    let (q05, q25, q50, q75) = (
        quantile(0.05),
        quantile(0.25),
        quantile(0.5),
        quantile(0.75),
    );
    // The spread is the larger of mode - q05 and median - q05 (equal for Gaussian noise, 12.9
    // and 11.3 dB for log-exponential speckle); the median guards flat-topped noise laws
    // (uniform, clipped) whose histogram mode is arbitrary, and the floor is at least the
    // median for the same reason. A noise-free (e.g. binary) background has no spread:
    // 2 % of the range above the floor then counts as clearly brighter than the background.
    let floor = floor.max(q50);
    let at_min = sample.iter().filter(|&&v| v == lo).count() as f64 / sample.len() as f64;
    let spread = if at_min >= 0.04 {
        // The noise's lower tail is clipped (an 8-bit window whose bottom cuts into the
        // noise): its spread from quantiles above the clip, scaled as for unaveraged speckle
        // (log-exponential: mode - q05 = 12.9 dB = 3.38 (median - q25) = 4.29 (q75 - median)).
        if at_min < 0.2 {
            3.38 * (q50 - q25)
        } else {
            4.29 * (q75 - q50)
        }
    } else {
        (floor - q05).max(q50 - q05)
    };
    let spread = spread.max(0.02 * (hi - floor)).max(1e-6 * (hi - lo));
    NoiseStats {
        floor,
        spread,
        threshold: floor + SPREADS_ABOVE_NOISE * spread,
        max: hi,
        min: lo,
        q25,
    }
}
