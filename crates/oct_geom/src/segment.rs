//! Segmentation: per A-scan, the tool's echo (a strong echo with a shadow beneath it), then
//! the largest connected surface of such echoes.
//!
//! Metal is opaque, so the deepest strong echo of an A-scan through the tool is the tool's own
//! and nothing but noise lies beneath it. Tissue fades gradually (attenuation), so beneath its
//! deepest strong voxel there is still signal above the noise. The *shadow test* asks that, in
//! the [`SHADOW_UM`] below the echo, at most [`SHADOW_MAX_FRACTION`] of the voxels exceed
//! the noise floor by one spread. It holds for a thin specular echo and for a solid bright
//! object alike (the echo is the run of strong voxels ending at the deepest one).
//!
//! The surface depth of an echo is sub-voxel: the vertex of the parabola through the peak and
//! its two neighbours (exact for a Gaussian point spread in dB), or, on a plateau (a solid or
//! saturated object), the half-level crossing of its leading edge.

use crate::threshold::NoiseStats;
use crate::volume::VolumeView;
use rayon::prelude::*;

/// Depth range (µm) below an echo in which the shadow is checked.
pub const SHADOW_UM: f64 = 100.0;
/// At most this fraction of the shadow may stand one noise spread above the floor.
pub const SHADOW_MAX_FRACTION: f64 = 0.25;
/// A run of strong voxels longer than this (µm) is a solid object, not a point-spread echo
/// (a 5 µm source's echo stays above the threshold for about 10 µm).
const SOLID_RUN_UM: f64 = 40.0;
/// Longest run of strong voxels (µm) accepted as one echo (a solid tool up to 0.5 mm thick).
const MAX_RUN_UM: f64 = 1000.0;

/// The tool's echo in one A-scan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Echo {
    /// Sub-voxel depth of the surface (µm).
    pub z_um: f64,
    /// Peak value of the echo (volume units).
    pub peak: f32,
}

