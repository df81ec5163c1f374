//! The tip's excursion when one revolute joint rolls: the paper's "tooltip oscillations reach
//! approximately 850 µm during 180° rotations" ("Problem Statement").
//!
//! Everything after joint `j` is rigid, so when `q_j` rolls by `r` (others held) the tip moves
//! on a circle about joint `j`'s axis, of radius `ρ` = distance from the tip to that axis line,
//! through the angle `s_j·r`. The displacement from the start is the chord `2ρ·|sin(s_j r / 2)|`,
//! so the peak over `r ∈ [0, R]` is exact and closed-form:
//!
//! ```text
//! peak(R) = 2ρ                    if |s_j|·R ≥ π
//!         = 2ρ · sin(|s_j|·R / 2)  otherwise
//! ```
//!
//! Seen by an OCT the circle appears as the paper's ellipse (its projection). A perfectly
//! coaxial needle has `ρ = 0`.
//!
//! ```
//! use ilc_core::{Chain, IrissErrors, IRISS_HOME};
//! let truth = Chain::iriss_true(20.0, &IrissErrors::DEFAULT).unwrap();
//! let peak_um = 1e3 * truth.roll_excursion(&IRISS_HOME, 3, std::f64::consts::PI).unwrap();
//! assert!((peak_um - 850.0).abs() < 1.0);
//! assert!(Chain::iriss(20.0).unwrap().roll_excursion(&IRISS_HOME, 3, 3.0).unwrap() < 1e-12);
//! ```

use nalgebra::Vector3;

use crate::chain::{Chain, JointKind};
use crate::error::{IlcError, Result};

impl Chain {
    /// Distance (mm) from the tip to the axis of revolute joint `joint` at `q`: the radius of
    /// the circle the tip describes when that joint rolls.
    pub fn roll_radius(&self, q: &[f64], joint: usize) -> Result<f64> {
        self.check_q(q)?;
        self.check_roll_joint(joint)?;
        let rho = self.roll_radius_unchecked(q, joint);
        crate::batch::check_finite_out(&[rho], 1)?;
        Ok(rho)
    }

    /// Peak tip displacement (mm) over a roll of joint `joint` by `r ∈ [0, range_rad]` from
    /// `q`: `max_r |tip(q + r e_j) − tip(q)|` (closed form in the module docs).
    pub fn roll_excursion(&self, q: &[f64], joint: usize, range_rad: f64) -> Result<f64> {
        if !(range_rad.is_finite() && range_rad >= 0.0) {
            return Err(IlcError::Value {
                name: "range_rad",
                reason: format!("expected a finite, non-negative roll range, got {range_rad}"),
            });
        }
        let rho = self.roll_radius(q, joint)?;
        let swept = (self.links[joint].scale.abs() * range_rad).min(std::f64::consts::PI);
        let peak = 2.0 * rho * (0.5 * swept).sin();
        crate::batch::check_finite_out(&[peak], 1)?;
        Ok(peak)
    }

    /// Checks that `joint` names a revolute joint of this chain.
    pub fn check_roll_joint(&self, joint: usize) -> Result<()> {
        match self.links.get(joint) {
            Some(l) if l.kind == JointKind::Revolute => Ok(()),
            Some(_) => Err(IlcError::Value {
                name: "joint",
                reason: format!("joint {joint} is prismatic; a roll needs a revolute joint"),
            }),
            None => Err(IlcError::Value {
                name: "joint",
                reason: format!(
                    "expected a joint index below {}, got {joint}",
                    self.n_joints()
                ),
            }),
        }
    }

    pub(crate) fn roll_radius_unchecked(&self, q: &[f64], joint: usize) -> f64 {
        let mut axis = (Vector3::zeros(), Vector3::z());
        let pose = self.pose_unchecked(q, None, |i, frame| {
            if i == joint {
                axis = (
                    frame.translation.vector,
                    frame.rotation.matrix().column(2).into(),
                );
            }
        });
        let (p, z) = axis;
        let d = pose.translation.vector - p;
        (d - z * z.dot(&d)).norm()
    }
}
