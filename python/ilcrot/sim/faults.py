"""Seeded fault injection between the kinematic ILC and its tip sensor.

:class:`FaultySensor` wraps any :class:`~ilcrot.sim.sensors.TipSensor` and spoils its scans as a
:class:`FaultPlan` says: outliers (a scan off by 0.5-2 mm), lost scans
(:class:`ilcrot.oct.ToolNotFound`), a burst of extra noise over a window of scans, a
registration that is off by a rotation, and servo saturation (the plant clamps a joint before
the scanner sees it: the robot does not go where it was commanded). It logs every scan's
command (:attr:`FaultySensor.commands`), every motion without a scan (:attr:`FaultySensor.moves`,
the loop's approaches) and every fault it injected, so a campaign can check the commands
against the joint limits independently of the ILC's own bookkeeping.

The fault draws come from their own generator, seeded by ``[plan.seed, 0xFA17]`` (so a plan and
a :class:`~ilcrot.sim.sensors.DirectSensor` given the same seed still draw independent streams),
and every scan draws the same variables in the same order whatever happens, so the stream is a
function of the seed and the scan number alone. :meth:`FaultySensor.get_state` covers that
generator, the logs and the inner sensor: a killed and resumed run continues the same stream.

:func:`ilcrot.experiments.fault_scenarios.fault_scenarios` names the faults a campaign draws from.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ilcrot._internal.validate import integer as _int
from ilcrot._internal.validate import real as _real
from ilcrot._internal.validate import reals as _reals
from ilcrot.hardware import can_move
from ilcrot.oct import ToolNotFound
from ilcrot.sim.stage import joints as _joints
from ilcrot.sim.stage import rotation as _rotation

__all__ = ["FaultPlan", "FaultySensor"]

#: Second seed word of the fault stream: independent of the sensors' own streams.
FAULT_STREAM_TAG = 0xFA17


def _fraction(name: str, value: Any) -> float:
    v = _real(name, value, lo=0.0)
    if v > 1.0:
        raise ValueError(f"{name}: expected a probability in [0, 1], got {value!r}")
    return v


def _saturation(value: Any) -> tuple[tuple[int, float, float], ...]:
    """Normalise None | (j, lo, hi) | [(j, lo, hi), ...] | {j: (lo, hi)} to sorted triples."""
    if value is None:
        return ()
    if isinstance(value, Mapping):
        items = [(j, *_reals(f"saturation[{j!r}]", b, 2)) for j, b in value.items()]
    elif isinstance(value, (tuple, list)):
        triple = len(value) == 3 and not isinstance(value[0], (tuple, list, np.ndarray))
        items = [tuple(value)] if triple else [tuple(t) for t in value]
    else:
        raise TypeError(f"saturation: expected (joint, lower, upper), a list of them or a mapping, got {value!r}")
    out: dict[int, tuple[int, float, float]] = {}
    for item in items:
        if len(item) != 3:
            raise ValueError(f"saturation: expected (joint, lower, upper) triples, got {item!r}")
        j = _int("saturation joint", item[0], 0)
        if j > 3:
            raise ValueError(f"saturation: expected a joint index 0..3, got {j}")
        lo, hi = _reals(f"saturation bounds of joint {j}", item[1:], 2)
        if lo > hi:
            raise ValueError(f"saturation: joint {j} has lower {lo} > upper {hi}")
        if j in out:
            raise ValueError(f"saturation: joint {j} given twice")
        out[j] = (j, lo, hi)
    return tuple(out[j] for j in sorted(out))


@dataclass(frozen=True)
class FaultPlan:
    """What to spoil and how often; all zero / None (the default) spoils nothing.

    Attributes
    ----------
    outlier_fraction : float
        Probability that a scan is an outlier (the campaign uses 0.05).
    outlier_mm : (float, float)
        Range (mm) of an outlier's offset magnitude, drawn uniformly; its direction is uniform
        on the sphere.
    lost_fraction : float
        Probability that a scan raises :class:`ilcrot.oct.ToolNotFound`.
    burst_start : int, optional
        First scan (0-based count of scans) of a burst of extra noise; None: no burst.
    burst_length : int
        Scans in the burst: scans ``burst_start .. burst_start + burst_length - 1``.
    burst_noise_um : float
        Standard deviation per axis (µm) of the isotropic Gaussian noise added during the burst.
    burst_lost_fraction : float
        Probability that a scan inside the burst is lost (the larger of this and
        ``lost_fraction`` applies there): lost scans during a noise burst.
    registration_deg : float
        Every measured tip is rotated by this angle (degrees, 0-180) about a unit axis drawn
        from ``seed``, about ``registration_pivot_mm``: the registration is off by that rotation.
    registration_pivot_mm : (float, float, float)
        Pivot of that rotation (mm, robot frame); the default is the RCM.
    saturation : triple, list of triples or mapping, optional
        ``(joint, lower, upper)`` (rad or mm) per saturated joint, or ``{joint: (lower, upper)}``;
        the plant clamps that joint of every command to ``[lower, upper]`` before the inner
        sensor sees it. Stored as sorted ``(joint, lower, upper)`` triples.
    seed : int
        Seed of the fault stream and of the registration axis.
    """

    outlier_fraction: float = 0.0
    outlier_mm: tuple[float, float] = (0.5, 2.0)
    lost_fraction: float = 0.0
    burst_start: int | None = None
    burst_length: int = 8
    burst_noise_um: float = 50.0
    burst_lost_fraction: float = 0.0
    registration_deg: float = 0.0
    registration_pivot_mm: tuple[float, float, float] = (0.0, 0.0, 0.0)
    saturation: Any = None
    seed: int = 0

    def __post_init__(self) -> None:
        put = object.__setattr__
        put(self, "outlier_fraction", _fraction("outlier_fraction", self.outlier_fraction))
        lo, hi = _reals("outlier_mm", self.outlier_mm, 2)
        if not 0.0 <= lo <= hi:
            raise ValueError(f"outlier_mm: expected 0 <= low <= high, got {self.outlier_mm!r}")
        put(self, "outlier_mm", (lo, hi))
        put(self, "lost_fraction", _fraction("lost_fraction", self.lost_fraction))
        if self.burst_start is not None:
            put(self, "burst_start", _int("burst_start", self.burst_start, 0))
        put(self, "burst_length", _int("burst_length", self.burst_length, 1))
        put(self, "burst_noise_um", _real("burst_noise_um", self.burst_noise_um, lo=0.0))
        put(self, "burst_lost_fraction", _fraction("burst_lost_fraction", self.burst_lost_fraction))
        deg = _real("registration_deg", self.registration_deg, lo=0.0)
        if deg > 180.0:
            raise ValueError(f"registration_deg: expected an angle in [0, 180], got {self.registration_deg!r}")
        put(self, "registration_deg", deg)
        put(self, "registration_pivot_mm", _reals("registration_pivot_mm", self.registration_pivot_mm, 3))
        put(self, "saturation", _saturation(self.saturation))
        put(self, "seed", _int("seed", self.seed, 0))

    def in_burst(self, scan: int) -> bool:
        """Whether scan number ``scan`` (0-based) falls in the burst window."""
        return self.burst_start is not None and self.burst_start <= scan < self.burst_start + self.burst_length

    def reached(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """The joints the plant reaches for commands ``q`` (..., 4): the saturated joints
        clamped to their bounds (a new array)."""
        out = np.array(q, dtype=np.float64, copy=True)
        for j, lo, hi in self.saturation:
            out[..., j] = np.clip(out[..., j], lo, hi)
        return out

    def as_dict(self) -> dict[str, Any]:
        """The plan as plain JSON-ready values (``FaultPlan(**plan.as_dict()) == plan``)."""
        d = asdict(self)
        d["outlier_mm"] = list(self.outlier_mm)
        d["registration_pivot_mm"] = list(self.registration_pivot_mm)
        d["saturation"] = [list(t) for t in self.saturation]
        return d


class FaultySensor:
    """A :class:`~ilcrot.sim.sensors.TipSensor` that spoils the scans of ``inner`` per ``plan``.

    Per call of :meth:`measure`: the command is logged in :attr:`commands`, the scan is counted
    and its fault variables drawn (lost?, outlier?, outlier size and direction, burst noise: in
    that order, always); the plant clamps the saturated joints; ``inner`` measures at the
    clamped joints; a lost scan then raises :class:`~ilcrot.oct.ToolNotFound`; otherwise the
    tip is rotated by the registration error and offset by the outlier and the burst noise.
    Every fault is appended to :attr:`injected` as ``{"scan", "kind", "magnitude"}`` (kind
    ``"outlier"`` or ``"burst"``: offset norm in mm; ``"saturated"``: ``|commanded - clamped|``
    in the joint's unit, with ``"joint"``; ``"lost"``: 0). The registration error is systematic
    and not logged per scan (see :attr:`registration_rotation`).

    Parameters
    ----------
    inner : TipSensor
        The sensor measuring the (clamped) plant, e.g. ``DirectSensor`` or ``SimulatedOct``.
    plan : FaultPlan, optional
        What to inject; default ``FaultPlan()`` (nothing).
    """

    def __init__(self, inner: Any, plan: FaultPlan | None = None) -> None:
        if not callable(getattr(inner, "measure", None)):
            raise TypeError(f"inner: expected a TipSensor with measure(q), got {type(inner).__name__}")
        plan = FaultPlan() if plan is None else plan
        if not isinstance(plan, FaultPlan):
            raise TypeError(f"plan: expected a FaultPlan, got {type(plan).__name__}")
        self.inner = inner
        self.plan = plan
        axis = np.random.default_rng([plan.seed, FAULT_STREAM_TAG, 1]).standard_normal(3)
        #: Unit axis (robot frame) of the registration error.
        self.registration_axis: NDArray[np.float64] = axis / np.linalg.norm(axis)
        #: The rotation every measured tip is turned by, about ``plan.registration_pivot_mm``.
        self.registration_rotation: NDArray[np.float64] = _rotation(math.radians(plan.registration_deg) * self.registration_axis)
        self._pivot = np.asarray(plan.registration_pivot_mm, dtype=np.float64)
        self._rng = np.random.default_rng([plan.seed, FAULT_STREAM_TAG])
        self.scans = 0
        self.commands: list[NDArray[np.float64]] = []
        self.moves: list[NDArray[np.float64]] = []
        self.injected: list[dict[str, Any]] = []

    @property
    def stats(self) -> Any:
        """The inner sensor's :class:`~ilcrot.sim.sensors.ScanStats` (AttributeError if it has none)."""
        return self.inner.stats

    def measure(self, q: ArrayLike) -> NDArray[np.float64]:
        """One scan at ``q`` (4,) through the faults; the tip (3,) in mm, robot frame.

        Raises
        ------
        ToolNotFound
            A lost scan (planned), after the inner sensor scanned.
        ValueError
            Whatever the inner sensor raises (e.g. ``ScanRejected``).
        """
        qq = _joints(q)
        self.commands.append(qq.copy())
        scan = self.scans
        self.scans += 1
        p, rng = self.plan, self._rng
        # one draw whatever the window, so the stream stays a function of the scan number
        lost = rng.random() < (max(p.lost_fraction, p.burst_lost_fraction) if p.in_burst(scan) else p.lost_fraction)
        outlier = rng.random() < p.outlier_fraction
        size = rng.uniform(*p.outlier_mm)
        direction = rng.standard_normal(3)
        burst = rng.standard_normal(3) * (p.burst_noise_um * 1e-3)
        plant = p.reached(qq)
        for j, _, _ in p.saturation:
            if plant[j] != qq[j]:
                self._log(scan, "saturated", abs(qq[j] - plant[j]), joint=j)
        tip = np.asarray(self.inner.measure(plant), dtype=np.float64)
        if lost:
            self._log(scan, "lost", 0.0)
            raise ToolNotFound(f"q={np.round(qq, 6).tolist()}: scan {scan} lost the tool (injected fault)")
        tip = self.registration_rotation @ (tip - self._pivot) + self._pivot
        if outlier:
            offset = size * direction / np.linalg.norm(direction)
            tip = tip + offset
            self._log(scan, "outlier", size)
        if p.in_burst(scan):
            tip = tip + burst
            self._log(scan, "burst", float(np.linalg.norm(burst)))
        return tip

    def move(self, q: ArrayLike) -> None:
        """A motion without a scan, passed to the inner sensor through the saturation (and
        logged in :attr:`moves`); nothing happens if the inner sensor cannot move without a scan."""
        qq = _joints(q)
        self.moves.append(qq.copy())
        if can_move(self.inner):
            self.inner.move(self.plan.reached(qq))

    def _log(self, scan: int, kind: str, magnitude: float, **extra: Any) -> None:
        self.injected.append({"scan": scan, "kind": kind, "magnitude": float(magnitude), **extra})

    def counts(self) -> dict[str, int]:
        """Injected faults per kind (every kind present, zeros included)."""
        out = dict.fromkeys(("outlier", "lost", "burst", "saturated"), 0)
        for f in self.injected:
            out[f["kind"]] += 1
        return out

    def get_state(self) -> dict[str, Any]:
        """What continuing the same fault stream needs (JSON-ready): the plan, the fault
        generator, the scan count, both logs and the inner sensor's ``get_state()`` (None if it
        has none)."""
        inner_get = getattr(self.inner, "get_state", None)
        return {
            "kind": "faulty",
            "plan": self.plan.as_dict(),
            "rng": self._rng.bit_generator.state,
            "scans": self.scans,
            "commands": [c.tolist() for c in self.commands],
            "moves": [m.tolist() for m in self.moves],
            "injected": [dict(f) for f in self.injected],
            "inner": inner_get() if callable(inner_get) else None,
        }

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`get_state` saved (ValueError if it is another sensor's or was
        saved under another plan)."""
        if not isinstance(state, dict) or state.get("kind") != "faulty":
            raise ValueError("state: expected the dict FaultySensor.get_state returns")
        if state.get("plan") != self.plan.as_dict():
            raise ValueError(f"state: saved under the plan {state.get('plan')!r}, this sensor has {self.plan.as_dict()!r}")
        inner_state = state.get("inner")
        inner_set = getattr(self.inner, "set_state", None)
        if inner_state is not None and not callable(inner_set):
            raise ValueError("state: holds an inner sensor state, but the inner sensor has no set_state()")
        try:
            rng = np.random.default_rng([self.plan.seed, FAULT_STREAM_TAG])
            rng.bit_generator.state = state["rng"]
            scans = _int("state scans", state["scans"], 0)
            commands = [np.asarray(c, dtype=np.float64).reshape(4) for c in state["commands"]]
            moves = [np.asarray(m, dtype=np.float64).reshape(4) for m in state.get("moves", [])]
            injected = [dict(f) for f in state["injected"]]
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"state: expected the dict FaultySensor.get_state returns ({exc!r})") from exc
        if inner_state is not None and callable(inner_set):
            inner_set(inner_state)
        self._rng, self.scans, self.commands, self.moves, self.injected = rng, scans, commands, moves, injected

    def __repr__(self) -> str:
        return f"FaultySensor(inner={self.inner!r}, scans={self.scans}, injected={self.counts()})"
