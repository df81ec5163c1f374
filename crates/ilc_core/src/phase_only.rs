//! Phase-only inversion of an identified FIR plant (paper, "Dynamics Loop Implementation"):
//! `F(z) = H(z⁻¹)`, applied to a whole trial's error as the anti-causal correlation
//! `f[k] = Σ_n h[n]·e[k+n]` (`e = 0` past the end), i.e. `f = Hᵀe` in lifted form.
//!
//! Its frequency response is `conj(H(e^{jω}))`: `F·H = |H|²` is real and non-negative, so the
//! plant's delay and phase lag are cancelled rather than added, and learning converges wherever
//! `|H|² < 2` (with `Q` taking care of the rest).
//!
//! Short filters use the direct sum, long ones an FFT correlation on a zero-padded length
//! `L ≥ n + taps − 1` (no circular wrap), chosen by an operation-count estimate.

use crate::error::{IlcError, Result};
use rustfft::num_complex::Complex64;
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

/// How the correlation is evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// The cheaper of the two by an operation-count estimate.
    Auto,
    /// The direct sum, `O(n·taps)`.
    Direct,
    /// FFT correlation, `O(L log L)`.
    Fft,
}

/// Smallest `2^a·3^b ≥ n`: a length rustfft transforms fast.
pub fn fast_len(n: usize) -> usize {
    let mut best = n.max(1).next_power_of_two();
    let mut p3 = 1usize;
    while p3 < best {
        let mut v = p3;
        while v < n {
            v *= 2;
        }
        best = best.min(v);
        p3 *= 3;
    }
    best
}

/// Whether the FFT is expected to be cheaper than the direct sum for these sizes.
pub fn fft_is_cheaper(n: usize, taps: usize) -> bool {
    let direct = (n as f64) * (taps.min(n) as f64);
    // Overlap-save: per output sample about two transforms' worth of 5·log2(L) flops, shared
    // by two blocks, against one multiply-add per tap and sample (which vectorises well).
    let block = ((8 * taps).max(4096).next_power_of_two()).min(fast_len(n + taps - 1)) as f64;
    let per_sample = 5.0 * block.log2() * block / (block - taps as f64 + 1.0);
    let fft = n as f64 * per_sample;
    taps > 32 && fft < direct
}

/// Checks that `h` is non-empty and both signals are finite, naming the offending argument.
pub fn check(e: &[f64], h: &[f64]) -> Result<()> {
    if h.is_empty() {
        return Err(IlcError::Value {
            name: "h",
            reason: "expected at least 1 FIR tap, got 0".into(),
        });
    }
    if h.iter().any(|v| !v.is_finite()) {
        return Err(IlcError::Value {
            name: "h",
            reason: "expected finite taps, got NaN or infinity".into(),
        });
    }
    if e.iter().any(|v| !v.is_finite()) {
        return Err(IlcError::Value {
            name: "e",
            reason: "expected finite errors, got NaN or infinity".into(),
        });
    }
    Ok(())
}

/// The direct sum `f[k] = Σ_{n < min(taps, len−k)} h[n]·e[k+n]`.
fn direct(e: &[f64], h: &[f64]) -> Vec<f64> {
    (0..e.len())
        .map(|k| {
            let tail = &e[k..];
            let m = tail.len().min(h.len());
            tail[..m].iter().zip(&h[..m]).map(|(a, b)| a * b).sum()
        })
        .collect()
}

/// A reusable FFT correlator for signals of length `n` and filters of `taps` taps.
///
/// Overlap-save in blocks of `L` (a power of two, at least `8·taps` and 4096, or one block of
/// `fast_len(n + taps − 1)` for short signals): each block of `L` error samples yields
/// `L − taps + 1` outputs without circular wrap. Two real blocks share one complex transform
/// (`x = a + j·b`; the filter is real, so the result is `f_a + j·f_b`), and the filter's spectrum
/// is computed once. Blocks of 8192 stay in cache, which matters more than the operation count
/// at 10⁶ samples.
pub struct Correlator {
    n: usize,
    taps: usize,
    len: usize,
    fwd: Arc<dyn Fft<f64>>,
    inv: Arc<dyn Fft<f64>>,
}

