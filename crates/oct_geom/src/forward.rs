//! The OCT forward model: a tool over (or in) layered retina, rendered as a complex field.
//!
//! 1. **Geometry, per A-scan** (a halo of A-scans around the field too, for the beam's
//!    tails): parry casts the beam ([`crate::beam`], fanned if the galvos fan) against the
//!    meshed tool ([`crate::needle`]). The first surface met returns an echo: a specular
//!    phasor plus a diffuse part (partly developed speckle), its strength set by the part hit
//!    (polyimide cannula or steel shaft) and the incidence. The tool is opaque: beneath it
//!    the shadow. Depths become optical (`n` times geometric: 1.336 in the fluid, 1.38 in the
//!    retina).
//! 2. **The pencil field**: per A-scan, the echo with the source's axial point spread (box-
//!    filtered over the depth bin each sample covers, so a coarse depth step cannot miss an
//!    echo), and tissue ([`crate::tissue`]) as complex Gaussian scatterers of the layers' mean
//!    backscatter, convolved with the axial point spread; a mirror image of what lies above
//!    the zero delay.
//! 3. **The lateral point spread**: a separable Gaussian convolution of the complex field
//!    across A-scans and B-scans, so tissue speckle takes the grain of both resolutions and
//!    the tool's edges blur.
//! 4. **Detection**: each B-scan's axial motion, fall-off with delay, complex Gaussian noise
//!    (plus a streak where a specular echo saturates the detector), the DC line, the
//!    detector's full scale and the saturated rows at zero delay; intensities in dB.
//!
//! Intensities are in units of the mean noise intensity, so 0 dB is the noise floor's mean
//! (shifted by `noise_floor_db`). Random draws are counter-based ([`crate::speckle`]): the
//! volume depends on the seed only, whatever the number of threads.

use crate::artefacts::Artefacts;
use crate::beam::{axial_taps, convolve_line, energy, lateral_taps, Beam, SIGMA_PER_FWHM};
use crate::error::{OctError, Result};
use crate::needle::{Needle, NeedleMesh, Part};
use crate::render::{fill_column, finish_column, Column, Detection, Echo, Fill};
use crate::speckle::{mix, normal_pair, Stream};
use crate::tissue::Tissue;
use rayon::prelude::*;

/// Everything that sets a simulated scan apart from the tool's pose.
#[derive(Debug, Clone, PartialEq)]
pub struct ScanModel {
    /// Volume shape (nx, ny, nz).
    pub shape: [usize; 3],
    /// Voxel size (dx, dy, dz) in µm; dz is optical (the image's depth axis, in air).
    pub voxel_um: [f64; 3],
    /// Seed of every random draw.
    pub seed: u64,
    /// Source centre wavelength (nm).
    pub center_nm: f64,
    /// Source bandwidth, FWHM (nm).
    pub bandwidth_nm: f64,
    /// Mean noise intensity in dB (the detector's noise floor; an overall gain offset).
    pub noise_floor_db: f64,
    /// Echo of the cannula at normal incidence, dB above the noise floor (before `tool_gain`).
    pub tool_db: f64,
    /// Linear multiplier of the tool's echo intensity (1/3: a 3x dimmer tool).
    pub tool_gain: f64,
    /// Echo of the shaft at normal incidence, dB above the noise floor (before `tool_gain`).
    pub shaft_db: f64,
    /// RPE intensity, dB above the noise floor (before `tissue_gain`).
    pub tissue_db: f64,
    /// Linear multiplier of the tissue's backscatter (3: 3x brighter tissue).
    pub tissue_gain: f64,
    /// Fraction of the cannula's echo power that is diffuse (partly developed speckle), 0..1.
    pub tool_diffuse_fraction: f64,
    /// Width (standard deviation, degrees) of the cannula's specular lobe; the shaft's is 15°.
    pub tool_lobe_deg: f64,
    /// The tissue's geometry; `surface_um` is the retinal surface's geometric depth at the
    /// scan centre.
    pub tissue: Tissue,
    /// The beam: point spread, refraction, galvo fan.
    pub beam: Beam,
    /// The scanner's artefacts.
    pub artefacts: Artefacts,
}

