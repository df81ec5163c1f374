//! The real beam: lateral and axial point spread, refraction and the galvo fan.
//!
//! A point scatterer at lateral offset `rho` and depth offset `dz` from a voxel contributes to
//! that voxel's complex field with `w(rho) g(dz)`. Both are Gaussian; their *intensity* FWHMs
//! are the lateral resolution (the objective's spot, ~20-25 µm for the LSM04BB on a 1060 nm
//! source) and the axial resolution (the source's coherence length, 7-10 µm in air). The field
//! kernels are the square roots of the intensity kernels, so their FWHM is sqrt(2) times
//! larger. The image is the coherent sum: random scatterers in tissue become speckle whose
//! grain is set by both resolutions, and a smooth surface becomes a blurred bright edge.
//!
//! Depth in the image is optical path: a geometric depth `d` in a medium of index `n` shows as
//! `n d` (vitreous or BSS 1.336, retina 1.38). The two galvanometer mirrors do not both pivot in
//! the scan lens' back focal plane, so the beam fans: at lateral offset `u` from the scan
//! centre it is tilted by `fan_per_mm * u` (rad, u in mm), which moves structures laterally in
//! proportion to their depth from the focal plane and lengthens the path off-axis.

/// The beam's parameters (µm, optical where noted).
#[derive(Debug, Clone, PartialEq)]
pub struct Beam {
    /// Lateral resolution: FWHM of the intensity point spread (µm); 0 = a pencil beam.
    pub lateral_fwhm_um: f64,
    /// Axial resolution: FWHM of the intensity point spread in air (µm); `None`: from the
    /// source's centre wavelength and bandwidth.
    pub axial_fwhm_um: Option<f64>,
    /// Group refractive index of the medium the tool is in (vitreous or BSS: 1.336).
    pub medium_index: f64,
    /// Group refractive index of the retina (1.38).
    pub retina_index: f64,
    /// Beam tilt per mm of lateral offset from the scan centre, (x, y), rad/mm.
    pub fan_per_mm: [f64; 2],
}

impl Default for Beam {
    /// A pencil beam in air, telecentric: the ideal scanner.
    fn default() -> Self {
        Self {
            lateral_fwhm_um: 0.0,
            axial_fwhm_um: None,
            medium_index: 1.0,
            retina_index: 1.0,
            fan_per_mm: [0.0, 0.0],
        }
    }
}

/// Gaussian sigma of an intensity FWHM.
pub const SIGMA_PER_FWHM: f64 = 0.424_660_900_144_009_5; // 1 / (2 sqrt(2 ln 2))

/// The field kernel across the beam on a grid of `pitch_um`: taps `w[m]`, m = -h..=h, summing
/// to 1 (a smooth surface larger than the spot keeps its echo amplitude). Empty for a pencil.
pub fn lateral_taps(fwhm_um: f64, pitch_um: f64) -> Vec<f32> {
    if fwhm_um <= 0.0 {
        return vec![1.0];
    }
    let sigma_field = std::f64::consts::SQRT_2 * fwhm_um * SIGMA_PER_FWHM;
    let s = sigma_field / pitch_um;
    // Beyond 3 sigma the field is 1 % of its peak (-40 dB in intensity).
    let h = (3.0 * s).ceil().max(1.0) as i64;
    let raw: Vec<f64> = (-h..=h)
        .map(|m| (-0.5 * (m as f64 / s).powi(2)).exp())
        .collect();
    let sum: f64 = raw.iter().sum();
    raw.iter().map(|w| (w / sum) as f32).collect()
}

/// The axial field kernel `g(dz) = exp(-dz^2 / (4 sigma^2))` (the square root of the
/// intensity Gaussian of `sigma`), sampled at `pitch_um`: taps m = -h..=h with peak 1.
pub fn axial_taps(sigma_um: f64, pitch_um: f64) -> Vec<f32> {
    let h = (4.5 * sigma_um / pitch_um).ceil().max(1.0) as i64;
    (-h..=h)
        .map(|m| (-0.25 * (m as f64 * pitch_um / sigma_um).powi(2)).exp() as f32)
        .collect()
}

/// Sum of squares of taps: the variance gain of convolving white noise with them.
pub fn energy(taps: &[f32]) -> f64 {
    taps.iter().map(|&w| f64::from(w) * f64::from(w)).sum()
}

