//! Projection of a command onto what an actuator can give (beyond the paper, whose conclusion
//! names the lack of saturation handling as its limit): each sample clipped into the position
//! range, then every increment clipped to the largest step a sample allows, in time order.

use crate::error::{IlcError, Result};

/// `u` clipped into `[lo, hi]`, then each increment `u[k] − u[k−1]` clipped to `±max_step`
/// (forward in time, so the result is reachable from `u[0]` at the rate limit).
///
/// ```
/// use ilc_core::saturation::project;
/// let p = project(&[0.0, 5.0, 5.0, -5.0], -2.0, 2.0, 1.0).unwrap();
/// assert_eq!(p, vec![0.0, 1.0, 2.0, 1.0]);
/// ```
pub fn project(u: &[f64], lo: f64, hi: f64, max_step: f64) -> Result<Vec<f64>> {
    if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
        return Err(IlcError::Value {
            name: "position_min",
            reason: format!(
                "expected finite limits with position_min <= position_max, got {lo}, {hi}"
            ),
        });
    }
    if !(max_step.is_finite() && max_step >= 0.0) {
        return Err(IlcError::Value {
            name: "max_step",
            reason: format!("expected a non-negative finite step, got {max_step}"),
        });
    }
    if u.iter().any(|v| !v.is_finite()) {
        return Err(IlcError::Value {
            name: "u",
            reason: "expected finite commands, got NaN or infinity".into(),
        });
    }
    let mut out: Vec<f64> = u.iter().map(|v| v.clamp(lo, hi)).collect();
    for k in 1..out.len() {
        let prev = out[k - 1];
        out[k] = out[k].clamp(prev - max_step, prev + max_step);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::project;

    #[test]
    fn a_feasible_command_is_left_alone() {
        let u: Vec<f64> = (0..100).map(|k| (k as f64 * 0.05).sin()).collect();
        assert_eq!(project(&u, -1.0, 1.0, 0.06).unwrap(), u);
    }

    #[test]
    fn the_projection_respects_both_limits() {
        let u: Vec<f64> = (0..200).map(|k| 3.0 * (k as f64 * 0.3).sin()).collect();
        let p = project(&u, -1.0, 1.5, 0.2).unwrap();
        assert!(p.iter().all(|v| (-1.0..=1.5).contains(v)));
        assert!(p.windows(2).all(|w| (w[1] - w[0]).abs() <= 0.2 + 1e-15));
    }

    #[test]
    fn positions_are_clipped_before_the_increments_in_time_order() {
        // Hand-computed: clip to [-1, 2] gives [0, 2, 2, -1, -1, 2]; then steps of at most 0.75
        // from the previous output: 0, 0.75, 1.5, 0.75, 0, 0.75.
        let p = project(&[0.0, 9.0, 2.0, -9.0, -1.0, 5.0], -1.0, 2.0, 0.75).unwrap();
        assert_eq!(p, vec![0.0, 0.75, 1.5, 0.75, 0.0, 0.75]);
        // The first sample is only clipped (nothing precedes it), from either side.
        assert_eq!(
            project(&[-7.0, -7.0], -1.0, 2.0, 0.5).unwrap(),
            vec![-1.0, -1.0]
        );
        assert_eq!(project(&[7.0], -1.0, 2.0, 0.5).unwrap(), vec![2.0]);
        assert_eq!(project(&[], -1.0, 2.0, 0.5).unwrap(), Vec::<f64>::new());
    }

    #[test]
    fn the_limits_are_inclusive_so_equal_bounds_and_a_zero_step_are_accepted() {
        // lo == hi pins every sample; max_step = 0 holds the first sample.
        assert_eq!(
            project(&[3.0, -4.0], 0.5, 0.5, 1.0).unwrap(),
            vec![0.5, 0.5]
        );
        assert_eq!(
            project(&[0.25, 1.0, -1.0], -2.0, 2.0, 0.0).unwrap(),
            vec![0.25; 3]
        );
    }

    #[test]
    fn bad_limits_steps_and_commands_are_refused_naming_the_argument() {
        let name = |r: crate::error::Result<Vec<f64>>| {
            let e = r.unwrap_err().to_string();
            e[..e.find(':').unwrap_or(0)].to_string()
        };
        for (lo, hi) in [
            (2.0, 1.0),
            (f64::NEG_INFINITY, 1.0),
            (0.0, f64::INFINITY),
            (f64::NAN, 1.0),
            (0.0, f64::NAN),
        ] {
            assert_eq!(
                name(project(&[0.0], lo, hi, 1.0)),
                "position_min",
                "{lo} {hi}"
            );
        }
        for step in [-0.1, f64::INFINITY, f64::NAN] {
            assert_eq!(name(project(&[0.0], -1.0, 1.0, step)), "max_step", "{step}");
        }
        for bad in [f64::NAN, f64::INFINITY] {
            assert_eq!(name(project(&[0.0, bad], -1.0, 1.0, 1.0)), "u");
        }
    }
}
