//! The frequency-domain certificate against closed forms.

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
