//! The OCT forward model: a needle over (or in) layered retina, rendered A-scan by A-scan.
//!
//! For each A-scan at lateral position (i dx, j dy) the beam travels along +z. parry casts it
//! against the meshed needle ([`crate::needle`]); the first surface met returns a specular
//! echo whose axial profile is the coherence function of the source, a Gaussian of FWHM
//! `l_c = (2 ln 2 / pi) lambda0^2 / d_lambda` (4.96 µm for 1060 nm / 100 nm). The metal is
//! opaque: nothing but noise returns from beneath it (the shadow). Tissue ([`crate::tissue`])
//! gives fully developed speckle, the metal partly developed speckle (a specular phasor plus a
//! diffuse part), the detector a noise floor; the intensity is log-compressed to dB.
//!
//! Intensities are in units of the mean noise intensity, so 0 dB is the noise floor's mean.
//! Random draws are counter-based ([`crate::speckle`]): the volume depends on the seed only.

use crate::error::{OctError, Result};
use crate::needle::{Hit, Needle};
use crate::speckle::{fast_db, mix, normal_pair, speckle_db_with, speckle_table, AscanRng, Stream};
use crate::tissue::Tissue;
use rayon::prelude::*;

/// Everything that sets a simulated scan apart from the needle's pose.
#[derive(Debug, Clone, PartialEq)]
pub struct ScanModel {
    /// Volume shape (nx, ny, nz).
    pub shape: [usize; 3],
    /// Voxel size (dx, dy, dz) in µm.
    pub voxel_um: [f64; 3],
    /// Seed of every random draw.
    pub seed: u64,
    /// Source centre wavelength (nm).
    pub center_nm: f64,
    /// Source bandwidth, FWHM (nm).
    pub bandwidth_nm: f64,
    /// Mean noise intensity in dB (the detector's noise floor; an overall gain offset).
    pub noise_floor_db: f64,
    /// Specular echo of the needle at normal incidence, dB above the noise floor (before
    /// `tool_gain`).
    pub tool_db: f64,
    /// Linear multiplier of the needle's echo intensity (1/3: a 3x dimmer tool).
    pub tool_gain: f64,
    /// RPE intensity, dB above the noise floor (before `tissue_gain`).
    pub tissue_db: f64,
    /// Linear multiplier of the tissue's backscatter (3: 3x brighter tissue).
    pub tissue_gain: f64,
    /// Fraction of the metal's echo power that is diffuse (partly developed speckle), 0..1.
    pub tool_diffuse_fraction: f64,
    /// The tissue's geometry; `surface_um` is the retinal surface depth at the scan centre.
    pub tissue: Tissue,
}

impl ScanModel {
    /// A 1060 nm / 100 nm spectral-domain scan of `shape` voxels of `voxel_um`, retina surface
    /// at 60 % of the depth range, fundus curvature 12 mm, needle echo 50 dB and RPE 28 dB over
    /// the noise floor.
    pub fn new(shape: [usize; 3], voxel_um: [f64; 3], seed: u64) -> Self {
        Self {
            shape,
            voxel_um,
            seed,
            center_nm: 1060.0,
            bandwidth_nm: 100.0,
            noise_floor_db: 0.0,
            tool_db: 50.0,
            tool_gain: 1.0,
            tissue_db: 28.0,
            tissue_gain: 1.0,
            tool_diffuse_fraction: 0.3,
            tissue: Tissue {
                surface_um: 0.6 * shape[2] as f64 * voxel_um[2],
                curvature_radius_um: 12_000.0,
                rpe_intensity: 1.0,
                attenuation_per_um: 1.5e-3,
            },
        }
    }

    /// Axial resolution: FWHM of the coherence function in air (µm).
    pub fn axial_fwhm_um(&self) -> f64 {
        let l0 = self.center_nm * 1e-3;
        (2.0 * std::f64::consts::LN_2 / std::f64::consts::PI) * l0 * l0 / (self.bandwidth_nm * 1e-3)
    }

    fn check(&self) -> Result<()> {
        let bad = |name: &'static str, reason: String| Err(OctError::Value { name, reason });
        // checked: a plain product wraps (release) or panics (debug) for huge shapes
        let voxels = self
            .shape
            .iter()
            .try_fold(1usize, |acc, &n| acc.checked_mul(n));
        if self.shape.contains(&0) || voxels.is_none_or(|n| n > 1 << 31) {
            return bad(
                "shape",
                format!("expected 1..2^31 voxels, got {:?}", self.shape),
            );
        }
        if self.voxel_um.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
            return bad(
                "voxel_um",
                format!("expected finite positive sizes, got {:?}", self.voxel_um),
            );
        }
        let positive = [
            self.center_nm,
            self.bandwidth_nm,
            self.tool_gain,
            self.tissue_gain,
        ];
        if positive.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
            return bad(
                "center_nm",
                "wavelength, bandwidth and gains must be finite and > 0".into(),
            );
        }
        let finite = [
            self.noise_floor_db,
            self.tool_db,
            self.tissue_db,
            self.tissue.surface_um,
        ];
        if finite.iter().any(|v| !v.is_finite())
            || !(0.0..=1.0).contains(&self.tool_diffuse_fraction)
        {
            return bad(
                "tool_db",
                "levels and surface depth must be finite, diffuse fraction in [0, 1]".into(),
            );
        }
        let att_ok =
            self.tissue.attenuation_per_um.is_finite() && self.tissue.attenuation_per_um >= 0.0;
        if !att_ok
            || self.tissue.curvature_radius_um.is_nan()
            || self.tissue.curvature_radius_um <= 0.0
        {
            return bad(
                "tissue",
                "attenuation must be >= 0 and curvature radius > 0".into(),
            );
        }
        Ok(())
    }
}

