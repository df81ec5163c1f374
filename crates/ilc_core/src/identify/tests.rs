//! Unit tests of the identification's internals: the robust noise and weights, the cost, the
//! normal equations, the SPD inverse with its jitter, one Levenberg-Marquardt step and the
//! figures `finish` reports, each against a hand computation or an independent formula.

use nalgebra::{DMatrix, DVector, Matrix3xX, SymmetricEigen, Vector3, Vector4};

use crate::error::IlcError;
use crate::identify::covariance::finish;
use crate::identify::loss::Loss;
use crate::identify::params::ErrorModel;
use crate::identify::solve::{
    cost, evaluate, identify, lm_step, normal_equations, robust_noise, robust_weights, spd_inverse,
    IdentifyOptions, Step,
};
use crate::identify::Sample;
use crate::{Chain, IrissErrors, IRISS_HOME};

fn residuals() -> Vec<Vector3<f64>> {
    vec![
        Vector3::new(1.0, -2.0, 0.1),
        Vector3::new(-3.0, 4.0, 0.2),
        Vector3::new(5.0, -6.0, 0.3),
        Vector3::new(0.5, 1.0, -0.4),
    ]
}

#[test]
fn robust_noise_is_the_scaled_median_per_axis_or_of_the_norms() {
    // even count: the median is the mean of the two middle values; z falls under the floor
    let n = robust_noise(&residuals(), true, 0.5);
    assert!((n[0] - 1.4826 * 2.0).abs() < 1e-15, "{n}");
    assert!((n[1] - 1.4826 * 3.0).abs() < 1e-15, "{n}");
    assert_eq!(n[2], 0.5);
    // odd count
    let n = robust_noise(&residuals()[..3], true, 1e-9);
    assert!(
        (n - Vector3::new(3.0, 4.0, 0.2) * 1.4826).norm() < 1e-15,
        "{n}"
    );
    // pooled: the median norm over the median of a 3-D standard normal's norm
    let r = residuals();
    let mut norms: Vec<f64> = r.iter().map(|v| v.norm()).collect();
    norms.sort_by(f64::total_cmp);
    let want = 0.5 * (norms[1] + norms[2]) / 1.5382;
    let n = robust_noise(&r, false, 1e-9);
    assert!((n - Vector3::repeat(want)).norm() < 1e-15, "{n}");
    let n = robust_noise(&r[..3], false, 1e-9);
    assert!((n[1] - r[1].norm() / 1.5382).abs() < 1e-15, "{n}");
    assert_eq!(robust_noise(&r, false, 100.0), Vector3::repeat(100.0));
    // no residuals: the floor
    assert_eq!(robust_noise(&[], true, 0.25), Vector3::repeat(0.25));
    assert_eq!(robust_noise(&[], false, 0.25), Vector3::repeat(0.25));
}

fn step(p: usize) -> Step {
    let r = residuals();
    let jacobians = (0..r.len())
        .map(|k| Matrix3xX::from_fn(p, |a, c| ((k * 7 + a * 3 + c) as f64 * 0.37).sin() * 10.0))
        .collect();
    Step {
        residuals: r,
        jacobians,
    }
}

#[test]
fn robust_weights_apply_the_loss_to_each_whitened_scan() {
    let s = step(2);
    let options = IdentifyOptions {
        loss: Loss::Huber(1.0),
        min_noise_mm: 1e-9,
        ..Default::default()
    };
    let (noise, w) = robust_weights(&s, &options, 1.5);
    let base = robust_noise(&s.residuals, true, 1e-9);
    assert!((noise - base * 1.5).norm() < 1e-15);
    for (r, wk) in s.residuals.iter().zip(&w) {
        let u = r.component_div(&noise).norm();
        assert_eq!(*wk, if u <= 1.0 { 1.0 } else { 1.0 / u });
    }
    assert!(
        w.iter().any(|v| *v < 1.0),
        "some scan is down-weighted: {w:?}"
    );
}

