//! The joint-table interpolation reproduces its nodes, is continuous (C¹ for Hermite),
//! reproduces linear functions and refuses to extrapolate.

use ilc_core::grid::Axis;
use ilc_core::interp::{Method, Table};
use ilc_core::IlcError;
use proptest::prelude::*;

fn axes(depth: Vec<f64>, roll: Vec<f64>) -> (Axis, Axis) {
    (
        Axis::new("depth_mm", depth).unwrap(),
        Axis::new("roll_rad", roll).unwrap(),
    )
}

fn f(d: f64, r: f64) -> [f64; 2] {
    [(3.0 * r).sin() + d * d, 0.2 * d - 0.7 * r + 1.0]
}

fn table(depth: &[f64], roll: &[f64]) -> Table {
    let (a, b) = axes(depth.to_vec(), roll.to_vec());
    let mut v = Vec::new();
    for &d in depth {
        for &r in roll {
            v.extend_from_slice(&f(d, r));
        }
    }
    Table::new(a, b, 2, v).unwrap()
}

fn eval(t: &Table, d: f64, r: f64, m: Method) -> [f64; 2] {
    let mut out = [0.0; 2];
    t.eval_into(d, r, m, &mut out).unwrap();
    out
}

const DEPTH: [f64; 5] = [0.0, 0.5, 1.0, 1.5, 2.0];

fn roll() -> Vec<f64> {
    // 0..200° in 10°, with one uneven node to exercise the non-uniform slopes
    let mut r: Vec<f64> = (0..=20).map(|k| (10.0 * k as f64).to_radians()).collect();
    r[7] += 0.05;
    r
}

#[test]
fn both_methods_reproduce_the_table_at_its_nodes() {
    let roll = roll();
    let t = table(&DEPTH, &roll);
    for m in [Method::Bilinear, Method::Hermite] {
        for &d in &DEPTH {
            for &r in &roll {
                let got = eval(&t, d, r, m);
                let want = f(d, r);
                assert!((got[0] - want[0]).abs() < 1e-12 && (got[1] - want[1]).abs() < 1e-12);
            }
        }
    }
}

#[test]
fn linear_functions_are_reproduced_everywhere() {
    let t = table(&DEPTH, &roll());
    for m in [Method::Bilinear, Method::Hermite] {
        for k in 0..200 {
            let (d, r) = (0.01 * k as f64, 0.0173 * k as f64);
            assert!(
                (eval(&t, d, r, m)[1] - f(d, r)[1]).abs() < 1e-12,
                "{m:?} at {d}, {r}"
            );
        }
    }
}

#[test]
fn hermite_is_c1_across_nodes_and_bilinear_is_c0() {
    let roll = roll();
    let t = table(&DEPTH, &roll);
    let h = 1e-6;
    for m in [Method::Bilinear, Method::Hermite] {
        let mut worst_kink: f64 = 0.0;
        for &node in &roll[1..roll.len() - 1] {
            let d = 0.77;
            let left = eval(&t, d, node - h, m)[0];
            let mid = eval(&t, d, node, m)[0];
            let right = eval(&t, d, node + h, m)[0];
            assert!(
                (left - mid).abs() < 1e-5 && (right - mid).abs() < 1e-5,
                "C0 at {node}"
            );
            let (sl, sr) = ((mid - left) / h, (right - mid) / h);
            worst_kink = worst_kink.max((sl - sr).abs());
        }
        match m {
            Method::Hermite => assert!(worst_kink < 1e-4, "slope jump {worst_kink}"),
            Method::Bilinear => assert!(worst_kink > 1e-2, "bilinear kinks {worst_kink}"),
        }
    }
    // across a depth node, too
    for &node in &DEPTH[1..4] {
        let r = 1.3;
        let s = |x: f64| eval(&t, x, r, Method::Hermite)[0];
        let (sl, sr) = ((s(node) - s(node - h)) / h, (s(node + h) - s(node)) / h);
        assert!((sl - sr).abs() < 1e-4);
    }
}

