//! Criterion benchmarks of oct_geom: tip extraction beside one pass over the same memory (the
//! floor), on a clean float volume and on an 8-bit volume with every artefact; the forward
//! model, pencil and real beam (the rig's 96x96x160 scan); and the cylinder fit.

use criterion::{criterion_group, criterion_main, Criterion};
use oct_geom::artefacts::quantize_u8;
use oct_geom::{
    extract_tip, fit_cylinder, simulate, FitOptions, Needle, Samples, ScanModel, TipOptions,
    VolumeView,
};
use rayon::prelude::*;
use std::hint::black_box;

fn needle() -> Needle {
    let e = 25f64.to_radians();
    Needle {
        tip_um: [1000.0, 1000.0, 1100.0],
        axis: [e.cos() * 0.8, e.cos() * 0.6, e.sin()],
        radius_um: 100.0,
        bevel_deg: 90.0,
        bevel_roll_deg: 0.0,
        shaft_length_um: 8000.0,
        shaft_radius_um: 0.0,
        free_length_um: 8000.0,
    }
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("oct");
    g.sample_size(10);
    let shape = [256, 256, 512];
    let vox = [8.0, 8.0, 4.0];
    let vol = simulate(&needle(), &ScanModel::new(shape, vox, 1)).unwrap_or_default();
    if let Ok(view) = VolumeView::c_order(&vol, shape, vox) {
        g.bench_function("extract_tip 256x256x512", |b| {
            b.iter(|| extract_tip(black_box(&view), &TipOptions::default()))
        });
    }
    g.bench_function("one parallel pass (max) 256x256x512", |b| {
        b.iter(|| {
            black_box(&vol)
                .par_chunks(1 << 16)
                .map(|c| c.iter().fold(f32::MIN, |m, &v| m.max(v)))
                .reduce(|| f32::MIN, f32::max)
        })
    });
    let small = ScanModel::new([128, 128, 256], vox, 2);
    let mut n = needle();
    n.tip_um = [512.0, 512.0, 560.0];
    g.bench_function("simulate 128x128x256", |b| {
        b.iter(|| simulate(black_box(&n), &small))
    });
    let arc: Vec<[f64; 3]> = (0..3000)
        .map(|i| {
            let phi = (i as f64 * 0.618_034).fract() * 2.6 - 1.3;
            let z = (i as f64 * 0.754_878).fract() * 800.0;
            [100.0 * phi.sin(), 100.0 * phi.cos(), z]
        })
        .collect();
    g.bench_function("fit_cylinder 3000 points", |b| {
        b.iter(|| fit_cylinder(black_box(&arc), &FitOptions::default()))
    });
    // The rig's scan: 96x96x160, a 22 µm spot, 8 µm axial, every artefact, 8-bit out.
    let rig = real(ScanModel::new([96, 96, 160], [10.0, 10.0, 9.2], 3));
    let e = 32f64.to_radians();
    let cannula = Needle::cylinder(
        [475.0, 475.0, 550.0],
        [-e.cos(), 0.0, e.sin()],
        50.0,
        8000.0,
    );
    g.bench_function("simulate 96x96x160 real beam, artefacts", |b| {
        b.iter(|| simulate(black_box(&cannula), &rig))
    });
    let mut big = real(ScanModel::new(shape, vox, 4));
    big.artefacts.dc_delay_um = 1100.0;
    let db = simulate(&needle(), &big).unwrap_or_default();
    let q = quantize_u8(&db, -10.0, 55.0);
    if let Ok(view) = VolumeView::c_order_of(Samples::U8(&q), shape, [8.0, 8.0, 4.0 / 1.336]) {
        g.bench_function("extract_tip 256x256x512 8-bit, artefacts", |b| {
            b.iter(|| extract_tip(black_box(&view), &TipOptions::default()))
        });
    }
    g.finish();
}

/// `m` with the rig's beam and artefacts.
fn real(mut m: ScanModel) -> ScanModel {
    m.beam.lateral_fwhm_um = 22.0;
    m.beam.axial_fwhm_um = Some(8.0);
    m.beam.medium_index = 1.336;
    m.beam.retina_index = 1.38;
    m.tool_db = 55.0;
    m.tool_diffuse_fraction = 0.5;
    m.tissue.surface_um = 0.85 * m.shape[2] as f64 * m.voxel_um[2] / 1.336;
    let a = &mut m.artefacts;
    (a.full_scale_db, a.dc_db, a.dc_delay_um, a.saturated_um) = (55.0, 30.0, 520.0, 15.0);
    (a.mirror_fraction, a.streak_db, a.falloff_db_per_mm) = (0.1, 20.0, 1.0);
    (a.jitter_um, a.lateral_jitter_um, a.jitter_correlation) = (3.0, 3.0, 0.9);
    m
}

criterion_group!(benches, bench);
criterion_main!(benches);