#[test]
fn the_cost_adds_the_losses_of_the_whitened_scans_and_the_prior() {
    let r = residuals();
    let noise = Vector3::new(2.0, 4.0, 0.5);
    let z = DVector::from_vec(vec![1.0, -2.0, 0.5]);
    let loss = Loss::Cauchy(1.5);
    let want: f64 = r
        .iter()
        .map(|v| {
            let u2 = (v[0] / 2.0).powi(2) + (v[1] / 4.0).powi(2) + (v[2] / 0.5).powi(2);
            0.5 * 1.5 * 1.5 * (1.0 + u2 / (1.5 * 1.5)).ln()
        })
        .sum::<f64>()
        + 0.5 * 5.25 / 9.0;
    let got = cost(&loss, &r, &noise, &z, 3.0);
    assert!((got - want).abs() < 1e-14 * want, "{got} vs {want}");
}

#[test]
fn the_normal_equations_weight_and_whiten_each_scan() {
    let s = step(3);
    let w = [1.0, 0.5, 0.0, 2.0];
    let noise = Vector3::new(0.5, 2.0, 4.0);
    let typical = DVector::from_vec(vec![0.1, 3.0, 0.02]);
    let (h, g) = normal_equations(&s, &w, &noise, &typical);
    let mut hw = DMatrix::zeros(3, 3);
    let mut gw = DVector::zeros(3);
    let left = DMatrix::from_diagonal(&DVector::from_vec(vec![2.0, 0.5, 0.25]));
    let right = DMatrix::from_diagonal(&typical);
    for (k, wk) in w.iter().enumerate() {
        let j = DMatrix::from_fn(3, 3, |a, c| s.jacobians[k][(a, c)]);
        let js = &left * j * &right;
        let rs = DVector::from_vec(vec![
            s.residuals[k][0] * 2.0,
            s.residuals[k][1] * 0.5,
            s.residuals[k][2] * 0.25,
        ]);
        hw += js.transpose() * &js * *wk;
        gw += js.transpose() * rs * *wk;
    }
    assert!((&h - &hw).norm() < 1e-13 * hw.norm(), "{h}\n{hw}");
    assert!((&g - &gw).norm() < 1e-13 * gw.norm(), "{g}\n{gw}");
}

#[test]
fn spd_inverse_inverts_and_jitters_a_barely_indefinite_matrix() {
    let m = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0]);
    let inv = spd_inverse("test", &m).unwrap();
    assert!((&inv * &m - DMatrix::identity(3, 3)).norm() < 1e-14);
    // eigenvalues 2, 1 and −1e-13: indefinite by less than the first jitter (1e-12 × 2)
    let v = DMatrix::from_row_slice(3, 3, &[0.6, 0.8, 0.0, -0.8, 0.6, 0.0, 0.0, 0.0, 1.0]);
    let d = DMatrix::from_diagonal(&DVector::from_vec(vec![2.0, 1.0, -1e-13]));
    let near = &v * d * v.transpose();
    let inv = spd_inverse("test", &near).unwrap();
    let mut jittered = near.clone();
    for i in 0..3 {
        jittered[(i, i)] += 1e-12 * near.diagonal().amax();
    }
    let want = jittered.try_inverse().unwrap();
    assert!((&inv - &want).norm() < 1e-6 * want.norm(), "{inv}\n{want}");
    // indefinite by more than the second jitter: an error naming what was inverted
    let d = DMatrix::from_diagonal(&DVector::from_vec(vec![2.0, 1.0, -1e-6]));
    match spd_inverse("the thing", &(&v * d * v.transpose())) {
        Err(IlcError::Numerical { what, .. }) => assert_eq!(what, "the thing"),
        other => panic!("expected a numerical error, got {other:?}"),
    }
    // between the two jitters: the second one saves it
    let d = DMatrix::from_diagonal(&DVector::from_vec(vec![2.0, 1.0, -1e-10]));
    assert!(spd_inverse("test", &(&v * d * v.transpose())).is_ok());
}

/// The quadratic cost ½ (z − z*)ᵀ H (z − z*) + c, whose Newton step lands on z*.
fn quadratic() -> (DMatrix<f64>, DVector<f64>) {
    let h = DMatrix::from_row_slice(2, 2, &[3.0, 1.0, 1.0, 2.0]);
    let star = DVector::from_vec(vec![1.0, -2.0]);
    (h, star)
}

