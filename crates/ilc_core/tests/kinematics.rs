//! Properties of the serial-chain kinematics over random robots and poses: the pose equals the
//! product of the link transforms written out independently from their definitions, the
//! analytic Jacobian equals the central difference, batching changes nothing, joint scale and
//! offset act as documented.

use ilc_core::{Chain, DhConvention, DhLink, IlcError, JacobianMethod, JointKind, Link, Step};
use nalgebra::{IsometryMatrix3, Matrix4, Rotation3, Translation3, Vector3};
use proptest::prelude::*;

const PI: f64 = std::f64::consts::PI;

/// Elementary homogeneous matrices written out from their definitions (not via the crate).
fn rz(t: f64) -> Matrix4<f64> {
    let (s, c) = t.sin_cos();
    Matrix4::new(c, -s, 0., 0., s, c, 0., 0., 0., 0., 1., 0., 0., 0., 0., 1.)
}
fn rx(t: f64) -> Matrix4<f64> {
    let (s, c) = t.sin_cos();
    Matrix4::new(1., 0., 0., 0., 0., c, -s, 0., 0., s, c, 0., 0., 0., 0., 1.)
}
fn tz(d: f64) -> Matrix4<f64> {
    let mut m = Matrix4::identity();
    m[(2, 3)] = d;
    m
}
fn tx(a: f64) -> Matrix4<f64> {
    let mut m = Matrix4::identity();
    m[(0, 3)] = a;
    m
}

/// The DH link matrix with the joint value substituted, straight from the convention's formula.
fn dh_matrix(l: &DhLink, conv: DhConvention, q: f64) -> Matrix4<f64> {
    let (theta, d) = match l.kind {
        JointKind::Revolute => (l.theta + q, l.d),
        JointKind::Prismatic => (l.theta, l.d + q),
    };
    match conv {
        DhConvention::Standard => rz(theta) * tz(d) * tx(l.a) * rx(l.alpha),
        DhConvention::Modified => rx(l.alpha) * tx(l.a) * rz(theta) * tz(d),
    }
}

fn isometry() -> impl Strategy<Value = IsometryMatrix3<f64>> {
    (
        prop::array::uniform3(-1.0..1.0f64),
        -PI..PI,
        prop::array::uniform3(-200.0..200.0f64),
    )
        .prop_filter("axis must not vanish", |(a, _, _)| {
            Vector3::from(*a).norm() > 1e-3
        })
        .prop_map(|(a, angle, t)| {
            let axis = nalgebra::Unit::new_normalize(Vector3::from(a));
            IsometryMatrix3::from_parts(
                Translation3::from(Vector3::from(t)),
                Rotation3::from_axis_angle(&axis, angle),
            )
        })
}

fn dh_link() -> impl Strategy<Value = DhLink> {
    (
        any::<bool>(),
        -PI..PI,
        -300.0..300.0f64,
        -300.0..300.0f64,
        -PI..PI,
    )
        .prop_map(|(revolute, theta, d, a, alpha)| {
            let kind = if revolute {
                JointKind::Revolute
            } else {
                JointKind::Prismatic
            };
            DhLink {
                kind,
                theta,
                d,
                a,
                alpha,
            }
        })
}

/// A random DH robot of 1-7 joints with base and tool, and a pose for it.
fn dh_robot() -> impl Strategy<
    Value = (
        Vec<DhLink>,
        DhConvention,
        IsometryMatrix3<f64>,
        IsometryMatrix3<f64>,
        Vec<f64>,
    ),
> {
    (
        prop::collection::vec(dh_link(), 1..8),
        any::<bool>(),
        isometry(),
        isometry(),
    )
        .prop_flat_map(|(links, modified, base, tool)| {
            let n = links.len();
            let conv = if modified {
                DhConvention::Modified
            } else {
                DhConvention::Standard
            };
            (
                Just(links),
                Just(conv),
                Just(base),
                Just(tool),
                prop::collection::vec(-3.0..3.0f64, n),
            )
        })
}

