//! No public entry point of `ilc_core` panics, whatever it is given.
//!
//! Every call below runs inside `std::panic::catch_unwind`: an `Ok` or an `Err` is fine, a
//! panic fails the test. Inputs are arbitrary `f64` (NaN, ±inf, ±1e308, subnormals, signed
//! zeros, ordinary values) in arbitrary lengths, including empty and mismatched ones. Each test
//! runs [`cases()`] proptest cases from a fixed seed (same inputs on every run) and prints how
//! many calls it made, so RELIABILITY.md can quote the counts:
//! `cargo test -p ilc_core --test no_panic -- --nocapture`.

use std::cell::Cell;
use std::panic::{catch_unwind, AssertUnwindSafe};

use ilc_core::broyden::{contraction, fit_jacobian_correction, SecantCorrected, SecantPair};
use ilc_core::butterworth::{butter_lowpass, check_lowpass_args, zero_phase_gain};
use ilc_core::certificate::{certificate, fir_response, Learning};
use ilc_core::dh::{rot_x, rot_y, rot_z, trans};
use ilc_core::dls::{dls_inverse, spectral_norm, DlsOptions};
use ilc_core::dynamic_ilc::{ilc_update, phase_only_rows, zero_phase_rows, QFilter, Rows};
use ilc_core::fir::{blackman_harris, fir_from_step, Window};
use ilc_core::grid::Axis;
use ilc_core::interp::{Method as InterpMethod, Table};
use ilc_core::kinematic_ilc::{central_jacobian3, update_grid, update_point, UpdateOptions};
use ilc_core::norm_optimal::norm_optimal_step;
use ilc_core::phase_only::{
    fast_len, fft_is_cheaper, phase_only_filter, phase_only_filter_with, Method as PoMethod,
};
use ilc_core::zero_phase::{default_padlen, filtfilt, lfilter_zi, zero_phase_lowpass};
use ilc_core::{
    rigid_from_row_major, Chain, DhConvention, DhLink, IrissErrors, JacobianMethod, JointKind,
    Link, Step, TipModel,
};
use nalgebra::{IsometryMatrix3, Matrix3, Vector3, Vector4};
use proptest::prelude::*;

/// Proptest cases per test (4096; each case makes several calls, counted in `COUNTS`).
/// `NO_PANIC_CASES` lowers it where the suite runs many times over, as under mutation testing
/// (scripts/mutants.sh), where this fuzz would otherwise take most of each mutant's time.
fn cases() -> u32 {
    std::env::var("NO_PANIC_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .filter(|&n: &u32| n > 0)
        .unwrap_or(4096)
}

thread_local! {
    /// Calls and finished cases of the test running on this thread (each test has its own).
    static COUNTS: Cell<(usize, u32)> = const { Cell::new((0, 0)) };
}

/// Runs `f`, counts the call, and fails the test if `f` panicked.
fn no_panic<T>(what: &str, f: impl FnOnce() -> T) -> T {
    COUNTS.with(|c| c.set((c.get().0 + 1, c.get().1)));
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(v) => v,
        Err(_) => panic!("{what} panicked (see the message above)"),
    }
}

/// Ends one case; after the last one prints the test's totals (`-- --nocapture` shows them).
fn case_done(test: &str) {
    let (calls, cases) = COUNTS.with(|c| {
        let (calls, cases) = c.get();
        c.set((calls, cases + 1));
        (calls, cases + 1)
    });
    if cases == self::cases() {
        eprintln!("no_panic::{test}: {cases} cases, {calls} calls, 0 panics");
    }
}

/// Fixed seed: the same inputs on every run and machine.
fn config() -> ProptestConfig {
    ProptestConfig {
        cases: cases(),
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x11c_7e57),
        ..ProptestConfig::default()
    }
}

/// Any f64, biased towards the values that break numerics.
fn any_f64() -> impl Strategy<Value = f64> + Clone {
    prop_oneof![
        4 => -10.0..10.0f64,
        2 => proptest::num::f64::ANY,
        2 => prop::sample::select(vec![
            f64::NAN, f64::INFINITY, f64::NEG_INFINITY, f64::MAX, f64::MIN, 1e308, -1e308,
            1e154, 0.0, -0.0, f64::MIN_POSITIVE, 5e-324, f64::EPSILON, 1.0, -1.0,
        ]),
    ]
}

