//! The forward model, one A-scan at a time: where the echo sits, how strong it is, its phasor,
//! and the A-scan a specular tool writes, each against a closed form.

use super::*;

/// A tool standing on end, tip up: its square tip face is a flat disk of `radius` about
/// (x, y) at geometric depth `z`, which a beam from above meets square on.
fn on_end(x: f64, y: f64, z: f64, radius: f64) -> Needle {
    Needle::cylinder([x, y, z], [0.0, 0.0, -1.0], radius, 300.0)
}

/// 16 x 12 A-scans of 5 x 6 µm, 256 rows of 4 µm; fluid (1.336) over retina (1.38) whose
/// surface lies 300 µm deep at the scan centre (37.5, 33) µm, curved to a 1 mm radius. The
/// floor at 2 dB, the cannula at 40 dB and the shaft at 35 dB, both at half gain.
fn refracting() -> ScanModel {
    let mut m = ScanModel::new([16, 12, 256], [5.0, 6.0, 4.0], 7);
    m.beam.medium_index = 1.336;
    m.beam.retina_index = 1.38;
    m.noise_floor_db = 2.0;
    m.tool_db = 40.0;
    m.shaft_db = 35.0;
    m.tool_gain = 0.5;
    m.tool_diffuse_fraction = 0.4;
    m.tissue.surface_um = 300.0;
    m.tissue.curvature_radius_um = 1000.0;
    m.tissue.attenuation_per_um = 5e-3;
    m
}

fn close(got: f64, want: f64, tol: f64) -> bool {
    (got - want).abs() <= tol * want.abs().max(1.0)
}

/// Pearson's correlation of the pairs.
fn correlation(pairs: &[(f64, f64)]) -> f64 {
    let n = pairs.len() as f64;
    let (ma, mb) = pairs
        .iter()
        .fold((0.0, 0.0), |s, p| (s.0 + p.0 / n, s.1 + p.1 / n));
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (a, b) in pairs {
        sab += (a - ma) * (b - mb);
        saa += (a - ma).powi(2);
        sbb += (b - mb).powi(2);
    }
    sab / (saa * sbb).sqrt()
}

#[test]
fn one_ascan_echo_sits_at_the_optical_depth_of_the_tool_in_fluid_and_in_retina() {
    let m = refracting();
    let (x, y) = (50.0, 20.0);
    // the fundus rises rho^2 / 2R towards the objective, rho from the centre (37.5, 33)
    let s = 300.0 - (12.5f64.powi(2) + 13.0f64.powi(2)) / 2000.0;
    // the cannula's level: 2 dB floor, 40 dB over it, half gain; square on its reflectivity
    // is the lobe's peak 1 plus the diffuse 0.05
    let level = 10f64.powf(0.2) * 1e4 * 0.5 * 1.05;
    // (tip depth, optical depth, tissue the light crosses to it and back)
    for (z_tip, opt, through) in [
        (-50.0, 1.336 * -50.0, 0.0), // above the field's top
        (200.0, 1.336 * 200.0, 0.0),
        (350.0, 1.336 * s + 1.38 * (350.0 - s), 350.0 - s),
        (1060.0, 1.336 * s + 1.38 * (1060.0 - s), 1060.0 - s),
    ] {
        let n = on_end(x, y, z_tip, 20.0);
        let scene = Scene::new(&n, &m).unwrap();
        let c = scene.column(x, y, 5);
        assert!(close(c.surface_um, 1.336 * s, 1e-12), "{}", c.surface_um);
        let e = c.echo.expect("the beam meets the tip face");
        // achieved 0 (exact to rounding)
        assert!(
            close(e.z_um, opt, 1e-14),
            "tip at {z_tip}: {} vs {opt}",
            e.z_um
        );
        assert_eq!(c.shadow_um, e.z_um);
        let amp = (level * (-2.0 * 5e-3 * through).exp()).sqrt();
        assert!(
            close(e.amp, amp, 1e-14),
            "tip at {z_tip}: {} vs {amp}",
            e.amp
        );
        assert!(!e.saturates);
    }
    // beside the tool: the tissue's surface, no echo, no shadow
    let scene = Scene::new(&on_end(x, y, 200.0, 20.0), &m).unwrap();
    let c = scene.column(x + 25.0, y, 5);
    assert!(c.echo.is_none() && c.shadow_um == f64::INFINITY);
}

