//! Zero-phase filtering: `scipy.signal.filtfilt(b, a, x)` with its default padding, the paper's
//! `Q(z)` ("a zero phase low pass filter").
//!
//! Steps, as scipy takes them: odd extension of `padlen = 3·max(len(a), len(b))` samples at both
//! ends (`2·x[0] − x[padlen..0]`, …), steady-state initial conditions `zi` (`lfilter_zi`) scaled by
//! the first padded sample, a forward pass of the direct-form-II-transposed filter, a backward
//! pass started from `zi` scaled by the last forward output, and the padding cut off.
//! The passes are O(n·order): a 10⁶-sample signal takes a few milliseconds.

use crate::butterworth::{butter_lowpass, TransferFunction};
use crate::error::{IlcError, Result};

/// Steady-state initial state of the direct-form-II-transposed filter for a unit step input
/// (`scipy.signal.lfilter_zi`): the state `zi` for which filtering a constant 1 starting from
/// `zi` gives a constant output `B(1)/A(1)`.
///
/// scipy solves `(I − Aᵀ_companion)·zi = b[1:] − a[1:]·b[0]`; that system is bidiagonal plus a
/// first column, so it is solved here in closed form: summing its rows gives
/// `zi[0] = Σ rhs / Σ a`, then `zi[i+1] = zi[i] + a[i+1]·zi[0] − rhs[i]`.
/// `a` must be normalised (`a[0] = 1`) and as long as `b`.
pub fn lfilter_zi(tf: &TransferFunction) -> Vec<f64> {
    let n = tf.a.len().max(tf.b.len());
    if n < 2 {
        return Vec::new();
    }
    let coef = |c: &[f64], i: usize| c.get(i).copied().unwrap_or(0.0);
    let b0 = coef(&tf.b, 0);
    let rhs: Vec<f64> = (1..n)
        .map(|i| coef(&tf.b, i) - coef(&tf.a, i) * b0)
        .collect();
    let sum_a: f64 = (0..n).map(|i| coef(&tf.a, i)).sum();
    let z0 = rhs.iter().sum::<f64>() / sum_a;
    let mut zi = Vec::with_capacity(n - 1);
    zi.push(z0);
    for i in 0..n - 2 {
        let next = zi[i] + coef(&tf.a, i + 1) * z0 - rhs[i];
        zi.push(next);
    }
    zi
}

/// One direct-form-II-transposed pass (`scipy.signal.lfilter` with `zi`), in place over `x`,
/// in the direction given by `reverse`. `z` holds the state and is updated.
fn lfilter_in_place(b: &[f64], a: &[f64], x: &mut [f64], z: &mut [f64], reverse: bool) {
    let n = b.len();
    let step = |xn: f64, z: &mut [f64]| -> f64 {
        let yn = z[0] + b[0] * xn;
        for k in 0..n - 2 {
            z[k] = z[k + 1] + xn * b[k + 1] - yn * a[k + 1];
        }
        z[n - 2] = xn * b[n - 1] - yn * a[n - 1];
        yn
    };
    // Second order (the default Q) gets an unrolled loop: it is the hot path of ilc_update.
    if n == 3 {
        let (b0, b1, b2, a1, a2) = (b[0], b[1], b[2], a[1], a[2]);
        let (mut z0, mut z1) = (z[0], z[1]);
        let mut kernel = |v: &mut f64| {
            let xn = *v;
            let yn = z0 + b0 * xn;
            z0 = z1 + xn * b1 - yn * a1;
            z1 = xn * b2 - yn * a2;
            *v = yn;
        };
        if reverse {
            x.iter_mut().rev().for_each(&mut kernel);
        } else {
            x.iter_mut().for_each(&mut kernel);
        }
        z[0] = z0;
        z[1] = z1;
        return;
    }
    if reverse {
        for v in x.iter_mut().rev() {
            *v = step(*v, z);
        }
    } else {
        for v in x.iter_mut() {
            *v = step(*v, z);
        }
    }
}

/// The default pad length of `filtfilt`: `3·max(len(a), len(b))`.
pub fn default_padlen(tf: &TransferFunction) -> usize {
    3 * tf.a.len().max(tf.b.len())
}

