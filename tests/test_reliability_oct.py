"""Bad input at the public entries of ilcrot.oct: a clean error naming the argument (or, for
files, the path), or a finite, correctly shaped result; never a crash (tests/_reliability.py).

Volumes and point clouds of random shape (empty, 0-D to 4-D), dtype (float16 to complex, bool,
object, str), NaN, inf, values beyond float32, Fortran order, strided and reversed views;
simulated needle scans in those layouts (which must succeed); random and mutated files.
Seeded (``derandomize=True``); the malformed-.oct cases one by one are in test_oct_malformed.py.
"""

from __future__ import annotations

import math
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from _reliability import check
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import ilcrot.oct as oct_

SETTINGS = settings(
    derandomize=True,
    database=None,  # no replay of saved failures: every run tries exactly the same inputs
    max_examples=300,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.function_scoped_fixture],
)
FEW = settings(SETTINGS, max_examples=200)
SPECIAL = [math.nan, math.inf, -math.inf, 1e308, -1e308, 1e39, 1e154, 0.0, -0.0, 5e-324, 1.0]
floats = st.one_of(st.floats(-100, 100), st.sampled_from(SPECIAL), st.floats())
DTYPES = ["float64", "float32", "float16", "int64", "int16", "uint8", "bool", "complex128", "object", "str"]
WRONG = st.sampled_from([None, "a", b"x", 1j, True, [1.0, 2.0], {"a": 1}, object(), 2**70])


def _layout(arr: np.ndarray, how: str) -> Any:
    if how == "F":
        return np.asfortranarray(arr)
    if how == "strided" and arr.ndim >= 1:
        return np.repeat(arr, 2, axis=-1)[..., ::2]
    if how == "reversed" and arr.ndim >= 1:
        return arr[::-1]
    if how == "list":
        return arr.tolist()
    return arr


@st.composite
def arrays(draw: st.DrawFn, tail: tuple[int, ...] | None = None, max_len: int = 7) -> Any:
    """Any array: ``tail`` biases the last axes towards the right ones (points: (3,))."""
    ndim = draw(st.integers(0, 4))
    shape = list(draw(st.lists(st.integers(0, max_len), min_size=ndim, max_size=ndim)))
    if tail and draw(st.booleans()):
        shape = [draw(st.integers(0, 12))] + list(tail)
    size = math.prod(shape)
    vals = np.array(draw(st.lists(floats, min_size=size, max_size=size)), dtype=np.float64).reshape(shape)
    dtype = draw(st.sampled_from(DTYPES))
    with np.errstate(all="ignore"):
        arr = vals.astype(str) if dtype == "str" else vals.astype(dtype)
    return _layout(arr, draw(st.sampled_from(["C", "F", "strided", "reversed", "list"])))


def _real(a: Any, ndim: int | None = None) -> np.ndarray | None:
    """``a`` as float64 if it is a finite real array of ordinary size (and ``ndim``), else None."""
    try:
        arr = np.asarray(a)
    except ValueError:
        return None
    if arr.dtype.kind not in "iuf" or (ndim is not None and arr.ndim != ndim):
        return None
    f = arr.astype(np.float64)
    return f if bool(np.isfinite(f).all() and (np.abs(f) < 1e6).all()) else None


# --- tip extraction -------------------------------------------------------------------------


def _scan(seed: int) -> oct_.SimulatedScan:
    e, a = np.radians(20 + 10 * seed), np.radians(30 + 25 * seed)
    axis = [np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)]
    return oct_.simulate_volume([200.0, 190.0, 250.0], axis, radius_um=80, shape=(48, 48, 128), seed=seed)


SCANS = [_scan(0), _scan(1)]


@st.composite
def tool_volumes(draw: st.DrawFn) -> Any:
    """A simulated needle scan in a random memory layout and float dtype: must succeed."""
    vol = SCANS[draw(st.integers(0, 1))].volume
    how = draw(st.sampled_from(["C", "F", "z-slowest", "strided", "reversed", "float64"]))
    if how == "z-slowest":
        return np.moveaxis(np.ascontiguousarray(np.moveaxis(vol, 2, 0)), 0, 2)
    if how == "float64":
        return vol.astype(np.float64)
    return _layout(vol, how)


def _tip_ok(res: Any) -> None:
    assert np.isfinite(res.tip_um).all() and res.tip_um.shape == (3,)
    assert np.isclose(np.linalg.norm(res.axis), 1.0) and math.isfinite(res.radius_um) and res.radius_um > 0
    assert res.n_points > 0 and math.isfinite(res.residual_um)


