use super::*;
use crate::beam::axial_taps;
use crate::forward::ScanModel;
use crate::needle::Needle;
use crate::speckle::complex_normal;

const NZ: usize = 128;
const DZ: f64 = 4.0;

/// One B-scan of 3 x 2 A-scans of 128 rows of 4 µm, flat tissue, noise at 0 dB.
fn model() -> ScanModel {
    let mut m = ScanModel::new([3, 2, NZ], [4.0, 4.0, DZ], 5);
    m.tissue.curvature_radius_um = f64::INFINITY;
    m
}

/// A tool far outside the field (the scene needs one).
fn far_tool() -> Needle {
    Needle::cylinder([-5e4, -5e4, 200.0], [1.0, 0.0, 0.0], 20.0, 2000.0)
}

fn echo(z_um: f64, amp: f64, re: f64, im: f64) -> Echo {
    Echo {
        z_um,
        amp,
        re,
        im,
        saturates: false,
    }
}

/// A column of tissue from `surface_um`, shadowed (by a tool of no echo) from `shadow_um`.
fn tissue(surface_um: f64, shadow_um: f64) -> Column {
    Column {
        surface_um,
        shadow_um,
        echo: shadow_um
            .is_finite()
            .then(|| echo(shadow_um, 0.0, 1.0, 0.0)),
    }
}

fn filled(f: &Fill<'_>, c: &Column, index: u64, k0: usize) -> Vec<f32> {
    let mut buf = vec![0f32; 2 * (NZ - k0)];
    fill_column(f, c, index, k0, &mut buf);
    buf
}

#[test]
fn the_band_starts_one_row_past_the_reach_above_the_shallowest_structure() {
    let m = model();
    let scene = Scene::new(&far_tool(), &m).unwrap();
    let g = [1f32; 7];
    let f = Fill::new(&scene, &g, 1.0, 3);
    // tissue at row 100: 100 - (3 + 1)
    assert_eq!(f.band_start(&[tissue(400.0, f64::INFINITY)]), 96);
    assert_eq!(f.band_start(&[tissue(401.0, f64::INFINITY)]), 96);
    // the shallowest column counts; an echo at row 45 over tissue at row 100
    let tool = Column {
        surface_um: 400.0,
        shadow_um: 180.0,
        echo: Some(echo(180.0, 1.0, 1.0, 0.0)),
    };
    assert_eq!(f.band_start(&[tissue(400.0, f64::INFINITY), tool]), 41);
    // tissue in the shadow does not count: the echo at row 75 does
    let deep = Column {
        surface_um: 200.0,
        shadow_um: 300.0,
        echo: Some(echo(300.0, 1.0, 1.0, 0.0)),
    };
    assert_eq!(f.band_start(&[deep]), 46);
    let shadowed = Column {
        surface_um: 300.0,
        shadow_um: 200.0,
        echo: Some(echo(200.0, 1.0, 1.0, 0.0)),
    };
    assert_eq!(f.band_start(&[shadowed]), 46);
    // nothing in the field, or everything below it: the band is empty; above it: from row 0
    assert_eq!(f.band_start(&[]), NZ);
    assert_eq!(f.band_start(&[tissue(1e5, f64::INFINITY)]), NZ);
    assert_eq!(f.band_start(&[tissue(8.0, f64::INFINITY)]), 0);
}

#[test]
fn an_echo_is_the_axial_point_spread_at_its_depth_times_its_phasor() {
    let mut m = model();
    m.tissue.surface_um = 1e5;
    let scene = Scene::new(&far_tool(), &m).unwrap();
    let sigma = scene.sigma_um;
    let g = axial_taps(sigma, DZ);
    let reach = g.len() / 2;
    let f = Fill::new(&scene, &g, 1.0, reach);
    // an echo at 181 µm (nearest row 45), one at the field's last row, one above the band
    for (z, k0) in [
        (181.0, 0),
        (181.0, 44),
        (181.0, 47),
        (4.0 * 127.0 + 1.0, 100),
    ] {
        let c = Column {
            surface_um: 1e5,
            shadow_um: z,
            echo: Some(echo(z, 30.0, 0.6, -0.8)),
        };
        let buf = filled(&f, &c, 0, k0);
        let kc = (z / DZ).round() as usize;
        for k in k0..NZ {
            let near = k.abs_diff(kc) <= reach;
            let d = k as f64 * DZ - z;
            // the field's point spread: exp(-dz^2 / (4 sigma^2))
            let w = if near {
                30.0 * (-(d * d) / (4.0 * sigma * sigma)).exp()
            } else {
                0.0
            };
            let (re, im) = (buf[2 * (k - k0)], buf[2 * (k - k0) + 1]);
            // achieved 6.2e-7 (f32)
            assert!(
                (f64::from(re) - 0.6 * w).abs() < 2e-6 && (f64::from(im) + 0.8 * w).abs() < 2e-6,
                "z {z}, k0 {k0}, row {k}: ({re}, {im}) vs {w}"
            );
        }
    }
}

