"""Argument checks of the OCT entry points: each names the argument and what was expected."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray



#: Largest coordinate accepted: squares and sums of squares of points stay finite in float64.
_HUGE = 1e150
_F32_MAX = float(np.finfo(np.float32).max)


def _real(value: Any, name: str) -> float:
    """A real scalar (int or float, not bool), or a TypeError naming ``name``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name}: expected a real number, got {type(value).__name__}")
    try:
        return float(value)
    except OverflowError:
        raise ValueError(f"{name}: expected a finite number, got an int of {int(value).bit_length()} bits") from None


def _vec3(value: ArrayLike, name: str, *, positive: bool = False) -> tuple[float, float, float]:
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


def _points(points: ArrayLike, name: str) -> NDArray[np.float64]:
    arr = np.asarray(points)
    if arr.dtype.kind not in "biuf":
        raise TypeError(f"{name}: expected real points, got dtype {arr.dtype}")
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name}: expected points of shape (N, 3), got {arr.shape}")
    if arr.shape[0] == 0:
        raise ValueError(f"{name}: expected at least one point, got shape {arr.shape}")
    arr = np.ascontiguousarray(arr, dtype=np.float64)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: points must be finite (found NaN or infinity)")
    if np.abs(arr).max() > _HUGE:
        raise ValueError(f"{name}: points beyond |x| = {_HUGE:g} (no physical length in µm or mm; their squares overflow float64)")
    return arr


def _volume(volume: ArrayLike) -> NDArray[np.float32] | NDArray[np.uint8] | NDArray[np.uint16]:
    """A volume the core reads: float32, uint8 and uint16 as they are (native byte order),
    any other real dtype cast to float32 (keeping the memory order)."""
    arr = np.asarray(volume)
    if arr.dtype.kind not in "biuf":
        raise TypeError(f"volume: expected a real array castable to float32, got dtype {arr.dtype}")
    if arr.ndim != 3:
        raise ValueError(f"volume: expected a 3-D array (nx, ny, nz), got shape {arr.shape}")
    if arr.size == 0:
        raise ValueError(f"volume: expected a non-empty volume, got shape {arr.shape}")
    if arr.dtype.kind == "u" and arr.dtype.itemsize in (1, 2) and arr.dtype.isnative:
        return arr  # 8- and 16-bit log intensity: read without a conversion
    # astype keeps the memory order (order="K") and does not copy float32 input.
    with np.errstate(over="ignore"):
        out = arr.astype(np.float32, copy=False)
    if arr.dtype.kind == "f" and arr.dtype.itemsize > 4 and not np.isfinite(out).all() and (np.isinf(out) & np.isfinite(arr)).any():
        raise ValueError(f"volume: finite samples beyond float32's range (|x| > {_F32_MAX:.4g}) would become infinite; expected dB values")
    return out


def _prior(value: tuple[float, float] | None, name: str) -> tuple[float, float] | None:
    if value is None:
        return None
    try:
        mean, sigma = (float(v) for v in value)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name}: expected (mean, sigma), got {value!r}") from exc
    if not (math.isfinite(mean) and mean > 0 and math.isfinite(sigma) and sigma >= 0):
        raise ValueError(f"{name}: expected a positive finite mean and a finite sigma >= 0 (0: held), got {value!r}")
    return (mean, sigma)


# --- geometry -------------------------------------------------------------------------------


