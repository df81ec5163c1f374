//! Behaviour of the kinematic ILC update, the DLS inverse, the learned Jacobian and the
//! convergence condition.

use ilc_core::broyden::{
    contraction, fit_jacobian_correction, update_grid_corrected, SecantCorrected, SecantPair,
};
use ilc_core::dls::{dls_inverse, spectral_norm, DlsOptions};
use ilc_core::error::Result;
use ilc_core::kinematic_ilc::{central_jacobian3, update_grid, update_point, UpdateOptions};
use ilc_core::{Chain, IlcError, IrissErrors, JacobianMethod, Step, TipModel, IRISS_HOME};
use nalgebra::{Matrix3, Vector3, Vector4};
use proptest::prelude::*;

/// FK(q) = A·q₁..₃ + b: a plant on which one exact step must be exact.
struct Linear {
    a: Matrix3<f64>,
    b: Vector3<f64>,
}
impl TipModel for Linear {
    fn tip(&self, q: &Vector4<f64>) -> Result<Vector3<f64>> {
        Ok(self.a * q.xyz() + self.b)
    }
    fn analytic_jacobian3(&self, _q: &Vector4<f64>) -> Result<Matrix3<f64>> {
        Ok(self.a)
    }
}

/// A remote-centre-of-motion arm: yaw q1, pitch q2, insertion q3 along the tool, and a tool
/// tip offset `e` (mm) that rolls with q4 (the paper's orbiting tip).
struct Rcm {
    e: f64,
}
impl TipModel for Rcm {
    fn tip(&self, q: &Vector4<f64>) -> Result<Vector3<f64>> {
        let (s1, c1) = q[0].sin_cos();
        let (s2, c2) = q[1].sin_cos();
        let (s4, c4) = q[3].sin_cos();
        // tool frame: z along the needle, x/y across it
        let z = Vector3::new(c1 * s2, s1 * s2, -c2);
        let x = Vector3::new(c1 * c2, s1 * c2, s2);
        let y = z.cross(&x);
        Ok(z * q[2] + (x * c4 + y * s4) * self.e)
    }
    fn analytic_jacobian3(&self, q: &Vector4<f64>) -> Result<Matrix3<f64>> {
        central_jacobian3(self, q, &Step::Uniform(1e-7))
    }
}

fn linear_model() -> Linear {
    Linear {
        a: Matrix3::new(12.0, 0.5, 0.1, -0.3, 11.0, 0.2, 0.4, -0.6, 1.0),
        b: Vector3::new(1.0, -2.0, 0.5),
    }
}

#[test]
fn one_update_with_exact_jacobian_and_unit_gain_removes_a_linear_error() {
    let plant = linear_model();
    let q = Vector4::new(0.05, -0.1, 8.0, 1.2);
    let r_star = plant.tip(&q).unwrap() + Vector3::new(0.4, -0.25, 0.3);
    let e = r_star - plant.tip(&q).unwrap();
    for (method, inner) in [
        (JacobianMethod::Analytic, 1),
        (JacobianMethod::Central(Step::Auto), 1),
        (JacobianMethod::Central(Step::Auto), 50),
    ] {
        let opts = UpdateOptions {
            method: method.clone(),
            max_inner_iterations: inner,
            ..UpdateOptions::default()
        };
        let up = update_point(&plant, &q, &e, &opts).unwrap();
        let after = r_star - plant.tip(&up.q).unwrap();
        assert!(after.norm() < 1e-9, "{method:?}: residual {}", after.norm());
        assert_eq!(up.q[3], q[3], "roll must not be touched");
    }
}

#[test]
fn inner_loop_solves_the_nominal_model_exactly_where_one_linear_step_does_not() {
    let model = Rcm { e: 0.4 };
    let q = Vector4::new(0.2, 0.3, 10.0, 0.7);
    let e = Vector3::new(0.8, -0.5, 0.3);
    let target = model.tip(&q).unwrap() + e;
    let full = update_point(&model, &q, &e, &UpdateOptions::default()).unwrap();
    assert!(full.converged && full.inner_iterations > 1);
    assert!((model.tip(&full.q).unwrap() - target).norm() < 1e-9);
    let one = UpdateOptions {
        max_inner_iterations: 1,
        ..UpdateOptions::default()
    };
    let lin = update_point(&model, &q, &e, &one).unwrap();
    let lin_res = (model.tip(&lin.q).unwrap() - target).norm();
    assert!(lin_res > 1e-6 && lin_res < 0.5 * e.norm(), "{lin_res}");
    // the first step is the paper's δq = α J⁻¹ e
    assert!((lin.dq - lin.gain * e).norm() < 1e-12);
}

#[test]
fn learning_gain_scales_the_commanded_correction() {
    let plant = linear_model();
    let q = Vector4::new(0.0, 0.1, 5.0, 0.0);
    let e = Vector3::new(0.1, 0.2, -0.1);
    let opts = UpdateOptions {
        learning_gain: 0.5,
        ..UpdateOptions::default()
    };
    let up = update_point(&plant, &q, &e, &opts).unwrap();
    let moved = plant.tip(&up.q).unwrap() - plant.tip(&q).unwrap();
    assert!((moved - e * 0.5).norm() < 1e-9);
}

#[test]
fn analytic_jacobian_is_refused_by_a_model_without_one() {
    struct NoJac;
    impl TipModel for NoJac {
        fn tip(&self, q: &Vector4<f64>) -> Result<Vector3<f64>> {
            Ok(q.xyz())
        }
    }
    let err = NoJac
        .jacobian3(&Vector4::zeros(), &JacobianMethod::Analytic)
        .unwrap_err();
    assert!(matches!(err, IlcError::Unsupported { .. }));
    assert!(err.to_string().contains("central"));
}

