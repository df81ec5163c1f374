//! Unit tests of the tip's surface band and of the statistics' sanity check.

use super::tests::samples;
use super::*;
use crate::volume::Samples;

fn cylinder_along_x(radius: f64, scale: f64) -> Cylinder {
    Cylinder {
        point: Vector3::zeros(),
        axis: Vector3::x(),
        radius,
        rms: scale,
        scale,
        inliers: Vec::new(),
        arc_deg: 120.0,
    }
}

#[test]
fn the_surface_band_is_the_widest_of_five_scales_a_third_of_the_radius_and_two_depth_samples() {
    // 20 points on the surface (y = r) and two off it by 7 and 9 um, each along x; with
    // r = 10, scale 0.1, dz = 4 the band is 2 dz = 8 um: the first kept, the second not
    let r = 10.0;
    let mut points: Vec<[f64; 3]> = (0..20).map(|k| [k as f64, r, 0.0]).collect();
    points.push([30.0, r + 7.0, 0.0]);
    points.push([31.0, r + 9.0, 0.0]);
    let extra = vec![(false, 1.0f32); points.len()];
    let kept = |cyl: &Cylinder, dz: f64| -> Vec<f64> {
        surface_samples(&points, &extra, cyl, dz)
            .unwrap()
            .iter()
            .map(|s| s.0)
            .collect()
    };
    let t = kept(&cylinder_along_x(r, 0.1), 4.0);
    assert_eq!(t.len(), 21, "{t:?}");
    assert_eq!(t[20], 30.0);
    // the same points where 5 scales (10 um, 7.5 um) or 0.3 r (r = 32: 9.6 um; r = 25:
    // 7.5 um) set the band
    assert_eq!(kept(&cylinder_along_x(r, 2.0), 0.5).len(), 22);
    assert_eq!(kept(&cylinder_along_x(r, 1.5), 0.5).len(), 21);
    for (wide, n) in [(32.0, 22), (25.0, 21)] {
        let shifted: Vec<[f64; 3]> = points
            .iter()
            .map(|p| [p[0], p[1] - r + wide, 0.0])
            .collect();
        let s = surface_samples(&shifted, &extra, &cylinder_along_x(wide, 0.1), 0.5).unwrap();
        assert_eq!(s.len(), n, "radius {wide}");
    }
    let s = surface_samples(&points, &extra, &cylinder_along_x(r, 0.1), 4.0).unwrap();
    // sorted by position along the axis, with the depth and peak of each point
    assert!(s.windows(2).all(|w| w[0].0 <= w[1].0));
}

#[test]
fn too_few_surface_points_is_no_tool() {
    let points: Vec<[f64; 3]> = (0..MIN_POINTS - 1).map(|k| [k as f64, 10.0, 0.0]).collect();
    let extra = vec![(false, 1.0f32); points.len()];
    let e = surface_samples(&points, &extra, &cylinder_along_x(10.0, 0.1), 4.0).unwrap_err();
    assert!(matches!(e, OctError::ToolNotFound { .. }), "{e}");
}

#[test]
fn a_volume_whose_noise_spread_overflows_is_refused_as_bad_input() {
    // finite samples, 10 % at -1.6e38, 20 % at -1.5e38, the rest at 1.6e38: the floor is
    // finite, the spread read above the clipped tail (3.38 (median - q25)) overflows to +inf;
    // the statistics are not usable and the volume is refused
    let v: Vec<f32> = (0..16 * 16 * 32)
        .map(|k| match k % 10 {
            0 => -1.6e38,
            1 | 2 => -1.5e38,
            _ => 1.6e38,
        })
        .collect();
    let view = VolumeView::c_order_of(Samples::F32(&v), [16, 16, 32], [8.0, 8.0, 4.0]).unwrap();
    let stats = noise_stats(&view);
    assert!(
        stats.floor.is_finite() && !stats.spread.is_finite(),
        "{stats:?}"
    );
    let e = levels(&view, &TipOptions::default()).unwrap_err();
    assert!(matches!(e, OctError::Value { name: "volume", .. }), "{e}");
}

#[test]
fn a_blurred_edge_needs_three_slices_of_level_behind_it() {
    // The profile of tip::tests' blurred edge (30 dB up to 265, -30 dB beyond; pixel 10, the
    // far end 300, the level read from slice 4 on), cut short behind: samples from 231 give
    // slices 4..=6, three, and the edge is estimated; from 241, two, and the far end stands.
    let edge = samples(
        301,
        |_| 0.0,
        |t| if t < 265.0 { 30.0 } else { -30.0 },
        |_| false,
    );
    let profile = |from: usize| &edge[from..];
    let expect = 300.0 - 60.0 + 10.0 * (3.0 + 3.0 * 10f64.powf(-60.0 / 20.0));
    let got = tip_end(profile(231), 10.0, 6.02);
    // achieved 0 (the same sums as the long profile's)
    assert!((got - expect).abs() < 1e-9, "{got} vs {expect}");
    assert_eq!(tip_end(profile(241), 10.0, 6.02), 300.0);
}

#[test]
fn the_level_behind_a_blurred_edge_is_the_median_of_its_ten_slices() {
    // pixel 10, the far end 300: slices 0..=2 dark (-30 dB), slice m >= 3 at 27 + m dB, so the
    // ten slices behind (4..=13) hold 31..=40 dB, whose median (the 6th) is 36 dB; the edge
    // integrates slices 0..=5 against it (1 unit per dB)
    let s = samples(
        301,
        |_| 0.0,
        |t| {
            let m = ((300.0 - t) / 10.0) as usize;
            if m < 3 {
                -30.0
            } else {
                27.0 + m as f32
            }
        },
        |_| false,
    );
    let db = |p: f64| 10f64.powf((p - 36.0) / 20.0);
    let area = 3.0 * db(-30.0) + db(30.0) + db(31.0) + db(32.0);
    let expect = 300.0 - 60.0 + 10.0 * area;
    let got = tip_end(&s, 10.0, 6.02);
    // achieved 0 to rounding (the same sums)
    assert!((got - expect).abs() < 1e-9, "{got} vs {expect}");
}
