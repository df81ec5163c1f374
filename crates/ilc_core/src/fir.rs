//! FIR identification from a measured step response (paper, "Dynamics Loop Implementation"):
//! `h(n) = Δg(n) = g(n) − g(n−1)`, `H(z) = Σ_{k<N} h(k) z^{−k}`, cropped to `N` taps and tapered
//! by a Blackman-Harris window so the truncation does not ring.

use crate::error::{IlcError, Result};

/// Taper applied to the tail of the cropped impulse response.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Window {
    /// No taper: the impulse response is only cropped.
    None,
    /// The falling half of a symmetric Blackman-Harris window of length `2·taps`, scaled to 1 at
    /// `k = 0`: `w = blackmanharris(2·taps, sym=True)`, `h[k] *= w[taps + k] / w[taps]`.
    BlackmanHarris,
}

/// The 4-term Blackman-Harris coefficients (Harris 1978, minimum 4-term, −92 dB side lobes), as
/// `scipy.signal.windows.blackmanharris` uses them.
const BH: [f64; 4] = [0.35875, 0.48829, 0.14128, 0.01168];

/// Symmetric Blackman-Harris window of length `m`:
/// `w[n] = Σ_k a_k cos(k·x_n)`, `x_n = −π + 2πn/(m−1)` (scipy's `general_cosine` with `sym=True`).
/// Returns `[1.0]` for `m = 1` and an empty vector for `m = 0`, as scipy does.
pub fn blackman_harris(m: usize) -> Vec<f64> {
    match m {
        0 => Vec::new(),
        1 => vec![1.0],
        _ => {
            let step = 2.0 * std::f64::consts::PI / (m - 1) as f64;
            (0..m)
                .map(|n| {
                    // scipy builds fac = linspace(-pi, pi, m); linspace computes start + n*step,
                    // and sets the last sample exactly to the stop value.
                    let x = if n == m - 1 {
                        std::f64::consts::PI
                    } else {
                        -std::f64::consts::PI + n as f64 * step
                    };
                    BH.iter()
                        .enumerate()
                        .fold(0.0, |acc, (k, a)| acc + a * (k as f64 * x).cos())
                })
                .collect()
        }
    }
}

