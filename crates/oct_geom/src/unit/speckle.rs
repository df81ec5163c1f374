use super::*;

/// `n` seeded words for the statistical checks.
fn words(n: u64) -> impl Iterator<Item = u64> {
    (0..n).map(|i| mix(0x5EED, Stream::Echo, i))
}

/// `10 log10(-ln u)` in f64: the exact law of fully developed speckle in dB.
fn exact_db(u: f64) -> f64 {
    10.0 * (-u.ln()).log10()
}

#[test]
fn mix_finishes_a_keyed_weyl_counter_with_the_splitmix64_output_function() {
    // Seed 0 on the voxel stream: the counter is D1B5_4A32_D192_ED03 + index * 9E37_79B9_7F4A_7C15.
    // This index puts it on 9E37_79B9_7F4A_7C15 itself, the first state of SplitMix64 seeded
    // with 0, whose published first output is E220_A839_7B1D_CDAF.
    assert_eq!(
        mix(0, Stream::Voxel, 0x8A47_CEE4_58E0_2D4A),
        0xE220_A839_7B1D_CDAF
    );
}

#[test]
fn a_seed_pins_every_draw_so_volumes_reproduce_across_releases() {
    // Reference values from an independent Python implementation of the documented
    // algorithms (SplitMix64's output function on the keyed counter; wyrand).
    assert_eq!(mix(0, Stream::Voxel, 0), 0x8209_B480_FAED_1B10);
    assert_eq!(mix(0, Stream::Voxel, 1), 0x2D0F_28C7_E7E7_86B2);
    assert_eq!(mix(1, Stream::Scatter, 7), 0x4772_1DB4_AFB2_847F);
    assert_eq!(
        mix(0xDEAD_BEEF, Stream::Surface, (3 << 32) | 5),
        0x086F_0EA8_7CB4_765E
    );
    assert_eq!(
        mix(u64::MAX, Stream::Jitter, u64::MAX),
        0x6A69_070D_5EE0_ADAF
    );
    let mut rng = AscanRng::new(3, 0);
    let got: Vec<u64> = (0..3).map(|_| rng.next_u64()).collect();
    assert_eq!(
        got,
        [
            0xD650_B40C_D592_3098,
            0x4EFB_9330_908C_CD7C,
            0xB11E_F3B1_1A51_5048
        ]
    );
    // the voxel stream's generator is the one `new` gives; other streams draw apart
    let mut same = AscanRng::on(3, Stream::Voxel, 0);
    assert_eq!(same.next_u64(), got[0]);
    let mut other = AscanRng::on(3, Stream::Scatter, 0);
    assert_ne!(other.next_u64(), got[0]);
}

#[test]
fn open_unit_draws_the_centres_of_2_to_the_53_cells_strictly_inside_0_1() {
    let half_cell = 0.5 / (1u64 << 53) as f64;
    assert_eq!(open_unit(0), half_cell);
    // the low 11 bits do not count
    assert_eq!(open_unit(0x7FF), half_cell);
    assert_eq!(open_unit(1 << 11), 3.0 * half_cell);
    assert_eq!(open_unit(1 << 63), 0.5 + half_cell);
    assert_eq!(open_unit(u64::MAX), 1.0 - half_cell);
}

#[test]
fn normal_pair_takes_its_radius_from_the_high_word_and_its_angle_from_the_low_word() {
    // high word 2^31: u1 = 1/2 + 2^-33, radius sqrt(2 ln 2) (less 2e-10)
    let r = (2.0 * std::f64::consts::LN_2).sqrt();
    // low word k 2^30: angle k pi / 2 (plus 7e-10)
    for (k, (x, y)) in [
        (0u64, (r, 0.0)),
        (1, (0.0, r)),
        (2, (-r, 0.0)),
        (3, (0.0, -r)),
    ] {
        let (a, b) = normal_pair((1 << 63) | (k << 30));
        // achieved 1.2e-9
        assert!(
            (a - x).abs() < 4e-9 && (b - y).abs() < 4e-9,
            "k {k}: ({a}, {b})"
        );
    }
    // the angle is the centre of its 1/2^32 turn: the least is pi / 2^32, above 0
    let (_, b) = normal_pair(1 << 63);
    let least = r * (std::f64::consts::PI / 4_294_967_296.0);
    // achieved 1.7e-10
    assert!((b / least - 1.0).abs() < 5e-10, "{b}");
    // the extreme radii: u1 = 1 - 2^-33 gives sqrt(2^-32) = 2^-16, u1 = 2^-33 gives
    // sqrt(66 ln 2) = 6.76 (the truncation of the tails)
    let (a, _) = normal_pair(0xFFFF_FFFF_0000_0000);
    assert!((a / 2f64.powi(-16) - 1.0).abs() < 1e-6, "{a}");
    let (a, _) = normal_pair(0);
    assert!(
        (a - (66.0 * std::f64::consts::LN_2).sqrt()).abs() < 1e-9,
        "{a}"
    );
}

