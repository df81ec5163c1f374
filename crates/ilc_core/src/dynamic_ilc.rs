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