fn scale_of(links: &[DhLink], base: &IsometryMatrix3<f64>, tool: &IsometryMatrix3<f64>) -> f64 {
    1.0 + base.translation.vector.norm()
        + tool.translation.vector.norm()
        + links
            .iter()
            .map(|l| l.a.abs() + l.d.abs() + 3.0)
            .sum::<f64>()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, rng_seed: proptest::test_runner::RngSeed::Fixed(2), ..ProptestConfig::default() })]

    #[test]
    fn pose_equals_product_of_link_transforms((links, conv, base, tool, q) in dh_robot()) {
        let chain = Chain::from_dh(&links, conv, base, tool).unwrap();
        let mut expected = base.to_homogeneous();
        for (l, &qi) in links.iter().zip(&q) {
            expected *= dh_matrix(l, conv, qi);
        }
        expected *= tool.to_homogeneous();
        let got = chain.pose(&q).unwrap().to_homogeneous();
        let tol = 1e-12 * scale_of(&links, &base, &tool);
        prop_assert!((got - expected).amax() < tol, "pose differs by {:e}", (got - expected).amax());
        prop_assert_eq!(chain.tip(&q).unwrap(), chain.pose(&q).unwrap().translation.vector);
    }

    #[test]
    fn analytic_jacobian_equals_central_difference((links, conv, base, tool, q) in dh_robot()) {
        let chain = Chain::from_dh(&links, conv, base, tool).unwrap();
        let analytic = chain.jacobian(&q, &JacobianMethod::Analytic).unwrap();
        let central = chain.jacobian(&q, &JacobianMethod::Central(Step::Auto)).unwrap();
        // Default-step error ~ eps^(2/3) relative to the reach (module docs of jacobian.rs).
        let tol = 1e-8 * scale_of(&links, &base, &tool);
        prop_assert!((&analytic - &central).amax() < tol, "differ by {:e}", (&analytic - &central).amax());
        let user = chain.jacobian(&q, &JacobianMethod::Central(Step::Uniform(1e-5))).unwrap();
        prop_assert!((&analytic - &user).amax() < 1e2 * tol);
    }

    #[test]
    fn batched_results_equal_single_pose_results((links, conv, base, tool, q) in dh_robot(), m in 1usize..5) {
        let chain = Chain::from_dh(&links, conv, base, tool).unwrap();
        let n = chain.n_joints();
        // m poses: q shifted by k * 0.1 per joint.
        let batch: Vec<f64> = (0..m).flat_map(|k| q.iter().map(move |v| v + 0.1 * k as f64)).collect();
        let mut poses = vec![0.0; 16 * m];
        let mut tips = vec![0.0; 3 * m];
        let mut jac = vec![0.0; 3 * n * m];
        chain.poses_into(&batch, &mut poses).unwrap();
        chain.tips_jacobians_into(&batch, &JacobianMethod::Analytic, Some(&mut tips), &mut jac).unwrap();
        for k in 0..m {
            let qk = &batch[k * n..(k + 1) * n];
            let (tip, j) = chain.tip_jacobian(qk, &JacobianMethod::Analytic).unwrap();
            let pose = chain.pose(qk).unwrap().to_homogeneous();
            for r in 0..4 {
                for c in 0..4 {
                    prop_assert_eq!(poses[16 * k + 4 * r + c], pose[(r, c)]);
                }
            }
            for r in 0..3 {
                prop_assert_eq!(tips[3 * k + r], tip[r]);
                for c in 0..n {
                    prop_assert_eq!(jac[3 * n * k + n * r + c], j[(r, c)]);
                }
            }
        }
    }

    #[test]
    fn joint_scale_and_offset_act_as_s_q_plus_o(
        (links, conv, base, tool, q) in dh_robot(),
        s in prop::collection::vec(0.5..1.5f64, 7),
        o in prop::collection::vec(-0.3..0.3f64, 7),
    ) {
        let nominal = Chain::from_dh(&links, conv, base, tool).unwrap();
        let scaled_links: Vec<Link> = links.iter().zip(&s).zip(&o).map(|((l, &s), &o)| {
            let mut link = l.to_link(conv);
            link.scale = s;
            link.offset = o;
            link
        }).collect();
        let scaled = Chain::new(scaled_links, base, tool).unwrap();
        let q_eff: Vec<f64> = q.iter().zip(&s).zip(&o).map(|((q, s), o)| s * q + o).collect();
        let tol = 1e-12 * scale_of(&links, &base, &tool);
        let d = (scaled.pose(&q).unwrap().to_homogeneous() - nominal.pose(&q_eff).unwrap().to_homogeneous()).amax();
        prop_assert!(d < tol, "pose(q) with s, o differs from nominal pose(s q + o) by {d:e}");
        // Chain rule: column i is scaled by s_i.
        let js = scaled.jacobian(&q, &JacobianMethod::Analytic).unwrap();
        let jn = nominal.jacobian(&q_eff, &JacobianMethod::Analytic).unwrap();
        for (i, si) in s.iter().take(q.len()).enumerate() {
            prop_assert!((js.column(i) - jn.column(i) * *si).amax() < 1e2 * tol);
        }
    }
}

