//! Identification of the IRISS error model from tip scans: recovery of known errors within
//! the reported uncertainty, what a grid cannot see, robustness to outliers, the optimal
//! design and the predicted table's uncertainty.

use ilc_core::identify::{
    greedy_design, identify, table_uncertainty, whitened_jacobians, Criterion, ErrorModel,
    IdentifyOptions, Loss, Sample,
};
use ilc_core::kinematic_ilc::{update_point, UpdateOptions};
use ilc_core::{Chain, IrissErrors, IRISS_HOME};
use nalgebra::{DMatrix, DVector, Rotation3, Vector3, Vector4};

/// A seeded normal generator (xorshift64* and Box-Muller): same seed, same draws.
struct Normal(u64);
impl Normal {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        ((self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn draw(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

/// The paper's grid (depth 0..2 mm by 0.5, roll 0..200° by 10°) around home, or one depth.
fn grid(depths: &[f64]) -> Vec<Vector4<f64>> {
    perturbed(depths, 0.0)
}

/// The grid with yaw and pitch moved by up to `spread` rad, as the loop's corrected tables
/// move them (the uncorrected grid holds q1 and q2 at home, and so says nothing about what
/// only their motion shows, such as where their axes miss the RCM).
fn perturbed(depths: &[f64], spread: f64) -> Vec<Vector4<f64>> {
    let home = Vector4::from_row_slice(&IRISS_HOME);
    let mut q = Vec::new();
    for (i, &d) in depths.iter().enumerate() {
        for r in 0..=20 {
            let phase = 0.7 * r as f64 + 1.3 * i as f64;
            let (a, b) = (spread * phase.sin(), spread * (1.7 * phase).cos());
            q.push(home + Vector4::new(a, b, d, (10.0 * r as f64).to_radians()));
        }
    }
    q
}

const DEPTHS: [f64; 5] = [0.0, 0.5, 1.0, 1.5, 2.0];

/// The default true robot seen through a registration off by ~1 mrad and ~15 µm.
fn truth_theta(model: &ErrorModel) -> Vec<f64> {
    let mut t = model.theta_of(&IrissErrors::DEFAULT);
    if model.registration {
        t[17..23].copy_from_slice(&[6e-4, -9e-4, 4e-4, 0.012, -0.008, 0.015]);
    }
    t
}

fn scans(
    model: &ErrorModel,
    theta: &[f64],
    q: &[Vector4<f64>],
    noise_mm: f64,
    seed: u64,
) -> Vec<Sample> {
    let mut rng = Normal(seed);
    let t = vec![0.0; q.len()];
    model
        .predict(theta, q, &t)
        .unwrap()
        .into_iter()
        .zip(q)
        .map(|(m, q)| Sample {
            q: *q,
            tip_mm: m + Vector3::new(rng.draw(), rng.draw(), rng.draw()) * noise_mm,
            time: 0.0,
        })
        .collect()
}

fn index(model: &ErrorModel, name: &str) -> usize {
    model.params().iter().position(|p| p.name == name).unwrap()
}

#[test]
fn known_errors_are_recovered_within_the_reported_uncertainty() {
    for registration in [false, true] {
        let model = ErrorModel::new(20.0, registration, false).unwrap();
        let truth = truth_theta(&model);
        let samples = scans(&model, &truth, &perturbed(&DEPTHS, 0.05), 3e-3, 7);
        let fit = identify(&model, &samples, &IdentifyOptions::default()).unwrap();
        assert!(fit.converged);
        let std = fit.std();
        let mut resolved = 0;
        for (i, info) in model.params().iter().enumerate() {
            if std[i] < info.typical {
                resolved += 1;
                let z = (fit.theta[i] - truth[i]) / std[i];
                assert!(z.abs() < 4.0, "{}: off by {z:.2} sigma", info.name);
            }
        }
        // What these poses resolve: the yaw and pitch offsets, where their axes miss the RCM, the q3
        // scale (achieved: 7 without the registration; 6, three of them the registration's, with it)
        assert!(resolved >= 6, "only {resolved} parameters resolved");
        // The noise it reports is the noise that was added, 3 um per axis, to within the spread
        // of an estimate from 105 scans (7 %; achieved 2.5-3.3 um, unbiased over 30 seeds).
        for a in 0..3 {
            assert!(
                (fit.noise_mm[a] / 3e-3 - 1.0).abs() < 0.25,
                "noise {:?}",
                fit.noise_mm
            );
        }
    }
}

#[test]
fn the_lateral_tip_offset_is_one_identifiable_sum_of_three_parameters() {
    let model = ErrorModel::new(20.0, false, false).unwrap();
    let truth = truth_theta(&model);
    let samples = scans(&model, &truth, &grid(&DEPTHS), 3e-3, 11);
    let fit = identify(&model, &samples, &IdentifyOptions::default()).unwrap();
    // Each of q4_axis_offset, q4_axis_tilt and tool_tip_offset alone is not resolved ...
    let std = fit.std();
    for name in [
        "q4_axis_offset_mm[0]",
        "q4_axis_tilt_rad[0]",
        "tool_tip_offset_mm[0]",
        "tool_tilt_rad[0]",
    ] {
        let i = index(&model, name);
        assert!(
            std[i] > model.params()[i].typical,
            "{name} resolved: std {}",
            std[i]
        );
    }
    // ... but the tip's lateral offset in the roll frame they add up to is (to ~ the noise),
    // up to the q4 zero that turns it.
    let lateral = |t: &[f64]| {
        let e = model.errors(t).unwrap();
        let v = Vector3::new(
            e.q4_axis_offset_mm[0] + 20.0 * e.q4_axis_tilt_rad[1] + e.tool_tip_offset_mm[0],
            e.q4_axis_offset_mm[1] - 20.0 * e.q4_axis_tilt_rad[0] + e.tool_tip_offset_mm[1],
            0.0,
        );
        Rotation3::from_axis_angle(&Vector3::z_axis(), e.joint_offsets[3]) * v
    };
    let err = (lateral(&fit.theta) - lateral(&truth)).norm();
    assert!(err < 3e-3, "lateral offset off by {err} mm"); // achieved ~0.4 um
                                                           // and the smallest singular values say so: at least 5 combinations below 1
    let weak = fit.singular_values.iter().filter(|s| **s < 1.0).count();
    assert!(weak >= 5, "singular values {:?}", fit.singular_values);
}

#[test]
fn a_grid_with_a_single_depth_cannot_see_the_q3_scale() {
    let model = ErrorModel::new(20.0, false, false).unwrap();
    let truth = truth_theta(&model);
    let i = index(&model, "q3_scale");
    let one = identify(
        &model,
        &scans(&model, &truth, &grid(&[1.0]), 3e-3, 3),
        &IdentifyOptions::default(),
    )
    .unwrap();
    let all = identify(
        &model,
        &scans(&model, &truth, &grid(&DEPTHS), 3e-3, 3),
        &IdentifyOptions::default(),
    )
    .unwrap();
    let typical = model.params()[i].typical;
    // One depth: the prior's width (3 typical errors) is all it knows; achieved 3.0.
    assert!(
        one.std()[i] > 0.9 * IdentifyOptions::default().prior_scale * typical,
        "one depth: std {}",
        one.std()[i]
    );
    // Five depths: resolved (achieved 0.03 typical).
    assert!(
        all.std()[i] < 0.3 * typical,
        "five depths: std {}",
        all.std()[i]
    );
    // The unobservable direction of the single depth involves the q3 scale.
    let weakest = one
        .singular_values
        .iter()
        .enumerate()
        .filter(|(_, s)| **s < 1.0)
        .map(|(k, _)| one.directions[(i, k)].abs())
        .fold(0.0, f64::max);
    assert!(
        weakest > 0.5,
        "q3_scale is not in an unobservable direction ({weakest})"
    );
}

#[test]
fn the_huber_loss_sets_outliers_aside_where_least_squares_is_pulled_by_them() {
    let model = ErrorModel::new(20.0, true, false).unwrap();
    let truth = truth_theta(&model);
    let q = grid(&DEPTHS);
    let mut samples = scans(&model, &truth, &q, 3e-3, 5);
    for (k, s) in samples.iter_mut().enumerate().filter(|(k, _)| k % 17 == 3) {
        s.tip_mm += Vector3::new(0.3, -0.2, 0.25) * (1.0 + k as f64 / 100.0); // a mis-segmented scan
    }
    let truth_tips = model.predict(&truth, &q, &vec![0.0; q.len()]).unwrap();
    let rms = |theta: &[f64]| {
        let p = model.predict(theta, &q, &vec![0.0; q.len()]).unwrap();
        (p.iter()
            .zip(&truth_tips)
            .map(|(a, b)| (a - b).norm_squared())
            .sum::<f64>()
            / q.len() as f64)
            .sqrt()
    };
    let huber = identify(&model, &samples, &IdentifyOptions::default()).unwrap();
    let squared = identify(
        &model,
        &samples,
        &IdentifyOptions {
            loss: Loss::Squared,
            ..Default::default()
        },
    )
    .unwrap();
    // achieved: Huber 1.2 um, least squares 53 um from the true measurements
    assert!(rms(&huber.theta) < 3e-3, "huber {}", rms(&huber.theta));
    assert!(rms(&squared.theta) > 10.0 * rms(&huber.theta));
    let outliers: Vec<usize> = (0..q.len()).filter(|k| k % 17 == 3).collect();
    assert!(
        outliers.iter().all(|&k| huber.weights[k] < 0.1),
        "outlier weights"
    );
}

#[test]
fn exact_scans_are_explained_exactly() {
    let model = ErrorModel::new(20.0, true, false).unwrap();
    let truth = truth_theta(&model);
    let fit = identify(
        &model,
        &scans(&model, &truth, &grid(&DEPTHS), 0.0, 1),
        &IdentifyOptions::default(),
    )
    .unwrap();
    let worst = fit
        .residuals_mm
        .iter()
        .map(|r| r.norm())
        .fold(0.0, f64::max);
    assert!(worst < 1e-7, "residual {worst} mm");
}

fn prior_information(model: &ErrorModel) -> DMatrix<f64> {
    let p = model.n_params();
    DMatrix::identity(p, p) / 100.0
}

#[test]
fn a_d_optimal_design_beats_every_regular_subset_of_the_same_size() {
    let model = ErrorModel::new(20.0, true, false).unwrap();
    let q = grid(&DEPTHS);
    let theta = vec![0.0; model.n_params()];
    let g = whitened_jacobians(
        &model,
        &theta,
        &q,
        &vec![0.0; q.len()],
        &Vector3::repeat(3e-3),
    )
    .unwrap();
    let info = prior_information(&model);
    let k = 15;
    let design = greedy_design(
        &g,
        &info,
        k,
        &Criterion::DOptimal,
        &vec![true; q.len()],
        false,
    )
    .unwrap();
    assert_eq!(design.chosen.len(), k);
    let log_det = |idx: &[usize]| {
        let mut m = info.clone();
        for &c in idx {
            m += g[c].transpose() * &g[c];
        }
        m.determinant().ln()
    };
    let chosen = log_det(&design.chosen);
    // every 7th point (a spread-out regular subset), and each of its shifts
    for shift in 0..7 {
        let regular: Vec<usize> = (0..k).map(|i| (shift + 7 * i) % q.len()).collect();
        assert!(chosen > log_det(&regular), "shift {shift}");
    }
    // the gains fall (diminishing returns of a submodular criterion)
    assert!(design.gains.windows(2).all(|w| w[1] <= w[0] + 1e-9));
    // the design spans more than one depth (else the q3 scale is invisible)
    let depths: std::collections::BTreeSet<usize> = design.chosen.iter().map(|c| c / 21).collect();
    assert!(depths.len() >= 2, "depths {depths:?}");
}

/// The table of `chain` holding the tip of each depth's first roll (q4 kept).
fn solve_table(chain: &Chain, q: &[Vector4<f64>]) -> Vec<Vector4<f64>> {
    q.iter()
        .map(|qi| {
            let mut qr = *qi;
            qr[3] = IRISS_HOME[3];
            let target = chain.tip(qr.as_slice()).unwrap();
            let e = target - chain.tip(qi.as_slice()).unwrap();
            update_point(chain, qi, &e, &UpdateOptions::default())
                .unwrap()
                .q
        })
        .collect()
}

#[test]
fn the_table_uncertainty_predicts_the_true_error_of_robots_drawn_from_the_prior() {
    // Robots drawn from the prior the identification assumes, identified from 40 of the 105
    // grid points: the mean square true table error of the identified model, over the draws,
    // is what the uncertainty predicts.
    let model = ErrorModel::new(20.0, false, false).unwrap();
    let options = IdentifyOptions::default();
    let q = grid(&DEPTHS);
    let q_ref: Vec<Vector4<f64>> = q
        .iter()
        .map(|qi| Vector4::new(IRISS_HOME[0], IRISS_HOME[1], qi[2], IRISS_HOME[3]))
        .collect();
    let mut rng = Normal(99);
    let (mut true_ms, mut predicted_ms) = (0.0, 0.0);
    for draw in 0..8 {
        let truth: Vec<f64> = model
            .params()
            .iter()
            .map(|p| options.prior_scale * p.typical * rng.draw())
            .collect();
        let picked: Vec<Vector4<f64>> = q
            .iter()
            .copied()
            .skip(draw % 3)
            .step_by(3)
            .take(40)
            .collect();
        let fit = identify(
            &model,
            &scans(&model, &truth, &picked, 3e-3, draw as u64 + 1),
            &options,
        )
        .unwrap();
        let chain = model.chain(&fit.theta).unwrap();
        let table = solve_table(&chain, &q);
        let u = table_uncertainty(&model, &fit.theta, &fit.covariance, &table, &q_ref).unwrap();
        let per_point: f64 = u.covariance.iter().map(|c| c.trace()).sum::<f64>() / q.len() as f64;
        assert!(
            (per_point - u.mean_square_mm2).abs() < 1e-9 * per_point,
            "{per_point} vs {}",
            u.mean_square_mm2
        );
        let true_chain = model.chain(&truth).unwrap();
        true_ms += table
            .iter()
            .zip(&q_ref)
            .map(|(t, r)| {
                (true_chain.tip(t.as_slice()).unwrap() - true_chain.tip(r.as_slice()).unwrap())
                    .norm_squared()
            })
            .sum::<f64>()
            / q.len() as f64;
        predicted_ms += u.mean_square_mm2;
    }
    let ratio = (true_ms / predicted_ms).sqrt();
    // achieved: 0.85
    assert!(
        ratio > 0.6 && ratio < 1.6,
        "true RMS / predicted RMS = {ratio:.3}"
    );
}

mod no_panic {
    //! Arbitrary inputs (NaN, ±inf, huge, empty, mismatched) give an `Err` or an `Ok`, never
    //! a panic.
    use super::*;
    use proptest::prelude::*;
    use std::panic::{catch_unwind, AssertUnwindSafe};

    fn value() -> impl Strategy<Value = f64> {
        prop_oneof![
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(-1e308),
            Just(0.0),
            -3.0..3.0f64,
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, rng_seed: proptest::test_runner::RngSeed::Fixed(14), ..ProptestConfig::default() })]

        #[test]
        fn no_entry_point_panics(v in prop::collection::vec(value(), 0..40), k in 0usize..6, reg in any::<bool>()) {
            let model = ErrorModel::new(20.0, reg, false).unwrap();
            let q: Vec<Vector4<f64>> = v.chunks_exact(4).map(Vector4::from_row_slice).collect();
            let samples: Vec<Sample> = q.iter().zip(v.iter().cycle()).map(|(q, t)| Sample { q: *q, tip_mm: Vector3::repeat(*t), time: *t }).collect();
            let theta: Vec<f64> = v.iter().copied().chain(std::iter::repeat(0.0)).take(model.n_params() + k % 2).collect();
            let r = catch_unwind(AssertUnwindSafe(|| {
                let _ = identify(&model, &samples, &IdentifyOptions::default());
                let _ = model.predict(&theta, &q, &vec![0.0; q.len() + k % 2]);
                let _ = model.tip_jacobians(&theta, &q);
                let g = whitened_jacobians(&model, &vec![0.0; model.n_params()], &q, &vec![0.0; q.len()], &Vector3::repeat(v.first().copied().unwrap_or(1e-3)));
                if let Ok(g) = g {
                    let p = model.n_params();
                    let info = DMatrix::from_fn(p, p, |i, j| if i == j { v.get(i).copied().unwrap_or(1.0) } else { 0.0 });
                    let _ = greedy_design(&g, &info, k, &Criterion::DOptimal, &vec![true; g.len() + k % 2], k % 3 == 0);
                    let _ = greedy_design(&g, &info, k, &Criterion::Table(DMatrix::identity(p, p + k % 2)), &vec![true; g.len()], false);
                }
                let cov = DMatrix::from_fn(model.n_params(), model.n_params(), |i, j| if i == j { v.get(j).copied().unwrap_or(1.0) } else { 0.0 });
                let _ = table_uncertainty(&model, &theta, &cov, &q, &q[..q.len().saturating_sub(k % 2)]);
            }));
            prop_assert!(r.is_ok(), "an entry point panicked");
        }
    }
}

#[test]
fn losses_are_found_by_name_with_their_defaults() {
    use ilc_core::identify::loss::{CAUCHY_C, HUBER_K};
    assert_eq!(Loss::named("squared", None).unwrap(), Loss::Squared);
    assert_eq!(Loss::named("huber", None).unwrap(), Loss::Huber(HUBER_K));
    assert_eq!(Loss::named("huber", Some(1.5)).unwrap(), Loss::Huber(1.5));
    assert_eq!(Loss::named("cauchy", None).unwrap(), Loss::Cauchy(CAUCHY_C));
    assert_eq!(Loss::named("cauchy", Some(0.5)).unwrap(), Loss::Cauchy(0.5));
    assert_eq!((HUBER_K, CAUCHY_C), (2.8, 2.4));
    let e = Loss::named("tukey", None).unwrap_err();
    assert!(e.to_string().starts_with("loss"), "{e}");
}

#[test]
fn each_loss_has_its_documented_value_and_weight() {
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-15 * b.abs().max(1.0);
    for u in [0.0, 0.7, 2.0, 5.0] {
        assert!(close(Loss::Squared.rho(u), 0.5 * u * u));
        assert_eq!(Loss::Squared.weight(u), 1.0);
    }
    let h = Loss::Huber(2.0);
    assert!(close(h.rho(1.5), 1.125));
    assert!(close(h.rho(2.0), 2.0), "continuous at k");
    assert!(close(h.rho(5.0), 2.0 * (5.0 - 1.0)));
    assert_eq!(h.weight(1.5), 1.0);
    assert_eq!(h.weight(2.0), 1.0);
    assert!(close(h.weight(5.0), 0.4));
    let c = Loss::Cauchy(2.0);
    assert!(close(c.rho(0.0), 0.0));
    assert!(close(c.rho(2.0), 2.0 * 2.0_f64.ln()));
    assert!(close(c.rho(6.0), 2.0 * 10.0_f64.ln()));
    assert!(close(c.weight(2.0), 0.5));
    assert!(close(c.weight(6.0), 0.1));
    assert!(close(c.weight(0.0), 1.0));
}

#[test]
fn the_consistency_factor_is_the_kept_share_of_a_gaussian_variance() {
    // E[w(u) u²]/3 for u ~ χ₃: 1 for least squares; Huber in closed form
    // (3 F_χ²₅(k²) + k √(2/π) (k² + 2) e^(−k²/2)) / 3; Cauchy by a fine quadrature
    for (loss, want) in [
        (Loss::Squared, 1.0),
        (Loss::Huber(2.8), 0.980_114_229_717_581_7),
        (Loss::Huber(1.0), 0.521_375_675_790_990_4),
        (Loss::Cauchy(2.4), 0.576_549_848_239_026_6),
        (Loss::Cauchy(1.0), 0.218_559_847_472_926_5),
    ] {
        let got = loss.consistency();
        // achieved 1.9e-12 for Huber 2.8 (Simpson's rule across its kink), 1e-14 or less else
        assert!((got - want).abs() < 6e-12, "{loss:?}: {got} vs {want}");
    }
}

#[test]
fn bad_losses_and_options_are_refused_by_name() {
    let model = ErrorModel::new(20.0, false, false).unwrap();
    let q = grid(&[0.0]);
    let s = scans(&model, &[0.0; 17], &q[..6], 0.0, 1);
    let name = |o: IdentifyOptions| match identify(&model, &s, &o) {
        Err(ilc_core::IlcError::Value { name, .. }) => name,
        Err(ilc_core::IlcError::Shape { name, .. }) => name,
        other => panic!("expected an error, got {:?}", other.map(|f| f.theta)),
    };
    for loss in [
        Loss::Huber(0.0),
        Loss::Huber(f64::NAN),
        Loss::Cauchy(-1.0),
        Loss::Cauchy(f64::INFINITY),
    ] {
        assert_eq!(
            name(IdentifyOptions {
                loss,
                ..Default::default()
            }),
            "loss"
        );
    }
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let o = IdentifyOptions::default;
        assert_eq!(
            name(IdentifyOptions {
                prior_scale: bad,
                ..o()
            }),
            "prior_scale"
        );
        assert_eq!(
            name(IdentifyOptions {
                tolerance: bad,
                ..o()
            }),
            "tolerance"
        );
        assert_eq!(
            name(IdentifyOptions {
                min_noise_mm: bad,
                ..o()
            }),
            "min_noise_mm"
        );
    }
    assert_eq!(
        name(IdentifyOptions {
            max_iterations: 0,
            ..Default::default()
        }),
        "max_iterations"
    );
    assert_eq!(
        name(IdentifyOptions {
            start: Some(vec![0.0; 16]),
            ..Default::default()
        }),
        "theta"
    );
    let e = identify(&model, &[], &IdentifyOptions::default()).unwrap_err();
    assert!(e.to_string().starts_with("samples"), "{e}");
    let mut bad = s.clone();
    bad[2].tip_mm[1] = f64::NAN;
    let e = identify(&model, &bad, &IdentifyOptions::default()).unwrap_err();
    assert!(e.to_string().starts_with("tips_mm"), "{e}");
}

#[test]
fn an_error_model_counts_names_and_orders_its_parameters() {
    for (reg, drift, p) in [(false, false, 17), (true, false, 23), (true, true, 26)] {
        let m = ErrorModel::new(20.0, reg, drift).unwrap();
        assert_eq!(m.n_params(), p);
        let params = m.params();
        assert_eq!(params.len(), p);
        assert_eq!(params[0].name, "joint_offsets[0]");
        assert_eq!(params[8].name, "q3_scale");
        assert_eq!(params[16].name, "tool_tilt_rad[1]");
        if reg {
            assert_eq!(params[17].name, "registration_rotation[0]");
            assert_eq!(params[22].name, "registration_translation_mm[2]");
        }
        if drift {
            assert_eq!(params[23].name, "registration_drift_mm[0]");
            assert_eq!(params[25].unit, "mm/time");
        }
        assert!(params.iter().all(|i| i.typical > 0.0));
    }
    for bad in [0.0, -20.0, f64::NAN, f64::INFINITY] {
        let e = ErrorModel::new(bad, false, false).unwrap_err();
        assert!(e.to_string().starts_with("tip_distance_mm"), "{e}");
    }
    let e = ErrorModel::new(20.0, false, true).unwrap_err();
    assert!(e.to_string().starts_with("drift"), "{e}");
}

#[test]
fn theta_maps_to_the_kinematic_errors_and_back() {
    let m = ErrorModel::new(20.0, true, true).unwrap();
    let theta: Vec<f64> = (0..26).map(|i| (i as f64 + 1.0) / 1000.0).collect();
    let e = m.errors(&theta).unwrap();
    assert_eq!(e.joint_offsets, [1e-3, 2e-3, 3e-3, 4e-3]);
    assert_eq!(e.q1_axis_offset_mm, [5e-3, 6e-3]);
    assert_eq!(e.q2_axis_offset_mm, [7e-3, 8e-3]);
    assert_eq!(e.q3_scale, 1.0 + 9e-3);
    assert_eq!(e.q4_axis_offset_mm, [10e-3, 11e-3]);
    assert_eq!(e.q4_axis_tilt_rad, [12e-3, 13e-3]);
    assert_eq!(e.tool_tip_offset_mm, [14e-3, 15e-3]);
    assert_eq!(e.tool_tilt_rad, [16e-3, 17e-3]);
    let back = m.theta_of(&e);
    assert_eq!(back.len(), 26);
    for i in 0..17 {
        if i == 8 {
            // q3_scale goes through 1 + t and back (achieved 1.1e-16)
            assert!((back[i] - theta[i]).abs() < 3e-16, "{}", back[i]);
        } else {
            assert_eq!(back[i], theta[i], "{i}");
        }
    }
    assert!(back[17..].iter().all(|v| *v == 0.0));
    let name = |r: ilc_core::error::Result<ilc_core::IrissErrors>| match r {
        Err(ilc_core::IlcError::Shape { name, .. })
        | Err(ilc_core::IlcError::Value { name, .. }) => name,
        other => panic!("expected an error, got {other:?}"),
    };
    assert_eq!(name(m.errors(&theta[..25])), "theta");
    let mut nan = theta.clone();
    nan[20] = f64::NAN;
    assert_eq!(name(m.errors(&nan)), "theta");
    assert!(m.check_theta(&theta).is_ok());
    assert!(m.registration(&nan).is_err());
}

#[test]
fn the_registration_part_of_theta_rotates_shifts_and_drifts_the_tip() {
    let m = ErrorModel::new(20.0, true, true).unwrap();
    let mut theta = vec![0.0; 26];
    theta[17..26].copy_from_slice(&[0.01, -0.02, 0.03, 0.1, -0.2, 0.3, 0.004, 0.005, -0.006]);
    let reg = m.registration(&theta).unwrap();
    let rot = Rotation3::new(Vector3::new(0.01, -0.02, 0.03));
    assert!((reg.rotation.matrix() - rot.matrix()).norm() < 1e-15);
    assert_eq!(reg.translation_mm, Vector3::new(0.1, -0.2, 0.3));
    assert_eq!(reg.drift_mm, Vector3::new(0.004, 0.005, -0.006));
    let p = Vector3::new(1.0, -2.0, 19.0);
    let want = rot * p + Vector3::new(0.1, -0.2, 0.3) + Vector3::new(0.004, 0.005, -0.006) * 2.5;
    assert!((reg.apply(&p, 2.5) - want).norm() < 1e-14);
    // the measurement is the true tip through that registration
    let q = grid(&[0.5]);
    let time: Vec<f64> = (0..q.len()).map(|i| 0.1 * i as f64).collect();
    let tips = m.tips(&theta, &q).unwrap();
    let chain = m.chain(&theta).unwrap();
    let measured = m.predict(&theta, &q, &time).unwrap();
    for i in 0..q.len() {
        assert_eq!(tips[i], chain.tip(q[i].as_slice()).unwrap());
        assert!((measured[i] - reg.apply(&tips[i], time[i])).norm() < 1e-14);
    }
    // a model without registration reads none of it
    let plain = ErrorModel::new(20.0, false, false).unwrap();
    let r0 = plain.registration(&theta[..17]).unwrap();
    assert_eq!(r0.rotation, Rotation3::identity());
    assert_eq!(
        (r0.translation_mm, r0.drift_mm),
        (Vector3::zeros(), Vector3::zeros())
    );
    let no_drift = ErrorModel::new(20.0, true, false).unwrap();
    let r1 = no_drift.registration(&theta[..23]).unwrap();
    assert_eq!(
        (r1.translation_mm, r1.drift_mm),
        (Vector3::new(0.1, -0.2, 0.3), Vector3::zeros())
    );
}

#[test]
fn poses_and_times_are_checked_by_name() {
    let m = ErrorModel::new(20.0, true, true).unwrap();
    let theta = vec![0.0; 26];
    let mut q = grid(&[0.0])[..4].to_vec();
    let name = |r: ilc_core::error::Result<Vec<Vector3<f64>>>| match r {
        Err(ilc_core::IlcError::Shape { name, .. })
        | Err(ilc_core::IlcError::Value { name, .. }) => name,
        other => panic!("expected an error, got {other:?}"),
    };
    assert_eq!(name(m.predict(&theta, &q, &[0.0; 3])), "time");
    assert_eq!(
        name(m.predict(&theta, &q, &[0.0, 1.0, f64::NAN, 0.0])),
        "time"
    );
    q[2][1] = f64::INFINITY;
    assert_eq!(name(m.tips(&theta, &q)), "q");
    assert_eq!(name(m.predict(&theta, &q, &[0.0; 4])), "q");
    assert!(m.tip_jacobians(&theta, &q).is_err());
    assert!(m.measurement_jacobians(&theta, &q, &[0.0; 4]).is_err());
    assert!(m.measurement_jacobians(&theta, &q[..2], &[0.0; 3]).is_err());
}

#[test]
fn measurement_jacobians_are_the_derivatives_of_the_prediction() {
    let m = ErrorModel::new(20.0, true, true).unwrap();
    let mut theta = m.theta_of(&IrissErrors::DEFAULT);
    theta[17..26].copy_from_slice(&[
        6e-4, -9e-4, 4e-4, 0.012, -0.008, 0.015, 0.002, -0.001, 0.003,
    ]);
    let q = perturbed(&[0.0, 1.5], 0.02)[..5].to_vec();
    let time = [0.0, 0.5, 1.0, 2.0, 3.0];
    let jm = m.measurement_jacobians(&theta, &q, &time).unwrap();
    let jt = m.tip_jacobians(&theta, &q).unwrap();
    assert_eq!((jm.len(), jm[0].ncols(), jt[0].ncols()), (5, 26, 26));
    let params = m.params();
    let mut worst: f64 = 0.0;
    for (c, info) in params.iter().enumerate() {
        // a five-point difference with a step 20x the model's, an independent estimate
        let h = 2e-2 * info.typical;
        let at = |d: f64| {
            let mut t = theta.clone();
            t[c] += d;
            (m.predict(&t, &q, &time).unwrap(), m.tips(&t, &q).unwrap())
        };
        let (p2, t2) = at(2.0 * h);
        let (p1, t1) = at(h);
        let (m1, u1) = at(-h);
        let (m2, u2) = at(-2.0 * h);
        for k in 0..5 {
            let dm = (-p2[k] + p1[k] * 8.0 - m1[k] * 8.0 + m2[k]) / (12.0 * h);
            let dt = (-t2[k] + t1[k] * 8.0 - u1[k] * 8.0 + u2[k]) / (12.0 * h);
            // compare in units of the parameter's typical size (mm per typical error)
            worst = worst.max((jm[k].column(c) - dm).norm() * info.typical);
            worst = worst.max((jt[k].column(c) - dt).norm() * info.typical);
            if c >= 17 {
                assert_eq!(
                    jt[k].column(c).norm(),
                    0.0,
                    "registration moves no true tip"
                );
            }
        }
    }
    // achieved 9.4e-12 mm per typical error
    assert!(worst < 3e-11, "worst {worst}");
    // the drift's columns are the time, the translation's the identity
    for k in 0..5 {
        for a in 0..3 {
            assert!((jm[k][(a, 20 + a)] - 1.0).abs() < 1e-9);
            assert!((jm[k][(a, 23 + a)] - time[k]).abs() < 1e-9);
        }
    }
}

fn row(a: f64, b: f64) -> nalgebra::Matrix3xX<f64> {
    nalgebra::Matrix3xX::from_row_slice(&[a, b, 0.0, 0.0, 0.0, 0.0])
}

#[test]
fn a_d_optimal_design_takes_the_largest_log_det_gain_and_updates_the_covariance() {
    // Σ = I: gains ln(1 + |g|²): 2 (ln 5) first; then Σ = diag(1/5, 1), so the second axis
    // (ln 2) beats the first one again (ln 1.2) and the first one repeated (ln 1.8)
    let cands = [row(1.0, 0.0), row(2.0, 0.0), row(0.0, 1.0)];
    let info = DMatrix::identity(2, 2);
    for repeats in [false, true] {
        let d = greedy_design(&cands, &info, 2, &Criterion::DOptimal, &[true; 3], repeats).unwrap();
        assert_eq!(d.chosen, vec![1, 2]);
        assert!((d.gains[0] - 5f64.ln()).abs() < 1e-14 && (d.gains[1] - 2f64.ln()).abs() < 1e-14);
        let want = DMatrix::from_row_slice(2, 2, &[0.2, 0.0, 0.0, 0.5]);
        assert!((&d.covariance - want).norm() < 1e-15, "{}", d.covariance);
    }
    // without repeats every candidate once, then no more; with repeats the best again
    let d = greedy_design(&cands, &info, 5, &Criterion::DOptimal, &[true; 3], false).unwrap();
    assert_eq!(d.chosen, vec![1, 2, 0]);
    let d = greedy_design(&cands[..1], &info, 3, &Criterion::DOptimal, &[true], true).unwrap();
    assert_eq!(d.chosen, vec![0, 0, 0]);
    // ln(1 + 1) + ln(1 + 1/2) + ln(1 + 1/3): each scan adds less
    assert!(
        (d.gains[2] - (4.0f64 / 3.0).ln()).abs() < 1e-14,
        "{:?}",
        d.gains
    );
    // an excluded candidate is never chosen
    let d = greedy_design(
        &cands,
        &info,
        2,
        &Criterion::DOptimal,
        &[true, false, true],
        false,
    )
    .unwrap();
    assert_eq!(d.chosen, vec![2, 0]);
    let d = greedy_design(&cands, &info, 0, &Criterion::DOptimal, &[true; 3], false).unwrap();
    assert!(d.chosen.is_empty() && d.gains.is_empty() && d.covariance == info);
}

#[test]
fn a_table_design_takes_the_largest_drop_of_the_table_error() {
    // A = diag(1, 0): only the first parameter matters. Gains tr((I + GΣGᵀ)⁻¹ GΣAΣGᵀ):
    // 1/2, 4/5, 0 first; then with Σ = diag(1/5, 1): 0.04/1.2 for the first, 0 for the third
    let cands = [row(1.0, 0.0), row(2.0, 0.0), row(0.0, 1.0)];
    let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 0.0]);
    let d = greedy_design(
        &cands,
        &DMatrix::identity(2, 2),
        2,
        &Criterion::Table(a),
        &[true; 3],
        false,
    )
    .unwrap();
    assert_eq!(d.chosen, vec![1, 0]);
    assert!(
        (d.gains[0] - 0.8).abs() < 1e-15 && (d.gains[1] - 0.04 / 1.2).abs() < 1e-15,
        "{:?}",
        d.gains
    );
}