priors = st.one_of(st.none(), st.tuples(floats, floats), WRONG, st.lists(floats, max_size=3))


@SETTINGS
@given(
    volume=st.one_of(arrays(max_len=9), tool_volumes(), tool_volumes()),
    voxel=st.one_of(st.just((4.0, 4.0, 2.0)), st.just((4.0, 4.0, 2.0)), arrays(tail=(3,)), WRONG),
    threshold=st.one_of(st.none(), st.none(), floats, WRONG),
    prior=st.one_of(st.none(), priors),
    clean=st.integers(0, 2),
    tool=tool_volumes(),
)
def test_extract_tip(volume: Any, voxel: Any, threshold: Any, prior: Any, clean: int, tool: Any) -> None:
    if clean == 0:  # a third of the calls: a needle scan in some layout, the rest valid too
        volume, voxel, threshold, prior = tool, (4.0, 4.0, 2.0), None, None
    tool = any(np.shares_memory(volume, s.volume) for s in SCANS if isinstance(volume, np.ndarray)) or (isinstance(volume, np.ndarray) and volume.shape == SCANS[0].volume.shape)
    good = tool and isinstance(voxel, tuple) and threshold is None and prior is None
    check("oct.extract_tip", oct_.extract_tip, volume, voxel, threshold, radius_prior_um=prior, names=["volume", "voxel_um", "threshold", "radius_prior_um"], must_succeed=good, validate=_tip_ok)


# --- point clouds ---------------------------------------------------------------------------


@st.composite
def clouds(draw: st.DrawFn, n: int | None = None) -> tuple[Any, bool]:
    """Points and whether they are a sane random cloud (full rank almost surely)."""
    if draw(st.booleans()):
        return draw(arrays(tail=(3,))), False
    n = draw(st.integers(0, 40)) if n is None else n
    seed = draw(st.integers(0, 2**32 - 1))
    pts = np.random.default_rng(seed).normal(scale=draw(st.sampled_from([1e-3, 1.0, 1e3])), size=(n, 3))
    how = draw(st.sampled_from(["C", "F", "strided", "reversed", "list", "float32", "int"]))
    out = pts.astype(np.float32) if how == "float32" else (np.round(pts * 100).astype(np.int64) if how == "int" else _layout(pts, how))
    return out, how not in ("int", "float32")


def _cylinder_ok(n: int) -> Any:
    def validate(c: Any) -> None:
        assert np.isfinite(c.point).all() and np.isclose(np.linalg.norm(c.axis), 1.0)
        assert math.isfinite(c.radius) and c.radius > 0 and math.isfinite(c.rms) and math.isfinite(c.arc_deg)
        assert c.inliers.shape == (n,) and c.inliers.dtype == bool

    return validate


@SETTINGS
@given(cloud=clouds(), prior=priors, hint=st.one_of(st.none(), arrays(tail=(3,)), WRONG, st.just([0.0, 0.0, 0.0])))
def test_fit_cylinder(cloud: tuple[Any, bool], prior: Any, hint: Any) -> None:
    pts, _ = cloud
    n = np.shape(pts)[0] if np.ndim(pts) == 2 else 0
    check("oct.fit_cylinder", oct_.fit_cylinder, pts, radius_prior=prior, axis_hint=hint, names=["points", "radius_prior", "axis_hint"], validate=_cylinder_ok(n))


def _pca_ok(out: Any) -> None:
    mean, axes, var = out
    assert mean.shape == (3,) and axes.shape == (3, 3) and var.shape == (3,)
    assert np.isfinite(mean).all() and np.isfinite(axes).all() and np.isfinite(var).all() and (var >= 0).all()
    np.testing.assert_allclose(axes @ axes.T, np.eye(3), atol=1e-9)


@SETTINGS
@given(cloud=clouds())
def test_pca(cloud: tuple[Any, bool]) -> None:
    pts, sane = cloud
    real = _real(pts, 2)
    good = real is not None and real.shape[1:] == (3,) and real.shape[0] >= 2
    check("oct.pca", oct_.pca, pts, names=["points"], must_succeed=good and sane, validate=_pca_ok)


def _rigid_ok(rig: Any) -> None:
    r = rig.rotation
    assert r.shape == (3, 3) and np.isfinite(r).all() and np.isclose(np.linalg.det(r), 1.0)
    assert np.isfinite(rig.translation).all() and math.isfinite(rig.rms) and rig.rms >= 0


