"""Argument checks shared by every Python module: each returns the value as a plain Python type
(or a float64 array) or raises TypeError (wrong type) / ValueError (wrong value) with a message
that starts with the argument's name and says what was expected.

One module, so a rule (bool is not a number, NaN is refused, ragged nesting is named) holds
the same everywhere. Checks that belong to one data format stay with it (the OCT volume's
sample types in :mod:`ilcrot.oct.checks`, the answers of a lab's hardware in
:mod:`ilcrot.hardware`).
"""

from __future__ import annotations

import math
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "MAX_ABS", "MAX_SAMPLES", "increasing", "instance", "integer", "points", "prior", "real", "real_array", "reals",
    "samples", "vec3",
]

#: Largest magnitude accepted: any physical length in mm or um is far below it, and squares
#: and differences of such values cannot overflow double precision.
MAX_ABS = 1e150

T = TypeVar("T")

#: Longest identification run per joint, samples (2.8 h at 1 kHz; 320 MB for four joints).
MAX_SAMPLES = 10**7


def real(name: str, value: Any, *, lo: float | None = None, lo_open: bool = False, hi: float | None = None,
         hi_open: bool = False, finite: bool = True) -> float:
    """A real number (int or float, numpy's too; not bool) as a float: finite (unless
    ``finite=False``), ``>= lo`` (``> lo`` with ``lo_open``) and ``<= hi`` (``< hi`` with
    ``hi_open``) where given."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name}: expected a real number, got {type(value).__name__} {value!r}")
    try:
        v = float(value)
    except OverflowError:  # an int beyond float64
        if not finite:
            raise ValueError(f"{name}: expected a finite number, got an int of {int(value).bit_length()} bits") from None
        v = math.inf
    if finite and not math.isfinite(v):
        raise ValueError(f"{name}: expected a finite number, got {value!r}")
    if lo is not None and (v <= lo if lo_open else v < lo):
        raise ValueError(f"{name}: expected a number {'>' if lo_open else '>='} {lo:g}, got {value!r}")
    if hi is not None and (v >= hi if hi_open else v > hi):
        raise ValueError(f"{name}: expected a number {'<' if hi_open else '<='} {hi:g}, got {value!r}")
    return v


def integer(name: str, value: Any, lo: int, hi: int | None = None) -> int:
    """An int (numpy's too; not bool, not float) in ``lo..hi`` (no upper bound without ``hi``)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name}: expected an int, got {type(value).__name__} {value!r}")
    v = int(value)
    if v < lo or (hi is not None and v > hi):
        bound = f"at least {lo}" if hi is None else f"in {lo}..{hi}"
        raise ValueError(f"{name}: expected an int {bound}, got {v}")
    return v


def reals(name: str, value: Any, n: int, *, inf_ok: bool = False) -> tuple[float, ...]:
    """``n`` real numbers, finite (or ±inf too with ``inf_ok``; never NaN)."""
    try:
        arr = np.asarray(value)
    except ValueError as exc:
        raise ValueError(f"{name}: expected {n} real numbers, got {value!r}") from exc
    if arr.dtype.kind not in "iuf":
        raise TypeError(f"{name}: expected real numbers, got {arr.dtype} ({value!r})")
    if arr.shape != (n,):
        raise ValueError(f"{name}: expected {n} values, got shape {arr.shape} ({value!r})")
    arr = arr.astype(np.float64)
    if np.isnan(arr).any() if inf_ok else not np.isfinite(arr).all():
        raise ValueError(f"{name}: expected {'numbers (±inf allowed, not NaN)' if inf_ok else 'finite values'}, got {value!r}")
    return tuple(float(v) for v in arr)


def real_array(name: str, value: ArrayLike, max_abs: float | None = MAX_ABS, *, copy: bool = False) -> NDArray[np.float64]:
    """``value`` as float64, refusing non-real dtypes, ragged nesting, NaN, inf and (unless
    ``max_abs`` is None) values beyond ``max_abs``. ``copy=True`` always copies, so the caller's
    buffer is never kept."""
    try:
        raw = np.asarray(value)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{name}: expected a rectangular array of real numbers ({exc})") from exc
    if raw.dtype.kind not in "iuf":
        raise TypeError(f"{name}: expected real numbers, got dtype {raw.dtype}")
    arr = np.array(raw, dtype=np.float64) if copy else raw.astype(np.float64)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: expected finite values, got NaN or infinity")
    if max_abs is not None and arr.size and float(np.max(np.abs(arr))) > max_abs:
        raise ValueError(f"{name}: expected values of a physical size (|x| <= {max_abs:g}), got {np.max(np.abs(arr)):g}")
    return arr


def samples(name: str, seconds: float, fs_hz: float) -> int:
    """``round(seconds * fs_hz)``, refused beyond :data:`MAX_SAMPLES`."""
    n = seconds * fs_hz
    if not n <= MAX_SAMPLES:
        raise ValueError(
            f"{name}: {seconds:g} s at {fs_hz:g} Hz is {n:.4g} samples, more than the "
            f"{MAX_SAMPLES} an identification run may take"
        )
    return int(round(n))


def vec3(name: str, value: ArrayLike, *, positive: bool = False) -> tuple[float, float, float]:
    """Three finite real numbers (positive ones with ``positive``)."""
    arr = np.asarray(value)
    if arr.dtype.kind not in "biuf":
        raise TypeError(f"{name}: expected 3 real numbers, got dtype {arr.dtype}")
    arr = arr.astype(np.float64)
    if arr.shape != (3,):
        raise ValueError(f"{name}: expected shape (3,), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: expected finite values, got {arr.tolist()}")
    if positive and not np.all(arr > 0):
        raise ValueError(f"{name}: expected positive values, got {arr.tolist()}")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


def points(name: str, value: ArrayLike) -> NDArray[np.float64]:
    """At least one point, shape (N, 3), finite and of a physical size, as C-ordered float64."""
    arr = np.asarray(value)
    if arr.dtype.kind not in "biuf":
        raise TypeError(f"{name}: expected real points, got dtype {arr.dtype}")
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name}: expected points of shape (N, 3), got {arr.shape}")
    if arr.shape[0] == 0:
        raise ValueError(f"{name}: expected at least one point, got shape {arr.shape}")
    arr = np.ascontiguousarray(arr, dtype=np.float64)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: points must be finite (found NaN or infinity)")
    if np.abs(arr).max() > MAX_ABS:
        raise ValueError(f"{name}: points beyond |x| = {MAX_ABS:g} (no physical length in µm or mm; their squares overflow float64)")
    return arr


