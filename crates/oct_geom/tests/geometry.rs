//! Properties of PCA, the cylinder fit and the registration over random inputs.

use nalgebra::{Matrix3, Rotation3, Vector3};
use oct_geom::{fit_cylinder, pca, register, register_oct_to_robot, FitOptions};
use proptest::prelude::*;

/// Points on a partial arc of a cylinder: `arc_deg` of its circumference, Gaussian noise of
/// `noise` (relative to the radius) and a share of uniform outliers, from a seeded stream.
fn arc_cloud(
    n: usize,
    radius: f64,
    length: f64,
    arc_deg: f64,
    noise: f64,
    outliers: f64,
    seed: u64,
) -> Vec<[f64; 3]> {
    let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut uni = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let gauss = move |u: &mut dyn FnMut() -> f64| {
        let (a, b) = (u().max(1e-300), u());
        (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    };
    (0..n)
        .map(|_| {
            if uni() < outliers {
                [
                    radius * (4.0 * uni() - 2.0),
                    radius * (4.0 * uni() - 2.0),
                    length * (uni() - 0.5),
                ]
            } else {
                let phi = (arc_deg * (uni() - 0.5)).to_radians();
                let r = radius * (1.0 + noise * gauss(&mut uni));
                [r * phi.sin(), r * phi.cos(), length * (uni() - 0.5)]
            }
        })
        .collect()
}

fn rotation(ax: f64, ay: f64, az: f64) -> Matrix3<f64> {
    Rotation3::from_euler_angles(ax, ay, az).into_inner()
}

fn moved(points: &[[f64; 3]], r: &Matrix3<f64>, t: &Vector3<f64>) -> Vec<[f64; 3]> {
    points
        .iter()
        .map(|p| (r * Vector3::from(*p) + t).into())
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, rng_seed: proptest::test_runner::RngSeed::Fixed(7), ..ProptestConfig::default() })]

    #[test]
    fn pca_recomposes_the_sample_covariance(seed in 0u64..1000, sx in 0.1f64..10.0, sy in 0.1f64..10.0) {
        let pts: Vec<[f64; 3]> = arc_cloud(200, 1.0, 5.0, 360.0, 0.1, 0.0, seed)
            .iter().map(|p| [p[0] * sx, p[1] * sy, p[2] + 0.3 * p[0]]).collect();
        let p = pca(&pts).unwrap();
        let n = pts.len() as f64;
        let mut cov = Matrix3::zeros();
        for q in &pts {
            let d = Vector3::from(*q) - p.mean;
            cov += d * d.transpose() / (n - 1.0);
        }
        let re = p.axes.transpose() * Matrix3::from_diagonal(&p.variances) * p.axes;
        prop_assert!((re - cov).norm() <= 1e-9 * cov.norm());
        prop_assert!((p.axes * p.axes.transpose() - Matrix3::identity()).norm() < 1e-9);
        prop_assert!((p.axes.determinant() - 1.0).abs() < 1e-9);
        prop_assert!(p.variances[0] >= p.variances[1] && p.variances[1] >= p.variances[2]);
    }

    #[test]
    fn a_rigid_motion_of_the_cloud_moves_the_cylinder_the_same_way(
        seed in 0u64..1000, ax in -3.0f64..3.0, ay in -1.5f64..1.5, az in -3.0f64..3.0,
        tx in -500.0f64..500.0, ty in -500.0f64..500.0, tz in -500.0f64..500.0, arc in 100.0f64..180.0,
    ) {
        let cloud = arc_cloud(800, 100.0, 600.0, arc, 0.01, 0.05, seed);
        let (r, t) = (rotation(ax, ay, az), Vector3::new(tx, ty, tz));
        let a = fit_cylinder(&cloud, &FitOptions::default()).unwrap();
        let b = fit_cylinder(&moved(&cloud, &r, &t), &FitOptions::default()).unwrap();
        let axis_a = r * a.axis;
        prop_assert!(axis_a.dot(&b.axis).abs() > (0.01f64).to_radians().cos());
        // The moved axis line passes through the moved point.
        let d = r * a.point + t - b.point;
        prop_assert!((d - b.axis * d.dot(&b.axis)).norm() < 0.05);
        prop_assert!((a.radius - b.radius).abs() < 0.05);
        prop_assert_eq!(a.inliers.iter().filter(|&&x| x).count(), b.inliers.iter().filter(|&&x| x).count());
    }

    #[test]
    fn the_fit_recovers_a_partial_arc_with_outliers(seed in 0u64..1000, arc in 100.0f64..180.0, radius in 60.0f64..250.0) {
        let cloud = arc_cloud(3000, radius, 8.0 * radius, arc, 0.02, 0.10, seed);
        let c = fit_cylinder(&cloud, &FitOptions::default()).unwrap();
        prop_assert!(c.axis.z.abs() > (0.3f64).to_radians().cos(), "axis {:?}", c.axis);
        prop_assert!((c.radius / radius - 1.0).abs() < 0.015, "radius {} vs {}", c.radius, radius);
    }

    #[test]
    fn register_recovers_a_known_transform(seed in 0u64..1000, ax in -3.0f64..3.0, ay in -1.5f64..1.5, az in -3.0f64..3.0) {
        let src = arc_cloud(50, 10.0, 30.0, 360.0, 0.2, 0.0, seed);
        let (r, t) = (rotation(ax, ay, az), Vector3::new(1.0, -2.0, 3.0));
        let reg = register(&src, &moved(&src, &r, &t)).unwrap();
        prop_assert!((reg.rotation - r).norm() < 1e-9);
        prop_assert!((reg.translation - t).norm() < 1e-8);
        prop_assert!(reg.rms < 1e-8);
    }
}

