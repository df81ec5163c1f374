//! The IRISS model: geometry of the nominal robot, the true robot with zero errors equal to the
//! nominal one bit for bit, and the default errors' 850 µm roll orbit.

use ilc_core::{Chain, IrissErrors, JacobianMethod, Step, IRISS_HOME, IRISS_TIP_DISTANCE_MM};
use nalgebra::Vector3;
use proptest::prelude::*;

const PI: f64 = std::f64::consts::PI;

/// Largest sampled chord `|tip(q4 + r) − tip(q4)|` (mm), r in [0, range], `per_degree`
/// samples per degree (both ends included).
fn sampled_excursion(chain: &Chain, q: &[f64; 4], range: f64, per_degree: f64) -> f64 {
    let start = chain.tip(q).unwrap();
    let steps = (range.to_degrees() * per_degree).ceil() as usize;
    (0..=steps)
        .map(|k| {
            let mut qk = *q;
            qk[3] += range * k as f64 / steps as f64;
            (chain.tip(&qk).unwrap() - start).norm()
        })
        .fold(0.0, f64::max)
}

fn iriss_pose() -> impl Strategy<Value = [f64; 4]> {
    (-PI..PI, 0.1..1.4f64, -2.0..5.0f64, -PI..PI).prop_map(|(a, b, c, d)| [a, b, c, d])
}

fn errors() -> impl Strategy<Value = IrissErrors> {
    let small = |s: f64| prop::array::uniform2(-s..s);
    (
        prop::array::uniform4(-0.05..0.05f64),
        small(0.1),
        small(0.1),
        0.99..1.01f64,
        small(0.1),
        small(0.02),
        small(0.5),
        small(0.05),
    )
        .prop_map(|(j, a1, a2, s3, o4, t4, e, b)| IrissErrors {
            joint_offsets: j,
            q1_axis_offset_mm: a1,
            q2_axis_offset_mm: a2,
            q3_scale: s3,
            q4_axis_offset_mm: o4,
            q4_axis_tilt_rad: t4,
            tool_tip_offset_mm: e,
            tool_tilt_rad: b,
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, rng_seed: proptest::test_runner::RngSeed::Fixed(3), ..ProptestConfig::default() })]

    #[test]
    fn true_robot_with_zero_errors_is_the_nominal_robot_exactly(q in iriss_pose(), dist in 5.0..40.0f64) {
        let nominal = Chain::iriss(dist).unwrap();
        let truth = Chain::iriss_true(dist, &IrissErrors::ZERO).unwrap();
        prop_assert_eq!(nominal.pose(&q).unwrap().to_homogeneous(), truth.pose(&q).unwrap().to_homogeneous());
        prop_assert_eq!(
            nominal.jacobian(&q, &JacobianMethod::Analytic).unwrap(),
            truth.jacobian(&q, &JacobianMethod::Analytic).unwrap()
        );
    }

    #[test]
    fn nominal_needle_lies_on_its_axis_through_the_rcm(q in iriss_pose(), dist in 5.0..40.0f64) {
        let robot = Chain::iriss(dist).unwrap();
        let pose = robot.pose(&q).unwrap();
        let axis: Vector3<f64> = pose.rotation.matrix().column(2).into();
        let (s1, c1) = q[0].sin_cos();
        let (s2, c2) = q[1].sin_cos();
        let documented = Vector3::new(-c1 * s2, -s1 * s2, -c2);
        prop_assert!((axis - documented).norm() < 1e-12);
        prop_assert!((pose.translation.vector - axis * (dist + q[2])).norm() < 1e-12);
        // Nominally the needle is coaxial with the roll: rolling leaves the tip in place.
        prop_assert!(robot.roll_excursion(&q, 3, PI).unwrap() < 1e-12);
    }

    #[test]
    fn true_robot_jacobians_agree_and_roll_excursion_matches_sampling(q in iriss_pose(), e in errors()) {
        let robot = Chain::iriss_true(IRISS_TIP_DISTANCE_MM, &e).unwrap();
        let a = robot.jacobian(&q, &JacobianMethod::Analytic).unwrap();
        let c = robot.jacobian(&q, &JacobianMethod::Central(Step::Auto)).unwrap();
        prop_assert!((&a - &c).amax() < 1e-7, "analytic vs central {:e}", (&a - &c).amax());
        for range in [PI, 2.0] {
            let exact = robot.roll_excursion(&q, 3, range).unwrap();
            let sampled = sampled_excursion(&robot, &q, range, 1.0);
            // For a range ≤ 180° the largest chord is at the end of the range, which is sampled.
            prop_assert!(exact >= sampled - 1e-12 && exact - sampled < 1e-8, "{exact} vs {sampled}");
        }
    }
}

