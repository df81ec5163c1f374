//! Digital Butterworth low-pass design, the Q filter of the dynamic ILC (paper, eq. of
//! "Compensating Motor Dynamic": `u ← Q(z)(u + F(z)e)`), and the check that float64 can hold it.
//! (One file of ~370 lines plus tests: the check works on the design's analogue poles, which
//! only the design step has.)
//!
//! Follows `scipy.signal.butter(order, cutoff_hz, fs=fs_hz)` step by step so the coefficients
//! agree to rounding: analogue prototype poles `p_m = −exp(jπm/(2N))`, `m = −N+1, −N+3, …, N−1`
//! (no zeros, gain 1); prewarped cutoff `ω = 4·tan(π·Wn/2)` with `Wn = 2·cutoff/fs`; low-pass
//! scaling `p ← ω·p`, `k ← ω^N`; bilinear transform at `fs = 2` (`z = (4 + s)/(4 − s)`, the N zeros
//! at infinity go to −1, `k ← k·Re(1/Π(4 − p))`); then the polynomials `b = k·poly(z)`,
//! `a = poly(p)` (real parts: the roots come in conjugate pairs).
//!
//! **Representability.** filtfilt runs the transfer function `b, a`, whose denominator is a
//! polynomial with `N` roots clustered near `z = 1` (low cutoffs) or `z = −1` (cutoffs near
//! Nyquist). Rounding its coefficients to float64 moves the roots; for a cluster the move is
//! large (at order 8 and `cutoff_hz/fs_hz = 0.499`, scipy's rounded `a` has a root of radius
//! 1.015: the filter is unstable and filtfilt returns 1e14..1e23). Every design is therefore
//! checked before it is returned ([`check_representable`]):
//!
//! - **pole radius**: to first order a coefficient error `Δa_k` moves pole `p_i` by
//!   `−Σ Δa_k p_i^(N−k) / Π_(j≠i)(p_i − p_j)`. Forming `a` by `N` convolutions leaves
//!   `|Δa_k| ≤ N·ε·c_k`, `c = poly(−|p|)`, so the move is at most
//!   `N·ε·Π_j(|p_i| + |p_j|) / Π_(j≠i)|p_i − p_j|` (a closed form: `Σ c_k |p_i|^(N−k)`). The design
//!   is refused where that bound exceeds [`POLE_MOVE_TOL`] (1e-8) of the pole's distance to the
//!   unit circle. The bound is smooth in the cutoff (unlike the rounding itself), so the
//!   representable cutoffs of an order form one interval, symmetric about `fs/4`
//!   ([`representable_ratios`]): order 2 from 6.9e-5·fs, order 4 from 5.9e-3·fs, order 8 from
//!   0.057·fs, order 12 from 0.11·fs; none above order 21.
//! - **DC gain**: the rounded coefficients' `Σb/Σa` must be 1 within [`DC_GAIN_TOL`].
//!
//! Why 1e-8: the rounding of `a` differs between any two implementations, and in a design near
//! the limit a one-ulp difference moves filtfilt's output by about the bound times the signal.
//! The coefficients here are scipy's to the bit (its operation order is followed, see [`poly`]
//! and [`np_div`]); what remains is the initial state, which scipy solves with LAPACK. At 1e-8
//! an accepted design's output is within ~2e-10 of scipy's, relative to the signal's peak; at
//! 1e-5 it was up to 5e-8 (`tests/test_filters.py` sweeps orders 1-12 over 0.001-0.499·fs).
//! The refused designs include every one whose rounded denominator is unstable (scipy's output
//! there reaches 1e14..1e190: orders 8-12 near Nyquist and at low cutoffs).

use crate::error::{IlcError, Result};
use rustfft::num_complex::Complex64;

/// Largest accepted first-order bound on a pole's move under coefficient rounding, as a
/// fraction of the pole's distance to the unit circle.
pub const POLE_MOVE_TOL: f64 = 1e-8;
/// Largest accepted error of the rounded design's DC gain `Σb/Σa` (exactly 1 in exact arithmetic).
pub const DC_GAIN_TOL: f64 = 1e-8;
/// Highest order considered. Every Butterworth above order 21 fails the pole check at any
/// cutoff (the bound at the best cutoff, `fs/4`, is 1.0e-8 at order 22 and doubles with each
/// order); the cap keeps the O(order²) check cheap for an absurd `order`.
pub const MAX_ORDER: usize = 64;