def prior(name: str, value: tuple[float, float] | None) -> tuple[float, float] | None:
    """A Gaussian prior ``(mean, sigma)``: a finite mean > 0, a finite sigma >= 0 (0: held)."""
    if value is None:
        return None
    try:
        mean, sigma = (float(v) for v in value)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name}: expected (mean, sigma), got {value!r}") from exc
    if not (math.isfinite(mean) and mean > 0 and math.isfinite(sigma) and sigma >= 0):
        raise ValueError(f"{name}: expected a positive finite mean and a finite sigma >= 0 (0: held), got {value!r}")
    return (mean, sigma)


def increasing(name: str, values: ArrayLike, *, flatten: bool = False) -> NDArray[np.float64]:
    """Grid nodes: a non-empty 1-D array (any shape, read flat, with ``flatten``) of finite,
    strictly increasing real numbers, as float64."""
    try:
        arr = np.asarray(values)
    except ValueError as exc:  # ragged nesting
        raise ValueError(f"{name}: expected a flat sequence of real numbers ({exc})") from exc
    if arr.dtype.kind not in "iuf":
        raise TypeError(f"{name}: expected real numbers, got dtype {arr.dtype}")
    arr = arr.astype(np.float64)
    if flatten:
        arr = arr.ravel()
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"{name}: expected at least one grid node in a 1-D array, got shape {arr.shape}")
    if not np.isfinite(arr).all() or (np.diff(arr) <= 0).any():
        raise ValueError(f"{name}: expected finite, strictly increasing values, got {arr.tolist()}")
    return arr


def instance(name: str, value: Any, kind: type[T], *, label: str | None = None, default: T | None = None) -> T:
    """``value`` if it is a ``kind`` (``default`` for None, where a default is given); else a
    TypeError naming ``name`` and ``label`` (the kind's name unless given)."""
    if value is None and default is not None:
        return default
    if not isinstance(value, kind):
        what = label or kind.__name__
        article = "an" if what[0].lower() in "aeiou" else "a"
        none = " or None" if default is not None else ""
        raise TypeError(f"{name}: expected {article} {what}{none}, got {type(value).__name__}")
    return value