#[test]
fn home_pose_inclines_the_needle_30_degrees_below_the_oct_plane() {
    let robot = Chain::iriss(IRISS_TIP_DISTANCE_MM).unwrap();
    let pose = robot.pose(&IRISS_HOME).unwrap();
    let axis = pose.rotation.matrix().column(2);
    let elevation = (-axis.z).asin().to_degrees(); // below the en-face plane, into the eye
    assert!((elevation - 30.0).abs() < 1e-9, "elevation {elevation}");
    // q1..q3 are well conditioned there: no column is small against the pitch column.
    let j = robot
        .jacobian(&IRISS_HOME, &JacobianMethod::Analytic)
        .unwrap();
    let sv = j.fixed_columns::<3>(0).into_owned().singular_values();
    assert!(sv.min() > 0.5, "smallest singular value {}", sv.min());
    assert!((j.column(0).norm() / j.column(1).norm() - (PI / 3.0).sin()).abs() < 1e-12);
}

#[test]
fn default_errors_make_the_tip_orbit_850_um_over_a_180_degree_roll() {
    let robot = Chain::iriss_true(IRISS_TIP_DISTANCE_MM, &IrissErrors::DEFAULT).unwrap();
    let peak_um = 1e3 * robot.roll_excursion(&IRISS_HOME, 3, PI).unwrap();
    let sampled_um = 1e3 * sampled_excursion(&robot, &IRISS_HOME, PI, 100.0);
    // The paper reports "approximately 850 µm"; the defaults are tuned to it, so ±1 µm catches
    // any change to the model or to the error values.
    assert!((peak_um - 850.0).abs() < 1.0, "peak {peak_um} µm");
    assert!(
        (sampled_um - peak_um).abs() < 1e-3,
        "sampled {sampled_um} µm"
    );
    // Over the paper's 200° the peak stays the full orbit diameter.
    let wide = 1e3
        * robot
            .roll_excursion(&IRISS_HOME, 3, 200f64.to_radians())
            .unwrap();
    assert!((wide - peak_um).abs() < 1e-9);
    // And it stays of that size over the 2 mm insertion range.
    for q3 in [0.5, 1.0, 2.0] {
        let q = [IRISS_HOME[0], IRISS_HOME[1], q3, IRISS_HOME[3]];
        let um = 1e3 * robot.roll_excursion(&q, 3, PI).unwrap();
        assert!((um - peak_um).abs() < 0.05 * peak_um, "q3 {q3}: {um} µm");
    }
}

#[test]
fn each_error_source_moves_the_tip() {
    let base = Chain::iriss(IRISS_TIP_DISTANCE_MM).unwrap();
    let q = [0.3, IRISS_HOME[1], 1.0, 0.7];
    let tip0 = base.tip(&q).unwrap();
    let d = IrissErrors::DEFAULT;
    let z = IrissErrors::ZERO;
    let cases = [
        IrissErrors {
            joint_offsets: d.joint_offsets,
            ..z
        },
        IrissErrors {
            q1_axis_offset_mm: d.q1_axis_offset_mm,
            ..z
        },
        IrissErrors {
            q2_axis_offset_mm: d.q2_axis_offset_mm,
            ..z
        },
        IrissErrors {
            q3_scale: d.q3_scale,
            ..z
        },
        IrissErrors {
            q4_axis_offset_mm: d.q4_axis_offset_mm,
            ..z
        },
        IrissErrors {
            q4_axis_tilt_rad: d.q4_axis_tilt_rad,
            ..z
        },
        IrissErrors {
            tool_tip_offset_mm: d.tool_tip_offset_mm,
            ..z
        },
    ];
    for (i, e) in cases.iter().enumerate() {
        let moved = (Chain::iriss_true(IRISS_TIP_DISTANCE_MM, e)
            .unwrap()
            .tip(&q)
            .unwrap()
            - tip0)
            .norm();
        assert!(
            moved > 1e-3,
            "error source {i} moved the tip by only {moved} mm"
        );
    }
    // The tip's tangent tilt turns the needle axis but leaves the tip where it is.
    let tilted = Chain::iriss_true(
        IRISS_TIP_DISTANCE_MM,
        &IrissErrors {
            tool_tilt_rad: d.tool_tilt_rad,
            ..z
        },
    )
    .unwrap();
    assert!((tilted.tip(&q).unwrap() - tip0).norm() < 1e-12);
    let angle = tilted
        .pose(&q)
        .unwrap()
        .rotation
        .matrix()
        .column(2)
        .angle(&base.pose(&q).unwrap().rotation.matrix().column(2));
    assert!(
        (angle - (d.tool_tilt_rad[0].powi(2) + d.tool_tilt_rad[1].powi(2)).sqrt()).abs() < 1e-6
    );
}