#[test]
fn revolute_joint_turns_about_its_axis_by_q() {
    // One revolute joint about z with a 10 mm arm along x: q = 90 deg puts the tip on +y.
    let link = Link::new(
        JointKind::Revolute,
        IsometryMatrix3::identity(),
        IsometryMatrix3::translation(10.0, 0.0, 0.0),
    );
    let chain = Chain::new(
        vec![link],
        IsometryMatrix3::identity(),
        IsometryMatrix3::identity(),
    )
    .unwrap();
    let tip = chain.tip(&[PI / 2.0]).unwrap();
    assert!((tip - Vector3::new(0.0, 10.0, 0.0)).norm() < 1e-12);
    let j = chain.jacobian(&[0.0], &JacobianMethod::Analytic).unwrap();
    assert!((j.column(0) - Vector3::new(0.0, 10.0, 0.0)).norm() < 1e-12);
}

#[test]
fn bad_inputs_are_errors_naming_the_argument() {
    let links = [
        DhLink::revolute(0.0, 0.0, 1.0, 0.0),
        DhLink::prismatic(0.0, 0.0, 0.0, 0.0),
    ];
    let id = IsometryMatrix3::identity();
    let chain = Chain::from_dh(&links, DhConvention::Standard, id, id).unwrap();
    let name = |e: IlcError| match e {
        IlcError::Shape { name, .. } | IlcError::Value { name, .. } => name,
        other => panic!("expected a Shape or Value error, got {other:?}"),
    };
    assert_eq!(name(chain.tip(&[0.0]).unwrap_err()), "q");
    assert_eq!(name(chain.tip(&[0.0, f64::NAN]).unwrap_err()), "q");
    assert_eq!(name(chain.pose(&[f64::INFINITY, 0.0]).unwrap_err()), "q");
    let bad_step = JacobianMethod::Central(Step::Uniform(0.0));
    assert_eq!(
        name(chain.jacobian(&[0.0, 0.0], &bad_step).unwrap_err()),
        "step"
    );
    let short = JacobianMethod::Central(Step::PerJoint(vec![1e-6]));
    assert_eq!(
        name(chain.jacobian(&[0.0, 0.0], &short).unwrap_err()),
        "step"
    );
    let mut out = vec![0.0; 5];
    assert_eq!(
        name(chain.tips_into(&[0.0, 0.0, 1.0], &mut out).unwrap_err()),
        "q"
    );
    assert_eq!(
        name(chain.tips_into(&[0.0, 0.0], &mut out).unwrap_err()),
        "out"
    );
    assert_eq!(
        name(Chain::from_dh(&[], DhConvention::Standard, id, id).unwrap_err()),
        "links"
    );
    let mut link = links[0].to_link(DhConvention::Standard);
    link.scale = 0.0;
    assert_eq!(name(Chain::new(vec![link], id, id).unwrap_err()), "links");
    let sheared = ilc_core::rigid_from_row_major(
        "base",
        &[
            1.0, 0.1, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
        ],
    );
    assert_eq!(name(sheared.unwrap_err()), "base");
    assert_eq!(
        name(chain.roll_excursion(&[0.0, 0.0], 1, PI).unwrap_err()),
        "joint"
    );
    assert_eq!(
        name(chain.roll_excursion(&[0.0, 0.0], 0, -1.0).unwrap_err()),
        "range_rad"
    );
}

/// Finite joint values and link lengths can still overflow f64 (two prismatic joints at
/// 1e308 mm): every query reports it as an error naming `q` instead of returning inf/NaN.
#[test]
fn overflowing_results_are_errors_not_infinities() {
    let links = [
        DhLink::prismatic(0.0, 1e308, 0.0, 0.0),
        DhLink::prismatic(0.0, 1e308, 0.0, 0.0),
        DhLink::revolute(0.0, 0.0, 1.0, 0.0),
    ];
    let id = IsometryMatrix3::identity();
    let chain = Chain::from_dh(&links, DhConvention::Standard, id, id).unwrap();
    let q = [0.0; 3];
    let is_q = |e: IlcError| matches!(e, IlcError::Value { name: "q", .. });
    assert!(is_q(chain.pose(&q).unwrap_err()));
    assert!(is_q(chain.tip(&q).unwrap_err()));
    for method in [
        JacobianMethod::Analytic,
        JacobianMethod::Central(Step::Auto),
    ] {
        assert!(is_q(chain.tip_jacobian(&q, &method).unwrap_err()));
        let mut jac = vec![0.0; 9];
        assert!(is_q(
            chain.jacobians_into(&q, &method, &mut jac).unwrap_err()
        ));
    }
    let (mut poses, mut tips) = (vec![0.0; 16], vec![0.0; 3]);
    assert!(is_q(chain.poses_into(&q, &mut poses).unwrap_err()));
    assert!(is_q(chain.tips_into(&q, &mut tips).unwrap_err()));
    assert!(is_q(chain.roll_excursion(&q, 2, 1.0).unwrap_err()));
}

