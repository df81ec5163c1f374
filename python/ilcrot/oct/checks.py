"""The OCT volume's own check: which sample types the core reads as they are. Scalars, vectors
and points are checked by :mod:`ilcrot._internal.validate`."""

from __future__ import annotations


import numpy as np
from numpy.typing import ArrayLike, NDArray

_F32_MAX = float(np.finfo(np.float32).max)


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
