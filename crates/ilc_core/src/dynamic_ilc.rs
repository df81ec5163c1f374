//! The dynamic ILC update (paper, eq. "ILC_dynamics_update"):
//! `u^{(j+1)} = Q(z)·(u^{(j)} + γ·F(z)·e^{(j)})`, `F(z) = H(z⁻¹)` (phase-only inversion), `Q` the
//! zero-phase Butterworth low-pass, `e = q* − q_out`. Each joint is a separate SISO loop, so
//! batched signals are rows (joints) of a row-major `(rows, n)` array, updated in parallel.

use crate::butterworth::{butter_lowpass, TransferFunction};
use crate::error::{IlcError, Result};
use crate::phase_only::{check, fft_is_cheaper, phase_only_filter_with, Correlator, Method};
use crate::zero_phase::filtfilt;
use rayon::prelude::*;

/// The Q filter: a zero-phase Butterworth low-pass of `order` with cutoff `cutoff_hz` on signals
/// sampled at `fs_hz` (`filtfilt(butter(order, cutoff_hz, fs=fs_hz), ·)`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QFilter {
    /// −3 dB frequency of the one-way Butterworth filter, Hz (−6 dB after filtfilt).
    pub cutoff_hz: f64,
    /// Sampling rate, Hz.
    pub fs_hz: f64,
    /// Butterworth order (≥ 1).
    pub order: usize,
}

impl QFilter {
    /// The Butterworth coefficients, after checking the arguments.
    pub fn design(&self) -> Result<TransferFunction> {
        butter_lowpass(self.order, self.cutoff_hz, self.fs_hz)
    }
}

/// A batch of signals: `rows` rows of `cols` samples each, row-major.
#[derive(Debug, Clone, Copy)]
pub struct Rows<'a> {
    /// The samples, `rows·cols` of them.
    pub data: &'a [f64],
    /// Number of rows (joints).
    pub rows: usize,
    /// Samples per row.
    pub cols: usize,
}

impl<'a> Rows<'a> {
    /// Wraps `data` as `rows × cols`, checking the size.
    pub fn new(name: &'static str, data: &'a [f64], rows: usize, cols: usize) -> Result<Self> {
        let Some(size) = rows.checked_mul(cols) else {
            return Err(IlcError::Shape {
                name,
                expected: format!("{rows}·{cols} samples, a count that fits in usize"),
                got: format!("{}", data.len()),
            });
        };
        if data.len() != size {
            return Err(IlcError::Shape {
                name,
                expected: format!("{rows}·{cols} = {size} samples"),
                got: format!("{}", data.len()),
            });
        }
        Ok(Rows { data, rows, cols })
    }

    /// Row `i` (`i < rows`), or an empty slice past the end.
    pub fn row(&self, i: usize) -> &'a [f64] {
        self.data
            .get(i * self.cols..(i + 1) * self.cols)
            .unwrap_or(&[])
    }
}

/// Joins rows without a copy when there is only one (threads only pay off for several rows).
fn flatten(mut rows: Vec<Vec<f64>>) -> Vec<f64> {
    if rows.len() == 1 {
        rows.pop().unwrap_or_default()
    } else {
        rows.concat()
    }
}

/// FIR taps shared by every row (`rows = 1`) or one row of taps per signal row.
fn taps_for<'a>(h: &Rows<'a>, i: usize) -> &'a [f64] {
    if h.rows == 1 {
        h.row(0)
    } else {
        h.row(i)
    }
}

fn check_taps(h: &Rows<'_>, rows: usize) -> Result<()> {
    if h.rows != 1 && h.rows != rows {
        return Err(IlcError::Shape {
            name: "h",
            expected: format!("1 row of taps or one per signal row ({rows})"),
            got: format!("{} rows", h.rows),
        });
    }
    Ok(())
}

/// `f = Hᵀe` row by row ([`crate::phase_only::phase_only_filter`]), sharing one FFT plan.
pub fn phase_only_rows(e: Rows<'_>, h: Rows<'_>) -> Result<Vec<f64>> {
    check_taps(&h, e.rows)?;
    let correlator = (e.cols > 0 && fft_is_cheaper(e.cols, h.cols.max(1)))
        .then(|| Correlator::new(e.cols, h.cols));
    let one = |i: usize| {
        let (ei, hi) = (e.row(i), taps_for(&h, i));
        match &correlator {
            Some(c) => {
                check(ei, hi)?;
                Ok(c.correlate(ei, hi))
            }
            None => phase_only_filter_with(ei, hi, Method::Direct),
        }
    };
    let out: Result<Vec<Vec<f64>>> = if e.rows > 1 {
        (0..e.rows).into_par_iter().map(one).collect()
    } else {
        (0..e.rows).map(one).collect()
    };
    Ok(flatten(out?))
}

