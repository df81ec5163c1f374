//! The servo simulation and the projection: properties over random parameters and commands,
//! and the servo model's closed forms.

use ilc_core::saturation::project;
use ilc_core::servo::Servo;
use proptest::prelude::*;

fn servo(wn: f64, zeta: f64, delay: f64, friction: f64, backlash: f64) -> Servo {
    Servo {
        natural_freq_hz: wn,
        damping: zeta,
        delay_samples: delay,
        rate_limit: 5.0,
        position_min: -1.0,
        position_max: 1.0,
        friction,
        stiction: 1.5 * friction,
        backlash,
        fs_hz: 1000.0,
    }
}

fn command(steps: &[f64]) -> Vec<f64> {
    let mut acc = 0.0;
    steps
        .iter()
        .map(|s| {
            acc += s;
            acc
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn the_output_stays_within_the_limits_and_the_rate(
        steps in prop::collection::vec(-0.02f64..0.02, 1..800),
        wn in 0.5f64..40.0, zeta in 0.1f64..3.0, delay in 0.0f64..60.0,
        friction in 0.0f64..0.01, backlash in 0.0f64..0.02,
    ) {
        let s = servo(wn, zeta, delay, friction, backlash);
        let y = s.simulate(&command(&steps), None, true).unwrap();
        prop_assert_eq!(y.len(), steps.len());
        prop_assert!(y.iter().all(|v| v.is_finite() && (-1.0..=1.0).contains(v)));
        // The motor moves at most rate/fs a sample; the output, behind the gear, no faster.
        prop_assert!(y.windows(2).all(|w| (w[1] - w[0]).abs() <= 5.0 / 1000.0 + 1e-12));
    }

    #[test]
    fn a_whole_sample_of_delay_is_a_shift_by_one_sample(
        steps in prop::collection::vec(-0.01f64..0.01, 2..400),
        wn in 0.5f64..40.0, zeta in 0.1f64..3.0, delay in 0.0f64..20.0,
    ) {
        let u = command(&steps);
        let a = servo(wn, zeta, delay, 0.0, 0.0).simulate(&u, Some(0.0), false).unwrap();
        let b = servo(wn, zeta, delay + 1.0, 0.0, 0.0).simulate(&u, Some(0.0), false).unwrap();
        for k in 1..u.len() {
            prop_assert!((b[k] - a[k - 1]).abs() <= 1e-9 * (1.0 + a[k - 1].abs()));
        }
    }

    #[test]
    fn projection_is_idempotent_and_within_bounds(
        u in prop::collection::vec(-5.0f64..5.0, 1..300), span in 0.1f64..3.0, step in 0.0f64..1.0,
    ) {
        let p = project(&u, -span, span, step).unwrap();
        prop_assert_eq!(&project(&p, -span, span, step).unwrap(), &p);
        prop_assert!(p.iter().all(|v| v.abs() <= span));
        prop_assert!(p.windows(2).all(|w| (w[1] - w[0]).abs() <= step + 1e-12));
    }
}

// Closed forms of the servo model: the linear lag's step response, Coulomb friction as an
// offset of the command, the rate limit as a ramp, backlash as half a gap, the position limits.

use ilc_core::servo::discretise;

/// Unit-step response of `p'' = wn²(1 − p) − 2ζ·wn·p'` from rest, `tau` seconds after the step.
fn lag_step(wn_hz: f64, zeta: f64, tau: f64) -> f64 {
    if tau <= 0.0 {
        return 0.0;
    }
    let w = 2.0 * std::f64::consts::PI * wn_hz;
    if zeta < 1.0 {
        let wd = w * (1.0 - zeta * zeta).sqrt();
        let phase = zeta / (1.0 - zeta * zeta).sqrt();
        1.0 - (-zeta * w * tau).exp() * ((wd * tau).cos() + phase * (wd * tau).sin())
    } else {
        let r = w * (zeta * zeta - 1.0).sqrt();
        let (s1, s2) = (-zeta * w + r, -zeta * w - r);
        1.0 - (s2 * (s1 * tau).exp() - s1 * (s2 * tau).exp()) / (s2 - s1)
    }
}

fn quiet(wn: f64, zeta: f64, delay: f64) -> Servo {
    Servo {
        natural_freq_hz: wn,
        damping: zeta,
        delay_samples: delay,
        rate_limit: 100.0,
        position_min: -10.0,
        position_max: 10.0,
        friction: 0.0,
        stiction: 0.0,
        backlash: 0.0,
        fs_hz: 1000.0,
    }
}

/// A step of `height` at sample `at`, `n` samples long.
fn step_command(n: usize, at: usize, height: f64) -> Vec<f64> {
    (0..n).map(|k| if k < at { 0.0 } else { height }).collect()
}

#[test]
fn the_linear_response_is_the_continuous_lag_sampled_exactly_at_any_delay() {
    // The zero-order hold and the split sample make the simulation exact: the output at
    // sample k is the continuous step response (k − at − delay)/fs seconds after the step,
    // for whole and fractional delays, under- and overdamped (achieved: 1.0e-14).
    for (wn, zeta) in [(6.0, 0.3), (11.0, 1.7)] {
        for delay in [0.0, 3.0, 2.25, 0.6] {
            let s = Servo {
                fs_hz: 800.0,
                ..quiet(wn, zeta, delay)
            };
            let u = step_command(400, 10, 0.7);
            for nonlinear in [false, true] {
                let y = s.simulate(&u, None, nonlinear).unwrap();
                for (k, yk) in y.iter().enumerate() {
                    let tau = (k as f64 - 10.0 - delay) / 800.0;
                    let want = 0.7 * lag_step(wn, zeta, tau);
                    assert!(
                        (yk - want).abs() < 3e-14,
                        "wn {wn} zeta {zeta} delay {delay} k {k}: {yk} vs {want}"
                    );
                }
            }
        }
    }
}

#[test]
fn the_discretisation_splits_the_sample_at_the_delay_fraction() {
    // b_prev + b_cur is the whole sample's input gain whatever the split; the undelayed
    // discretisation puts nothing on the previous command; A is the same (achieved ~1e-16).
    let whole = discretise(6.0, 0.8, 1000.0, 0.0).unwrap();
    assert_eq!(whole.b_prev, nalgebra::Vector2::zeros());
    for fraction in [0.25, 0.5, 0.9] {
        let d = discretise(6.0, 0.8, 1000.0, fraction).unwrap();
        assert_eq!(d.a, whole.a);
        let sum = d.b_prev + d.b_cur;
        assert!((sum - whole.b_cur).norm() < 1e-15, "{fraction}");
        // The later the split, the more of the sample the previous command holds.
        assert!(d.b_prev[0] > 0.0 && d.b_prev[1] > 0.0);
    }
    let early = discretise(6.0, 0.8, 1000.0, 0.25).unwrap();
    let late = discretise(6.0, 0.8, 1000.0, 0.9).unwrap();
    assert!(late.b_prev[1] > early.b_prev[1] && late.b_cur[1] < early.b_cur[1]);
}

#[test]
fn discretisation_arguments_are_checked_naming_them() {
    let name = |r: Result<ilc_core::servo::Discretisation, ilc_core::error::IlcError>| {
        let e = r.unwrap_err().to_string();
        e[..e.find(':').unwrap_or(0)].to_string()
    };
    for bad in [0.0, -1.0, f64::INFINITY, f64::NAN] {
        assert_eq!(name(discretise(bad, 0.8, 1000.0, 0.0)), "natural_freq_hz");
        assert_eq!(name(discretise(6.0, bad, 1000.0, 0.0)), "damping");
        assert_eq!(name(discretise(6.0, 0.8, bad, 0.0)), "fs_hz");
    }
    for bad in [1.0, -0.1, 1.5, f64::NAN, f64::INFINITY] {
        assert_eq!(name(discretise(6.0, 0.8, 1000.0, bad)), "fraction");
    }
    assert!(discretise(6.0, 0.8, 1000.0, 0.999).is_ok());
}

#[test]
fn servo_parameters_are_checked_naming_them() {
    let name = |s: Servo| {
        let e = s.simulate(&[0.0, 0.1], None, true).unwrap_err().to_string();
        e[..e.find(':').unwrap_or(0)].to_string()
    };
    let s = quiet(6.0, 0.8, 2.0);
    for bad in [0.0, -1.0, f64::INFINITY, f64::NAN] {
        assert_eq!(
            name(Servo {
                natural_freq_hz: bad,
                ..s
            }),
            "natural_freq_hz"
        );
        assert_eq!(name(Servo { damping: bad, ..s }), "damping");
        assert_eq!(
            name(Servo {
                rate_limit: bad,
                ..s
            }),
            "rate_limit"
        );
        assert_eq!(name(Servo { fs_hz: bad, ..s }), "fs_hz");
    }
    for bad in [-1e-9, f64::INFINITY, f64::NAN] {
        assert_eq!(
            name(Servo {
                delay_samples: bad,
                ..s
            }),
            "delay_samples"
        );
        assert_eq!(name(Servo { friction: bad, ..s }), "friction");
        assert_eq!(name(Servo { stiction: bad, ..s }), "stiction");
        assert_eq!(name(Servo { backlash: bad, ..s }), "backlash");
    }
    for (lo, hi) in [
        (1.0, 1.0),
        (2.0, 1.0),
        (f64::NEG_INFINITY, 1.0),
        (0.0, f64::NAN),
    ] {
        let bad = Servo {
            position_min: lo,
            position_max: hi,
            ..s
        };
        assert_eq!(name(bad), "position_min", "{lo} {hi}");
    }
    assert_eq!(
        name(Servo {
            delay_samples: 1e9 + 1.0,
            ..s
        }),
        "delay_samples"
    );
    // The boundaries themselves are accepted: zero delay, friction, stiction and backlash,
    // and a delay of exactly 1e9 samples (the start position is held throughout).
    let zero = Servo {
        delay_samples: 0.0,
        ..s
    };
    assert!(zero.simulate(&[0.0, 0.1], None, true).is_ok());
    let far = Servo {
        delay_samples: 1e9,
        ..s
    };
    assert_eq!(
        far.simulate(&[0.2, 0.5, 0.5], None, true).unwrap(),
        vec![0.2; 3]
    );
    // Commands and the start position must be finite; no command gives no output.
    let e = s
        .simulate(&[0.0, f64::NAN], None, true)
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("u:"), "{e}");
    let e = s
        .simulate(&[0.0], Some(f64::INFINITY), true)
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("start:"), "{e}");
    assert!(s.simulate(&[], None, true).unwrap().is_empty());
}

