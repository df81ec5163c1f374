//! Convergence certificate of the dynamic ILC in the frequency domain.
//!
//! For a trial long against the plant's memory, the error of `u ← Q(u + γ·L·e)` on a plant `G`
//! evolves per frequency as `e^{(j+1)}(ω) ≈ Q(ω)(1 − γ·L(ω)·G(ω))·e^{(j)}(ω)` (plus the part of
//! the reference `Q` removes). Learning contracts where
//! `ρ(ω) = |Q(ω)|·|1 − γ·L(ω)·G(ω)| < 1` and grows where it exceeds 1. Here `L = conj(Ĥ)`
//! (phase-only, `F(z) = Ĥ(z⁻¹)`) or `conj(Ĥ)/(|Ĥ|² + ρ_w)` (norm-optimal), `Ĥ` the identified
//! FIR, `G` any FIR model of the plant (the identified one, or the true servo's linear model in
//! simulation), `Q` the zero-phase Butterworth (`|Q| = |B/A|²`) or 1.
//!
//! The largest safe gain solves `|1 − γc| ≤ 1/|Q|` (`c = L·G`) at every frequency: the quadratic
//! `|c|²γ² − 2Re(c)γ + 1 − 1/|Q|² ≤ 0` has the root `γ⁺ = (Re c + √(Re c² − |c|²(1 − 1/|Q|²)))/|c|²`,
//! and the certificate's bound is the smallest `γ⁺` over the grid.

use crate::butterworth::zero_phase_gain;
use crate::dynamic_ilc::QFilter;
use crate::error::{IlcError, Result};
use rustfft::num_complex::Complex64;
use rustfft::FftPlanner;

/// Which learning filter `L` the update uses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Learning {
    /// `L = conj(Ĥ)` (the paper).
    PhaseOnly,
    /// `L = conj(Ĥ)/(|Ĥ|² + rho)`.
    NormOptimal {
        /// Regularisation weight ρ_w (> 0).
        rho: f64,
    },
}

/// Per-frequency contraction factors and the gain bound.
#[derive(Debug, Clone, PartialEq)]
pub struct Certificate {
    /// Frequency grid from 0 to the Nyquist frequency, Hz.
    pub freq_hz: Vec<f64>,
    /// `|Q(e^{jω})|` on the grid (1 without a Q filter).
    pub q_gain: Vec<f64>,
    /// `ρ(ω) = |Q|·|1 − γ·L·G|` for the given gain.
    pub contraction: Vec<f64>,
    /// The largest γ for which `ρ(ω) ≤ 1` on the whole grid (0 if none is).
    pub max_safe_gain: f64,
}

impl Certificate {
    /// The largest contraction factor on the grid: learning diverges somewhere above 1.
    pub fn max_contraction(&self) -> f64 {
        self.contraction.iter().fold(0.0, |a: f64, b| a.max(*b))
    }
}

/// `Σ_k h[k]·e^{−jωk}` by Horner's rule in `z⁻¹`.
pub fn fir_response(h: &[f64], w: f64) -> Complex64 {
    let zinv = Complex64::from_polar(1.0, -w);
    h.iter()
        .rev()
        .fold(Complex64::new(0.0, 0.0), |acc, hk| acc * zinv + hk)
}

/// `H(e^{iω_k})` on the grid `ω_k = π k / (n_freq − 1)`, `k < n_freq`, by one FFT: on that
/// grid `e^{−iω_k n}` has period `N = 2(n_freq − 1)` in `n`, so the taps folded modulo `N` give
/// the same sums exactly (the certificate's grid, 0 .. fs/2).
pub fn fir_response_grid(h: &[f64], n_freq: usize) -> Vec<Complex64> {
    let n = 2 * n_freq.saturating_sub(1).max(1);
    let mut buf = vec![Complex64::new(0.0, 0.0); n];
    for (k, hk) in h.iter().enumerate() {
        buf[k % n] += hk;
    }
    FftPlanner::new().plan_fft_forward(n).process(&mut buf);
    buf.truncate(n_freq);
    buf
}

/// The certificate of `u ← Q(u + gain·L·e)` with learning filter from `h_model`, on the plant
/// `g_plant` (FIR taps, impulse response at `fs_hz`), over `n_freq ≥ 2` frequencies.
pub fn certificate(
    h_model: &[f64],
    g_plant: &[f64],
    gain: f64,
    learning: Learning,
    q: Option<QFilter>,
    fs_hz: f64,
    n_freq: usize,
) -> Result<Certificate> {
    check_args(h_model, g_plant, gain, learning, fs_hz, n_freq)?;
    let tf = q.map(|q| q.design()).transpose()?;
    let mut cert = Certificate {
        freq_hz: Vec::with_capacity(n_freq),
        q_gain: Vec::with_capacity(n_freq),
        contraction: Vec::with_capacity(n_freq),
        max_safe_gain: f64::INFINITY,
    };
    let (hms, gps) = (
        fir_response_grid(h_model, n_freq),
        fir_response_grid(g_plant, n_freq),
    );
    for (i, (&hm, &gp)) in hms.iter().zip(&gps).enumerate() {
        let f = 0.5 * fs_hz * i as f64 / (n_freq - 1) as f64;
        let l = match learning {
            Learning::PhaseOnly => hm.conj(),
            Learning::NormOptimal { rho } => hm.conj() / (hm.norm_sqr() + rho),
        };
        let c = l * gp;
        let qg = tf.as_ref().map_or(1.0, |tf| zero_phase_gain(tf, f, fs_hz));
        let rho_w = qg * (Complex64::new(1.0, 0.0) - gain * c).norm();
        let bound = safe_gain_bound(c, qg);
        cert.max_safe_gain = cert.max_safe_gain.min(bound);
        cert.freq_hz.push(f);
        cert.q_gain.push(qg);
        cert.contraction.push(rho_w);
    }
    Ok(cert)
}

