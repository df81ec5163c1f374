//! The safety envelope's numerics: the trust-region projection keeps every bound, the row fit
//! recovers a circle and sees through an outlier, and Rodrigues' rotation is a rotation.

use ilc_core::rotation::rotation_from_rotvec;
use ilc_core::row_fit::row_fit;
use ilc_core::trust_region::{limit_step, TrustRegion};
use ilc_core::IlcError;
use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;

fn region() -> TrustRegion {
    TrustRegion {
        joint_min: [-0.5, 0.3, -10.0, -6.3],
        joint_max: [0.5, 1.8, 30.0, 6.3],
        max_step: [0.087, 0.087, 2.0],
        max_tip_step_mm: 2.0,
    }
}

fn jac(seed: [f64; 9]) -> Matrix3<f64> {
    Matrix3::from_row_slice(&seed) * 20.0 + Matrix3::identity()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]
    #[test]
    fn a_limited_step_stays_inside_the_limits_and_the_trust_region(
        start in prop::array::uniform3(-0.4..0.4f64),
        step in prop::array::uniform3(-3.0..3.0f64),
        j in prop::array::uniform9(-1.0..1.0f64),
    ) {
        let r = region();
        let q = [start[0], 1.0 + start[1], 5.0 * start[2], 0.7];
        let q_new = [q[0] + step[0], q[1] + step[1], q[2] + 10.0 * step[2], 0.7];
        let jm = jac(j);
        let s = limit_step(&q, &q_new, &jm, &r);
        let dq = Vector3::new(s.q[0] - q[0], s.q[1] - q[1], s.q[2] - q[2]);
        for k in 0..4 {
            prop_assert!(s.q[k] >= r.joint_min[k] - 1e-12 && s.q[k] <= r.joint_max[k] + 1e-12);
        }
        for k in 0..3 {
            prop_assert!(dq[k].abs() <= r.max_step[k] * (1.0 + 1e-12) + 1e-12);
        }
        prop_assert!((jm * dq).norm() <= r.max_tip_step_mm * (1.0 + 1e-12));
        prop_assert!(s.q[3] == q[3]);
        prop_assert!(s.scale > 0.0 && s.scale <= 1.0);
    }
}

#[test]
fn a_step_inside_the_region_is_left_alone_and_a_long_one_keeps_its_direction() {
    let r = region();
    let q = [0.0, 1.0, 0.0, 0.0];
    let small = [0.001, 1.001, 0.01, 0.0];
    let s = limit_step(&q, &small, &Matrix3::identity(), &r);
    assert_eq!(s.q, small);
    assert_eq!(s.scale, 1.0);
    assert!(!s.clipped);
    let long = [0.3, 1.0, 0.0, 0.0];
    let s = limit_step(&q, &long, &Matrix3::identity(), &r);
    assert!((s.q[0] - 0.087).abs() < 1e-15 && s.q[1] == 1.0 && s.q[2] == 0.0);
    assert!((s.scale - 0.087 / 0.3).abs() < 1e-15);
}

#[test]
fn crossed_bounds_are_refused_by_validate_and_never_panic() {
    let mut r = region();
    r.joint_min[1] = 2.0;
    assert!(r.validate().is_err());
    let s = limit_step(&[0.0; 4], &[0.1, 0.1, 0.1, 0.0], &Matrix3::identity(), &r);
    assert!(s.q.iter().all(|v| v.is_finite()));
    r = region();
    r.max_tip_step_mm = f64::NAN;
    assert!(r.validate().is_err());
}

fn circle(n: usize) -> (Vec<f64>, Vec<Vector3<f64>>) {
    let rolls: Vec<f64> = (0..n).map(|j| (10.0 * j as f64).to_radians()).collect();
    let tips = rolls
        .iter()
        .map(|r| {
            Vector3::new(
                1.0 + 0.4 * r.cos(),
                -2.0 + 0.4 * r.sin(),
                0.3 * r.cos() - 5.0,
            )
        })
        .collect();
    (rolls, tips)
}

#[test]
fn the_row_fit_predicts_every_point_of_a_circle_from_the_others() {
    let (rolls, tips) = circle(21);
    let fit = row_fit(&rolls, &tips, &[true; 21], 0.003).unwrap().unwrap();
    for (p, t) in fit.prediction.iter().zip(&tips) {
        assert!((p - t).norm() < 1e-12, "{p} vs {t}");
    }
    // the base sigma is the noise floor; the ends of the arc have the largest leverage
    assert!(fit.sigma.iter().all(|s| *s >= 0.003));
    assert!(fit.sigma[0] > fit.sigma[10] && fit.sigma[20] > fit.sigma[10]);
}