/// The zero-phase low-pass of every row.
pub fn zero_phase_rows(x: Rows<'_>, q: QFilter) -> Result<Vec<f64>> {
    let tf = q.design()?;
    let out: Result<Vec<Vec<f64>>> = if x.rows > 1 {
        (0..x.rows)
            .into_par_iter()
            .map(|i| filtfilt(&tf, x.row(i)))
            .collect()
    } else {
        (0..x.rows).map(|i| filtfilt(&tf, x.row(i))).collect()
    };
    Ok(flatten(out?))
}

/// One dynamic ILC update of every row: `Q(u + gain·Hᵀe)`, or `u + gain·Hᵀe` without `q`.
///
/// ```
/// use ilc_core::dynamic_ilc::{ilc_update, Rows};
/// // Plant: a pure delay of one sample. Reference r = [0, 1, 2, 3]; with u = r the output is
/// // [0, 0, 1, 2], e = [0, 1, 1, 1]; one update with gain 1 gives u = [1, 2, 3, 3].
/// let (u, e, h) = ([0.0, 1.0, 2.0, 3.0], [0.0, 1.0, 1.0, 1.0], [0.0, 1.0]);
/// let next = ilc_update(
///     Rows::new("u", &u, 1, 4).unwrap(), Rows::new("e", &e, 1, 4).unwrap(),
///     Rows::new("h", &h, 1, 2).unwrap(), 1.0, None).unwrap();
/// assert_eq!(next, vec![1.0, 2.0, 3.0, 3.0]);
/// ```
pub fn ilc_update(
    u: Rows<'_>,
    e: Rows<'_>,
    h: Rows<'_>,
    gain: f64,
    q: Option<QFilter>,
) -> Result<Vec<f64>> {
    if u.rows != e.rows || u.cols != e.cols {
        return Err(IlcError::Shape {
            name: "e",
            expected: format!("the shape of u, ({}, {})", u.rows, u.cols),
            got: format!("({}, {})", e.rows, e.cols),
        });
    }
    if !gain.is_finite() {
        return Err(IlcError::Value {
            name: "gain",
            reason: format!("expected a finite learning gain, got {gain}"),
        });
    }
    if u.data.iter().any(|v| !v.is_finite()) {
        return Err(IlcError::Value {
            name: "u",
            reason: "expected finite commands, got NaN or infinity".into(),
        });
    }
    let tf = q.map(|q| q.design()).transpose()?;
    // u + gain·f, in the buffer of f (one 8 MB allocation fewer at 10⁶ samples).
    let mut next = phase_only_rows(e, h)?;
    for (n, a) in next.iter_mut().zip(u.data) {
        *n = a + gain * *n;
    }
    if let Some(tf) = tf {
        let cols = u.cols.max(1);
        let out: Result<Vec<Vec<f64>>> = if u.rows > 1 {
            next.par_chunks(cols)
                .map(|row| filtfilt(&tf, row))
                .collect()
        } else {
            next.chunks(cols).map(|row| filtfilt(&tf, row)).collect()
        };
        next = flatten(out?);
    }
    Ok(next)
}

