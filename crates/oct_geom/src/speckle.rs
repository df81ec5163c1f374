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
    /// Draws per voxel of a needle echo (the coherent sum with tissue and noise).
    Echo = 3,
    /// Draws per voxel: the complex scatterers of tissue, before the point spread.
    Scatter = 4,
    /// One draw per B-scan: its axial motion.
    Jitter = 5,
}

/// A fast generator (wyrand) for the voxels of one A-scan, seeded by [`mix`] of the A-scan's
/// index: draws stay a function of (seed, A-scan, depth) only, whatever the threads.
#[derive(Debug, Clone)]
pub struct AscanRng(u64);

impl AscanRng {
    /// The generator of A-scan `index` under `seed`.
    #[inline]
    pub fn new(seed: u64, index: u64) -> Self {
        Self(mix(seed, Stream::Voxel, index))
    }

    /// The generator of A-scan `index` on another `stream` (independent of [`AscanRng::new`]).
    #[inline]
    pub fn on(seed: u64, stream: Stream, index: u64) -> Self {
        Self(mix(seed, stream, index))
    }

    /// The next 64 random bits.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0xA076_1D64_78BD_642F);
        let t = u128::from(self.0) * u128::from(self.0 ^ 0xE703_7ED1_A0B4_28DB);
        ((t >> 64) ^ t) as u64
    }
}

const TABLE_BITS: u32 = 12;
const TABLE_LEN: usize = 1 << TABLE_BITS;

/// `10 log10(-ln u)` at u = i / 4096: the inverse CDF of speckle in dB, for interpolation.
pub fn speckle_table() -> &'static [f32] {
    static TABLE: std::sync::OnceLock<Vec<f32>> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        (0..=TABLE_LEN)
            .map(|i| {
                let u = (i as f64 / TABLE_LEN as f64).clamp(1e-300, 1.0 - 1e-16);
                (10.0 * (-u.ln()).log10()) as f32
            })
            .collect()
    })
}

/// The same law as [`speckle_db`], by linear interpolation of the inverse CDF (4096 cells;
/// the two end cells, where the law has its log singularities, are computed exactly). Error
/// below 0.01 dB but in the cells next to the end cells (up to 0.03 dB in cells 1 and 2, 0.26
/// dB in 4094); about four times faster, which the forward model needs at one draw a voxel.
#[inline]
pub fn speckle_db_fast(bits: u64) -> f32 {
    speckle_db_with(speckle_table(), bits)
}

/// [`speckle_db_fast`] with the table fetched once by the caller ([`speckle_table`]), for
/// inner loops.
#[inline]
pub fn speckle_db_with(t: &[f32], bits: u64) -> f32 {
    let idx = (bits >> (64 - TABLE_BITS)) as usize;
    if idx == 0 || idx == TABLE_LEN - 1 {
        let u = open_unit(bits);
        return (10.0 * (-u.ln()).log10()) as f32;
    }
    let frac = ((bits >> (64 - TABLE_BITS - 24)) & 0xFF_FFFF) as f32 * (1.0 / 16_777_216.0);
    match (t.get(idx), t.get(idx + 1)) {
        (Some(&a), Some(&b)) => a + frac * (b - a),
        _ => 0.0,
    }
}

/// A 64-bit hash of (seed, stream, index) with full avalanche: the SplitMix64 output function
/// applied to a Weyl sequence of the counter, keyed by seed and stream.
#[inline]
pub fn mix(seed: u64, stream: Stream, index: u64) -> u64 {
    let mut z = seed
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add((stream as u64).wrapping_mul(0xD1B5_4A32_D192_ED03))
        .wrapping_add(index.wrapping_mul(0x9E37_79B9_7F4A_7C15))
        .wrapping_add(seed.rotate_left(32));
    z ^= z >> 30;
    z = z.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z ^= z >> 27;
    z = z.wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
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

/// `10 log10(x)` for positive normal `x` in f32, accurate to about 1e-6 dB: the exponent from
/// the bits, the mantissa's logarithm from a 1024-cell table interpolated linearly (no division,
/// which a rational approximation would need). The forward model calls it for every voxel that
/// carries signal, where `f32::log10` would dominate the cost.
#[inline]
pub fn fast_db(x: f32) -> f32 {
    const DB_PER_OCTAVE: f32 = 3.010_3; // 10 log10 2
    let bits = x.to_bits();
    let e = ((bits >> 23) & 0xFF) as i32 - 127;
    let idx = ((bits >> 13) & 0x3FF) as usize;
    let frac = (bits & 0x1FFF) as f32 * (1.0 / 8192.0);
    let t = log_table();
    let (a, b) = (t[idx], t[idx + 1]);
    a + frac * (b - a) + DB_PER_OCTAVE * e as f32
}

/// `10 log10(1 + i / 1024)`, i = 0..=1024.
fn log_table() -> &'static [f32; 1025] {
    static TABLE: std::sync::OnceLock<[f32; 1025]> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let mut t = [0f32; 1025];
        for (i, v) in t.iter_mut().enumerate() {
            *v = (10.0 * (1.0 + i as f64 / 1024.0).log10()) as f32;
        }
        t
    })
}