#[test]
fn an_outlier_at_the_end_of_the_arc_stands_out_of_its_own_prediction() {
    let (rolls, mut tips) = circle(21);
    tips[20] += Vector3::new(0.05, 0.0, 0.0);
    let fit = row_fit(&rolls, &tips, &[true; 21], 0.003).unwrap().unwrap();
    let off = (tips[20] - fit.prediction[20]).norm() / fit.sigma[20];
    assert!(off > 4.0, "outlier only {off} sigma off");
    for ((t, p), s) in tips.iter().zip(&fit.prediction).zip(&fit.sigma).take(20) {
        assert!((t - p).norm() / s < 1.0);
    }
}

#[test]
fn a_row_of_five_has_no_fit_and_bad_input_is_an_error() {
    let (rolls, tips) = circle(5);
    assert!(row_fit(&rolls, &tips, &[true; 5], 0.003).unwrap().is_none());
    let (rolls, tips) = circle(8);
    assert!(row_fit(&rolls, &tips[..7], &[true; 8], 0.003).is_err());
    assert!(row_fit(&rolls, &tips, &[true; 8], 0.0).is_err());
    let mut nan = tips.clone();
    nan[2][0] = f64::NAN;
    assert!(row_fit(&rolls, &nan, &[true; 8], 0.003).is_err());
    let mut flags = [true; 8];
    flags[2] = false;
    assert!(row_fit(&rolls, &nan, &flags, 0.003).unwrap().is_some());
}

proptest! {
    #[test]
    fn rodrigues_gives_a_rotation_that_turns_by_the_angle_about_the_axis(
        v in prop::array::uniform3(-3.0..3.0f64),
    ) {
        let rv = Vector3::from(v);
        let r = rotation_from_rotvec(&rv).unwrap();
        prop_assert!((r * r.transpose() - Matrix3::identity()).norm() < 1e-13);
        prop_assert!((r.determinant() - 1.0).abs() < 1e-13);
        prop_assert!((r * rv - rv).norm() < 1e-12);
        let reference = nalgebra::Rotation3::from_scaled_axis(rv);
        prop_assert!((r - reference.matrix()).norm() < 1e-12);
    }
}

#[test]
fn a_zero_rotation_vector_is_the_identity_and_nan_is_an_error() {
    assert_eq!(
        rotation_from_rotvec(&Vector3::zeros()).unwrap(),
        Matrix3::identity()
    );
    assert!(rotation_from_rotvec(&Vector3::new(f64::NAN, 0.0, 0.0)).is_err());
}

fn open_region() -> TrustRegion {
    TrustRegion {
        joint_min: [-0.5, -10.0, -10.0, -7.0],
        joint_max: [0.5, 10.0, 10.0, 7.0],
        max_step: [10.0, 10.0, 10.0],
        max_tip_step_mm: 1.0,
    }
}

#[test]
fn each_joint_step_bound_scales_the_whole_step() {
    let r = TrustRegion {
        max_step: [0.1, 0.2, 0.4],
        max_tip_step_mm: 100.0,
        ..open_region()
    };
    let q = [0.1, -0.2, 0.3, 0.4];
    for j in 0..3 {
        let mut q_new = q;
        q_new[j] += 0.8;
        q_new[(j + 1) % 3] -= 0.01;
        let s = limit_step(&q, &q_new, &Matrix3::identity(), &r);
        let want = r.max_step[j] / 0.8;
        assert!(
            (s.scale - want).abs() < 1e-15,
            "joint {j}: scale {}",
            s.scale
        );
        assert!((s.q[j] - q[j] - r.max_step[j]).abs() < 1e-15);
        let other = (j + 1) % 3;
        assert!((s.q[other] - q[other] + 0.01 * want).abs() < 1e-15);
        assert_eq!(s.q[3], q[3]);
        assert!(!s.clipped);
    }
    // a step backwards is bounded the same way
    let s = limit_step(&q, &[0.1, -0.2, -0.5, 0.4], &Matrix3::identity(), &r);
    assert!((s.q[2] - (0.3 - 0.4)).abs() < 1e-15 && (s.scale - 0.5).abs() < 1e-15);
}

#[test]
fn the_tip_bound_scales_a_step_before_the_limits_clip_it() {
    // J = I, |dq| = 2√2 mm against a 1 mm tip bound: scaled by 1/(2√2) first, then q1 meets
    // its limit 0.5; the clipped step's tip motion (0.866 mm) is inside the bound, so it stays
    let r = open_region();
    let q = [0.0, 0.0, 0.0, 0.3];
    let s = limit_step(&q, &[2.0, 2.0, 0.0, 0.9], &Matrix3::identity(), &r);
    let c = 0.5_f64.sqrt();
    assert!((s.q[0] - 0.5).abs() < 1e-15, "{:?}", s.q);
    assert!((s.q[1] - c).abs() < 1e-15 && s.q[2] == 0.0, "{:?}", s.q);
    assert_eq!(s.q[3], 0.3, "the roll is never changed");
    assert!(
        (s.scale - 1.0 / (2.0 * 2.0_f64.sqrt())).abs() < 1e-15,
        "{}",
        s.scale
    );
    assert!(s.clipped);
}