/// Forward-backward filtering of one signal with odd-extension padding
/// (`scipy.signal.filtfilt(b, a, x)`, `padtype="odd"`, default `padlen`, `method="pad"`).
/// `a[0]` must be 1 and `b`, `a` of equal length (as `butter` returns them).
/// Error: `x` not longer than the pad length.
pub fn filtfilt(tf: &TransferFunction, x: &[f64]) -> Result<Vec<f64>> {
    let edge = default_padlen(tf);
    let n = x.len();
    if n <= edge {
        return Err(IlcError::Value {
            name: "x",
            reason: format!(
                "the signal must be longer than the filter's padding of {edge} samples \
                 (3·(order + 1)), got {n} samples; use a longer signal or a lower order"
            ),
        });
    }
    let mut ext = Vec::with_capacity(n + 2 * edge);
    let (first, last) = (x[0], x[n - 1]);
    ext.extend((1..=edge).rev().map(|i| 2.0 * first - x[i]));
    ext.extend_from_slice(x);
    ext.extend((1..=edge).map(|i| 2.0 * last - x[n - 1 - i]));
    let zi = lfilter_zi(tf);
    let x0 = ext[0];
    let mut z: Vec<f64> = zi.iter().map(|v| v * x0).collect();
    lfilter_in_place(&tf.b, &tf.a, &mut ext, &mut z, false);
    let y0 = ext[ext.len() - 1];
    let mut z: Vec<f64> = zi.iter().map(|v| v * y0).collect();
    lfilter_in_place(&tf.b, &tf.a, &mut ext, &mut z, true);
    ext.truncate(edge + n);
    ext.drain(..edge);
    Ok(ext)
}