/// Every joint's servo run on its row of commands `u` (one [`crate::servo::Servo`] and one
/// start position a row), the joints in parallel; the outputs row after row, as `u`.
///
/// # Errors
/// [`IlcError::Shape`] naming `servos` or `start` if either has not one entry a row;
/// otherwise the first joint's error.
pub fn simulate_joints(
    servos: &[crate::servo::Servo],
    u: &Rows<'_>,
    start: &[Option<f64>],
    nonlinear: bool,
) -> Result<Vec<f64>> {
    for (name, len) in [("servos", servos.len()), ("start", start.len())] {
        if len != u.rows {
            return Err(IlcError::Shape {
                name,
                expected: format!("{} entries, one per row of u", u.rows),
                got: format!("{len}"),
            });
        }
    }
    let rows = (0..u.rows)
        .into_par_iter()
        .map(|j| servos[j].simulate(u.row(j), start[j], nonlinear))
        .collect::<Result<Vec<_>>>()?;
    Ok(rows.concat())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::phase_only::phase_only_filter;
    use crate::servo::Servo;

    fn signal(rows: usize, cols: usize, seed: f64) -> Vec<f64> {
        (0..rows * cols)
            .map(|k| (k as f64 * 0.013 * seed).sin() + 0.3 * (k as f64 * 0.41 + seed).cos())
            .collect()
    }

    fn name_of(e: IlcError) -> String {
        let s = e.to_string();
        s[..s.find(':').unwrap_or(0)].to_string()
    }

    #[test]
    fn rows_are_cut_row_major_and_sized_exactly() {
        let data: Vec<f64> = (0..12).map(f64::from).collect();
        let r = Rows::new("u", &data, 3, 4).unwrap();
        assert_eq!(r.row(0), &[0.0, 1.0, 2.0, 3.0]);
        assert_eq!(r.row(2), &[8.0, 9.0, 10.0, 11.0]);
        assert!(r.row(3).is_empty());
        assert_eq!(name_of(Rows::new("u", &data, 2, 4).unwrap_err()), "u");
        assert_eq!(
            name_of(Rows::new("e", &data, usize::MAX, 2).unwrap_err()),
            "e"
        );
    }

    #[test]
    fn each_row_gets_the_single_signal_filter_bit_for_bit() {
        // Per-row and shared taps, at sizes where the FFT correlator is the cheaper (200 taps
        // over 2000 samples) and where the direct sum is (5 taps): each row's result is what
        // phase_only_filter gives that row alone, to the bit, and FFT and direct agree.
        for (cols, taps) in [(2000, 200), (50, 5)] {
            let e = signal(3, cols, 1.0);
            let h = signal(3, taps, 2.0);
            let er = Rows::new("e", &e, 3, cols).unwrap();
            let own = phase_only_rows(er, Rows::new("h", &h, 3, taps).unwrap()).unwrap();
            let shared = phase_only_rows(er, Rows::new("h", &h[..taps], 1, taps).unwrap()).unwrap();
            assert_eq!(own.len(), 3 * cols);
            for i in 0..3 {
                let ei = &e[i * cols..(i + 1) * cols];
                let hi = &h[i * taps..(i + 1) * taps];
                let want = phase_only_filter(ei, hi).unwrap();
                assert_eq!(&own[i * cols..(i + 1) * cols], &want[..], "row {i}");
                let want = phase_only_filter(ei, &h[..taps]).unwrap();
                assert_eq!(&shared[i * cols..(i + 1) * cols], &want[..], "row {i}");
                let direct = phase_only_filter_with(ei, hi, Method::Direct).unwrap();
                for (a, b) in own[i * cols..(i + 1) * cols].iter().zip(&direct) {
                    assert!((a - b).abs() < 1e-11, "{a} {b}"); // achieved ~1e-14
                }
            }
        }
        // One row behaves as the single-signal call too.
        let e = signal(1, 2000, 3.0);
        let h = signal(1, 200, 4.0);
        let one = phase_only_rows(
            Rows::new("e", &e, 1, 2000).unwrap(),
            Rows::new("h", &h, 1, 200).unwrap(),
        )
        .unwrap();
        assert_eq!(one, phase_only_filter(&e, &h).unwrap());
    }

    #[test]
    fn taps_must_be_one_row_or_one_per_signal_row() {
        let e = signal(3, 20, 1.0);
        let h = signal(2, 4, 1.0);
        let er = Rows::new("e", &e, 3, 20).unwrap();
        let err = phase_only_rows(er, Rows::new("h", &h, 2, 4).unwrap()).unwrap_err();
        assert_eq!(name_of(err), "h");
        let u = signal(3, 20, 5.0);
        let ur = Rows::new("u", &u, 3, 20).unwrap();
        let err = ilc_update(ur, er, Rows::new("h", &h, 2, 4).unwrap(), 1.0, None).unwrap_err();
        assert_eq!(name_of(err), "h");
        // A bad row of taps is refused naming h, on either evaluation path.
        let mut bad = signal(3, 200, 1.0);
        bad[250] = f64::NAN;
        let e = signal(3, 2000, 1.0);
        let er = Rows::new("e", &e, 3, 2000).unwrap();
        let err = phase_only_rows(er, Rows::new("h", &bad, 3, 200).unwrap()).unwrap_err();
        assert_eq!(name_of(err), "h");
    }

    #[test]
    fn the_update_adds_the_scaled_correction_then_filters_each_row() {
        let (rows, cols, taps) = (2, 120, 6);
        let u = signal(rows, cols, 1.5);
        let e = signal(rows, cols, 2.5);
        let h = signal(rows, taps, 3.5);
        let (ur, er) = (
            Rows::new("u", &u, rows, cols).unwrap(),
            Rows::new("e", &e, rows, cols).unwrap(),
        );
        let hr = Rows::new("h", &h, rows, taps).unwrap();
        let gain = 0.35;
        let plain = ilc_update(ur, er, hr, gain, None).unwrap();
        let q = QFilter {
            cutoff_hz: 40.0,
            fs_hz: 1000.0,
            order: 2,
        };
        let filtered = ilc_update(ur, er, hr, gain, Some(q)).unwrap();
        let smoothed = zero_phase_rows(Rows::new("x", &plain, rows, cols).unwrap(), q).unwrap();
        assert_eq!(filtered, smoothed);
        let tf = q.design().unwrap();
        for i in 0..rows {
            let f = phase_only_filter(&e[i * cols..(i + 1) * cols], &h[i * taps..(i + 1) * taps])
                .unwrap();
            let want: Vec<f64> = u[i * cols..(i + 1) * cols]
                .iter()
                .zip(&f)
                .map(|(a, b)| a + gain * b)
                .collect();
            assert_eq!(&plain[i * cols..(i + 1) * cols], &want[..], "row {i}");
            let q_want = filtfilt(&tf, &want).unwrap();
            assert_eq!(&filtered[i * cols..(i + 1) * cols], &q_want[..], "row {i}");
        }
        // One row with Q: the same as the single-signal filter.
        let one = ilc_update(
            Rows::new("u", &u[..cols], 1, cols).unwrap(),
            Rows::new("e", &e[..cols], 1, cols).unwrap(),
            Rows::new("h", &h[..taps], 1, taps).unwrap(),
            gain,
            Some(q),
        )
        .unwrap();
        assert_eq!(&one[..], &filtered[..cols]);
    }

    #[test]
    fn update_arguments_are_checked_naming_them() {
        let u = signal(2, 30, 1.0);
        let e = signal(2, 30, 2.0);
        let h = [0.0, 1.0];
        let hr = Rows::new("h", &h, 1, 2).unwrap();
        let ur = Rows::new("u", &u, 2, 30).unwrap();
        let er = Rows::new("e", &e, 2, 30).unwrap();
        // e's shape must be u's: other rows, other columns.
        let e_rows = Rows::new("e", &e[..30], 1, 30).unwrap();
        assert_eq!(
            name_of(ilc_update(ur, e_rows, hr, 1.0, None).unwrap_err()),
            "e"
        );
        let e_cols = Rows::new("e", &e[..58], 2, 29).unwrap();
        assert_eq!(
            name_of(ilc_update(ur, e_cols, hr, 1.0, None).unwrap_err()),
            "e"
        );
        for g in [f64::NAN, f64::INFINITY] {
            assert_eq!(
                name_of(ilc_update(ur, er, hr, g, None).unwrap_err()),
                "gain"
            );
        }
        let mut bad = u.clone();
        bad[40] = f64::NAN;
        let br = Rows::new("u", &bad, 2, 30).unwrap();
        assert_eq!(name_of(ilc_update(br, er, hr, 1.0, None).unwrap_err()), "u");
        let q = QFilter {
            cutoff_hz: 600.0,
            fs_hz: 1000.0,
            order: 2,
        };
        assert_eq!(
            name_of(ilc_update(ur, er, hr, 1.0, Some(q)).unwrap_err()),
            "cutoff_hz"
        );
        assert_eq!(name_of(zero_phase_rows(ur, q).unwrap_err()), "cutoff_hz");
        // A zero gain with a finite u returns u itself.
        assert_eq!(ilc_update(ur, er, hr, 0.0, None).unwrap(), u);
    }

    #[test]
    fn each_joint_runs_its_own_servo_from_its_own_start() {
        let base = Servo {
            natural_freq_hz: 6.0,
            damping: 0.8,
            delay_samples: 3.0,
            rate_limit: 5.0,
            position_min: -1.0,
            position_max: 1.0,
            friction: 0.001,
            stiction: 0.002,
            backlash: 0.001,
            fs_hz: 1000.0,
        };
        let other = Servo {
            natural_freq_hz: 11.0,
            delay_samples: 7.5,
            ..base
        };
        let u: Vec<f64> = (0..400).map(|k| 0.3 * (k as f64 * 0.02).sin()).collect();
        let ur = Rows::new("u", &u, 2, 200).unwrap();
        let start = [Some(0.1), None];
        let y = simulate_joints(&[base, other], &ur, &start, true).unwrap();
        assert_eq!(
            &y[..200],
            &base.simulate(&u[..200], Some(0.1), true).unwrap()[..]
        );
        assert_eq!(
            &y[200..],
            &other.simulate(&u[200..], None, true).unwrap()[..]
        );
        let lin = simulate_joints(&[base, other], &ur, &start, false).unwrap();
        assert_eq!(
            &lin[200..],
            &other.simulate(&u[200..], None, false).unwrap()[..]
        );
        let err = simulate_joints(&[base], &ur, &start, true).unwrap_err();
        assert_eq!(name_of(err), "servos");
        let err = simulate_joints(&[base, other], &ur, &start[..1], true).unwrap_err();
        assert_eq!(name_of(err), "start");
        let bad = Servo {
            damping: -1.0,
            ..other
        };
        let err = simulate_joints(&[base, bad], &ur, &start, true).unwrap_err();
        assert_eq!(name_of(err), "damping");
    }
}
