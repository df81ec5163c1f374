//! The frequency-domain certificate against closed forms and direct sums.

use ilc_core::certificate::{certificate, Learning};
use ilc_core::dynamic_ilc::QFilter;
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, ..ProptestConfig::default() })]

    #[test]
    fn delay_with_gain_is_safe_below_two_over_gain_squared(
        delay in 0usize..30, k in 0.2f64..3.0, gain in 0.1f64..4.0,
    ) {
        // Plant k·z^-d identified exactly: phase-only gives 1 − γk² at every frequency.
        let mut h = vec![0.0; delay + 1];
        h[delay] = k;
        let c = certificate(&h, &h, gain, Learning::PhaseOnly, None, 1000.0, 129).unwrap();
        prop_assert!((c.max_safe_gain - 2.0 / (k * k)).abs() < 1e-9 * c.max_safe_gain);
        prop_assert!((c.max_contraction() - (1.0 - gain * k * k).abs()).abs() < 1e-9);
    }

    #[test]
    fn norm_optimal_contracts_by_rho_over_gain_plus_rho(k in 0.2f64..3.0, rho in 1e-3f64..1.0) {
        let h = [0.0, 0.0, k];
        let c = certificate(&h, &h, 1.0, Learning::NormOptimal { rho }, None, 1000.0, 65).unwrap();
        prop_assert!((c.max_contraction() - rho / (k * k + rho)).abs() < 1e-12);
    }

    #[test]
    fn a_q_filter_never_lowers_the_safe_gain(delay in 0usize..20, cutoff in 5.0f64..400.0) {
        let mut h = vec![0.0; delay + 1];
        h[delay] = 1.0;
        let q = QFilter { cutoff_hz: cutoff, fs_hz: 1000.0, order: 2 };
        let with_q = certificate(&h, &h, 1.0, Learning::PhaseOnly, Some(q), 1000.0, 257).unwrap();
        prop_assert!(with_q.max_safe_gain >= 2.0 - 1e-9);
        prop_assert!(with_q.max_contraction() <= 1.0 + 1e-12);
    }
}

#[test]
fn a_plant_model_with_the_wrong_delay_is_flagged() {
    // Identified delay 5 samples, true delay 30: the phase error passes 90° at ~10 Hz and,
    // without Q, learning diverges there whatever the gain.
    let mut h = vec![0.0; 31];
    h[5] = 1.0;
    let mut g = vec![0.0; 31];
    g[30] = 1.0;
    let c = certificate(&h, &g, 1.0, Learning::PhaseOnly, None, 1000.0, 513).unwrap();
    assert!(c.max_contraction() > 1.0);
    assert_eq!(c.max_safe_gain, 0.0);
}

/// `|B(e^{jω})/A(e^{jω})|²` by the direct sum, independently of the crate's evaluation.
fn q_power(b: &[f64], a: &[f64], w: f64) -> f64 {
    (ilc_core::certificate::fir_response(b, w) / ilc_core::certificate::fir_response(a, w))
        .norm_sqr()
}

#[test]
fn every_frequency_carries_q_times_the_distance_of_gain_times_l_g_from_one() {
    // A lagging plant identified with a shorter, slightly wrong model, under a Q filter, both
    // learning laws: the grid, |Q| and ρ(ω) = |Q|·|1 − γ·L·G| against the direct sums
    // (achieved: ~1e-15).
    use rustfft::num_complex::Complex64;
    let h = [0.0, 0.3, 0.5, 0.2];
    let g = [0.0, 0.25, 0.45, 0.25, 0.05];
    let q = QFilter {
        cutoff_hz: 60.0,
        fs_hz: 500.0,
        order: 3,
    };
    let tf = q.design().unwrap();
    for learning in [Learning::PhaseOnly, Learning::NormOptimal { rho: 0.2 }] {
        let c = certificate(&h, &g, 0.7, learning, Some(q), 500.0, 33).unwrap();
        assert_eq!(c.freq_hz.len(), 33);
        assert_eq!((c.freq_hz[0], c.freq_hz[32]), (0.0, 250.0));
        for i in 0..33 {
            let f = 250.0 * i as f64 / 32.0;
            let w = 2.0 * std::f64::consts::PI * f / 500.0;
            assert!((c.freq_hz[i] - f).abs() < 1e-12);
            let (hm, gp) = (
                ilc_core::certificate::fir_response(&h, w),
                ilc_core::certificate::fir_response(&g, w),
            );
            let l = match learning {
                Learning::PhaseOnly => hm.conj(),
                Learning::NormOptimal { rho } => hm.conj() / (hm.norm_sqr() + rho),
            };
            let qg = q_power(&tf.b, &tf.a, w);
            assert!((c.q_gain[i] - qg).abs() < 1e-13, "{i}");
            let want = qg * (Complex64::new(1.0, 0.0) - 0.7 * l * gp).norm();
            assert!((c.contraction[i] - want).abs() < 1e-13, "{learning:?} {i}");
        }
        // Q passes DC and blocks Nyquist.
        assert!((c.q_gain[0] - 1.0).abs() < 1e-12 && c.q_gain[32] < 1e-12);
    }
}