#[test]
fn a_tool_on_its_back_shows_the_shafts_level() {
    // tip down: the beam meets the back cap, which belongs to the shaft (35 dB)
    let m = refracting();
    let (x, y) = (30.0, 40.0);
    let n = Needle::cylinder([x, y, 450.0], [0.0, 0.0, 1.0], 20.0, 250.0);
    let scene = Scene::new(&n, &m).unwrap();
    let e = scene.column(x, y, 9).echo.unwrap();
    // achieved 0 (exact to rounding)
    assert!(close(e.z_um, 1.336 * 200.0, 1e-14), "{}", e.z_um);
    let amp = (10f64.powf(0.2) * 10f64.powf(3.5) * 0.5 * 1.05).sqrt();
    assert!(close(e.amp, amp, 1e-14), "{} vs {amp}", e.amp);
}

#[test]
fn a_specular_echo_at_the_detectors_full_scale_saturates() {
    // the cannula square on: 40 - 3.01 (half gain) + 0.21 (reflectivity 1.05) = 37.2 dB
    // over the floor
    let specular_db = 40.0 + 10.0 * (0.5f64 * 1.05).log10();
    let (x, y) = (50.0, 20.0);
    for (full_scale_db, saturates) in [(specular_db - 0.01, true), (specular_db + 0.01, false)] {
        let mut m = refracting();
        m.artefacts.full_scale_db = full_scale_db;
        let scene = Scene::new(&on_end(x, y, 200.0, 20.0), &m).unwrap();
        let e = scene.column(x, y, 5).echo.unwrap();
        assert_eq!(e.saturates, saturates, "full scale {full_scale_db} dB");
    }
}

#[test]
fn the_echo_phasor_has_unit_mean_power_of_which_the_diffuse_fraction_is_random() {
    // beta of the power in a complex Gaussian (variance beta / 2 per part), the rest a fixed
    // real phasor sqrt(1 - beta): cannula beta 0.4 here, shaft 0.3 always
    let m = refracting();
    let (x, y) = (30.0, 40.0);
    for (n, beta) in [
        (on_end(x, y, 200.0, 20.0), 0.4f64),
        (
            Needle::cylinder([x, y, 450.0], [0.0, 0.0, 1.0], 20.0, 250.0),
            0.3,
        ),
    ] {
        let scene = Scene::new(&n, &m).unwrap();
        let draws = 8000;
        let (mut re, mut re2, mut im, mut im2) = (0.0, 0.0, 0.0, 0.0);
        for i in 0..draws {
            let e = scene.column(x, y, i).echo.unwrap();
            re += e.re;
            re2 += e.re * e.re;
            im += e.im;
            im2 += e.im * e.im;
        }
        let k = draws as f64;
        let (re, im) = (re / k, im / k);
        let (vre, vim) = (re2 / k - re * re, im2 / k - im * im);
        // standard errors 0.005 on the means and 0.003 on the variances; achieved 0.0095 and
        // 0.0016 off on the means, 0.0017 on the variances, 0.018 on the power
        assert!(
            (re - (1.0 - beta).sqrt()).abs() < 0.02,
            "beta {beta}: mean re {re}"
        );
        assert!(im.abs() < 0.015, "beta {beta}: mean im {im}");
        assert!(
            (vre - beta / 2.0).abs() < 0.008,
            "beta {beta}: var re {vre}"
        );
        assert!(
            (vim - beta / 2.0).abs() < 0.008,
            "beta {beta}: var im {vim}"
        );
        let power = (re2 + im2) / k;
        assert!((power - 1.0).abs() < 0.04, "beta {beta}: power {power}");
    }
}