#[test]
fn a_levenberg_marquardt_step_solves_the_damped_system_and_relaxes_the_damping() {
    let (h, star) = quadratic();
    let z = DVector::from_vec(vec![0.5, 0.5]);
    let g = &h * (&star - &z);
    let f = |x: &DVector<f64>| -> crate::error::Result<f64> {
        let d = x - &star;
        Ok(0.5 * (d.transpose() * &h * &d)[(0, 0)] + 1.0)
    };
    let c0 = f(&z).unwrap();
    let mut mu = 0.3;
    let (new_z, moved) = lm_step(&h, &g, &z, c0, &mut mu, f).unwrap().unwrap();
    let mut damped = h.clone();
    damped[(0, 0)] *= 1.3;
    damped[(1, 1)] *= 1.3;
    let delta = damped.try_inverse().unwrap() * &g;
    assert!((&new_z - (&z + &delta)).norm() < 1e-14, "{new_z}");
    assert!((moved - delta.norm()).abs() < 1e-14);
    assert!((mu - 0.1).abs() < 1e-16, "μ falls threefold: {mu}");
    // at the minimum the step lowers nothing: it is taken with a zero move
    let mut mu = 1e-12;
    let (at, moved) = lm_step(&h, &DVector::zeros(2), &star, f(&star).unwrap(), &mut mu, f)
        .unwrap()
        .unwrap();
    assert_eq!((at, moved), (star.clone(), 0.0));
    assert_eq!(mu, 1e-12, "μ never falls below 1e-12");
}

#[test]
fn a_step_that_only_raises_the_cost_is_refused_after_twelve_tries() {
    let (h, _) = quadratic();
    let z = DVector::from_vec(vec![0.5, 0.5]);
    let g = DVector::from_vec(vec![1.0, 1.0]);
    let tries = std::cell::Cell::new(0);
    let rising = |x: &DVector<f64>| -> crate::error::Result<f64> {
        tries.set(tries.get() + 1);
        Ok(10.0 + x.norm())
    };
    let mut mu = 1e-3;
    assert!(lm_step(&h, &g, &z, 1.0, &mut mu, rising).unwrap().is_none());
    assert_eq!(tries.get(), 12);
    assert!(
        (mu - 1e-3 * 4f64.powi(12)).abs() < 1e-9 * mu,
        "μ rises fourfold: {mu}"
    );
    // an error of the cost is passed on
    let failing = |_: &DVector<f64>| -> crate::error::Result<f64> {
        Err(IlcError::Value {
            name: "x",
            reason: "no".into(),
        })
    };
    assert!(lm_step(&h, &g, &z, 1.0, &mut mu, failing).is_err());
}

