//! Digital Butterworth low-pass design, the Q filter of the dynamic ILC (paper, eq. of
//! "Compensating Motor Dynamic": `u ← Q(z)(u + F(z)e)`).
//!
//! Follows `scipy.signal.butter(order, cutoff_hz, fs=fs_hz)` step by step so the coefficients
//! agree to rounding: analogue prototype poles `p_m = −exp(jπm/(2N))`, `m = −N+1, −N+3, …, N−1`
//! (no zeros, gain 1); prewarped cutoff `ω = 4·tan(π·Wn/2)` with `Wn = 2·cutoff/fs`; low-pass
//! scaling `p ← ω·p`, `k ← ω^N`; bilinear transform at `fs = 2` (`z = (4 + s)/(4 − s)`, the N zeros
//! at infinity go to −1, `k ← k·Re(1/Π(4 − p))`); then the polynomials `b = k·poly(z)`,
//! `a = poly(p)` (real parts: the roots come in conjugate pairs).

use crate::error::{IlcError, Result};
use rustfft::num_complex::Complex64;

/// Transfer-function coefficients of a digital filter, `H(z) = B(z⁻¹)/A(z⁻¹)` with `a[0] = 1`.
#[derive(Debug, Clone, PartialEq)]
pub struct TransferFunction {
    /// Numerator coefficients `b[0..=N]`.
    pub b: Vec<f64>,
    /// Denominator coefficients `a[0..=N]`, `a[0] = 1`.
    pub a: Vec<f64>,
}

/// Checks the design arguments the way scipy does, with messages that name the argument.
pub fn check_lowpass_args(order: usize, cutoff_hz: f64, fs_hz: f64) -> Result<()> {
    if order < 1 {
        return Err(IlcError::Value {
            name: "order",
            reason: "expected a filter order of at least 1, got 0".into(),
        });
    }
    if !(fs_hz.is_finite() && fs_hz > 0.0) {
        return Err(IlcError::Value {
            name: "fs_hz",
            reason: format!("expected a positive, finite sampling rate in Hz, got {fs_hz}"),
        });
    }
    if !(cutoff_hz.is_finite() && cutoff_hz > 0.0 && cutoff_hz < fs_hz / 2.0) {
        return Err(IlcError::Value {
            name: "cutoff_hz",
            reason: format!(
                "expected 0 < cutoff_hz < fs_hz/2 = {} Hz (the Nyquist frequency), got {cutoff_hz}",
                fs_hz / 2.0
            ),
        });
    }
    Ok(())
}

/// `numpy.poly`: coefficients of `Π (x − r_i)`, highest power first, built by the same sequence
/// of convolutions with `[1, −r_i]`.
fn poly(roots: &[Complex64]) -> Vec<Complex64> {
    let mut c = vec![Complex64::new(1.0, 0.0)];
    for r in roots {
        let mut next = vec![Complex64::new(0.0, 0.0); c.len() + 1];
        for (i, ci) in c.iter().enumerate() {
            next[i] += ci;
            next[i + 1] += ci * (-r);
        }
        c = next;
    }
    c
}

/// Butterworth low-pass of `order` with its −3 dB point at `cutoff_hz`, for signals sampled at
/// `fs_hz`: `scipy.signal.butter(order, cutoff_hz, fs=fs_hz)` (output "ba").
///
/// ```
/// let tf = ilc_core::butterworth::butter_lowpass(2, 10.0, 1000.0).unwrap();
/// let dc: f64 = tf.b.iter().sum::<f64>() / tf.a.iter().sum::<f64>();
/// assert!((dc - 1.0).abs() < 1e-12);
/// ```
pub fn butter_lowpass(order: usize, cutoff_hz: f64, fs_hz: f64) -> Result<TransferFunction> {
    check_lowpass_args(order, cutoff_hz, fs_hz)?;
    let n = order as f64;
    let pi = std::f64::consts::PI;
    // Analogue prototype (scipy.signal.buttap).
    let proto: Vec<Complex64> = (0..order)
        .map(|i| {
            let m = -(n - 1.0) + 2.0 * i as f64;
            -(Complex64::new(0.0, pi * m / (2.0 * n))).exp()
        })
        .collect();
    // Prewarp (iirfilter works at fs = 2 on the normalised frequency).
    let wn = 2.0 * cutoff_hz / fs_hz;
    let fs = 2.0;
    let warped = 2.0 * fs * (pi * wn / fs).tan();
    // lp2lp_zpk: scale the poles, gain warped^degree (degree = number of poles, no zeros).
    let p_lp: Vec<Complex64> = proto.iter().map(|p| p * warped).collect();
    let k_lp = warped.powi(order as i32);
    // bilinear_zpk at fs = 2.
    let fs2 = 2.0 * fs;
    let p_z: Vec<Complex64> = p_lp.iter().map(|p| (fs2 + p) / (fs2 - p)).collect();
    let z_z = vec![Complex64::new(-1.0, 0.0); order];
    let prod = p_lp
        .iter()
        .fold(Complex64::new(1.0, 0.0), |acc, p| acc * (fs2 - p));
    let k_z = k_lp * (Complex64::new(1.0, 0.0) / prod).re;
    // zpk2tf
    let b = poly(&z_z).iter().map(|c| k_z * c.re).collect();
    let a = poly(&p_z).iter().map(|c| c.re).collect();
    Ok(TransferFunction { b, a })
}

/// Power gain of the zero-phase (forward-backward) filter at `freq_hz`: `|B/A|²` on the unit
/// circle, the magnitude of `Q(e^{jω})` in the convergence certificate.
pub fn zero_phase_gain(tf: &TransferFunction, freq_hz: f64, fs_hz: f64) -> f64 {
    let w = 2.0 * std::f64::consts::PI * freq_hz / fs_hz;
    let eval = |c: &[f64]| {
        c.iter()
            .enumerate()
            .fold(Complex64::new(0.0, 0.0), |acc, (k, ck)| {
                acc + ck * Complex64::from_polar(1.0, -w * k as f64)
            })
    };
    let h = eval(&tf.b) / eval(&tf.a);
    h.norm_sqr()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn second_order_matches_scipy() {
        // scipy.signal.butter(2, 10, fs=1000)
        let tf = butter_lowpass(2, 10.0, 1000.0).unwrap();
        let b = [
            0.000_944_691_843_840_150_8,
            0.001_889_383_687_680_301_6,
            0.000_944_691_843_840_150_8,
        ];
        let a = [1.0, -1.911_197_067_426_073_2, 0.914_975_834_801_433_7];
        for i in 0..3 {
            assert!((tf.b[i] - b[i]).abs() < 1e-15, "b[{i}]");
            assert!((tf.a[i] - a[i]).abs() < 1e-14, "a[{i}]");
        }
    }

    #[test]
    fn cutoff_at_nyquist_is_refused() {
        let err = butter_lowpass(2, 500.0, 1000.0).unwrap_err();
        assert!(err.to_string().starts_with("cutoff_hz:"));
    }

    #[test]
    fn half_power_at_cutoff() {
        let tf = butter_lowpass(4, 50.0, 1000.0).unwrap();
        let g = zero_phase_gain(&tf, 50.0, 1000.0);
        assert!((g - 0.5).abs() < 1e-12);
    }
}
