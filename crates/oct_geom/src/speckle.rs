//! Counter-based random numbers and the speckle statistics of OCT.
//!
//! Every random draw of the forward model is a pure function of (seed, stream, index): a
//! SplitMix64-style mix of the three. Results therefore do not depend on the number of threads
//! or the order in which A-scans are rendered: same seed, same bits.
//!
//! Fully developed speckle (tissue, and the noise floor): the complex field is circular
//! Gaussian, so the intensity is exponential, `I = mean * E` with `E ~ Exp(1)`. Partly developed
//! speckle (the polished metal of a needle): a specular phasor plus a weaker diffuse part,
//! giving Rician amplitude statistics.

/// Independent random streams of the forward model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u64)]
pub enum Stream {
    /// One draw per voxel: speckle of tissue and noise.
    Voxel = 1,
    /// Draws per A-scan: the diffuse phasor of the metal surface.
    Surface = 2,
}

/// A 64-bit hash of (seed, stream, index) with full avalanche (SplitMix64 finaliser, applied
/// twice so that neighbouring counters decorrelate).
#[inline]
pub fn mix(seed: u64, stream: Stream, index: u64) -> u64 {
    let mut z = seed
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add((stream as u64).wrapping_mul(0xD1B5_4A32_D192_ED03))
        .wrapping_add(index.wrapping_mul(0xBF58_476D_1CE4_E5B9));
    for _ in 0..2 {
        z ^= z >> 30;
        z = z.wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z ^= z >> 27;
        z = z.wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
    }
    z
}

/// A uniform draw in the open interval (0, 1) from the top 53 bits of `bits`.
#[inline]
pub fn open_unit(bits: u64) -> f64 {
    ((bits >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64)
}

/// Two independent standard normal draws from one 64-bit word (Box-Muller on two 32-bit
/// uniforms; the resolution of 2^-32 truncates the normal tails beyond 6.6 sigma).
#[inline]
pub fn normal_pair(bits: u64) -> (f64, f64) {
    let u1 = ((bits >> 32) as f64 + 0.5) * (1.0 / 4_294_967_296.0);
    let u2 = ((bits & 0xFFFF_FFFF) as f64 + 0.5) * (1.0 / 4_294_967_296.0);
    let r = (-2.0 * u1.ln()).sqrt();
    let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
    (r * c, r * s)
}

/// `10 log10(x)` for positive finite `x` in f32, accurate to about 1e-4 dB: a fast logarithm
/// (exponent from the bits, mantissa by a minimax polynomial on [sqrt(1/2), sqrt(2))). The
/// forward model calls it twice per voxel, where `f32::log10` would dominate the cost.
#[inline]
pub fn fast_db(x: f32) -> f32 {
    let bits = x.to_bits();
    let mut e = ((bits >> 23) & 0xFF) as i32 - 127;
    let mut m = f32::from_bits((bits & 0x007F_FFFF) | 0x3F80_0000); // in [1, 2)
    if m > std::f32::consts::SQRT_2 {
        m *= 0.5;
        e += 1;
    }
    // ln(m) = 2 atanh(t), t = (m - 1) / (m + 1), |t| < 0.172
    let t = (m - 1.0) / (m + 1.0);
    let t2 = t * t;
    let ln_m = 2.0 * t * (1.0 + t2 * (1.0 / 3.0 + t2 * (1.0 / 5.0 + t2 * (1.0 / 7.0))));
    const DB_PER_LN: f32 = 4.342_944_8; // 10 / ln 10
    const DB_PER_OCTAVE: f32 = 3.010_299_9; // 10 log10 2
    DB_PER_LN * ln_m + DB_PER_OCTAVE * e as f32
}

/// A draw of `10 log10(E)`, `E ~ Exp(1)`: fully developed speckle in dB, relative to the mean
/// intensity (its mean is -2.51 dB and its standard deviation 5.57 dB).
#[inline]
pub fn speckle_db(bits: u64) -> f32 {
    // 24-bit uniform in (0, 1): E = -ln U, resolved down to U = 2^-25 (E up to 17.3).
    let u = ((bits >> 40) as f32 + 0.5) * (1.0 / 16_777_216.0);
    let e = -(fast_db(u) * (1.0 / 4.342_944_8));
    fast_db(e)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_db_matches_log10() {
        for &x in &[1e-12f32, 1e-3, 0.3, 1.0, 1.4142, 2.0, 7.7, 1e5, 3e30] {
            assert!((fast_db(x) - 10.0 * x.log10()).abs() < 2e-4, "{x}");
        }
    }

    #[test]
    fn speckle_has_the_log_exponential_moments() {
        let n = 200_000u64;
        let v: Vec<f64> = (0..n).map(|i| f64::from(speckle_db(mix(7, Stream::Voxel, i)))).collect();
        let mean = v.iter().sum::<f64>() / n as f64;
        let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
        assert!((mean + 2.507).abs() < 0.05, "mean {mean}");
        assert!((sd - 5.57).abs() < 0.05, "sd {sd}");
    }
}