/// A circular complex Gaussian draw of unit mean intensity, `E[|z|^2] = 1`: the amplitude
/// `sqrt(-ln u)` (u from 32 bits, through [`fast_db`]) and a phase from a 1024-entry table,
/// so the intensity `|z|^2` is exactly the exponential law of fully developed speckle.
#[inline]
pub fn complex_normal(bits: u64) -> (f32, f32) {
    let r = rayleigh(bits);
    let (c, s) = phase_table()[(bits & 1023) as usize];
    (r * c, r * s)
}

/// `sqrt(-ln u)` for the top bits of `bits`: a table of 4096 cells interpolated linearly, the
/// two end cells (where the law has its singularities) computed exactly.
#[inline]
fn rayleigh(bits: u64) -> f32 {
    let idx = (bits >> (64 - TABLE_BITS)) as usize;
    if idx == 0 || idx == TABLE_LEN - 1 {
        let u = ((bits >> 32) as f32 + 0.5) * (1.0 / 4_294_967_296.0);
        return (-fast_db(u) * (1.0 / 4.342_944_8)).max(0.0).sqrt();
    }
    let t = amplitude_table();
    let frac = ((bits >> (64 - TABLE_BITS - 20)) & 0xF_FFFF) as f32 * (1.0 / 1_048_576.0);
    match (t.get(idx), t.get(idx + 1)) {
        (Some(&a), Some(&b)) => a + frac * (b - a),
        _ => 0.0,
    }
}

fn amplitude_table() -> &'static [f32] {
    static TABLE: std::sync::OnceLock<Vec<f32>> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        (0..=TABLE_LEN)
            .map(|i| {
                let u = (i as f64 / TABLE_LEN as f64).clamp(1e-300, 1.0);
                ((-u.ln()).max(0.0).sqrt()) as f32
            })
            .collect()
    })
}

fn phase_table() -> &'static [(f32, f32); 1024] {
    static TABLE: std::sync::OnceLock<[(f32, f32); 1024]> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let mut t = [(0f32, 0f32); 1024];
        for (k, v) in t.iter_mut().enumerate() {
            let phi = std::f64::consts::TAU * (k as f64 + 0.5) / 1024.0;
            *v = (phi.cos() as f32, phi.sin() as f32);
        }
        t
    })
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
        for &x in &[
            1e-30f32, 1e-12, 1e-3, 0.3, 1.0, 1.5, 1.999_99, 2.0, 7.7, 1e5, 3e30,
        ] {
            assert!((fast_db(x) - 10.0 * x.log10()).abs() < 2e-4, "{x}");
        }
    }

    #[test]
    fn both_speckle_draws_follow_the_log_exponential_quantiles() {
        let n = 400_000u64;
        let mut rng = AscanRng::new(3, 0);
        let mut a: Vec<f32> = (0..n).map(|_| speckle_db_fast(rng.next_u64())).collect();
        let mut b: Vec<f32> = (0..n)
            .map(|i| speckle_db(mix(9, Stream::Voxel, i)))
            .collect();
        a.sort_by(f32::total_cmp);
        b.sort_by(f32::total_cmp);
        for q in [0.001f64, 0.01, 0.05, 0.25, 0.5, 0.75, 0.95, 0.99, 0.999] {
            let k = (q * n as f64) as usize;
            // 10 log10(E) of Exp(1) has quantile 10 log10(-ln(1 - q)); tolerance ~3 standard
            // errors of a sample quantile.
            let truth = (10.0 * (-(1.0 - q).ln()).log10()) as f32;
            let tol = if !(0.005..=0.995).contains(&q) {
                0.5
            } else {
                0.12
            };
            assert!(
                (a[k] - truth).abs() < tol,
                "fast, quantile {q}: {} vs {truth}",
                a[k]
            );
            assert!(
                (b[k] - truth).abs() < tol,
                "exact, quantile {q}: {} vs {truth}",
                b[k]
            );
        }
    }

    #[test]
    fn complex_normal_has_exponential_intensity_and_uniform_phase() {
        let n = 200_000u64;
        let (mut sum, mut sum2, mut re_mean) = (0.0, 0.0, 0.0);
        for i in 0..n {
            let (re, im) = complex_normal(mix(11, Stream::Scatter, i));
            let e = f64::from(re * re + im * im);
            sum += e;
            sum2 += e * e;
            re_mean += f64::from(re);
        }
        let mean = sum / n as f64;
        // Exp(1): mean 1, second moment 2.
        assert!((mean - 1.0).abs() < 0.01, "mean {mean}");
        assert!((sum2 / n as f64 - 2.0).abs() < 0.05, "second moment");
        assert!((re_mean / n as f64).abs() < 0.01);
    }

    #[test]
    fn speckle_has_the_log_exponential_moments() {
        let n = 200_000u64;
        let v: Vec<f64> = (0..n)
            .map(|i| f64::from(speckle_db(mix(7, Stream::Voxel, i))))
            .collect();
        let mean = v.iter().sum::<f64>() / n as f64;
        let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
        assert!((mean + 2.507).abs() < 0.05, "mean {mean}");
        assert!((sd - 5.57).abs() < 0.05, "sd {sd}");
    }
}

#[cfg(test)]
#[path = "unit/speckle.rs"]
mod unit;