#[test]
fn one_ascan_of_a_mirror_smooth_tool_in_the_retina_is_its_echo_through_the_axial_spread() {
    // no diffuse part: the phasor is 1. The tool's face 50 µm into a flat retina, at optical
    // depth 1.336 x 300 + 1.38 x 50 = 469.8 µm (row 117.45), 60 dB at half gain, seen through
    // 50 µm of tissue there and back; the tissue itself far below the noise.
    let mut m = ScanModel::new([8, 8, 256], [5.0, 5.0, 4.0], 3);
    m.beam.medium_index = 1.336;
    m.beam.retina_index = 1.38;
    m.noise_floor_db = 2.0;
    m.tool_db = 60.0;
    m.tool_gain = 0.5;
    m.tool_diffuse_fraction = 0.0;
    m.tissue_db = -20.0;
    m.tissue.surface_um = 300.0;
    m.tissue.curvature_radius_um = f64::INFINITY;
    m.tissue.attenuation_per_um = 5e-3;
    let n = on_end(17.5, 17.5, 350.0, 100.0);
    let z = 1.336 * 300.0 + 1.38 * 50.0;
    let peak_db = 2.0 + 60.0 + 10.0 * (0.5 * 1.05 * (-0.5f64).exp()).log10();
    // the field point spread exp(-d^2 / 4 sigma^2): the source's 4.96 µm FWHM, widened by the
    // variance dz^2 / 12 of a box over one 4 µm row
    let sigma_psf = m.axial_fwhm_um() / (8.0 * std::f64::consts::LN_2).sqrt();
    let sigma = (sigma_psf * sigma_psf + 4.0 * 4.0 / 12.0).sqrt();
    // a pencil, and a 10 µm spot: a face wider than the spot keeps its amplitude
    for spot in [0.0, 10.0] {
        m.beam.lateral_fwhm_um = spot;
        let v = simulate(&n, &m).unwrap();
        for (i, j) in [(3, 4), (0, 7)] {
            let c = &v[(i * 8 + j) * 256..(i * 8 + j + 1) * 256];
            for (k, &got) in c.iter().enumerate().skip(116).take(4) {
                let d = k as f64 * 4.0 - z;
                let want = peak_db - 10.0 * std::f64::consts::LOG10_E * 0.5 * (d / sigma).powi(2);
                let got = f64::from(got);
                // the noise, 44-57 dB down, moves it by hundredths (achieved 0.054)
                assert!(
                    (got - want).abs() < 0.15,
                    "spot {spot}, A-scan ({i}, {j}), row {k}: {got} vs {want}"
                );
            }
            // beneath the tool: its shadow, the noise alone (131 draws: 0.09 standard error;
            // achieved 0.85 and 0.93)
            let under = c[125..]
                .iter()
                .map(|&x| 10f64.powf(f64::from(x) / 10.0))
                .sum::<f64>()
                / 131.0
                / 10f64.powf(0.2);
            assert!((under - 1.0).abs() < 0.3, "A-scan ({i}, {j}): {under}");
        }
    }
}

#[test]
fn a_fanned_beam_pivots_at_mid_depth_and_meets_a_tool_beside_its_nominal_position() {
    // 16 A-scans of 50 µm along x (centre 375 µm), 1024 µm of depth in fluid: the pivot lies
    // at half the depth, 512 / 1.336 µm geometric. A beam 400 µm off centre tilts by
    // 0.1 rad/mm x 0.4 mm = 0.04: at 950 µm it has moved 0.04 x (950 - 383.2) = 22.7 µm
    // outwards, onto a tool whose face (8 µm radius) lies wholly beyond the nominal position.
    let mut m = ScanModel::new([16, 4, 256], [50.0, 5.0, 4.0], 1);
    m.beam.medium_index = 1.336;
    m.beam.fan_per_mm = [0.1, 0.0];
    m.tissue.surface_um = 1e5;
    let (x, y) = (775.0, 7.5);
    let tx = 0.04;
    let pivot = 512.0 / 1.336;
    let x_hit = x + tx * (950.0 - pivot);
    let scene = Scene::new(&on_end(x_hit, y, 950.0, 8.0), &m).unwrap();
    let e = scene
        .column(x, y, 2)
        .echo
        .expect("the tilted beam meets the face");
    // the optical path along the tilted beam: 1.336 x 950 / cos
    let cos = 1.0 / (1.0f64 + tx * tx).sqrt();
    // achieved 2.2e-16
    assert!(close(e.z_um, 1.336 * 950.0 / cos, 1e-14), "{}", e.z_um);
    // met 2.3 deg off normal: the lobe (15 deg) and the diffuse part
    let theta = cos.acos();
    let specular = (-0.5 * (theta / 15f64.to_radians()).powi(2)).exp() + 0.05 * cos;
    assert!(close(e.amp, (1e5 * specular).sqrt(), 1e-14), "{}", e.amp);
    // the crossing is where the pivot puts it: with the face 12 µm further in, the beam
    // passes it by; 12 µm further out, it passes the face and meets the tube's side deeper
    let face = 1.336 * 950.0 / cos;
    let scene = Scene::new(&on_end(x_hit - 12.0, y, 950.0, 8.0), &m).unwrap();
    assert!(scene.column(x, y, 2).echo.is_none());
    let scene = Scene::new(&on_end(x_hit + 12.0, y, 950.0, 8.0), &m).unwrap();
    let e = scene.column(x, y, 2).echo.unwrap();
    assert!(
        e.z_um > face + 1.336 * 50.0,
        "{} vs the face's {face}",
        e.z_um
    );
}

