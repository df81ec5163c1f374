//! The extracted tip against the forward model's truth, and bad volumes.

use oct_geom::{extract_tip, simulate, Needle, OctError, ScanModel, TipOptions, VolumeView};

fn needle(tip: [f64; 3], elev_deg: f64, az_deg: f64, radius: f64) -> Needle {
    let (e, a) = (elev_deg.to_radians(), az_deg.to_radians());
    Needle {
        tip_um: tip,
        axis: [e.cos() * a.cos(), e.cos() * a.sin(), e.sin()],
        radius_um: radius,
        bevel_deg: 90.0,
        bevel_roll_deg: 0.0,
        shaft_length_um: 5000.0,
        shaft_radius_um: 0.0,
        free_length_um: 5000.0,
    }
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|d| (a[d] - b[d]).powi(2)).sum::<f64>().sqrt()
}

#[test]
fn extracted_tip_matches_the_rendered_truth() {
    let shape = [96, 96, 256];
    let vox = [8.0, 8.0, 4.0];
    // (elevation °, azimuth °, radius µm, tip tolerance µm): the tolerance is 3x the tip error
    // achieved on the case (1.17, 0.36, 0.14 µm); the axes agree to 0.0007-0.0015°, the radii
    // to 1-3.4e-5
    for (k, &(elev, az, r, tol)) in [
        (15.0, 20.0, 60.0, 3.5),
        (30.0, 135.0, 150.0, 1.1),
        (40.0, 260.0, 250.0, 0.45),
    ]
    .iter()
    .enumerate()
    {
        let n = needle([380.0, 400.0, 500.0], elev, az, r);
        let mut model = ScanModel::new(shape, vox, k as u64);
        model.tissue.surface_um = 620.0;
        let vol = simulate(&n, &model).unwrap();
        let view = VolumeView::c_order(&vol, shape, vox).unwrap();
        let t = extract_tip(&view, &TipOptions::default()).unwrap();
        assert!(
            dist(t.tip_um, n.tip_um) < tol,
            "tip {:?} vs {:?}",
            t.tip_um,
            n.tip_um
        );
        let cos = (0..3).map(|d| t.axis[d] * n.axis[d]).sum::<f64>();
        assert!(
            cos > (0.005f64).to_radians().cos(),
            "axis {:?} vs {:?}",
            t.axis,
            n.axis
        );
        assert!(
            (t.radius_um / r - 1.0).abs() < 1e-4,
            "radius {} vs {r}",
            t.radius_um
        );
        // the share of the tool's points on the cylinder (achieved 0.955-0.970 of them)
        assert!(
            (0.85..=1.0).contains(&t.inlier_fraction) && t.shaft_at_boundary,
            "inlier fraction {}",
            t.inlier_fraction
        );
    }
}

#[test]
fn a_radius_prior_at_the_true_radius_keeps_the_tip_on_the_truth() {
    // The third case above (0.14 um free); with the radius held at the truth, or known to
    // 5 um, the centre line sits the prior's radius beneath the visible surface and the tip
    // stays as close (achieved: 0.141 um held, 0.141 um known to 5 um; a
    // centre line 1 um off would show)
    let (shape, vox) = ([96, 96, 256], [8.0, 8.0, 4.0]);
    let n = needle([380.0, 400.0, 500.0], 40.0, 260.0, 250.0);
    let mut model = ScanModel::new(shape, vox, 2);
    model.tissue.surface_um = 620.0;
    let vol = simulate(&n, &model).unwrap();
    let view = VolumeView::c_order(&vol, shape, vox).unwrap();
    for (sigma, tol) in [(0.0, 0.45), (5.0, 0.45)] {
        let opts = TipOptions {
            threshold: None,
            radius_prior_um: Some((250.0, sigma)),
        };
        let t = extract_tip(&view, &opts).unwrap();
        let err = dist(t.tip_um, n.tip_um);
        assert!(err < tol, "prior sigma {sigma}: tip off by {err:.3} um");
    }
}

#[test]
fn the_same_seed_gives_the_same_bits_and_another_seed_does_not() {
    let n = needle([200.0, 200.0, 300.0], 25.0, 45.0, 100.0);
    let a = simulate(&n, &ScanModel::new([32, 32, 128], [8.0, 8.0, 4.0], 5)).unwrap();
    let b = simulate(&n, &ScanModel::new([32, 32, 128], [8.0, 8.0, 4.0], 5)).unwrap();
    let c = simulate(&n, &ScanModel::new([32, 32, 128], [8.0, 8.0, 4.0], 6)).unwrap();
    assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
    assert!(a != c);
}

#[test]
fn memory_order_does_not_change_the_tip() {
    let shape = [64, 64, 200];
    let vox = [8.0, 8.0, 4.0];
    let n = needle([300.0, 260.0, 400.0], 25.0, 30.0, 100.0);
    let vol = simulate(&n, &ScanModel::new(shape, vox, 2)).unwrap();
    // The same samples stored x fastest (Fortran order of (x, y, z)).
    let [nx, ny, nz] = shape;
    let mut f = vec![0f32; vol.len()];
    for i in 0..nx {
        for j in 0..ny {
            for k in 0..nz {
                f[i + nx * (j + ny * k)] = vol[(i * ny + j) * nz + k];
            }
        }
    }
    let c = extract_tip(
        &VolumeView::c_order(&vol, shape, vox).unwrap(),
        &TipOptions::default(),
    )
    .unwrap();
    let fv = VolumeView::new(&f, shape, [1, nx, nx * ny], vox).unwrap();
    let t = extract_tip(&fv, &TipOptions::default()).unwrap();
    assert!(
        dist(c.tip_um, t.tip_um) < 0.05,
        "{:?} vs {:?}",
        c.tip_um,
        t.tip_um
    );
}

#[test]
fn noise_and_tissue_alone_are_tool_not_found() {
    let shape = [48, 48, 256];
    let vox = [8.0, 8.0, 4.0];
    // The needle far outside the field of view.
    let n = needle([-5000.0, -5000.0, 300.0], 25.0, 45.0, 100.0);
    let vol = simulate(&n, &ScanModel::new(shape, vox, 1)).unwrap();
    let err = extract_tip(
        &VolumeView::c_order(&vol, shape, vox).unwrap(),
        &TipOptions::default(),
    )
    .unwrap_err();
    assert!(matches!(err, OctError::ToolNotFound { .. }), "{err}");
    let flat = vec![3.0f32; 16 * 16 * 16];
    let err = extract_tip(
        &VolumeView::c_order(&flat, [16, 16, 16], vox).unwrap(),
        &TipOptions::default(),
    )
    .unwrap_err();
    assert!(matches!(err, OctError::ToolNotFound { .. }), "{err}");
}

#[test]
fn bad_volumes_are_value_errors() {
    let vox = [8.0, 8.0, 4.0];
    let mut v = vec![0f32; 8 * 8 * 8];
    v[100] = f32::NAN;
    let err = extract_tip(
        &VolumeView::c_order(&v, [8, 8, 8], vox).unwrap(),
        &TipOptions::default(),
    )
    .unwrap_err();
    assert!(matches!(err, OctError::Value { .. }), "{err}");
    assert!(VolumeView::c_order(&v, [8, 8, 9], vox).is_err());
    assert!(VolumeView::c_order(&v, [0, 8, 8], vox).is_err());
    assert!(VolumeView::c_order(&v, [8, 8, 8], [8.0, -1.0, 4.0]).is_err());
    assert!(
        VolumeView::new(&v, [8, 8, 8], [1, 1, 64], vox).is_err(),
        "aliased axes"
    );
}
