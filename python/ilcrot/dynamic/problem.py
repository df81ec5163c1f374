"""The problem of the dynamic ILC: the reference ``q*(t)`` to track, the plant that tracks
it (any :class:`ilcrot.hardware.JointServo`), its sampling rate and the actuators' limits."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ilcrot._internal.validate import real, real_array
from ilcrot.hardware import JointServo
from ilcrot.sim.servo import ServoParams

__all__ = ["ActuatorLimits", "DynamicProblem"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class ActuatorLimits:
    """What one actuator can give: position range and top speed (joint units, unit/s)."""

    position_min: float
    position_max: float
    rate_limit: float

    def __post_init__(self) -> None:
        lo = real("position_min", self.position_min)
        hi = real("position_max", self.position_max)
        if not lo < hi:
            raise ValueError(f"position_min: expected below position_max = {hi:g}, got {lo:g}")
        real("rate_limit", self.rate_limit, lo=0.0, lo_open=True)

    @classmethod
    def of(cls, p: ServoParams) -> ActuatorLimits:
        """The limits of a simulated servo."""
        return cls(p.position_min, p.position_max, p.rate_limit)


@dataclass(frozen=True)
class DynamicProblem:
    """The reference to track and the plant that tracks it.

    Parameters
    ----------
    reference : array (n_joints, n)
        ``q*(t)`` in rad (revolute) / mm (prismatic), sampled at ``fs_hz``.
    servo : JointServo
        The robot (or :class:`ilcrot.sim.servo.SimulatedServo`).
    fs_hz : float
        Sampling rate, Hz.
    limits : tuple of ActuatorLimits or None
        Actuator limits per joint; None takes them from the servo's ``params`` if it has them.
    names, units : tuple of str or None
        Joint names and units (``"rad"`` / ``"mm"``); None: from the servo or ``q1..``, rad.
    """

    reference: Array
    servo: JointServo
    fs_hz: float = 1000.0
    limits: tuple[ActuatorLimits, ...] | None = None
    names: tuple[str, ...] | None = None
    units: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        r = real_array("reference", self.reference, copy=True)
        if r.ndim == 1:
            r = r[None, :]
        if r.ndim != 2 or r.shape[0] < 1 or r.shape[1] < 2:
            raise ValueError(f"reference: expected shape (n_joints, n) with n >= 2, got {r.shape}")
        object.__setattr__(self, "reference", r)
        if not callable(getattr(self.servo, "run", None)):
            raise TypeError(f"servo: expected a JointServo with run(u), got {type(self.servo).__name__}")
        real("fs_hz", self.fs_hz, lo=0.0, lo_open=True)
        if self.limits is not None:
            if not isinstance(self.limits, (tuple, list)) or not all(isinstance(x, ActuatorLimits) for x in self.limits):
                raise TypeError(f"limits: expected a tuple of ActuatorLimits (one per joint) or None, got {self.limits!r}")
            object.__setattr__(self, "limits", tuple(self.limits))
        params: Sequence[ServoParams] | None = getattr(self.servo, "params", None)
        nj = r.shape[0]
        if self.limits is None and params is not None:
            object.__setattr__(self, "limits", tuple(ActuatorLimits.of(p) for p in params))
        if self.names is None:
            names = tuple(p.name for p in params) if params else tuple(f"q{i + 1}" for i in range(nj))
            object.__setattr__(self, "names", names)
        if self.units is None:
            units = tuple(p.unit for p in params) if params else ("rad",) * nj
            object.__setattr__(self, "units", units)
        for name in ("names", "units"):
            v = getattr(self, name)
            if isinstance(v, str) or not isinstance(v, (tuple, list)) or not all(isinstance(x, str) for x in v):
                raise TypeError(f"{name}: expected a tuple of str (one per joint) or None, got {v!r}")
            object.__setattr__(self, name, tuple(v))
        for name in ("limits", "names", "units"):
            v = getattr(self, name)
            if v is not None and len(v) != nj:
                raise ValueError(f"{name}: expected one entry per joint ({nj}), got {len(v)}")
        if len(set(self.names or ())) != nj:  # segments find their joint by name
            raise ValueError(f"names: expected distinct joint names, got {self.names!r}")
        if any(u not in ("rad", "mm") for u in self.units or ()):
            raise ValueError(f"units: expected 'rad' or 'mm' per joint, got {self.units!r}")