#[test]
fn the_beam_reaches_a_tool_at_the_bottom_of_the_field_and_just_past_it() {
    // in air, 1024 µm of depth; the face just past the last row (1020 µm) still lights it
    let m = ScanModel::new([8, 8, 256], [5.0, 5.0, 4.0], 1);
    for z_tip in [1000.0, 1030.0] {
        let scene = Scene::new(&on_end(20.0, 20.0, z_tip, 10.0), &m).unwrap();
        let e = scene
            .column(20.0, 20.0, 0)
            .echo
            .expect("the beam reaches the face");
        assert!(close(e.z_um, z_tip, 1e-12), "{}", e.z_um);
    }
}

#[test]
fn a_scan_of_2_to_the_31_voxels_is_the_largest_taken() {
    // checked without rendering: 2^31 voxels is 8 GiB of output
    let mut m = ScanModel::new([1 << 16, 1 << 15, 1], [4.0; 3], 0);
    assert!(m.check().is_ok());
    m.shape = [1 << 16, (1 << 15) + 1, 1];
    assert!(matches!(
        m.check(),
        Err(OctError::Value { name: "shape", .. })
    ));
}

#[test]
fn tissue_keeps_its_mean_backscatter_through_both_point_spreads() {
    // a 15 µm spot on a 5 µm grid and the axial spread: the choroid (0.4 of the RPE's 28 dB),
    // 300-520 µm under a flat surface at 200 µm, keeps its mean intensity over the noise
    let mut m = ScanModel::new([16, 16, 256], [5.0, 5.0, 4.0], 4);
    m.beam.lateral_fwhm_um = 15.0;
    m.tissue.surface_um = 200.0;
    m.tissue.curvature_radius_um = f64::INFINITY;
    m.tissue.attenuation_per_um = 0.0;
    let mut n = on_end(0.0, 0.0, 0.0, 10.0);
    n.tip_um = [-5000.0, -5000.0, 0.0];
    let v = simulate(&n, &m).unwrap();
    // rows 135..170: 540-680 µm, clear of the band's edges by more than the axial spread
    let (mut sum, mut count) = (0.0, 0.0);
    for a in 0..16 * 16 {
        for &x in &v[a * 256 + 135..a * 256 + 170] {
            sum += 10f64.powf(f64::from(x) / 10.0);
            count += 1.0;
        }
    }
    let want = 1.0 + 0.4 * 10f64.powf(2.8);
    let r = sum / count / want;
    // about 500 independent speckle grains: 4.5 % standard error (achieved 0.6 % off)
    assert!((r - 1.0).abs() < 0.1, "{r}");
}

#[test]
fn each_bscan_shows_the_scene_displaced_laterally_by_its_motion() {
    // a pencil beam over a flat mirror-smooth face 30 µm in radius: A-scan (i, j) meets it where
    // (x_i - mx_j, y_j - my_j) lies on it, (mx, my) the motion of B-scan j
    let mut m = ScanModel::new([16, 16, 128], [5.0, 5.0, 4.0], 8);
    m.tissue.surface_um = 1e5;
    m.tool_diffuse_fraction = 0.0; // no speckle dip can hide the face
    m.artefacts.lateral_jitter_um = 8.0;
    let (cx, cy, r) = (37.5, 37.5, 30.0);
    let v = simulate(&on_end(cx, cy, 200.0, r), &m).unwrap();
    let motion = m.artefacts.motion(m.seed, 16);
    let (mut tested, mut moved) = (0, 0);
    for i in 0..16 {
        for j in 0..16 {
            let [mx, my, _] = motion[j];
            let d = (i as f64 * 5.0 - mx - cx).hypot(j as f64 * 5.0 - my - cy);
            let still = (i as f64 * 5.0 - cx).hypot(j as f64 * 5.0 - cy);
            if (d - r).abs() < 1.0 {
                continue; // on the rim: a facet's width from either answer
            }
            let lit = v[(i * 16 + j) * 128 + 50] > 30.0;
            assert_eq!(lit, d < r, "A-scan ({i}, {j}), {d} µm from the axis");
            tested += 1;
            moved += usize::from((d < r) != (still < r));
        }
    }
    // the motion decides a fair share of them
    assert!(tested > 200 && moved > 10, "{tested} {moved}");
}

