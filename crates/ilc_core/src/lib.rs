//! # ilc_core
//!
//! The pure-Rust numerical core of ilcrot: Denavit-Hartenberg kinematics of the IRISS
//! remote-centre-of-motion robot and its Jacobians, the kinematic ILC update over a grid of roll
//! angles and insertion depths, and the dynamic ILC (FIR identification from a step response,
//! phase-only inversion, zero-phase Q filter, the servo simulation it is tested on, the
//! projection onto actuator limits) and the path error of a tip trajectory.
//!
//! Units: millimetres and radians throughout. Signals keep time on the last axis.
//! This crate knows nothing of Python; `crates/ilcrot_py` binds it.
#![warn(missing_docs)]

pub mod error;

pub use error::IlcError;

// --- kinematics: serial chains, DH, Jacobians, the IRISS model ----------------------------
pub mod batch;
pub mod chain;
pub mod dh;
pub mod iriss;
pub mod jacobian;
pub mod roll;
pub mod rotation;

pub use chain::{rigid_from_row_major, Chain, JointKind, Link};
pub use dh::{DhConvention, DhLink};
pub use iriss::{IrissErrors, IRISS_HOME, IRISS_TIP_DISTANCE_MM};
pub use jacobian::{JacobianMethod, Step};

// --- kinematic ILC: update, DLS, learned Jacobian, grid and interpolation ----------------
pub mod broyden;
pub mod dls;
pub mod grid;
pub mod interp;
pub mod kinematic_ilc;
pub mod row_fit;
pub mod trust_region;

pub use kinematic_ilc::TipModel;

// --- identification: the error model from the scans, optimal design, table uncertainty ---
pub mod identify;

// --- dynamic ILC: FIR identification, filters, updates, certificate ---------------------
pub mod butterworth;
pub mod certificate;
pub mod dynamic_ilc;
pub mod fir;
pub mod norm_optimal;
pub mod phase_only;
pub mod saturation;
pub mod servo;
pub mod zero_phase;

// --- measures of an executed trajectory ----------------------------------------------------
pub mod path;
