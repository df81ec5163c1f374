//! Denavit-Hartenberg parameters, in the standard and the modified (Craig) convention, and the
//! elementary transforms they are made of.
//!
//! | convention | link transform | revolute: joint enters as | prismatic: joint enters as |
//! |---|---|---|---|
//! | standard | `Rz(θ) Tz(d) Tx(a) Rx(α)` | `θ + q` | `d + q` |
//! | modified | `Rx(α) Tx(a) Rz(θ) Tz(d)` | `θ + q` | `d + q` |
//!
//! Each DH link maps onto a general [`Link`] `A · M(q) · B` of [`crate::chain`]:
//!
//! | | `A` | `M` | `B` |
//! |---|---|---|---|
//! | standard R | `Rz(θ)` | `Rz(q)` | `Tz(d) Tx(a) Rx(α)` |
//! | standard P | `Rz(θ) Tz(d)` | `Tz(q)` | `Tx(a) Rx(α)` |
//! | modified R | `Rx(α) Tx(a) Rz(θ)` | `Rz(q)` | `Tz(d)` |
//! | modified P | `Rx(α) Tx(a) Rz(θ) Tz(d)` | `Tz(q)` | `I` |
//!
//! (`Rz(θ)` commutes with `Rz(q)` and `Tz(d)` with `Tz(q)`, so these equal the table above.)

use nalgebra::{IsometryMatrix3, Rotation3, Translation3, Vector3};

use crate::chain::{Chain, JointKind, Link};
use crate::error::Result;

/// Which Denavit-Hartenberg convention a list of [`DhLink`]s follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DhConvention {
    /// Standard (distal) DH: `Rz(θ) Tz(d) Tx(a) Rx(α)`; joint `i` moves about `z_{i-1}`.
    Standard,
    /// Modified (proximal, Craig) DH: `Rx(α) Tx(a) Rz(θ) Tz(d)`; joint `i` moves about `z_i`.
    Modified,
}

/// One link's Denavit-Hartenberg parameters (mm, rad) and joint kind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DhLink {
    /// Revolute (`θ + q`) or prismatic (`d + q`).
    pub kind: JointKind,
    /// Joint angle θ, rad (the constant part for a revolute joint).
    pub theta: f64,
    /// Link offset d, mm (the constant part for a prismatic joint).
    pub d: f64,
    /// Link length a, mm.
    pub a: f64,
    /// Link twist α, rad.
    pub alpha: f64,
}

impl DhLink {
    /// A revolute link with constant θ (rad), d (mm), a (mm), α (rad).
    pub fn revolute(theta: f64, d: f64, a: f64, alpha: f64) -> Self {
        DhLink {
            kind: JointKind::Revolute,
            theta,
            d,
            a,
            alpha,
        }
    }

    /// A prismatic link with constant θ (rad), d (mm), a (mm), α (rad).
    pub fn prismatic(theta: f64, d: f64, a: f64, alpha: f64) -> Self {
        DhLink {
            kind: JointKind::Prismatic,
            theta,
            d,
            a,
            alpha,
        }
    }

    /// The general [`Link`] `A · M(q) · B` equal to this DH link (tables in the module docs).
    pub fn to_link(&self, convention: DhConvention) -> Link {
        let (rz, tz, tx, rx) = (
            rot_z(self.theta),
            trans(0.0, 0.0, self.d),
            trans(self.a, 0.0, 0.0),
            rot_x(self.alpha),
        );
        let (before, after) = match (convention, self.kind) {
            (DhConvention::Standard, JointKind::Revolute) => (rz, tz * tx * rx),
            (DhConvention::Standard, JointKind::Prismatic) => (rz * tz, tx * rx),
            (DhConvention::Modified, JointKind::Revolute) => (rx * tx * rz, tz),
            (DhConvention::Modified, JointKind::Prismatic) => {
                (rx * tx * rz * tz, IsometryMatrix3::identity())
            }
        };
        Link::new(self.kind, before, after)
    }
}

impl Chain {
    /// Builds a chain from Denavit-Hartenberg links, with a base transform (world → first
    /// link) and a tool transform (after the last link; the tool origin is the tip).
    ///
    /// Fails on an empty list, non-finite parameters, or base/tool transforms that are not
    /// rigid.
    pub fn from_dh(
        links: &[DhLink],
        convention: DhConvention,
        base: IsometryMatrix3<f64>,
        tool: IsometryMatrix3<f64>,
    ) -> Result<Self> {
        Chain::new(
            links.iter().map(|l| l.to_link(convention)).collect(),
            base,
            tool,
        )
    }
}

/// Rotation about `x` by `angle` rad.
pub fn rot_x(angle: f64) -> IsometryMatrix3<f64> {
    IsometryMatrix3::from_parts(
        Translation3::identity(),
        Rotation3::from_axis_angle(&Vector3::x_axis(), angle),
    )
}

/// Rotation about `y` by `angle` rad.
pub fn rot_y(angle: f64) -> IsometryMatrix3<f64> {
    IsometryMatrix3::from_parts(
        Translation3::identity(),
        Rotation3::from_axis_angle(&Vector3::y_axis(), angle),
    )
}

/// Rotation about `z` by `angle` rad.
pub fn rot_z(angle: f64) -> IsometryMatrix3<f64> {
    IsometryMatrix3::from_parts(
        Translation3::identity(),
        Rotation3::from_axis_angle(&Vector3::z_axis(), angle),
    )
}

/// Translation by `(x, y, z)` mm.
pub fn trans(x: f64, y: f64, z: f64) -> IsometryMatrix3<f64> {
    IsometryMatrix3::from_parts(Translation3::new(x, y, z), Rotation3::identity())
}
