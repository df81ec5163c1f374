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

#[cfg(test)]
mod tests {
    use super::*;

    /// `n` quantiles of a triangular law on [0, 2] with its mode at 1 (floor 1, q05 = 0.316,
    /// q25 = 0.707, q50 = 1, q75 = 1.293), shuffled by a fixed stride.
    fn triangle(n: usize) -> Vec<f32> {
        let q = |u: f64| {
            if u <= 0.5 {
                (2.0 * u).sqrt()
            } else {
                2.0 - (2.0 * (1.0 - u)).sqrt()
            }
        };
        let mut v: Vec<f32> = (0..n)
            .map(|i| q((i as f64 + 0.5) / n as f64) as f32)
            .collect();
        v.rotate_left(n / 3);
        v
    }

    fn close(a: f32, b: f64, tol: f64) -> bool {
        (f64::from(a) - b).abs() < tol
    }

    #[test]
    fn a_symmetric_noise_law_gives_its_mode_and_mode_minus_q05() {
        let s = stats_of(&triangle(20000));
        // histogram bins are 2/1024 wide: the figures agree to a bin or two (achieved 1-2e-3)
        assert!(close(s.floor, 1.0, 5e-3), "{s:?}");
        let spread = 1.0 - 0.1f64.sqrt();
        assert!(close(s.spread, spread, 5e-3), "{s:?}");
        assert!(close(s.threshold, 1.0 + 2.0 * spread, 1e-2), "{s:?}");
        assert_eq!(s.threshold, s.floor + SPREADS_ABOVE_NOISE * s.spread);
        assert!(close(s.q25, 0.5f64.sqrt(), 5e-3), "{s:?}");
        // the extreme quantiles, at u = 0.5 / n and 1 - 0.5 / n
        let edge = (1.0 / 20000f64).sqrt();
        assert!(
            close(s.min, edge, 1e-6) && close(s.max, 2.0 - edge, 1e-6),
            "{s:?}"
        );
    }

    #[test]
    fn a_mode_above_the_median_is_the_floor_and_one_below_gives_the_median() {
        // density 2x on [0, 1]: mode at the top (smoothed over 5 bins: 2.5 bins below it),
        // median 0.707, q05 0.224
        let n = 20000;
        let up: Vec<f32> = (0..n)
            .map(|i| ((i as f64 + 0.5) / n as f64).sqrt() as f32)
            .collect();
        let s = stats_of(&up);
        assert!(close(s.floor, 1.0 - 2.5 / 1024.0, 2e-3), "{s:?}");
        assert!(close(s.spread, 1.0 - 0.05f64.sqrt(), 5e-3), "{s:?}");
        // density 2(1 - x): mode at the bottom, the median 0.293 is the floor, the spread the
        // median minus q05 (0.025)
        let down: Vec<f32> = up.iter().map(|&v| 1.0 - v).collect();
        let s = stats_of(&down);
        let (q50, q05) = (1.0 - 0.5f64.sqrt(), 1.0 - 0.95f64.sqrt());
        assert!(close(s.floor, q50, 3e-3), "{s:?}");
        assert!(close(s.spread, q50 - q05, 3e-3), "{s:?}");
    }

    /// The triangular law with its lowest `clipped` samples set to the next one (a window
    /// whose bottom cuts into the noise).
    fn clipped(n: usize, clipped: usize) -> Vec<f32> {
        let mut v = triangle(n);
        v.sort_by(f32::total_cmp);
        let at = v[clipped - 1];
        v[..clipped].fill(at);
        v.rotate_left(n / 3);
        v
    }

    #[test]
    fn a_clipped_lower_tail_is_read_from_the_quantiles_above_it() {
        let (q25, q50, q75) = (0.5f64.sqrt(), 1.0, 2.0 - 0.5f64.sqrt());
        // under 4 % at the minimum: not clipped, mode minus q05
        let s = stats_of(&clipped(10000, 399));
        assert!(close(s.spread, 1.0 - 0.1f64.sqrt(), 5e-3), "{s:?}");
        // 4 % to 20 %: 3.38 (median - q25)
        for k in [400, 1999] {
            let s = stats_of(&clipped(10000, k));
            assert!(close(s.spread, 3.38 * (q50 - q25), 2e-2), "{k}: {s:?}");
        }
        // 20 % and more: 4.29 (q75 - median)
        let s = stats_of(&clipped(10000, 2000));
        assert!(close(s.spread, 4.29 * (q75 - q50), 2e-2), "{s:?}");
    }