/// Checks the arguments of [`certificate`]; each error names its argument.
fn check_args(
    h_model: &[f64],
    g_plant: &[f64],
    gain: f64,
    learning: Learning,
    fs_hz: f64,
    n_freq: usize,
) -> Result<()> {
    if h_model.is_empty() || h_model.iter().any(|v| !v.is_finite()) {
        return Err(IlcError::Value {
            name: "h",
            reason: "expected at least one finite FIR tap".into(),
        });
    }
    if g_plant.is_empty() || g_plant.iter().any(|v| !v.is_finite()) {
        return Err(IlcError::Value {
            name: "g_plant",
            reason: "expected at least one finite FIR tap of the plant".into(),
        });
    }
    if !(fs_hz.is_finite() && fs_hz > 0.0) {
        return Err(IlcError::Value {
            name: "fs_hz",
            reason: format!("expected a positive, finite sampling rate in Hz, got {fs_hz}"),
        });
    }
    if n_freq < 2 {
        return Err(IlcError::Value {
            name: "n_freq",
            reason: format!("expected at least 2 frequencies, got {n_freq}"),
        });
    }
    if !gain.is_finite() {
        return Err(IlcError::Value {
            name: "gain",
            reason: format!("expected a finite learning gain, got {gain}"),
        });
    }
    if let Learning::NormOptimal { rho } = learning {
        if !(rho.is_finite() && rho > 0.0) {
            return Err(IlcError::Value {
                name: "rho",
                reason: format!("expected a positive, finite regularisation weight, got {rho}"),
            });
        }
    }
    Ok(())
}

/// The largest γ with `|Q(1 − γ·c)| ≤ 1` at one frequency, for `c = L·G` and Q's gain `qg`
/// there (0 where no γ > 0 contracts; infinite where every γ does).
fn safe_gain_bound(c: Complex64, qg: f64) -> f64 {
    if qg <= 0.0 {
        return f64::INFINITY;
    }
    let r2 = 1.0 / (qg * qg);
    let c2 = c.norm_sqr();
    if c2 < 1e-300 {
        return if qg <= 1.0 { f64::INFINITY } else { 0.0 };
    }
    let disc = c.re * c.re - c2 * (1.0 - r2);
    if disc < 0.0 {
        0.0
    } else {
        ((c.re + disc.sqrt()) / c2).max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pure_delay_is_safe_below_two() {
        let h = [0.0, 0.0, 1.0];
        let c = certificate(&h, &h, 1.0, Learning::PhaseOnly, None, 1000.0, 65).unwrap();
        assert!((c.max_safe_gain - 2.0).abs() < 1e-12);
        assert!(c.max_contraction() < 1e-12);
        let c = certificate(&h, &h, 2.5, Learning::PhaseOnly, None, 1000.0, 65).unwrap();
        assert!(c.max_contraction() > 1.0);
    }

    #[test]
    fn the_fft_grid_equals_the_direct_sum_even_for_taps_longer_than_the_fft() {
        let h: Vec<f64> = (0..300)
            .map(|k| ((k * 7919) % 101) as f64 / 101.0 - 0.4)
            .collect();
        for n_freq in [2, 17, 65, 129] {
            let grid = fir_response_grid(&h, n_freq);
            for (k, g) in grid.iter().enumerate() {
                let w = std::f64::consts::PI * k as f64 / (n_freq - 1) as f64;
                assert!(
                    (g - fir_response(&h, w)).norm() < 1e-9,
                    "n_freq {n_freq}, k {k}"
                );
            }
        }
    }

    #[test]
    fn the_safe_gain_at_one_frequency_solves_the_quadratic() {
        // Hand values of γ⁺ = (Re c + √(Re c² − |c|²(1 − 1/qg²)))/|c|².
        let c = |re, im| Complex64::new(re, im);
        assert_eq!(safe_gain_bound(c(1.0, 0.0), 1.0), 2.0);
        assert_eq!(safe_gain_bound(c(1.0, 0.0), 0.5), 3.0); // |1 − 3| = 2 = 1/qg
        assert_eq!(safe_gain_bound(c(1.0, 0.0), 2.0), 1.5); // |1 − 1.5| = 0.5 = 1/qg
        assert_eq!(safe_gain_bound(c(-1.0, 0.0), 0.5), 1.0); // |1 + 1| = 2 = 1/qg
        assert_eq!(safe_gain_bound(c(0.0, 2.0), 0.5), 12f64.sqrt() / 4.0); // |1 − γ·2j| = 2
                                                                           // No positive gain contracts: the wrong sign, or a purely imaginary c at unit Q.
        assert_eq!(safe_gain_bound(c(-1.0, 0.0), 1.0), 0.0);
        assert_eq!(safe_gain_bound(c(0.0, 1.0), 1.0), 0.0);
        assert_eq!(safe_gain_bound(c(0.0, 2.0), 2.0), 0.0); // disc < 0
                                                            // Q blocks the frequency (qg ≤ 0): every gain is safe there.
        assert_eq!(safe_gain_bound(c(1.0, 0.0), 0.0), f64::INFINITY);
        assert_eq!(safe_gain_bound(c(1.0, 0.0), -0.1), f64::INFINITY);
        // Nothing is learnt there (c = 0): safe while Q does not amplify, never if it does.
        assert_eq!(safe_gain_bound(c(0.0, 0.0), 1.0), f64::INFINITY);
        assert_eq!(safe_gain_bound(c(1e-160, 0.0), 0.5), f64::INFINITY);
        assert_eq!(safe_gain_bound(c(0.0, 0.0), 1.5), 0.0);
    }
}
