//! A general serial chain: the forward kinematics every robot model here reduces to.
//!
//! ```text
//! T(q) = base · Π_i ( A_i · M_i(s_i·q_i + o_i) · B_i ) · tool
//! ```
//!
//! `M_i` is `Rz` for a revolute joint (radians) and `Tz` for a prismatic one (millimetres);
//! `A_i`, `B_i` are fixed rigid transforms, `s_i` a joint scale (1 nominally) and `o_i` a joint
//! zero offset (0 nominally). Standard and modified (Craig) Denavit-Hartenberg chains are special
//! cases (see [`crate::dh`]); the "true" IRISS of [`crate::iriss`] uses the general form to
//! model axes that miss the remote centre of motion.
//!
//! Joint `i` moves about (or along) the `z` axis of the frame `F_i = base·…·A_i`, which is also
//! the `z` axis after `M_i`: the Jacobian of [`crate::jacobian`] reads its axes there.

use nalgebra::{IsometryMatrix3, Matrix3, Rotation3, Vector3};

use crate::error::{IlcError, Result};

/// What a joint does to its frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum JointKind {
    /// Rotation `Rz(s·q + o)` about the joint frame's `z` axis, `q` in radians.
    Revolute,
    /// Translation `Tz(s·q + o)` along the joint frame's `z` axis, `q` in millimetres.
    Prismatic,
}

impl JointKind {
    /// One-letter code used by the Python side: `"R"` or `"P"`.
    pub fn code(self) -> &'static str {
        match self {
            JointKind::Revolute => "R",
            JointKind::Prismatic => "P",
        }
    }
}

/// One link of a [`Chain`]: `A · M(s·q + o) · B`.
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// Fixed transform before the joint motion (`A_i`); its `z` axis is the joint axis.
    pub before: IsometryMatrix3<f64>,
    /// Fixed transform after the joint motion (`B_i`).
    pub after: IsometryMatrix3<f64>,
    /// Joint scale `s_i` (dimensionless, 1 for a perfectly calibrated joint).
    pub scale: f64,
    /// Joint zero offset `o_i` (rad for revolute, mm for prismatic), added after scaling.
    pub offset: f64,
}

impl Link {
    /// A nominal link (`s = 1`, `o = 0`).
    pub fn new(kind: JointKind, before: IsometryMatrix3<f64>, after: IsometryMatrix3<f64>) -> Self {
        Link {
            kind,
            before,
            after,
            scale: 1.0,
            offset: 0.0,
        }
    }
}

/// A serial chain of revolute and prismatic joints with base and tool transforms (mm, rad).
///
/// The fixed parts between joints are folded once, at construction, into `n + 1` transforms
/// `C_0 = base·A_1`, `C_i = B_i·A_{i+1}`, `C_n = B_n·tool`, so one pose costs `n + 1` rigid
/// products and `n` cheap joint motions, with no allocation.
///
/// ```
/// use ilc_core::{Chain, DhConvention, DhLink, JacobianMethod};
/// use nalgebra::IsometryMatrix3;
///
/// // A planar two-link arm (standard DH), links of 100 mm and 50 mm.
/// let links = [DhLink::revolute(0.0, 0.0, 100.0, 0.0), DhLink::revolute(0.0, 0.0, 50.0, 0.0)];
/// let arm = Chain::from_dh(&links, DhConvention::Standard, IsometryMatrix3::identity(),
///                          IsometryMatrix3::identity()).unwrap();
/// let tip = arm.tip(&[0.0, std::f64::consts::FRAC_PI_2]).unwrap();
/// assert!((tip - nalgebra::Vector3::new(100.0, 50.0, 0.0)).norm() < 1e-12);
/// let j = arm.jacobian(&[0.0, 0.0], &JacobianMethod::Analytic).unwrap();
/// assert!((j[(1, 0)] - 150.0).abs() < 1e-12); // d tip_y / d q1 = total reach
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
    pub(crate) links: Vec<Link>,
    pub(crate) base: IsometryMatrix3<f64>,
    pub(crate) tool: IsometryMatrix3<f64>,
    /// `C_0 .. C_n` as described on the type.
    pub(crate) fixed: Vec<IsometryMatrix3<f64>>,
}

impl Chain {
    /// Builds a chain from its links and base and tool transforms.
    ///
    /// Fails if there is no link, or if a scale or offset is not finite or a scale is zero
    /// (a zero scale would freeze the joint and make every Jacobian singular).
    pub fn new(
        links: Vec<Link>,
        base: IsometryMatrix3<f64>,
        tool: IsometryMatrix3<f64>,
    ) -> Result<Self> {
        if links.is_empty() {
            return Err(IlcError::Shape {
                name: "links",
                expected: "at least one link".into(),
                got: "none".into(),
            });
        }
        for (i, l) in links.iter().enumerate() {
            if !l.scale.is_finite() || l.scale == 0.0 || !l.offset.is_finite() {
                return Err(IlcError::Value {
                    name: "links",
                    reason: format!(
                        "link {i}: scale must be finite and non-zero and offset finite, got \
                         scale {} and offset {}",
                        l.scale, l.offset
                    ),
                });
            }
            check_isometry("links", &l.before)?;
            check_isometry("links", &l.after)?;
        }
        check_isometry("base", &base)?;
        check_isometry("tool", &tool)?;
        let mut fixed = Vec::with_capacity(links.len() + 1);
        let mut prev = base;
        for l in &links {
            fixed.push(prev * l.before);
            prev = l.after;
        }
        fixed.push(prev * tool);
        Ok(Chain {
            links,
            base,
            tool,
            fixed,
        })
    }

