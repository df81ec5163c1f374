//! What real OCT volumes carry besides the sample: each artefact is a switchable, seeded part
//! of the forward model.
//!
//! - **DC / reference line**: a fixed-pattern echo at one optical delay, the same in every
//!   A-scan (a reflection in the sample arm or the residual reference spectrum after
//!   background subtraction), a bright line across the whole field.
//! - **Saturated rows at zero delay**: the DC term itself, at the top of the image.
//! - **Complex-conjugate mirror**: a structure at negative delay (above the zero delay)
//!   shows at the mirrored positive delay, weaker (dispersion mismatch blurs it).
//! - **Specular streaks**: an echo that saturates the detector smears over its whole A-scan
//!   (a vertical bright line); beneath opaque metal the shadow is the tool's own.
//! - **Sensitivity fall-off** with delay (the spectrometer's finite resolution), in dB/mm.
//! - **Motion between B-scans**: every B-scan (one slow-axis index j, all i) displaced in
//!   depth and laterally by a seeded draw, correlated from one B-scan to the next (an AR(1)
//!   process: vibration and pulsation of the set-up are slower than a B-scan).
//! - **8-bit log output**: dB mapped onto 0..255 over a window whose top is the detector's
//!   full scale; anything above it saturates at 255.
//!
//! Depths here are optical µm in the image, measured from the field's first row; the zero
//! delay sits at `zero_delay_um` (<= 0: at or above the field's top).

/// The artefacts of a scan (all off by default: the ideal scanner).
#[derive(Debug, Clone, PartialEq)]
pub struct Artefacts {
    /// Depth of the zero delay relative to the field's first row (optical µm, <= 0).
    pub zero_delay_um: f64,
    /// Detector full scale above the mean noise (dB); every intensity is clipped to it.
    pub full_scale_db: f64,
    /// DC / reference line level above the mean noise (dB); 0 = none.
    pub dc_db: f64,
    /// Delay of the DC line below the zero delay (optical µm).
    pub dc_delay_um: f64,
    /// Saturated band at the zero delay (optical µm); 0 = none.
    pub saturated_um: f64,
    /// Intensity ratio of the complex-conjugate mirror image to the structure (0 = none).
    pub mirror_fraction: f64,
    /// Level of a saturation streak above the mean noise (dB); 0 = none.
    pub streak_db: f64,
    /// Sensitivity fall-off with delay (dB per optical mm); 0 = none.
    pub falloff_db_per_mm: f64,
    /// Standard deviation of the axial motion of each B-scan (optical µm); 0 = none.
    pub jitter_um: f64,
    /// Standard deviation of the lateral motion of each B-scan, per axis (µm); 0 = none.
    pub lateral_jitter_um: f64,
    /// Correlation of the motion from one B-scan to the next, in [0, 1).
    pub jitter_correlation: f64,
    /// 8-bit window bottom relative to the mean noise (dB); the top is `full_scale_db`.
    pub window_low_db: f64,
}

impl Default for Artefacts {
    fn default() -> Self {
        Self {
            zero_delay_um: 0.0,
            full_scale_db: f64::INFINITY,
            dc_db: 0.0,
            dc_delay_um: 1000.0,
            saturated_um: 0.0,
            mirror_fraction: 0.0,
            streak_db: 0.0,
            falloff_db_per_mm: 0.0,
            jitter_um: 0.0,
            lateral_jitter_um: 0.0,
            jitter_correlation: 0.0,
            window_low_db: -10.0,
        }
    }
}