#[test]
fn design_inputs_are_checked_by_name() {
    let cands = [row(1.0, 0.0), row(2.0, 0.0)];
    let info = DMatrix::identity(2, 2);
    let name = |r: ilc_core::error::Result<ilc_core::identify::Design>| match r {
        Err(ilc_core::IlcError::Shape { name, .. }) => name,
        other => panic!("expected a shape error, got {other:?}"),
    };
    assert_eq!(
        name(greedy_design(
            &cands,
            &DMatrix::identity(3, 3),
            1,
            &Criterion::DOptimal,
            &[true; 2],
            false
        )),
        "candidates"
    );
    assert_eq!(
        name(greedy_design(
            &cands,
            &DMatrix::zeros(2, 3),
            1,
            &Criterion::DOptimal,
            &[true; 2],
            false
        )),
        "candidates"
    );
    assert_eq!(
        name(greedy_design(
            &cands,
            &info,
            1,
            &Criterion::DOptimal,
            &[true; 3],
            false
        )),
        "available"
    );
    assert_eq!(
        name(greedy_design(
            &cands,
            &info,
            1,
            &Criterion::Table(DMatrix::identity(3, 3)),
            &[true; 2],
            false
        )),
        "table_weight"
    );
    let singular = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 0.0]);
    assert!(matches!(
        greedy_design(
            &cands,
            &singular,
            1,
            &Criterion::DOptimal,
            &[true; 2],
            false
        ),
        Err(ilc_core::IlcError::Numerical { .. })
    ));
}

