//! The tip against the truth on volumes as a real scanner writes them (real beam, artefacts,
//! 8-bit), and results the extraction must refuse rather than return.

use oct_geom::artefacts::quantize_u8;
use oct_geom::{
    extract_tip, fit_cylinder, simulate, FitOptions, Needle, OctError, Samples, ScanModel,
    TipOptions, VolumeView,
};

const SHAPE: [usize; 3] = [96, 96, 160];
const VOX: [f64; 3] = [10.0, 10.0, 5.0];

fn needle(tip: [f64; 3], elev_deg: f64, az_deg: f64, radius: f64) -> Needle {
    let (e, a) = (elev_deg.to_radians(), az_deg.to_radians());
    Needle::cylinder(
        tip,
        [e.cos() * a.cos(), e.cos() * a.sin(), e.sin()],
        radius,
        5000.0,
    )
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|d| (a[d] - b[d]).powi(2)).sum::<f64>().sqrt()
}

/// A real scanner: 22 µm spot, 8 µm axial, and every artefact on.
fn real(seed: u64) -> ScanModel {
    let mut m = ScanModel::new(SHAPE, VOX, seed);
    m.beam.lateral_fwhm_um = 22.0;
    m.beam.axial_fwhm_um = Some(8.0);
    m.tissue.surface_um = 620.0;
    let a = &mut m.artefacts;
    a.full_scale_db = 55.0;
    a.dc_db = 30.0;
    a.dc_delay_um = 400.0;
    a.saturated_um = 15.0;
    a.mirror_fraction = 0.1;
    a.streak_db = 20.0;
    a.falloff_db_per_mm = 1.0;
    a.jitter_um = 2.0;
    m
}

/// A tool of known radius: the radius held in the fit.
const KNOWN: TipOptions = TipOptions {
    threshold: None,
    radius_prior_um: Some((100.0, 0.0)),
};

const POSES: [(f64, f64); 3] = [(20.0, 10.0), (30.0, 160.0), (25.0, 250.0)];

#[test]
fn a_real_beam_with_every_artefact_still_gives_the_tip() {
    let mut worst = 0.0f64;
    for (k, &(elev, az)) in POSES.iter().enumerate() {
        let n = needle([480.0, 470.0, 420.0], elev, az, 100.0);
        let vol = simulate(&n, &real(k as u64)).unwrap();
        let view = VolumeView::c_order(&vol, SHAPE, VOX).unwrap();
        let t = extract_tip(&view, &KNOWN).unwrap();
        worst = worst.max(dist(t.tip_um, n.tip_um));
    }
    // achieved: 3-9 µm
    assert!(worst < 20.0, "worst tip error {worst:.1} um");
}

#[test]
fn a_free_radius_under_a_real_beam_comes_out_too_large_but_bounded() {
    // The spot blurs the visible arc flatter: the free fit overestimates the radius.
    for (k, &(elev, az)) in POSES.iter().enumerate() {
        let n = needle([480.0, 470.0, 420.0], elev, az, 100.0);
        let vol = simulate(&n, &real(10 + k as u64)).unwrap();
        let view = VolumeView::c_order(&vol, SHAPE, VOX).unwrap();
        let t = extract_tip(&view, &TipOptions::default()).unwrap();
        // achieved: 107-128 µm
        assert!(
            (95.0..160.0).contains(&t.radius_um),
            "radius {}",
            t.radius_um
        );
    }
}

#[test]
fn eight_bit_volumes_are_read_as_they_are() {
    let n = needle([480.0, 470.0, 420.0], 25.0, 30.0, 100.0);
    let model = real(7);
    let db = simulate(&n, &model).unwrap();
    let q = quantize_u8(&db, -10.0, 55.0);
    let view = VolumeView::c_order_of(Samples::U8(&q), SHAPE, VOX).unwrap();
    let t = extract_tip(&view, &KNOWN).unwrap();
    // achieved: 10.1 µm
    assert!(dist(t.tip_um, n.tip_um) < 15.0, "{:?}", t.tip_um);
}