/// Convolves a line of `n` columns of `len` floats each with `taps` (centred), from `src`
/// into `dst`: `dst[f] = sum_m taps[m] src[f + m - h]`, the field beyond the line being zero
/// (the caller renders a halo of columns around the scan).
pub fn convolve_line(src: &[f32], dst: &mut [f32], n: usize, len: usize, taps: &[f32]) {
    let h = (taps.len() / 2) as isize;
    dst.iter_mut().for_each(|v| *v = 0.0);
    for f in 0..n {
        let out = &mut dst[f * len..(f + 1) * len];
        for (m, &w) in taps.iter().enumerate() {
            let g = f as isize + m as isize - h;
            if g < 0 || g >= n as isize {
                continue;
            }
            let input = &src[g as usize * len..(g as usize + 1) * len];
            out.iter_mut().zip(input).for_each(|(o, &x)| *o += w * x);
        }
    }
}

impl Beam {
    /// The beam's ray through lateral position (x, y) µm, with (cx, cy) the scan centre and
    /// `z_focus` the depth where the fan pivots around the nominal position: (origin at
    /// depth `z0`, unit direction).
    pub fn ray(
        &self,
        x: f64,
        y: f64,
        centre: [f64; 2],
        z_focus: f64,
        z0: f64,
    ) -> ([f64; 3], [f64; 3]) {
        let tx = self.fan_per_mm[0] * (x - centre[0]) * 1e-3;
        let ty = self.fan_per_mm[1] * (y - centre[1]) * 1e-3;
        let n = (1.0 + tx * tx + ty * ty).sqrt();
        let origin = [x + tx * (z0 - z_focus), y + ty * (z0 - z_focus), z0];
        (origin, [tx / n, ty / n, 1.0 / n])
    }

