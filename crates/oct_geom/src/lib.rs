//! # oct_geom
//!
//! The pure-Rust OCT geometry core of ilcrot: segmentation of a volume scan into a point cloud,
//! PCA, robust cylinder fitting on partial arcs, needle-tip extraction, rigid registration, and
//! the OCT forward model that renders needle volumes for the simulation (parry ray casting).
//!
//! Units: micrometres. Volumes are indexed (x, y, z) with z the depth; voxel (i, j, k) sits at
//! (i*dx, j*dy, k*dz) µm. This crate knows nothing of Python; `crates/ilcrot_py` binds it.
//!
//! ```
//! use oct_geom::{forward::{simulate, ScanModel}, needle::Needle, tip::{extract_tip, TipOptions}};
//! use oct_geom::volume::VolumeView;
//! let e = 25f64.to_radians();
//! let needle = Needle::cylinder([300.0, 250.0, 500.0], [e.cos(), 0.0, e.sin()], 100.0, 5000.0);
//! let model = ScanModel::new([64, 64, 256], [8.0, 8.0, 4.0], 1);
//! let vol = simulate(&needle, &model).unwrap();
//! let view = VolumeView::c_order(&vol, model.shape, model.voxel_um).unwrap();
//! let tip = extract_tip(&view, &TipOptions::default()).unwrap();
//! assert!((tip.tip_um[0] - 300.0).abs() < 10.0 && (tip.tip_um[2] - 500.0).abs() < 10.0);
//! ```
#![warn(missing_docs)]

mod apex;
pub mod artefacts;
pub mod beam;
pub mod body;
pub mod cylinder;
pub mod error;
pub mod forward;
pub mod grow;
pub mod needle;
pub mod params;
pub mod pca;
pub mod plausible;
pub mod register;
mod render;
pub mod segment;
pub mod speckle;
mod surface;
pub mod threshold;
pub mod tip;
pub mod tissue;
pub mod volume;

pub use artefacts::Artefacts;
pub use beam::Beam;
pub use cylinder::{fit_cylinder, Cylinder, FitOptions};
pub use error::OctError;
pub use forward::{simulate, ScanModel};
pub use needle::Needle;
pub use params::needle_in_volume;
pub use pca::{pca, Pca};
pub use register::{register, register_oct_to_robot, Rigid};
pub use tip::{extract_tip, TipOptions, TipResult};
pub use volume::{Samples, VolumeView};