#[test]
fn a_structure_above_the_zero_delay_shows_its_conjugate_mirrored_and_weaker() {
    let mut m = model();
    m.tissue.surface_um = 1e5;
    m.artefacts.zero_delay_um = -20.0;
    m.artefacts.mirror_fraction = 0.25;
    let scene = Scene::new(&far_tool(), &m).unwrap();
    let sigma = scene.sigma_um;
    let g = axial_taps(sigma, DZ);
    let reach = g.len() / 2;
    let f = Fill::new(&scene, &g, 1.0, reach);
    // an echo 100 µm above the zero delay: its image 100 µm below it (at 80 µm, row 20), a
    // quarter of its intensity (half its amplitude), conjugate phase
    let c = Column {
        surface_um: 1e5,
        shadow_um: -120.0,
        echo: Some(echo(-120.0, 30.0, 0.6, -0.8)),
    };
    let buf = filled(&f, &c, 0, 0);
    for k in 0..NZ {
        let d = k as f64 * DZ - 80.0;
        let w = if k.abs_diff(20) <= reach {
            15.0 * (-(d * d) / (4.0 * sigma * sigma)).exp()
        } else {
            0.0
        };
        let (re, im) = (f64::from(buf[2 * k]), f64::from(buf[2 * k + 1]));
        // achieved 1.3e-7 (f32)
        assert!(
            (re - 0.6 * w).abs() < 4e-7 && (im - 0.8 * w).abs() < 4e-7,
            "row {k}: ({re}, {im}) vs {w}"
        );
    }
}

/// The scatterer draws of A-scan `index`, one a row from the tissue's first row on.
fn scatterers(m: &ScanModel, index: u64, n: usize) -> Vec<(f32, f32)> {
    let mut rng = AscanRng::on(m.seed, Stream::Scatter, index);
    (0..n).map(|_| complex_normal(rng.next_u64())).collect()
}

#[test]
fn tissue_scatterers_carry_the_layers_mean_intensity_attenuated_on_the_round_trip() {
    let mut m = model();
    m.beam.retina_index = 1.38;
    m.tissue.attenuation_per_um = 2e-3;
    let scene = Scene::new(&far_tool(), &m).unwrap();
    let t = &scene.tissue;
    // one tap: each row holds its own scatterer, so the field is read row by row
    let g = [1f32];
    for (surface, shadow, gain) in [(41.0, f64::INFINITY, 1.0), (-9.0, 301.0, 2.0)] {
        let f = Fill::new(&scene, &g, gain, 0);
        let c = tissue(surface, shadow);
        let buf = filled(&f, &c, 7, 0);
        let first = (surface / DZ).ceil().max(0.0) as usize;
        let last = ((shadow / DZ).ceil() as usize).min(NZ);
        let z = scatterers(&m, 7, last - first);
        for k in 0..NZ {
            let (re, im) = (buf[2 * k], buf[2 * k + 1]);
            if !(first..last).contains(&k) {
                assert_eq!((re, im), (0.0, 0.0), "row {k}");
                continue;
            }
            // depth below the surface, geometric; the layer's intensity times exp(-2 mu d)
            let depth = (k as f64 * DZ - surface) / 1.38;
            let s = t.intensity(depth).sqrt() * gain;
            let (zr, zi) = z[k - first];
            // achieved 1.3e-7 of the scatterer's scale
            for (got, want) in [(re, zr), (im, zi)] {
                let want = f64::from(want) * s;
                assert!(
                    (f64::from(got) - want).abs() <= 4e-7 * s.max(1.0),
                    "surface {surface}, row {k}: {got} vs {want}"
                );
            }
        }
    }
}