#[test]
fn normal_pair_draws_two_uncorrelated_standard_normals() {
    let n = 100_000u64;
    let (mut s, mut ss, mut inside) = ([0.0f64; 2], [0.0f64; 2], [0u64; 2]);
    let mut sxy = 0.0;
    for w in words(n) {
        let (x, y) = normal_pair(w);
        for (d, v) in [x, y].into_iter().enumerate() {
            s[d] += v;
            ss[d] += v * v;
            inside[d] += u64::from(v.abs() < 1.0);
        }
        sxy += x * y;
    }
    let n = n as f64;
    for d in 0..2 {
        let mean = s[d] / n;
        let var = ss[d] / n - mean * mean;
        let p = inside[d] as f64 / n;
        // standard errors: mean 0.003, variance 0.0045, P(|x| < 1) 0.0015
        assert!(mean.abs() < 0.012, "component {d}: mean {mean}");
        assert!((var - 1.0).abs() < 0.018, "component {d}: variance {var}");
        assert!(
            (p - 0.682_689).abs() < 0.006,
            "component {d}: P(|x| < 1) {p}"
        );
    }
    assert!((sxy / n).abs() < 0.012, "covariance {}", sxy / n);
}

#[test]
fn fast_db_is_ten_log10_to_a_few_micro_decibels_and_exact_at_table_nodes() {
    // every exponent of the normal floats, random mantissas
    let mut worst = 0f64;
    for w in words(100_000) {
        let e = (w >> 40) as u32 % 254 + 1;
        let x = f32::from_bits((e << 23) | (w as u32 & 0x7F_FFFF));
        let truth = 10.0 * f64::from(x).log10();
        // f32 carries the result: a relative 1.2e-7 of it on top
        let err = (f64::from(fast_db(x)) - truth).abs() - 1.2e-7 * truth.abs();
        worst = worst.max(err);
    }
    // achieved 1.0e-6
    assert!(worst < 3e-6, "{worst:e}");
    // the table's nodes: powers of two and 1 + i / 1024 exactly
    assert_eq!(fast_db(1.0), 0.0);
    assert_eq!(fast_db(2.0), 3.010_3);
    assert_eq!(fast_db(0.5), -3.010_3);
    assert_eq!(fast_db(1.5), (10.0 * 1.5f64.log10()) as f32);
    assert!((fast_db(1e-30) + 300.0).abs() < 1e-4);
}

