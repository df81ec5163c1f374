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

/// One pass of the documented row fit, written from the module docs with a general
/// least-squares solve: leave-one-out predictions rᵢ/(1 − hᵢᵢ) and σᵢ = base·√(1 + leverage).
fn row_reference(
    rolls: &[f64],
    tips: &[Vector3<f64>],
    noise: f64,
) -> (Vec<Vector3<f64>>, Vec<f64>) {
    let n = rolls.len();
    let b = nalgebra::DMatrix::from_fn(n, 3, |i, k| match k {
        0 => 1.0,
        1 => rolls[i].cos(),
        _ => rolls[i].sin(),
    });
    let hat = &b * (b.transpose() * &b).try_inverse().unwrap() * b.transpose();
    let mut pred = Vec::new();
    let mut dev = Vec::new();
    for i in 0..n {
        let fit: Vector3<f64> = (0..n).map(|j| tips[j] * hat[(i, j)]).sum();
        let h = hat[(i, i)];
        let p = tips[i] - (tips[i] - fit) / (1.0 - h);
        dev.extend((tips[i] - p).iter().map(|d| d.abs()));
        pred.push(p);
    }
    dev.sort_by(f64::total_cmp);
    let m = dev.len();
    let med = if m % 2 == 1 {
        dev[m / 2]
    } else {
        0.5 * (dev[m / 2 - 1] + dev[m / 2])
    };
    let base = (1.4826 * med).clamp(noise, 2.0 * noise);
    let sigma = (0..n)
        .map(|i| base * (1.0 + hat[(i, i)] / (1.0 - hat[(i, i)])).sqrt())
        .collect();
    (pred, sigma)
}

/// A circle with a zig-zag of `amp` mm on every axis: residuals no harmonic can fit.
fn zigzag(n: usize, amp: f64) -> (Vec<f64>, Vec<Vector3<f64>>) {
    let (rolls, tips) = circle(n);
    let tips = tips
        .iter()
        .enumerate()
        .map(|(j, t)| {
            let s = if j % 2 == 0 { amp } else { -amp };
            t + Vector3::new(s, -0.7 * s, 1.3 * s)
        })
        .collect();
    (rolls, tips)
}

#[test]
fn the_row_sigma_follows_the_robust_spread_between_the_noise_and_twice_it() {
    // even and odd rows (the median of an even count averages the two middle values), a
    // spread below the noise (base = noise), inside [noise, 2 noise] and beyond (base = 2 noise)
    let noise = 0.003;
    for n in [12, 20, 21] {
        for amp in [0.0, 0.0005, 0.0018, 0.0025, 0.006] {
            let (rolls, tips) = zigzag(n, amp);
            let fit = row_fit(&rolls, &tips, &vec![true; n], noise)
                .unwrap()
                .unwrap();
            let (pred, sigma) = row_reference(&rolls, &tips, noise);
            let mut wp: f64 = 0.0;
            let mut ws: f64 = 0.0;
            for i in 0..n {
                wp = wp.max((fit.prediction[i] - pred[i]).norm());
                ws = ws.max((fit.sigma[i] - sigma[i]).abs() / sigma[i]);
            }
            // achieved 2.1e-13 mm and 7.7e-13 relative (the leverage of a short arc's ends
            // amplifies rounding)
            assert!(wp < 6e-13, "n {n} amp {amp}: prediction off by {wp}");
            assert!(ws < 2e-12, "n {n} amp {amp}: sigma off by {ws} relative");
        }
    }
}