impl ScanModel {
    /// A 1060 nm / 100 nm spectral-domain scan of `shape` voxels of `voxel_um` with a pencil
    /// beam in air and no artefacts: retina surface at 60 % of the depth range, fundus
    /// curvature 12 mm, tool echo 50 dB and RPE 28 dB over the noise floor.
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
            shaft_db: 50.0,
            tissue_db: 28.0,
            tissue_gain: 1.0,
            tool_diffuse_fraction: 0.3,
            tool_lobe_deg: 15.0,
            tissue: Tissue {
                surface_um: 0.6 * shape[2] as f64 * voxel_um[2],
                curvature_radius_um: 12_000.0,
                rpe_intensity: 1.0,
                attenuation_per_um: 1.5e-3,
            },
            beam: Beam::default(),
            artefacts: Artefacts::default(),
        }
    }

    /// Axial resolution: FWHM of the intensity point spread in air (µm), given or from the
    /// coherence length `(2 ln 2 / pi) lambda0^2 / d_lambda` (4.96 µm for 1060 / 100 nm).
    pub fn axial_fwhm_um(&self) -> f64 {
        self.beam.axial_fwhm_um.unwrap_or_else(|| {
            let l0 = self.center_nm * 1e-3;
            (2.0 * std::f64::consts::LN_2 / std::f64::consts::PI) * l0 * l0
                / (self.bandwidth_nm * 1e-3)
        })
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
            self.shaft_db,
            self.tissue_db,
            self.tissue.surface_um,
        ];
        if finite.iter().any(|v| !v.is_finite())
            || !(0.0..=1.0).contains(&self.tool_diffuse_fraction)
            || !(self.tool_lobe_deg > 0.0 && self.tool_lobe_deg <= 90.0)
        {
            return bad(
                "tool_db",
                "levels and surface depth must be finite, diffuse fraction in [0, 1], lobe in (0, 90] deg"
                    .into(),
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
        self.beam.check().or_else(|r| bad("beam", r))?;
        self.artefacts.check().or_else(|r| bad("artefacts", r))
    }
}

/// Reflectivity versus incidence: a specular lobe (`lobe_deg` wide: the surface's roughness)
/// over a diffuse part, so that a tilted tool stays visible at the 15-40° elevations of
/// retinal surgery.
#[inline]
fn reflectivity(cos_incidence: f64, lobe_deg: f64) -> f64 {
    let theta = cos_incidence.clamp(0.0, 1.0).acos();
    (-0.5 * (theta / lobe_deg.to_radians()).powi(2)).exp() + 0.05 * cos_incidence
}

/// The scene as every A-scan sees it: mesh, tissue, levels, optical depths.
pub(crate) struct Scene<'a> {
    pub(crate) model: &'a ScanModel,
    mesh: NeedleMesh,
    pub(crate) tissue: Tissue,
    pub(crate) noise: f64,
    tool: f64,
    shaft: f64,
    pub(crate) sigma_um: f64,
    centre: [f64; 2],
    z_focus: f64,
    z0: f64,
    max_t: f64,
    lateral_lo: [f64; 2],
    lateral_hi: [f64; 2],
}

impl<'a> Scene<'a> {
    pub(crate) fn new(needle: &Needle, model: &'a ScanModel) -> Result<Self> {
        let mesh = needle.mesh()?;
        let [nx, ny, nz] = model.shape;
        let [dx, dy, dz] = model.voxel_um;
        let noise = 10f64.powf(model.noise_floor_db / 10.0);
        let mut tissue = model.tissue.clone();
        tissue.rpe_intensity = noise * 10f64.powf(model.tissue_db / 10.0) * model.tissue_gain;
        let (zmin, zmax) = mesh.depth_bounds();
        let depth_end = nz as f64 * dz; // optical >= geometric: a safe bound
        let z0 = zmin.min(0.0) - 100.0;
        // Fanned rays wander laterally over the depth they travel: widen the bounds test.
        let span = (zmax.max(depth_end) - z0).abs();
        let fan = model.beam.fan_per_mm[0]
            .abs()
            .max(model.beam.fan_per_mm[1].abs())
            * 1e-3
            * (nx as f64 * dx).max(ny as f64 * dy);
        let (lo, hi) = mesh.lateral_bounds();
        let pad = fan * span + 1e-6;
        Ok(Self {
            model,
            mesh,
            tissue,
            noise,
            tool: noise * 10f64.powf(model.tool_db / 10.0) * model.tool_gain,
            shaft: noise * 10f64.powf(model.shaft_db / 10.0) * model.tool_gain,
            // Each depth sample covers a bin of dz: the point spread, box-filtered over it.
            sigma_um: ((model.axial_fwhm_um() * SIGMA_PER_FWHM).powi(2) + dz * dz / 12.0).sqrt(),
            centre: [0.5 * (nx - 1) as f64 * dx, 0.5 * (ny - 1) as f64 * dy],
            z_focus: 0.5 * depth_end / model.beam.medium_index,
            z0,
            max_t: depth_end + 10.0 * model.axial_fwhm_um() - z0,
            lateral_lo: [lo[0] - pad, lo[1] - pad],
            lateral_hi: [hi[0] + pad, hi[1] + pad],
        })
    }

