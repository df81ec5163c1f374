//! Tip + position Jacobian of the IRISS chain: one pose, a serial batch (below the rayon
//! threshold) and a parallel batch of 10^4 poses. `cargo bench -p ilc_core --bench kinematics`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use ilc_core::{Chain, IrissErrors, JacobianMethod, Step, IRISS_HOME, IRISS_TIP_DISTANCE_MM};

fn poses(m: usize) -> Vec<f64> {
    // Deterministic spread around home (no RNG dependency).
    (0..m)
        .flat_map(|k| {
            let t = k as f64 * 0.618_033_988_75;
            IRISS_HOME
                .iter()
                .enumerate()
                .map(move |(i, h)| h + 0.5 * ((t * (i + 1) as f64).fract() - 0.5))
                .collect::<Vec<_>>()
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let robot =
        Chain::iriss_true(IRISS_TIP_DISTANCE_MM, &IrissErrors::DEFAULT).expect("valid IRISS");
    let analytic = JacobianMethod::Analytic;
    let mut g = c.benchmark_group("iriss_tip_jacobian");
    g.throughput(Throughput::Elements(1));
    g.bench_function("single_pose_analytic", |b| {
        b.iter(|| robot.tip_jacobian(black_box(&IRISS_HOME), &analytic))
    });
    let central = JacobianMethod::Central(Step::Auto);
    g.bench_function("single_pose_central", |b| {
        b.iter(|| robot.tip_jacobian(black_box(&IRISS_HOME), &central))
    });
    for m in [1_000usize, 10_000] {
        let q = poses(m);
        let mut tips = vec![0.0; 3 * m];
        let mut jac = vec![0.0; 12 * m];
        g.throughput(Throughput::Elements(m as u64));
        g.bench_function(format!("batch_{m}_analytic"), |b| {
            b.iter(|| {
                robot.tips_jacobians_into(black_box(&q), &analytic, Some(&mut tips), &mut jac)
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
