//! Unit tests of the shape check's plane test.

use super::*;

#[test]
fn points_a_plane_fits_about_as_well_as_the_cylinder_are_refused_without_a_prior() {
    // 10 x 10 points 10 um apart, alternately 1 um above and below z = 0: a plane fits them
    // to an RMS of exactly 1 um (the population RMS, n not n - 1). A shallow cylinder along x
    // (radius 1000 um, centre 1000 um below) stands for a fit of RMS `rms`.
    let pts: Vec<Vector3<f64>> = (0..100)
        .map(|k| {
            let (i, j) = (k / 10, k % 10);
            let z = if (i + j) % 2 == 0 { 1.0 } else { -1.0 };
            Vector3::new(10.0 * i as f64, 10.0 * j as f64, z)
        })
        .collect();
    let inliers = vec![true; pts.len()];
    let s = State {
        c: Vector3::new(45.0, 45.0, -1000.0),
        a: Vector3::x(),
        r: 1000.0,
    };
    // the plane's 1 um against PLANAR (1.5) times the cylinder's: refused at rms 0.67 and
    // above (1 <= 1.5 x 0.67), kept at 0.66
    for rms in [0.7, 1.0 / 1.5 + 1e-9] {
        let e = check_shape(&pts, &inliers, &s, rms, false).unwrap_err();
        assert!(e.contains("planar"), "{e}");
    }
    assert!(check_shape(&pts, &inliers, &s, 1.0 / 1.5 - 1e-6, false).is_ok());
    assert!(check_shape(&pts, &inliers, &s, 0.5, false).is_ok());
    // a radius prior pins the radius: no plane test
    assert!(check_shape(&pts, &inliers, &s, 0.7, true).is_ok());
}
