"""Argument checks shared by the Python modules: each returns the value as a plain Python type
or raises TypeError (wrong type) / ValueError (wrong value) with a message that starts with the
argument's name and says what was expected."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["integer", "real", "reals"]


def real(name: str, value: Any, *, lo: float | None = None, lo_open: bool = False, hi: float | None = None) -> float:
    """A finite real number, ``>= lo`` (``> lo`` with ``lo_open``) if ``lo`` is given, and
    ``<= hi`` if ``hi`` is."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name}: expected a real number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name}: expected a finite number, got {value!r}")
    if lo is not None and (v <= lo if lo_open else v < lo):
        raise ValueError(f"{name}: expected a number {'>' if lo_open else '>='} {lo}, got {value!r}")
    if hi is not None and v > hi:
        raise ValueError(f"{name}: expected a number <= {hi:g}, got {value!r}")
    return v


def integer(name: str, value: Any, lo: int, hi: int | None = None) -> int:
    """An int (not a bool) ``>= lo`` (and ``<= hi`` if given)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name}: expected an int, got {value!r}")
    if value < lo:
        raise ValueError(f"{name}: expected an int >= {lo}, got {value!r}")
    if hi is not None and value > hi:
        raise ValueError(f"{name}: expected an int <= {hi}, got {value!r}")
    return int(value)


def reals(name: str, value: Any, n: int, *, inf_ok: bool = False) -> tuple[float, ...]:
    """``n`` real numbers, finite (or ±inf too with ``inf_ok``; never NaN)."""
    try:
        arr = np.asarray(value)
    except ValueError as exc:
        raise ValueError(f"{name}: expected {n} real numbers, got {value!r}") from exc
    if arr.dtype.kind not in "iuf":
        raise TypeError(f"{name}: expected real numbers, got {value!r}")
    arr = arr.astype(np.float64)
    bad = np.isnan(arr).any() if inf_ok else not np.isfinite(arr).all()
    if arr.shape != (n,) or bad:
        raise ValueError(f"{name}: expected {n} {'numbers (±inf allowed)' if inf_ok else 'finite numbers'}, got {value!r}")
    return tuple(float(v) for v in arr)