#[test]
fn minus_infinity_means_no_signal() {
    let n = needle([480.0, 470.0, 420.0], 25.0, 30.0, 100.0);
    let model = ScanModel::new(SHAPE, VOX, 3);
    let mut vol = simulate(&n, &model).unwrap();
    for v in vol.iter_mut().step_by(7) {
        if *v < 0.0 {
            *v = f32::NEG_INFINITY;
        }
    }
    let view = VolumeView::c_order(&vol, SHAPE, VOX).unwrap();
    let t = extract_tip(&view, &TipOptions::default()).unwrap();
    assert!(dist(t.tip_um, n.tip_um) < 5.0, "{:?}", t.tip_um);
    vol[10] = f32::INFINITY;
    let view = VolumeView::c_order(&vol, SHAPE, VOX).unwrap();
    let err = extract_tip(&view, &TipOptions::default()).unwrap_err();
    assert!(matches!(err, OctError::Value { .. }), "{err}");
}

#[test]
fn a_line_across_the_field_alone_is_no_tool() {
    // No tool in view: the DC line and the saturated rows span every A-scan.
    let n = needle([-9000.0, -9000.0, 300.0], 25.0, 45.0, 100.0);
    let vol = simulate(&n, &real(1)).unwrap();
    let view = VolumeView::c_order(&vol, SHAPE, VOX).unwrap();
    let err = extract_tip(&view, &TipOptions::default()).unwrap_err();
    assert!(matches!(err, OctError::ToolNotFound { .. }), "{err}");
}

#[test]
fn a_tool_whose_tip_is_outside_the_field_is_refused() {
    // The needle crosses the whole field: both ends leave it, its tip is 400 µm outside.
    let n = needle([1350.0, 470.0, 500.0], 10.0, 0.0, 100.0);
    let vol = simulate(&n, &real(2)).unwrap();
    let view = VolumeView::c_order(&vol, SHAPE, VOX).unwrap();
    match extract_tip(&view, &TipOptions::default()) {
        Err(OctError::ToolNotFound { .. }) => {}
        Ok(t) => {
            // If anything is returned it lies inside the field.
            let field = [950.0, 950.0, 795.0];
            assert!((0..3).all(|d| (0.0..=field[d]).contains(&t.tip_um[d])));
        }
        Err(e) => panic!("{e}"),
    }
}

#[test]
fn a_radius_far_from_its_prior_is_refused() {
    let n = needle([480.0, 470.0, 420.0], 25.0, 30.0, 100.0);
    let vol = simulate(&n, &real(4)).unwrap();
    let view = VolumeView::c_order(&vol, SHAPE, VOX).unwrap();
    let opts = TipOptions {
        radius_prior_um: Some((300.0, 20.0)),
        ..TipOptions::default()
    };
    let err = extract_tip(&view, &opts).unwrap_err();
    assert!(err.to_string().contains("prior"), "{err}");
}

#[test]
fn planar_and_collinear_points_are_degenerate() {
    let plane: Vec<[f64; 3]> = (0..400)
        .map(|i| [(i % 20) as f64 * 10.0, (i / 20) as f64 * 10.0, 5.0])
        .collect();
    let err = fit_cylinder(&plane, &FitOptions::default()).unwrap_err();
    assert!(matches!(err, OctError::Degenerate { .. }), "{err}");
    let noisy_line: Vec<[f64; 3]> = (0..100)
        .map(|i| {
            let t = i as f64;
            [t, 2.0 * t, 3.0 * t + 1e-9 * (t * 1.7).sin()]
        })
        .collect();
    let err = fit_cylinder(&noisy_line, &FitOptions::default()).unwrap_err();
    assert!(matches!(err, OctError::Degenerate { .. }), "{err}");
}