#[test]
fn whitened_jacobians_scale_by_the_noise_and_the_typical_sizes() {
    let model = ErrorModel::new(20.0, true, false).unwrap();
    let theta = vec![0.0; 23];
    let q = grid(&[1.0])[..3].to_vec();
    let t = [0.0; 3];
    let noise = Vector3::new(0.002, 0.004, 0.01);
    let g = whitened_jacobians(&model, &theta, &q, &t, &noise).unwrap();
    let j = model.measurement_jacobians(&theta, &q, &t).unwrap();
    let params = model.params();
    for k in 0..3 {
        for (c, info) in params.iter().enumerate() {
            for a in 0..3 {
                let want = j[k][(a, c)] * info.typical / noise[a];
                assert!((g[k][(a, c)] - want).abs() <= 1e-15 * want.abs().max(1.0));
            }
        }
    }
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let mut n = noise;
        n[1] = bad;
        let e = whitened_jacobians(&model, &theta, &q, &t, &n).unwrap_err();
        assert!(e.to_string().starts_with("noise_mm"), "{e}");
    }
}

#[test]
fn the_table_uncertainty_is_the_covariance_carried_through_each_points_difference() {
    let model = ErrorModel::new(20.0, false, false).unwrap();
    let theta = model.theta_of(&IrissErrors::DEFAULT);
    let q_ref = perturbed(&[0.5], 0.0)[..4].to_vec();
    let q_table: Vec<Vector4<f64>> = q_ref
        .iter()
        .enumerate()
        .map(|(i, q)| q + Vector4::new(0.01 * i as f64, -0.02, 0.1, 0.0))
        .collect();
    let params = model.params();
    let p = params.len();
    let cov = DMatrix::from_fn(p, p, |i, j| {
        let s = params[i].typical * params[j].typical;
        if i == j {
            s
        } else {
            0.3 * s * ((i + j) as f64).cos() / p as f64
        }
    });
    let u = table_uncertainty(&model, &theta, &cov, &q_table, &q_ref).unwrap();
    let g = model.tip_jacobians(&theta, &q_table).unwrap();
    let gr = model.tip_jacobians(&theta, &q_ref).unwrap();
    let m = q_table.len();
    // stack the differences D_g (3m × p): the mean square is tr(D Σ Dᵀ)/m and its variance
    // 2 tr((D Σ Dᵀ)²)/m²; each point's covariance is its 3 × 3 block
    let d = DMatrix::from_fn(3 * m, p, |r, c| {
        g[r / 3][(r % 3, c)] - gr[r / 3][(r % 3, c)]
    });
    let full = &d * &cov * d.transpose();
    let ms = full.trace() / m as f64;
    let var = 2.0 * (&full * &full).trace() / (m * m) as f64;
    assert!(
        (u.mean_square_mm2 - ms).abs() < 1e-12 * ms,
        "{} vs {ms}",
        u.mean_square_mm2
    );
    assert!(
        (u.mean_square_var_mm4 - var).abs() < 1e-12 * var,
        "{} vs {var}",
        u.mean_square_var_mm4
    );
    assert_eq!(u.covariance.len(), m);
    for k in 0..m {
        let block = full.view((3 * k, 3 * k), (3, 3));
        assert!(
            (u.covariance[k] - block).norm() < 1e-12 * block.norm(),
            "point {k}"
        );
    }
    let ds =
        &d * DMatrix::from_diagonal(&DVector::from_iterator(p, params.iter().map(|i| i.typical)));
    let a = ds.transpose() * &ds;
    assert!((&u.weight - &a).norm() < 1e-12 * a.norm());
    let name = |r: ilc_core::error::Result<ilc_core::identify::TableUncertainty>| match r {
        Err(ilc_core::IlcError::Shape { name, .. }) => name,
        other => panic!("expected a shape error, got {other:?}"),
    };
    assert_eq!(
        name(table_uncertainty(
            &model,
            &theta,
            &DMatrix::zeros(p, p + 1),
            &q_table,
            &q_ref
        )),
        "covariance"
    );
    assert_eq!(
        name(table_uncertainty(
            &model,
            &theta,
            &cov,
            &q_table,
            &q_ref[..3]
        )),
        "q_ref"
    );
    assert_eq!(
        name(table_uncertainty(&model, &theta, &cov, &[], &[])),
        "q_table"
    );
}
