//! A regularised inverse beside the paper's phase-only update: the norm-optimal ILC step
//! (Amann, Owens & Rogers 1996) in the frequency domain.
//!
//! Each update minimises `‖e^{(j+1)}‖² + ρ·‖u^{(j+1)} − u^{(j)}‖²` for the identified FIR plant
//! `G = H`, whose solution in lifted form is `Δu = (HᵀH + ρI)⁻¹Hᵀe`. The lifted matrices of a
//! 10⁴-sample trial would be 10⁴ × 10⁴, so the product is evaluated on a zero-padded circular
//! extension of length `L ≥ n + 2·taps` where `H` is diagonal:
//! `ΔU(ω) = conj(H(ω))·E(ω) / (|H(ω)|² + ρ)`. The weight `ρ` (dimensionless, relative to the
//! plant's unit DC gain) trades speed for noise: the error at a frequency shrinks per iteration
//! by `ρ/(|H|² + ρ)`, against `1 − |H|²` for phase-only; where `|H| → 0` the step tends to
//! `conj(H)·E/ρ` and stays bounded.

use crate::error::{IlcError, Result};
use crate::phase_only::{check, fast_len};
use rustfft::num_complex::Complex64;
use rustfft::FftPlanner;

/// The norm-optimal input step `Δu = (HᵀH + ρI)⁻¹Hᵀe` for one signal, same length as `e`.
///
/// Errors: `rho` not positive and finite, empty or non-finite `h`, non-finite `e`.
pub fn norm_optimal_step(e: &[f64], h: &[f64], rho: f64) -> Result<Vec<f64>> {
    check(e, h)?;
    if !(rho.is_finite() && rho > 0.0) {
        return Err(IlcError::Value {
            name: "rho",
            reason: format!("expected a positive, finite regularisation weight, got {rho}"),
        });
    }
    if e.is_empty() {
        return Ok(Vec::new());
    }
    let l = fast_len(e.len() + 2 * h.len());
    let mut planner = FftPlanner::new();
    let fwd = planner.plan_fft_forward(l);
    let inv = planner.plan_fft_inverse(l);
    let mut ez = vec![Complex64::new(0.0, 0.0); l];
    let mut hz = vec![Complex64::new(0.0, 0.0); l];
    for (z, v) in ez.iter_mut().zip(e) {
        z.re = *v;
    }
    for (z, v) in hz.iter_mut().zip(h) {
        z.re = *v;
    }
    fwd.process(&mut ez);
    fwd.process(&mut hz);
    for (ek, hk) in ez.iter_mut().zip(&hz) {
        *ek = hk.conj() * *ek / (hk.norm_sqr() + rho);
    }
    inv.process(&mut ez);
    let norm = 1.0 / l as f64;
    Ok(ez[..e.len()].iter().map(|c| c.re * norm).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_weight_inverts_a_delay() {
        // G = z^-3: Δu should be e advanced by three samples, times 1/(1 + ρ).
        let e: Vec<f64> = (0..64).map(|k| (k as f64 * 0.2).sin()).collect();
        let h = [0.0, 0.0, 0.0, 1.0];
        let du = norm_optimal_step(&e, &h, 1e-3).unwrap();
        for k in 0..60 {
            assert!((du[k] - e[k + 3] / 1.001).abs() < 1e-12);
        }
    }

    /// The documented formula evaluated independently: a naive O(L²) DFT of the zero-padded
    /// signals, `ΔU = conj(H)·E/(|H|² + ρ)`, and the naive inverse, on the same length `L`.
    fn by_naive_dft(e: &[f64], h: &[f64], rho: f64, l: usize) -> Vec<f64> {
        let dft = |x: &[f64]| -> Vec<Complex64> {
            (0..l)
                .map(|k| {
                    x.iter()
                        .enumerate()
                        .fold(Complex64::new(0.0, 0.0), |acc, (n, v)| {
                            let w = -2.0 * std::f64::consts::PI * (k * n % l) as f64 / l as f64;
                            acc + v * Complex64::from_polar(1.0, w)
                        })
                })
                .collect()
        };
        let (ek, hk) = (dft(e), dft(h));
        let du: Vec<Complex64> = ek
            .iter()
            .zip(&hk)
            .map(|(e, h)| h.conj() * e / (h.norm_sqr() + rho))
            .collect();
        (0..e.len())
            .map(|n| {
                du.iter().enumerate().fold(0.0, |acc, (k, d)| {
                    let w = 2.0 * std::f64::consts::PI * (k * n % l) as f64 / l as f64;
                    acc + (d * Complex64::from_polar(1.0, w)).re
                }) / l as f64
            })
            .collect()
    }

    #[test]
    fn the_step_is_the_regularised_inverse_on_the_padded_circle() {
        // 30 samples, 4 taps: L = fast_len(30 + 2·4) = 48 (the circular extension's length
        // shapes the result, so a different L shows). A plant with lag and gain, not a delay.
        let e: Vec<f64> = (0..30)
            .map(|k| (k as f64 * 0.37).sin() + 0.2 * (k as f64 * 1.9).cos())
            .collect();
        let h = [0.05, 0.4, 0.35, 0.1];
        assert_eq!(fast_len(e.len() + 2 * h.len()), 48);
        for rho in [0.3, 2.0] {
            let du = norm_optimal_step(&e, &h, rho).unwrap();
            let want = by_naive_dft(&e, &h, rho, 48);
            assert_eq!(du.len(), 30);
            for (a, b) in du.iter().zip(&want) {
                // Achieved: ~1e-15.
                assert!((a - b).abs() < 1e-12, "rho {rho}: {a} vs {b}");
            }
        }
        // And it is not the answer on another length (so the check above pins L).
        let other = by_naive_dft(&e, &h, 0.3, 36);
        let du = norm_optimal_step(&e, &h, 0.3).unwrap();
        assert!(du.iter().zip(&other).any(|(a, b)| (a - b).abs() > 1e-6));
    }

    #[test]
    fn a_large_weight_shrinks_the_step_towards_the_scaled_correlation() {
        // ρ ≫ |H|²: Δu → Hᵀe/ρ, the phase-only step divided by ρ (achieved: ~1e-6 relative).
        let e: Vec<f64> = (0..40).map(|k| (k as f64 * 0.21).cos()).collect();
        let h = [0.0, 0.5, 0.5];
        let rho = 1e6;
        let du = norm_optimal_step(&e, &h, rho).unwrap();
        let f = crate::phase_only::phase_only_filter(&e, &h).unwrap();
        for (a, b) in du.iter().zip(&f) {
            assert!((a * rho - b).abs() < 1e-5, "{a} {b}");
        }
        assert_eq!(norm_optimal_step(&[], &h, 1.0).unwrap(), Vec::<f64>::new());
    }

    #[test]
    fn bad_weights_taps_and_errors_are_refused_naming_the_argument() {
        let e = [0.1, 0.2, 0.3];
        for rho in [0.0, -1.0, f64::INFINITY, f64::NAN] {
            let msg = norm_optimal_step(&e, &[1.0], rho).unwrap_err().to_string();
            assert!(msg.starts_with("rho:"), "{rho}: {msg}");
        }
        assert!(norm_optimal_step(&e, &[1.0], f64::MIN_POSITIVE).is_ok());
        let msg = norm_optimal_step(&e, &[], 1.0).unwrap_err().to_string();
        assert!(msg.starts_with("h:"), "{msg}");
        let msg = norm_optimal_step(&[f64::NAN], &[1.0], 1.0)
            .unwrap_err()
            .to_string();
        assert!(msg.starts_with("e:"), "{msg}");
    }
}
