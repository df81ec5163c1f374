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