/// Transfer-function coefficients of a digital filter, `H(z) = B(z⁻¹)/A(z⁻¹)` with `a[0] = 1`.
#[derive(Debug, Clone, PartialEq)]
pub struct TransferFunction {
    /// Numerator coefficients `b[0..=N]`.
    pub b: Vec<f64>,
    /// Denominator coefficients `a[0..=N]`, `a[0] = 1`.
    pub a: Vec<f64>,
}

/// The design in zero-pole-gain form (`scipy.signal.butter(..., output="zpk")`), with the
/// analogue poles it came from (the bilinear transform of these gives accurate pole distances).
#[derive(Debug, Clone, PartialEq)]
pub struct Zpk {
    /// Digital poles, inside the unit circle.
    pub poles: Vec<Complex64>,
    /// Gain `k` of `b = k·poly(zeros)`; the `N` zeros are all at −1.
    pub gain: f64,
    /// The prewarped analogue poles `s_i` (`p_i = (4 + s_i)/(4 − s_i)`).
    pub analog: Vec<Complex64>,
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
/// of convolutions with `[1, −r_i]`, each output a two-term complex dot product summed as
/// numpy's BLAS-backed `np.convolve` sums it (real and imaginary products accumulated apart,
/// then combined): that rounding is scipy's, and the denominator of an ill-conditioned design
/// is sensitive to it.
fn poly(roots: &[Complex64]) -> Vec<Complex64> {
    let mut c = vec![Complex64::new(1.0, 0.0)];
    for r in roots {
        let (yr, yi) = (-r.re, -r.im); // the factor [−r, 1], its 1 real
        let mut next = Vec::with_capacity(c.len() + 1);
        next.push(c[0]);
        for i in 1..c.len() {
            let (x0, x1) = (c[i - 1], c[i]);
            let d0 = x0.re * yr + x1.re;
            let d1 = x0.im * yi + x1.im * 0.0;
            let d2 = x0.re * yi + x1.re * 0.0;
            let d3 = x0.im * yr + x1.im;
            next.push(Complex64::new(d0 - d1, d2 + d3));
        }
        let last = c[c.len() - 1];
        next.push(Complex64::new(
            last.re * yr - last.im * yi,
            last.re * yi + last.im * yr,
        ));
        c = next;
    }
    c
}

/// Complex division as numpy's `CDOUBLE_divide` does it (Smith's method, the reciprocal of the
/// scaled denominator multiplied in): scipy's bilinear transform divides with it, and matching
/// its rounding keeps the coefficients, and so filtfilt's output, closer to scipy's.
fn np_div(a: Complex64, b: Complex64) -> Complex64 {
    let (in1r, in1i, in2r, in2i) = (a.re, a.im, b.re, b.im);
    if in2r.abs() >= in2i.abs() {
        if in2r == 0.0 && in2i == 0.0 {
            return Complex64::new(in1r / in2r.abs(), in1i / in2i.abs());
        }
        let rat = in2i / in2r;
        let scl = 1.0 / (in2r + in2i * rat);
        Complex64::new((in1r + in1i * rat) * scl, (in1i - in1r * rat) * scl)
    } else {
        let rat = in2r / in2i;
        let scl = 1.0 / (in2i + in2r * rat);
        Complex64::new((in1r * rat + in1i) * scl, (in1i * rat - in1r) * scl)
    }
}

/// The zero-pole-gain design of `order` at normalised cutoff `ratio = cutoff_hz/fs_hz`
/// (`0 < ratio < 1/2`, `order ≥ 1`; not checked here).
fn zpk_of_ratio(order: usize, ratio: f64) -> Zpk {
    let n = order as f64;
    let pi = std::f64::consts::PI;
    // Analogue prototype (scipy.signal.buttap). numpy divides the complex `jπm` by the real
    // `2N` as a complex division, which multiplies by the reciprocal: so do we.
    let inv = 1.0 / (2.0 * n);
    let proto = (0..order).map(move |i| {
        let m = -(n - 1.0) + 2.0 * i as f64;
        -(Complex64::new(0.0, (pi * m) * inv)).exp()
    });
    // Prewarp (iirfilter works at fs = 2 on the normalised frequency Wn = 2·ratio).
    let fs = 2.0;
    let warped = 2.0 * fs * (pi * (2.0 * ratio) / fs).tan();
    // lp2lp_zpk: scale the poles, gain warped^degree (degree = number of poles, no zeros).
    let analog: Vec<Complex64> = proto.map(|p| p * warped).collect();
    let k_lp = warped.powf(order as f64); // numpy's `wo**degree` is libm's pow
                                          // bilinear_zpk at fs = 2.
    let fs2 = 2.0 * fs;
    let one = Complex64::new(1.0, 0.0);
    let poles = analog.iter().map(|p| np_div(fs2 + p, fs2 - p)).collect();
    let prod = analog
        .iter()
        .fold(Complex64::new(1.0, 0.0), |acc, p| acc * (fs2 - p));
    let gain = k_lp * np_div(one, prod).re;
    Zpk {
        poles,
        gain,
        analog,
    }
}

/// Butterworth low-pass in zero-pole-gain form (`scipy.signal.butter(..., output="zpk")`),
/// after checking the arguments and `order ≤` [`MAX_ORDER`] (not representability as a
/// transfer function: zpk form holds every order).
pub fn butter_zpk(order: usize, cutoff_hz: f64, fs_hz: f64) -> Result<Zpk> {
    check_lowpass_args(order, cutoff_hz, fs_hz)?;
    if order > MAX_ORDER {
        return Err(IlcError::Value {
            name: "order",
            reason: format!("expected an order of at most {MAX_ORDER}, got {order}"),
        });
    }
    Ok(zpk_of_ratio(order, cutoff_hz / fs_hz))
}

/// The transfer function of a design (`scipy.signal.zpk2tf`), no check.
fn tf_of(zpk: &Zpk) -> TransferFunction {
    let zeros = vec![Complex64::new(-1.0, 0.0); zpk.poles.len()];
    let b = poly(&zeros).iter().map(|c| zpk.gain * c.re).collect();
    let a = poly(&zpk.poles).iter().map(|c| c.re).collect();
    TransferFunction { b, a }
}

/// First-order bound on how far rounding `a = poly(p)` to float64 can move a pole, as a fraction
/// of that pole's distance to the unit circle, maximised over the poles (see the module's
/// documentation). `+∞` where a distance underflows; computed in logarithms so that products of
/// up to [`MAX_ORDER`] factors neither overflow nor underflow.
///
/// Pole differences and distances come from the analogue poles, which keeps them accurate for a
/// tight cluster: `p_i − p_j = 8(s_i − s_j)/((4 − s_i)(4 − s_j))` and
/// `1 − |p|² = −16·Re(s)/|4 − s|²`.
pub fn pole_move_bound(zpk: &Zpk) -> f64 {
    let n = zpk.poles.len();
    let eps = f64::EPSILON;
    let mut worst = 0.0f64;
    for i in 0..n {
        let (pi, si) = (zpk.poles[i], zpk.analog[i]);
        let ri = pi.norm();
        let mut log = (n as f64 * eps).ln();
        for j in 0..n {
            log += (ri + zpk.poles[j].norm()).ln();
            if j != i {
                let sj = zpk.analog[j];
                let diff = 8.0 * (si - sj) / ((4.0 - si) * (4.0 - sj));
                log -= diff.norm().ln();
            }
        }
        let one_minus_r2 = -16.0 * si.re / (4.0 - si).norm_sqr();
        log -= (one_minus_r2 / (1.0 + ri)).ln();
        let bound = log.exp();
        // NaN (0/0 cannot occur for distinct Butterworth poles) counts as unrepresentable.
        worst = if bound.is_nan() {
            f64::INFINITY
        } else {
            worst.max(bound)
        };
    }
    worst
}

/// Whether the order-`order` design at `ratio = cutoff_hz/fs_hz` passes the pole check.
fn pole_check_passes(order: usize, ratio: f64) -> bool {
    order <= MAX_ORDER && pole_move_bound(&zpk_of_ratio(order, ratio)) <= POLE_MOVE_TOL
}

/// The interval of `cutoff_hz/fs_hz` whose order-`order` designs pass the pole check, or `None`
/// when none does. The bound falls monotonically from either end of `(0, 1/2)` to `1/4`, where
/// the bilinear map puts the poles farthest from each other's images, and is symmetric about it
/// (`ratio ↔ 1/2 − ratio` maps `z ↔ −z`), so the interval is `[lo, 1/2 − lo]`; `lo` is found by
/// bisection in `log(ratio)` to 0.1 %.
pub fn representable_ratios(order: usize) -> Option<(f64, f64)> {
    if !pole_check_passes(order, 0.25) {
        return None;
    }
    let (mut bad, mut good) = (1e-300f64.ln(), 0.25f64.ln());
    if pole_check_passes(order, bad.exp()) {
        return Some((bad.exp(), 0.5 - bad.exp()));
    }
    while good - bad > 1e-3 {
        let mid = 0.5 * (bad + good);
        if pole_check_passes(order, mid.exp()) {
            good = mid;
        } else {
            bad = mid;
        }
    }
    Some((good.exp(), 0.5 - good.exp()))
}

/// Refuses a design whose float64 transfer function does not hold the Butterworth filter: a
/// pole-move bound over [`POLE_MOVE_TOL`] or a DC gain off by more than [`DC_GAIN_TOL`]. The
/// error names `cutoff_hz` (its message starts `cutoff_hz: cutoff_hz/fs_hz = …`), the order,
/// the representable cutoffs of this order and the highest order this cutoff allows.
pub fn check_representable(
    order: usize,
    cutoff_hz: f64,
    fs_hz: f64,
    zpk: &Zpk,
    tf: &TransferFunction,
) -> Result<()> {
    let bound = pole_move_bound(zpk);
    // NaN (never expected) fails both comparisons: refused.
    let poles_ok = bound <= POLE_MOVE_TOL;
    let dc = tf.b.iter().sum::<f64>() / tf.a.iter().sum::<f64>();
    let finite = tf.b.iter().chain(&tf.a).all(|v| v.is_finite());
    if poles_ok && (dc - 1.0).abs() <= DC_GAIN_TOL && finite {
        return Ok(());
    }
    let why = if !poles_ok {
        let radius = zpk.poles.iter().fold(0.0f64, |m, p| m.max(p.norm()));
        format!(
            "rounding its denominator can move a pole (designed radius up to {radius:.6}) by {bound:.1e} \
             of its distance to the unit circle, over the {POLE_MOVE_TOL:.0e} that keeps the \
             filter stable and its output within ~1e-9 of the Butterworth's and of scipy's"
        )
    } else {
        format!("its rounded DC gain Σb/Σa = {dc} is off by more than {DC_GAIN_TOL:.0e}")
    };
    Err(refusal(order, cutoff_hz, fs_hz, &why))
}

/// The error for an unrepresentable design, with the ways out: the cutoffs this order allows
/// and the highest order this cutoff allows.
fn refusal(order: usize, cutoff_hz: f64, fs_hz: f64, why: &str) -> IlcError {
    let ratio = cutoff_hz / fs_hz;
    let range = match representable_ratios(order) {
        Some((lo, hi)) => format!(
            "at order {order} cutoff_hz must lie within [{}, {}] Hz",
            four_digits(lo * fs_hz),
            four_digits(hi * fs_hz)
        ),
        None => format!("no cutoff is representable at order {order}"),
    };
    let lower = (1..order.min(MAX_ORDER + 1))
        .rev()
        .find(|&m| pole_check_passes(m, ratio))
        .map_or(String::new(), |m| {
            format!("; at this cutoff use order ≤ {m}")
        });
    IlcError::Value {
        name: "cutoff_hz",
        reason: format!(
            "cutoff_hz/fs_hz = {ratio:e} (cutoff_hz = {cutoff_hz} Hz, fs_hz = {fs_hz} Hz) is not \
             representable as an order-{order} Butterworth transfer function in float64: {why}. \
             At fs_hz = {fs_hz} Hz, {range}{lower}, or resample the signal"
        ),
    }
}

/// `v` with four significant digits, without an exponent inside 1e-3..1e7 Hz.
fn four_digits(v: f64) -> String {
    if !(1e-3..1e7).contains(&v.abs()) {
        return format!("{v:.3e}");
    }
    let decimals = (3 - v.abs().log10().floor() as i32).max(0) as usize;
    format!("{v:.decimals$}")
}

/// Butterworth low-pass of `order` with its −3 dB point at `cutoff_hz`, for signals sampled at
/// `fs_hz`: `scipy.signal.butter(order, cutoff_hz, fs=fs_hz)` (output "ba"), refused (naming
/// `cutoff_hz` and the order) where float64 cannot represent it ([`check_representable`]).
///
/// ```
/// let tf = ilc_core::butterworth::butter_lowpass(2, 10.0, 1000.0).unwrap();
/// let dc: f64 = tf.b.iter().sum::<f64>() / tf.a.iter().sum::<f64>();
/// assert!((dc - 1.0).abs() < 1e-12);
/// // Order 8 next to Nyquist: scipy's coefficients describe an unstable filter.
/// assert!(ilc_core::butterworth::butter_lowpass(8, 499.0, 1000.0).is_err());
/// ```
pub fn butter_lowpass(order: usize, cutoff_hz: f64, fs_hz: f64) -> Result<TransferFunction> {
    check_lowpass_args(order, cutoff_hz, fs_hz)?;
    if order > MAX_ORDER {
        // Refused before any pole is built: an absurd order would not even fit in memory.
        let why = format!("no Butterworth of order above {MAX_ORDER} is");
        return Err(refusal(order, cutoff_hz, fs_hz, &why));
    }
    let zpk = zpk_of_ratio(order, cutoff_hz / fs_hz);
    let tf = tf_of(&zpk);
    check_representable(order, cutoff_hz, fs_hz, &zpk, &tf)?;
    Ok(tf)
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

    #[test]
    fn orders_8_to_12_next_to_nyquist_are_refused_naming_order_and_cutoff() {
        for order in 8..=12 {
            let msg = butter_lowpass(order, 499.0, 1000.0)
                .unwrap_err()
                .to_string();
            assert!(msg.starts_with("cutoff_hz: cutoff_hz/fs_hz"), "{msg}");
            assert!(msg.contains(&format!("order-{order}")), "{msg}");
            assert!(msg.contains("cutoff_hz must lie within"), "{msg}");
        }
    }

    #[test]
    fn representable_cutoffs_of_an_order_form_one_interval() {
        // Orders 1..=12 x 400 cutoffs over (0, fs/2): accepted exactly inside the interval
        // representable_ratios gives (to its 0.1 % bisection), and the DC-gain check never
        // refuses inside it (the pole bound is the binding one).
        for order in 1..=12 {
            let (lo, hi) = representable_ratios(order).unwrap();
            // A grid over (0, 1/2) and, where the verdict flips, points 0.3 % either side of
            // each end.
            let ends = [
                lo * 1.003,
                lo / 1.003,
                0.5 - (0.5 - hi) * 1.003,
                0.5 - (0.5 - hi) / 1.003,
            ];
            for ratio in (1..400).map(|i| i as f64 / 800.0).chain(ends) {
                let ok = butter_lowpass(order, ratio, 1.0).is_ok();
                let inside = ratio >= lo * 1.002 && ratio <= 0.5 - (0.5 - hi) * 1.002;
                let outside = ratio < lo / 1.002 || ratio > 0.5 - (0.5 - hi) / 1.002;
                assert!(
                    !inside || ok,
                    "order {order} ratio {ratio} inside [{lo}, {hi}] refused"
                );
                assert!(
                    !outside || !ok,
                    "order {order} ratio {ratio} outside [{lo}, {hi}] accepted"
                );
            }
        }
        // Measured: order 2 down to 6.9e-5, 4 to 5.9e-3, 8 to 0.057, 12 to 0.11 of fs.
        let lo = |o| representable_ratios(o).unwrap().0;
        assert!((6e-5..8e-5).contains(&lo(2)) && (5e-3..7e-3).contains(&lo(4)));
        assert!((0.05..0.065).contains(&lo(8)) && (0.1..0.12).contains(&lo(12)));
        assert!(representable_ratios(21).is_some() && representable_ratios(22).is_none());
    }

    #[test]
    fn absurd_orders_are_refused_without_building_them() {
        let msg = butter_lowpass(usize::MAX, 100.0, 1000.0)
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("order above 64") && msg.contains("use order ≤ "),
            "{msg}"
        );
        assert!(representable_ratios(40).is_none());
        assert!(butter_zpk(65, 100.0, 1000.0).is_err());
    }