impl Correlator {
    /// Plans the transforms for signals of `n` samples and `taps` taps.
    pub fn new(n: usize, taps: usize) -> Self {
        let taps = taps.max(1);
        let block = (8 * taps).max(4096).next_power_of_two();
        let whole = fast_len(n + taps - 1);
        let len = if whole <= block { whole } else { block };
        let mut planner = FftPlanner::new();
        Correlator {
            n,
            taps,
            len,
            fwd: planner.plan_fft_forward(len),
            inv: planner.plan_fft_inverse(len),
        }
    }

    /// `f[k] = Σ_n h[n]·e[k+n]` (`e = 0` past its end) by FFT, `E·conj(H)` per block.
    pub fn correlate(&self, e: &[f64], h: &[f64]) -> Vec<f64> {
        debug_assert_eq!(e.len(), self.n);
        debug_assert_eq!(h.len(), self.taps);
        let l = self.len;
        let valid = l - self.taps + 1;
        let norm = 1.0 / l as f64;
        // conj(H)/L, once.
        let mut hs = vec![Complex64::new(0.0, 0.0); l];
        for (z, v) in hs.iter_mut().zip(h) {
            z.re = *v;
        }
        self.fwd.process(&mut hs);
        for z in hs.iter_mut() {
            *z = z.conj() * norm;
        }
        let n = self.n;
        let mut out = vec![0.0; n];
        let mut buf = vec![Complex64::new(0.0, 0.0); l];
        let mut scratch = vec![Complex64::new(0.0, 0.0); self.fwd.get_inplace_scratch_len()];
        let mut start = 0;
        while start < n {
            let second = start + valid;
            for (i, z) in buf.iter_mut().enumerate() {
                let re = e.get(start + i).copied().unwrap_or(0.0);
                let im = e.get(second + i).copied().unwrap_or(0.0);
                *z = Complex64::new(re, im);
            }
            self.fwd.process_with_scratch(&mut buf, &mut scratch);
            for (z, hk) in buf.iter_mut().zip(&hs) {
                *z *= hk;
            }
            self.inv.process_with_scratch(&mut buf, &mut scratch);
            for (i, z) in buf.iter().take(valid).enumerate() {
                if let Some(o) = out.get_mut(start + i) {
                    *o = z.re;
                }
                if let Some(o) = out.get_mut(second + i) {
                    *o = z.im;
                }
            }
            start += 2 * valid;
        }
        out
    }
}

/// The phase-only learning filter `f = Hᵀe` (`f[k] = Σ_n h[n]·e[k+n]`), same length as `e`.
///
/// ```
/// // A pure delay of 2 samples: the filter advances the error by 2 samples.
/// let f = ilc_core::phase_only::phase_only_filter(&[1.0, 2.0, 3.0, 4.0], &[0.0, 0.0, 1.0]).unwrap();
/// assert_eq!(f, vec![3.0, 4.0, 0.0, 0.0]);
/// ```
pub fn phase_only_filter(e: &[f64], h: &[f64]) -> Result<Vec<f64>> {
    phase_only_filter_with(e, h, Method::Auto)
}

/// [`phase_only_filter`] with the evaluation method chosen by the caller (the two agree to
/// rounding, about 1e-13 of `max|e|·Σ|h|`).
pub fn phase_only_filter_with(e: &[f64], h: &[f64], method: Method) -> Result<Vec<f64>> {
    check(e, h)?;
    if e.is_empty() {
        return Ok(Vec::new());
    }
    let use_fft = match method {
        Method::Auto => fft_is_cheaper(e.len(), h.len()),
        Method::Direct => false,
        Method::Fft => true,
    };
    if use_fft {
        Ok(Correlator::new(e.len(), h.len()).correlate(e, h))
    } else {
        Ok(direct(e, h))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_len_is_smooth_and_not_short() {
        for n in [1, 2, 5, 7, 100, 1000, 1_000_999] {
            let l = fast_len(n);
            assert!(l >= n);
            let mut v = l;
            while v.is_multiple_of(2) {
                v /= 2;
            }
            while v.is_multiple_of(3) {
                v /= 3;
            }
            assert_eq!(v, 1, "{l}");
        }
    }

    #[test]
    fn fft_and_direct_agree() {
        let e: Vec<f64> = (0..300).map(|k| ((k * 37 % 101) as f64).sin()).collect();
        let h: Vec<f64> = (0..70).map(|k| 1e-3 * (k as f64 * 0.3).cos()).collect();
        let a = phase_only_filter_with(&e, &h, Method::Direct).unwrap();
        let b = phase_only_filter_with(&e, &h, Method::Fft).unwrap();
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-15, "{x} {y}");
        }
    }
}
