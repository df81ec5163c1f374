//! Unit tests of the side of the tool the beam sees.

use super::*;

#[test]
fn the_visible_side_is_the_mean_direction_across_the_axis_to_the_inliers() {
    // an arc of +-60 degrees about +z on a cylinder of radius 100 along x, its points at
    // x = 100..200 (all to one side of the axis point), and one outlier below: the side is +z
    let mut points = Vec::new();
    for k in 0..=12 {
        let a = (-60.0 + 10.0 * k as f64).to_radians();
        points.push([100.0 + 8.0 * k as f64, 100.0 * a.sin(), 100.0 * a.cos()]);
    }
    points.push([150.0, 0.0, -100.0]);
    let mut inliers = vec![true; points.len()];
    inliers[13] = false;
    let cyl = Cylinder {
        point: Vector3::zeros(),
        axis: Vector3::x(),
        radius: 100.0,
        rms: 0.0,
        scale: 0.0,
        inliers,
        arc_deg: 120.0,
    };
    let up = visible_side(&points, &cyl);
    // achieved 1e-16
    assert!((up - Vector3::z()).norm() < 1e-12, "{up}");
    // no inliers: no side
    let none = Cylinder {
        inliers: vec![false; points.len()],
        ..cyl
    };
    assert_eq!(visible_side(&points, &none), Vector3::zeros());
}