#[test]
fn bad_options_and_inputs_name_the_argument() {
    let m = linear_model();
    let q = Vector4::new(0.0, 0.0, 1.0, 0.0);
    let e = Vector3::new(0.1, 0.0, 0.0);
    let cases: [(UpdateOptions, &str); 4] = [
        (
            UpdateOptions {
                learning_gain: 0.0,
                ..Default::default()
            },
            "learning_gain",
        ),
        (
            UpdateOptions {
                learning_gain: f64::NAN,
                ..Default::default()
            },
            "learning_gain",
        ),
        (
            UpdateOptions {
                tolerance_mm: -1.0,
                ..Default::default()
            },
            "tolerance_mm",
        ),
        (
            UpdateOptions {
                max_inner_iterations: 0,
                ..Default::default()
            },
            "max_inner_iterations",
        ),
    ];
    for (opts, name) in cases {
        let msg = update_point(&m, &q, &e, &opts).unwrap_err().to_string();
        assert!(msg.starts_with(name), "{msg}");
    }
    let msg = update_point(
        &m,
        &q,
        &Vector3::new(f64::NAN, 0.0, 0.0),
        &Default::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(msg.starts_with("error_mm"), "{msg}");
    let msg = update_grid(&m, &[q, q], &[e], &Default::default())
        .unwrap_err()
        .to_string();
    assert!(msg.starts_with("error_mm"), "{msg}");
    let msg = central_jacobian3(&m, &q, &Step::Uniform(0.0))
        .unwrap_err()
        .to_string();
    assert!(msg.starts_with("step"), "{msg}");
}

#[test]
fn dls_damps_a_singular_jacobian_and_reports_its_condition() {
    // The tip at the remote centre: yaw and pitch do not move it.
    let model = Rcm { e: 0.0 };
    let q = Vector4::new(0.1, 0.2, 0.0, 0.0);
    let j = model
        .jacobian3(&q, &JacobianMethod::Central(Step::Auto))
        .unwrap();
    let inv = dls_inverse(&j, &DlsOptions::default()).unwrap();
    assert!(inv.condition > 1e6, "condition {}", inv.condition);
    assert!(inv.damping > 0.0);
    assert!(inv.inverse.iter().all(|v| v.is_finite()));
    let up = update_point(
        &model,
        &q,
        &Vector3::new(0.1, 0.0, 0.0),
        &Default::default(),
    )
    .unwrap();
    // the damped correction for this 0.1 mm error is 5.56 (achieved, damping 0.01); an undamped
    // or wrongly damped inverse would give an infinite or a vanishing one
    assert!(
        up.dq.norm() > 1.8 && up.dq.norm() < 17.0,
        "bounded correction {}",
        up.dq.norm()
    );
    assert!(up.condition > 1e6);
    let exact = DlsOptions {
        max_damping: 0.0,
        ..DlsOptions::default()
    };
    let singular = Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0);
    assert!(matches!(
        dls_inverse(&singular, &exact),
        Err(IlcError::Numerical { .. })
    ));
}

#[test]
fn learned_correction_recovers_a_jacobian_error_and_then_one_update_is_exact() {
    let nominal = linear_model();
    let delta_true = Matrix3::new(3.6, -1.0, 0.05, 0.8, -3.3, 0.02, 0.5, 0.7, 0.3);
    let plant = Linear {
        a: nominal.a + delta_true,
        b: nominal.b,
    };
    let scale = Vector3::new(12.0, 11.0, 1.0);
    let dqs = [
        Vector3::new(0.01, 0.0, 0.0),
        Vector3::new(0.0, 0.02, 0.1),
        Vector3::new(-0.01, 0.01, 0.3),
        Vector3::new(0.005, -0.02, -0.2),
    ];
    let pairs: Vec<SecantPair> = dqs
        .iter()
        .map(|dq| SecantPair {
            dq: *dq,
            residual_mm: (plant.a - nominal.a) * dq,
        })
        .collect();
    let delta = fit_jacobian_correction(&pairs, &[1.0; 4], &scale, 1e-12, 0.0).unwrap();
    assert!((delta - delta_true).norm() < 1e-6, "{delta}");
    let q = Vector4::new(0.02, 0.03, 4.0, 0.3);
    let e = Vector3::new(0.3, -0.2, 0.1);
    let corrected = SecantCorrected {
        base: &nominal,
        anchor: q,
        delta,
    };
    let up = update_point(&corrected, &q, &e, &Default::default()).unwrap();
    let moved = plant.tip(&up.q).unwrap() - plant.tip(&q).unwrap();
    assert!((moved - e).norm() < 1e-6);
    // convergence condition: nominal gain on the true plant vs the learned gain
    let rho_nominal = {
        let g = dls_inverse(&nominal.a, &Default::default())
            .unwrap()
            .inverse;
        contraction(&plant.a, &g).unwrap()
    };
    assert!(rho_nominal > 0.2);
    assert!(contraction(&plant.a, &up.gain).unwrap() < 1e-6);
}

#[test]
fn unexcited_directions_keep_the_nominal_jacobian() {
    let pairs = [SecantPair {
        dq: Vector3::new(0.01, 0.0, 0.0),
        residual_mm: Vector3::new(0.02, 0.0, 0.0),
    }];
    let d =
        fit_jacobian_correction(&pairs, &[1.0], &Vector3::new(10.0, 10.0, 1.0), 1e-9, 0.0).unwrap();
    assert!((d[(0, 0)] - 2.0).abs() < 1e-6);
    assert!(d.column(1).norm() < 1e-12 && d.column(2).norm() < 1e-12);
    let bad = fit_jacobian_correction(&pairs, &[1.0, 2.0], &Vector3::repeat(1.0), 1e-9, 0.0);
    assert!(bad.unwrap_err().to_string().starts_with("weights"));
    let bad = fit_jacobian_correction(&pairs, &[1.0], &Vector3::repeat(1.0), 0.0, 0.0);
    assert!(bad
        .unwrap_err()
        .to_string()
        .starts_with("regularization_mm2"));
}

