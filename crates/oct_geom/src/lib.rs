//! # oct_geom
//!
//! The pure-Rust OCT geometry core of ilcrot: segmentation of a volume scan into a point cloud,
//! PCA, robust cylinder fitting on partial arcs, needle-tip extraction, rigid registration, and
//! the OCT forward model that renders needle volumes for the simulation (parry ray casting).
//!
//! Units: micrometres. Volumes are indexed (x, y, z) with z the depth; voxel (i, j, k) sits at
//! (i*dx, j*dy, k*dz) µm. This crate knows nothing of Python; `crates/ilcrot_py` binds it.
#![warn(missing_docs)]

pub mod error;

pub use error::OctError;
