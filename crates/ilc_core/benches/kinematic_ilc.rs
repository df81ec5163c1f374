//! Criterion benchmarks of the kinematic ILC core: one update over the paper's grid (100
//! points, inner loop on the nominal IRISS chain) and the table interpolation of a 10 s, 1 kHz
//! trajectory. `cargo bench -p ilc_core --bench kinematic_ilc`.

use criterion::{criterion_group, criterion_main, Criterion};
use ilc_core::grid::Axis;
use ilc_core::interp::{Method, Table};
use ilc_core::kinematic_ilc::{update_grid, UpdateOptions};
use ilc_core::{Chain, IrissErrors, TipModel, IRISS_HOME};
use nalgebra::{Vector3, Vector4};
use std::hint::black_box;

fn grid_points() -> Vec<Vector4<f64>> {
    let home = Vector4::from_row_slice(&IRISS_HOME);
    let mut q = Vec::new();
    for d in 0..5 {
        for r in 1..=20 {
            q.push(home + Vector4::new(0.0, 0.0, 0.5 * d as f64, (10.0 * r as f64).to_radians()));
        }
    }
    q
}

fn bench(c: &mut Criterion) {
    let nominal = Chain::iriss(20.0).unwrap();
    let truth = Chain::iriss_true(20.0, &IrissErrors::DEFAULT).unwrap();
    let q = grid_points();
    let reference = TipModel::tip(&truth, &Vector4::from_row_slice(&IRISS_HOME)).unwrap();
    let e: Vec<Vector3<f64>> = q
        .iter()
        .map(|qi| reference - TipModel::tip(&truth, qi).unwrap())
        .collect();
    let opts = UpdateOptions::default();
    c.bench_function("update_grid 100 points (central J, inner loop)", |b| {
        b.iter(|| update_grid(black_box(&nominal), &q, &e, &opts).unwrap())
    });

    let depth = Axis::new("depth_mm", vec![0.0, 0.5, 1.0, 1.5, 2.0]).unwrap();
    let roll = Axis::new(
        "roll_rad",
        (0..=20).map(|k| (10.0 * k as f64).to_radians()).collect(),
    )
    .unwrap();
    let values: Vec<f64> = (0..5 * 21 * 4).map(|i| (i as f64 * 0.37).sin()).collect();
    let table = Table::new(depth, roll, 4, values).unwrap();
    let n = 10_001;
    let ds: Vec<f64> = (0..n).map(|k| 2.0 * k as f64 / (n - 1) as f64).collect();
    let rs: Vec<f64> = (0..n)
        .map(|k| {
            let t = k as f64 / 1000.0;
            100f64.to_radians() * (1.0 - (std::f64::consts::PI * t).cos())
        })
        .collect();
    for (name, m) in [("bilinear", Method::Bilinear), ("hermite", Method::Hermite)] {
        c.bench_function(&format!("table {name} 10 s at 1 kHz"), |b| {
            b.iter(|| table.eval_many(black_box(&ds), &rs, m).unwrap())
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