/// Renders the volume of `needle` under `model`: float32 dB, C order (x, y, z) (z fastest).
pub fn simulate(needle: &Needle, model: &ScanModel) -> Result<Vec<f32>> {
    model.check()?;
    let mesh = needle.mesh()?;
    let [nx, ny, nz] = model.shape;
    let [dx, dy, dz] = model.voxel_um;
    let sigma_um = model.axial_fwhm_um() / (8.0 * std::f64::consts::LN_2).sqrt();
    let reach = (4.5 * sigma_um / dz).ceil() as isize;
    let noise = 10f64.powf(model.noise_floor_db / 10.0);
    let tool = noise * 10f64.powf(model.tool_db / 10.0) * model.tool_gain;
    let mut tissue = model.tissue.clone();
    tissue.rpe_intensity = noise * 10f64.powf(model.tissue_db / 10.0) * model.tissue_gain;
    let (cx, cy) = (0.5 * (nx - 1) as f64 * dx, 0.5 * (ny - 1) as f64 * dy);
    let (lo, hi) = mesh.lateral_bounds();
    let depth_end = nz as f64 * dz + 10.0 * sigma_um;
    let z0 = -1e7;
    let mut out = vec![0f32; nx * ny * nz];
    out.par_chunks_mut(nz).enumerate().for_each(|(a, col)| {
        let (i, j) = (a / ny, a % ny);
        let (x, y) = (i as f64 * dx, j as f64 * dy);
        let inside = x >= lo[0] && x <= hi[0] && y >= lo[1] && y <= hi[1];
        let hit = if inside {
            mesh.first_hit(x, y, z0, depth_end)
        } else {
            None
        };
        let surface = tissue.surface_at(x, y, cx, cy);
        render_ascan(
            col, a as u64, model, &tissue, noise, tool, sigma_um, reach, surface, hit,
        );
    });
    Ok(out)
}

/// Metal reflectivity versus incidence: a specular lobe (15° wide) over a diffuse part, so
/// that a brushed shaft stays visible at the 15-40° elevations of retinal surgery.
#[inline]
fn metal_reflectivity(cos_incidence: f64) -> f64 {
    let theta = cos_incidence.clamp(0.0, 1.0).acos();
    let lobe = 15f64.to_radians();
    (-0.5 * (theta / lobe).powi(2)).exp() + 0.05 * cos_incidence
}

#[allow(clippy::too_many_arguments)]
#[inline]
fn render_ascan(
    col: &mut [f32],
    a: u64,
    model: &ScanModel,
    tissue: &Tissue,
    noise: f64,
    tool: f64,
    sigma_um: f64,
    reach: isize,
    surface: f64,
    hit: Option<Hit>,
) {
    let nz = col.len();
    let dz = model.voxel_um[2];
    let seed = model.seed;
    let base = a * nz as u64;
    let noise_db = fast_db(noise as f32);
    // Beneath the metal only noise returns.
    let shadow_from = hit.map_or(f64::INFINITY, |h| h.z_um);
    // Voxels above the tissue or in the shadow hold noise only; in tissue the attenuation is
    // advanced by one factor per voxel instead of an exp per voxel.
    let k_tissue = ((surface / dz).ceil().max(0.0) as usize).min(nz);
    let k_shadow = if shadow_from.is_finite() {
        ((shadow_from / dz).ceil().max(0.0) as usize).min(nz)
    } else {
        nz
    };
    let step = (-2.0 * tissue.attenuation_per_um * dz).exp();
    let mut trans = tissue.transmission(k_tissue as f64 * dz - surface);
    let mut rng = AscanRng::new(seed, a);
    let table = speckle_table();
    for (k, v) in col.iter_mut().enumerate() {
        let bits = rng.next_u64();
        let mean_db = if k >= k_tissue && k < k_shadow {
            let t = tissue.intensity_attenuated(k as f64 * dz - surface, trans);
            trans *= step;
            fast_db((noise + t) as f32)
        } else {
            noise_db
        };
        *v = mean_db + speckle_db_with(table, bits);
    }
    let Some(h) = hit else { return };
    // The echo: a specular phasor (with the metal's diffuse part, one draw per A-scan) summed
    // coherently with the tissue-and-noise field of each voxel it overlaps.
    let beta = model.tool_diffuse_fraction;
    let (g1, g2) = normal_pair(mix(seed, Stream::Surface, a));
    let (hr, hi) = (
        (1.0 - beta).sqrt() + beta.sqrt() * g1 / 2f64.sqrt(),
        beta.sqrt() * g2 / 2f64.sqrt(),
    );
    let amp =
        (tool * metal_reflectivity(h.cos_incidence) * tissue.transmission(h.z_um - surface)).sqrt();
    let kc = (h.z_um / dz).round() as isize;
    for k in (kc - reach).max(0)..(kc + reach + 1).min(nz as isize) {
        let ku = k as usize;
        let z = ku as f64 * dz;
        let g = (-0.25 * ((z - h.z_um) / sigma_um).powi(2)).exp(); // field: sqrt of intensity PSF
        let t = if z < shadow_from {
            tissue.intensity(z - surface)
        } else {
            0.0
        };
        let (n1, n2) = normal_pair(mix(seed, Stream::Echo, base + ku as u64));
        let s = ((noise + t) * 0.5).sqrt();
        let (re, im) = (amp * g * hr + s * n1, amp * g * hi + s * n2);
        if let Some(v) = col.get_mut(ku) {
            *v = fast_db((re * re + im * im).max(1e-30) as f32);
        }
    }
}
