//! Identification of the robot's error model from the kinematic ILC's own scans, the optimal
//! design of those scans, and the uncertainty of the table the identified model predicts.
//!
//! The errors the kinematic ILC learns point by point are few and physical (joint offsets,
//! axes that miss the RCM, the q3 scale, the roll axis tilt, the needle's bend:
//! [`crate::IrissErrors`], 17 numbers, plus the OCT-robot registration's rigid error). Every
//! scan carries three equations about them, so a sparse, well-chosen set of scans pins them
//! down, and the model then predicts every grid point, and any point between them.
//!
//! * [`params`]: the parameters, their order, units and typical sizes;
//! * [`model`]: the measurement model and its Jacobian;
//! * [`loss`]: the Huber and Cauchy losses;
//! * [`solve`]: robust Levenberg-Marquardt with covariance and the
//!   singular values that tell what the scans cannot separate;
//! * [`design`]: greedy D-optimal or table-optimal choice of the next scans;
//! * [`uncertainty`]: the predicted table's error covariance.
//!
//! **What tip scans cannot see.** Everything after the roll joint is rigid, so the tip's
//! position in the roll frame is one vector: the q4 axis offset, the q4 axis tilt (times the
//! tip distance) and the tool's tip offset add up to its lateral part and only that sum is
//! identifiable; the q4 joint offset turns it (and is identifiable only with it); its axial
//! part is the q3 offset. The tool's tangent tilt moves no tip at all. With one insertion depth
//! the q3 scale is invisible. The singular values report these combinations; the prior keeps
//! them at the nominal model, and the table, which depends only on what is identifiable, is
//! predicted all the same.
//!
//! ```
//! use ilc_core::identify::{identify, ErrorModel, IdentifyOptions, Sample};
//! use ilc_core::{Chain, IrissErrors, IRISS_HOME};
//! use nalgebra::Vector4;
//! let truth = Chain::iriss_true(20.0, &IrissErrors::DEFAULT).unwrap();
//! let samples: Vec<Sample> = (0..40)
//!     .map(|k| {
//!         let q = Vector4::new(IRISS_HOME[0], IRISS_HOME[1], 0.05 * (k % 5) as f64, 0.09 * k as f64);
//!         Sample { q, tip_mm: truth.tip(q.as_slice()).unwrap(), time: 0.0 }
//!     })
//!     .collect();
//! let model = ErrorModel::new(20.0, false, false).unwrap();
//! let fit = identify(&model, &samples, &IdentifyOptions::default()).unwrap();
//! let worst = fit.residuals_mm.iter().map(|r| r.norm()).fold(0.0, f64::max);
//! assert!(worst < 1e-6); // the model contains the truth: it explains every scan
//! ```

mod covariance;
pub mod design;
pub mod loss;
pub mod model;
pub mod params;
pub mod solve;
#[cfg(test)]
mod tests;
pub mod uncertainty;

pub use design::{greedy_design, whitened_jacobians, Criterion, Design};
pub use loss::Loss;
pub use model::Sample;
pub use params::{ErrorModel, ParamInfo, Registration};
pub use solve::{identify, Identification, IdentifyOptions};
pub use uncertainty::{table_uncertainty, TableUncertainty};