/// Impulse response (FIR taps) from a step response `g` sampled at the control rate:
/// `h[0] = g[0]`, `h[k] = g[k] − g[k−1]` for `k < taps`, then the optional window.
///
/// `g` is the output for a unit step applied at sample 0 (divide a measured response by the step
/// height first). Errors: `taps` of 0 or longer than `g`, or a non-finite `g`.
///
/// ```
/// use ilc_core::fir::{fir_from_step, Window};
/// let h = fir_from_step(&[0.0, 0.5, 1.0, 1.0], 4, Window::None).unwrap();
/// assert_eq!(h, vec![0.0, 0.5, 0.5, 0.0]);
/// ```
pub fn fir_from_step(g: &[f64], taps: usize, window: Window) -> Result<Vec<f64>> {
    if taps == 0 {
        return Err(IlcError::Value {
            name: "taps",
            reason: "expected at least 1 tap, got 0".into(),
        });
    }
    if taps > g.len() {
        return Err(IlcError::Value {
            name: "taps",
            reason: format!(
                "expected at most len(g) = {} taps (the step response is too short), got {taps}",
                g.len()
            ),
        });
    }
    if g.iter().any(|v| !v.is_finite()) {
        return Err(IlcError::Value {
            name: "g",
            reason: "expected finite values, got NaN or infinity".into(),
        });
    }
    let mut h: Vec<f64> = Vec::with_capacity(taps);
    let mut prev = 0.0;
    for &gk in &g[..taps] {
        h.push(gk - prev);
        prev = gk;
    }
    if window == Window::BlackmanHarris {
        let w = blackman_harris(2 * taps);
        let w0 = w[taps];
        for (hk, wk) in h.iter_mut().zip(&w[taps..]) {
            *hk *= wk / w0;
        }
    }
    Ok(h)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn window_is_symmetric_and_peaks_at_one() {
        let w = blackman_harris(9);
        assert!((w[4] - 1.0).abs() < 1e-15);
        for n in 0..9 {
            assert!((w[n] - w[8 - n]).abs() < 1e-15);
        }
        assert!((w[0] - 6e-5).abs() < 1e-12);
    }

    #[test]
    fn windowed_taps_start_unscaled_and_fall() {
        let g: Vec<f64> = (0..10).map(|k| k as f64).collect();
        let h = fir_from_step(&g, 8, Window::BlackmanHarris).unwrap();
        assert_eq!(h[0], 0.0);
        assert!(h[1] < 1.0 && h[1] > 0.5);
        assert!(h.windows(2).skip(1).all(|p| p[1] <= p[0]));
    }

    /// scipy.signal.windows.blackmanharris(8, sym=True), printed by scipy 1.x: every
    /// coefficient and its sign shows in the values (achieved: agreement to ~1e-16).
    #[test]
    fn window_matches_scipy_blackmanharris() {
        let want = [
            6.0000000000001025e-05,
            0.0333917234781512,
            0.33283350429856506,
            0.8893697722232838,
            0.8893697722232838,
            0.33283350429856506,
            0.0333917234781512,
            6.0000000000001025e-05,
        ];
        let w = blackman_harris(8);
        assert_eq!(w.len(), 8);
        for (a, b) in w.iter().zip(want) {
            assert!((a - b).abs() < 1e-14, "{w:?}");
        }
        assert_eq!(blackman_harris(0), Vec::<f64>::new());
        assert_eq!(blackman_harris(1), vec![1.0]);
        let two = blackman_harris(2);
        assert_eq!(two.len(), 2);
        assert!(
            (two[0] - 6e-5).abs() < 1e-14 && (two[1] - 6e-5).abs() < 1e-14,
            "{two:?}"
        );
    }

    /// The tail scaling h[k] *= w[taps + k] / w[taps] against numpy/scipy on a step response:
    /// h = diff(g[:5]) * blackmanharris(10)[5:] / blackmanharris(10)[5] (agreement ~1e-16).
    #[test]
    fn windowed_taps_match_the_scipy_recipe() {
        let g = [0.0, 0.2, 0.6, 0.9, 1.0, 1.0, 1.0];
        let want = [
            0.0,
            0.111752229054959,
            0.06313018623782068,
            0.004853010295535821,
            6.440122694422176e-06,
        ];
        let h = fir_from_step(&g, 5, Window::BlackmanHarris).unwrap();
        assert_eq!(h.len(), 5);
        for (a, b) in h.iter().zip(want) {
            assert!((a - b).abs() < 1e-14, "{h:?}");
        }
        let plain = fir_from_step(&g, 5, Window::None).unwrap();
        let d = [0.0, 0.2, 0.4, 0.30000000000000004, 0.09999999999999998];
        for (a, b) in plain.iter().zip(d) {
            assert!((a - b).abs() < 1e-15, "{plain:?}");
        }
        assert!(fir_from_step(&g, 0, Window::None).is_err());
        assert!(fir_from_step(&g, 7, Window::None).is_ok());
        assert!(fir_from_step(&[0.0, f64::NAN], 1, Window::None).is_err());
    }

    #[test]
    fn too_many_taps_names_the_argument() {
        let err = fir_from_step(&[1.0], 2, Window::None).unwrap_err();
        assert!(err.to_string().starts_with("taps:"));
    }

    #[test]
    fn the_window_ends_are_the_same_number_as_scipys_linspace_sets_its_stop_exactly() {
        // linspace(-π, π, m) ends exactly at π, so w[m−1] is bit-for-bit w[0]; computing the
        // last sample as −π + (m−1)·step instead leaves it a rounding away for some m.
        for m in 2..200 {
            let w = blackman_harris(m);
            assert_eq!(w.len(), m);
            assert_eq!(w[0].to_bits(), w[m - 1].to_bits(), "m = {m}");
        }
    }
}