#[test]
fn a_diffuse_tools_speckle_is_independent_from_ascan_to_ascan() {
    // a wholly diffuse flat face under a pencil beam: the echo's level (dB) uncorrelated
    // between neighbours along x and along y
    let k = 32;
    let mut m = ScanModel::new([k, k, 128], [5.0, 5.0, 4.0], 12);
    m.tissue.surface_um = 1e5;
    m.tool_diffuse_fraction = 1.0;
    let v = simulate(&on_end(77.5, 77.5, 200.0, 200.0), &m).unwrap();
    let peak = |i: usize, j: usize| f64::from(v[(i * k + j) * 128 + 50]);
    let corr = |di: usize, dj: usize| {
        let mut pairs = Vec::new();
        for i in 0..k - di {
            for j in 0..k - dj {
                pairs.push((peak(i, j), peak(i + di, j + dj)));
            }
        }
        correlation(&pairs)
    };
    // 992 pairs: 0.032 standard error (achieved -0.020 and 0.075)
    for (di, dj) in [(1, 0), (0, 1)] {
        let c = corr(di, dj);
        assert!(c.abs() < 0.2, "({di}, {dj}): {c}");
    }
}

#[test]
fn the_noise_is_independent_from_ascan_to_ascan() {
    // at each row above anything in the field, the noise's level (dB) is uncorrelated between
    // neighbours along x and along y: in an empty field, and above the tissue (at 200 µm)
    let (k, nz) = (16, 64);
    for (surface, rows) in [(1e5, nz), (200.0, 40)] {
        let mut m = ScanModel::new([k, k, nz], [5.0, 5.0, 4.0], 21);
        m.tissue.surface_um = surface;
        m.tissue.curvature_radius_um = f64::INFINITY;
        let v = simulate(&on_end(-5000.0, -5000.0, 0.0, 10.0), &m).unwrap();
        let at = |i: usize, j: usize, r: usize| f64::from(v[(i * k + j) * nz + r]);
        for (di, dj) in [(1, 0), (0, 1)] {
            let mut pairs = Vec::new();
            for i in 0..k - di {
                for j in 0..k - dj {
                    for r in 0..rows {
                        pairs.push((at(i, j, r), at(i + di, j + dj, r)));
                    }
                }
            }
            let c = correlation(&pairs);
            // 9600-15360 pairs: 0.01 standard error (achieved 0.009 at most)
            assert!(c.abs() < 0.03, "surface {surface}, ({di}, {dj}): {c}");
        }
    }
}

#[test]
fn a_face_wider_than_the_spot_gives_the_pencils_ascans_and_its_streak() {
    // a mirror-smooth face at 200 µm, saturating a 45 dB detector, with a 20 dB streak: seen
    // through a 10 µm spot, every A-scan is the pencil's (the same field, the same noise
    // draws), and the streak runs down exactly the A-scans whose beam meets the face
    let mut m = ScanModel::new([10, 10, 96], [5.0, 5.0, 4.0], 6);
    m.tissue.surface_um = 1e5;
    m.tool_diffuse_fraction = 0.0;
    m.artefacts.full_scale_db = 45.0;
    m.artefacts.streak_db = 20.0;
    let wide = on_end(22.5, 22.5, 200.0, 300.0);
    let pencil = simulate(&wide, &m).unwrap();
    let mut spot = m.clone();
    spot.beam.lateral_fwhm_um = 10.0;
    let v = simulate(&wide, &spot).unwrap();
    let worst = pencil
        .iter()
        .zip(&v)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    // f32 rounding of the taps' sum: achieved 3.8e-6 dB
    assert!(worst < 1e-5, "{worst}");
    // a face 12 µm across centred on A-scan (4, 4): the streak (100x the noise) beneath it
    let (cx, cy, r) = (20.0, 20.0, 12.0);
    let v = simulate(&on_end(cx, cy, 200.0, r), &spot).unwrap();
    for i in 0..10 {
        for j in 0..10 {
            let d = (i as f64 * 5.0 - cx).hypot(j as f64 * 5.0 - cy);
            if (d - r).abs() < 1.0 {
                continue;
            }
            let c = &v[(i * 10 + j) * 96..(i * 10 + j + 1) * 96];
            let level = c[70..]
                .iter()
                .map(|&x| 10f64.powf(f64::from(x) / 10.0))
                .sum::<f64>()
                / 26.0;
            let streak = level > 10.0;
            assert_eq!(streak, d < r, "A-scan ({i}, {j}) {d} µm off: {level}");
        }
    }
}