    #[test]
    fn the_bound_covers_the_rounding_it_bounds() {
        // The first-order displacement of each pole under the actual rounding of `a`, from
        // a = poly(p) in float64 against the exact poles (Newton step -a(p)/a'(p) evaluated
        // with the pole differences), stays below the bound for accepted designs.
        for order in 2..=10 {
            for &ratio in &[0.01, 0.05, 0.2, 0.45, 0.49] {
                let zpk = zpk_of_ratio(order, ratio);
                let bound = pole_move_bound(&zpk);
                if bound > POLE_MOVE_TOL {
                    continue;
                }
                let tf = tf_of(&zpk);
                for (i, p) in zpk.poles.iter().enumerate() {
                    let value =
                        tf.a.iter()
                            .fold(Complex64::new(0.0, 0.0), |acc, c| acc * p + c);
                    let deriv = zpk
                        .poles
                        .iter()
                        .enumerate()
                        .filter(|(j, _)| *j != i)
                        .fold(Complex64::new(1.0, 0.0), |acc, (_, q)| acc * (p - q));
                    let moved = (value / deriv).norm() / (1.0 - p.norm());
                    // The Horner evaluation itself errs by ~ the same order: allow 4x.
                    assert!(
                        moved <= 4.0 * bound + 1e-12,
                        "order {order} ratio {ratio}: {moved} > {bound}"
                    );
                }
            }
        }
    }