#[test]
fn a_clip_that_turns_the_step_is_scaled_again_to_the_tip_bound() {
    // tip motion dq1 - dq2: (3, 2.5) predicts 0.5 mm, inside the bound, but the clip of q1 to
    // 0.5 turns it into (0.5, 2.5), 2 mm: it is halved towards q
    let r = open_region();
    let j = Matrix3::new(1.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    let s = limit_step(&[0.0; 4], &[3.0, 2.5, 0.0, 0.0], &j, &r);
    assert!(
        (s.q[0] - 0.25).abs() < 1e-15 && (s.q[1] - 1.25).abs() < 1e-15,
        "{:?}",
        s.q
    );
    assert_eq!(s.q[2], 0.0);
    assert!((s.scale - 0.5).abs() < 1e-15, "{}", s.scale);
    assert!(s.clipped);
    // the same step without the limit is left whole
    let wide = TrustRegion {
        joint_max: [10.0, 10.0, 10.0, 7.0],
        ..r
    };
    let s = limit_step(&[0.0; 4], &[3.0, 2.5, 0.0, 0.0], &j, &wide);
    assert_eq!(
        (s.q, s.scale, s.clipped),
        ([3.0, 2.5, 0.0, 0.0], 1.0, false)
    );
}

#[test]
fn a_start_outside_the_limits_is_brought_towards_them_within_the_tip_bound() {
    // no step at all, but q3 starts 2 mm beyond its limit: with room in the tip bound the
    // result is on the limit
    let wide = TrustRegion {
        max_tip_step_mm: 100.0,
        ..open_region()
    };
    let q = [0.0, 0.0, 12.0, 0.0];
    let s = limit_step(&q, &q, &Matrix3::identity(), &wide);
    assert!(s.clipped);
    assert_eq!(s.q, [0.0, 0.0, 10.0, 0.0]);
    // a 1 mm tip bound moves it only half way: the tip bound wins over the limit
    let s = limit_step(&q, &q, &Matrix3::identity(), &open_region());
    assert!(s.clipped);
    assert_eq!(s.q, [0.0, 0.0, 11.0, 0.0]);
    assert_eq!(s.scale, 0.5);
    // the roll is never changed, even out of its limits
    let s = limit_step(
        &[0.0, 0.0, 0.0, 8.0],
        &[0.0, 0.0, 0.0, 8.0],
        &Matrix3::identity(),
        &wide,
    );
    assert!(s.clipped);
    assert_eq!(s.q, [0.0, 0.0, 0.0, 8.0]);
}

#[test]
fn validate_names_each_bound_and_its_boundary() {
    assert!(open_region().validate().is_ok());
    let unbounded = TrustRegion {
        joint_min: [f64::NEG_INFINITY; 4],
        joint_max: [f64::INFINITY; 4],
        ..open_region()
    };
    assert!(unbounded.validate().is_ok());
    for j in 0..4 {
        for (lo, hi) in [(1.0, 1.0), (2.0, 1.0), (f64::NAN, 1.0), (0.0, f64::NAN)] {
            let mut r = open_region();
            r.joint_min[j] = lo;
            r.joint_max[j] = hi;
            let e = r.validate().unwrap_err();
            assert!(
                matches!(
                    e,
                    IlcError::Value {
                        name: "joint_max",
                        ..
                    }
                ),
                "{e}"
            );
            assert!(e.to_string().contains(&format!("joint {}", j + 1)), "{e}");
        }
    }
    for j in 0..3 {
        for bad in [0.0, -0.1, f64::INFINITY, f64::NAN] {
            let mut r = open_region();
            r.max_step[j] = bad;
            let e = r.validate().unwrap_err();
            assert!(
                matches!(
                    e,
                    IlcError::Value {
                        name: "max_step",
                        ..
                    }
                ),
                "{e}"
            );
        }
    }
    for bad in [0.0, -1.0, f64::INFINITY, f64::NAN] {
        let r = TrustRegion {
            max_tip_step_mm: bad,
            ..open_region()
        };
        let e = r.validate().unwrap_err();
        assert!(
            matches!(
                e,
                IlcError::Value {
                    name: "max_tip_step_mm",
                    ..
                }
            ),
            "{e}"
        );
    }
    let tiny = TrustRegion {
        max_step: [1e-300; 3],
        max_tip_step_mm: 1e-300,
        ..open_region()
    };
    assert!(tiny.validate().is_ok());
}
