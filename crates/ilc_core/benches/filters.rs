//! ilc_update on 10^6 samples with 1000 taps (FFT correlation + second-order filtfilt), and its
//! two halves. `cargo bench -p ilc_core --bench filters`.

use criterion::{criterion_group, criterion_main, Criterion};
use ilc_core::dynamic_ilc::{ilc_update, QFilter, Rows};
use ilc_core::phase_only::phase_only_filter;
use ilc_core::zero_phase::zero_phase_lowpass;
use std::hint::black_box;

fn signals(n: usize, taps: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let u: Vec<f64> = (0..n).map(|k| (k as f64 * 1e-3).sin()).collect();
    let e: Vec<f64> = (0..n)
        .map(|k| ((k * 7919 % 1009) as f64 / 1009.0) - 0.5)
        .collect();
    let h: Vec<f64> = (0..taps)
        .map(|k| (-(k as f64) / 100.0).exp() / 100.0)
        .collect();
    (u, e, h)
}

fn bench(c: &mut Criterion) {
    let (n, taps) = (1_000_000, 1000);
    let (u, e, h) = signals(n, taps);
    let q = QFilter {
        cutoff_hz: 20.0,
        fs_hz: 1000.0,
        order: 2,
    };
    let mut g = c.benchmark_group("dynamic_ilc_1e6_samples_1000_taps");
    g.sample_size(10);
    g.bench_function("ilc_update", |b| {
        b.iter(|| {
            ilc_update(
                Rows::new("u", &u, 1, n).unwrap(),
                Rows::new("e", &e, 1, n).unwrap(),
                Rows::new("h", &h, 1, taps).unwrap(),
                1.0,
                Some(q),
            )
            .map(black_box)
        })
    });
    g.bench_function("phase_only_filter_fft", |b| {
        b.iter(|| phase_only_filter(&e, &h).map(black_box))
    });
    g.bench_function("zero_phase_lowpass", |b| {
        b.iter(|| zero_phase_lowpass(&u, 20.0, 1000.0, 2).map(black_box))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
