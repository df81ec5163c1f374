//! Plausibility of a tip found: a result that fails these checks is an error, never returned.
//!
//! A tip outside the field, a radius beyond it, a visible arc under 20° (10° with a radius
//! prior), a residual above max(4 dz, R / 4, 2 µm), a radius more than 3 sigma from the prior,
//! under half the points inliers, or a body that never touches the field's boundary (no
//! shaft leaves the field, so no tip direction) each come back as the reason.

use crate::tip::{TipOptions, TipResult};

/// Why a result is implausible, or `Ok` (see the module documentation, step 8).
pub fn check(
    r: &TipResult,
    field_um: [f64; 3],
    voxel_um: [f64; 3],
    opts: &TipOptions,
    leaves: bool,
) -> std::result::Result<(), String> {
    let names = ["x", "y", "z"];
    for d in 0..3 {
        let t = r.tip_um[d];
        if !(t.is_finite() && (-1e-9..=field_um[d] + 1e-9).contains(&t)) {
            return Err(format!(
                "the tip found lies outside the field ({} = {t:.1} um, field 0..{:.1} um)",
                names[d], field_um[d]
            ));
        }
    }
    let widest = field_um.iter().copied().fold(0.0, f64::max);
    if !(r.radius_um.is_finite() && r.radius_um > 0.0 && r.radius_um <= 0.5 * widest) {
        return Err(format!(
            "the fitted radius {:.1} um is beyond the field ({widest:.1} um wide)",
            r.radius_um
        ));
    }
    let min_arc = if opts.radius_prior_um.is_some() {
        10.0
    } else {
        20.0
    };
    if r.arc_deg < min_arc {
        return Err(format!(
            "the visible arc covers {:.1} deg of the tool, at least {min_arc} deg are needed",
            r.arc_deg
        ));
    }
    let max_res = (4.0 * voxel_um[2]).max(0.25 * r.radius_um).max(2.0);
    if r.residual_um > max_res {
        return Err(format!(
            "the cylinder fits the tool's points to {:.1} um RMS, more than {max_res:.1} um",
            r.residual_um
        ));
    }
    if let Some((r0, sigma)) = opts.radius_prior_um {
        if (r.radius_um - r0).abs() > 3.0 * sigma {
            return Err(format!(
                "the fitted radius {:.1} um is more than 3 sigma from the prior {r0:.1} +- {sigma:.1} um",
                r.radius_um
            ));
        }
    }
    if r.inlier_fraction < 0.5 {
        return Err(format!(
            "only {:.0} % of the tool's points fit the cylinder",
            100.0 * r.inlier_fraction
        ));
    }
    if !leaves {
        return Err(
            "the bright body does not leave the field: no shaft, so no tip direction (a tool's shaft \
             runs out of the scan)"
                .into(),
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::check;
    use crate::tip::{TipOptions, TipResult};

    const FIELD: [f64; 3] = [1000.0, 2000.0, 800.0];
    const VOX: [f64; 3] = [10.0, 10.0, 5.0];

    /// A plausible result: every figure well inside its bound.
    fn good() -> TipResult {
        TipResult {
            tip_um: [500.0, 900.0, 400.0],
            axis: [1.0, 0.0, 0.0],
            radius_um: 100.0,
            n_points: 200,
            residual_um: 1.0,
            inlier_fraction: 0.9,
            threshold: 20.0,
            noise_floor: 0.0,
            noise_spread: 10.0,
            arc_deg: 90.0,
            length_um: 500.0,
            n_components: 1,
            component_fraction: 1.0,
            shaft_at_boundary: true,
            shadow_fraction: 1.0,
        }
    }

    fn free(r: &TipResult) -> Result<(), String> {
        check(r, FIELD, VOX, &TipOptions::default(), true)
    }

    fn with(f: impl FnOnce(&mut TipResult)) -> TipResult {
        let mut r = good();
        f(&mut r);
        r
    }

    #[test]
    fn a_plausible_result_passes() {
        assert_eq!(free(&good()), Ok(()));
    }

    #[test]
    fn the_tip_may_lie_on_the_fields_faces_but_not_beyond_them() {
        for d in 0..3 {
            let name = ["x", "y", "z"][d];
            for edge in [0.0, FIELD[d]] {
                assert_eq!(
                    free(&with(|r| r.tip_um[d] = edge)),
                    Ok(()),
                    "{name} = {edge}"
                );
            }
            for out in [-1e-6, FIELD[d] + 1e-6, f64::NAN, f64::INFINITY] {
                let err = free(&with(|r| r.tip_um[d] = out)).unwrap_err();
                assert!(err.contains("outside the field"), "{err}");
                assert!(err.contains(&format!("({name} = ")), "{err}");
            }
        }
    }

    #[test]
    fn the_radius_is_positive_and_at_most_half_the_widest_side() {
        // the widest side is y (2000 um): a radius of 1000 um fits, whatever x and z are
        assert_eq!(free(&with(|r| r.radius_um = 1000.0)), Ok(()));
        for bad in [1000.001, 0.0, -5.0, f64::NAN, f64::INFINITY] {
            let err = free(&with(|r| {
                r.radius_um = bad;
                r.residual_um = 0.0;
            }))
            .unwrap_err();
            assert!(
                err.contains("beyond the field (2000.0 um wide)"),
                "{bad}: {err}"
            );
        }
    }

    #[test]
    fn the_visible_arc_needs_20_degrees_free_and_10_with_a_prior() {
        assert_eq!(free(&with(|r| r.arc_deg = 20.0)), Ok(()));
        let err = free(&with(|r| r.arc_deg = 19.99)).unwrap_err();
        assert!(err.contains("at least 20 deg"), "{err}");
        let prior = TipOptions {
            radius_prior_um: Some((100.0, 5.0)),
            ..TipOptions::default()
        };
        let known = |r: &TipResult| check(r, FIELD, VOX, &prior, true);
        assert_eq!(known(&with(|r| r.arc_deg = 10.0)), Ok(()));
        let err = known(&with(|r| r.arc_deg = 9.99)).unwrap_err();
        assert!(err.contains("at least 10 deg"), "{err}");
    }

    #[test]
    fn the_residual_bound_is_the_largest_of_4_dz_a_quarter_radius_and_2_um() {
        // (voxel depth, radius, bound): each term the largest in turn
        for (dz, radius, bound) in [(10.0, 100.0, 40.0), (5.0, 400.0, 100.0), (0.1, 4.0, 2.0)] {
            let vox = [10.0, 10.0, dz];
            let at = with(|r| {
                r.radius_um = radius;
                r.residual_um = bound;
            });
            let opts = TipOptions::default();
            assert_eq!(check(&at, FIELD, vox, &opts, true), Ok(()), "dz {dz}");
            let over = with(|r| {
                r.radius_um = radius;
                r.residual_um = bound * 1.001;
            });
            let err = check(&over, FIELD, vox, &opts, true).unwrap_err();
            assert!(err.contains(&format!("more than {bound:.1} um")), "{err}");
        }
    }

    #[test]
    fn the_radius_may_stray_3_sigma_from_its_prior_either_way() {
        let prior = TipOptions {
            radius_prior_um: Some((100.0, 4.0)),
            ..TipOptions::default()
        };
        let known = |radius: f64| check(&with(|r| r.radius_um = radius), FIELD, VOX, &prior, true);
        assert_eq!(known(112.0), Ok(()));
        assert_eq!(known(88.0), Ok(()));
        for bad in [112.01, 87.99] {
            let err = known(bad).unwrap_err();
            assert!(err.contains("3 sigma from the prior 100.0 +- 4.0"), "{err}");
        }
        // without a prior any radius in the field passes
        assert_eq!(free(&with(|r| r.radius_um = 150.0)), Ok(()));
    }

    #[test]
    fn half_the_points_must_be_inliers() {
        assert_eq!(free(&with(|r| r.inlier_fraction = 0.5)), Ok(()));
        let err = free(&with(|r| r.inlier_fraction = 0.49)).unwrap_err();
        assert!(err.contains("only 49 %"), "{err}");
    }

    #[test]
    fn a_body_that_never_leaves_the_field_has_no_tip() {
        let err = check(&good(), FIELD, VOX, &TipOptions::default(), false).unwrap_err();
        assert!(err.contains("does not leave the field"), "{err}");
    }
}