/// Finds the tool's echo in every A-scan, in parallel. Index `i * ny + j`.
///
/// Returns `None` if any sample is NaN or infinite: the check rides on the same pass over the
/// memory (each A-scan is checked while it sits in the L1 cache).
pub fn find_echoes(
    vol: &VolumeView<'_>,
    stats: &NoiseStats,
    threshold: f32,
) -> Option<Vec<Option<Echo>>> {
    let [nx, ny, nz] = vol.shape();
    let dz = vol.voxel_um()[2];
    let shadow_len = ((SHADOW_UM / dz).ceil() as usize).max(6);
    let max_run = ((MAX_RUN_UM / dz).ceil() as usize).max(4);
    let quiet = stats.floor + stats.spread;
    let one = |col: &[f32]| -> Result<Option<Echo>, ()> {
        if !all_finite(col) {
            return Err(());
        }
        Ok(echo_in(
            col,
            dz,
            threshold,
            quiet,
            stats.floor,
            shadow_len,
            max_run,
        ))
    };
    if vol.z_contiguous() {
        return (0..nx * ny)
            .into_par_iter()
            .map_init(Vec::new, |scratch, a| {
                one(vol.ascan(a / ny, a % ny, scratch))
            })
            .collect::<Result<Vec<_>, ()>>()
            .ok();
    }
    // Strided A-scans: work in tiles of TILE neighbours along the fast lateral axis.
    const TILE: usize = 16;
    let f = vol.fast_lateral_axis();
    let (n_fast, n_slow) = if f == 0 { (nx, ny) } else { (ny, nx) };
    let tiles_per_line = n_fast.div_ceil(TILE);
    let tiles: Vec<Vec<Option<Echo>>> = (0..n_slow * tiles_per_line)
        .into_par_iter()
        .map_init(Vec::new, |scratch, t| {
            let (slow, f0) = (t / tiles_per_line, (t % tiles_per_line) * TILE);
            let len = TILE.min(n_fast - f0);
            let (i, j) = if f == 0 { (f0, slow) } else { (slow, f0) };
            vol.gather_tile(i, j, len, scratch);
            scratch.chunks(nz).map(one).collect::<Result<Vec<_>, ()>>()
        })
        .collect::<Result<Vec<_>, ()>>()
        .ok()?;
    let mut out = vec![None; nx * ny];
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

/// Index of the deepest sample at or above `threshold`, scanning 16 samples at a time.
#[inline]
fn deepest_at_least(col: &[f32], threshold: f32) -> Option<usize> {
    let mut end = col.len();
    while end > 0 {
        let start = end.saturating_sub(16);
        let chunk = &col[start..end];
        if chunk.iter().fold(false, |acc, &v| acc | (v >= threshold)) {
            return chunk
                .iter()
                .rposition(|&v| v >= threshold)
                .map(|k| start + k);
        }
        end = start;
    }
    None
}

/// The echo of one A-scan (see the module documentation).
#[inline]
fn echo_in(
    col: &[f32],
    dz: f64,
    threshold: f32,
    quiet: f32,
    floor: f32,
    shadow_len: usize,
    max_run: usize,
) -> Option<Echo> {
    let last = deepest_at_least(col, threshold)?;
    // Shadow test, two voxels below the echo's end (the point spread's tail).
    let start = (last + 3).min(col.len());
    let end = (start + shadow_len).min(col.len());
    // An echo too near the bottom to show its shadow is not taken (tissue cut by the end of
    // the depth range would otherwise pass).
    if end - start < shadow_len.min(8) {
        return None;
    }
    let loud = col[start..end].iter().filter(|&&v| v > quiet).count();
    if loud as f64 > SHADOW_MAX_FRACTION * (end - start) as f64 {
        return None;
    }
    // The run of strong voxels ending at `last`.
    let mut top = last;
    while top > 0 && col[top - 1] >= threshold {
        top -= 1;
        if last - top > max_run {
            return None;
        }
    }
    let (mut k, mut peak) = (top, col[top]);
    for (kk, &v) in col.iter().enumerate().take(last + 1).skip(top) {
        if v > peak {
            (k, peak) = (kk, v);
        }
    }
    let prev_of = |k: usize| if k > 0 { col[k - 1] } else { floor };
    let (prev, next) = (prev_of(k), col.get(k + 1).copied().unwrap_or(floor));
    let plateau = next >= peak - 1e-6 * (peak - floor).abs().max(1e-30);
    let pos = if (last - top + 1) as f64 * dz > SOLID_RUN_UM {
        // A solid (or saturated) object: the surface is its leading edge, where the profile
        // crosses halfway from the floor to the run's mean level.
        let run = &col[top..=last];
        let level = run.iter().map(|&v| f64::from(v)).sum::<f64>() / run.len() as f64;
        let half = 0.5 * (level + f64::from(floor));
        let (before, first) = (f64::from(prev_of(top)), f64::from(col[top]));
        if top > 0 && first > before {
            (top as f64 - 1.0) + ((half - before) / (first - before)).clamp(0.0, 1.0)
        } else {
            top as f64 - 0.5
        }
    } else if plateau {
        // A thin flat-topped echo: halfway up its leading edge.
        let half = 0.5 * (peak + floor.min(prev));
        if k == 0 || prev >= half {
            k as f64 - 0.5
        } else {
            (k - 1) as f64 + f64::from((half - prev) / (peak - prev))
        }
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
    Some(Echo {
        z_um: pos * dz,
        peak,
    })
}

/// Labels 8-connected components of echoes on the A-scan grid; neighbours connect when their
/// depths differ by at most `max_jump_um`. Returns the members of the largest component and
/// the number of components.
pub fn largest_component(
    echoes: &[Option<Echo>],
    nx: usize,
    ny: usize,
    max_jump_um: f64,
) -> (Vec<usize>, usize) {
    let mut parent: Vec<u32> = (0..echoes.len() as u32).collect();
    fn find(p: &mut [u32], mut a: usize) -> usize {
        while p[a] as usize != a {
            p[a] = p[p[a] as usize];
            a = p[a] as usize;
        }
        a
    }
    for i in 0..nx {
        for j in 0..ny {
            let a = i * ny + j;
            let Some(ea) = echoes[a] else { continue };
            // Neighbours already visited: (i-1, j-1), (i-1, j), (i-1, j+1), (i, j-1).
            let mut nb = [usize::MAX; 4];
            if i > 0 {
                if j > 0 {
                    nb[0] = a - ny - 1;
                }
                nb[1] = a - ny;
                if j + 1 < ny {
                    nb[2] = a - ny + 1;
                }
            }
            if j > 0 {
                nb[3] = a - 1;
            }
            for &b in nb.iter().filter(|&&b| b != usize::MAX) {
                if let Some(eb) = echoes[b] {
                    if (ea.z_um - eb.z_um).abs() <= max_jump_um {
                        let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
                        if ra != rb {
                            parent[ra.max(rb)] = ra.min(rb) as u32;
                        }
                    }
                }
            }
        }
    }
    let mut size = vec![0u32; echoes.len()];
    let mut n_components = 0;
    for (a, e) in echoes.iter().enumerate() {
        if e.is_some() {
            let r = find(&mut parent, a);
            if size[r] == 0 {
                n_components += 1;
            }
            size[r] += 1;
        }
    }
    let Some(best) = (0..size.len()).max_by_key(|&r| (size[r], std::cmp::Reverse(r))) else {
        return (Vec::new(), 0);
    };
    if size[best] == 0 {
        return (Vec::new(), 0);
    }
    let members = (0..echoes.len())
        .filter(|&a| echoes[a].is_some() && find(&mut parent, a) == best)
        .collect();
    (members, n_components)
}