fn vec_f64(max_len: usize) -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(any_f64(), 0..=max_len)
}

fn kind() -> impl Strategy<Value = JointKind> {
    prop_oneof![Just(JointKind::Revolute), Just(JointKind::Prismatic)]
}

/// Half the time a link of ordinary finite values, so a chain gets built and its queries run.
fn dh_link() -> impl Strategy<Value = DhLink> {
    prop_oneof![dh_link_from(any_f64()), dh_link_from(-10.0..10.0f64),]
}

fn dh_link_from(v: impl Strategy<Value = f64> + Clone) -> impl Strategy<Value = DhLink> {
    (kind(), v.clone(), v.clone(), v.clone(), v).prop_map(|(kind, theta, d, a, alpha)| DhLink {
        kind,
        theta,
        d,
        a,
        alpha,
    })
}

/// A transform built from arbitrary angles and offsets (often not finite, so not rigid), or
/// half the time from ordinary ones.
fn transform() -> impl Strategy<Value = IsometryMatrix3<f64>> {
    prop_oneof![transform_from(any_f64()), transform_from(-10.0..10.0f64)]
}

fn transform_from(
    v: impl Strategy<Value = f64> + Clone,
) -> impl Strategy<Value = IsometryMatrix3<f64>> {
    (v.clone(), v.clone(), v.clone(), v.clone(), v.clone(), v)
        .prop_map(|(a, b, c, x, y, z)| trans(x, y, z) * rot_z(a) * rot_y(b) * rot_x(c))
}

fn method() -> impl Strategy<Value = JacobianMethod> {
    prop_oneof![
        Just(JacobianMethod::Analytic),
        Just(JacobianMethod::Central(Step::Auto)),
        any_f64().prop_map(|h| JacobianMethod::Central(Step::Uniform(h))),
        vec_f64(6).prop_map(|h| JacobianMethod::Central(Step::PerJoint(h))),
    ]
}

fn iriss_errors() -> impl Strategy<Value = IrissErrors> {
    (
        prop::array::uniform4(any_f64()),
        prop::array::uniform2(any_f64()),
        prop::array::uniform2(any_f64()),
        any_f64(),
        prop::array::uniform2(any_f64()),
        prop::array::uniform2(any_f64()),
        prop::array::uniform2(any_f64()),
        prop::array::uniform2(any_f64()),
    )
        .prop_map(|(o, a1, a2, s, a4, t4, e, b)| IrissErrors {
            joint_offsets: o,
            q1_axis_offset_mm: a1,
            q2_axis_offset_mm: a2,
            q3_scale: s,
            q4_axis_offset_mm: a4,
            q4_axis_tilt_rad: t4,
            tool_tip_offset_mm: e,
            tool_tilt_rad: b,
        })
}

fn matrix3() -> impl Strategy<Value = Matrix3<f64>> {
    prop::collection::vec(any_f64(), 9).prop_map(|v| Matrix3::from_column_slice(&v))
}

fn vector3() -> impl Strategy<Value = Vector3<f64>> {
    prop::array::uniform3(any_f64()).prop_map(Vector3::from)
}

fn vector4() -> impl Strategy<Value = Vector4<f64>> {
    prop::array::uniform4(any_f64()).prop_map(Vector4::from)
}

