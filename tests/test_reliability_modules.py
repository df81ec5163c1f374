"""Bad input at the public entries of ilcrot.experiments.metrics, config, report, state and sweep, and at
the dynamic-ILC filters whose names docs/DESIGN.md fixes (through ``ilcrot._core`` until they are
re-exported): a clean error naming the argument, or a finite result; never a crash.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from _reliability import check, finite_shape
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import ilcrot as ilcrot_api
from ilcrot import _core
from ilcrot._internal import config
from ilcrot.experiments import metrics
from ilcrot.experiments import report
from ilcrot._internal import state
from ilcrot.experiments import sweep

N_EXAMPLES = 300
SETTINGS = settings(
    derandomize=True,
    database=None,  # no replay of saved failures: every run tries exactly the same inputs
    max_examples=N_EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.function_scoped_fixture],
)
SPECIAL = [math.nan, math.inf, -math.inf, 1e308, -1e308, 0.0, 5e-324, 1.0]
floats = st.one_of(st.floats(-10, 10), st.sampled_from(SPECIAL), st.floats())
DTYPES = ["float64", "float32", "int64", "uint8", "bool", "complex128", "object", "str"]


@st.composite
def signal(draw: st.DrawFn, max_ndim: int = 3, max_len: int = 40, dtypes: list[str] = DTYPES) -> Any:
    ndim = draw(st.integers(0, max_ndim))
    shape = tuple(draw(st.lists(st.integers(0, max_len), min_size=ndim, max_size=ndim)))
    size = int(np.prod(shape, dtype=np.int64))
    if size > 400:
        shape, size = (size % 50,), size % 50
    vals = np.array(draw(st.lists(floats, min_size=size, max_size=size)), dtype=np.float64).reshape(shape)
    dtype = draw(st.sampled_from(dtypes))
    with np.errstate(all="ignore"):
        arr: Any = vals.astype(str) if dtype == "str" else vals.astype(dtype)
    layout = draw(st.sampled_from(["C", "F", "strided", "list"]))
    if layout == "F":
        arr = np.asfortranarray(arr)
    elif layout == "strided" and arr.ndim >= 1:
        arr = np.repeat(arr, 2, axis=-1)[..., ::2]
    elif layout == "list":
        arr = arr.tolist()
    return arr


def _good(a: Any, shape_ok: Any) -> bool:
    try:
        arr = np.asarray(a)
    except ValueError:
        return False
    if arr.dtype.kind not in "iuf" or not shape_ok(arr.shape):
        return False
    f = arr.astype(np.float64)
    return bool(np.isfinite(f).all() and (np.abs(f) < 1e6).all())


# --- metrics --------------------------------------------------------------------------


sane = st.floats(-1e3, 1e3)


@st.composite
def paths(draw: st.DrawFn, n: int | None = None) -> Any:
    """Half the time a valid (n, 3) path (any layout), else anything ``signal`` makes."""
    if draw(st.booleans()):
        return draw(signal(max_ndim=3, max_len=6))
    n = draw(st.integers(1, 12)) if n is None else n
    arr = np.array(draw(st.lists(sane, min_size=3 * n, max_size=3 * n))).reshape(n, 3)
    return draw(st.sampled_from([arr, np.asfortranarray(arr), arr.astype(np.float32), arr.tolist()]))


@st.composite
def path_pairs(draw: st.DrawFn) -> tuple[Any, Any]:
    n = draw(st.integers(1, 12))
    return draw(paths(n)), draw(paths(n))


@SETTINGS
@given(pair=path_pairs(), chunk=st.one_of(st.integers(-2, 600), st.sampled_from([1.5, "8", None, True])))
def test_metrics_name_their_argument(pair: tuple[Any, Any], chunk: Any) -> None:
    d, a = pair
    path = lambda s: len(s) == 2 and s[0] >= 1 and s[1] == 3  # noqa: E731
    gd, ga = _good(d, path), _good(a, path)
    same = gd and ga and np.shape(d) == np.shape(a)
    n = np.shape(a)[0] if ga else 0
    check("metrics.trajectory_error", metrics.trajectory_error, d, a, names=["desired", "actual"], must_succeed=same, validate=finite_shape((n,)) if same else None)
    ok_chunk = isinstance(chunk, int) and not isinstance(chunk, bool) and chunk >= 1
    check("metrics.path_error", metrics.path_error, d, a, chunk=chunk, names=["desired", "actual", "chunk"], must_succeed=gd and ga and ok_chunk, validate=finite_shape((n,)) if gd and ga else None)
    check("metrics.peak_excursion", metrics.peak_excursion, a, names=["path"], must_succeed=ga, validate=lambda v: _finite_scalar(v))
    check("metrics.peak_excursion(reference)", metrics.peak_excursion, a, reference=d, names=["path", "reference"], must_succeed=ga and _good(d, lambda s: s == (3,)), validate=lambda v: _finite_scalar(v))
    check("metrics.rms", metrics.rms, a, names=["errors"], must_succeed=_good(a, lambda s: int(np.prod(s)) > 0), validate=lambda v: _finite_scalar(v))


def _finite_scalar(v: Any) -> None:
    assert isinstance(v, float) and math.isfinite(v), v


# --- config ---------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class _Inner:
    delay_s: float = config.param(0.01, doc="delay", unit="s", min=0.0, max=1.0)
    mode: str = config.param("a", doc="mode", choices=("a", "b"))


@dataclasses.dataclass(frozen=True)
class _Outer:
    iterations: int = config.param(4, doc="iterations", min=1, max=100)
    gains: tuple[float, float] = config.param((1.0, 1.0), doc="gains", min=0.0)
    inner: _Inner = config.param(_Inner(), doc="inner")
    note: str | None = config.param(None, doc="note")


config_values = st.one_of(floats, st.integers(-(2**70), 2**70), st.text(max_size=4), st.none(), st.booleans(), st.lists(floats, max_size=3), st.dictionaries(st.text(max_size=6), floats, max_size=2))
config_keys = st.sampled_from(["iterations", "gains", "inner", "note", "bogus", "inner.delay_s", "inner.mode", "inner.x", ""])


@SETTINGS
@given(data=st.dictionaries(config_keys, config_values, max_size=4), changes=st.dictionaries(config_keys, config_values, max_size=2))
def test_config_names_the_dotted_key(data: dict[str, Any], changes: dict[str, Any]) -> None:
    keys = [k for k in list(data) + list(changes) if k] + ["<root>", "<empty key>", "cls", "inner"]
    ok, cfg = check("config.from_dict", config.from_dict, _Outer, data, names=keys)
    if ok:
        text = config.to_toml(cfg)
        again = config.from_dict(_Outer, __import__("tomllib").loads(text))
        assert again == cfg
    check("config.replace", config.replace, _Outer(), **changes, names=keys)
    check("config.to_dict", config.to_dict, data, names=["obj"])
    check("config.to_toml", config.to_toml, data, names=["obj"])


def test_config_files_that_cannot_be_read_are_named(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    for content in (b"\xff\xfe not utf-8", b"iterations = [", b"iterations = 0", b"bogus = 1"):
        bad.write_bytes(content)
        check("config.load_toml", config.load_toml, _Outer, bad, names=[str(bad)])
    check("config.load_toml", config.load_toml, _Outer, tmp_path / "missing.toml", names=["missing.toml"])
    check("config.load_toml", config.load_toml, _Outer, tmp_path, names=[str(tmp_path)])


# --- report ---------------------------------------------------------------------------

json_values = st.recursive(
    st.one_of(floats, st.integers(), st.text(max_size=3), st.none(), st.booleans(), st.just(np.arange(3.0)), st.just(object()), st.just(Path("p"))),
    lambda kids: st.one_of(st.lists(kids, max_size=3), st.dictionaries(st.text(max_size=3), kids, max_size=3)),
    max_leaves=6,
)


@SETTINGS
@given(data=st.dictionaries(st.text(max_size=4), json_values, max_size=3), ours=st.one_of(floats, st.sampled_from(["12", None])), target=st.one_of(st.none(), floats))
def test_report_writers_refuse_bad_values_by_name(tmp_path_factory: pytest.TempPathFactory, data: dict[str, Any], ours: Any, target: Any) -> None:
    out = tmp_path_factory.mktemp("report")
    check("report.write_json", report.write_json, out / "results.json", data, names=["data"])
    ok, row = check("report.Comparison", report.Comparison, "rms", "~25 µm", ours, "µm", target, names=["ours", "target"])
    if ok:
        check("report.write_report", report.write_report, out, title="t", comparisons=[row], names=["ours", "target"])
    check("report.write_json", report.write_json, out / "missing" / "r.json", {"a": 1}, names=["missing"])
    check("report.write_report", report.write_report, out, title="t", comparisons=[], figures=[("f", out / "nope.png")], names=["nope.png"])


# --- state ----------------------------------------------------------------------------


@SETTINGS
@given(
    iteration=st.one_of(st.integers(-3, 10**6), st.sampled_from([1.5, "1", None, True])),
    arrays=st.dictionaries(st.text(max_size=3), st.one_of(signal(max_ndim=2, max_len=4), st.just(object()), st.just({"a": 1})), max_size=3),
    meta=st.one_of(st.none(), st.dictionaries(st.text(max_size=3), json_values, max_size=2)),
)
def test_state_store_names_iteration_arrays_meta(tmp_path_factory: pytest.TempPathFactory, iteration: Any, arrays: Any, meta: Any) -> None:
    store = state.StateStore(tmp_path_factory.mktemp("state"), kind="kinematic", config={"seed": 1})
    ok, _ = check("StateStore.save", store.save, iteration, arrays, meta, names=["iteration", "arrays", "meta"])
    if ok:
        cp = store.load(int(iteration))
        assert set(cp.arrays) == {str(k) for k in arrays}
    check("StateStore.load", store.load, iteration, names=["iteration", str(store.directory)])


def test_state_store_refuses_bad_directories_by_name(tmp_path: Path) -> None:
    file = tmp_path / "file"
    file.write_text("x")
    check("StateStore()", state.StateStore, file, kind="k", config={}, names=[str(file)])
    check("StateStore()", state.StateStore, 3, kind="k", config={}, names=["directory"])
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "manifest.json").write_text("{not json")
    check("StateStore()", state.StateStore, tmp_path / "d", kind="k", config={}, names=[str(tmp_path / "d" / "manifest.json")])
    check("StateStore()", state.StateStore, tmp_path / "e", kind="k", config=[1, 2], names=["config"])


# --- sweep ----------------------------------------------------------------------------


def _task(seed: int) -> dict[str, Any]:
    return {"x": float(seed) / 2}


@SETTINGS
@given(
    seeds=st.one_of(st.lists(st.integers(-2, 50), max_size=4), st.sampled_from([[1.5], ["a"], [None], "12", 3, [True]])),
    workers=st.one_of(st.none(), st.integers(-1, 1), st.sampled_from([1.0, "1"])),
)
def test_sweep_names_seeds_and_workers(seeds: Any, workers: Any) -> None:
    ok_seeds = isinstance(seeds, list) and seeds and all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds) and len(set(seeds)) == len(seeds)
    ok, rows = check("sweep.run_sweep", sweep.run_sweep, _task, seeds, workers=1 if workers is None else workers, progress=False, names=["seeds", "workers", "task"], must_succeed=bool(ok_seeds) and (workers is None or type(workers) is int and workers == 1))
    if ok:
        assert [r["seed"] for r in rows] == sorted(seeds)
    check("sweep.run_sweep", sweep.run_sweep, 3, [0], workers=1, progress=False, names=["task"])
    check("sweep.table_text", sweep.table_text, seeds, names=["rows"])


# --- dynamic-ILC filters (names fixed by docs/DESIGN.md; ilcrot._core until re-exported) -----------

# Every dtype ``signal`` makes (complex, str and object included: RELIABILITY.md F1/F2, fixed),
# and orders / tap counts / windows / gains of the wrong type or beyond int64 (F3/F4/F7, fixed).
REAL_DTYPES = DTYPES
BAD_SCALARS = [2.5, 2.0, "2", b"2", 1j, 2**70, -(2**70), 2**2000, True, [2], np.float64(2.0)]
orders = st.one_of(st.integers(-2, 12), st.sampled_from([None, np.int64(3), *BAD_SCALARS]))
taps_st = st.one_of(st.integers(-(2**63), 50), st.sampled_from([np.int64(2), None, *BAD_SCALARS]))
windows = st.sampled_from([None, "blackmanharris", "BlackmanHarris", "hann", "", 3, 1.5, b"blackmanharris", ["hann"]])
gains = st.one_of(floats, st.floats(0.1, 2), st.sampled_from(["x", 1j, 2**2000, True, None, np.float32(0.5)]))


def _is_int(v: Any) -> bool:
    return (type(v) is int or isinstance(v, np.integer)) and not isinstance(v, bool)


@SETTINGS
@given(g=signal(max_ndim=3, dtypes=REAL_DTYPES), taps=taps_st, window=windows)
def test_fir_from_step(g: Any, taps: Any, window: Any) -> None:
    ok_g = _good(g, lambda s: len(s) in (1, 2) and s[-1] >= 1)
    ok_taps = _is_int(taps) and 1 <= taps <= (np.shape(g)[-1] if ok_g else 0)
    check("_core.fir_from_step", _core.fir_from_step, g, taps, window, names=["g", "taps", "window"], must_succeed=ok_g and ok_taps and window in (None, "blackmanharris"))


@SETTINGS
@given(e=signal(max_ndim=3, dtypes=REAL_DTYPES), h=signal(max_ndim=3, max_len=8, dtypes=REAL_DTYPES))
def test_phase_only_filter(e: Any, h: Any) -> None:
    # Finding F8 (RELIABILITY.md): finite e and h whose products overflow (e = [2], h = [1e308])
    # give inf; until dyn rejects that, only products below 1e300 must stay finite.
    check("_core.phase_only_filter", _core.phase_only_filter, e, h, names=["e", "h"], validate=lambda f: _finite_like(f, e) if _bounded(e, h) else None)


def _bounded(*arrays: Any) -> bool:
    with np.errstate(all="ignore"):
        mags = [float(np.max(np.abs(np.asarray(a, dtype=np.float64)), initial=0.0)) for a in arrays]
        sizes = [max(np.asarray(a).size, 1) for a in arrays]
        return bool(np.prod(mags) * np.prod(sizes) < 1e300)


@SETTINGS
@given(
    x=st.one_of(
        signal(max_ndim=3, max_len=60, dtypes=REAL_DTYPES),
        st.tuples(st.integers(1, 3), st.integers(40, 120)).flatmap(lambda rn: st.lists(sane, min_size=rn[0] * rn[1], max_size=rn[0] * rn[1]).map(lambda v: np.asfortranarray(np.array(v).reshape(rn)))),
    ),
    cutoff=st.one_of(floats, st.floats(1, 40)),
    fs=st.one_of(floats, st.just(100.0)),
    order=st.one_of(orders, st.integers(1, 4)),
)
def test_zero_phase_lowpass(x: Any, cutoff: Any, fs: Any, order: Any) -> None:
    # F6 (fixed): a cutoff far below fs_hz (an ill-conditioned design) is refused on cutoff_hz,
    # so every accepted input gives finite output.
    check("_core.zero_phase_lowpass", _core.zero_phase_lowpass, x, cutoff, fs, order, names=["x", "cutoff_hz", "fs_hz", "order"], validate=lambda f: _finite_like(f, x))


@st.composite
def update_args(draw: st.DrawFn) -> tuple[Any, Any, Any]:
    """(u, e, h): half the time of agreeing shapes with ordinary values, else anything."""
    if draw(st.booleans()):
        sig = signal(max_ndim=2, max_len=30, dtypes=REAL_DTYPES)
        return draw(sig), draw(sig), draw(signal(max_ndim=2, max_len=6, dtypes=REAL_DTYPES))
    rows, n, taps = draw(st.integers(1, 3)), draw(st.integers(20, 60)), draw(st.integers(1, 6))
    mk = lambda k: np.array(draw(st.lists(sane, min_size=k, max_size=k)))  # noqa: E731
    u, e = mk(rows * n).reshape(rows, n), mk(rows * n).reshape(rows, n)
    h = mk(taps) if draw(st.booleans()) else mk(rows * taps).reshape(rows, taps)
    if rows == 1 and draw(st.booleans()):
        u, e = u[0], e[0]
    return u, np.asfortranarray(e), h


@st.composite
def update_scalars(draw: st.DrawFn) -> tuple[Any, Any, Any, Any]:
    """(gain, cutoff_hz, fs_hz, order): half the time ordinary values, else anything."""
    if draw(st.booleans()):
        return draw(st.floats(0.1, 2)), draw(st.one_of(st.none(), st.floats(1, 40))), 100.0, draw(st.integers(1, 4))
    return draw(gains), draw(st.one_of(st.none(), floats, st.floats(1, 40))), draw(st.one_of(st.none(), floats, st.just(100.0))), draw(orders)


@SETTINGS
@given(args=update_args(), scalars=update_scalars())
def test_ilc_update(args: tuple[Any, Any, Any], scalars: tuple[Any, Any, Any, Any]) -> None:
    u, e, h = args
    gain, cutoff, fs, order = scalars
    check("_core.ilc_update", _core.ilc_update, u, e, h, gain, cutoff, fs, order, names=["u", "e", "h", "gain", "cutoff_hz", "fs_hz", "order"], validate=lambda f: _finite_like(f, u))


def _finite_like(out: Any, like: Any) -> None:
    finite_shape(np.asarray(like).shape)(out)


# --- figures (matplotlib, Agg): fewer examples, each draws a figure ---------------------

FIG_SETTINGS = settings(SETTINGS, max_examples=40)


valid_path = st.integers(1, 12).flatmap(lambda n: st.lists(sane, min_size=3 * n, max_size=3 * n).map(lambda v: np.array(v).reshape(-1, 3)))
path_lists = st.one_of(st.lists(valid_path, min_size=1, max_size=2), st.lists(paths(), max_size=3))


@FIG_SETTINGS
@given(before=path_lists, after=path_lists, roll=st.one_of(st.none(), st.none(), signal(max_ndim=2, max_len=14)))
def test_tip_paths_figure_names_bad_paths(before: Any, after: Any, roll: Any) -> None:
    import matplotlib.pyplot as plt

    from ilcrot.experiments import figures

    ok, fig = check("figures.tip_paths", figures.tip_paths, before, after, roll_deg=roll, names=["before_um", "after_um", "roll_deg"])
    if ok:
        plt.close(fig)


@FIG_SETTINGS
@given(r=st.one_of(st.lists(st.floats(0, 1e4), min_size=1, max_size=8), signal(max_ndim=2, max_len=8)), m=st.one_of(st.none(), st.none(), signal(max_ndim=1, max_len=8)))
def test_rms_per_iteration_figure_names_bad_values(r: Any, m: Any) -> None:
    import matplotlib.pyplot as plt

    from ilcrot.experiments import figures

    ok, fig = check("figures.rms_per_iteration", figures.rms_per_iteration, r, max_um=m, names=["rms_um", "max_um"])
    if ok:
        plt.close(fig)


@SETTINGS
@given(e=signal(max_ndim=3, max_len=30, dtypes=REAL_DTYPES), h=signal(max_ndim=2, max_len=6, dtypes=REAL_DTYPES), rho=gains)
def test_norm_optimal_step(e: Any, h: Any, rho: Any) -> None:
    check("_core.norm_optimal_step", _core.norm_optimal_step, e, h, rho, names=["e", "h", "rho"], validate=lambda f: _finite_like(f, e))


@st.composite
def certificate_args(draw: st.DrawFn) -> tuple[Any, ...]:
    """(h, g_plant, gain, method, rho, cutoff_hz, fs_hz, order, n_freq): half the time ordinary
    values (so the certificate is computed and checked), else anything."""
    if draw(st.booleans()):
        taps = st.lists(st.floats(-1, 1), min_size=1, max_size=8).map(np.array)
        return (
            draw(taps), draw(taps), draw(st.floats(0.05, 2)), draw(st.sampled_from(["phase_only", "norm_optimal"])),
            draw(st.floats(1e-3, 10)), draw(st.one_of(st.none(), st.floats(5, 400))), 1000.0, draw(st.integers(1, 6)), draw(st.integers(2, 300)),
        )
    return (
        draw(signal(max_ndim=2, max_len=8, dtypes=REAL_DTYPES)), draw(signal(max_ndim=2, max_len=8, dtypes=REAL_DTYPES)), draw(gains),
        draw(st.sampled_from(["phase_only", "norm_optimal", "other", None, 3])), draw(gains),
        draw(st.one_of(st.none(), floats, st.sampled_from(["1", 1j]))), draw(st.one_of(floats, st.just(1000.0), st.sampled_from(["1", None]))),
        draw(orders), draw(st.one_of(st.integers(-3, 300), st.sampled_from([2.5, "9", 2**70, None]))),
    )


@SETTINGS
@given(args=certificate_args())
def test_convergence_certificate(args: tuple[Any, ...]) -> None:
    def validate(out: Any) -> None:
        freq, q_gain, contraction, max_gain = out
        assert len(freq) == len(q_gain) == len(contraction)
        assert np.isfinite(freq).all() and not np.isnan(contraction).any() and not math.isnan(max_gain)

    names = ["h", "g_plant", "gain", "method", "rho", "cutoff_hz", "fs_hz", "order", "n_freq"]
    check("_core.convergence_certificate", _core.convergence_certificate, *args, names=names, validate=validate)


# Finite but huge inputs: the float64 arithmetic may overflow, which must be a ValueError
# naming the inputs, never an inf/NaN result (fixed: each output is checked once).
huge = st.lists(st.one_of(st.floats(1e300, 1.7e308), st.floats(-1.7e308, -1e300), st.floats(-10, 10)), min_size=20, max_size=40)


@SETTINGS
@given(e=huge, h=st.lists(st.one_of(st.floats(1e300, 1.7e308), st.floats(-2, 2)), min_size=1, max_size=6), gain=st.floats(-1e300, 1e300), cutoff=st.floats(1, 40))
def test_huge_finite_values_overflow_cleanly(e: list[float], h: list[float], gain: float, cutoff: float) -> None:
    e_arr, h_arr = np.array(e), np.array(h)
    check("_core.phase_only_filter", _core.phase_only_filter, e_arr, h_arr, names=["e", "h"], validate=lambda f: _finite_like(f, e_arr))
    check("_core.ilc_update", _core.ilc_update, e_arr, e_arr, h_arr, gain, cutoff, 100.0, 2, names=["u", "e", "h", "gain"], validate=lambda f: _finite_like(f, e_arr))
    check("_core.zero_phase_lowpass", _core.zero_phase_lowpass, e_arr, cutoff, 100.0, 4, names=["x"], validate=lambda f: _finite_like(f, e_arr))
    check("_core.norm_optimal_step", _core.norm_optimal_step, e_arr, h_arr, 1e-300, names=["e", "h", "rho"], validate=lambda f: _finite_like(f, e_arr))
    check("_core.fir_from_step", _core.fir_from_step, e_arr, len(e_arr), names=["g"], validate=finite_shape((len(e_arr),)))


# The inputs of each finding in RELIABILITY.md, with the exact error they now give.
FINDINGS: list[tuple[str, Any, type[Exception], str]] = [
    ("F1", lambda: _core.fir_from_step(np.array([1 + 1j, 2]), 1), TypeError, "g: expected real numbers, got complex128"),
    ("F1", lambda: ilcrot_api.ilc_update(np.ones(5), np.ones(5) * 1j, [1.0]), TypeError, "e: expected real numbers, got complex128"),
    ("F2", lambda: _core.phase_only_filter(np.array(["a"]), [1.0]), TypeError, "e: expected real numbers"),
    ("F2", lambda: _core.phase_only_filter([1j], [1.0]), TypeError, "e: expected real numbers, got complex128"),
    ("F2", lambda: _core.zero_phase_lowpass(np.array([1.0, "x"], dtype=object), 1.0, 10.0), TypeError, "x: expected real numbers"),
    ("F3", lambda: _core.fir_from_step(np.ones(5), 2.5), TypeError, "taps: expected an int, got float"),
    ("F3", lambda: _core.zero_phase_lowpass(np.ones(50), 10.0, 100.0, 2.0), TypeError, "order: expected an int, got float"),
    ("F3", lambda: _core.ilc_update(np.ones(5), np.ones(5), [1.0], "x"), TypeError, "gain: expected a real number, got str"),
    ("F4", lambda: _core.fir_from_step(np.ones(5), 2**70), ValueError, "taps: expected a tap count"),
    ("F6", lambda: _core.zero_phase_lowpass(np.zeros(7), cutoff_hz=5.960464477539063e-08, fs_hz=3373259427.0, order=1), ValueError, "cutoff_hz: cutoff_hz/fs_hz"),
    ("F7", lambda: _core.fir_from_step(np.ones(3), 1, window=3), TypeError, "window: expected None or"),
    ("overflow", lambda: _core.phase_only_filter(np.array([2.0]), np.array([1e308])), ValueError, "e, h: the result overflowed float64"),
    ("overflow", lambda: _core.ilc_update(np.array([1e308]), np.array([1e308]), [1.0]), ValueError, "u, e, h, gain: the result overflowed"),
]


@pytest.mark.parametrize(("finding", "call", "exc", "message"), FINDINGS, ids=[f"{f[0]}-{i}" for i, f in enumerate(FINDINGS)])
def test_each_finding_now_raises_a_named_error(finding: str, call: Any, exc: type[Exception], message: str) -> None:
    with pytest.raises(exc) as info:
        call()
    assert str(info.value).startswith(message), str(info.value)


def test_the_design_check_refuses_only_where_float64_loses_the_filter() -> None:
    # F6's bound is the design's representability (pole move under rounding, DC gain), not a
    # fixed ratio: a small ratio at a low order still filters (scipy agrees), a high order at
    # the same ratio is refused.
    x = np.sin(np.linspace(0, 20, 400))
    ours = _core.zero_phase_lowpass(x, 1e-1, 1000.0, 2)
    assert np.isfinite(ours).all()
    with pytest.raises(ValueError, match="cutoff_hz"):
        _core.zero_phase_lowpass(x, 1e-1, 1000.0, 8)
