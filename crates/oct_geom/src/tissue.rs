//! Layered retina below a curved fundus surface: the mean backscatter of tissue versus depth.
//!
//! Reflectivities follow the bands of a clinical 1060 nm OCT B-scan of the posterior pole
//! (bright nerve-fibre layer, dark nuclear layers, bright ellipsoid zone and RPE at ~300 µm,
//! a bright choroid, then sclera), scaled so that the RPE is 1. Light is attenuated on the
//! way in and out, `exp(-2 mu d)` (Beer-Lambert, round trip).

/// Depth bands below the inner limiting membrane: (bottom of the band in µm, reflectivity).
const BANDS: [(f64, f64); 11] = [
    (15.0, 0.50),          // inner limiting membrane and nerve-fibre layer
    (100.0, 0.25),         // ganglion cell and inner plexiform layers
    (140.0, 0.08),         // inner nuclear layer
    (170.0, 0.20),         // outer plexiform layer
    (240.0, 0.04),         // outer nuclear layer
    (250.0, 0.10),         // external limiting membrane
    (265.0, 0.60),         // ellipsoid zone
    (280.0, 0.20),         // interdigitation zone
    (300.0, 1.00),         // retinal pigment epithelium / Bruch's membrane
    (520.0, 0.40),         // choroid
    (f64::INFINITY, 0.25), // sclera
];

/// The tissue of a simulated scan.
#[derive(Debug, Clone, PartialEq)]
pub struct Tissue {
    /// Depth (µm) of the inner retinal surface at the lateral centre of the scan.
    pub surface_um: f64,
    /// Radius of curvature of the fundus (µm); the surface rises towards the objective away
    /// from the centre, `z = surface_um - rho^2 / (2 R)`. Infinite for a flat surface.
    pub curvature_radius_um: f64,
    /// Mean intensity of the RPE (linear, in units of the mean noise intensity).
    pub rpe_intensity: f64,
    /// Attenuation coefficient (1/µm); the round trip costs `exp(-2 mu d)`.
    pub attenuation_per_um: f64,
}

impl Tissue {
    /// Depth (µm) of the tissue surface under lateral position (x, y), with (cx, cy) the
    /// centre of the scan.
    #[inline]
    pub fn surface_at(&self, x: f64, y: f64, cx: f64, cy: f64) -> f64 {
        let rho2 = (x - cx).powi(2) + (y - cy).powi(2);
        if self.curvature_radius_um.is_finite() {
            self.surface_um - rho2 / (2.0 * self.curvature_radius_um)
        } else {
            self.surface_um
        }
    }

    /// Mean intensity of the tissue at `depth_um` below its surface (0 above it).
    #[inline]
    pub fn intensity(&self, depth_um: f64) -> f64 {
        if depth_um < 0.0 {
            return 0.0;
        }
        let band = BANDS
            .iter()
            .find(|(bottom, _)| depth_um < *bottom)
            .map_or(0.25, |b| b.1);
        self.rpe_intensity * band * (-2.0 * self.attenuation_per_um * depth_um).exp()
    }

    /// Mean intensity at `depth_um` below the surface, given the attenuation already applied
    /// (`transmission(depth_um)`); lets a renderer update the attenuation incrementally.
    #[inline]
    pub fn intensity_attenuated(&self, depth_um: f64, transmission: f64) -> f64 {
        if depth_um < 0.0 {
            return 0.0;
        }
        let band = BANDS
            .iter()
            .find(|(bottom, _)| depth_um < *bottom)
            .map_or(0.25, |b| b.1);
        self.rpe_intensity * band * transmission
    }

    /// The band index at `depth_um` (>= 0), searching on from `from` (depths only grow along an
    /// A-scan, so a renderer walks the bands instead of searching them every voxel).
    #[inline]
    pub fn band_from(&self, depth_um: f64, mut from: usize) -> usize {
        while from + 1 < BANDS.len() && depth_um >= BANDS[from].0 {
            from += 1;
        }
        from
    }

    /// Mean intensity in band `band` given the attenuation already applied.
    #[inline]
    pub fn band_intensity(&self, band: usize, transmission: f64) -> f64 {
        self.rpe_intensity * BANDS.get(band).map_or(0.25, |b| b.1) * transmission
    }

    /// The round-trip transmission of `depth_um` of tissue (1 above the surface).
    #[inline]
    pub fn transmission(&self, depth_um: f64) -> f64 {
        (-2.0 * self.attenuation_per_um * depth_um.max(0.0)).exp()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const T: Tissue = Tissue {
        surface_um: 600.0,
        curvature_radius_um: 12_000.0,
        rpe_intensity: 4.0,
        attenuation_per_um: 1e-3,
    };

    #[test]
    fn the_fundus_rises_towards_the_objective_away_from_the_centre() {
        assert_eq!(T.surface_at(100.0, 200.0, 100.0, 200.0), 600.0);
        // 3 mm by 4 mm off centre: rho^2 / 2R = 25e6 / 24e3
        let z = T.surface_at(3100.0, -3800.0, 100.0, 200.0);
        assert!((z - (600.0 - 25e6 / 24e3)).abs() < 1e-9, "{z}");
        let flat = Tissue {
            curvature_radius_um: f64::INFINITY,
            ..T
        };
        assert_eq!(flat.surface_at(3100.0, -3800.0, 100.0, 200.0), 600.0);
    }

    #[test]
    fn each_band_has_its_reflectivity_from_its_top_to_just_above_its_bottom() {
        let clear = Tissue {
            attenuation_per_um: 0.0,
            ..T
        };
        let mut top = 0.0;
        for (k, &(bottom, refl)) in BANDS.iter().enumerate() {
            let inside = if bottom.is_finite() {
                [top, bottom - 1e-9]
            } else {
                [top, 1e6]
            };
            for d in inside {
                assert_eq!(clear.intensity(d), 4.0 * refl, "band {k} at {d}");
                assert_eq!(
                    clear.intensity_attenuated(d, 0.5),
                    2.0 * refl,
                    "band {k} at {d}"
                );
                assert_eq!(clear.band_from(d, 0), k, "band {k} at {d}");
                assert_eq!(clear.band_intensity(k, 0.5), 2.0 * refl);
            }
            top = bottom;
        }
        assert_eq!(clear.intensity(-1e-9), 0.0);
        assert_eq!(clear.intensity_attenuated(-1e-9, 1.0), 0.0);
        assert_eq!(clear.band_intensity(99, 1.0), 4.0 * 0.25);
        // the walk goes on from where it is, never back
        assert_eq!(clear.band_from(10.0, 5), 5);
        assert_eq!(clear.band_from(1e9, 3), BANDS.len() - 1);
        // an infinite depth is in the last band, not past it
        assert_eq!(clear.band_from(f64::INFINITY, 0), BANDS.len() - 1);
    }

    #[test]
    fn light_pays_the_round_trip_through_the_tissue_above() {
        assert_eq!(T.transmission(-50.0), 1.0);
        assert!((T.transmission(250.0) - (-0.5f64).exp()).abs() < 1e-15);
        // the RPE at 290 um: 4 x 1.0 x exp(-2 mu d)
        let i = T.intensity(290.0);
        assert!((i - 4.0 * (-0.58f64).exp()).abs() < 1e-12, "{i}");
        assert!((T.intensity_attenuated(290.0, T.transmission(290.0)) - i).abs() < 1e-12);
    }
}
