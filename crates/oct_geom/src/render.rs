//! The forward model's per-A-scan work: the pencil field of one A-scan, and its detection.
//!
//! See [`crate::forward`] for the pipeline. A band buffer holds the complex field of rows
//! `k0..nz` of an A-scan as interleaved (re, im) pairs, in units of the noise's amplitude.

use crate::artefacts::Artefacts;
use crate::forward::Scene;
use crate::speckle::{complex_normal, fast_db, speckle_db_with, speckle_table, AscanRng, Stream};

/// The tool's echo in one A-scan.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Echo {
    /// Optical depth of the surface (image µm, before motion).
    pub(crate) z_um: f64,
    /// Field amplitude (square root of the echo's intensity).
    pub(crate) amp: f64,
    /// Phasor: specular part plus the diffuse draw, real part.
    pub(crate) re: f64,
    /// Phasor, imaginary part.
    pub(crate) im: f64,
    /// Whether the specular echo reaches the detector's full scale (a streak).
    pub(crate) saturates: bool,
}

/// The geometry one A-scan sees.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Column {
    /// Optical depth of the tissue surface (image µm).
    pub(crate) surface_um: f64,
    /// Optical depth where the tool's shadow begins (infinite without a tool).
    pub(crate) shadow_um: f64,
    /// The tool's echo, if the beam meets the tool.
    pub(crate) echo: Option<Echo>,
}

/// What filling a pencil field needs.
pub(crate) struct Fill<'a> {
    scene: &'a Scene<'a>,
    g: &'a [f32],
    gain: f64,
    reach: usize,
}

impl<'a> Fill<'a> {
    /// `g`: axial field taps (peak 1); `gain`: scatterer amplitude normalisation so tissue
    /// keeps its mean intensity through both point spreads.
    pub(crate) fn new(scene: &'a Scene<'a>, g: &'a [f32], gain: f64, reach: usize) -> Self {
        Self {
            scene,
            g,
            gain,
            reach,
        }
    }

    /// The first row any A-scan's field reaches (the band's start).
    pub(crate) fn band_start(&self, columns: &[Column]) -> usize {
        let m = self.scene.model;
        let (nz, dz) = (m.shape[2], m.voxel_um[2]);
        let a = &m.artefacts;
        let reach = self.reach as f64 + 1.0;
        let first = columns
            .iter()
            .flat_map(|c| {
                let tissue = (c.surface_um < c.shadow_um).then_some(c.surface_um);
                let echo = c.echo.map(|e| e.z_um);
                let mirror = c.echo.and_then(|e| a.mirror_of(e.z_um));
                [tissue, echo, mirror]
            })
            .flatten()
            .map(|z| z / dz - reach)
            .fold(f64::INFINITY, f64::min);
        if first.is_finite() {
            (first.floor().max(0.0) as usize).min(nz)
        } else {
            nz
        }
    }
}

/// Adds one pencil field to `buf` (rows `k0..`, zeroed by the caller): tissue scatterers
/// convolved with the axial point spread, the echo, and its mirror image.
pub(crate) fn fill_column(f: &Fill<'_>, c: &Column, index: u64, k0: usize, buf: &mut [f32]) {
    let m = f.scene.model;
    let (nz, dz) = (m.shape[2], m.voxel_um[2]);
    let nb = buf.len() / 2;
    let end = k0 + nb;
    let n_ret = m.beam.retina_index;
    let tissue = &f.scene.tissue;
    if c.surface_um < c.shadow_um && c.surface_um < nz as f64 * dz {
        let k_start = (c.surface_um / dz).ceil().max(0.0) as usize;
        let k_end = ((c.shadow_um / dz).ceil().max(0.0) as usize).min(nz);
        let depth0 = (k_start as f64 * dz - c.surface_um) / n_ret;
        let mut trans = tissue.transmission(depth0);
        let step = (-2.0 * tissue.attenuation_per_um * dz / n_ret).exp();
        let mut rng = AscanRng::on(m.seed, Stream::Scatter, index);
        let taps = f.g.len();
        let mut band = 0;
        for k in k_start..k_end {
            let depth = (k as f64 * dz - c.surface_um) / n_ret;
            band = tissue.band_from(depth, band);
            let s = (tissue.band_intensity(band, trans).sqrt() * f.gain) as f32;
            trans *= step;
            let (sr, si) = complex_normal(rng.next_u64());
            let (sr, si) = (sr * s, si * s);
            // Tap 0 lands on row k - reach; rows outside the band are dropped.
            let first = k as isize - f.reach as isize - k0 as isize;
            if first >= 0 && first as usize + taps <= nb {
                let o = 2 * first as usize;
                for (t, &w) in f.g.iter().enumerate() {
                    buf[o + 2 * t] += sr * w;
                    buf[o + 2 * t + 1] += si * w;
                }
            } else {
                for (t, &w) in f.g.iter().enumerate() {
                    let r = first + t as isize;
                    if r >= 0 && (r as usize) < nb {
                        buf[2 * r as usize] += sr * w;
                        buf[2 * r as usize + 1] += si * w;
                    }
                }
            }
        }
    }
    let Some(e) = c.echo else { return };
    let mut add = |k: isize, re: f64, im: f64| {
        if k >= k0 as isize && (k as usize) < end {
            let o = 2 * (k as usize - k0);
            buf[o] += re as f32;
            buf[o + 1] += im as f32;
        }
    };
    let sigma = f.scene.sigma_um;
    let mut echo = |z: f64, amp: f64, re: f64, im: f64| {
        let kc = (z / dz).round() as isize;
        let r = f.reach as isize;
        for k in (kc - r).max(0)..=(kc + r) {
            let g = (-0.25 * ((k as f64 * dz - z) / sigma).powi(2)).exp();
            add(k, amp * g * re, amp * g * im);
        }
    };
    echo(e.z_um, e.amp, e.re, e.im);
    if let Some(zm) = m.artefacts.mirror_of(e.z_um) {
        // The complex conjugate: mirrored depth, conjugate phase.
        let amp = e.amp * m.artefacts.mirror_fraction.sqrt();
        echo(zm, amp, e.re, -e.im);
    }
}