    /// Number of joints `n`.
    pub fn n_joints(&self) -> usize {
        self.links.len()
    }

    /// The links, in order from the base.
    pub fn links(&self) -> &[Link] {
        &self.links
    }

    /// The base transform (robot base frame → first link).
    pub fn base(&self) -> &IsometryMatrix3<f64> {
        &self.base
    }

    /// The tool transform (last link → tool frame; the tool frame origin is the tip).
    pub fn tool(&self) -> &IsometryMatrix3<f64> {
        &self.tool
    }

    /// The kind of each joint, in order.
    pub fn joint_kinds(&self) -> impl Iterator<Item = JointKind> + '_ {
        self.links.iter().map(|l| l.kind)
    }

    /// Checks that `q` holds `n` finite joint values.
    pub fn check_q(&self, q: &[f64]) -> Result<()> {
        if q.len() != self.n_joints() {
            return Err(IlcError::Shape {
                name: "q",
                expected: format!("{} joint values", self.n_joints()),
                got: format!("{}", q.len()),
            });
        }
        if let Some(i) = q.iter().position(|v| !v.is_finite()) {
            return Err(IlcError::Value {
                name: "q",
                reason: format!("joint {i} is {}; joint values must be finite", q[i]),
            });
        }
        Ok(())
    }

    /// The tool pose `T(q)` in the base frame (mm, rad).
    pub fn pose(&self, q: &[f64]) -> Result<IsometryMatrix3<f64>> {
        self.check_q(q)?;
        let pose = self.pose_unchecked(q, None, |_, _| {});
        crate::batch::check_finite_out(pose.to_homogeneous().as_slice(), 16)?;
        Ok(pose)
    }

    /// The tip (tool frame origin) in the base frame, mm: `pose(q).translation`.
    pub fn tip(&self, q: &[f64]) -> Result<Vector3<f64>> {
        Ok(self.pose(q)?.translation.vector)
    }

    /// Forward kinematics without checks. `q` must have `n` entries. `replace`, if given,
    /// substitutes `value` for joint `index` (used by the central-difference Jacobian, so it
    /// needs no copy of `q`). `visit(i, F_i)` sees each joint frame before its motion.
    #[inline]
    pub(crate) fn pose_unchecked(
        &self,
        q: &[f64],
        replace: Option<(usize, f64)>,
        mut visit: impl FnMut(usize, &IsometryMatrix3<f64>),
    ) -> IsometryMatrix3<f64> {
        let mut frame = IsometryMatrix3::identity();
        for (i, ((link, fixed), &qi)) in self.links.iter().zip(&self.fixed).zip(q).enumerate() {
            frame = if i == 0 { *fixed } else { frame * fixed };
            visit(i, &frame);
            let qi = match replace {
                Some((j, v)) if j == i => v,
                _ => qi,
            };
            apply_joint(&mut frame, link.kind, link.scale * qi + link.offset);
        }
        if let Some(last) = self.fixed.last() {
            frame *= last;
        }
        frame
    }
}

/// `frame ← frame · Rz(x)` or `frame · Tz(x)`, without forming the 4x4.
#[inline(always)]
fn apply_joint(frame: &mut IsometryMatrix3<f64>, kind: JointKind, x: f64) {
    match kind {
        JointKind::Revolute => {
            let (s, c) = x.sin_cos();
            let m = frame.rotation.matrix();
            let c0 = m.column(0);
            let c1 = m.column(1);
            let new =
                Matrix3::from_columns(&[c0 * c + c1 * s, c1 * c - c0 * s, m.column(2).into()]);
            frame.rotation = Rotation3::from_matrix_unchecked(new);
        }
        JointKind::Prismatic => {
            let z: Vector3<f64> = frame.rotation.matrix().column(2).into();
            frame.translation.vector += z * x;
        }
    }
}

/// Rejects transforms whose rotation part is not orthonormal (to 1e-6) or not finite.
fn check_isometry(name: &'static str, t: &IsometryMatrix3<f64>) -> Result<()> {
    let r = t.rotation.matrix();
    let finite = r
        .iter()
        .chain(t.translation.vector.iter())
        .all(|v| v.is_finite());
    let err = (r.transpose() * r - Matrix3::identity()).amax();
    if !finite || err > 1e-6 || r.determinant() < 0.0 {
        return Err(IlcError::Value {
            name,
            reason: format!(
                "expected a rigid transform (finite, orthonormal rotation with determinant +1 to \
                 1e-6), got |RᵀR − I|max = {err:.3e}, det = {:.6}",
                r.determinant()
            ),
        });
    }
    Ok(())
}

/// A rigid transform from a 4 × 4 homogeneous matrix given row-major (16 values, numpy's
/// order). Fails unless the last row is `0 0 0 1` and the rotation is orthonormal (1e-6).
pub fn rigid_from_row_major(name: &'static str, m: &[f64]) -> Result<IsometryMatrix3<f64>> {
    let m: &[f64; 16] = m.try_into().map_err(|_| IlcError::Shape {
        name,
        expected: "a 4 x 4 homogeneous transform (16 values)".into(),
        got: format!("{} values", m.len()),
    })?;
    let last = [m[12], m[13], m[14], m[15]];
    if last != [0.0, 0.0, 0.0, 1.0] {
        return Err(IlcError::Value {
            name,
            reason: format!(
                "expected the last row of a rigid transform, [0, 0, 0, 1], got {last:?}"
            ),
        });
    }
    let r = Matrix3::new(m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]);
    let t = IsometryMatrix3::from_parts(
        nalgebra::Translation3::new(m[3], m[7], m[11]),
        Rotation3::from_matrix_unchecked(r),
    );
    check_isometry(name, &t)?;
    Ok(t)
}