#[test]
fn the_start_defaults_to_the_first_command_and_is_held_through_the_delay() {
    let s = quiet(6.0, 0.8, 5.0);
    let u = step_command(60, 0, 0.4);
    let with_default = s.simulate(&u, None, false).unwrap();
    assert_eq!(with_default, s.simulate(&u, Some(0.4), false).unwrap());
    assert!(with_default.iter().all(|v| (v - 0.4).abs() < 1e-15));
    // From another start, the first `delay` outputs are the start itself.
    let y = s.simulate(&u, Some(-0.3), true).unwrap();
    assert_eq!(&y[..6], &[-0.3; 6]);
    assert!(y[7] > -0.3);
}

#[test]
fn coulomb_friction_offsets_the_command_by_the_balancing_loop_error() {
    // Overdamped, so the velocity never reverses: the motor follows the linear response to
    // the command minus the friction, up and down (achieved: 2.6e-15).
    for height in [0.5, -0.5] {
        let s = Servo {
            friction: 0.02,
            stiction: 0.03,
            ..quiet(6.0, 1.5, 1.0)
        };
        let u = step_command(600, 20, height);
        let y = s.simulate(&u, None, true).unwrap();
        let reach = height - 0.02 * height.signum();
        for (k, yk) in y.iter().enumerate() {
            let want = reach * lag_step(6.0, 1.5, (k as f64 - 21.0) / 1000.0);
            assert!((yk - want).abs() < 8e-15, "{height} k {k}: {yk} vs {want}");
        }
    }
}

