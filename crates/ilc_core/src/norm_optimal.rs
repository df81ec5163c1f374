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
}