    #[test]
    fn a_noise_free_background_counts_2_percent_of_the_range_as_brighter() {
        let mut v = vec![0.0f32; 900];
        v.extend([10.0f32; 100]);
        let s = stats_of(&v);
        // the floor in the middle of the lowest bin (10 / 1024 wide)
        let floor = 0.5 * 10.0 / 1024.0;
        assert!(close(s.floor, floor, 1e-6), "{s:?}");
        assert!(close(s.spread, 0.02 * (10.0 - floor), 1e-6), "{s:?}");
        assert_eq!((s.min, s.max, s.q25), (0.0, 10.0, 0.0));
        // the same a million up: the same spread (the floor rounds to 1e6 in f32)
        let up: Vec<f32> = v.iter().map(|x| x + 1e6).collect();
        let s = stats_of(&up);
        assert!(
            close(s.floor, 1e6, 0.07) && close(s.spread, 0.2, 2e-3),
            "{s:?}"
        );
    }

    #[test]
    fn the_statistics_move_and_scale_with_the_samples() {
        let base = stats_of(&triangle(20000));
        // offset by 50: every level by 50, the spread the same (to a bin: 2 / 1024)
        let moved: Vec<f32> = triangle(20000).iter().map(|x| x + 50.0).collect();
        let s = stats_of(&moved);
        assert!(close(s.floor, f64::from(base.floor) + 50.0, 1e-4), "{s:?}");
        assert!(close(s.q25, f64::from(base.q25) + 50.0, 1e-4), "{s:?}");
        assert!(close(s.spread, f64::from(base.spread), 1e-4), "{s:?}");
        // scaled to a range of 1e-3: every figure scaled
        let small: Vec<f32> = triangle(20000).iter().map(|x| x * 5e-4).collect();
        let s = stats_of(&small);
        assert!(close(s.floor, f64::from(base.floor) * 5e-4, 1e-9), "{s:?}");
        assert!(
            close(s.spread, f64::from(base.spread) * 5e-4, 1e-9),
            "{s:?}"
        );
    }

    #[test]
    fn an_empty_or_constant_sample_has_no_threshold() {
        let s = stats_of(&[]);
        assert_eq!(
            s,
            NoiseStats {
                floor: 0.0,
                spread: 0.0,
                threshold: f32::INFINITY,
                max: 0.0,
                min: 0.0,
                q25: 0.0
            }
        );
        let s = stats_of(&[3.5; 10]);
        assert_eq!(
            (s.floor, s.max, s.min, s.q25, s.spread),
            (3.5, 3.5, 3.5, 3.5, 0.0)
        );
        assert_eq!(s.threshold, f32::INFINITY);
    }

    /// `n` A-scans of `nz` rows; row k of A-scan a at `level(k)`, raised by 100 where
    /// `a + k` is a multiple of 3 and lowered by 100 in A-scan 1 on odd rows (the median, not
    /// the first A-scan nor the smallest, gives the level).
    fn rows_sample(n: usize, nz: usize, level: impl Fn(usize) -> f32) -> Vec<f32> {
        (0..n)
            .flat_map(|a| (0..nz).map(move |k| (a, k)))
            .map(|(a, k)| {
                let up = if (a + k) % 3 == 0 { 100.0 } else { 0.0 };
                let down = if a == 1 && k % 2 == 1 { 100.0 } else { 0.0 };
                level(k) + up - down
            })
            .collect()
    }

    #[test]
    fn the_quiet_rows_are_the_lowest_40_percent_by_median() {
        // 30 rows, the level a permutation of 0..30: the 12 lowest levels
        let level = |k: usize| ((k * 7) % 30) as f32;
        let rows = quiet_rows(&rows_sample(10, 30, level), 10, 30);
        let want: Vec<usize> = (0..30).filter(|&k| level(k) < 12.0).collect();
        assert_eq!(rows, want);
        // at least 8 rows: 20 rows keep 8, 9 rows keep 8 (the loudest goes)
        let rows = quiet_rows(&rows_sample(10, 20, |k| k as f32), 10, 20);
        assert_eq!(rows, (0..8).collect::<Vec<_>>());
        let rows = quiet_rows(&rows_sample(5, 9, |k| (8 - k) as f32), 5, 9);
        assert_eq!(rows, (1..9).collect::<Vec<_>>());
        // a shallow volume or no A-scans: every row
        assert_eq!(
            quiet_rows(&rows_sample(5, 8, |k| k as f32), 5, 8),
            (0..8).collect::<Vec<_>>()
        );
        assert_eq!(quiet_rows(&[], 0, 12), (0..12).collect::<Vec<_>>());
    }

