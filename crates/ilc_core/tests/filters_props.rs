//! The dynamic ILC filters: properties over random inputs, and the designs, responses and
//! argument checks against closed forms and scipy.

use ilc_core::butterworth::butter_lowpass;
use ilc_core::dynamic_ilc::{ilc_update, Rows};
use ilc_core::phase_only::{phase_only_filter_with, Method};
use ilc_core::zero_phase::{filtfilt, zero_phase_lowpass};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn fft_and_direct_correlation_agree(
        e in prop::collection::vec(-1e3f64..1e3, 1..600),
        h in prop::collection::vec(-1.0f64..1.0, 1..200),
    ) {
        let a = phase_only_filter_with(&e, &h, Method::Direct).unwrap();
        let b = phase_only_filter_with(&e, &h, Method::Fft).unwrap();
        let scale = e.iter().fold(0.0f64, |m, v| m.max(v.abs())) * h.iter().map(|v| v.abs()).sum::<f64>();
        for (x, y) in a.iter().zip(&b) {
            prop_assert!((x - y).abs() <= 1e-12 * scale.max(1e-300));
        }
    }

    #[test]
    fn zero_phase_lowpass_keeps_constants(
        c in -1e3f64..1e3, n in 40usize..400, order in 1usize..6, cutoff in 5.0f64..400.0,
    ) {
        // The odd extension of a constant is constant and lfilter_zi starts the filter in its
        // steady state: a constant passes unchanged.
        // Up to the design's own rounding: at order 5 and cutoff/fs = 5e-3 the float64
        // coefficients' DC gain Σb/Σa is already off by ~1e-9, and filtfilt applies it twice.
        // Designs float64 cannot represent are refused (butterworth.rs); the rest must pass.
        let Ok(tf) = butter_lowpass(order, cutoff, 1000.0) else { return Ok(()) };
        let dc_err = (tf.b.iter().sum::<f64>() / tf.a.iter().sum::<f64>() - 1.0).abs();
        let y = zero_phase_lowpass(&vec![c; n], cutoff, 1000.0, order).unwrap();
        for v in &y {
            prop_assert!((v - c).abs() <= (1e-9 + 4.0 * dc_err) * (c.abs() + 1.0));
        }
    }

    #[test]
    fn butterworth_has_unit_dc_gain(order in 1usize..6, cutoff in 20.0f64..490.0) {
        let Ok(tf) = butter_lowpass(order, cutoff, 1000.0) else {
            // Refused only outside the order's representable cutoffs.
            let (lo, hi) = ilc_core::butterworth::representable_ratios(order).unwrap();
            prop_assert!(cutoff / 1000.0 < lo * 1.01 || cutoff / 1000.0 > hi / 1.01);
            return Ok(());
        };
        let dc = tf.b.iter().sum::<f64>() / tf.a.iter().sum::<f64>();
        prop_assert!((dc - 1.0).abs() < 1e-8);
        prop_assert!(filtfilt(&tf, &vec![0.0; 3 * (order + 1) + 1]).is_ok());
    }

    #[test]
    fn one_update_cancels_a_pure_delay(
        r in prop::collection::vec(-1.0f64..1.0, 20..300), delay in 0usize..15,
    ) {
        let n = r.len();
        let mut h = vec![0.0; delay + 1];
        h[delay] = 1.0;
        let plant = |u: &[f64]| -> Vec<f64> {
            (0..n).map(|k| if k >= delay { u[k - delay] } else { 0.0 }).collect()
        };
        let e: Vec<f64> = r.iter().zip(plant(&r)).map(|(a, b)| a - b).collect();
        let u1 = ilc_update(
            Rows::new("u", &r, 1, n).unwrap(), Rows::new("e", &e, 1, n).unwrap(),
            Rows::new("h", &h, 1, delay + 1).unwrap(), 1.0, None,
        ).unwrap();
        let y1 = plant(&u1);
        for k in delay..n {
            prop_assert!((y1[k] - r[k]).abs() < 1e-12);
        }
    }
}

/// The smallest `2^a·3^b ≥ n`, by scanning upwards.
fn smallest_smooth_at_least(n: usize) -> usize {
    (n.max(1)..)
        .find(|&v| {
            let mut r = v;
            while r % 2 == 0 {
                r /= 2;
            }
            while r % 3 == 0 {
                r /= 3;
            }
            r == 1
        })
        .unwrap_or(0)
}