    /// `scipy.signal.butter(order, ratio, fs=1.0)` (scipy 1.17, numpy 2.4), printed with `repr`:
    /// designs near the representable limit, where a one-ulp difference would show in filtfilt.
    #[allow(clippy::type_complexity, clippy::excessive_precision)]
    const SCIPY: [(usize, f64, &[f64], &[f64]); 4] = [
        (
            12,
            0.12,
            &[
                7.520350512197402e-07,
                9.024420614636882e-06,
                4.9634313380502855e-05,
                0.00016544771126834285,
                0.0003722573503537714,
                0.0005956117605660342,
                0.00069488038732704,
                0.0005956117605660342,
                0.0003722573503537714,
                0.00016544771126834285,
                4.9634313380502855e-05,
                9.024420614636882e-06,
                7.520350512197402e-07,
            ],
            &[
                1.0,
                -6.229152664319179,
                18.63157267727959,
                -35.03842390191433,
                45.865431358332,
                -43.83782738905249,
                31.269894231745955,
                -16.730091941833354,
                6.649599782547218,
                -1.9115761467129522,
                0.37673096276138607,
                -0.04564517571326896,
                0.002568542449226265,
            ],
        ),
        (
            7,
            0.02,
            &[
                2.9412395201959368e-09,
                2.0588676641371557e-08,
                6.176602992411468e-08,
                1.0294338320685779e-07,
                1.0294338320685779e-07,
                6.176602992411468e-08,
                2.0588676641371557e-08,
                2.9412395201959368e-09,
            ],
            &[
                1.0,
                -6.4353247568865815,
                17.769788645206432,
                -27.291008332128193,
                25.176051773351347,
                -13.949838005051378,
                4.298574097353251,
                -0.568243045366224,
            ],
        ),
        (
            5,
            0.4959,
            &[
                0.9591731238403042,
                4.795865619201521,
                9.591731238403042,
                9.591731238403042,
                4.795865619201521,
                0.9591731238403042,
            ],
            &[
                1.0,
                4.916636131938698,
                9.670008730258985,
                9.51012076256601,
                4.676761256628474,
                0.9200130814975679,
            ],
        ),
        (
            3,
            0.0014,
            &[
                8.43377208109801e-08,
                2.530131624329403e-07,
                2.530131624329403e-07,
                8.43377208109801e-08,
            ],
            &[
                1.0,
                -2.982407137856586,
                2.9649686898070122,
                -0.9825608772486598,
            ],
        ),
    ];

