//! Robust losses on a scan's whitened residual norm, with their IRLS weights and the
//! consistency factor that keeps the noise estimate unbiased for Gaussian scans.

use crate::error::{IlcError, Result};

/// The loss on a scan's whitened residual norm u.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Loss {
    /// ρ(u) = u²/2: ordinary least squares.
    Squared,
    /// Huber: quadratic up to `k`, linear beyond. `k` = 2.8 is the 95 % quantile of the norm
    /// of a 3-D standard normal: 95 % of good scans keep their full weight.
    Huber(f64),
    /// Cauchy: ρ(u) = c²/2 · ln(1 + (u/c)²); an outlier's weight falls as 1/u².
    Cauchy(f64),
}

/// Huber's default `k`: the 95 % quantile of the norm of a 3-D standard normal.
pub const HUBER_K: f64 = 2.8;
/// Cauchy's default `c`: the same 95 % efficiency on Gaussian scans as [`HUBER_K`].
pub const CAUCHY_C: f64 = 2.4;

impl Loss {
    /// The loss called `name` (`"squared"`, `"huber"`, `"cauchy"`) with `parameter` (`k` or
    /// `c`), or its default ([`HUBER_K`], [`CAUCHY_C`]) when None.
    ///
    /// # Errors
    /// [`IlcError::Value`] naming `loss` for another name.
    pub fn named(name: &str, parameter: Option<f64>) -> Result<Self> {
        match name {
            "squared" => Ok(Loss::Squared),
            "huber" => Ok(Loss::Huber(parameter.unwrap_or(HUBER_K))),
            "cauchy" => Ok(Loss::Cauchy(parameter.unwrap_or(CAUCHY_C))),
            other => Err(IlcError::Value {
                name: "loss",
                reason: format!("expected 'huber', 'cauchy' or 'squared', got {other:?}"),
            }),
        }
    }

    pub(crate) fn check(&self) -> Result<()> {
        match *self {
            Loss::Squared => Ok(()),
            Loss::Huber(k) | Loss::Cauchy(k) if k.is_finite() && k > 0.0 => Ok(()),
            _ => Err(IlcError::Value {
                name: "loss",
                reason: format!("expected a finite positive loss parameter, got {self:?}"),
            }),
        }
    }

    /// ρ(u).
    pub fn rho(&self, u: f64) -> f64 {
        match *self {
            Loss::Squared => 0.5 * u * u,
            Loss::Huber(k) if u <= k => 0.5 * u * u,
            Loss::Huber(k) => k * (u - 0.5 * k),
            Loss::Cauchy(c) => 0.5 * c * c * (1.0 + (u / c).powi(2)).ln(),
        }
    }

    /// E[w(u) u²] / 3 for u the norm of a 3-D standard normal: the share of the noise
    /// variance the weighted squares keep (1 for least squares). The weighted residuals are
    /// divided by it so that the noise estimate is consistent for Gaussian scans.
    pub fn consistency(&self) -> f64 {
        // Simpson's rule over the χ₃ density sqrt(2/π) u² exp(−u²/2) on [0, 12].
        let n = 2400;
        let h = 12.0 / n as f64;
        let f = |u: f64| self.weight(u) * u.powi(4) * (-0.5 * u * u).exp();
        let mut sum = f(0.0) + f(12.0);
        for i in 1..n {
            sum += if i % 2 == 1 { 4.0 } else { 2.0 } * f(i as f64 * h);
        }
        sum * h / 3.0 * (2.0 / std::f64::consts::PI).sqrt() / 3.0
    }

    /// The IRLS weight ρ'(u)/u.
    pub fn weight(&self, u: f64) -> f64 {
        match *self {
            Loss::Squared => 1.0,
            Loss::Huber(k) if u <= k => 1.0,
            Loss::Huber(k) => k / u,
            Loss::Cauchy(c) => 1.0 / (1.0 + (u / c).powi(2)),
        }
    }
}
