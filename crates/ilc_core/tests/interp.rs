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

/// A cubic Hermite spline through (x, y) with the documented slopes (three-point differences
/// inside, one-sided at the ends), evaluated from its values and slopes: an independent form of
/// what `Method::Hermite` does through weights.
fn hermite_reference(x: &[f64], y: &[f64], q: f64) -> f64 {
    let n = x.len();
    if n == 1 {
        return y[0];
    }
    let slope = |j: usize| -> f64 {
        if j == 0 {
            (y[1] - y[0]) / (x[1] - x[0])
        } else if j == n - 1 {
            (y[n - 1] - y[n - 2]) / (x[n - 1] - x[n - 2])
        } else {
            let (hm, hp) = (x[j] - x[j - 1], x[j + 1] - x[j]);
            let (dm, dp) = ((y[j] - y[j - 1]) / hm, (y[j + 1] - y[j]) / hp);
            (hp * dm + hm * dp) / (hm + hp)
        }
    };
    let k = (0..n - 1).rev().find(|&k| x[k] <= q).unwrap_or(0);
    let h = x[k + 1] - x[k];
    let t = (q - x[k]) / h;
    let (t2, t3) = (t * t, t * t * t);
    (2.0 * t3 - 3.0 * t2 + 1.0) * y[k]
        + (t3 - 2.0 * t2 + t) * h * slope(k)
        + (-2.0 * t3 + 3.0 * t2) * y[k + 1]
        + (t3 - t2) * h * slope(k + 1)
}

fn bilinear_reference(x: &[f64], y: &[f64], q: f64) -> f64 {
    if x.len() == 1 {
        return y[0];
    }
    let k = (0..x.len() - 1).rev().find(|&k| x[k] <= q).unwrap_or(0);
    let t = (q - x[k]) / (x[k + 1] - x[k]);
    (1.0 - t) * y[k] + t * y[k + 1]
}

/// Arbitrary (deterministic) table values: no structure the interpolant could get right by luck.
fn scrambled(n: usize, salt: f64) -> Vec<f64> {
    (0..n)
        .map(|i| ((i as f64 + 1.0) * (12.9898 + salt)).sin() * 43.758 % 1.0)
        .collect()
}

/// The tensor product of the 1-D reference: along roll at each depth node, then along depth.
fn tensor_reference(
    depth: &[f64],
    roll: &[f64],
    values: &[f64],
    (channel, channels): (usize, usize),
    d: f64,
    r: f64,
    m: Method,
) -> f64 {
    let one = |x: &[f64], y: &[f64], q: f64| match m {
        Method::Bilinear => bilinear_reference(x, y, q),
        Method::Hermite => hermite_reference(x, y, q),
    };
    let along_roll: Vec<f64> = (0..depth.len())
        .map(|i| {
            let row: Vec<f64> = (0..roll.len())
                .map(|j| values[(i * roll.len() + j) * channels + channel])
                .collect();
            one(roll, &row, r)
        })
        .collect();
    one(depth, &along_roll, d)
}