#[test]
fn finish_reports_the_covariance_noise_and_identifiability_of_its_step() {
    let p = 3;
    let s = step(p);
    let typical = DVector::from_vec(vec![0.1, 3.0, 0.02]);
    let z = DVector::from_vec(vec![0.4, -1.0, 2.0]);
    let model = ErrorModel::new(20.0, false, false).unwrap();
    for per_axis_noise in [true, false] {
        let options = IdentifyOptions {
            loss: Loss::Huber(1.5),
            prior_scale: 2.0,
            per_axis_noise,
            min_noise_mm: 1e-6,
            ..Default::default()
        };
        let inflate = 1.2;
        let fit = finish(&model, &options, &typical, &z, step(p), inflate, 7, true).unwrap();
        assert_eq!((fit.iterations, fit.converged, fit.model), (7, true, model));
        assert_eq!(fit.residuals_mm, s.residuals);
        // the noise from the weighted residuals over the degrees of freedom the fit used
        let prior = DMatrix::identity(p, p) / 4.0;
        let (robust, w) = robust_weights(&s, &options, inflate);
        assert_eq!(fit.weights, w);
        let (hr, _) = normal_equations(&s, &w, &robust, &typical);
        let p_eff = (&hr * (&hr + &prior).try_inverse().unwrap()).trace();
        let dof = (w.iter().sum::<f64>() - p_eff / 3.0).max(1.0) * options.loss.consistency();
        let ss = |a: usize| -> f64 {
            s.residuals
                .iter()
                .zip(&w)
                .map(|(r, wk)| wk * r[a] * r[a])
                .sum()
        };
        let noise = if per_axis_noise {
            Vector3::from_fn(|a, _| (ss(a) / dof).sqrt())
        } else {
            Vector3::repeat(((ss(0) + ss(1) + ss(2)) / (3.0 * dof)).sqrt())
        };
        assert!(
            (fit.noise_mm - noise).norm() < 1e-12 * noise.norm(),
            "{}",
            fit.noise_mm
        );
        // the covariance, the information, their trace and the eigen-decomposition
        let (info, _) = normal_equations(&s, &w, &noise, &typical);
        assert!((&fit.information - &info).norm() < 1e-10 * info.norm());
        let cov_z = (&info + &prior).try_inverse().unwrap();
        let cov = DMatrix::from_fn(p, p, |i, j| cov_z[(i, j)] * typical[i] * typical[j]);
        assert!(
            (&fit.covariance - &cov).norm() < 1e-10 * cov.norm(),
            "{}",
            fit.covariance
        );
        let eff = (&info * &cov_z).trace();
        assert!(
            (fit.effective_params - eff).abs() < 1e-10,
            "{}",
            fit.effective_params
        );
        assert!(fit.effective_params > 0.0 && fit.effective_params < p as f64);
        let eig = SymmetricEigen::new(info.clone());
        let mut sv: Vec<f64> = eig.eigenvalues.iter().map(|e| e.max(0.0).sqrt()).collect();
        sv.sort_by(|a, b| b.total_cmp(a));
        for c in 0..p {
            assert!(
                (fit.singular_values[c] - sv[c]).abs() < 1e-9 * sv[0],
                "{:?}",
                fit.singular_values
            );
            let d = fit.directions.column(c);
            assert!((&info * d - d * sv[c] * sv[c]).norm() < 1e-9 * sv[0] * sv[0]);
            assert!((d.norm() - 1.0).abs() < 1e-12);
        }
        let theta: Vec<f64> = (0..p).map(|i| z[i] * typical[i]).collect();
        assert!(fit
            .theta
            .iter()
            .zip(&theta)
            .all(|(a, b)| (a - b).abs() < 1e-15));
        let c = cost(&options.loss, &s.residuals, &fit.noise_mm, &z, 2.0);
        assert!((fit.cost - c).abs() < 1e-12 * c);
        let std = fit.std();
        for i in 0..p {
            assert!((std[i] - cov[(i, i)].sqrt()).abs() < 1e-10 * std[i]);
        }
    }
    // noise below the floor is raised to it
    let tiny = Step {
        residuals: vec![Vector3::repeat(1e-12); 4],
        jacobians: s.jacobians.clone(),
    };
    let options = IdentifyOptions {
        min_noise_mm: 1e-3,
        ..Default::default()
    };
    let fit = finish(&model, &options, &typical, &z, tiny, 1.0, 1, false).unwrap();
    assert_eq!(fit.noise_mm, Vector3::repeat(1e-3));
    assert!(!fit.converged);
}

#[test]
fn an_identification_reports_its_kinematic_errors_and_their_spread() {
    let p = 17;
    let typical = DVector::from_iterator(p, (0..p).map(|i| 0.01 * (i + 1) as f64));
    let z = DVector::from_iterator(p, (0..p).map(|i| 0.1 * i as f64 - 0.5));
    let model = ErrorModel::new(20.0, false, false).unwrap();
    let fit = finish(
        &model,
        &IdentifyOptions::default(),
        &typical,
        &z,
        step(p),
        1.0,
        2,
        true,
    )
    .unwrap();
    assert_eq!(fit.errors().unwrap(), model.errors(&fit.theta).unwrap());
    assert!((fit.errors().unwrap().q3_scale - (1.0 + fit.theta[8])).abs() < 1e-15);
    let std = fit.std();
    assert_eq!(std.len(), p);
    for (i, sd) in std.iter().enumerate() {
        assert_eq!(*sd, fit.covariance[(i, i)].sqrt());
    }
}

/// Eight scans of the default true IRISS at `pose(k)`, each tip moved by `offset(k)` (mm).
fn true_scans(
    pose: impl Fn(usize) -> Vector4<f64>,
    offset: impl Fn(usize) -> Vector3<f64>,
) -> Vec<Sample> {
    let truth = Chain::iriss_true(20.0, &IrissErrors::DEFAULT).unwrap();
    (0..8)
        .map(|k| {
            let q = pose(k);
            Sample {
                q,
                tip_mm: truth.tip(q.as_slice()).unwrap() + offset(k),
                time: 0.0,
            }
        })
        .collect()
}