/// `scipy.signal.filtfilt(*scipy.signal.butter(order, cutoff_hz, fs=fs_hz), x)`: the zero-phase
/// Butterworth low-pass of one signal. Its magnitude response is `|B/A|²` (order doubled, −6 dB at
/// `cutoff_hz`), its phase zero.
///
/// Errors: the arguments (`order ≥ 1`, `0 < cutoff_hz < fs_hz/2`), a design float64 cannot
/// represent (refused by [`butter_lowpass`], naming `cutoff_hz` and the order: where scipy's
/// coefficients give an unstable or inaccurate filter), or `x` no longer than the padding.
///
/// ```
/// let x: Vec<f64> = (0..200).map(|k| (k as f64 * 0.01).sin()).collect();
/// let y = ilc_core::zero_phase::zero_phase_lowpass(&x, 50.0, 1000.0, 2).unwrap();
/// assert!((y[100] - x[100]).abs() < 1e-3); // a slow sine passes unchanged, without delay
/// ```
pub fn zero_phase_lowpass(x: &[f64], cutoff_hz: f64, fs_hz: f64, order: usize) -> Result<Vec<f64>> {
    let tf = butter_lowpass(order, cutoff_hz, fs_hz)?;
    filtfilt(&tf, x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steady_state_of_a_step_is_kept() {
        let tf = butter_lowpass(3, 20.0, 1000.0).unwrap();
        let y = filtfilt(&tf, &vec![2.5; 64]).unwrap();
        assert!(y.iter().all(|v| (v - 2.5).abs() < 1e-12));
    }

    #[test]
    fn short_signal_is_refused() {
        let tf = butter_lowpass(2, 20.0, 1000.0).unwrap();
        assert!(filtfilt(&tf, &[1.0; 9]).is_err());
        assert!(filtfilt(&tf, &[1.0; 10]).is_ok());
    }

    /// `scipy.signal.lfilter_zi(b, a)` and `scipy.signal.filtfilt(b, a, x)` for
    /// `b, a = scipy.signal.butter(order, cutoff, fs=1000)` and
    /// `x = sin(0.05k) + 0.3·cos(0.31k) + 0.01k`, `k < 30` (scipy 1.17, numpy 2.4, `repr`):
    /// order 2 runs the unrolled pass, orders 1 and 3 the general one.
    #[allow(clippy::type_complexity, clippy::excessive_precision)]
    const SCIPY: [(usize, f64, &[f64], &[f64]); 3] = [
        (
            1,
            150.0,
            &[0.6624598481164533],
            &[
                0.299989780251315,
                0.329376238374755,
                0.3454903948725056,
                0.34389672229761725,
                0.3275424267720296,
                0.3026050901389107,
                0.2766381867511435,
                0.2574322066528014,
                0.25212842277356545,
                0.2664841050191137,
                0.304298916403244,
                0.3670375952880823,
                0.4536785504364272,
                0.5608007585685288,
                0.6829000326493947,
                0.8129043156886749,
                0.9428388274330731,
                1.064577651146244,
                1.1706101176173889,
                1.2547489242860905,
                1.3127124435533983,
                1.3425255477262938,
                1.3447002091656226,
                1.3221769913242765,
                1.28002784256842,
                1.2249325947600427,
                1.1644300113880854,
                1.105863760123412,
                1.0546589620410856,
                1.0106629939045588,
            ],
        ),
        (
            2,
            80.0,
            &[0.9538681979066875, -0.4456804351292626],
            &[
                0.2994062432446506,
                0.3104155680158869,
                0.3159896749174342,
                0.31328939023781793,
                0.3022809176523231,
                0.2857703991686061,
                0.26876153657314283,
                0.25747089702857556,
                0.25825373915813077,
                0.2766161689506626,
                0.31642567277797246,
                0.3793826981701059,
                0.46477860747860417,
                0.5695367642677315,
                0.6885109879248202,
                0.8149974386543264,
                0.9414015167492454,
                1.0599906594776956,
                1.1636574480371196,
                1.2466157112902474,
                1.3049557467643522,
                1.3369936891208622,
                1.3433648125126443,
                1.3268318159236436,
                1.2918080616807448,
                1.2436339588197316,
                1.1876939068468944,
                1.1285220913899399,
                1.0691155231266332,
                1.0107434813837521,
            ],
        ),
        (
            3,
            120.0,
            &[0.9713646998290818, -0.6334498353466084, 0.24068123449768447],
            &[
                0.29926559582639,
                0.3295953238228427,
                0.34937517633569126,
                0.35179137252864867,
                0.3361103907833181,
                0.30734224920013326,
                0.27424742990944845,
                0.24686474998685354,
                0.2344336083033565,
                0.24405848605571034,
                0.2800681017029033,
                0.3438563435753138,
                0.43400339695896734,
                0.5465609703386278,
                0.6754634512639158,
                0.8130612930311516,
                0.9507675467083744,
                1.0797863353791772,
                1.1918760959553196,
                1.2801004403788,
                1.339528342457197,
                1.3678433955711002,
                1.3657893295798942,
                1.3373137483272917,
                1.2892067877031863,
                1.2300376015914294,
                1.168355782230481,
                1.1104870299237788,
                1.0587160968961844,
                1.0109026804540542,
            ],
        ),
    ];

    #[test]
    fn filtfilt_and_its_initial_state_are_scipys() {
        let x: Vec<f64> = (0..30)
            .map(|k| {
                let k = k as f64;
                (0.05 * k).sin() + 0.3 * (0.31 * k).cos() + 0.01 * k
            })
            .collect();
        for (order, cutoff, zi, y) in SCIPY {
            let tf = butter_lowpass(order, cutoff, 1000.0).unwrap();
            let got = lfilter_zi(&tf);
            assert_eq!(got.len(), zi.len(), "order {order}");
            for (a, b) in got.iter().zip(zi) {
                assert!((a - b).abs() < 4e-16, "zi of order {order}: {got:?}"); // achieved 1.1e-16
            }
            let out = filtfilt(&tf, &x).unwrap();
            assert_eq!(out.len(), 30);
            for (a, b) in out.iter().zip(y) {
                assert!((a - b).abs() < 1.5e-15, "order {order}: {a} vs {b}"); // achieved 4.4e-16
            }
            assert_eq!(out, zero_phase_lowpass(&x, cutoff, 1000.0, order).unwrap());
        }
    }

    #[test]
    fn the_pad_is_three_times_the_filter_length_and_a_scalar_filter_has_no_state() {
        let tf = butter_lowpass(3, 20.0, 1000.0).unwrap();
        assert_eq!(default_padlen(&tf), 12);
        assert!(filtfilt(&tf, &[0.5; 12]).is_err());
        let msg = filtfilt(&tf, &[0.5; 12]).unwrap_err().to_string();
        assert!(msg.starts_with("x:") && msg.contains("12 samples"), "{msg}");
        assert!(filtfilt(&tf, &[0.5; 13]).is_ok());
        let gain = TransferFunction {
            b: vec![2.0],
            a: vec![1.0],
        };
        assert!(lfilter_zi(&gain).is_empty());
        assert_eq!(default_padlen(&gain), 3);
    }
}
