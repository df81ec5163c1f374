use super::*;

#[test]
fn a_full_scale_below_the_window_bottom_is_refused() {
    // the 8-bit window needs its top above its bottom, not only distinct from it
    let a = Artefacts {
        full_scale_db: 40.0,
        window_low_db: 50.0,
        ..Artefacts::default()
    };
    let e = a.check().unwrap_err();
    assert!(e.contains("window_low_db"), "{e}");
}

#[test]
fn a_seed_pins_the_motion_so_volumes_reproduce_across_releases() {
    // Reference values from an independent Python implementation of the documented process:
    // B-scan j draws (dx, dy) from word 2j and dz from word 2j + 1 of the jitter stream
    // (Box-Muller on each word's two 32-bit halves), then x_j = rho x_{j-1} + sqrt(1 - rho^2) g_j.
    let a = Artefacts {
        jitter_um: 3.0,
        lateral_jitter_um: 2.0,
        jitter_correlation: 0.6,
        ..Artefacts::default()
    };
    let want = [
        [-2.103838673729639, -0.312637165030347, 0.9735792236207134],
        [-1.9549482800880296, -0.8968970284246822, 2.9330974572206374],
        [-1.3657691209267728, 0.9914867440961906, 4.211490983776001],
    ];
    let got = a.motion(7, 3);
    assert_eq!(got.len(), 3);
    for (g, w) in got.iter().zip(want) {
        for d in 0..3 {
            // the two implementations agree to an ulp or so of the math library
            assert!((g[d] - w[d]).abs() < 1e-12, "{got:?}");
        }
    }
}

#[test]
fn the_three_axes_of_the_motion_are_drawn_independently() {
    // Each axis must take its own draws: no axis may follow another, at any small lag.
    let a = Artefacts {
        jitter_um: 1.0,
        lateral_jitter_um: 1.0,
        jitter_correlation: 0.8,
        ..Artefacts::default()
    };
    let m = a.motion(11, 4000);
    let n = m.len();
    let axis = |d: usize| -> Vec<f64> {
        let x: Vec<f64> = m.iter().map(|v| v[d]).collect();
        let mean = x.iter().sum::<f64>() / n as f64;
        let sd = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
        x.iter().map(|v| (v - mean) / sd).collect()
    };
    let z = [axis(0), axis(1), axis(2)];
    let mut worst = 0.0f64;
    for (p, q) in [(0, 1), (0, 2), (1, 2)] {
        for lag in -3i64..=3 {
            let (x, y) = (&z[p], &z[q]);
            let pairs = (0..n as i64)
                .filter_map(|j| {
                    let k = j + lag;
                    (0..n as i64)
                        .contains(&k)
                        .then(|| x[j as usize] * y[k as usize])
                })
                .collect::<Vec<_>>();
            let c = pairs.iter().sum::<f64>() / pairs.len() as f64;
            worst = worst.max(c.abs());
        }
    }
    // 4000 draws of correlation 0.8 (about 450 independent): chance cross-correlations of a
    // few 0.01; a shared draw would give 0.5 or more. achieved 0.082
    assert!(worst < 0.15, "largest cross-correlation {worst}");
}