/// The overflow is reported at the pose that overflowed, whichever output shows it first.
#[test]
fn an_overflow_in_a_batch_names_its_pose() {
    let links = [
        DhLink::prismatic(0.0, 0.0, 0.0, 0.0),
        DhLink::prismatic(0.0, 0.0, 0.0, 0.0),
        DhLink::revolute(0.0, 0.0, 1.0, 0.0),
    ];
    let id = IsometryMatrix3::identity();
    let chain = Chain::from_dh(&links, DhConvention::Standard, id, id).unwrap();
    // poses 0 and 1 at zero, pose 2 with both slides at 1e308 mm (the tip at 2e308: inf)
    let mut q = vec![0.0; 9];
    q[6] = 1e308;
    q[7] = 1e308;
    let says_pose_2 = |e: IlcError| match e {
        IlcError::Value { name: "q", reason } => reason.starts_with("pose 2:"),
        _ => false,
    };
    for method in [
        JacobianMethod::Analytic,
        JacobianMethod::Central(Step::Auto),
    ] {
        let mut jac = vec![0.0; 27];
        let e = chain.jacobians_into(&q, &method, &mut jac).unwrap_err();
        assert!(says_pose_2(e.clone()), "{e}");
        let mut tips = vec![0.0; 9];
        let e = chain
            .tips_jacobians_into(&q, &method, Some(&mut tips), &mut jac)
            .unwrap_err();
        assert!(says_pose_2(e.clone()), "{e}");
    }
    let mut tips = vec![0.0; 9];
    let e = chain.tips_into(&q, &mut tips).unwrap_err();
    assert!(says_pose_2(e.clone()), "{e}");
}

/// A subnormal step is lost in rounding (`(q + h) - (q - h) = 0`, a 0/0 Jacobian): refused by
/// name instead.
#[test]
fn central_steps_lost_in_rounding_are_refused() {
    let chain = Chain::iriss(ilc_core::IRISS_TIP_DISTANCE_MM).unwrap();
    let q = ilc_core::IRISS_HOME;
    for step in [
        Step::Uniform(5e-324),
        Step::PerJoint(vec![1e-3, 1e-3, 1e-13, 1e-3]),
    ] {
        let err = chain
            .jacobian(&q, &JacobianMethod::Central(step))
            .unwrap_err();
        assert!(
            matches!(err, IlcError::Value { name: "step", .. }),
            "{err:?}"
        );
    }
    let ok = chain.jacobian(
        &q,
        &JacobianMethod::Central(Step::Uniform(ilc_core::jacobian::MIN_STEP)),
    );
    assert!(ok.unwrap().iter().all(|v| v.is_finite()));
}

/// Batches of at least `PARALLEL_MIN_POSES` are split over threads in chunks: every pose of a
/// batch that ends mid-chunk gets the single-pose tip and Jacobian, bit for bit, with and
/// without the tips requested.
#[test]
fn large_batches_split_over_threads_equal_single_pose_results() {
    let chain = Chain::iriss(ilc_core::IRISS_TIP_DISTANCE_MM).unwrap();
    let n = chain.n_joints();
    let m = ilc_core::batch::PARALLEL_MIN_POSES + 37;
    let batch: Vec<f64> = (0..m)
        .flat_map(|k| {
            let t = k as f64 / m as f64;
            [0.1 * t, 0.5 + 0.2 * t, 3.0 * t, 6.0 * t]
        })
        .collect();
    let (mut tips, mut jac, mut jac_only) =
        (vec![0.0; 3 * m], vec![0.0; 3 * n * m], vec![0.0; 3 * n * m]);
    chain
        .tips_jacobians_into(&batch, &JacobianMethod::Analytic, Some(&mut tips), &mut jac)
        .unwrap();
    chain
        .tips_jacobians_into(&batch, &JacobianMethod::Analytic, None, &mut jac_only)
        .unwrap();
    let mut tips_only = vec![0.0; 3 * m];
    chain.tips_into(&batch, &mut tips_only).unwrap();
    for k in (0..m).step_by(97).chain([m - 1]) {
        let (tip, j) = chain
            .tip_jacobian(&batch[k * n..(k + 1) * n], &JacobianMethod::Analytic)
            .unwrap();
        for r in 0..3 {
            assert_eq!(tips[3 * k + r], tip[r], "pose {k}");
            assert_eq!(tips_only[3 * k + r], tip[r], "pose {k}");
            for c in 0..n {
                assert_eq!(jac[3 * n * k + n * r + c], j[(r, c)], "pose {k}");
                assert_eq!(jac_only[3 * n * k + n * r + c], j[(r, c)], "pose {k}");
            }
        }
    }
}