#[test]
fn tissue_is_convolved_with_the_point_spread_whatever_rows_the_band_keeps() {
    let m = model();
    let scene = Scene::new(&far_tool(), &m).unwrap();
    let g = axial_taps(scene.sigma_um, DZ);
    let reach = g.len() / 2;
    // tissue from row 100 to the field's end, and tissue from row 2 shadowed from row 40
    for c in [tissue(398.0, f64::INFINITY), tissue(6.0, 158.0)] {
        let single = filled(&Fill::new(&scene, &[1.0], 1.0, 0), &c, 3, 0);
        let spread = filled(&Fill::new(&scene, &g, 1.0, reach), &c, 3, 0);
        let peak = single.iter().fold(0f32, |a, &v| a.max(v.abs()));
        // tap t of the scatterer of row r lands on row r - reach + t
        for k in 0..NZ {
            let mut want = (0.0f64, 0.0f64);
            for (t, &w) in g.iter().enumerate() {
                if let Some(r) = (k + reach).checked_sub(t).filter(|&r| r < NZ) {
                    want.0 += f64::from(w) * f64::from(single[2 * r]);
                    want.1 += f64::from(w) * f64::from(single[2 * r + 1]);
                }
            }
            let got = (f64::from(spread[2 * k]), f64::from(spread[2 * k + 1]));
            // achieved 6.4e-8 of the peak
            assert!(
                (got.0 - want.0).abs() < 2e-7 * f64::from(peak)
                    && (got.1 - want.1).abs() < 2e-7 * f64::from(peak),
                "row {k}: {got:?} vs {want:?}"
            );
        }
        // a band that starts inside the tissue holds the same rows, down to a band no longer
        // than the kernel (the field's last rows)
        for k0 in [50, 101, 120, NZ - g.len(), NZ - 2] {
            let part = filled(&Fill::new(&scene, &g, 1.0, reach), &c, 3, k0);
            assert_eq!(part[..], spread[2 * k0..], "k0 {k0}");
        }
    }
}

fn linear(db: f32) -> f64 {
    10f64.powf(f64::from(db) / 10.0)
}

/// Mean intensity (linear) of the A-scans (i, j), i, j < 16, each detected from `band`.
fn mean_of(d: &Detection, band: &[f32], saturating: bool) -> f64 {
    let mut sum = 0.0;
    for a in 0..256 {
        let mut col = vec![0f32; NZ];
        finish_column(d, &mut col, band, 0, (a / 16, a % 16), saturating);
        sum += col.iter().map(|&v| linear(v)).sum::<f64>();
    }
    sum / (256 * NZ) as f64
}

#[test]
fn noise_is_drawn_per_ascan_at_the_floors_mean_and_a_streak_raises_it() {
    let mut m = model();
    m.noise_floor_db = 3.0;
    m.artefacts.streak_db = 20.0;
    let scene = Scene::new(&far_tool(), &m).unwrap();
    let d = Detection::new(&scene, m.shape);
    let col = |ij: (usize, usize)| {
        let mut c = vec![0f32; NZ];
        finish_column(&d, &mut c, &[], NZ, ij, false);
        c
    };
    assert_eq!(col((1, 1)), col((1, 1)));
    assert_ne!(col((0, 0)), col((1, 0)));
    assert_ne!(col((0, 0)), col((0, 1)));
    assert_ne!(col((0, 1)), col((1, 0)));
    let floor = 10f64.powf(0.3);
    // 32768 exponential draws: 0.55 % standard error; the empty field (the fast law) and a
    // vanishing one (the exact sum of field and noise) alike, achieved within 0.32 %
    let faint = vec![1e-6f32; 2 * NZ];
    for band in [&[0f32; 2 * NZ][..], &faint] {
        let mean = mean_of(&d, band, false);
        assert!((mean / floor - 1.0).abs() < 0.02, "{mean}");
        // a saturating echo adds the streak, 20 dB over the noise, to the whole A-scan
        let mean = mean_of(&d, band, true);
        assert!((mean / (101.0 * floor) - 1.0).abs() < 0.02, "{mean}");
    }
}