#[test]
fn fast_len_is_the_smallest_smooth_length_not_below_n() {
    use ilc_core::phase_only::fast_len;
    for n in (0..=300).chain([1000, 1025, 4097, 10_000, 65_537, 1_000_001]) {
        assert_eq!(fast_len(n), smallest_smooth_at_least(n), "n = {n}");
    }
    // Hand values: 5 → 6, 7 → 8, 10 → 12, 13 → 16, 100 → 108, 1025 → 1152.
    assert_eq!(
        [5, 7, 10, 13, 100, 1025].map(fast_len),
        [6, 8, 12, 16, 108, 1152]
    );
}

#[test]
fn the_fft_is_chosen_where_the_cost_model_says_it_is_cheaper() {
    use ilc_core::phase_only::fft_is_cheaper;
    // Crossovers of the documented model (per sample: 5·log2(L)·L/(L − taps + 1) flops for the
    // FFT against min(taps, n) multiply-adds), each within 0.1-8 % of break-even:
    // long signals switch between 60 and 61 taps (blocks of 4096); short ones where n passes
    // the break-even of their single block; long filters get blocks of 8·taps; never at 32
    // taps or fewer.
    let cases = [
        ((1_000_000, 60), false),
        ((1_000_000, 61), true),
        ((65, 64), false),
        ((66, 64), true),
        ((78, 100), false),
        ((79, 100), true),
        ((108, 200), false),
        ((109, 200), true),
        ((169, 600), false),
        ((170, 600), true),
        ((1_000_000, 1000), true),
        ((1_000_000, 4090), true), // blocks of 32768, not 4096 (7 outputs a block)
        ((1_000_000, 32), false),
        ((1, 1), false),
        ((10, 1), false),
    ];
    for ((n, taps), want) in cases {
        assert_eq!(fft_is_cheaper(n, taps), want, "n = {n}, taps = {taps}");
    }
}

#[test]
fn the_auto_method_gives_the_chosen_methods_bits() {
    // Auto is the direct sum where that is cheaper and the FFT where not, to the bit.
    let e: Vec<f64> = (0..500).map(|k| (k as f64 * 0.7).sin()).collect();
    for taps in [8, 64] {
        let h: Vec<f64> = (0..taps).map(|k| 1.0 / (1.0 + k as f64)).collect();
        let auto = phase_only_filter_with(&e, &h, Method::Auto).unwrap();
        let fft = ilc_core::phase_only::fft_is_cheaper(e.len(), taps);
        let chosen = if fft { Method::Fft } else { Method::Direct };
        assert_eq!(fft, taps == 64);
        assert_eq!(auto, phase_only_filter_with(&e, &h, chosen).unwrap());
        assert_eq!(
            auto,
            ilc_core::phase_only::phase_only_filter(&e, &h).unwrap()
        );
    }
}

#[test]
fn the_correlation_is_the_anticausal_sum_across_many_blocks() {
    // Long signals run overlap-save over several pairs of 4096-sample blocks, the last pair
    // only half used; the FFT matches the direct sum, and both
    // match a hand value (achieved: 6.4e-16 of max|e|·Σ|h|).
    for (n, taps) in [(4096 * 3 + 17, 40), (12_000, 300), (5000, 1)] {
        let e: Vec<f64> = (0..n)
            .map(|k| ((k * 7919 % 1013) as f64 / 1013.0 - 0.5) + (k as f64 * 0.001).sin())
            .collect();
        let h: Vec<f64> = (0..taps)
            .map(|k| (k as f64 * 0.37).cos() / (1.0 + k as f64))
            .collect();
        let direct = phase_only_filter_with(&e, &h, Method::Direct).unwrap();
        let fft = phase_only_filter_with(&e, &h, Method::Fft).unwrap();
        assert_eq!(fft.len(), n);
        let scale =
            e.iter().fold(0.0f64, |m, v| m.max(v.abs())) * h.iter().map(|v| v.abs()).sum::<f64>();
        for (k, (a, b)) in direct.iter().zip(&fft).enumerate() {
            assert!(
                (a - b).abs() <= 2e-15 * scale,
                "n {n} taps {taps} k {k}: {a} vs {b}"
            );
        }
        // f[k] = Σ h[m]·e[k+m] by hand at one sample in the middle and at the last one.
        let k = n / 2;
        let want: f64 = h.iter().enumerate().map(|(m, hm)| hm * e[k + m]).sum();
        assert!((direct[k] - want).abs() <= 1e-14 * scale);
        assert!((fft[n - 1] - h[0] * e[n - 1]).abs() <= 2e-15 * scale);
    }
}