    #[test]
    fn a_row_without_finite_samples_is_never_quiet() {
        // rows 0..4 hold -inf only ("no signal"): the quiet rows are the lowest finite ones
        let level = |k: usize| if k < 4 { f32::NEG_INFINITY } else { k as f32 };
        let rows = quiet_rows(&rows_sample(10, 20, level), 10, 20);
        assert_eq!(rows, (4..12).collect::<Vec<_>>());
    }

    /// A 16 x 16 x 32 volume of seeded uniform noise on [0, 10], with row 5 at 7 everywhere (a
    /// DC line), row 9 at 7 but for a 0.2-wide ripple and row 12 at 7 but for a 2-wide one.
    fn dc_volume() -> Vec<f32> {
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        let mut v = Vec::with_capacity(16 * 16 * 32);
        for a in 0..256 {
            for k in 0..32 {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                let u = (state >> 40) as f32 / (1u64 << 24) as f32;
                v.push(match k {
                    5 => 7.0,
                    9 => 7.0 + 0.2 * (a % 5) as f32 / 4.0,
                    12 => 7.0 + 2.0 * (a % 5) as f32 / 4.0,
                    _ => 10.0 * u,
                });
            }
        }
        v
    }

    #[test]
    fn a_row_at_one_level_across_the_field_gets_its_own_threshold() {
        let v = dc_volume();
        let view = VolumeView::c_order(&v, [16, 16, 32], [8.0, 8.0, 4.0]).unwrap();
        let stats = noise_stats(&view);
        // uniform noise on [0, 10]: the floor near the median (5), the spread near 5 - 0.5;
        // the quietest rows' medians lie a little below (achieved 4.64 and 4.17)
        assert!(
            close(stats.floor, 4.7, 0.3) && close(stats.spread, 4.2, 0.3),
            "{stats:?}"
        );
        let rows = row_thresholds(&view, &stats);
        assert_eq!(rows.len(), 32);
        assert_eq!(rows[5], 7.0 + 0.5 * stats.spread);
        // each ripple's spread (its median minus its 5th percentile: 7.1 - 7.0 in row 9, 8 - 7
        // in row 12, under half the noise's spread) twice above its median
        for (k, median, spread) in [(9, 7.1, 0.1), (12, 8.0, 1.0)] {
            assert!(
                close(
                    rows[k],
                    median + 2.0 * spread + 0.5 * f64::from(stats.spread),
                    1e-5
                ),
                "row {k}: {}",
                rows[k]
            );
        }
        for (k, &t) in rows.iter().enumerate() {
            if k != 5 && k != 9 && k != 12 {
                assert_eq!(t, f32::NEG_INFINITY, "row {k}");
            }
        }
    }

    #[test]
    fn about_the_target_number_of_ascans_is_sampled_in_either_layout() {
        let v = vec![0.0f32; 64 * 64 * 4];
        let c = VolumeView::c_order(&v, [64, 64, 4], [8.0, 8.0, 4.0]).unwrap();
        let f = VolumeView::new(&v, [64, 64, 4], [1, 64, 4096], [8.0, 8.0, 4.0]).unwrap();
        for (name, view) in [("C order", c), ("x fastest", f)] {
            for target in [512, 2048] {
                let (sample, n) = sample_ascans(&view, target);
                assert_eq!(sample.len(), 4 * n);
                assert!(
                    target / 2 <= n && n <= 2 * target,
                    "{name}: {n} A-scans for {target}"
                );
            }
        }
    }

    #[test]
    fn a_row_with_under_8_finite_samples_has_no_threshold_of_its_own() {
        let mut v = dc_volume();
        // row 5 (the DC line) holds -inf but in 8 A-scans, then in 7
        for (a, col) in v.chunks_mut(32).enumerate() {
            if a >= 8 {
                col[5] = f32::NEG_INFINITY;
            }
        }
        let view = VolumeView::c_order(&v, [16, 16, 32], [8.0, 8.0, 4.0]).unwrap();
        let stats = noise_stats(&view);
        assert!(row_thresholds(&view, &stats)[5].is_finite());
        v.chunks_mut(32).nth(7).unwrap()[5] = f32::NEG_INFINITY;
        let view = VolumeView::c_order(&v, [16, 16, 32], [8.0, 8.0, 4.0]).unwrap();
        assert_eq!(row_thresholds(&view, &stats)[5], f32::NEG_INFINITY);
    }
}

#[cfg(test)]
#[path = "unit/threshold.rs"]
mod unit;