    /// Optical depth (image µm, before motion) of geometric depth `z` under a surface at
    /// geometric depth `surface`, along a ray whose direction has z component `dz_dt`.
    #[inline]
    fn optical(&self, z: f64, surface: f64, dz_dt: f64) -> f64 {
        let b = &self.model.beam;
        let path = if z <= surface {
            b.medium_index * z
        } else {
            b.medium_index * surface + b.retina_index * (z - surface)
        };
        path / dz_dt
    }

    /// The geometry seen by the A-scan at lateral position (x, y) µm.
    pub(crate) fn column(&self, x: f64, y: f64, index: u64) -> Column {
        let surface = self.tissue.surface_at(x, y, self.centre[0], self.centre[1]);
        let surface_opt = self.model.beam.medium_index * surface;
        let inside = x >= self.lateral_lo[0]
            && x <= self.lateral_hi[0]
            && y >= self.lateral_lo[1]
            && y <= self.lateral_hi[1];
        let (origin, dir) = self
            .model
            .beam
            .ray(x, y, self.centre, self.z_focus, self.z0);
        let hit = if inside {
            self.mesh.first_hit(origin, dir, self.max_t)
        } else {
            None
        };
        let echo = hit.map(|h| {
            let z = origin[2] + h.t_um * dir[2];
            let z_opt = self.optical(z, surface, dir[2]);
            let (level, beta, lobe) = match h.part {
                Part::Cannula => (
                    self.tool,
                    self.model.tool_diffuse_fraction,
                    self.model.tool_lobe_deg,
                ),
                Part::Shaft => (self.shaft, 0.3, 15.0),
            };
            let specular = level * reflectivity(h.cos_incidence, lobe);
            let amp = (specular * self.tissue.transmission(z - surface)).sqrt();
            let (g1, g2) = normal_pair(mix(self.model.seed, Stream::Surface, index));
            let a = &self.model.artefacts;
            let full_scale = self.noise * 10f64.powf(a.full_scale_db / 10.0);
            Echo {
                z_um: z_opt,
                amp,
                re: (1.0 - beta).sqrt() + beta.sqrt() * g1 / 2f64.sqrt(),
                im: beta.sqrt() * g2 / 2f64.sqrt(),
                saturates: specular >= full_scale,
            }
        });
        Column {
            surface_um: surface_opt,
            shadow_um: echo.map_or(f64::INFINITY, |e| e.z_um),
            echo,
        }
    }
}