#[test]
fn taps_and_errors_are_checked_naming_them() {
    let name = |r: Result<Vec<f64>, ilc_core::IlcError>| {
        let e = r.unwrap_err().to_string();
        e[..e.find(':').unwrap_or(0)].to_string()
    };
    for method in [Method::Auto, Method::Direct, Method::Fft] {
        assert_eq!(name(phase_only_filter_with(&[1.0], &[], method)), "h");
        assert_eq!(
            name(phase_only_filter_with(&[1.0], &[f64::NAN], method)),
            "h"
        );
        assert_eq!(
            name(phase_only_filter_with(&[f64::INFINITY], &[1.0], method)),
            "e"
        );
        assert_eq!(
            phase_only_filter_with(&[], &[1.0], method).unwrap(),
            Vec::<f64>::new()
        );
    }
}

fn error_name<T: std::fmt::Debug>(r: Result<T, ilc_core::IlcError>) -> String {
    let e = r.unwrap_err().to_string();
    e[..e.find(':').unwrap_or(0)].to_string()
}

#[test]
fn design_arguments_are_checked_naming_them() {
    use ilc_core::butterworth::{butter_zpk, check_lowpass_args};
    assert_eq!(error_name(check_lowpass_args(0, 10.0, 1000.0)), "order");
    for fs in [0.0, -1.0, f64::INFINITY, f64::NAN] {
        assert_eq!(error_name(check_lowpass_args(2, 10.0, fs)), "fs_hz", "{fs}");
    }
    // 0 < cutoff_hz < fs_hz/2, both ends excluded; anything at or past Nyquist is refused
    // before any design is tried.
    for cutoff in [0.0, -5.0, 500.0, 600.0, 2000.0, f64::INFINITY, f64::NAN] {
        let msg = check_lowpass_args(2, cutoff, 1000.0)
            .unwrap_err()
            .to_string();
        assert!(
            msg.starts_with("cutoff_hz:") && msg.contains("Nyquist"),
            "{cutoff}: {msg}"
        );
        assert_eq!(error_name(butter_zpk(2, cutoff, 1000.0)), "cutoff_hz");
    }
    assert!(check_lowpass_args(1, 499.999, 1000.0).is_ok());
    assert!(check_lowpass_args(1, 1e-9, 1000.0).is_ok());
    // zpk form holds every order up to MAX_ORDER, inclusive.
    assert_eq!(butter_zpk(64, 250.0, 1000.0).unwrap().poles.len(), 64);
    assert_eq!(error_name(butter_zpk(65, 250.0, 1000.0)), "order");
    assert_eq!(error_name(butter_zpk(0, 250.0, 1000.0)), "order");
}

#[test]
fn the_zpk_design_is_scipys() {
    // scipy.signal.butter(3, 100, fs=1000, output="zpk"): gain and poles to the bit;
    // the poles are the bilinear images (4 + s)/(4 − s) of the prewarped analogue poles,
    // s = −ω·exp(jπm/6), ω = 4·tan(π·0.1).
    let zpk = ilc_core::butterworth::butter_zpk(3, 100.0, 1000.0).unwrap();
    assert_eq!(zpk.gain, 0.018098933007514428);
    let want = [
        (0.6252582154243701, 0.39341514911577796),
        (0.5095254494944288, 0.0),
        (0.6252582154243701, -0.39341514911577796),
    ];
    let w = 4.0 * (std::f64::consts::PI * 0.1).tan();
    for (i, (p, (re, im))) in zpk.poles.iter().zip(want).enumerate() {
        assert!(p.re == re && p.im == im, "{p}");
        let m = -2.0 + 2.0 * i as f64;
        let s =
            -w * rustfft::num_complex::Complex64::from_polar(1.0, std::f64::consts::PI * m / 6.0);
        assert!((zpk.analog[i] - s).norm() < 1e-15, "{}", zpk.analog[i]); // achieved: exact
        assert!(((4.0 + s) / (4.0 - s) - p).norm() < 4e-16); // achieved 1.2e-16
    }
    // The same design at another sampling rate with the same ratio.
    let again = ilc_core::butterworth::butter_zpk(3, 30.0, 300.0).unwrap();
    assert_eq!(again, zpk);
}

