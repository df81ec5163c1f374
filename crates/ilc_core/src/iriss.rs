//! The IRISS robot ("Robotic System"): yaw `q1`, pitch `q2`, insertion `q3` (prismatic, mm) and
//! tool roll `q4`, all axes through the remote centre of motion (RCM), and the "true" robot
//! with the kinematic errors a calibration misses ("Problem Statement": calibration mismatch,
//! needle bending and tool misalignment make the tip orbit when the needle rolls).
//!
//! **Frames.** The base frame has its origin at the RCM and `z` pointing up, towards the OCT
//! objective: the OCT looks along `−z_base`, so depth is `−z_base`. `q1` turns about `z_base`;
//! `q2` about the yawed `y` axis; at `q2 = 0` the needle points straight down (`−z_base`),
//! and `q2 > 0` tilts it towards `−x` (for `q1 = 0`): the needle direction is
//! `(−cos q1 sin q2, −sin q1 sin q2, −cos q2)`. `q3` moves the tool along the needle axis and
//! `q4` rolls it about that axis. The tip sits `tip_distance_mm + q3` beyond the RCM.
//!
//! **Tool frame.** Its origin is the tip (`tip(q) == pose(q)` translation) and its **`z` axis is
//! the needle axis, pointing shaft → tip**: `pose(q)[:3, 2]` in Python.
//!
//! **Nominal chain** (modified DH, [`crate::dh`]): `(α, a, θ, d)` = `(0, 0, 0, 0)` R,
//! `(−π/2, 0, 0, 0)` R, `(−π/2, 0, 0, 0)` P, `(0, 0, 0, L)` R, tool = identity.
//!
//! **Home** [`IRISS_HOME`] = `(0, π/3, 0, 0)`: the needle is 60° from vertical, i.e. inclined
//! 30° below the OCT's en-face plane (elevation 30°, inside the 15-40° the OCT tests use), and
//! far from the yaw singularity of the vertical needle (`q2 = 0`, where `q1` does not move the
//! tip): the yaw column of the Jacobian has `L sin 60° = 0.87 L` of the pitch column's length.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_3};

use crate::chain::Chain;
use crate::dh::{rot_x, rot_y, trans, DhConvention, DhLink};
use crate::error::{IlcError, Result};
use nalgebra::IsometryMatrix3;

/// Home pose `(q1, q2, q3, q4)` = `(0 rad, π/3 rad, 0 mm, 0 rad)`; see the module docs.
pub const IRISS_HOME: [f64; 4] = [0.0, FRAC_PI_3, 0.0, 0.0];

/// Default distance (mm) from the RCM to the tip at `q3 = 0`: about the path from a pars plana
/// port to the posterior retina of a human eye (axial length ≈ 24 mm).
pub const IRISS_TIP_DISTANCE_MM: f64 = 20.0;

/// The kinematic errors of a real IRISS that its nominal model (even after DH calibration)
/// misses. Units: mm and rad. All zero (and `q3_scale` = 1) is the nominal robot, exactly.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IrissErrors {
    /// Joint zero offsets `o_i` of `q1..q4` (rad, rad, mm, rad): `M_i(s_i q_i + o_i)`.
    pub joint_offsets: [f64; 4],
    /// Where the yaw axis misses the RCM: its `(x, y)` displacement in the base frame, mm.
    pub q1_axis_offset_mm: [f64; 2],
    /// Where the pitch axis misses the RCM: its displacement perpendicular to itself, in the
    /// pitch joint frame's `(x, y)`, mm.
    pub q2_axis_offset_mm: [f64; 2],
    /// Scale of the insertion joint (dimensionless; 1 = perfect lead screw).
    pub q3_scale: f64,
    /// Offset of the tool axis from the roll (q4) axis at the roll stage, `(x, y)` mm.
    pub q4_axis_offset_mm: [f64; 2],
    /// Tilt of the tool axis relative to the roll axis, rotations about the roll frame's
    /// `x` then `y`, rad (pivot at the roll stage, q3 beyond the RCM).
    pub q4_axis_tilt_rad: [f64; 2],
    /// Eccentric tip of a bent tool: offset `e` perpendicular to the tool axis, tool `(x, y)`, mm.
    pub tool_tip_offset_mm: [f64; 2],
    /// Tilt `β` of the tip's tangent (the needle axis seen at the tip) about the tool `x` then
    /// `y` axes, rad. Moves no tip position; it turns the needle axis an OCT sees.
    pub tool_tilt_rad: [f64; 2],
}

impl IrissErrors {
    /// No error: the true robot built from this equals the nominal one.
    pub const ZERO: IrissErrors = IrissErrors {
        joint_offsets: [0.0; 4],
        q1_axis_offset_mm: [0.0; 2],
        q2_axis_offset_mm: [0.0; 2],
        q3_scale: 1.0,
        q4_axis_offset_mm: [0.0; 2],
        q4_axis_tilt_rad: [0.0; 2],
        tool_tip_offset_mm: [0.0; 2],
        tool_tilt_rad: [0.0; 2],
    };