#[test]
fn stiction_alone_holds_a_joint_below_the_breakaway() {
    // No Coulomb friction, break-away 0.01: a loop error of 0.008 never moves the joint, one
    // of 0.012 does and then tracks like the frictionless lag.
    let s = Servo {
        stiction: 0.01,
        ..quiet(6.0, 1.5, 0.0)
    };
    let y = s
        .simulate(&step_command(300, 10, 0.008), None, true)
        .unwrap();
    assert!(y.iter().all(|v| *v == 0.0));
    let y = s
        .simulate(&step_command(300, 10, -0.008), None, true)
        .unwrap();
    assert!(y.iter().all(|v| *v == 0.0));
    let y = s
        .simulate(&step_command(300, 10, 0.012), None, true)
        .unwrap();
    for (k, yk) in y.iter().enumerate() {
        let want = 0.012 * lag_step(6.0, 1.5, (k as f64 - 10.0) / 1000.0);
        assert!((yk - want).abs() < 1.5e-16, "k {k}: {yk} vs {want}"); // achieved 4.5e-17
    }
}

#[test]
fn a_joint_whose_velocity_reverses_stops_there_under_friction() {
    // Underdamped (ζ = 0.3) with friction: the motor rises past the command, and where its
    // velocity turns it stops; the loop error there (~0.034) is inside the break-away (0.05),
    // so it stays for good. The stop lies at the overshoot's peak of the response to the
    // command minus friction, within one sample's motion (achieved: 1.07e-5 below the peak).
    let s = Servo {
        friction: 0.002,
        stiction: 0.05,
        ..quiet(6.0, 0.3, 0.0)
    };
    let u = step_command(1000, 10, 0.1);
    let y = s.simulate(&u, None, true).unwrap();
    let peak = 0.098 * (1.0 + (-0.3 * std::f64::consts::PI / (1.0f64 - 0.09).sqrt()).exp());
    let last = y[999];
    assert!(last <= peak && last > peak - 2e-5, "{last} vs peak {peak}");
    let stop = y.iter().position(|v| *v == last).unwrap();
    assert!(y[stop..].iter().all(|v| *v == last));
    // It stopped near the peak time, ~85 ms after the step.
    assert!((80..100).contains(&(stop - 10)), "{stop}");
}