/// Renders the volume of `needle` under `model`: float32 dB, C order (x, y, z) (z fastest).
pub fn simulate(needle: &Needle, model: &ScanModel) -> Result<Vec<f32>> {
    model.check()?;
    let scene = Scene::new(needle, model)?;
    let [nx, ny, nz] = model.shape;
    let [dx, dy, dz] = model.voxel_um;
    let wx = lateral_taps(model.beam.lateral_fwhm_um, dx);
    let wy = lateral_taps(model.beam.lateral_fwhm_um, dy);
    let (hx, hy) = (wx.len() / 2, wy.len() / 2);
    let (ex, ey) = (nx + 2 * hx, ny + 2 * hy);
    let g = axial_taps(scene.sigma_um, dz);
    let scatter_gain = 1.0 / (energy(&g) * energy(&wx) * energy(&wy)).sqrt();
    // Each B-scan (one je, all ie) sees the scene displaced by its motion; the halo's rows
    // move as the process runs on.
    let motion = model.artefacts.motion(model.seed, ey);
    let columns: Vec<Column> = (0..ex * ey)
        .into_par_iter()
        .map(|a| {
            let (ie, je) = (a / ey, a % ey);
            let [mx, my, _] = motion[je];
            let x = (ie as f64 - hx as f64) * dx - mx;
            let y = (je as f64 - hy as f64) * dy - my;
            scene.column(x, y, ((ie as u64) << 32) | je as u64)
        })
        .collect();
    let reach = g.len() / 2;
    let fill = Fill::new(&scene, &g, scatter_gain, reach);
    let k0 = fill.band_start(&columns);
    let nb = nz - k0;
    let axial: Vec<f64> = motion[hy..hy + ny].iter().map(|m| m[2]).collect();
    let detection = Detection::new(&scene, model.shape).with_axial_motion(&axial, dz);
    let mut out = vec![0f32; nx * ny * nz];
    if nb == 0 {
        out.par_chunks_mut(nz)
            .enumerate()
            .for_each(|(a, col)| finish_column(&detection, col, &[], k0, (a / ny, a % ny), false));
        return Ok(out);
    }
    if hx == 0 && hy == 0 {
        // A pencil beam: every A-scan is independent, no band buffer is needed.
        out.par_chunks_mut(nz)
            .enumerate()
            .for_each_init(Vec::new, |buf, (a, col)| {
                let c = &columns[a];
                buf.clear();
                buf.resize(2 * nb, 0.0);
                fill_column(&fill, c, a as u64, k0, buf);
                let sat = c.echo.is_some_and(|e| e.saturates);
                finish_column(&detection, col, buf, k0, (a / ny, a % ny), sat);
            });
        return Ok(out);
    }
    let col = 2 * nb;
    let mut band = vec![0f32; ex * ey * col];
    band.par_chunks_mut(col)
        .enumerate()
        .for_each(|(a, buf)| fill_column(&fill, &columns[a], a as u64, k0, buf));
    // The lateral point spread, separable: along y within each x-line of the halo grid, in
    // place; then along x, fused with the detection of each output line.
    band.par_chunks_mut(ey * col)
        .for_each_init(Vec::new, |scratch: &mut Vec<f32>, line| {
            scratch.clear();
            scratch.extend_from_slice(line);
            convolve_line(scratch, line, ey, col, &wy);
        });
    out.par_chunks_mut(ny * nz).enumerate().for_each_init(
        Vec::new,
        |acc: &mut Vec<f32>, (i, out_line)| {
            acc.clear();
            acc.resize(ny * col, 0.0);
            for (m, &w) in wx.iter().enumerate() {
                let line = &band[(i + m) * ey * col..(i + m + 1) * ey * col];
                let src = &line[hy * col..(hy + ny) * col];
                acc.iter_mut().zip(src).for_each(|(o, &x)| *o += w * x);
            }
            for j in 0..ny {
                let e = (i + hx) * ey + (j + hy);
                let sat = columns[e].echo.is_some_and(|c| c.saturates);
                finish_column(
                    &detection,
                    &mut out_line[j * nz..(j + 1) * nz],
                    &acc[j * col..(j + 1) * col],
                    k0,
                    (i, j),
                    sat,
                );
            }
        },
    );
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    const SHAPE: [usize; 3] = [12, 12, 128];
    const VOX: [f64; 3] = [4.0, 4.0, 4.0];

    /// A level needle along x, its tip at x = 30 um, centre line at depth 200 um under y = 24:
    /// its top at 180 um (row 45); tissue from 400 um (row 100).
    fn scene() -> (Needle, ScanModel) {
        let n = Needle::cylinder([30.0, 24.0, 200.0], [1.0, 0.0, 0.0], 20.0, 2000.0);
        let mut m = ScanModel::new(SHAPE, VOX, 11);
        m.tissue.surface_um = 400.0;
        m.tissue.curvature_radius_um = f64::INFINITY;
        (n, m)
    }

    fn ascan(v: &[f32], i: usize, j: usize) -> &[f32] {
        let nz = SHAPE[2];
        &v[(i * SHAPE[1] + j) * nz..(i * SHAPE[1] + j + 1) * nz]
    }

    fn lin(db: f32) -> f64 {
        10f64.powf(f64::from(db) / 10.0)
    }

    fn argmax(c: &[f32]) -> usize {
        (0..c.len()).max_by(|&a, &b| c[a].total_cmp(&c[b])).unwrap()
    }

    #[test]
    fn noise_alone_has_the_floors_mean_intensity() {
        let (mut n, mut m) = scene();
        n.tip_um = [-5000.0, -5000.0, 200.0];
        m.tissue.surface_um = 1e5;
        m.noise_floor_db = 3.0;
        let v = simulate(&n, &m).unwrap();
        let mean = v.iter().map(|&x| lin(x)).sum::<f64>() / v.len() as f64;
        // 18432 exponential draws: 0.7 % standard error (achieved 0.3 % off)
        assert!((mean / 10f64.powf(0.3) - 1.0).abs() < 0.03, "{mean}");
    }

    #[test]
    fn the_tool_echoes_at_its_top_and_shadows_the_tissue_beneath() {
        let (n, m) = scene();
        let v = simulate(&n, &m).unwrap();
        for i in [1, 4, 7] {
            let c = ascan(&v, i, 6);
            assert_eq!(argmax(c), 45, "A-scan ({i}, 6)");
            assert!(c[45] > 40.0, "{}", c[45]);
            // beneath the tool: noise, tissue or not
            let under = c[101..].iter().map(|&x| lin(x)).sum::<f64>() / 27.0;
            assert!(under < 2.0, "{under}");
        }
        // past the tip (x = 40 um) and beside the tool (y = 0): no echo, tissue from row 100
        for (i, j) in [(10, 6), (4, 0)] {
            let c = ascan(&v, i, j);
            assert!(c[..95].iter().all(|&x| x < 25.0), "({i}, {j})");
            let tissue = c[101..].iter().map(|&x| lin(x)).sum::<f64>() / 27.0;
            assert!(tissue > 50.0, "({i}, {j}): {tissue}");
        }
    }

    #[test]
    fn levels_scale_the_tool_and_tissue_and_the_floor_shifts_everything() {
        let (n, m) = scene();
        let base = simulate(&n, &m).unwrap();
        let with = |f: &dyn Fn(&mut ScanModel)| {
            let mut m2 = m.clone();
            f(&mut m2);
            simulate(&n, &m2).unwrap()
        };
        // the floor up 3 dB: every voxel up 3 dB (same draws)
        let up = with(&|m| m.noise_floor_db = 3.0);
        assert!(base
            .iter()
            .zip(&up)
            .all(|(a, b)| (b - a - 3.0).abs() < 0.02));
        // the tool 10 dB brighter, by its level or its gain: its peak 10 dB up
        for v in [with(&|m| m.tool_db = 60.0), with(&|m| m.tool_gain = 10.0)] {
            let (a, b) = (ascan(&base, 4, 6)[45], ascan(&v, 4, 6)[45]);
            // the noise's phasor, 43 dB down, moves it by a few hundredths (achieved 0.04)
            assert!((b - a - 10.0).abs() < 0.12, "{a} -> {b}");
            // the tissue beside it unchanged
            assert_eq!(ascan(&base, 4, 0), ascan(&v, 4, 0));
        }
        // tissue 10 dB brighter: its mean intensity tenfold (less the noise's share)
        for v in [
            with(&|m| m.tissue_db = 38.0),
            with(&|m| m.tissue_gain = 10.0),
        ] {
            let sum = |x: &[f32]| x[101..].iter().map(|&d| lin(d)).sum::<f64>();
            let r = sum(ascan(&v, 4, 0)) / sum(ascan(&base, 4, 0));
            assert!((r - 10.0).abs() < 0.3, "{r}");
        }
    }

    #[test]
    fn the_dc_line_and_the_saturated_rows_span_every_ascan() {
        let (mut n, mut m) = scene();
        n.tip_um = [-5000.0, -5000.0, 200.0];
        m.tissue.surface_um = 1e5;
        let a = &mut m.artefacts;
        a.full_scale_db = 45.0;
        a.saturated_um = 12.0;
        a.dc_db = 30.0;
        a.dc_delay_um = 200.0;
        let v = simulate(&n, &m).unwrap();
        assert!(v.iter().all(|&x| x <= 45.0));
        let mut dc = Vec::new();
        for a in 0..SHAPE[0] * SHAPE[1] {
            let c = &v[a * 128..(a + 1) * 128];
            assert_eq!(&c[..3], &[45.0; 3]);
            assert!(c[3] < 45.0);
            dc.push(c[50]);
            assert!(c[55..].iter().all(|&x| x < 25.0));
        }
        // the line 30 dB over the noise in every A-scan (the noise's phase moves it by a
        // fraction of a dB)
        assert!(dc.iter().all(|&x| (x - 30.0).abs() < 1.5), "{dc:?}");
    }

    #[test]
    fn a_model_out_of_range_is_refused_by_name() {
        let (n, m) = scene();
        let name = |f: &dyn Fn(&mut ScanModel)| {
            let mut m2 = m.clone();
            f(&mut m2);
            match simulate(&n, &m2) {
                Err(OctError::Value { name, .. }) => name,
                Err(e) => panic!("{e}"),
                Ok(_) => "accepted",
            }
        };
        assert_eq!(name(&|_| {}), "accepted");
        assert_eq!(name(&|m| m.shape = [0, 4, 4]), "shape");
        assert_eq!(name(&|m| m.shape = [1 << 16, 1 << 15, 2]), "shape");
        assert_eq!(name(&|m| m.voxel_um = [4.0, 0.0, 4.0]), "voxel_um");
        assert_eq!(name(&|m| m.voxel_um = [4.0, 4.0, f64::NAN]), "voxel_um");
        for f in [
            |m: &mut ScanModel| m.center_nm = 0.0,
            |m: &mut ScanModel| m.bandwidth_nm = -1.0,
            |m: &mut ScanModel| m.tool_gain = 0.0,
            |m: &mut ScanModel| m.tissue_gain = f64::INFINITY,
        ] {
            assert_eq!(name(&f), "center_nm");
        }
        for f in [
            |m: &mut ScanModel| m.noise_floor_db = f64::NAN,
            |m: &mut ScanModel| m.tool_db = f64::INFINITY,
            |m: &mut ScanModel| m.shaft_db = f64::NAN,
            |m: &mut ScanModel| m.tissue_db = f64::NAN,
            |m: &mut ScanModel| m.tissue.surface_um = f64::NAN,
            |m: &mut ScanModel| m.tool_diffuse_fraction = 1.01,
            |m: &mut ScanModel| m.tool_diffuse_fraction = -0.01,
            |m: &mut ScanModel| m.tool_lobe_deg = 0.0,
            |m: &mut ScanModel| m.tool_lobe_deg = 90.01,
        ] {
            assert_eq!(name(&f), "tool_db");
        }
        assert_eq!(name(&|m| m.tool_lobe_deg = 90.0), "accepted");
        assert_eq!(name(&|m| m.tool_diffuse_fraction = 1.0), "accepted");
        assert_eq!(name(&|m| m.tissue.attenuation_per_um = -1e-9), "tissue");
        assert_eq!(
            name(&|m| m.tissue.attenuation_per_um = f64::INFINITY),
            "tissue"
        );
        assert_eq!(name(&|m| m.tissue.curvature_radius_um = 0.0), "tissue");
        assert_eq!(name(&|m| m.tissue.curvature_radius_um = f64::NAN), "tissue");
        assert_eq!(name(&|m| m.beam.medium_index = 0.5), "beam");
        assert_eq!(name(&|m| m.artefacts.zero_delay_um = 1.0), "artefacts");
    }

    #[test]
    fn the_axial_resolution_is_the_coherence_length_unless_given() {
        let m = ScanModel::new(SHAPE, VOX, 0);
        // (2 ln 2 / pi) 1.06^2 / 0.1 um
        let l = 2.0 * std::f64::consts::LN_2 / std::f64::consts::PI * 1.06 * 1.06 / 0.1;
        assert!((m.axial_fwhm_um() - l).abs() < 1e-12 && (l - 4.96).abs() < 0.01);
        let mut m2 = m.clone();
        m2.center_nm = 800.0;
        m2.bandwidth_nm = 50.0;
        assert!((m2.axial_fwhm_um() - l * (0.8f64 / 1.06).powi(2) * 2.0).abs() < 1e-12);
        m2.beam.axial_fwhm_um = Some(8.0);
        assert_eq!(m2.axial_fwhm_um(), 8.0);
    }

    #[test]
    fn reflectivity_is_a_specular_lobe_over_a_diffuse_floor() {
        assert!((reflectivity(1.0, 15.0) - 1.05).abs() < 1e-12);
        // one lobe width off normal: exp(-1/2) + 0.05 cos
        let c = 15f64.to_radians().cos();
        assert!((reflectivity(c, 15.0) - ((-0.5f64).exp() + 0.05 * c)).abs() < 1e-12);
        let c = 60f64.to_radians().cos();
        assert!((reflectivity(c, 30.0) - ((-2.0f64).exp() + 0.05 * c)).abs() < 1e-12);
        assert!((reflectivity(0.0, 15.0) - (-0.5 * 36.0f64).exp()).abs() < 1e-12);
    }
}

#[cfg(test)]
#[path = "unit/forward.rs"]
mod unit;