/// Per-row and per-B-scan figures of the detection, computed once a volume.
pub(crate) struct Detection {
    seed: u64,
    noise: f64,
    falloff: Vec<f32>,
    dc: Vec<f32>,
    saturated_rows: usize,
    full_db: f32,
    streak: f64,
    jitter_vox: Vec<f64>,
}

impl Detection {
    /// With each output B-scan's axial motion (µm) given.
    pub(crate) fn with_axial_motion(mut self, dz_um: &[f64], dz: f64) -> Self {
        self.jitter_vox = dz_um.iter().map(|d| d / dz).collect();
        self
    }
}

impl Detection {
    pub(crate) fn new(scene: &Scene<'_>, shape: [usize; 3]) -> Self {
        let m = scene.model;
        let a: &Artefacts = &m.artefacts;
        let (nz, dz) = (shape[2], m.voxel_um[2]);
        let z = |k: usize| k as f64 * dz;
        let noise_amp = scene.noise.sqrt();
        let jitter_vox = vec![0.0; shape[1]];
        Self {
            seed: m.seed,
            noise: scene.noise,
            falloff: (0..nz).map(|k| a.falloff_amplitude(z(k)) as f32).collect(),
            dc: (0..nz)
                .map(|k| (noise_amp * a.dc_amplitude(z(k), scene.sigma_um)) as f32)
                .collect(),
            // the saturated band lies at the zero delay, at or above the first row
            saturated_rows: (0..nz).take_while(|&k| a.saturated(z(k))).count(),
            full_db: (m.noise_floor_db + a.full_scale_db) as f32,
            streak: if a.streak_db > 0.0 {
                scene.noise * 10f64.powf(a.streak_db / 10.0)
            } else {
                0.0
            },
            jitter_vox,
        }
    }
}

/// Detects one A-scan `(i, j)` of the field `band` (rows `k0..`, after the lateral point
/// spread) into `col` (dB): motion, fall-off, noise (and a streak), DC line, full scale.
pub(crate) fn finish_column(
    d: &Detection,
    col: &mut [f32],
    band: &[f32],
    k0: usize,
    (i, j): (usize, usize),
    saturating: bool,
) {
    let nz = col.len();
    let mut rng = AscanRng::new(d.seed, ((i as u64) << 32) | j as u64);
    let level = d.noise + if saturating { d.streak } else { 0.0 };
    let (sn, level_db) = (level.sqrt() as f32, fast_db(level as f32));
    let table = speckle_table();
    let nb = band.len() / 2;
    // The B-scan moved by `shift` rows: row k shows the field of row k - shift, which lies
    // between band rows r - 1 and r (weights frac and 1 - frac), r = k - k0 - whole.
    let shift = d.jitter_vox.get(j).copied().unwrap_or(0.0);
    let (whole, frac) = (shift.floor() as isize, (shift - shift.floor()) as f32);
    let lo = (k0 as isize + whole).clamp(0, nz as isize) as usize;
    let hi = (k0 as isize + whole + nb as isize + 1).clamp(0, nz as isize) as usize;
    let at = |r: isize| -> (f32, f32) {
        if r < 0 || r as usize >= nb {
            return (0.0, 0.0);
        }
        let o = 2 * r as usize;
        (band[o], band[o + 1])
    };
    let full = d.full_db;
    for (k, v) in col.iter_mut().enumerate() {
        let bits = rng.next_u64();
        if k < d.saturated_rows {
            *v = full;
            continue;
        }
        let dc = d.dc[k];
        let (sr, si) = if k >= lo && k < hi {
            let r = k as isize - k0 as isize - whole;
            let (a0, a1) = (at(r), at(r - 1));
            let f = d.falloff[k];
            (
                f * ((1.0 - frac) * a0.0 + frac * a1.0),
                f * ((1.0 - frac) * a0.1 + frac * a1.1),
            )
        } else {
            (0.0, 0.0)
        };
        let out = if sr == 0.0 && si == 0.0 && dc == 0.0 {
            level_db + speckle_db_with(table, bits)
        } else {
            let (nr, ni) = complex_normal(bits);
            let (re, im) = (sr + dc + sn * nr, si + sn * ni);
            fast_db((re * re + im * im).max(1e-30))
        };
        *v = if out > full { full } else { out };
    }
}

#[cfg(test)]
#[path = "unit/render.rs"]
mod unit;
