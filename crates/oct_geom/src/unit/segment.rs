//! Unit tests of one A-scan's candidates under a noise floor away from zero.

use super::tests::{add, parabola, run_with};
use super::*;

/// Echoes `(k0, peak)` over `base` along a 64-sample A-scan; tissue at `tissue` from 13 on.
fn ascan(base: f32, echoes: &[(f64, f32)], tissue: Option<f32>) -> Vec<f32> {
    let mut col = vec![base; 64];
    for &(k0, peak) in echoes {
        add(&mut col, k0, base + peak);
    }
    if let Some(t) = tissue {
        for v in col.iter_mut().skip(13) {
            *v = v.max(base + t);
        }
    }
    col
}

#[test]
fn the_candidates_and_their_shadows_move_with_the_noise_floor() {
    // The same two A-scans (an echo over quiet, and two over tissue 1.5 above the noise)
    // over noise at 0 and at 50: the same echoes at the same depths, the quiet level riding
    // on the floor and on the A-scan's own lift (floor + lift + spread), so the shadow is
    // found in both.
    for floor in [0.0f32, 50.0] {
        let stats = NoiseStats {
            floor,
            spread: 1.0,
            threshold: floor + 2.0,
            max: floor + 20.0,
            min: floor - 5.0,
            q25: floor,
        };
        let rows = vec![f32::NEG_INFINITY; 64];
        let run = |col: &[f32]| run_with(&stats, col, &rows, 250);
        let c = run(&ascan(floor, &[(15.6, 10.0)], None));
        let e = c[0].unwrap();
        // achieved 0 (the vertex of the parabola through three samples)
        assert!((e.z_um - 15.6 * 4.0).abs() < 1e-4, "floor {floor}: {e:?}");
        assert!(e.shadow && c[1].is_none(), "floor {floor}: {c:?}");
        // the whole A-scan lifted 3 above the noise (a streak): its quiet level is lifted too,
        // and the echo on it still casts its shadow
        let c = run(&ascan(floor + 3.0, &[(15.6, 10.0)], None));
        let e = c[0].unwrap();
        assert!((e.z_um - 15.6 * 4.0).abs() < 1e-4, "floor {floor}: {e:?}");
        assert!(e.shadow, "floor {floor}, lifted: {c:?}");
        let c = run(&ascan(floor, &[(10.0, 8.0), (30.0, 12.0)], Some(1.5)));
        let e = c[0].unwrap();
        assert!(
            !e.shadow && (e.z_um - 120.0).abs() < 1e-4,
            "floor {floor}: {c:?}"
        );
    }
}

#[test]
fn an_echo_peaking_on_the_last_sample_of_its_run_sits_at_its_vertex() {
    // the run 1..=5 of a point spread whose vertex is at 5.3 samples: the peak is the run's
    // last sample, and the parabola through it and its neighbours puts the surface at 5.3
    let z = surface_of(&parabola(9, 5.3, 10.0, 1.0), 1, 5, 4.0, [0.0, 2.0]).unwrap();
    // achieved 3.8e-7 um (f32 samples)
    assert!((z - 5.3 * 4.0).abs() < 1e-6, "{z}");
}