    /// The default true robot: with the default tip distance its tip moves 850 µm (peak) over
    /// a 180° roll at [`IRISS_HOME`], as the paper measured. The roll radius (425 µm) comes
    /// mostly from a bent needle (e = 200 µm, tangent tilt β ≈ 2e/L as for a circular bend) and a
    /// 0.55° tool tilt in the roll collet (≈ 190 µm at 20 mm), plus 30 µm of collet offset; the
    /// RCM misses, joint offsets and lead-screw scale are typical assembly and homing errors
    /// that move the tip without changing the orbit. The orbit radius is a property of the
    /// tool on the roll stage (everything after q4 is rigid), so it is the same at every pose.
    pub const DEFAULT: IrissErrors = IrissErrors {
        joint_offsets: [1.5e-3, -2.5e-3, 0.03, 0.035],
        q1_axis_offset_mm: [0.03, -0.02],
        q2_axis_offset_mm: [-0.025, 0.04],
        q3_scale: 1.003,
        q4_axis_offset_mm: [0.03, -0.02],
        q4_axis_tilt_rad: [-0.002, 0.009_460_4],
        tool_tip_offset_mm: [0.20, 0.05],
        tool_tilt_rad: [-0.005, 0.02],
    };

    /// Checks that every value is finite and `q3_scale` is non-zero.
    pub fn check(&self) -> Result<()> {
        let all = self
            .joint_offsets
            .iter()
            .chain(&self.q1_axis_offset_mm)
            .chain(&self.q2_axis_offset_mm)
            .chain(std::iter::once(&self.q3_scale))
            .chain(&self.q4_axis_offset_mm)
            .chain(&self.q4_axis_tilt_rad)
            .chain(&self.tool_tip_offset_mm)
            .chain(&self.tool_tilt_rad);
        if all.clone().any(|v| !v.is_finite()) || self.q3_scale == 0.0 {
            return Err(IlcError::Value {
                name: "errors",
                reason: format!(
                    "every IRISS error must be finite and q3_scale non-zero, got {self:?}"
                ),
            });
        }
        Ok(())
    }
}

fn nominal_dh(tip_distance_mm: f64) -> [DhLink; 4] {
    [
        DhLink::revolute(0.0, 0.0, 0.0, 0.0),
        DhLink::revolute(0.0, 0.0, 0.0, -FRAC_PI_2),
        DhLink::prismatic(0.0, 0.0, 0.0, -FRAC_PI_2),
        DhLink::revolute(0.0, tip_distance_mm, 0.0, 0.0),
    ]
}

fn check_tip_distance(tip_distance_mm: f64) -> Result<()> {
    if !(tip_distance_mm.is_finite() && tip_distance_mm > 0.0) {
        return Err(IlcError::Value {
            name: "tip_distance_mm",
            reason: format!("expected a positive finite distance in mm, got {tip_distance_mm}"),
        });
    }
    Ok(())
}

impl Chain {
    /// The nominal IRISS (module docs) with the tip `tip_distance_mm` beyond the RCM at `q3 = 0`.
    ///
    /// ```
    /// use ilc_core::{Chain, IRISS_HOME};
    /// let robot = Chain::iriss(20.0).unwrap();
    /// let pose = robot.pose(&IRISS_HOME).unwrap();
    /// let needle = pose.rotation.matrix().column(2); // shaft -> tip
    /// assert!((needle.z + 0.5).abs() < 1e-12);       // 30 degrees below horizontal
    /// assert!((robot.tip(&IRISS_HOME).unwrap().norm() - 20.0).abs() < 1e-12);
    /// ```
    pub fn iriss(tip_distance_mm: f64) -> Result<Chain> {
        check_tip_distance(tip_distance_mm)?;
        Chain::from_dh(
            &nominal_dh(tip_distance_mm),
            DhConvention::Modified,
            IsometryMatrix3::identity(),
            IsometryMatrix3::identity(),
        )
    }

    /// The "true" IRISS: the nominal chain with `errors` in the general form of
    /// [`crate::chain`]. `IrissErrors::ZERO` gives the nominal chain exactly (same floating-point
    /// values: every error enters as an exact identity factor).
    pub fn iriss_true(tip_distance_mm: f64, errors: &IrissErrors) -> Result<Chain> {
        check_tip_distance(tip_distance_mm)?;
        errors.check()?;
        let e = errors;
        let mut links: Vec<_> = nominal_dh(tip_distance_mm)
            .iter()
            .map(|l| l.to_link(DhConvention::Modified))
            .collect();
        for (link, &o) in links.iter_mut().zip(&e.joint_offsets) {
            link.offset = o;
        }
        // An axis through d instead of the RCM: translate to d, rotate, translate back.
        let [dx, dy] = e.q1_axis_offset_mm;
        links[0].before = trans(dx, dy, 0.0) * links[0].before;
        links[0].after = trans(-dx, -dy, 0.0) * links[0].after;
        let [dx, dy] = e.q2_axis_offset_mm;
        links[1].before *= trans(dx, dy, 0.0);
        links[1].after = trans(-dx, -dy, 0.0) * links[1].after;
        links[2].scale = e.q3_scale;
        // The tool sits on the roll stage offset and tilted from the roll axis.
        let [ox, oy] = e.q4_axis_offset_mm;
        let [tx, ty] = e.q4_axis_tilt_rad;
        links[3].after = trans(ox, oy, 0.0) * rot_x(tx) * rot_y(ty) * links[3].after;
        let [ex, ey] = e.tool_tip_offset_mm;
        let [bx, by] = e.tool_tilt_rad;
        let tool = trans(ex, ey, 0.0) * rot_x(bx) * rot_y(by);
        Chain::new(links, IsometryMatrix3::identity(), tool)
    }
}
