"""From the learned joint table to the continuous trajectory q*(t) (paper, end of "Kinematic
Loop Implementation": "the final updated joint values at each increment are interpolated
through bilinear interpolation over the insertion value and the rotation angle").

:class:`JointTable` holds the corrected joints on the (depth, roll) grid and interpolates them,
bilinearly as the paper does (C⁰) or with the C¹ bicubic Hermite (finite-difference slopes),
in Rust. :func:`joint_trajectory` samples it along a sinusoidal roll with a simultaneous
insertion: a (4, n) reference in rad and mm, time on the last axis, ready for the dynamic ILC.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ilcrot import _core
from ilcrot._internal.validate import increasing
from ilcrot._internal.validate import real as _real

__all__ = ["JointTable", "joint_trajectory"]

Interpolation = Literal["bilinear", "hermite"]


def _method(method: str) -> bool:
    if method not in ("bilinear", "hermite"):
        raise ValueError(f"method: expected 'bilinear' or 'hermite', got {method!r}")
    return method == "hermite"


@dataclass(frozen=True)
class JointTable:
    """Joints on the (depth, roll) grid: ``q[i, j]`` = (q1, q2, q3, q4) at ``depth_mm[i]``,
    ``roll_rad[j]``.

    ``depth_mm`` is the insertion beyond home (q3 − q3_home before learning) and ``roll_rad``
    the roll beyond home (q4 − q4_home); both strictly increasing.
    """

    depth_mm: NDArray[np.float64]
    roll_rad: NDArray[np.float64]
    q: NDArray[np.float64]

    def __post_init__(self) -> None:
        d = increasing("depth_mm", self.depth_mm)
        r = increasing("roll_rad", self.roll_rad)
        q = np.asarray(self.q, dtype=np.float64)
        if q.shape != (d.size, r.size, 4):
            raise ValueError(f"q: expected shape ({d.size}, {r.size}, 4), got {q.shape}")
        if not np.isfinite(q).all():
            raise ValueError("q: expected finite joint values")
        object.__setattr__(self, "depth_mm", d)
        object.__setattr__(self, "roll_rad", r)
        object.__setattr__(self, "q", np.ascontiguousarray(q))

    def interpolate(self, depth_mm: ArrayLike, roll_rad: ArrayLike, method: Interpolation = "bilinear") -> NDArray[np.float64]:
        """Joints at (depth, roll) pairs: scalars give (4,), arrays (n,) give (4, n).

        Parameters
        ----------
        depth_mm, roll_rad : float or (n,) array
            Queries within the grid (no extrapolation).
        method : {"bilinear", "hermite"}
            The paper's bilinear (C⁰) or bicubic Hermite with finite-difference slopes (C¹).
            Both reproduce the table at its nodes.

        Raises
        ------
        ValueError
            A query outside the grid (the message names the value and the range), mismatched
            lengths, or NaN.
        """
        hermite = _method(method)
        d = np.asarray(depth_mm, dtype=np.float64)
        r = np.asarray(roll_rad, dtype=np.float64)
        scalar = d.ndim == 0 and r.ndim == 0
        d1, r1 = np.atleast_1d(d).ravel(), np.atleast_1d(r).ravel()
        if d1.shape != r1.shape:
            raise ValueError(f"roll_rad: expected as many values as depth_mm ({d1.size}), got {r1.size}")
        out = _core.interpolate_table(
            self.depth_mm.tolist(), self.roll_rad.tolist(), self.q, np.ascontiguousarray(d1), np.ascontiguousarray(r1), hermite
        )
        return out[:, 0] if scalar else out


def joint_trajectory(
    table: JointTable,
    *,
    duration_s: float = 10.0,
    fs_hz: float = 1000.0,
    roll_amplitude_deg: float = 100.0,
    roll_center_deg: float = 100.0,
    roll_frequency_hz: float = 0.5,
    depth_start_mm: float = 0.0,
    depth_end_mm: float | None = None,
    insertion: Literal["linear", "min_jerk"] = "linear",
    method: Interpolation = "hermite",
    fade_s: float = 0.0,
) -> NDArray[np.float64]:
    """The corrected joint trajectory q*(t) of a sinusoidal roll with a simultaneous insertion.

    roll(t) = centre − amplitude·cos(2π f t) (it starts at rest at the lowest roll, the
    reference pose of the grid when centre = amplitude), depth(t) goes from ``depth_start_mm``
    to ``depth_end_mm`` (linear or minimum-jerk), and q1..q4 come from the table at
    (depth(t), roll(t)).

    Parameters
    ----------
    table : JointTable
        The learned joints (``KinematicRun.table()``).
    duration_s, fs_hz : float
        Length (s) and sample rate (Hz); ``n = round(duration_s * fs_hz) + 1`` samples.
    roll_amplitude_deg, roll_center_deg, roll_frequency_hz : float
        The roll sinusoid; its range must lie within the table's roll range.
    depth_start_mm, depth_end_mm : float
        Insertion range; ``depth_end_mm`` defaults to the table's deepest node.
    insertion : {"linear", "min_jerk"}
        Depth profile: constant speed (the paper) or minimum-jerk (zero speed at both ends).
    method : {"bilinear", "hermite"}
        Interpolation (default C¹ Hermite, so the joint velocities are continuous).
    fade_s : float
        Minimum-jerk fade-in and fade-out of the roll's swing, s (0: none). The roll then
        starts and ends at rest at its lowest angle with no step in acceleration, which a
        lagging servo (and the dynamic ILC learning it) cannot follow; ``2 * fade_s`` must not
        exceed ``duration_s``.

    Returns
    -------
    (4, n) ndarray
        q1, q2 (rad), q3 (mm), q4 (rad); time on the last axis, sample k at t = k / fs_hz.

    Raises
    ------
    ValueError
        Non-positive duration or rate, or a roll or depth range that leaves the table (the
        message names the argument).
    """
    if not isinstance(table, JointTable):
        raise TypeError(f"table: expected a JointTable, got {type(table).__name__}")
    duration = _real("duration_s", duration_s, lo=0.0, lo_open=True)
    fs = _real("fs_hz", fs_hz, lo=0.0, lo_open=True)
    amp = math.radians(_real("roll_amplitude_deg", roll_amplitude_deg))
    centre = math.radians(_real("roll_center_deg", roll_center_deg))
    freq = _real("roll_frequency_hz", roll_frequency_hz, lo=0.0, lo_open=True)
    d0 = _real("depth_start_mm", depth_start_mm)
    d1 = float(table.depth_mm[-1]) if depth_end_mm is None else _real("depth_end_mm", depth_end_mm)
    if insertion not in ("linear", "min_jerk"):
        raise ValueError(f"insertion: expected 'linear' or 'min_jerk', got {insertion!r}")
    lo, hi = float(table.roll_rad[0]), float(table.roll_rad[-1])
    slack = 1e-9 * max(1.0, hi - lo)
    if centre - abs(amp) < lo - slack or centre + abs(amp) > hi + slack:
        raise ValueError(
            f"roll_amplitude_deg/roll_center_deg: the roll {math.degrees(centre - abs(amp)):.6g}.."
            f"{math.degrees(centre + abs(amp)):.6g} deg leaves the table's range "
            f"{math.degrees(lo):.6g}..{math.degrees(hi):.6g} deg"
        )
    for name, v in (("depth_start_mm", d0), ("depth_end_mm", d1)):
        if not (table.depth_mm[0] - 1e-9 <= v <= table.depth_mm[-1] + 1e-9):
            raise ValueError(f"{name}: {v} is outside the table's depth range {table.depth_mm[0]}..{table.depth_mm[-1]} mm")
    fade = _real("fade_s", fade_s)
    if fade < 0 or 2 * fade > duration:
        raise ValueError(f"fade_s: expected 0 <= fade_s <= duration_s / 2 = {duration / 2:g}, got {fade_s}")
    n = int(round(duration * fs)) + 1
    t = np.arange(n) / fs
    start = centre - amp
    swing = start + amp * (1.0 - np.cos(2.0 * math.pi * freq * t)) - start
    if fade > 0:
        rise = np.clip(t / fade, 0.0, 1.0)
        fall = np.clip((duration - t) / fade, 0.0, 1.0)
        swing *= (rise**3 * (10 - 15 * rise + 6 * rise**2)) * (fall**3 * (10 - 15 * fall + 6 * fall**2))
    roll = np.clip(start + swing, lo, hi)
    s = t / duration
    if insertion == "min_jerk":
        s = s**3 * (10.0 - 15.0 * s + 6.0 * s**2)
    depth = np.clip(d0 + (d1 - d0) * s, table.depth_mm[0], table.depth_mm[-1])
    return table.interpolate(depth, roll, method=method)