#[test]
fn both_methods_match_the_tensor_product_of_their_one_dimensional_splines() {
    // non-uniform axes of 1, 2, 3 and 6 nodes: every branch of the slopes (ends, interior, a
    // single node) and every interval
    let depths: [&[f64]; 4] = [&[0.7], &[0.0, 0.8], &[0.0, 0.5, 1.25], &DEPTH];
    let rolls: [&[f64]; 3] = [
        &[0.0, 0.4],
        &[-0.3, 0.1, 0.2, 0.9],
        &[0.0, 0.2, 0.5, 0.6, 1.1, 2.0],
    ];
    let channels = 2;
    let mut worst: f64 = 0.0;
    for (a, depth) in depths.iter().enumerate() {
        for (b, roll) in rolls.iter().enumerate() {
            let values = scrambled(depth.len() * roll.len() * channels, (3 * a + b) as f64);
            let (da, ra) = axes(depth.to_vec(), roll.to_vec());
            let t = Table::new(da, ra, channels, values.clone()).unwrap();
            assert_eq!(t.channels(), channels);
            let (d0, d1) = (depth[0], depth[depth.len() - 1]);
            let (r0, r1) = (roll[0], roll[roll.len() - 1]);
            for s in 0..=23 {
                for u in 0..=29 {
                    let d = d0 + (d1 - d0) * s as f64 / 23.0;
                    let r = r0 + (r1 - r0) * u as f64 / 29.0;
                    for m in [Method::Bilinear, Method::Hermite] {
                        let got = eval(&t, d, r, m);
                        for (c, g) in got.iter().enumerate() {
                            let want =
                                tensor_reference(depth, roll, &values, (c, channels), d, r, m);
                            worst = worst.max((g - want).abs());
                        }
                    }
                }
            }
        }
    }
    // achieved 8.9e-16 (rounding): both interpolants are exactly the documented splines
    assert!(worst < 3e-15, "worst difference {worst}");
}

#[test]
fn hermite_reproduces_a_quadratic_between_interior_nodes() {
    // three-point slopes are exact for quadratics, so an interval between two interior nodes
    // reproduces one exactly, even on an uneven grid
    let x = [0.0, 0.3, 0.5, 1.2, 1.4, 2.0];
    let q = |v: f64| 2.0 * v * v - 3.0 * v + 0.5;
    let (da, ra) = axes(vec![0.0], x.to_vec());
    let t = Table::new(da, ra, 1, x.iter().map(|&v| q(v)).collect()).unwrap();
    let mut worst: f64 = 0.0;
    for s in 0..=40 {
        let v = 0.3 + (1.4 - 0.3) * s as f64 / 40.0;
        let mut out = [0.0];
        t.eval_into(0.0, v, Method::Hermite, &mut out).unwrap();
        worst = worst.max((out[0] - q(v)).abs());
    }
    // achieved 7.5e-16
    assert!(worst < 3e-15, "quadratic error {worst}");
}