impl Artefacts {
    /// Whether every field is finite and in range.
    pub fn check(&self) -> Result<(), String> {
        let finite = [
            self.zero_delay_um,
            self.dc_db,
            self.dc_delay_um,
            self.saturated_um,
            self.mirror_fraction,
            self.streak_db,
            self.falloff_db_per_mm,
            self.jitter_um,
            self.lateral_jitter_um,
            self.jitter_correlation,
            self.window_low_db,
        ];
        if finite.iter().any(|v| !v.is_finite()) || self.full_scale_db.is_nan() {
            return Err("artefact levels and depths must be finite".into());
        }
        if self.zero_delay_um > 0.0 {
            return Err(format!(
                "zero_delay_um: expected the zero delay at or above the field's top (<= 0), got {}",
                self.zero_delay_um
            ));
        }
        let nonneg = [
            self.dc_db,
            self.saturated_um,
            self.streak_db,
            self.falloff_db_per_mm,
            self.jitter_um,
            self.lateral_jitter_um,
        ];
        if nonneg.iter().any(|&v| v < 0.0) || !(0.0..=1.0).contains(&self.mirror_fraction) {
            return Err("artefact levels must be >= 0 and the mirror fraction in [0, 1]".into());
        }
        if !(0.0..1.0).contains(&self.jitter_correlation) {
            return Err("the motion's correlation must lie in [0, 1)".into());
        }
        if self.saturated_um > 0.0 && !self.full_scale_db.is_finite() {
            return Err("saturated rows need a finite full_scale_db to saturate at".into());
        }
        if self.full_scale_db <= self.window_low_db {
            return Err("full_scale_db must lie above window_low_db".into());
        }
        Ok(())
    }

    /// Delay of optical depth `z_um` (image coordinates) from the zero delay, µm.
    #[inline]
    pub fn delay(&self, z_um: f64) -> f64 {
        z_um - self.zero_delay_um
    }

    /// Amplitude factor of the sensitivity fall-off at optical depth `z_um`.
    #[inline]
    pub fn falloff_amplitude(&self, z_um: f64) -> f64 {
        if self.falloff_db_per_mm == 0.0 {
            return 1.0;
        }
        10f64.powf(-self.falloff_db_per_mm * self.delay(z_um).max(0.0) * 1e-3 / 20.0)
    }

    /// Where a structure at optical depth `z_um` shows its mirror image (if it lies above the
    /// zero delay), µm.
    #[inline]
    pub fn mirror_of(&self, z_um: f64) -> Option<f64> {
        (self.mirror_fraction > 0.0 && z_um < self.zero_delay_um)
            .then_some(2.0 * self.zero_delay_um - z_um)
    }

    /// Whether row depth `z_um` lies in the saturated band at the zero delay.
    #[inline]
    pub fn saturated(&self, z_um: f64) -> bool {
        let d = self.delay(z_um);
        self.saturated_um > 0.0 && (0.0..self.saturated_um).contains(&d)
    }

    /// Field amplitude of the DC line at depth `z_um`, in units of the noise's amplitude; its
    /// axial profile is the echo's point spread `g` of field sigma `sigma_um`.
    #[inline]
    pub fn dc_amplitude(&self, z_um: f64, sigma_um: f64) -> f64 {
        if self.dc_db == 0.0 {
            return 0.0;
        }
        let dz = self.delay(z_um) - self.dc_delay_um;
        if dz.abs() > 6.0 * sigma_um {
            return 0.0; // beyond -80 dB of the line: none, so those rows take the fast path
        }
        10f64.powf(self.dc_db / 20.0) * (-0.25 * (dz / sigma_um).powi(2)).exp()
    }
}

impl Artefacts {
    /// The motion of `n` consecutive B-scans: (dx, dy, dz) µm each, an AR(1) process of
    /// correlation `jitter_correlation` with the stated standard deviations, seeded.
    pub fn motion(&self, seed: u64, n: usize) -> Vec<[f64; 3]> {
        use crate::speckle::{mix, normal_pair, Stream};
        let rho = self.jitter_correlation;
        let fresh = (1.0 - rho * rho).sqrt();
        let sd = [
            self.lateral_jitter_um,
            self.lateral_jitter_um,
            self.jitter_um,
        ];
        let mut state = [0.0f64; 3];
        (0..n)
            .map(|j| {
                let (g1, g2) = normal_pair(mix(seed, Stream::Jitter, 2 * j as u64));
                let (g3, _) = normal_pair(mix(seed, Stream::Jitter, 2 * j as u64 + 1));
                for (d, g) in [g1, g2, g3].into_iter().enumerate() {
                    state[d] = if j == 0 {
                        g
                    } else {
                        rho * state[d] + fresh * g
                    };
                }
                [sd[0] * state[0], sd[1] * state[1], sd[2] * state[2]]
            })
            .collect()
    }
}

