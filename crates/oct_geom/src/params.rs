//! The forward model assembled from named parameters, as the Python front (and a scan's
//! settings file) give them: one place that knows which name sets which field, so no binding
//! repeats the table or its defaults.

use crate::error::{OctError, Result};
use crate::forward::ScanModel;
use crate::needle::Needle;

/// Names that set the tool's geometry (read by [`needle_in_volume`], skipped by
/// [`ScanModel::set`]).
pub const TOOL_PARAMS: [&str; 5] = [
    "radius_um",
    "shaft_radius_um",
    "free_length_um",
    "bevel_deg",
    "bevel_roll_deg",
];

impl ScanModel {
    /// Sets the field called `name` (the Python front's parameter names; attenuation is per
    /// mm there, per µm here). Tool geometry names are accepted and ignored.
    ///
    /// # Errors
    /// [`OctError::Value`] naming `params` for an unknown name.
    pub fn set(&mut self, name: &str, v: f64) -> Result<()> {
        let (b, a, t) = (&mut self.beam, &mut self.artefacts, &mut self.tissue);
        match name {
            n if TOOL_PARAMS.contains(&n) => {}
            "tissue_gain" => self.tissue_gain = v,
            "tool_gain" => self.tool_gain = v,
            "tissue_surface_um" => t.surface_um = v,
            "noise_floor_db" => self.noise_floor_db = v,
            "tool_db" => self.tool_db = v,
            "shaft_db" => self.shaft_db = v,
            "tissue_db" => self.tissue_db = v,
            "center_nm" => self.center_nm = v,
            "bandwidth_nm" => self.bandwidth_nm = v,
            "tool_diffuse_fraction" => self.tool_diffuse_fraction = v,
            "tool_lobe_deg" => self.tool_lobe_deg = v,
            "curvature_radius_um" => t.curvature_radius_um = v,
            "attenuation_per_mm" => t.attenuation_per_um = v * 1e-3,
            "lateral_fwhm_um" => b.lateral_fwhm_um = v,
            "axial_fwhm_um" => b.axial_fwhm_um = Some(v),
            "medium_index" => b.medium_index = v,
            "retina_index" => b.retina_index = v,
            "fan_x_per_mm" => b.fan_per_mm[0] = v,
            "fan_y_per_mm" => b.fan_per_mm[1] = v,
            "zero_delay_um" => a.zero_delay_um = v,
            "full_scale_db" => a.full_scale_db = v,
            "dc_db" => a.dc_db = v,
            "dc_delay_um" => a.dc_delay_um = v,
            "saturated_um" => a.saturated_um = v,
            "mirror_fraction" => a.mirror_fraction = v,
            "streak_db" => a.streak_db = v,
            "falloff_db_per_mm" => a.falloff_db_per_mm = v,
            "jitter_um" => a.jitter_um = v,
            "lateral_jitter_um" => a.lateral_jitter_um = v,
            "jitter_correlation" => a.jitter_correlation = v,
            "window_low_db" => a.window_low_db = v,
            other => {
                return Err(OctError::Value {
                    name: "params",
                    reason: format!("unknown forward-model parameter {other:?}"),
                })
            }
        }
        Ok(())
    }

    /// [`ScanModel::new`] with every `(name, value)` of `params` set. Without
    /// `tissue_surface_um` the retina sits at 60 % of the depth range, as a geometric depth
    /// (the image's depth axis is optical, so the optical 60 % is divided by the medium's
    /// index).
    ///
    /// # Errors
    /// As [`ScanModel::set`].
    pub fn from_params(
        shape: [usize; 3],
        voxel_um: [f64; 3],
        seed: u64,
        params: &[(&str, f64)],
    ) -> Result<Self> {
        let mut m = Self::new(shape, voxel_um, seed);
        for &(k, v) in params {
            m.set(k, v)?;
        }
        if !params.iter().any(|(k, _)| *k == "tissue_surface_um") {
            m.tissue.surface_um =
                0.6 * shape[2] as f64 * voxel_um[2] / m.beam.medium_index.max(1.0);
        }
        Ok(m)
    }
}