#[test]
fn the_magnitude_is_the_bilinear_butterworth_closed_form() {
    use ilc_core::butterworth::zero_phase_gain;
    // |H|² = 1/(1 + (tan(πf/fs)/tan(πfc/fs))^(2N)): 1 at DC, 1/2 at the cutoff, 0 at Nyquist
    // (achieved 1.3e-13).
    for (order, cutoff, fs) in [(1, 40.0, 500.0), (3, 120.0, 1000.0), (5, 2.0, 25.0)] {
        let tf = butter_lowpass(order, cutoff, fs).unwrap();
        let tc = (std::f64::consts::PI * cutoff / fs).tan();
        for i in 0..50 {
            let f = 0.5 * fs * i as f64 / 50.0;
            let r = (std::f64::consts::PI * f / fs).tan() / tc;
            let want = 1.0 / (1.0 + r.powi(2 * order as i32));
            let got = zero_phase_gain(&tf, f, fs);
            assert!(
                (got - want).abs() < 4e-13,
                "order {order} f {f}: {got} vs {want}"
            );
        }
        assert!(zero_phase_gain(&tf, 0.5 * fs, fs) < 1e-20);
    }
}

#[test]
fn a_design_is_checked_for_its_dc_gain_and_finite_coefficients() {
    use ilc_core::butterworth::{butter_zpk, check_representable, DC_GAIN_TOL};
    let zpk = butter_zpk(2, 100.0, 1000.0).unwrap();
    let tf = butter_lowpass(2, 100.0, 1000.0).unwrap();
    assert!(check_representable(2, 100.0, 1000.0, &zpk, &tf).is_ok());
    let scaled = |f: f64| ilc_core::butterworth::TransferFunction {
        b: tf.b.iter().map(|v| v * f).collect(),
        a: tf.a.clone(),
    };
    // DC gain off by half the tolerance passes; by twice it, in either direction, is refused.
    assert!(check_representable(2, 100.0, 1000.0, &zpk, &scaled(1.0 + 0.5 * DC_GAIN_TOL)).is_ok());
    for f in [1.0 + 2.0 * DC_GAIN_TOL, 1.0 - 2.0 * DC_GAIN_TOL] {
        let msg = check_representable(2, 100.0, 1000.0, &zpk, &scaled(f))
            .unwrap_err()
            .to_string();
        assert!(
            msg.starts_with("cutoff_hz:") && msg.contains("DC gain"),
            "{msg}"
        );
    }
    let mut inf = tf.clone();
    inf.a[1] = f64::INFINITY;
    inf.b[0] = f64::INFINITY;
    assert_eq!(
        error_name(check_representable(2, 100.0, 1000.0, &zpk, &inf)),
        "cutoff_hz"
    );
}

#[test]
fn a_refusal_names_the_cutoffs_and_the_orders_that_would_work() {
    use ilc_core::butterworth::representable_ratios;
    // Order 9 at 0.45·fs: refused; the message gives this order's range at fs = 1000 Hz and
    // the highest order whose range holds 0.45.
    let msg = butter_lowpass(9, 450.0, 1000.0).unwrap_err().to_string();
    let (lo, hi) = representable_ratios(9).unwrap();
    assert!(0.45 > hi, "{hi}");
    let best = (1..9)
        .rev()
        .find(|&m| representable_ratios(m).is_some_and(|(l, h)| l <= 0.45 && 0.45 <= h))
        .unwrap();
    assert!(
        msg.contains(&format!("use order ≤ {best}")),
        "{best}: {msg}"
    );
    assert!(
        msg.contains("order-9") && msg.contains("fs_hz = 1000 Hz"),
        "{msg}"
    );
    // Four significant digits: 70.38 and 429.6 Hz.
    let range = format!("within [{:.2}, {:.1}] Hz", lo * 1000.0, hi * 1000.0);
    assert!(msg.contains(&range), "{range}: {msg}");
    let zpk = ilc_core::butterworth::butter_zpk(9, 450.0, 1000.0).unwrap();
    let radius = zpk.poles.iter().map(|p| p.norm()).fold(0.0, f64::max);
    assert!(msg.contains(&format!("radius up to {radius:.6}")), "{msg}");
    // An order none of whose cutoffs is representable says so.
    let msg = butter_lowpass(30, 250.0, 1000.0).unwrap_err().to_string();
    assert!(
        msg.contains("no cutoff is representable at order 30"),
        "{msg}"
    );
    // An order-1 design is never refused inside (0, fs/2) down to 1e-6·fs.
    for ratio in [1e-6, 1e-3, 0.25, 0.499] {
        assert!(butter_lowpass(1, ratio * 1000.0, 1000.0).is_ok(), "{ratio}");
    }
}