#[test]
fn register_never_returns_a_reflection() {
    let src = arc_cloud(40, 10.0, 30.0, 360.0, 0.2, 0.0, 3);
    let mirrored: Vec<[f64; 3]> = src.iter().map(|p| [-p[0], p[1], p[2]]).collect();
    let reg = register(&src, &mirrored).unwrap();
    assert!((reg.rotation.determinant() - 1.0).abs() < 1e-12);
    assert!(
        reg.rms > 1.0,
        "a mirror cannot be matched by a rotation: rms {}",
        reg.rms
    );
}

#[test]
fn oct_to_robot_maps_micrometres_to_millimetres() {
    let um = arc_cloud(20, 500.0, 2000.0, 360.0, 0.1, 0.0, 5);
    let r = rotation(0.3, -0.2, 1.1);
    let t = Vector3::new(10.0, -5.0, 2.0);
    let mm: Vec<[f64; 3]> = um
        .iter()
        .map(|p| (r * (Vector3::from(*p) * 1e-3) + t).into())
        .collect();
    let reg = register_oct_to_robot(&um, &mm).unwrap();
    assert!((reg.rotation - r).norm() < 1e-9 && (reg.translation - t).norm() < 1e-9);
}

#[test]
fn degenerate_inputs_are_errors_not_panics() {
    assert!(pca(&[]).is_err());
    assert!(pca(&[[0.0, f64::NAN, 0.0], [1.0, 1.0, 1.0]]).is_err());
    let line: Vec<[f64; 3]> = (0..10).map(|i| [i as f64, 0.0, 0.0]).collect();
    assert!(register(&line, &line).is_err());
    assert!(register(&line[..3], &line[..4]).is_err());
    assert!(fit_cylinder(&line[..4], &FitOptions::default()).is_err());
    let same = vec![[1.0, 2.0, 3.0]; 20];
    assert!(fit_cylinder(&same, &FitOptions::default()).is_err());
}

/// A shape whose voxel count overflows usize is refused by name, not wrapped or panicked on.
#[test]
fn a_shape_whose_voxel_count_overflows_is_refused() {
    let needle = oct_geom::Needle {
        tip_um: [100.0, 100.0, 100.0],
        axis: [0.0, 0.0, 1.0],
        radius_um: 50.0,
        bevel_deg: 90.0,
        bevel_roll_deg: 0.0,
        shaft_length_um: 500.0,
        shaft_radius_um: 0.0,
        free_length_um: 500.0,
    };
    for shape in [
        [1usize << 32, 1 << 32, 1],
        [usize::MAX, 2, 1],
        [1 << 31, 2, 1],
    ] {
        let model = oct_geom::ScanModel::new(shape, [8.0, 8.0, 4.0], 0);
        let err = oct_geom::simulate(&needle, &model).unwrap_err();
        assert!(err.to_string().contains("shape"), "{err}");
    }
}