/// The tool at `tip_um` along `axis` with the geometry in `params` (`radius_um` 150,
/// `bevel_deg` 90, `bevel_roll_deg` 0, `shaft_radius_um` 0, `free_length_um`: through the
/// scan), meshed long enough to leave a volume of `shape` voxels of `voxel_um` on every side.
pub fn needle_in_volume(
    tip_um: [f64; 3],
    axis: [f64; 3],
    shape: [usize; 3],
    voxel_um: [f64; 3],
    params: &[(&str, f64)],
) -> Needle {
    let get = |k: &str, d: f64| {
        params
            .iter()
            .find(|(name, _)| *name == k)
            .map_or(d, |&(_, v)| v)
    };
    let extent: f64 = (0..3)
        .map(|d| (shape[d] as f64 * voxel_um[d]).powi(2))
        .sum::<f64>()
        .sqrt();
    // 1 mm beyond twice the diagonal: the mesh's far end never shows in the scan.
    let length = 2.0 * extent + 1000.0;
    Needle {
        tip_um,
        axis,
        radius_um: get("radius_um", 150.0),
        bevel_deg: get("bevel_deg", 90.0),
        bevel_roll_deg: get("bevel_roll_deg", 0.0),
        shaft_length_um: length.max(get("free_length_um", 0.0) + 1000.0),
        shaft_radius_um: get("shaft_radius_um", 0.0),
        free_length_um: get("free_length_um", length),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn named_parameters_set_their_fields_and_unknown_names_are_refused() {
        let m = ScanModel::from_params(
            [8, 8, 64],
            [10.0, 10.0, 5.0],
            1,
            &[
                ("attenuation_per_mm", 2.0),
                ("dc_db", 7.0),
                ("radius_um", 90.0),
            ],
        )
        .unwrap();
        assert!((m.tissue.attenuation_per_um - 2e-3).abs() < 1e-15);
        assert_eq!(m.artefacts.dc_db, 7.0);
        let e = ScanModel::from_params([8, 8, 64], [10.0; 3], 1, &[("colour", 1.0)]).unwrap_err();
        assert!(e.to_string().contains("params"), "{e}");
    }

    #[test]
    fn the_retina_defaults_to_sixty_percent_of_the_optical_depth() {
        let m = ScanModel::from_params(
            [8, 8, 100],
            [10.0, 10.0, 4.0],
            1,
            &[("medium_index", 1.336)],
        )
        .unwrap();
        assert!((m.tissue.surface_um - 0.6 * 400.0 / 1.336).abs() < 1e-9);
        let n = needle_in_volume(
            [0.0; 3],
            [0.0, 0.0, 1.0],
            [8, 8, 100],
            [10.0, 10.0, 4.0],
            &[],
        );
        assert_eq!((n.radius_um, n.bevel_deg), (150.0, 90.0));
        assert!(n.free_length_um > 2.0 * 400.0);
    }

    #[test]
    fn the_mesh_outlasts_the_scan_and_a_longer_free_length() {
        // 8 x 8 x 100 voxels of 10 x 10 x 4 um: a diagonal of sqrt(80^2 + 80^2 + 400^2) um
        let (shape, vox) = ([8, 8, 100], [10.0, 10.0, 4.0]);
        let length = 2.0 * (80.0f64.powi(2) * 2.0 + 400.0f64.powi(2)).sqrt() + 1000.0;
        let n = needle_in_volume([0.0; 3], [0.0, 0.0, 1.0], shape, vox, &[]);
        assert!(
            (n.shaft_length_um - length).abs() < 1e-9,
            "{}",
            n.shaft_length_um
        );
        assert!(
            (n.free_length_um - length).abs() < 1e-9,
            "{}",
            n.free_length_um
        );
        // a free length beyond the mesh's: the mesh runs 1 mm past it
        let params = [
            ("free_length_um", 5000.0),
            ("shaft_radius_um", 300.0),
            ("bevel_deg", 30.0),
        ];
        let n = needle_in_volume([0.0; 3], [0.0, 0.0, 1.0], shape, vox, &params);
        assert_eq!(n.shaft_length_um, 6000.0);
        assert_eq!(
            (n.free_length_um, n.shaft_radius_um, n.bevel_deg),
            (5000.0, 300.0, 30.0)
        );
        assert_eq!((n.radius_um, n.bevel_roll_deg), (150.0, 0.0));
    }
}