#[test]
fn the_safe_gain_is_where_the_largest_contraction_reaches_one() {
    // Just below the bound no frequency grows; just above, one does.
    let h = [0.0, 0.3, 0.5, 0.2];
    let g = [0.0, 0.2, 0.5, 0.25, 0.05];
    let q = QFilter {
        cutoff_hz: 60.0,
        fs_hz: 500.0,
        order: 2,
    };
    for (learning, q) in [
        (Learning::PhaseOnly, Some(q)),
        (Learning::NormOptimal { rho: 0.05 }, Some(q)),
        (Learning::NormOptimal { rho: 0.05 }, None),
    ] {
        let bound = certificate(&h, &g, 1.0, learning, q, 500.0, 129)
            .unwrap()
            .max_safe_gain;
        assert!(bound.is_finite() && bound > 0.1, "{learning:?}: {bound}");
        let at = |gain: f64| {
            certificate(&h, &g, gain, learning, q, 500.0, 129)
                .unwrap()
                .max_contraction()
        };
        assert!(at(bound * (1.0 - 1e-9)) <= 1.0 + 1e-12, "{learning:?}");
        assert!(at(bound * (1.0 + 1e-6)) > 1.0, "{learning:?}");
    }
}

#[test]
fn a_frequency_the_plant_cannot_move_does_not_limit_the_gain() {
    // H = G = (1 + z⁻¹)/2 vanishes at Nyquist: nothing is learnt there, which is safe at any
    // gain; the bound is 2/max|H|² = 2 from DC.
    let h = [0.5, 0.5];
    let c = certificate(&h, &h, 1.0, Learning::PhaseOnly, None, 1000.0, 65).unwrap();
    assert_eq!(c.max_safe_gain, 2.0);
    assert!((c.contraction[64] - 1.0).abs() < 1e-15);
    assert_eq!(c.q_gain, vec![1.0; 65]);
}

#[test]
fn certificate_arguments_are_checked_naming_them() {
    let h = [0.0, 1.0];
    let ok = |hm: &[f64], g: &[f64], gain: f64, l: Learning, fs: f64, n: usize| {
        certificate(hm, g, gain, l, None, fs, n)
    };
    let name = |r: Result<ilc_core::certificate::Certificate, ilc_core::IlcError>| {
        let e = r.unwrap_err().to_string();
        e[..e.find(':').unwrap_or(0)].to_string()
    };
    let po = Learning::PhaseOnly;
    assert_eq!(name(ok(&[], &h, 1.0, po, 1000.0, 9)), "h");
    assert_eq!(name(ok(&[0.0, f64::NAN], &h, 1.0, po, 1000.0, 9)), "h");
    assert_eq!(name(ok(&h, &[], 1.0, po, 1000.0, 9)), "g_plant");
    assert_eq!(
        name(ok(&h, &[f64::INFINITY], 1.0, po, 1000.0, 9)),
        "g_plant"
    );
    for fs in [0.0, -1.0, f64::INFINITY, f64::NAN] {
        assert_eq!(name(ok(&h, &h, 1.0, po, fs, 9)), "fs_hz");
    }
    assert_eq!(name(ok(&h, &h, 1.0, po, 1000.0, 1)), "n_freq");
    assert!(ok(&h, &h, 1.0, po, 1000.0, 2).is_ok());
    for gain in [f64::NAN, f64::INFINITY] {
        assert_eq!(name(ok(&h, &h, gain, po, 1000.0, 9)), "gain");
    }
    for rho in [0.0, -1.0, f64::INFINITY, f64::NAN] {
        assert_eq!(
            name(ok(&h, &h, 1.0, Learning::NormOptimal { rho }, 1000.0, 9)),
            "rho"
        );
    }
    let bad_q = QFilter {
        cutoff_hz: 700.0,
        fs_hz: 1000.0,
        order: 2,
    };
    let r = certificate(&h, &h, 1.0, po, Some(bad_q), 1000.0, 9);
    assert_eq!(name(r), "cutoff_hz");
}

#[test]
fn the_response_is_the_sum_of_taps_times_powers_of_e_to_minus_j_omega() {
    use rustfft::num_complex::Complex64;
    // H(z) = 1 + 2z⁻¹ + 3z⁻² at ω = π/2 (z⁻¹ = −j): 1 − 2j − 3 = −2 − 2j.
    let r = ilc_core::certificate::fir_response(&[1.0, 2.0, 3.0], std::f64::consts::FRAC_PI_2);
    assert!((r - Complex64::new(-2.0, -2.0)).norm() < 1e-15);
    let grid = ilc_core::certificate::fir_response_grid(&[1.0, 2.0, 3.0], 3);
    assert_eq!(grid.len(), 3);
    for (got, want) in grid.iter().zip([
        Complex64::new(6.0, 0.0),
        Complex64::new(-2.0, -2.0),
        Complex64::new(2.0, 0.0),
    ]) {
        assert!((got - want).norm() < 1e-14, "{grid:?}");
    }
}
