//! The tool's mesh probed by rays: its closed ends, its parts and its faces.

use super::*;

/// Rays along the axis onto a flat end of a tool along x meet it square on at `x_face`, at
/// every point of a grid within 0.95 of `radius` of the centre line (y = 0, z = 300).
fn flat_end(m: &NeedleMesh, from_x: f64, dir_x: f64, x_face: f64, radius: f64, part: Part) {
    let mut probes = 0;
    for a in -10..=10 {
        for b in -10..=10 {
            let (dy, dz) = (0.095 * radius * a as f64, 0.095 * radius * b as f64);
            if dy.hypot(dz) > 0.95 * radius {
                continue;
            }
            let h = m
                .first_hit([from_x, dy, 300.0 + dz], [dir_x, 0.0, 0.0], 1e4)
                .unwrap_or_else(|| panic!("a hole in the end at ({dy}, {dz})"));
            // achieved 1.1e-13
            assert!(
                (h.t_um - (x_face - from_x).abs()).abs() < 3e-13,
                "({dy}, {dz}): {}",
                h.t_um
            );
            assert!((h.cos_incidence - 1.0).abs() < 1e-15, "({dy}, {dz})");
            assert_eq!(h.part, part, "({dy}, {dz})");
            probes += 1;
        }
    }
    assert!(probes > 300, "{probes}");
    // and right up to the wall: 1 nm inside the middle of each facet's edge
    let half = std::f64::consts::PI / SEGMENTS as f64;
    for k in 0..SEGMENTS {
        let (s, c) = ((2 * k + 1) as f64 * half).sin_cos();
        let rho = radius * half.cos() - 1e-3;
        // the end's polygon starts on the roll's reference; for these tools, on "up" (-z)
        let (dy, dz) = (rho * s, -rho * c);
        let h = m
            .first_hit([from_x, dy, 300.0 + dz], [dir_x, 0.0, 0.0], 1e4)
            .unwrap_or_else(|| panic!("a gap at the rim of the end, facet {k}"));
        assert!(
            (h.t_um - (x_face - from_x).abs()).abs() < 3e-13,
            "facet {k}: {}",
            h.t_um
        );
    }
}

#[test]
fn the_back_cap_is_a_flat_disk_closing_the_tube_across_its_whole_section() {
    // tip at x = 500, 400 µm long: the cap at x = 100, counted with the shaft
    let r = 50.0;
    let m = Needle::cylinder([500.0, 0.0, 300.0], [1.0, 0.0, 0.0], r, 400.0)
        .mesh()
        .unwrap();
    flat_end(&m, -900.0, 1.0, 100.0, r, Part::Shaft);
    // and the square tip face closes the other end
    flat_end(&m, 900.0, -1.0, 500.0, r, Part::Cannula);
}

#[test]
fn an_axis_is_taken_at_any_length_from_1e_12_and_normalised() {
    let tiny = [1e-12, 0.0, 0.0];
    assert_eq!(Vector::new(tiny[0], tiny[1], tiny[2]).length(), 1e-12);
    let m = Needle {
        axis: tiny,
        ..Needle::cylinder([500.0, 0.0, 300.0], [1.0, 0.0, 0.0], 50.0, 400.0)
    }
    .mesh()
    .unwrap();
    // the same tube as along a unit axis: the tip face at x = 500
    flat_end(&m, 900.0, -1.0, 500.0, 50.0, Part::Cannula);
}

#[test]
fn the_tube_stays_round_whatever_the_bevel_roll() {
    // behind a 45 deg bevel's face (the last 2 r = 100 µm), the cannula is the same tube for
    // every roll: seen from above, its top at 300 - sqrt(r^2 - y^2)
    let r = 50.0;
    for roll in [30.0, 45.0, 135.0, 250.0] {
        let m = Needle {
            bevel_deg: 45.0,
            bevel_roll_deg: roll,
            ..Needle::cylinder([500.0, 0.0, 300.0], [1.0, 0.0, 0.0], r, 400.0)
        }
        .mesh()
        .unwrap();
        for y in [0.0, 20.0, -35.0, 45.0] {
            let h = m
                .first_hit([300.0, y, 0.0], [0.0, 0.0, 1.0], 1e4)
                .unwrap_or_else(|| panic!("roll {roll}: no tube at y {y}"));
            let top = 300.0 - (r * r - y * y).sqrt();
            // the polygon's radius error, 7.5e-5 r, steepened towards the side (achieved
            // 1.6e-4 r at y = 45)
            assert!(
                (h.t_um - top).abs() < 5e-4 * r,
                "roll {roll}, y {y}: {} vs {top}",
                h.t_um
            );
        }
        assert!(m
            .first_hit([300.0, 50.5, 0.0], [0.0, 0.0, 1.0], 1e4)
            .is_none());
    }
}

#[test]
fn a_shafted_tool_is_closed_on_its_side_its_shoulder_and_its_back() {
    // a 50 µm cannula out 150 µm from a 120 µm shaft: the shoulder at x = 350, the back at 100
    let (r, big) = (50.0, 120.0);
    let m = Needle {
        shaft_radius_um: big,
        free_length_um: 150.0,
        ..Needle::cylinder([500.0, 0.0, 300.0], [1.0, 0.0, 0.0], r, 400.0)
    }
    .mesh()
    .unwrap();
    // the shaft's side from above: its top at 300 - sqrt(R^2 - y^2) everywhere along it
    for x in [110.0, 173.3, 226.1, 290.7, 340.0] {
        for k in -19..=19 {
            let y = 0.05 * big * k as f64;
            let h = m
                .first_hit([x, y, 0.0], [0.0, 0.0, 1.0], 1e4)
                .unwrap_or_else(|| panic!("no shaft at ({x}, {y})"));
            let top = 300.0 - (big * big - y * y).sqrt();
            // facets: achieved 1.6e-4 R
            assert!(
                (h.t_um - top).abs() < 5e-4 * big,
                "({x}, {y}): {} vs {top}",
                h.t_um
            );
            assert_eq!(h.part, Part::Shaft);
        }
    }
    // the shoulder, an annulus from the cannula out to the shaft, seen along the axis
    for i in 0..48 {
        let phi = std::f64::consts::TAU * (i as f64 + 0.3) / 48.0;
        for rho in [1.02 * r, 0.5 * (r + big), 0.98 * big] {
            let (y, z) = (rho * phi.cos(), 300.0 + rho * phi.sin());
            let h = m
                .first_hit([900.0, y, z], [-1.0, 0.0, 0.0], 1e4)
                .unwrap_or_else(|| panic!("a hole in the shoulder at ({y}, {z})"));
            // achieved 1.1e-13
            assert!((h.t_um - 550.0).abs() < 3e-13, "({y}, {z}): {}", h.t_um);
            assert_eq!(h.part, Part::Shaft);
        }
    }
    flat_end(&m, -900.0, 1.0, 100.0, big, Part::Shaft);
}