#[test]
fn points_left_out_are_predicted_by_the_fit_with_their_own_leverage() {
    // a partial arc with two scans flagged invalid (their tips garbage)
    let (rolls, mut tips) = circle(14);
    let mut valid = vec![true; 14];
    for k in [3, 13] {
        valid[k] = false;
        tips[k] = Vector3::new(1e6, -1e6, f64::NAN);
    }
    let noise = 0.002;
    let fit = row_fit(&rolls, &tips, &valid, noise).unwrap().unwrap();
    let (_, clean) = circle(14);
    let keep: Vec<usize> = (0..14).filter(|k| valid[*k]).collect();
    let b = nalgebra::DMatrix::from_fn(keep.len(), 3, |i, k| match k {
        0 => 1.0,
        1 => rolls[keep[i]].cos(),
        _ => rolls[keep[i]].sin(),
    });
    let gram_inv = (b.transpose() * &b).try_inverse().unwrap();
    for k in [3, 13] {
        // the exact circle: the fit predicts the true tip; σ uses h (not h/(1 − h))
        assert!((fit.prediction[k] - clean[k]).norm() < 1e-12, "{k}");
        let x = nalgebra::DVector::from_vec(vec![1.0, rolls[k].cos(), rolls[k].sin()]);
        let h = (x.transpose() * &gram_inv * &x)[(0, 0)];
        let want = noise * (1.0 + h).sqrt();
        assert!(
            (fit.sigma[k] - want).abs() < 1e-15,
            "{k}: {} vs {want}",
            fit.sigma[k]
        );
    }
}

#[test]
fn outliers_are_dropped_worst_first_up_to_a_third_of_the_row() {
    // 18 points, 4 far outliers: all dropped (the limit is 6), so every clean point is
    // predicted exactly by the others and the outliers by the clean fit
    let (rolls, clean) = circle(18);
    let mut tips = clean.clone();
    let bad = [2, 7, 11, 16];
    for (m, &k) in bad.iter().enumerate() {
        tips[k] += Vector3::new(0.2 + 0.05 * m as f64, -0.1, 0.05);
    }
    let noise = 0.003;
    let fit = row_fit(&rolls, &tips, &[true; 18], noise).unwrap().unwrap();
    for (k, (p, c)) in fit.prediction.iter().zip(&clean).enumerate() {
        assert!((p - c).norm() < 1e-11, "point {k}");
    }
    // 9 outliers in 18: only 6 (a third) may go, so the fit stays bent and clean points miss
    let mut tips = clean.clone();
    for k in (0..18).step_by(2) {
        tips[k] += Vector3::new(0.3, 0.0, 0.0);
    }
    let fit = row_fit(&rolls, &tips, &[true; 18], noise).unwrap().unwrap();
    let exact = (0..18)
        .filter(|&k| (fit.prediction[k] - clean[k]).norm() < 1e-9)
        .count();
    assert!(exact < 18, "a third of the row at most is dropped");
    // six valid points: a fit is made (but none may be dropped below six)
    let (rolls, mut tips) = circle(6);
    tips[5] += Vector3::new(0.5, 0.0, 0.0);
    let fit = row_fit(&rolls, &tips, &[true; 6], noise).unwrap().unwrap();
    assert_eq!(fit.prediction.len(), 6);
    assert!((fit.prediction[5] - tips[5]).norm() > 0.1);
    assert!(fit
        .prediction
        .iter()
        .all(|p| (p - circle(6).1[0]).norm() < 10.0));
}

#[test]
fn row_fit_arguments_are_checked_by_name() {
    let (rolls, tips) = circle(8);
    let name = |r: ilc_core::error::Result<Option<ilc_core::row_fit::RowFit>>| match r {
        Err(IlcError::Value { name, .. }) | Err(IlcError::Shape { name, .. }) => name,
        other => panic!("expected an error, got {other:?}"),
    };
    assert_eq!(name(row_fit(&rolls, &tips, &[true; 7], 0.003)), "tips");
    assert_eq!(name(row_fit(&rolls[..7], &tips, &[true; 8], 0.003)), "tips");
    let mut r = rolls.clone();
    r[4] = f64::INFINITY;
    assert_eq!(name(row_fit(&r, &tips, &[true; 8], 0.003)), "roll_rad");
    for bad in [0.0, -0.001, f64::NAN, f64::INFINITY] {
        assert_eq!(name(row_fit(&rolls, &tips, &[true; 8], bad)), "noise_mm");
    }
    let mut t = tips.clone();
    t[0][1] = f64::INFINITY;
    assert_eq!(name(row_fit(&rolls, &t, &[true; 8], 0.003)), "tips");
    // fewer than six valid: no fit, even when the row is longer
    let mut flags = [true; 8];
    flags[0] = false;
    flags[1] = false;
    flags[2] = false;
    assert!(row_fit(&rolls, &tips, &flags, 0.003).unwrap().is_none());
    flags[2] = true;
    assert!(row_fit(&rolls, &tips, &flags, 0.003).unwrap().is_some());
}