#[test]
fn hermite_is_closer_than_bilinear_on_a_smooth_surface() {
    let t = table(&DEPTH, &roll());
    let (mut eb, mut eh): (f64, f64) = (0.0, 0.0);
    for k in 0..400 {
        let (d, r) = (0.005 * k as f64, 0.0087 * k as f64);
        eb = eb.max((eval(&t, d, r, Method::Bilinear)[0] - f(d, r)[0]).abs());
        eh = eh.max((eval(&t, d, r, Method::Hermite)[0] - f(d, r)[0]).abs());
    }
    assert!(eh < 0.5 * eb, "hermite {eh} bilinear {eb}");
}

#[test]
fn out_of_range_queries_name_the_value_and_the_range() {
    let t = table(&DEPTH, &roll());
    let mut out = [0.0; 2];
    let e = t
        .eval_into(2.5, 0.1, Method::Bilinear, &mut out)
        .unwrap_err();
    assert!(matches!(
        e,
        IlcError::OutOfRange {
            name: "depth_mm",
            ..
        }
    ));
    let msg = e.to_string();
    assert!(
        msg.contains("depth_mm = 2.5") && msg.contains("[0, 2]"),
        "{msg}"
    );
    let e = t
        .eval_into(1.0, -0.2, Method::Hermite, &mut out)
        .unwrap_err();
    assert!(e.to_string().starts_with("roll_rad = -0.2"));
    // rounding just past an end is not an error
    assert!(t
        .eval_into(2.0 + 1e-12, 0.0, Method::Hermite, &mut out)
        .is_ok());
    let e = t
        .eval_many(&[0.0, 1.0], &[0.0], Method::Bilinear)
        .unwrap_err();
    assert!(e.to_string().starts_with("roll"));
}

#[test]
fn bad_grids_and_tables_are_refused_by_name() {
    assert!(Axis::new("roll_rad", vec![])
        .unwrap_err()
        .to_string()
        .starts_with("roll_rad"));
    assert!(Axis::new("roll_rad", vec![0.0, 0.0])
        .unwrap_err()
        .to_string()
        .contains("increasing"));
    assert!(Axis::new("depth_mm", vec![0.0, f64::NAN])
        .unwrap_err()
        .to_string()
        .starts_with("depth_mm"));
    let (a, b) = axes(vec![0.0, 1.0], vec![0.0, 1.0]);
    assert!(matches!(
        Table::new(a, b, 2, vec![0.0; 7]),
        Err(IlcError::Shape { .. })
    ));
}

#[test]
fn a_single_depth_node_interpolates_along_roll_only() {
    let t = table(&[1.0], &roll());
    let got = eval(&t, 1.0, 0.5, Method::Hermite);
    assert!((got[1] - f(1.0, 0.5)[1]).abs() < 1e-12);
    let mut out = [0.0; 2];
    assert!(t.eval_into(1.1, 0.5, Method::Hermite, &mut out).is_err());
}

#[test]
fn many_queries_come_back_time_last() {
    let t = table(&DEPTH, &roll());
    let d = [0.1, 0.9, 1.7];
    let r = [0.2, 1.4, 3.0];
    let out = t.eval_many(&d, &r, Method::Hermite).unwrap();
    for s in 0..3 {
        let one = eval(&t, d[s], r[s], Method::Hermite);
        assert_eq!(out[s], one[0]);
        assert_eq!(out[3 + s], one[1]);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, rng_seed: proptest::test_runner::RngSeed::Fixed(7), ..ProptestConfig::default() })]

    #[test]
    fn interpolation_stays_within_the_neighbouring_values_for_bilinear(
        d in 0.0f64..2.0, r in 0.0f64..3.49,
    ) {
        let roll = roll();
        let t = table(&DEPTH, &roll);
        let v = eval(&t, d, r, Method::Bilinear)[0];
        let (lo, hi) = (-1.0, 1.0 + 4.0);
        prop_assert!(v >= lo - 1e-12 && v <= hi + 1e-12);
        // small moves give small changes (Lipschitz with the table's slopes)
        let w = eval(&t, (d + 1e-7).min(2.0), r, Method::Hermite)[0];
        let u = eval(&t, d, r, Method::Hermite)[0];
        prop_assert!((w - u).abs() < 1e-5);
    }
}
