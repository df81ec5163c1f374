//! Batched kinematics over `m` poses: `q` is `m × n` row-major, results are row-major too
//! (`m × 4 × 4` poses, `m × 3` tips, `m × 3 × n` Jacobians), the layout numpy uses.
//!
//! Inputs are checked once for the whole batch; the per-pose work allocates nothing. Batches of
//! at least [`PARALLEL_MIN_POSES`] poses are split over rayon's threads in chunks of
//! [`CHUNK_POSES`]; below that, thread hand-off costs more than it saves (one IRISS pose is a
//! fraction of a microsecond).
//!
//! ```
//! use ilc_core::{Chain, JacobianMethod, IRISS_HOME};
//! let robot = Chain::iriss(20.0).unwrap();
//! let q: Vec<f64> = [IRISS_HOME, [0.1, 0.9, 1.0, 2.0]].concat(); // m = 2 poses
//! let (mut tips, mut jac) = (vec![0.0; 2 * 3], vec![0.0; 2 * 3 * 4]);
//! robot.tips_jacobians_into(&q, &JacobianMethod::Analytic, Some(&mut tips), &mut jac).unwrap();
//! let single = robot.jacobian(&q[4..], &JacobianMethod::Analytic).unwrap();
//! assert_eq!(jac[12 + 4 + 2], single[(1, 2)]); // pose 1, row y, joint q3
//! ```

use nalgebra::Vector3;
use rayon::prelude::*;

use crate::chain::Chain;
use crate::error::{IlcError, Result};
use crate::jacobian::JacobianMethod;

/// Smallest batch that is split across threads.
pub const PARALLEL_MIN_POSES: usize = 4096;
/// Poses per parallel work item.
pub const CHUNK_POSES: usize = 1024;

impl Chain {
    /// Checks a row-major `m × n` batch of joint values and returns `m`.
    pub fn check_batch(&self, q: &[f64]) -> Result<usize> {
        let n = self.n_joints();
        if !q.len().is_multiple_of(n) {
            return Err(IlcError::Shape {
                name: "q",
                expected: format!("a multiple of {n} values (m poses × {n} joints)"),
                got: format!("{} values", q.len()),
            });
        }
        if let Some(k) = q.iter().position(|v| !v.is_finite()) {
            return Err(IlcError::Value {
                name: "q",
                reason: format!(
                    "pose {}, joint {} is {}; joint values must be finite",
                    k / n,
                    k % n,
                    q[k]
                ),
            });
        }
        Ok(q.len() / n)
    }

    /// Poses of a batch: `out` (len `16m`) receives each 4 × 4 homogeneous matrix row-major.
    pub fn poses_into(&self, q: &[f64], out: &mut [f64]) -> Result<()> {
        let m = self.check_batch(q)?;
        check_out("out", out.len(), 16 * m)?;
        self.for_each_pose(q, out, 16, |chain, qk, o| {
            let t = chain.pose_unchecked(qk, None, |_, _| {}).to_homogeneous();
            // nalgebra is column-major; numpy wants row-major.
            o.copy_from_slice(t.transpose().as_slice());
        });
        check_finite_out(out, 16)
    }

    /// Tips of a batch (mm): `out` (len `3m`) receives `x, y, z` per pose.
    pub fn tips_into(&self, q: &[f64], out: &mut [f64]) -> Result<()> {
        let m = self.check_batch(q)?;
        check_out("out", out.len(), 3 * m)?;
        self.for_each_pose(q, out, 3, |chain, qk, o| {
            let p = chain.pose_unchecked(qk, None, |_, _| {}).translation.vector;
            o.copy_from_slice(p.as_slice());
        });
        check_finite_out(out, 3)
    }

    /// Jacobians of a batch: `out` (len `3nm`) receives each 3 × n Jacobian row-major.
    pub fn jacobians_into(
        &self,
        q: &[f64],
        method: &JacobianMethod,
        out: &mut [f64],
    ) -> Result<()> {
        self.tips_jacobians_into(q, method, None, out)
    }