    #[test]
    fn coefficients_are_scipys_to_the_bit() {
        for (order, ratio, b, a) in SCIPY {
            let tf = tf_of(&zpk_of_ratio(order, ratio));
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&tf.b), bits(b), "b of order {order} at {ratio}");
            assert_eq!(bits(&tf.a), bits(a), "a of order {order} at {ratio}");
        }
    }

    #[test]
    fn complex_division_is_numpys_to_the_bit() {
        // numpy 2.4: np.array([a]) / np.array([b]) (Smith's method, reciprocal multiplied in),
        // on both branches, |Re b| = |Im b|, and a zero divisor.
        let c = Complex64::new;
        let cases = [
            (c(1.0, 2.0), c(3.0, 1.0), c(0.49999999999999994, 0.5)),
            (c(1.0, 2.0), c(1.0, 3.0), c(0.7000000000000001, -0.1)),
            (
                c(0.3, -0.7),
                c(-0.11, 0.05),
                c(-4.657534246575342, 4.2465753424657535),
            ),
            (c(2.5, -1.25), c(4.0, -4.0), c(0.46875, 0.15625)),
            (c(1.0, 2.0), c(0.0, 0.0), c(f64::INFINITY, f64::INFINITY)),
        ];
        for (a, b, want) in cases {
            let got = np_div(a, b);
            assert_eq!(
                (got.re.to_bits(), got.im.to_bits()),
                (want.re.to_bits(), want.im.to_bits()),
                "{a} / {b} = {got}"
            );
        }
        let got = np_div(c(-1.0, 0.0), c(0.0, 0.0));
        assert!(got.re == f64::NEG_INFINITY && got.im.is_nan(), "{got}");
    }

    #[test]
    fn four_digits_keeps_four_significant_digits_and_an_exponent_outside_the_plain_range() {
        assert_eq!(four_digits(123.456), "123.5");
        assert_eq!(four_digits(5.0), "5.000");
        assert_eq!(four_digits(0.0123456), "0.01235");
        assert_eq!(four_digits(1234.56), "1235");
        assert_eq!(four_digits(98765.4), "98765");
        assert_eq!(four_digits(-2.5), "-2.500");
        assert_eq!(four_digits(1e-3), "0.001000"); // the range includes 1e-3 ...
        assert_eq!(four_digits(1e7), "1.000e7"); // ... and excludes 1e7
        assert_eq!(four_digits(1.5e-4), "1.500e-4");
        assert_eq!(four_digits(0.0), "0.000e0");
    }

    #[test]
    fn the_pole_bound_is_the_closed_form_on_well_separated_poles() {
        // N·ε·Π_j(|p_i| + |p_j|) / Π_(j≠i)|p_i − p_j| / (1 − |p_i|), maximised over i, from the
        // digital poles directly (accurate where they are well apart; achieved 5.8e-15 relative).
        for (order, ratio) in [(2, 0.25), (3, 0.1), (4, 0.3), (1, 0.2)] {
            let zpk = zpk_of_ratio(order, ratio);
            let p = &zpk.poles;
            let want = (0..order)
                .map(|i| {
                    let ri = p[i].norm();
                    let num: f64 = p.iter().map(|q| ri + q.norm()).product();
                    let den: f64 = (0..order)
                        .filter(|&j| j != i)
                        .map(|j| (p[i] - p[j]).norm())
                        .product();
                    order as f64 * f64::EPSILON * num / den / (1.0 - ri)
                })
                .fold(0.0, f64::max);
            let got = pole_move_bound(&zpk);
            assert!(
                (got / want - 1.0).abs() < 2e-14,
                "order {order}: {got} vs {want}"
            );
        }
    }

    #[test]
    fn a_design_without_poles_is_representable_at_every_ratio() {
        // Order 0 has no pole to move: the whole of (0, 1/2), without a bisection.
        let (lo, hi) = representable_ratios(0).unwrap();
        assert!(lo > 0.0 && lo < 1.1e-300, "{lo}");
        assert_eq!(hi, 0.5);
        assert_eq!(pole_move_bound(&zpk_of_ratio(0, 0.1)), 0.0);
    }
}