#[test]
fn a_table_reports_its_channels_and_checks_the_output_length() {
    let (a, b) = axes(vec![0.0, 1.0], vec![0.0, 1.0]);
    let t = Table::new(a, b, 3, vec![1.0; 12]).unwrap();
    assert_eq!(t.channels(), 3);
    let mut short = [0.0; 2];
    let e = t
        .eval_into(0.5, 0.5, Method::Bilinear, &mut short)
        .unwrap_err();
    assert!(matches!(e, IlcError::Shape { name: "out", .. }), "{e}");
    let (a, b) = axes(vec![0.0, 1.0], vec![0.0, 1.0]);
    let e = Table::new(a, b, 0, vec![]).unwrap_err();
    assert!(matches!(e, IlcError::Value { name: "table", .. }), "{e}");
    let (a, b) = axes(vec![0.0, 1.0], vec![0.0, 1.0]);
    let e = Table::new(a, b, 1, vec![0.0, 1.0, f64::INFINITY, 2.0]).unwrap_err();
    assert!(matches!(e, IlcError::Value { name: "table", .. }), "{e}");
    let e = t
        .eval_many(&[0.5, 0.5], &[0.5], Method::Hermite)
        .unwrap_err();
    assert!(matches!(e, IlcError::Shape { name: "roll", .. }), "{e}");
    let e = t
        .eval_many(&[0.5, 1.5], &[0.5, 0.5], Method::Hermite)
        .unwrap_err();
    assert!(
        matches!(
            e,
            IlcError::OutOfRange {
                name: "depth_mm",
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn an_axis_reports_its_nodes_name_and_range() {
    let a = Axis::new("depth_mm", vec![1.0, 2.0, 3.5, 5.0]).unwrap();
    assert_eq!(a.nodes(), &[1.0, 2.0, 3.5, 5.0]);
    assert_eq!(a.len(), 4);
    assert!(!a.is_empty());
    assert_eq!(a.name(), "depth_mm");
    assert_eq!(a.range(), (1.0, 5.0));
    let one = Axis::new("roll_rad", vec![-0.25]).unwrap();
    assert_eq!(
        (one.len(), one.is_empty(), one.range()),
        (1, false, (-0.25, -0.25))
    );
}

#[test]
fn locate_finds_the_interval_and_its_local_coordinate() {
    let a = Axis::new("depth_mm", vec![1.0, 2.0, 3.5, 5.0]).unwrap();
    let cases = [
        (1.0, 0, 0.0),
        (1.25, 0, 0.25),
        (2.0, 1, 0.0),
        (2.3, 1, 0.2),
        (3.5, 2, 0.0),
        (4.625, 2, 0.75),
        (5.0, 2, 1.0),
    ];
    for (x, k, t) in cases {
        let (gk, gt) = a.locate(x).unwrap();
        assert_eq!(gk, k, "interval of {x}");
        assert!((gt - t).abs() < 1e-15, "t of {x}: {gt}");
    }
    let one = Axis::new("roll_rad", vec![-0.25]).unwrap();
    assert_eq!(one.locate(-0.25).unwrap(), (0, 0.0));
    assert!(matches!(one.locate(-0.2), Err(IlcError::OutOfRange { .. })));
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let e = a.locate(bad).unwrap_err();
        assert!(
            matches!(
                e,
                IlcError::Value {
                    name: "depth_mm",
                    ..
                }
            ),
            "{e}"
        );
    }
}

#[test]
fn locate_clamps_within_a_billionth_of_the_span_and_refuses_beyond() {
    // span 4 mm: the slack is 4e-9 mm, inclusive
    let a = Axis::new("depth_mm", vec![1.0, 2.0, 3.5, 5.0]).unwrap();
    let slack = 1e-9 * 4.0;
    assert_eq!(a.locate(5.0 + slack).unwrap(), (2, 1.0));
    assert_eq!(a.locate(1.0 - slack).unwrap(), (0, 0.0));
    assert_eq!(a.locate(5.0 + 3.5e-9).unwrap(), (2, 1.0));
    assert_eq!(a.locate(1.0 - 3.5e-9).unwrap(), (0, 0.0));
    for x in [5.0 + 4.5e-9, 1.0 - 4.5e-9, 7.0, -1.0] {
        match a.locate(x) {
            Err(IlcError::OutOfRange {
                name,
                value,
                lo,
                hi,
                ..
            }) => assert_eq!((name, value, lo, hi), ("depth_mm", x, 1.0, 5.0)),
            other => panic!("{x}: expected out of range, got {other:?}"),
        }
    }
    // a span under 1 keeps a slack of 1e-9 (not 1e-9 of the span)
    let b = Axis::new("roll_rad", vec![0.0, 0.25]).unwrap();
    assert_eq!(b.locate(0.25 + 0.9e-9).unwrap(), (0, 1.0));
    assert!(b.locate(0.25 + 1.1e-9).is_err());
    assert!(b.locate(-1.1e-9).is_err());
}

#[test]
fn bad_axes_name_the_axis_and_the_fault() {
    let e = Axis::new("depth_mm", vec![]).unwrap_err();
    assert!(
        matches!(
            e,
            IlcError::Value {
                name: "depth_mm",
                ..
            }
        ),
        "{e}"
    );
    for bad in [f64::NAN, f64::INFINITY] {
        let e = Axis::new("depth_mm", vec![0.0, bad]).unwrap_err();
        assert!(e.to_string().contains("finite"), "{e}");
    }
    let e = Axis::new("roll_rad", vec![0.0, 1.0, 1.0]).unwrap_err();
    assert!(
        matches!(
            e,
            IlcError::Value {
                name: "roll_rad",
                ..
            }
        ),
        "{e}"
    );
    assert!(Axis::new("roll_rad", vec![0.0, 1.0, 0.5]).is_err());
}