    /// Whether every field is finite and in range.
    pub fn check(&self) -> Result<(), String> {
        let fwhm_ok = self.lateral_fwhm_um.is_finite() && self.lateral_fwhm_um >= 0.0;
        let axial_ok = self.axial_fwhm_um.is_none_or(|a| a.is_finite() && a > 0.0);
        let n_ok = [self.medium_index, self.retina_index]
            .iter()
            .all(|n| n.is_finite() && (1.0..=3.0).contains(n));
        let fan_ok = self
            .fan_per_mm
            .iter()
            .all(|f| f.is_finite() && f.abs() <= 0.1);
        if !(fwhm_ok && axial_ok) {
            return Err("resolutions must be finite, lateral >= 0 and axial > 0 µm".into());
        }
        if !n_ok {
            return Err("refractive indices must lie in [1, 3]".into());
        }
        if !fan_ok {
            return Err("fan tilt must be finite and at most 0.1 rad/mm".into());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lateral_taps_sum_to_one_and_have_the_field_width() {
        let t = lateral_taps(22.0, 1.0);
        let sum: f32 = t.iter().sum();
        assert!((sum - 1.0).abs() < 1e-5);
        // The intensity kernel |w|^2 has the stated FWHM: it falls to half at 11 µm.
        let peak = t[t.len() / 2];
        let at = t[t.len() / 2 + 11];
        assert!(
            ((at / peak).powi(2) - 0.5).abs() < 0.01,
            "{}",
            (at / peak).powi(2)
        );
        assert_eq!(lateral_taps(0.0, 10.0), vec![1.0]);
    }

    #[test]
    fn a_telecentric_beam_is_vertical_and_a_fan_tilts_off_axis() {
        let b = Beam::default();
        let (o, d) = b.ray(10.0, 20.0, [0.0, 0.0], 100.0, -1000.0);
        assert_eq!((o[0], o[1], d[2]), (10.0, 20.0, 1.0));
        let f = Beam {
            fan_per_mm: [0.002, 0.0],
            ..Beam::default()
        };
        let (o, d) = f.ray(500.0, 0.0, [0.0, 0.0], 100.0, -1000.0);
        // At the focus depth the ray passes the nominal position.
        let t = (100.0 - o[2]) / d[2];
        assert!((o[0] + t * d[0] - 500.0).abs() < 1e-9);
        assert!((d[0] / d[2] - 0.001).abs() < 1e-12);
    }

    #[test]
    fn lateral_taps_reach_three_field_sigmas_and_at_least_one_pitch() {
        // field sigma sqrt(2) 22 / 2.3548 = 13.21 um: on a 10 um grid 3 sigma is 3.96 taps
        let t = lateral_taps(22.0, 10.0);
        assert_eq!(t.len(), 9);
        let s = std::f64::consts::SQRT_2 * 22.0 * SIGMA_PER_FWHM / 10.0;
        for (m, &w) in t.iter().enumerate() {
            let ratio = f64::from(w / t[4]);
            let want = (-0.5 * ((m as f64 - 4.0) / s).powi(2)).exp();
            assert!((ratio - want).abs() < 1e-6, "tap {m}: {ratio} vs {want}");
        }
        // a spot far below the pitch: one tap each side
        let t = lateral_taps(0.5, 100.0);
        assert_eq!(t.len(), 3);
        assert!((t.iter().sum::<f32>() - 1.0).abs() < 1e-6 && t[0] < 1e-6);
        assert_eq!(lateral_taps(-1.0, 10.0), vec![1.0]);
    }

    #[test]
    fn axial_taps_are_the_field_of_the_intensity_gaussian_over_4_5_sigmas() {
        // sigma 2 um on a 1 um grid: 9 taps each side, exp(-m^2 / 16)
        let g = axial_taps(2.0, 1.0);
        assert_eq!(g.len(), 19);
        for (m, &w) in g.iter().enumerate() {
            let d = m as f64 - 9.0;
            assert!(
                (f64::from(w) - (-d * d / 16.0).exp()).abs() < 1e-7,
                "tap {m}"
            );
        }
        // the intensity |g|^2 at 1 sigma: exp(-1/2)
        assert!((f64::from(g[11]).powi(2) - (-0.5f64).exp()).abs() < 1e-6);
        assert_eq!(axial_taps(0.1, 10.0).len(), 3);
        // energy: the sum of squares
        assert!((energy(&[1.0, 2.0, -3.0]) - 14.0).abs() < 1e-12);
        assert_eq!(energy(&[]), 0.0);
    }

    #[test]
    fn convolve_line_sums_neighbours_with_zero_beyond_the_line() {
        // three columns of two samples, taps (1, 10, 100) centred: dst[f] = src[f-1] + 10 src[f]
        // + 100 src[f+1]
        let src = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        let mut dst = [9.0f32; 6];
        convolve_line(&src, &mut dst, 3, 2, &[1.0, 10.0, 100.0]);
        assert_eq!(dst, [310.0, 420.0, 531.0, 642.0, 53.0, 64.0]);
        // one tap: a copy
        convolve_line(&src, &mut dst, 3, 2, &[1.0]);
        assert_eq!(dst, src);
    }

    #[test]
    fn a_fan_tilts_both_ways_and_pivots_at_the_focus() {
        let f = Beam {
            fan_per_mm: [0.002, -0.004],
            ..Beam::default()
        };
        let c = [100.0, 200.0];
        let (o, d) = f.ray(600.0, -300.0, c, 50.0, -950.0);
        let (tx, ty) = (0.002 * 0.5, -0.004 * -0.5);
        let n = (1.0f64 + tx * tx + ty * ty).sqrt();
        for (got, want) in d.iter().zip([tx / n, ty / n, 1.0 / n]) {
            assert!((got - want).abs() < 1e-15);
        }
        assert!(
            (o[0] - (600.0 - tx * 1000.0)).abs() < 1e-9
                && (o[1] - (-300.0 - ty * 1000.0)).abs() < 1e-9
        );
        assert_eq!(o[2], -950.0);
        // on the scan centre the ray is vertical
        let (o, d) = f.ray(100.0, 200.0, c, 50.0, -950.0);
        assert_eq!((o, d), ([100.0, 200.0, -950.0], [0.0, 0.0, 1.0]));
    }

    #[test]
    fn a_beam_outside_its_ranges_is_refused_with_the_reason() {
        let ok = Beam {
            lateral_fwhm_um: 0.0,
            axial_fwhm_um: Some(8.0),
            medium_index: 1.0,
            retina_index: 3.0,
            fan_per_mm: [0.1, -0.1],
        };
        assert_eq!(ok.check(), Ok(()));
        let bad = |b: Beam, why: &str| {
            let e = b.check().unwrap_err();
            assert!(e.contains(why), "{b:?}: {e}");
        };
        for v in [-0.1, f64::NAN, f64::INFINITY] {
            bad(
                Beam {
                    lateral_fwhm_um: v,
                    ..ok.clone()
                },
                "resolutions",
            );
        }
        for v in [0.0, -1.0, f64::NAN] {
            bad(
                Beam {
                    axial_fwhm_um: Some(v),
                    ..ok.clone()
                },
                "resolutions",
            );
        }
        for v in [0.999, 3.001, f64::NAN] {
            bad(
                Beam {
                    medium_index: v,
                    ..ok.clone()
                },
                "refractive",
            );
            bad(
                Beam {
                    retina_index: v,
                    ..ok.clone()
                },
                "refractive",
            );
        }
        for v in [0.1001, -0.1001, f64::NAN] {
            bad(
                Beam {
                    fan_per_mm: [0.0, v],
                    ..ok.clone()
                },
                "fan tilt",
            );
            bad(
                Beam {
                    fan_per_mm: [v, 0.0],
                    ..ok.clone()
                },
                "fan tilt",
            );
        }
    }
}