#[test]
fn the_tabulated_speckle_law_matches_the_exact_inverse_cdf_cell_by_cell() {
    let t = speckle_table();
    assert_eq!(t.len(), 4097);
    assert_eq!(t[2048], exact_db(0.5) as f32);
    assert_eq!(t[1], exact_db(1.0 / 4096.0) as f32);
    // both ends finite: u clamped into (0, 1)
    assert!(t.iter().all(|v| v.is_finite()));
    assert!((t[0] - exact_db(1e-300) as f32).abs() < 1e-4 && t[4096] < -150.0);
    let mut worst = [0f64; 4096];
    for w in words(1_000_000) {
        let cell = (w >> 52) as usize;
        let err = (f64::from(speckle_db_fast(w)) - exact_db(open_unit(w))).abs();
        worst[cell] = worst[cell].max(err);
    }
    // the end cells, computed exactly (achieved 1.9e-6)
    for &cell in &[0, 4095] {
        // an end cell holds ~250 of the draws; its extremes too
        for w in [
            cell << 52,
            (cell << 52) | 0xF_FFFF_FFFF_FFFF,
            (cell << 52) | 0x8_0000_0000_0000,
        ] {
            let err = (f64::from(speckle_db_fast(w)) - exact_db(open_unit(w))).abs();
            worst[cell as usize] = worst[cell as usize].max(err);
        }
        assert!(
            worst[cell as usize] < 6e-6,
            "cell {cell}: {:e}",
            worst[cell as usize]
        );
    }
    // the bulk: below a hundredth of a dB (achieved 9.7e-3, in cell 4088)
    let bulk = worst[3..4089].iter().copied().fold(0.0, f64::max);
    assert!(bulk < 0.01, "{bulk:e}");
    // next to the singular ends the linear interpolation is coarser: cells 1 and 2 (achieved
    // 2.8e-2 dB) and 4089..4094 (achieved 0.26 dB in 4094, where -ln u halves across the cell)
    let all = worst.iter().copied().fold(0.0, f64::max);
    assert!(all < 0.5, "{all:e}");
}

#[test]
fn a_complex_draw_has_amplitude_sqrt_minus_ln_u_and_the_phase_of_its_low_bits() {
    let mut worst = [0f64; 4096];
    let mut worst_abs = [0f64; 4096];
    let mut worst_phase = 0f64;
    let mut check = |w: u64| {
        let cell = (w >> 52) as usize;
        let u = ((w >> 32) as f64 + 0.5) / 4_294_967_296.0;
        let (re, im) = complex_normal(w);
        let amp = f64::from(re).hypot(f64::from(im));
        let truth = (-u.ln()).sqrt();
        worst[cell] = worst[cell].max((amp / truth - 1.0).abs());
        worst_abs[cell] = worst_abs[cell].max((amp - truth).abs());
        if amp == 0.0 {
            return; // u rounds to 1 in f32: no phase
        }
        let phi = f64::from(im)
            .atan2(f64::from(re))
            .rem_euclid(std::f64::consts::TAU);
        let want = std::f64::consts::TAU * ((w & 1023) as f64 + 0.5) / 1024.0;
        let off = (phi - want + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        worst_phase = worst_phase.max(off.abs());
    };
    for w in words(1_000_000) {
        check(w);
    }
    for cell in [0u64, 4095] {
        for rest in [
            0,
            0xF_FFFF_FFFF_FFFF,
            0x8_0000_0000_0000,
            0x3_1234_5678_9ABC,
        ] {
            check((cell << 52) | rest);
        }
    }
    // phase: the centre of its 1/1024 turn (achieved 8.2e-8 rad)
    assert!(worst_phase < 3e-7, "{worst_phase:e}");
    // the end cells, computed exactly: relative at u -> 0 (achieved 1.5e-7), absolute at
    // u -> 1 (achieved 1.7e-5: u in f32 steps by 6e-8 there, and the top word rounds to 1)
    assert!(worst[0] < 5e-7, "{:e}", worst[0]);
    assert!(worst_abs[4095] < 5e-5, "{:e}", worst_abs[4095]);
    // the bulk (achieved 5e-6), and next to the ends (achieved 1.5e-2)
    let bulk = worst[3..4090].iter().copied().fold(0.0, f64::max);
    assert!(bulk < 1e-3, "{bulk:e}");
    let all = worst[..4095].iter().copied().fold(0.0, f64::max);
    assert!(all < 0.045, "{all:e}");
}

#[test]
fn the_exact_speckle_draw_is_ten_log10_of_minus_ln_of_its_top_24_bits() {
    let (mut bulk, mut tail) = (0f64, 0f64);
    for w in words(1_000_000) {
        let u = ((w >> 40) as f64 + 0.5) / 16_777_216.0;
        let err = (f64::from(speckle_db(w)) - exact_db(u)).abs();
        if u < 0.99 {
            bulk = bulk.max(err);
        } else {
            tail = tail.max(err);
        }
    }
    // achieved 3.4e-5 dB; within 1 % of u = 1, where E -> 0, 0.21 dB
    assert!(bulk < 1e-4, "{bulk:e}");
    assert!(tail < 0.6, "{tail:e}");
}