#[test]
fn a_gain_beyond_two_breaks_the_convergence_condition_even_on_an_exact_model() {
    let m = linear_model();
    for (alpha, ok) in [
        (0.5, true),
        (1.0, true),
        (1.9, true),
        (2.0, false),
        (2.5, false),
    ] {
        let up = update_point(
            &m,
            &Vector4::zeros(),
            &Vector3::new(0.1, 0.1, 0.1),
            &UpdateOptions {
                learning_gain: alpha,
                ..Default::default()
            },
        )
        .unwrap();
        let rho = contraction(&m.a, &up.gain).unwrap();
        assert!((rho - (1.0f64 - alpha).abs()).abs() < 1e-9);
        assert_eq!(rho < 1.0, ok, "alpha {alpha}: rho {rho}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, rng_seed: proptest::test_runner::RngSeed::Fixed(4), ..ProptestConfig::default() })]

    #[test]
    fn inner_loop_reaches_the_commanded_nominal_tip(
        q1 in -0.5f64..0.5, q2 in 0.1f64..0.8, q3 in 3.0f64..20.0, q4 in -3.0f64..3.0,
        ex in -1.0f64..1.0, ey in -1.0f64..1.0, ez in -1.0f64..1.0, alpha in 0.2f64..1.0,
    ) {
        let model = Rcm { e: 0.3 };
        let q = Vector4::new(q1, q2, q3, q4);
        let e = Vector3::new(ex, ey, ez);
        let opts = UpdateOptions { learning_gain: alpha, ..Default::default() };
        let up = update_point(&model, &q, &e, &opts).unwrap();
        let target = model.tip(&q).unwrap() + e * alpha;
        prop_assert!(up.converged);
        prop_assert!((model.tip(&up.q).unwrap() - target).norm() < 1e-8);
        prop_assert!(up.condition.is_finite() && up.condition >= 1.0);
    }

    #[test]
    fn dls_is_the_exact_inverse_when_well_conditioned(
        v in proptest::collection::vec(-5.0f64..5.0, 9),
    ) {
        let j = Matrix3::from_row_slice(&v) + Matrix3::identity() * 12.0;
        let inv = dls_inverse(&j, &DlsOptions::default()).unwrap();
        prop_assume!(inv.condition < 1e3);
        prop_assert_eq!(inv.damping, 0.0);
        prop_assert!((inv.inverse * j - Matrix3::identity()).norm() < 1e-10);
    }
}

#[test]
fn the_iriss_chain_is_a_tip_model_whose_jacobians_agree() {
    let chain = Chain::iriss(20.0).unwrap();
    let q = Vector4::from_row_slice(&IRISS_HOME) + Vector4::new(0.01, -0.02, 0.5, 1.0);
    let a = chain.jacobian3(&q, &JacobianMethod::Analytic).unwrap();
    let c = central_jacobian3(&chain, &q, &Step::Auto).unwrap();
    let via_chain = chain
        .jacobian3(&q, &JacobianMethod::Central(Step::Auto))
        .unwrap();
    assert!((a - c).norm() < 1e-8 && (a - via_chain).norm() < 1e-8);
}

#[test]
fn iterating_on_the_nominal_iriss_removes_the_true_robots_roll_orbit() {
    // The paper's loop with an exact measurement: the true robot's tip at each roll is driven
    // back to its tip at roll 0, with the nominal chain as the learning model.
    let nominal = Chain::iriss(20.0).unwrap();
    let truth = Chain::iriss_true(20.0, &IrissErrors::DEFAULT).unwrap();
    let home = Vector4::from_row_slice(&IRISS_HOME);
    let r_star = TipModel::tip(&truth, &home).unwrap();
    let mut worst_start: f64 = 0.0;
    let mut worst_end: f64 = 0.0;
    for k in 1..=20 {
        let mut q = home;
        q[3] += (10.0 * k as f64).to_radians();
        worst_start = worst_start.max((r_star - TipModel::tip(&truth, &q).unwrap()).norm());
        for _ in 0..4 {
            let e = r_star - TipModel::tip(&truth, &q).unwrap();
            q = update_point(&nominal, &q, &e, &UpdateOptions::default())
                .unwrap()
                .q;
        }
        worst_end = worst_end.max((r_star - TipModel::tip(&truth, &q).unwrap()).norm());
    }
    assert!(worst_start > 0.7, "orbit {worst_start} mm");
    assert!(worst_end < 1e-6, "after 4 updates {worst_end} mm");
}

#[test]
fn a_corrected_grid_update_runs_each_point_on_its_own_secant_model() {
    let m = Rcm { e: 0.5 };
    let q = [
        Vector4::new(0.1, 0.3, 20.0, 0.0),
        Vector4::new(-0.2, 0.4, 21.0, 1.0),
    ];
    let e = [
        Vector3::new(0.05, -0.02, 0.1),
        Vector3::new(-0.03, 0.04, 0.0),
    ];
    let delta = [
        Matrix3::new(0.5, 0.0, 0.1, 0.0, -0.4, 0.0, 0.0, 0.2, 0.01),
        Matrix3::zeros(),
    ];
    let opts = UpdateOptions::default();
    let grid = update_grid_corrected(&m, &q, &e, Some(&delta), &opts).unwrap();
    for i in 0..2 {
        let local = SecantCorrected {
            base: &m,
            anchor: q[i],
            delta: delta[i],
        };
        let one = update_point(&local, &q[i], &e[i], &opts).unwrap();
        assert_eq!(grid[i].q, one.q);
        assert_eq!(grid[i].gain, one.gain);
    }
    // without corrections it is the nominal grid update, bit for bit
    let plain = update_grid_corrected(&m, &q, &e, None, &opts).unwrap();
    let nominal = update_grid(&m, &q, &e, &opts).unwrap();
    assert_eq!(plain[1].q, nominal[1].q);
    let msg = update_grid_corrected(&m, &q, &e, Some(&delta[..1]), &opts)
        .unwrap_err()
        .to_string();
    assert!(msg.starts_with("correction"), "{msg}");
}

/// A rotation about a unit axis (Rodrigues), to build Jacobians with known singular vectors.
fn turn(axis: [f64; 3], angle: f64) -> Matrix3<f64> {
    *nalgebra::Rotation3::from_axis_angle(
        &nalgebra::Unit::new_normalize(Vector3::from(axis)),
        angle,
    )
    .matrix()
}

#[test]
fn dls_inverse_is_the_damped_pseudo_inverse_of_the_singular_values() {
    // J = U diag(3, 1, 1e-6) Vᵀ: condition 3e6 above the limit 1e4, so ε = 3e-4 and
    // λ = λ_max √(1 − (1e-6/3e-4)²); J⁺_λ = V diag(σ/(σ² + λ²)) Uᵀ
    let u = turn([1.0, 2.0, -0.5], 0.7);
    let v = turn([-0.3, 0.4, 1.0], 1.9);
    let s = [3.0, 1.0, 1e-6];
    // the singular values listed out of order: the result must not depend on it
    let j = u
        * Matrix3::from_diagonal(&Vector3::new(s[1], s[2], s[0]))
        * Matrix3::from_columns(&[v.column(1), v.column(2), v.column(0)]).transpose();
    let u = Matrix3::from_columns(&[u.column(2), u.column(0), u.column(1)]);
    let v = Matrix3::from_columns(&[v.column(0), v.column(1), v.column(2)]);
    let opts = DlsOptions {
        condition_limit: 1e4,
        max_damping: 0.02,
    };
    let inv = dls_inverse(&j, &opts).unwrap();
    let lam = 0.02 * (1.0 - (1e-6 / 3e-4_f64).powi(2)).sqrt();
    assert!((inv.damping - lam).abs() < 1e-15, "damping {}", inv.damping);
    assert!(
        (inv.condition - 3e6).abs() < 1e-3,
        "condition {}",
        inv.condition
    );
    for (k, want) in s.iter().enumerate() {
        assert!(
            (inv.singular_values[k] - want).abs() < 1e-12,
            "{}",
            inv.singular_values
        );
    }
    let gains = Vector3::from_fn(|k, _| s[k] / (s[k] * s[k] + lam * lam));
    let want = v * Matrix3::from_diagonal(&gains) * u.transpose();
    // achieved 2.0e-13 relative (the SVD rounding of the singular vectors)
    let rel = (inv.inverse - want).norm() / want.norm();
    assert!(
        rel < 6e-13,
        "relative error {rel}\n{}\n{}",
        inv.inverse,
        want
    );
}

#[test]
fn an_exactly_singular_jacobian_gets_the_full_damping() {
    let j = Matrix3::new(2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0);
    let opts = DlsOptions {
        condition_limit: 100.0,
        max_damping: 0.1,
    };
    let inv = dls_inverse(&j, &opts).unwrap();
    assert_eq!(inv.condition, f64::INFINITY);
    assert_eq!(inv.damping, 0.1);
    assert_eq!(inv.singular_values, Vector3::new(2.0, 1.0, 0.0));
    let want = Matrix3::new(2.0 / 4.01, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0 / 1.01);
    assert!((inv.inverse - want).norm() < 1e-15, "{}", inv.inverse);
    // the zero matrix: every direction lost, nothing to damp against (ε = 0): an error
    assert!(matches!(
        dls_inverse(&Matrix3::zeros(), &opts),
        Err(IlcError::Numerical { .. })
    ));
}

#[test]
fn below_the_condition_limit_the_inverse_is_exact_and_undamped() {
    // condition exactly 100 at a limit of 100: not above it, no damping
    let j = Matrix3::new(0.0, 5.0, 0.0, -0.05, 0.0, 0.0, 0.0, 0.0, 1.0);
    for limit in [100.0, 1e4] {
        let opts = DlsOptions {
            condition_limit: limit,
            max_damping: 0.5,
        };
        let inv = dls_inverse(&j, &opts).unwrap();
        assert_eq!(inv.damping, 0.0, "limit {limit}");
        assert!((inv.condition - 100.0).abs() < 1e-12);
        assert!((inv.inverse * j - Matrix3::identity()).norm() < 1e-14);
    }
    // just above the limit, a little damping
    let opts = DlsOptions {
        condition_limit: 99.0,
        max_damping: 0.5,
    };
    let inv = dls_inverse(&j, &opts).unwrap();
    let want = 0.5 * (1.0 - (0.05 / (5.0 / 99.0_f64)).powi(2)).sqrt();
    assert!(
        (inv.damping - want).abs() < 1e-15 && inv.damping > 0.0,
        "{}",
        inv.damping
    );
}

#[test]
fn dls_options_are_checked_by_name() {
    assert!(DlsOptions::default().validate().is_ok());
    let edge = DlsOptions {
        condition_limit: 1.0,
        max_damping: 0.0,
    };
    assert!(edge.validate().is_ok(), "1 and 0 are allowed");
    let j = Matrix3::identity();
    for bad in [0.999, 0.0, -1.0, f64::NAN, f64::INFINITY] {
        let o = DlsOptions {
            condition_limit: bad,
            ..DlsOptions::default()
        };
        let e = dls_inverse(&j, &o).unwrap_err();
        assert!(
            matches!(
                e,
                IlcError::Value {
                    name: "condition_limit",
                    ..
                }
            ),
            "{e}"
        );
        assert!(o.validate().is_err());
    }
    for bad in [-1e-9, f64::NAN, f64::INFINITY] {
        let o = DlsOptions {
            max_damping: bad,
            ..DlsOptions::default()
        };
        let e = dls_inverse(&j, &o).unwrap_err();
        assert!(
            matches!(
                e,
                IlcError::Value {
                    name: "damping",
                    ..
                }
            ),
            "{e}"
        );
    }
    let mut nan = Matrix3::identity();
    nan[(1, 2)] = f64::NAN;
    let e = dls_inverse(&nan, &DlsOptions::default()).unwrap_err();
    assert!(
        matches!(
            e,
            IlcError::Value {
                name: "jacobian",
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn the_spectral_norm_is_the_largest_singular_value() {
    let u = turn([1.0, 0.0, 1.0], 0.4);
    let v = turn([0.0, 1.0, 1.0], -1.1);
    let a = u * Matrix3::from_diagonal(&Vector3::new(0.5, 7.0, 2.0)) * v.transpose();
    assert!((spectral_norm(&a).unwrap() - 7.0).abs() < 1e-13);
    assert_eq!(spectral_norm(&Matrix3::zeros()).unwrap(), 0.0);
    assert!((spectral_norm(&(-Matrix3::identity() * 0.3)).unwrap() - 0.3).abs() < 1e-15);
    let mut bad = Matrix3::identity();
    bad[(0, 0)] = f64::INFINITY;
    let e = spectral_norm(&bad).unwrap_err();
    assert!(matches!(e, IlcError::Value { name: "matrix", .. }), "{e}");
}

#[test]
fn a_secant_corrected_model_adds_the_linear_correction_about_its_anchor() {
    let base = linear_model();
    let delta = Matrix3::new(0.3, -0.2, 0.05, 0.1, 0.4, -0.02, -0.6, 0.25, 0.7);
    let anchor = Vector4::new(0.2, -0.1, 3.0, 0.5);
    let m = SecantCorrected {
        base: &base,
        anchor,
        delta,
    };
    let q = Vector4::new(0.05, 0.3, 4.5, -1.0);
    let d = Vector3::new(0.05 - 0.2, 0.3 + 0.1, 4.5 - 3.0);
    let want = base.a * q.xyz() + base.b + delta * d;
    assert!((m.tip(&q).unwrap() - want).norm() < 1e-14);
    assert!((m.tip(&anchor).unwrap() - base.tip(&anchor).unwrap()).norm() < 1e-14);
    assert_eq!(
        m.jacobian3(&q, &JacobianMethod::Analytic).unwrap(),
        base.a + delta
    );
    assert_eq!(m.analytic_jacobian3(&q).unwrap(), base.a + delta);
    let c = m
        .jacobian3(&q, &JacobianMethod::Central(Step::Uniform(0.1)))
        .unwrap();
    // a linear model: the central difference is exact up to rounding (achieved 6.6e-15)
    assert!((c - (base.a + delta)).norm() < 2e-14, "{c}");
}

#[test]
fn one_secant_pair_gives_the_closed_form_ridge_update() {
    // B = μI + w(q̃q̃ᵀ + cI) has q̃ as an eigenvector, so Δ = w ρ (S q̃)ᵀ / (μ + w c + w |q̃|²)
    let dq = Vector3::new(0.02, -0.01, 0.3);
    let rho = Vector3::new(0.05, -0.03, 0.01);
    let scale = Vector3::new(12.0, 9.0, 1.5);
    let (w, mu, c) = (2.5, 0.01, 0.003);
    let d = fit_jacobian_correction(
        &[SecantPair {
            dq,
            residual_mm: rho,
        }],
        &[w],
        &scale,
        mu,
        c,
    )
    .unwrap();
    let qs = dq.component_mul(&scale);
    let want =
        rho * qs.component_mul(&scale).transpose() * (w / (mu + w * c + w * qs.norm_squared()));
    // achieved 2.0e-15 (rounding)
    assert!((d - want).norm() < 6e-15, "{d}\n{want}");
}

/// The multi-secant problem solved independently: per row of Δ̃ the stacked least-squares
/// system [√w_p q̃_pᵀ; √(μ + c Σw) I] d = [√w_p ρ_p; 0], by SVD.
fn ridge_reference(
    pairs: &[SecantPair],
    weights: &[f64],
    scale: &Vector3<f64>,
    mu: f64,
    c: f64,
) -> Matrix3<f64> {
    let n = pairs.len();
    let wsum: f64 = weights.iter().sum();
    let mut a = nalgebra::DMatrix::zeros(n + 3, 3);
    for (p, (pair, w)) in pairs.iter().zip(weights).enumerate() {
        let qs = pair.dq.component_mul(scale);
        for k in 0..3 {
            a[(p, k)] = w.sqrt() * qs[k];
        }
    }
    for k in 0..3 {
        a[(n + k, k)] = (mu + c * wsum).sqrt();
    }
    let svd = a.svd(true, true);
    let mut out = Matrix3::zeros();
    for row in 0..3 {
        let mut b = nalgebra::DVector::zeros(n + 3);
        for (p, (pair, w)) in pairs.iter().zip(weights).enumerate() {
            b[p] = w.sqrt() * pair.residual_mm[row];
        }
        let d = svd.solve(&b, 1e-14).unwrap();
        for k in 0..3 {
            out[(row, k)] = d[k] * scale[k];
        }
    }
    out
}

fn some_pairs() -> Vec<SecantPair> {
    (0..5)
        .map(|k| {
            let t = k as f64;
            SecantPair {
                dq: Vector3::new(
                    0.01 * (t + 1.0).sin(),
                    0.02 * (2.0 * t).cos(),
                    0.3 * (t - 2.0),
                ),
                residual_mm: Vector3::new(0.03 * t.cos(), -0.02 * (t + 0.5).sin(), 0.01 * t),
            }
        })
        .collect()
}

#[test]
fn weighted_secant_pairs_solve_the_regularised_least_squares_problem() {
    let pairs = some_pairs();
    let weights = [1.0, 0.5, 2.0, 0.0, 0.25];
    let scale = Vector3::new(10.0, 14.0, 1.2);
    let d = fit_jacobian_correction(&pairs, &weights, &scale, 1e-3, 2e-4).unwrap();
    let want = ridge_reference(&pairs, &weights, &scale, 1e-3, 2e-4);
    // achieved 4.7e-15 relative
    assert!((d - want).norm() < 1.5e-14 * want.norm(), "{d}\n{want}");
    // a pair of weight 0 counts for nothing, whatever it holds
    let mut other = pairs.clone();
    other[3].residual_mm = Vector3::new(5.0, -7.0, 1e3);
    let d2 = fit_jacobian_correction(&other, &weights, &scale, 1e-3, 2e-4).unwrap();
    assert_eq!(d, d2);
    // the excitation floor shrinks the correction
    let floored = fit_jacobian_correction(&pairs, &weights, &scale, 1e-3, 0.5).unwrap();
    assert!(
        floored.norm() < 0.5 * d.norm(),
        "{} vs {}",
        floored.norm(),
        d.norm()
    );
}

#[test]
fn per_point_fits_use_their_own_row_of_weights() {
    let pairs = some_pairs();
    let scale = Vector3::new(10.0, 14.0, 1.2);
    let rows = [
        [1.0, 0.0, 0.0, 2.0, 0.5],
        [0.0, 1.0, 1.0, 0.0, 0.0],
        [0.3, 0.3, 0.3, 0.3, 3.0],
    ];
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    let all =
        ilc_core::broyden::fit_jacobian_corrections(3, &pairs, &flat, &scale, 1e-3, 1e-4).unwrap();
    assert_eq!(all.len(), 3);
    for (g, row) in rows.iter().enumerate() {
        let one = fit_jacobian_correction(&pairs, row, &scale, 1e-3, 1e-4).unwrap();
        assert_eq!(all[g], one, "point {g}");
    }
    assert_ne!(all[0], all[1]);
    let e = ilc_core::broyden::fit_jacobian_corrections(3, &pairs, &flat[1..], &scale, 1e-3, 0.0)
        .unwrap_err();
    assert!(
        matches!(
            e,
            IlcError::Shape {
                name: "weights",
                ..
            }
        ),
        "{e}"
    );
    let none =
        ilc_core::broyden::fit_jacobian_corrections(0, &pairs, &[], &scale, 1e-3, 0.0).unwrap();
    assert!(none.is_empty());
}

#[test]
fn secant_fit_arguments_are_checked_by_name() {
    let pairs = some_pairs();
    let w = [1.0; 5];
    let s = Vector3::new(10.0, 10.0, 1.0);
    let name = |r: Result<Matrix3<f64>>| match r {
        Err(IlcError::Value { name, .. }) => name,
        other => panic!("expected a value error, got {other:?}"),
    };
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert_eq!(
            name(fit_jacobian_correction(&pairs, &w, &s, bad, 0.0)),
            "regularization_mm2"
        );
    }
    for bad in [-1e-9, f64::NAN, f64::INFINITY] {
        assert_eq!(
            name(fit_jacobian_correction(&pairs, &w, &s, 1e-3, bad)),
            "excitation_floor_mm2"
        );
    }
    for k in 0..3 {
        for bad in [0.0, -2.0, f64::NAN, f64::INFINITY] {
            let mut sb = s;
            sb[k] = bad;
            assert_eq!(
                name(fit_jacobian_correction(&pairs, &w, &sb, 1e-3, 0.0)),
                "scale"
            );
        }
    }
    for bad in [-0.5, f64::NAN, f64::INFINITY] {
        let mut wb = w;
        wb[2] = bad;
        assert_eq!(
            name(fit_jacobian_correction(&pairs, &wb, &s, 1e-3, 0.0)),
            "weights"
        );
    }
    // a non-finite pair is an error even at weight 0
    for field in 0..2 {
        let mut pb = pairs.clone();
        if field == 0 {
            pb[1].dq[2] = f64::NAN;
        } else {
            pb[1].residual_mm[0] = f64::INFINITY;
        }
        let mut wz = w;
        wz[1] = 0.0;
        assert_eq!(
            name(fit_jacobian_correction(&pb, &wz, &s, 1e-3, 0.0)),
            "pairs"
        );
    }
    // the smallest valid arguments are accepted; no pairs gives no correction
    assert!(fit_jacobian_correction(&pairs, &[0.0; 5], &s, 1e-300, 0.0).is_ok());
    assert_eq!(
        fit_jacobian_correction(&[], &[], &s, 1.0, 0.0).unwrap(),
        Matrix3::zeros()
    );
}

#[test]
fn the_contraction_is_the_spectral_norm_of_the_error_map() {
    // J* = 2I, L = 0.25 I: e_{k+1} = 0.5 e_k
    let c = contraction(&(Matrix3::identity() * 2.0), &(Matrix3::identity() * 0.25)).unwrap();
    assert!((c - 0.5).abs() < 1e-15);
    // a map that leaves one direction alone and overshoots another
    let j = Matrix3::from_diagonal(&Vector3::new(1.0, 3.0, 1.0));
    let c = contraction(&j, &Matrix3::identity()).unwrap();
    assert!((c - 2.0).abs() < 1e-14, "{c}");
    let mut bad = Matrix3::identity();
    bad[(2, 1)] = f64::NAN;
    assert!(contraction(&bad, &Matrix3::identity()).is_err());
}

#[test]
fn a_corrected_grid_update_checks_the_error_rows_and_the_options() {
    let m = linear_model();
    let q = [Vector4::new(0.0, 0.1, 2.0, 0.0); 2];
    let e = [Vector3::new(0.1, 0.0, 0.0); 2];
    let delta = [Matrix3::zeros(); 2];
    let msg = update_grid_corrected(&m, &q, &e[..1], Some(&delta), &Default::default())
        .unwrap_err()
        .to_string();
    assert!(msg.starts_with("error_mm"), "{msg}");
    let bad = UpdateOptions {
        tolerance_mm: 0.0,
        ..Default::default()
    };
    let msg = update_grid_corrected(&m, &q, &e, Some(&delta), &bad)
        .unwrap_err()
        .to_string();
    assert!(msg.starts_with("tolerance_mm"), "{msg}");
    let up = update_grid_corrected(&m, &q, &e, Some(&delta), &Default::default()).unwrap();
    assert_eq!(up.len(), 2);
    let plain = update_grid(&m, &q, &e, &Default::default()).unwrap();
    assert!((up[0].q - plain[0].q).norm() < 1e-15);
}

/// FK(q) = (q1³, q2 + q1, q3 − q2²): Newton with full steps overshoots from a small q1.
struct Cube;
impl TipModel for Cube {
    fn tip(&self, q: &Vector4<f64>) -> Result<Vector3<f64>> {
        Ok(Vector3::new(q[0].powi(3), q[1] + q[0], q[2] - q[1] * q[1]))
    }
    fn analytic_jacobian3(&self, q: &Vector4<f64>) -> Result<Matrix3<f64>> {
        Ok(Matrix3::new(
            3.0 * q[0] * q[0],
            0.0,
            0.0,
            1.0,
            1.0,
            0.0,
            0.0,
            -2.0 * q[1],
            1.0,
        ))
    }
}

#[test]
fn the_inner_loop_halves_steps_that_overshoot_and_converges_quadratically() {
    // from q1 = 0.1 the full Newton step to q1³ = 1 lands at q1 ≈ 33: halving keeps it monotone
    let q = Vector4::new(0.1, 0.2, 1.0, 0.4);
    let target = Vector3::new(1.0, 1.5, 2.0);
    let e = target - Cube.tip(&q).unwrap();
    let opts = UpdateOptions {
        method: JacobianMethod::Analytic,
        ..Default::default()
    };
    let up = update_point(&Cube, &q, &e, &opts).unwrap();
    assert!(up.converged, "residual {}", up.residual_mm);
    assert!(up.residual_mm <= 1e-9);
    assert!((Cube.tip(&up.q).unwrap() - target).norm() <= 1e-9);
    assert!((up.q[0] - 1.0).abs() < 1e-9 && (up.q[1] - 0.5).abs() < 1e-9);
    assert_eq!(up.q[3], 0.4);
    assert_eq!(
        up.dq,
        Vector3::new(up.q[0] - 0.1, up.q[1] - 0.2, up.q[2] - 1.0)
    );
    // Newton's count from here (achieved 5: halved steps, then quadratic convergence); a
    // stale Jacobian or no halving needs far more or never gets there
    assert!(
        up.inner_iterations >= 3 && up.inner_iterations <= 7,
        "{} inner iterations",
        up.inner_iterations
    );
    // the gain is α J⁻¹ at the start, its condition reported there
    let j0 = Cube.analytic_jacobian3(&q).unwrap();
    assert!((up.gain * j0 - Matrix3::identity()).norm() < 1e-12);
    let s = j0.singular_values();
    let cond = s.max() / s.min();
    assert!(
        (up.condition - cond).abs() < 1e-9 * cond,
        "{} vs {cond}",
        up.condition
    );
    assert_eq!(up.damping, 0.0);
}

#[test]
fn a_capped_inner_loop_reports_that_it_did_not_converge() {
    let q = Vector4::new(0.1, 0.2, 1.0, 0.4);
    let e = Vector3::new(1.0, 1.5, 2.0) - Cube.tip(&q).unwrap();
    let opts = UpdateOptions {
        method: JacobianMethod::Analytic,
        max_inner_iterations: 3,
        learning_gain: 0.5,
        ..Default::default()
    };
    let up = update_point(&Cube, &q, &e, &opts).unwrap();
    assert!(!up.converged);
    assert_eq!(up.inner_iterations, 3);
    let target = Cube.tip(&q).unwrap() + e * 0.5;
    let res = (Cube.tip(&up.q).unwrap() - target).norm();
    assert!(
        (up.residual_mm - res).abs() < 1e-15,
        "{} vs {res}",
        up.residual_mm
    );
    assert!(res > 1e-3 && res < e.norm() * 0.5);
    let j0 = Cube.analytic_jacobian3(&q).unwrap();
    assert!((up.gain * j0 - Matrix3::identity() * 0.5).norm() < 1e-12);
    // an error already within the tolerance takes no step at all
    let none = update_point(&Cube, &q, &Vector3::new(1e-10, 0.0, 0.0), &opts).unwrap();
    assert_eq!((none.inner_iterations, none.converged), (0, true));
    assert_eq!(none.q, q);
    // achieved 1.7e-20 (rounding of r0 + α·e − r0)
    assert!((none.residual_mm - 0.5e-10).abs() < 5e-20);
}

#[test]
fn a_damped_inner_loop_reports_the_damping_it_used() {
    // the tip at the remote centre: condition beyond the limit, the damping is reported
    let model = Rcm { e: 0.0 };
    let q = Vector4::new(0.1, 0.2, 0.0, 0.0);
    let opts = UpdateOptions {
        method: JacobianMethod::Central(Step::Uniform(1e-6)),
        max_inner_iterations: 1,
        ..Default::default()
    };
    let up = update_point(&model, &q, &Vector3::new(0.0, 0.0, -0.1), &opts).unwrap();
    let j = central_jacobian3(&model, &q, &Step::Uniform(1e-6)).unwrap();
    let inv = dls_inverse(&j, &DlsOptions::default()).unwrap();
    assert!(inv.damping > 0.0);
    assert_eq!(up.damping, inv.damping);
    assert_eq!(up.condition, inv.condition);
}

#[test]
fn every_update_option_is_checked_by_name() {
    assert!(UpdateOptions::default().validate().is_ok());
    let name = |o: UpdateOptions| match o.validate() {
        Err(IlcError::Value { name, .. }) => name,
        other => panic!("expected a value error, got {other:?}"),
    };
    for bad in [0.0, -0.5, f64::NAN, f64::INFINITY] {
        assert_eq!(
            name(UpdateOptions {
                learning_gain: bad,
                ..Default::default()
            }),
            "learning_gain"
        );
    }
    for bad in [0.0, -1e-9, f64::NAN, f64::INFINITY] {
        assert_eq!(
            name(UpdateOptions {
                tolerance_mm: bad,
                ..Default::default()
            }),
            "tolerance_mm"
        );
    }
    assert_eq!(
        name(UpdateOptions {
            dls: DlsOptions {
                condition_limit: 0.5,
                max_damping: 0.01
            },
            ..Default::default()
        }),
        "condition_limit"
    );
    let one = UpdateOptions {
        max_inner_iterations: 1,
        learning_gain: 1e-12,
        tolerance_mm: 1e-300,
        ..Default::default()
    };
    assert!(one.validate().is_ok());
    let q = Vector4::new(0.0, f64::NAN, 1.0, 0.0);
    let msg = update_point(&linear_model(), &q, &Vector3::zeros(), &Default::default())
        .unwrap_err()
        .to_string();
    assert!(msg.starts_with('q'), "{msg}");
    let msg = update_grid(
        &linear_model(),
        &[Vector4::zeros()],
        &[Vector3::zeros()],
        &UpdateOptions {
            learning_gain: -1.0,
            ..Default::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(msg.starts_with("learning_gain"), "{msg}");
}

/// FK(q) = (q1², q1 q2, q3² + q2): central differences are exact on quadratics.
struct Quadratic;
impl TipModel for Quadratic {
    fn tip(&self, q: &Vector4<f64>) -> Result<Vector3<f64>> {
        Ok(Vector3::new(q[0] * q[0], q[0] * q[1], q[2] * q[2] + q[1]))
    }
}

#[test]
fn central_differences_follow_the_chosen_step() {
    let q = Vector4::new(0.7, -1.3, 2.5, 0.1);
    let exact = Matrix3::new(1.4, 0.0, 0.0, -1.3, 0.7, 0.0, 0.0, 1.0, 5.0);
    for step in [
        Step::Uniform(0.25),
        Step::PerJoint(vec![0.5, 0.125, 1.0]),
        Step::PerJoint(vec![0.5, 0.125, 1.0, 7.0]),
        Step::Auto,
    ] {
        let j = central_jacobian3(&Quadratic, &q, &step).unwrap();
        // exact up to rounding: achieved 4.6e-12 for Auto's ~1e-5 steps, 2.2e-16 for the others
        let tol = if step == Step::Auto { 1.5e-11 } else { 1e-15 };
        assert!((j - exact).norm() < tol, "{step:?}: {j}");
        let via_trait = Quadratic
            .jacobian3(&q, &JacobianMethod::Central(step.clone()))
            .unwrap();
        assert_eq!(j, via_trait);
    }
    // a cubic shows the step: (f(q+h) − f(q−h)) / 2h = 3q² + h² for f = q³
    let j = central_jacobian3(&Cube, &q, &Step::PerJoint(vec![0.5, 0.1, 0.1])).unwrap();
    assert!(
        (j[(0, 0)] - (3.0 * 0.49 + 0.25)).abs() < 1e-14,
        "{}",
        j[(0, 0)]
    );
    let e = central_jacobian3(&Quadratic, &q, &Step::PerJoint(vec![0.1, 0.1])).unwrap_err();
    assert!(matches!(e, IlcError::Shape { name: "step", .. }), "{e}");
    for bad in [0.0, -0.1, f64::NAN, f64::INFINITY] {
        let e =
            central_jacobian3(&Quadratic, &q, &Step::PerJoint(vec![0.1, 0.1, bad])).unwrap_err();
        assert!(matches!(e, IlcError::Value { name: "step", .. }), "{e}");
    }
}

#[test]
fn a_reference_to_a_model_is_the_same_model() {
    let m = linear_model();
    let r = &m;
    let q = Vector4::new(0.1, -0.2, 3.0, 0.4);
    assert_eq!(TipModel::tip(&r, &q).unwrap(), m.tip(&q).unwrap());
    assert_eq!(TipModel::analytic_jacobian3(&r, &q).unwrap(), m.a);
    assert_eq!(
        TipModel::jacobian3(&r, &q, &JacobianMethod::Analytic).unwrap(),
        m.a
    );
    let c = central_jacobian3(&r, &q, &Step::Uniform(0.5)).unwrap();
    assert!((c - m.a).norm() < 1e-13);
    let up = update_point(&r, &q, &Vector3::new(0.1, 0.0, -0.1), &Default::default()).unwrap();
    let direct = update_point(&m, &q, &Vector3::new(0.1, 0.0, -0.1), &Default::default()).unwrap();
    assert_eq!(up, direct);
}

/// FK(q) = ((q1 − c)³, q2, q3): at q1 = c the central difference is h² exactly (no rounding
/// of a large value), so it shows the step that was taken.
struct ShiftedCube(f64);
impl TipModel for ShiftedCube {
    fn tip(&self, q: &Vector4<f64>) -> Result<Vector3<f64>> {
        Ok(Vector3::new((q[0] - self.0).powi(3), q[1], q[2]))
    }
}

#[test]
fn the_automatic_step_is_the_cube_root_of_epsilon_times_the_joint_value_beyond_one() {
    let cbrt_eps = f64::EPSILON.cbrt();
    for (q1, h) in [
        (4.0, cbrt_eps * 4.0),
        (-8.0, cbrt_eps * 8.0),
        (0.5, cbrt_eps),
    ] {
        let q = Vector4::new(q1, 0.0, 0.0, 0.0);
        let j = central_jacobian3(&ShiftedCube(q1), &q, &Step::Auto).unwrap();
        // achieved 1e-16 relative: the difference quotient of ±h³ is h²
        assert!(
            (j[(0, 0)] - h * h).abs() < 1e-9 * h * h,
            "q1 {q1}: {} vs {}",
            j[(0, 0)],
            h * h
        );
    }
}