    /// Tips and Jacobians of a batch in one pass: `tips` (len `3m`, optional) and `jac`
    /// (len `3nm`, each 3 × n row-major).
    pub fn tips_jacobians_into(
        &self,
        q: &[f64],
        method: &JacobianMethod,
        tips: Option<&mut [f64]>,
        jac: &mut [f64],
    ) -> Result<()> {
        let n = self.n_joints();
        let m = self.check_batch(q)?;
        method.check(n)?;
        check_out("jac", jac.len(), 3 * n * m)?;
        let one = |qk: &[f64], t: Option<&mut [f64]>, j: &mut [f64]| {
            // Column-major scratch on the stack for the usual n ≤ 12, then transposed out.
            let mut col = [0.0; 36];
            let mut heap = Vec::new();
            let col: &mut [f64] = if n <= 12 {
                &mut col[..3 * n]
            } else {
                heap.resize(3 * n, 0.0);
                &mut heap
            };
            let p: Vector3<f64> = self.tip_jacobian_unchecked(qk, method, col);
            for (i, c) in col.chunks_exact(3).enumerate() {
                j[i] = c[0];
                j[n + i] = c[1];
                j[2 * n + i] = c[2];
            }
            if let Some(t) = t {
                t.copy_from_slice(p.as_slice());
            }
        };
        match tips {
            Some(tips) => {
                check_out("tips", tips.len(), 3 * m)?;
                if m >= PARALLEL_MIN_POSES {
                    q.par_chunks(CHUNK_POSES * n)
                        .zip(tips.par_chunks_mut(CHUNK_POSES * 3))
                        .zip(jac.par_chunks_mut(CHUNK_POSES * 3 * n))
                        .for_each(|((qc, tc), jc)| {
                            for ((qk, t), j) in qc
                                .chunks_exact(n)
                                .zip(tc.chunks_exact_mut(3))
                                .zip(jc.chunks_exact_mut(3 * n))
                            {
                                one(qk, Some(t), j);
                            }
                        });
                } else {
                    for ((qk, t), j) in q
                        .chunks_exact(n)
                        .zip(tips.chunks_exact_mut(3))
                        .zip(jac.chunks_exact_mut(3 * n))
                    {
                        one(qk, Some(t), j);
                    }
                }
                check_finite_out(tips, 3)?;
            }
            None => self.for_each_pose(q, jac, 3 * n, |_, qk, j| one(qk, None, j)),
        }
        check_finite_out(jac, 3 * n)
    }

    /// Runs `f(chain, q_k, out_k)` for every pose, in parallel for large batches.
    fn for_each_pose<F>(&self, q: &[f64], out: &mut [f64], per_pose: usize, f: F)
    where
        F: Fn(&Chain, &[f64], &mut [f64]) + Sync,
    {
        let n = self.n_joints();
        let m = q.len() / n;
        if m >= PARALLEL_MIN_POSES {
            q.par_chunks(CHUNK_POSES * n)
                .zip(out.par_chunks_mut(CHUNK_POSES * per_pose))
                .for_each(|(qc, oc)| {
                    for (qk, ok) in qc.chunks_exact(n).zip(oc.chunks_exact_mut(per_pose)) {
                        f(self, qk, ok);
                    }
                });
        } else {
            for (qk, ok) in q.chunks_exact(n).zip(out.chunks_exact_mut(per_pose)) {
                f(self, qk, ok);
            }
        }
    }
}

/// Fails if any result overflowed: finite joint values can still give an infinite tip (e.g.
/// two prismatic joints at 1e308 mm), and a non-finite pose must never reach a controller.
pub(crate) fn check_finite_out(out: &[f64], per_pose: usize) -> Result<()> {
    match out.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(k) => Err(IlcError::Value {
            name: "q",
            reason: format!(
                "pose {}: the result is {} (overflow); the joint values or link dimensions are \
                 too large for double precision, use mm and rad of a real robot",
                k / per_pose.max(1),
                out[k]
            ),
        }),
    }
}

fn check_out(name: &'static str, got: usize, expected: usize) -> Result<()> {
    if got != expected {
        return Err(IlcError::Shape {
            name,
            expected: format!("an output buffer of {expected} values"),
            got: format!("{got}"),
        });
    }
    Ok(())
}