/// `Step::Auto` scales the central step with the joint value (`cbrt(eps)·max(|q|, 1)`): at a
/// prismatic value of 1e6 mm an unscaled step (6e-6 mm, below the value's ulp of 1.2e-10 mm)
/// would vanish in rounding; the scaled one gives the analytic Jacobian of the linear joint
/// (achieved: equal to 1e-9 relative of the reach).
#[test]
fn auto_central_step_scales_with_the_joint_value() {
    let chain = Chain::iriss(ilc_core::IRISS_TIP_DISTANCE_MM).unwrap();
    let q = [0.1, 0.4, 1e6, 0.3];
    let analytic = chain.jacobian(&q, &JacobianMethod::Analytic).unwrap();
    let auto = chain
        .jacobian(&q, &JacobianMethod::Central(Step::Auto))
        .unwrap();
    // Column 3 (the prismatic joint) is exact up to the tip's rounding at 1e6 mm; the revolute
    // columns at |q| < 1 see the cbrt(eps) step's truncation error (achieved ~1e-4 of 1e6 mm).
    for r in 0..3 {
        assert!(
            (auto[(r, 2)] - analytic[(r, 2)]).abs() < 1e-9,
            "{auto} vs {analytic}"
        );
    }
    assert!(
        (&auto - &analytic).amax() < 3e-3 * 1e6,
        "{auto} vs {analytic}"
    );
}

/// The tolerance on a rigid transform's rotation is inclusive: `|RᵀR − I|max` exactly 1e-6
/// passes, twice that is refused by the argument's name.
#[test]
fn rigid_transforms_are_checked_to_1e_6_inclusive() {
    let skewed = |a: f64| {
        let m = nalgebra::Matrix3::new(1.0, a, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0);
        IsometryMatrix3::from_parts(
            Translation3::identity(),
            Rotation3::from_matrix_unchecked(m),
        )
    };
    let links = || {
        vec![Link::new(
            JointKind::Revolute,
            IsometryMatrix3::identity(),
            IsometryMatrix3::identity(),
        )]
    };
    // RᵀR − I has 1e-6 off the diagonal and 1e-12 on it: exactly the tolerance.
    assert!(Chain::new(links(), skewed(1e-6), IsometryMatrix3::identity()).is_ok());
    let err = Chain::new(links(), IsometryMatrix3::identity(), skewed(2e-6)).unwrap_err();
    assert!(
        matches!(err, IlcError::Value { name: "tool", .. }),
        "{err:?}"
    );
    let err = Chain::new(links(), skewed(2e-6), IsometryMatrix3::identity()).unwrap_err();
    assert!(
        matches!(err, IlcError::Value { name: "base", .. }),
        "{err:?}"
    );
}

/// The joint codes the Python side reads.
#[test]
fn joint_kinds_have_their_one_letter_codes() {
    assert_eq!(JointKind::Revolute.code(), "R");
    assert_eq!(JointKind::Prismatic.code(), "P");
}

/// The IRISS needs a positive finite tip distance, refused by name otherwise.
#[test]
fn iriss_refuses_a_tip_distance_that_is_not_positive_and_finite() {
    for d in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        for err in [
            Chain::iriss(d).unwrap_err(),
            Chain::iriss_true(d, &ilc_core::IrissErrors::ZERO).unwrap_err(),
        ] {
            assert!(
                matches!(
                    err,
                    IlcError::Value {
                        name: "tip_distance_mm",
                        ..
                    }
                ),
                "{d}: {err:?}"
            );
        }
    }
    assert!(Chain::iriss(1e-3).is_ok());
}