/// Maps dB samples onto 8 bits over [lo_db, hi_db] (rounding; below: 0, above: 255).
pub fn quantize_u8(db: &[f32], lo_db: f64, hi_db: f64) -> Vec<u8> {
    let scale = 255.0 / (hi_db - lo_db) as f32;
    let lo = lo_db as f32;
    db.iter()
        // clamped first, so + 0.5 and truncation round (and NaN maps to 0)
        .map(|&v| (((v - lo) * scale).clamp(0.0, 255.0) + 0.5) as u8)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_mirror_appears_only_for_structures_above_the_zero_delay() {
        let a = Artefacts {
            mirror_fraction: 0.5,
            zero_delay_um: -50.0,
            ..Artefacts::default()
        };
        assert_eq!(a.mirror_of(-80.0), Some(-20.0));
        assert_eq!(a.mirror_of(10.0), None);
        assert_eq!(Artefacts::default().mirror_of(-80.0), None);
    }

    #[test]
    fn eight_bit_output_clips_and_rounds() {
        let q = quantize_u8(&[-20.0, -10.0, 0.0, 50.0, 90.0], -10.0, 50.0);
        assert_eq!(q, vec![0, 0, 43, 255, 255]);
    }

    #[test]
    fn eight_bit_output_rounds_to_the_nearest_step_and_nan_is_zero() {
        // 60 dB over 255 steps: 0.2353 dB a step
        let step = 60.0 / 255.0;
        let q = quantize_u8(
            &[
                -10.0 + 0.49 * step,
                -10.0 + 0.51 * step,
                20.0,
                50.0 - 0.51 * step,
                f32::NAN,
            ],
            -10.0,
            50.0,
        );
        assert_eq!(q, vec![0, 1, 128, 254, 0]);
        // another window: 10..20 dB
        assert_eq!(quantize_u8(&[15.0, 12.0], 10.0, 20.0), vec![128, 51]);
    }

    #[test]
    fn mirror_mirrors_about_the_zero_delay_itself() {
        let a = Artefacts {
            mirror_fraction: 0.5,
            zero_delay_um: -50.0,
            ..Artefacts::default()
        };
        // exactly at the zero delay: no image
        assert_eq!(a.mirror_of(-50.0), None);
        assert_eq!(a.mirror_of(-50.5), Some(-49.5));
    }

    #[test]
    fn delay_falloff_and_saturated_rows_count_from_the_zero_delay() {
        let a = Artefacts {
            zero_delay_um: -200.0,
            falloff_db_per_mm: 4.0,
            saturated_um: 50.0,
            full_scale_db: 60.0,
            ..Artefacts::default()
        };
        assert_eq!(a.delay(300.0), 500.0);
        // 500 um of delay at 4 dB/mm: 2 dB, an amplitude of 10^(-2/20)
        assert!((a.falloff_amplitude(300.0) - 10f64.powf(-2.0 / 20.0)).abs() < 1e-15);
        // above the zero delay: no fall-off
        assert_eq!(a.falloff_amplitude(-300.0), 1.0);
        assert_eq!(Artefacts::default().falloff_amplitude(5000.0), 1.0);
        // the band [0, 50) um below the zero delay
        assert!(a.saturated(-200.0) && a.saturated(-150.01));
        assert!(!a.saturated(-150.0) && !a.saturated(-200.01));
        assert!(!Artefacts::default().saturated(0.0));
    }

    #[test]
    fn the_dc_line_is_the_point_spread_at_its_delay_and_none_beyond_six_sigmas() {
        let a = Artefacts {
            zero_delay_um: -100.0,
            dc_db: 40.0,
            dc_delay_um: 400.0,
            ..Artefacts::default()
        };
        // the line at image depth 300: amplitude 10^(40/20) = 100
        assert!((a.dc_amplitude(300.0, 5.0) - 100.0).abs() < 1e-12);
        // 10 um off, field sigma 5: exp(-0.25 * 4)
        assert!((a.dc_amplitude(290.0, 5.0) - 100.0 * (-1.0f64).exp()).abs() < 1e-12);
        assert!((a.dc_amplitude(330.0, 5.0) - 100.0 * (-9.0f64).exp()).abs() < 1e-12);
        assert_eq!(a.dc_amplitude(330.001, 5.0), 0.0);
        assert_eq!(a.dc_amplitude(269.999, 5.0), 0.0);
        assert_eq!(Artefacts::default().dc_amplitude(1000.0, 5.0), 0.0);
    }

    #[test]
    fn motion_is_a_seeded_ar1_process_with_the_stated_spreads() {
        let a = Artefacts {
            jitter_um: 3.0,
            lateral_jitter_um: 2.0,
            jitter_correlation: 0.8,
            ..Artefacts::default()
        };
        let m = a.motion(7, 4000);
        assert_eq!(m, a.motion(7, 4000));
        assert_ne!(m, a.motion(8, 4000));
        // a shorter run is the start of a longer one
        assert_eq!(a.motion(7, 10)[..], m[..10]);
        for (d, sd) in [(0, 2.0), (1, 2.0), (2, 3.0)] {
            let x: Vec<f64> = m.iter().map(|v| v[d]).collect();
            let n = x.len() as f64;
            let mean = x.iter().sum::<f64>() / n;
            let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
            let lag1 = x
                .windows(2)
                .map(|w| (w[0] - mean) * (w[1] - mean))
                .sum::<f64>()
                / (n - 1.0)
                / var;
            // 4000 correlated draws (about 450 independent): the spread within 10 %, the
            // correlation within 0.05
            assert!(
                (var.sqrt() / sd - 1.0).abs() < 0.1,
                "axis {d}: sd {}",
                var.sqrt()
            );
            assert!((lag1 - 0.8).abs() < 0.05, "axis {d}: lag-1 {lag1}");
        }
        // the axes draw apart, and none without a spread
        assert!(m.iter().any(|v| v[0] != v[1]));
        let still = Artefacts::default().motion(7, 5);
        assert!(still.iter().all(|v| *v == [0.0; 3]));
    }

    #[test]
    fn artefacts_out_of_range_are_refused() {
        let ok = Artefacts {
            zero_delay_um: 0.0,
            full_scale_db: 55.0,
            saturated_um: 10.0,
            mirror_fraction: 1.0,
            jitter_correlation: 0.0,
            window_low_db: 54.9,
            ..Artefacts::default()
        };
        assert_eq!(ok.check(), Ok(()));
        assert_eq!(Artefacts::default().check(), Ok(()));
        let bad = |a: Artefacts, why: &str| {
            let e = a.check().unwrap_err();
            assert!(e.contains(why), "{a:?}: {e}");
        };
        bad(
            Artefacts {
                dc_db: f64::NAN,
                ..ok.clone()
            },
            "finite",
        );
        bad(
            Artefacts {
                window_low_db: f64::INFINITY,
                ..ok.clone()
            },
            "finite",
        );
        bad(
            Artefacts {
                full_scale_db: f64::NAN,
                ..ok.clone()
            },
            "finite",
        );
        bad(
            Artefacts {
                zero_delay_um: 0.001,
                ..ok.clone()
            },
            "zero_delay_um",
        );
        for f in [
            |a: &mut Artefacts| a.dc_db = -0.1,
            |a: &mut Artefacts| a.saturated_um = -0.1,
            |a: &mut Artefacts| a.streak_db = -0.1,
            |a: &mut Artefacts| a.falloff_db_per_mm = -0.1,
            |a: &mut Artefacts| a.jitter_um = -0.1,
            |a: &mut Artefacts| a.lateral_jitter_um = -0.1,
            |a: &mut Artefacts| a.mirror_fraction = 1.001,
            |a: &mut Artefacts| a.mirror_fraction = -0.001,
        ] {
            let mut a = ok.clone();
            f(&mut a);
            bad(a, "must be >= 0");
        }
        bad(
            Artefacts {
                jitter_correlation: 1.0,
                ..ok.clone()
            },
            "correlation",
        );
        bad(
            Artefacts {
                jitter_correlation: -0.01,
                ..ok.clone()
            },
            "correlation",
        );
        bad(
            Artefacts {
                full_scale_db: f64::INFINITY,
                ..ok.clone()
            },
            "saturated rows",
        );
        bad(
            Artefacts {
                window_low_db: 55.0,
                ..ok.clone()
            },
            "window_low_db",
        );
    }
}

#[cfg(test)]
#[path = "unit/artefacts.rs"]
mod unit;