@st.composite
def pairs(draw: st.DrawFn) -> tuple[Any, Any, bool]:
    n = draw(st.integers(0, 12))
    (a, sa), (b, sb) = draw(clouds(n)), draw(clouds(n))
    return a, b, sa and sb and n >= 3


@SETTINGS
@given(pair=pairs())
def test_register_and_register_oct_to_robot(pair: tuple[Any, Any, bool]) -> None:
    src, dst, good = pair
    check("oct.register", oct_.register, src, dst, names=["src", "dst"], must_succeed=good, validate=_rigid_ok)
    check("oct.register_oct_to_robot", oct_.register_oct_to_robot, src, dst, names=["points_um", "points_mm"], must_succeed=good, validate=_rigid_ok)


# --- forward model --------------------------------------------------------------------------

SIM_FLOATS = ["radius_um", "bevel_deg", "bevel_roll_deg", "tissue_gain", "tool_gain", "tissue_surface_um", "noise_floor_db", "tool_db", "tissue_db", "center_nm", "bandwidth_nm", "tool_diffuse_fraction", "curvature_radius_um", "attenuation_per_mm"]
bad_scalar = st.one_of(st.sampled_from([math.nan, math.inf, -math.inf, -1.0, 0.0, 1e308, -1e308, 1e39, 5e-324, 2.0, 100.0]), WRONG)
bad_shape = st.sampled_from([(0, 4, 4), (-1, 4, 4), (4.5, 4, 4), "abc", (4, 4), (4, 4, 4, 4), (2**32, 2**32, 1), (2**64, 1, 1), (2**16, 2**16, 2), None, ("4", 4, 4), (True, 4, 4)])


@FEW
@given(
    bad=st.dictionaries(st.sampled_from([*SIM_FLOATS, "tip_um", "axis", "shape", "voxel_um", "seed"]), st.none(), min_size=1, max_size=3),
    clean=st.integers(0, 2),
    data=st.data(),
)
def test_simulate_volume(bad: dict[str, Any], clean: int, data: st.DataObject) -> None:
    bad = {} if clean == 0 else bad  # a third of the calls are valid and must succeed
    kwargs: dict[str, Any] = {"shape": (6, 5, 24), "voxel_um": (20.0, 20.0, 8.0)}
    for key in bad:
        if key in ("tip_um", "axis", "voxel_um"):
            kwargs[key] = data.draw(st.one_of(arrays(tail=(3,)), WRONG, st.just([0.0, 0.0, 0.0])), label=key)
        elif key == "shape":
            kwargs[key] = data.draw(st.one_of(bad_shape, arrays(tail=(3,))), label=key)
        elif key == "seed":
            kwargs[key] = data.draw(st.one_of(st.sampled_from([-1, 2**64, 2**70, 1.0, True, np.int64(3), np.uint64(2**64 - 1), "1"]), WRONG), label=key)
        else:
            kwargs[key] = data.draw(bad_scalar, label=key)
    tip, axis = kwargs.pop("tip_um", (60.0, 50.0, 100.0)), kwargs.pop("axis", (1.0, 0.2, 0.3))
    names = ["tip_um", "axis", *kwargs]

    def validate(s: Any) -> None:
        assert s.volume.dtype == np.float32 and s.volume.ndim == 3 and np.isfinite(s.volume).all()

    check("oct.simulate_volume", oct_.simulate_volume, tip, axis, names=names, must_succeed=not bad, validate=validate, **kwargs)


# --- files ----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def good_files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, bytes]:
    d = tmp_path_factory.mktemp("good")
    vol = SCANS[0].volume[:6, :5, :16]
    oct_.save_oct(d / "v.oct", vol, (8.0, 8.0, 4.0))
    np.save(d / "v.npy", vol)
    np.savez_compressed(d / "v.npz", volume=vol, voxel_um=np.array([8.0, 8.0, 4.0]))
    return {s: (d / f"v{s}").read_bytes() for s in (".oct", ".npy", ".npz")}