#[test]
fn the_rate_limit_turns_a_large_step_into_a_ramp() {
    // A 50 Hz loop asked to jump by 1 at 2 unit/s: the motor moves 2/fs a sample, up or down,
    // and reaches the target only after 500 samples (achieved: 4.4e-16).
    for (from, to) in [(0.0, 1.0), (0.5, -0.5)] {
        let s = Servo {
            rate_limit: 2.0,
            ..quiet(50.0, 0.9, 0.0)
        };
        let u: Vec<f64> = (0..200).map(|k| if k == 0 { from } else { to }).collect();
        let y = s.simulate(&u, None, true).unwrap();
        let dir = (to - from).signum();
        for (k, yk) in y.iter().enumerate().skip(1) {
            let want = from + dir * 0.002 * (k - 1) as f64;
            assert!((yk - want).abs() < 1.5e-15, "k {k}: {yk} vs {want}");
        }
    }
}

#[test]
fn backlash_keeps_the_output_half_a_gap_behind_in_either_direction() {
    // Overdamped step up then (from a high start) down: the output waits until the motor has
    // taken up half the gap, then trails it by exactly half the gap (achieved: exact).
    let s = Servo {
        backlash: 0.04,
        ..quiet(6.0, 1.5, 0.0)
    };
    for (start, target) in [(0.0, 0.3), (0.3, 0.0)] {
        let u: Vec<f64> = (0..500)
            .map(|k| if k < 10 { start } else { target })
            .collect();
        let y = s.simulate(&u, None, true).unwrap();
        let motor = s.simulate(&u, None, false).unwrap();
        let dir = (target - start).signum();
        for k in 1..500 {
            // The output at k follows the motor after sample k − 1's step.
            let m = motor[k];
            let lag = (m - start) * dir;
            let want = if lag > 0.02 { m - dir * 0.02 } else { start };
            assert!(
                (y[k] - want).abs() < 1e-14,
                "{start}->{target} k {k}: {} vs {want}",
                y[k]
            );
        }
    }
}

#[test]
fn the_output_stops_at_its_limits_while_the_drive_winds_up() {
    let s = Servo {
        position_min: -0.2,
        position_max: 0.25,
        ..quiet(6.0, 1.5, 0.0)
    };
    let up = s.simulate(&step_command(800, 5, 0.6), None, true).unwrap();
    assert_eq!(up[799], 0.25);
    let down = s.simulate(&step_command(800, 5, -0.6), None, true).unwrap();
    assert_eq!(down[799], -0.2);
    // Inside the limits nothing is clipped: the same as the linear model.
    let inside = s.simulate(&step_command(800, 5, 0.1), None, true).unwrap();
    assert_eq!(
        inside,
        s.simulate(&step_command(800, 5, 0.1), None, false).unwrap()
    );
}