/// Exercises every query of a chain with `q` (any length) and `method`.
fn query_chain(chain: &Chain, q: &[f64], method: &JacobianMethod, joint: usize, range: f64) {
    let _ = no_panic("Chain::check_q", || chain.check_q(q));
    let _ = no_panic("Chain::pose", || chain.pose(q));
    let _ = no_panic("Chain::tip", || chain.tip(q));
    let _ = no_panic("Chain::jacobian", || chain.jacobian(q, method));
    let _ = no_panic("Chain::tip_jacobian", || chain.tip_jacobian(q, method));
    let _ = no_panic("Chain::roll_radius", || chain.roll_radius(q, joint));
    let _ = no_panic("Chain::roll_excursion", || {
        chain.roll_excursion(q, joint, range)
    });
    let _ = no_panic("Chain::check_roll_joint", || chain.check_roll_joint(joint));
    let n = chain.n_joints();
    // Output buffers of the right size for the batch when q divides into poses, and of a wrong
    // size otherwise, so both the checks and the work run.
    let m = q.len() / n.max(1);
    let _ = no_panic("Chain::check_batch", || chain.check_batch(q));
    let mut poses = vec![0.0; 16 * m];
    let _ = no_panic("Chain::poses_into", || chain.poses_into(q, &mut poses));
    let mut tips = vec![0.0; 3 * m + usize::from(q.len() % 2 == 1)];
    let _ = no_panic("Chain::tips_into", || chain.tips_into(q, &mut tips));
    let mut jac = vec![0.0; 3 * n * m];
    let _ = no_panic("Chain::jacobians_into", || {
        chain.jacobians_into(q, method, &mut jac)
    });
    let mut tips = vec![0.0; 3 * m];
    let _ = no_panic("Chain::tips_jacobians_into", || {
        chain.tips_jacobians_into(q, method, Some(&mut tips), &mut jac)
    });
    if let Ok(q4) = <[f64; 4]>::try_from(q) {
        let q4 = Vector4::from(q4);
        let _ = no_panic("TipModel::tip", || TipModel::tip(chain, &q4));
        let _ = no_panic("TipModel::jacobian3", || chain.jacobian3(&q4, method));
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn dh_chains_never_panic(
        links in prop::collection::vec(dh_link(), 0..6),
        modified in any::<bool>(),
        base in transform(),
        tool in transform(),
        q in vec_f64(14),
        method in method(),
        joint in 0usize..8,
        range in any_f64(),
    ) {
        let conv = if modified { DhConvention::Modified } else { DhConvention::Standard };
        let chain = no_panic("Chain::from_dh", || Chain::from_dh(&links, conv, base, tool));
        let _ = no_panic("DhLink::to_link", || links.iter().map(|l| l.to_link(conv)).collect::<Vec<_>>());
        if let Ok(chain) = chain {
            query_chain(&chain, &q, &method, joint, range);
        }
        case_done("dh_chains_never_panic");
    }

    #[test]
    fn general_chains_never_panic(
        kinds in prop::collection::vec(kind(), 0..15),
        before_t in transform(),
        after_t in transform(),
        scale in any_f64(),
        offset in any_f64(),
        q in vec_f64(30),
        method in method(),
        joint in 0usize..16,
        range in any_f64(),
    ) {
        let links: Vec<Link> = kinds
            .iter()
            .map(|&k| {
                let mut l = Link::new(k, before_t, after_t);
                l.scale = scale;
                l.offset = offset;
                l
            })
            .collect();
        let chain = no_panic("Chain::new", || {
            Chain::new(links, IsometryMatrix3::identity(), IsometryMatrix3::identity())
        });
        if let Ok(chain) = chain {
            query_chain(&chain, &q, &method, joint, range);
        }
        case_done("general_chains_never_panic");
    }

    #[test]
    fn iriss_and_transforms_never_panic(
        tip in any_f64(),
        errors in iriss_errors(),
        m in vec_f64(20),
        q in vec_f64(9),
        method in method(),
        joint in 0usize..6,
        range in any_f64(),
    ) {
        let _ = no_panic("rigid_from_row_major", || rigid_from_row_major("tool", &m));
        let _ = no_panic("IrissErrors::check", || errors.check());
        for chain in [
            no_panic("Chain::iriss", || Chain::iriss(tip)),
            no_panic("Chain::iriss_true", || Chain::iriss_true(tip, &errors)),
            no_panic("Chain::iriss_true(default)", || Chain::iriss_true(tip, &IrissErrors::DEFAULT)),
        ]
        .into_iter()
        .flatten()
        {
            query_chain(&chain, &q, &method, joint, range);
        }
        case_done("iriss_and_transforms_never_panic");
    }

    #[test]
    fn kinematic_ilc_never_panics(
        j in matrix3(),
        gain_m in matrix3(),
        condition_limit in any_f64(),
        max_damping in any_f64(),
        q in vector4(),
        err in vector3(),
        learning_gain in any_f64(),
        tolerance_mm in any_f64(),
        max_inner in 0usize..4,
        method in method(),
        n_pairs in 0usize..5,
        dq in vector3(),
        weights in vec_f64(5),
        scale in vector3(),
        reg in any_f64(),
        floor in any_f64(),
        extra_rows in 0usize..3,
    ) {
        let dls = DlsOptions { condition_limit, max_damping };
        let _ = no_panic("DlsOptions::validate", || dls.validate());
        let _ = no_panic("dls_inverse", || dls_inverse(&j, &dls));
        let _ = no_panic("dls_inverse(default)", || dls_inverse(&j, &DlsOptions::default()));
        let _ = no_panic("spectral_norm", || spectral_norm(&j));
        let _ = no_panic("contraction", || contraction(&j, &gain_m));
        let pairs = vec![SecantPair { dq, residual_mm: err }; n_pairs];
        let _ = no_panic("fit_jacobian_correction", || {
            fit_jacobian_correction(&pairs, &weights, &scale, reg, floor)
        });
        let options = UpdateOptions {
            learning_gain,
            method: method.clone(),
            dls,
            tolerance_mm,
            max_inner_iterations: max_inner,
        };
        let _ = no_panic("UpdateOptions::validate", || options.validate());
        if let Ok(chain) = Chain::iriss(ilc_core::IRISS_TIP_DISTANCE_MM) {
            let sane = UpdateOptions { method: method.clone(), ..UpdateOptions::default() };
            for opts in [&options, &sane] {
                let _ = no_panic("update_point", || update_point(&chain, &q, &err, opts));
                let qs = vec![q; 2];
                let es = vec![err; 2 + extra_rows];
                let _ = no_panic("update_grid", || update_grid(&chain, &qs, &es, opts));
                let home = Vector4::from(ilc_core::IRISS_HOME);
                let _ = no_panic("update_point(home)", || update_point(&chain, &home, &err, opts));
            }
            let step = match &method {
                JacobianMethod::Central(s) => s.clone(),
                JacobianMethod::Analytic => Step::Auto,
            };
            let _ = no_panic("central_jacobian3", || central_jacobian3(&chain, &q, &step));
            let corrected = SecantCorrected { base: &chain, anchor: q, delta: j };
            let _ = no_panic("SecantCorrected::tip", || corrected.tip(&q));
            let _ = no_panic("SecantCorrected::jacobian3", || corrected.jacobian3(&q, &method));
            let _ = no_panic("update_point(secant)", || update_point(&corrected, &q, &err, &sane));
        }
        case_done("kinematic_ilc_never_panics");
    }

    #[test]
    fn grid_and_tables_never_panic(
        depth in vec_f64(6),
        roll in vec_f64(6),
        channels in 0usize..4,
        values in vec_f64(80),
        extra in 0usize..2,
        d in any_f64(),
        r in any_f64(),
        ds in vec_f64(5),
        rs in vec_f64(5),
        hermite in any::<bool>(),
        out_len in 0usize..6,
    ) {
        let method = if hermite { InterpMethod::Hermite } else { InterpMethod::Bilinear };
        let da = no_panic("Axis::new(depth)", || Axis::new("depth_mm", depth.clone()));
        let ra = no_panic("Axis::new(roll)", || Axis::new("roll_rad", roll.clone()));
        if let Ok(a) = &da {
            let _ = no_panic("Axis::locate", || a.locate(d));
            let _ = no_panic("Axis::range", || a.range());
        }
        if let (Ok(da), Ok(ra)) = (da, ra) {
            // The right number of values half the time, so evaluation runs too.
            let want = da.len() * ra.len() * channels;
            let vals: Vec<f64> = if extra == 0 {
                values.iter().copied().cycle().take(want).collect()
            } else {
                values.clone()
            };
            let table = no_panic("Table::new", || Table::new(da, ra, channels, vals));
            if let Ok(t) = table {
                let mut out = vec![0.0; out_len];
                let _ = no_panic("Table::eval_into", || t.eval_into(d, r, method, &mut out));
                let mut out = vec![0.0; t.channels()];
                let _ = no_panic("Table::eval_into(sized)", || t.eval_into(d, r, method, &mut out));
                let _ = no_panic("Table::eval_many", || t.eval_many(&ds, &rs, method));
            }
        }
        case_done("grid_and_tables_never_panic");
    }

    #[test]
    fn filters_never_panic(
        g in vec_f64(40),
        taps in 0usize..45,
        bh in any::<bool>(),
        e in vec_f64(80),
        h in vec_f64(50),
        order in 0usize..12,
        cutoff in any_f64(),
        fs in any_f64(),
        m in 0usize..70,
        w in any_f64(),
        rho in any_f64(),
    ) {
        let window = if bh { Window::BlackmanHarris } else { Window::None };
        let _ = no_panic("fir_from_step", || fir_from_step(&g, taps, window));
        let _ = no_panic("blackman_harris", || blackman_harris(m));
        let _ = no_panic("fast_len", || fast_len(m));
        let _ = no_panic("fft_is_cheaper", || fft_is_cheaper(e.len(), h.len().max(1)));
        let _ = no_panic("phase_only_filter", || phase_only_filter(&e, &h));
        for method in [PoMethod::Auto, PoMethod::Direct, PoMethod::Fft] {
            let _ = no_panic("phase_only_filter_with", || phase_only_filter_with(&e, &h, method));
        }
        let _ = no_panic("check_lowpass_args", || check_lowpass_args(order, cutoff, fs));
        let _ = no_panic("zero_phase_lowpass", || zero_phase_lowpass(&e, cutoff, fs, order));
        // A valid design too, so filtfilt runs on arbitrary signals.
        let sane_fs = 1000.0;
        let sane_cut = (cutoff.abs() % 499.0).max(1.0);
        for tf in [butter_lowpass(order, cutoff, fs), butter_lowpass(order.clamp(1, 8), sane_cut, sane_fs)]
            .into_iter()
            .flatten()
        {
            let _ = no_panic("lfilter_zi", || lfilter_zi(&tf));
            let _ = no_panic("default_padlen", || default_padlen(&tf));
            let _ = no_panic("filtfilt", || filtfilt(&tf, &e));
            let _ = no_panic("zero_phase_gain", || zero_phase_gain(&tf, w, fs));
        }
        let _ = no_panic("norm_optimal_step", || norm_optimal_step(&e, &h, rho));
        let _ = no_panic("fir_response", || fir_response(&h, w));
        let q = Some(QFilter { cutoff_hz: cutoff, fs_hz: fs, order });
        for learning in [Learning::PhaseOnly, Learning::NormOptimal { rho }] {
            for q in [None, q] {
                let _ = no_panic("certificate", || certificate(&h, &g, w, learning, q, fs, m));
            }
        }
        case_done("filters_never_panic");
    }

    #[test]
    fn dynamic_ilc_rows_never_panic(
        u in vec_f64(60),
        e in vec_f64(60),
        h in vec_f64(12),
        rows in 0usize..4,
        cols in 0usize..25,
        h_rows in 0usize..4,
        gain in any_f64(),
        cutoff in any_f64(),
        fs in any_f64(),
        order in 0usize..6,
        filtered in any::<bool>(),
    ) {
        // Shapes that agree with the data (so the work runs) and ones that don't.
        let fit = |v: &[f64], r: usize, c: usize| -> Vec<f64> {
            v.iter().copied().chain(std::iter::repeat(0.5)).take(r * c).collect()
        };
        let (uf, ef) = (fit(&u, rows, cols), fit(&e, rows, cols));
        let h_cols = h.len().max(1);
        let hf = fit(&h, h_rows, h_cols);
        let q = filtered.then_some(QFilter { cutoff_hz: cutoff, fs_hz: fs, order });
        let sane_q = Some(QFilter { cutoff_hz: 50.0, fs_hz: 1000.0, order: order.clamp(1, 4) });
        let _ = no_panic("Rows::new(mismatch)", || Rows::new("u", &u, rows, cols));
        // Finding F5 (fixed): a size `rows * cols` beyond usize is an error, not an overflow.
        let huge = no_panic("Rows::new(overflow)", || Rows::new("u", &u, usize::MAX, cols.max(2)));
        prop_assert!(huge.is_err());
        let triple = (
            no_panic("Rows::new(u)", || Rows::new("u", &uf, rows, cols)),
            no_panic("Rows::new(e)", || Rows::new("e", &ef, rows, cols)),
            no_panic("Rows::new(h)", || Rows::new("h", &hf, h_rows, h_cols)),
        );
        if let (Ok(ur), Ok(er), Ok(hr)) = triple {
            let _ = no_panic("Rows::row", || (ur.row(0).len(), ur.row(rows + 3).len()));
            let _ = no_panic("phase_only_rows", || phase_only_rows(er, hr));
            for qf in [q, sane_q] {
                if let Some(qf) = qf {
                    let _ = no_panic("zero_phase_rows", || zero_phase_rows(ur, qf));
                }
                let _ = no_panic("ilc_update", || ilc_update(ur, er, hr, gain, qf));
            }
        }
        case_done("dynamic_ilc_rows_never_panic");
    }
}