@st.composite
def file_bytes(draw: st.DrawFn, good: dict[str, bytes]) -> tuple[str, bytes, bool]:
    """(suffix, content, unmodified-valid): random bytes, or a valid file mutated."""
    suffix = draw(st.sampled_from([".oct", ".npy", ".npz", ".tif", ".OCT"]))
    base = good.get(suffix.lower())
    kind = draw(st.sampled_from(["random", "valid", "valid", "flip", "truncate", "insert", "splice"] if base else ["random"]))
    if kind == "random" or base is None:
        return suffix, draw(st.binary(max_size=300)), False
    b = bytearray(base)
    if kind == "flip":
        for _ in range(draw(st.integers(1, 8))):
            i = draw(st.integers(0, len(b) - 1))
            b[i] = draw(st.integers(0, 255))
    elif kind == "truncate":
        del b[draw(st.integers(0, len(b) - 1)) :]
    elif kind == "insert":
        i = draw(st.integers(0, len(b)))
        b[i:i] = draw(st.binary(min_size=1, max_size=16))
    elif kind == "splice":  # aim at the zip's headers: the first and last 200 bytes
        i = draw(st.one_of(st.integers(0, min(200, len(b) - 1)), st.integers(max(0, len(b) - 200), len(b) - 1)))
        b[i : i + 4] = draw(st.sampled_from([b"\xff\xff\xff\xff", b"\x00\x00\x00\x00", b"\x00\x00\x00\x80", b"\x0c\x00\x0e\x00"]))
    return suffix, bytes(b), kind == "valid"


@SETTINGS
@given(data=st.data(), max_bytes=st.one_of(st.just(1 << 20), st.just(1 << 20), st.integers(-2, 2**70), WRONG))
def test_load_volume_of_random_and_mutated_files(tmp_path_factory: pytest.TempPathFactory, good_files: dict[str, bytes], data: st.DataObject, max_bytes: Any) -> None:
    suffix, content, valid = data.draw(file_bytes(good_files))
    path = tmp_path_factory.getbasetemp() / f"fuzz{suffix}"
    path.write_bytes(content)
    ok_cap = isinstance(max_bytes, int) and not isinstance(max_bytes, bool) and max_bytes >= 1 << 20

    def validate(scan: Any) -> None:
        assert scan.volume.dtype == np.float32 and scan.volume.ndim == 3 and scan.volume.size > 0
        assert scan.voxel_um.shape == (3,) and np.isfinite(scan.voxel_um).all() and (scan.voxel_um > 0).all()

    check("oct.load_volume", oct_.load_volume, path, max_bytes=max_bytes, names=[str(path), "max_bytes"], must_succeed=valid and ok_cap, validate=validate)


def test_load_volume_of_unreadable_paths_is_an_os_error(tmp_path: Path) -> None:
    (tmp_path / "d.oct").mkdir()
    for p in [tmp_path / "missing.oct", tmp_path / "d.oct", tmp_path / "missing.npy", tmp_path / "missing.npz"]:
        ok, exc = check("oct.load_volume", oct_.load_volume, p, names=[str(p)])
        assert not ok and isinstance(exc, OSError), exc


@FEW
@given(
    volume=st.one_of(arrays(max_len=5), tool_volumes().map(lambda v: v[:4, :4, :8])),
    voxel=st.one_of(st.just((8.0, 8.0, 4.0)), st.just((8.0, 8.0, 4.0)), arrays(tail=(3,)), WRONG),
    separator=st.one_of(st.sampled_from(["\\", "/"]), st.sampled_from(["\\", "/"]), st.sampled_from(["", "x", "\\\\", "\0"]), WRONG),
    where=st.sampled_from(["file", "file", "dir", "missing-dir"]),
    clean=st.integers(0, 2),
)
def test_save_oct_round_trips_or_names_the_problem(tmp_path_factory: pytest.TempPathFactory, volume: Any, voxel: Any, separator: Any, where: str, clean: int) -> None:
    if clean == 0:  # a third of the calls: only the volume varies
        voxel, separator, where = (8.0, 8.0, 4.0), "/", "file"
    base = tmp_path_factory.getbasetemp()
    path = {"file": base / "out.oct", "dir": base, "missing-dir": base / "no" / "such.oct"}[where]
    real = _real(volume, 3)
    good = real is not None and real.size > 0 and isinstance(voxel, tuple) and separator in ("\\", "/") and where == "file"

    def validate(_: Any) -> None:
        back = oct_.load_volume(path)
        with np.errstate(all="ignore"):
            want = np.asarray(volume).astype(np.float32)
        assert np.array_equal(back.volume, want, equal_nan=True)
        with zipfile.ZipFile(path) as zf:
            assert f"data{separator}Intensity.data" in zf.namelist()

    check("oct.save_oct", oct_.save_oct, path, volume, voxel, separator=separator, names=["volume", "voxel_um", "separator", str(path)], must_succeed=good, validate=validate)