/// A band row, a motion in rows, and the rows that show the band row with their share of its
/// amplitude.
type Case = (usize, f64, &'static [(usize, f64)]);

#[test]
fn the_b_scans_motion_moves_the_field_by_whole_and_fractional_rows() {
    let m = model();
    let scene = Scene::new(&far_tool(), &m).unwrap();
    // a band of rows 10..60; one row carries a field 80 dB over the noise
    let (k0, nb, a) = (10usize, 50usize, 1e4f32);
    let cases: [Case; 6] = [
        (20, 0.0, &[(30, 1.0)]),
        (0, 2.25, &[(12, 0.75), (13, 0.25)]),
        (0, -2.0, &[(8, 1.0)]),
        (20, -1.5, &[(28, 0.5), (29, 0.5)]),
        (49, 0.5, &[(59, 0.5), (60, 0.5)]),
        (49, 1.5, &[(60, 0.5), (61, 0.5)]),
    ];
    for (row, shift, shows) in cases {
        let d = Detection::new(&scene, m.shape).with_axial_motion(&[shift * DZ, 0.0], DZ);
        for phase in [(a, 0.0), (0.0, a), (-0.6 * a, 0.8 * a)] {
            let mut band = vec![0f32; 2 * nb];
            band[2 * row] = phase.0;
            band[2 * row + 1] = phase.1;
            let mut col = vec![0f32; NZ];
            finish_column(&d, &mut col, &band, k0, (2, 0), false);
            for (k, &v) in col.iter().enumerate() {
                match shows.iter().find(|s| s.0 == k) {
                    // the noise's phasor moves it by 20 log10(1 + 1e-4 / share) (achieved 4e-3)
                    Some(&(_, share)) => {
                        let want = 80.0 + 20.0 * share.log10();
                        assert!(
                            (f64::from(v) - want).abs() < 0.015,
                            "row {row} moved {shift}: row {k} {v} dB, want {want}"
                        );
                    }
                    None => assert!(v < 30.0, "row {row} moved {shift}: row {k} {v} dB"),
                }
            }
            // the next B-scan does not move
            let mut col = vec![0f32; NZ];
            finish_column(&d, &mut col, &band, k0, (2, 1), false);
            assert!((col[k0 + row] - 80.0).abs() < 0.015, "{}", col[k0 + row]);
        }
    }
    // between two rows of the same field, half a row's motion keeps the field whole
    let d = Detection::new(&scene, m.shape).with_axial_motion(&[0.5 * DZ, 0.0], DZ);
    for phase in [(a, 0.0), (0.0, a)] {
        let mut band = vec![0f32; 2 * nb];
        for row in [30, 31] {
            band[2 * row] = phase.0;
            band[2 * row + 1] = phase.1;
        }
        let mut col = vec![0f32; NZ];
        finish_column(&d, &mut col, &band, k0, (2, 0), false);
        // rows 40 and 42 half the field, row 41 all of it (achieved 1.7e-3 dB off)
        for (k, want) in [(40, 80.0 - 6.0206), (41, 80.0), (42, 80.0 - 6.0206)] {
            assert!((col[k] - want).abs() < 0.005, "row {k}: {}", col[k]);
        }
    }
}

#[test]
fn the_fall_off_dims_each_row_by_its_delay_in_db_per_mm() {
    let mut m = model();
    m.artefacts.zero_delay_um = -100.0;
    m.artefacts.falloff_db_per_mm = 20.0;
    let scene = Scene::new(&far_tool(), &m).unwrap();
    let d = Detection::new(&scene, m.shape);
    let mut band = vec![0f32; 2 * NZ];
    for k in [0, 50, 127] {
        band[2 * k] = 1e4;
    }
    let mut col = vec![0f32; NZ];
    finish_column(&d, &mut col, &band, 0, (0, 0), false);
    for k in [0, 50, 127] {
        // delay 100 + 4 k µm at 20 dB/mm (achieved 1.1e-3 dB off: the noise's phasor)
        let want = 80.0 - 20.0 * (100.0 + 4.0 * k as f64) * 1e-3;
        assert!(
            (f64::from(col[k]) - want).abs() < 0.004,
            "row {k}: {}",
            col[k]
        );
    }
}

#[test]
fn the_dc_line_adds_to_the_field_in_phase_and_the_detector_clips_at_full_scale() {
    let mut m = model();
    let a = &mut m.artefacts;
    a.dc_db = 40.0;
    a.dc_delay_um = 200.0;
    a.saturated_um = 8.0;
    a.full_scale_db = 70.0;
    let scene = Scene::new(&far_tool(), &m).unwrap();
    let d = Detection::new(&scene, m.shape);
    let detect = |band: &[f32], ij: (usize, usize)| {
        let mut col = vec![0f32; NZ];
        finish_column(&d, &mut col, band, 0, ij, false);
        col
    };
    for ij in [(0, 0), (1, 1), (2, 0)] {
        let mut band = vec![0f32; 2 * NZ];
        let alone = detect(&band, ij);
        // the line at row 50, amplitude 100 over the noise's (achieved 0.11 dB off)
        assert!((alone[50] - 40.0).abs() < 0.3, "{}", alone[50]);
        // the rows at the zero delay read full scale, the next not
        assert_eq!(alone[..2], [70.0, 70.0]);
        assert!(alone[2] < 30.0, "{}", alone[2]);
        // a field of the line's amplitude: in phase doubles it (+6 dB; achieved 0.06 dB off),
        // opposite cancels it (achieved 3.0 dB at most: the noise alone)
        band[100] = 100.0;
        let sum = detect(&band, ij);
        assert!((sum[50] - 46.02).abs() < 0.2, "{}", sum[50]);
        band[100] = -100.0;
        let cancelled = detect(&band, ij);
        assert!(cancelled[50] < 25.0, "{}", cancelled[50]);
        // anything over full scale reads full scale
        band[60] = 1e5;
        band[61] = -1e5;
        let clipped = detect(&band, ij);
        assert_eq!(clipped[30], 70.0);
    }
}