#[test]
fn a_strong_prior_pulls_the_estimate_back_along_the_data_gradient() {
    // At the minimum of Σ ρ + ½|z|²/λ² the data gradient Σ (J S)ᵀ W r balances z/λ²: with a
    // prior this strong it is parallel to z, whatever the noise scale the loop settled on.
    let model = ErrorModel::new(20.0, false, false).unwrap();
    let samples = true_scans(
        |k| {
            Vector4::new(
                IRISS_HOME[0] + 0.01 * (k as f64).sin(),
                IRISS_HOME[1],
                0.4 * (k % 3) as f64,
                0.3 * k as f64,
            )
        },
        |_| Vector3::zeros(),
    );
    let options = IdentifyOptions {
        loss: Loss::Squared,
        prior_scale: 0.2,
        per_axis_noise: false,
        tolerance: 1e-4,
        ..Default::default()
    };
    let fit = identify(&model, &samples, &options).unwrap();
    assert!(fit.converged);
    let typical = DVector::from_iterator(17, model.params().iter().map(|i| i.typical));
    let z = DVector::from_iterator(17, fit.theta.iter().zip(typical.iter()).map(|(t, s)| t / s));
    let step = evaluate(&model, &fit.theta, &samples, true).unwrap();
    let (_, u) = normal_equations(&step, &[1.0; 8], &Vector3::repeat(1.0), &typical);
    let cos = u.dot(&z) / (u.norm() * z.norm());
    // achieved 1 to rounding (2e-16); a prior pushing the wrong way leaves them opposed
    assert!(cos > 1.0 - 1e-12, "cos {cos}");
    assert!(
        z.norm() > 0.1,
        "the data moved the estimate: |z| = {}",
        z.norm()
    );
}

#[test]
fn the_robust_noise_is_inflated_by_the_degrees_of_freedom_the_fit_used() {
    // Few scans (8, so 24 equations) and an outlier: the Huber weights depend on the robust
    // noise, which the loop scales by sqrt(3n / (3n - p_eff)). At convergence the reported
    // weights are the fixed point of that rule at the final estimate.
    let model = ErrorModel::new(20.0, false, false).unwrap();
    let samples = true_scans(
        |k| {
            let kf = k as f64;
            Vector4::new(
                IRISS_HOME[0] + 0.02 * kf.sin(),
                IRISS_HOME[1] + 0.015 * (1.3 * kf).cos(),
                0.3 * (k % 4) as f64,
                0.4 * kf,
            )
        },
        |k| {
            let kf = k as f64;
            let wobble = Vector3::new((2.1 * kf).sin(), (3.7 * kf).cos(), (5.3 * kf).sin()) * 3e-3;
            let outlier = if k == 5 {
                Vector3::new(0.03, -0.02, 0.01)
            } else {
                Vector3::zeros()
            };
            wobble + outlier
        },
    );
    let options = IdentifyOptions {
        tolerance: 1e-10,
        max_iterations: 200,
        ..Default::default()
    };
    let fit = identify(&model, &samples, &options).unwrap();
    let p = model.params().len();
    let typical = DVector::from_iterator(p, model.params().iter().map(|i| i.typical));
    let prior = DMatrix::identity(p, p) / (options.prior_scale * options.prior_scale);
    let step = evaluate(&model, &fit.theta, &samples, true).unwrap();
    let n_eq = 3.0 * samples.len() as f64;
    let mut inflate = 1.0;
    let mut weights = Vec::new();
    let mut p_eff = 0.0;
    for _ in 0..100 {
        let (noise, w) = robust_weights(&step, &options, inflate);
        let (h, _) = normal_equations(&step, &w, &noise, &typical);
        p_eff = (&h * (&h + &prior).try_inverse().unwrap()).trace();
        inflate = (n_eq / (n_eq - p_eff)).sqrt();
        weights = w;
    }
    // the rule bites here: achieved p_eff 7.04 of 24 equations, inflation 1.19, the outlier at
    // weight 0.286 (0.240 uninflated; 3 + n equations instead of 3n would inflate by 1.66)
    assert!(
        p_eff > 3.0 && inflate > 1.1,
        "p_eff {p_eff}, inflate {inflate}"
    );
    assert!(weights[5] < 0.9, "{weights:?}");
    for (a, b) in fit.weights.iter().zip(&weights) {
        // achieved 3.8e-9 (the loop stops a step short of the fixed point)
        assert!((a - b).abs() < 1e-8, "{:?} vs {weights:?}", fit.weights);
    }
    let (_, w1) = robust_weights(&step, &options, 1.0);
    assert!((w1[5] - weights[5]).abs() > 0.01, "{w1:?} vs {weights:?}");
}
