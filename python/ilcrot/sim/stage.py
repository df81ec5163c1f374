"""The robot side of the simulated rig that both tip sensors share: the transmission from
commanded to reached joints, the clock, and the OCT-robot drift on it.

:class:`RobotStage` is what a sensor's ``move(q)`` and ``measure(q)`` go through: a move
(only when the command changed) advances the clock by the move time and draws where the joints
land (:mod:`ilcrot.sim.transmission`); a scan advances the clock by the scan time and reads
the drift then (:mod:`ilcrot.sim.drift`). :class:`RigSensor` gives a sensor the error-source
switches of its parts (``without``, ``only``, ``ideal``, ``source_names``), each returning a
new sensor built like the old one with those sources off.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ilcrot import _core
from ilcrot._internal.validate import instance
from ilcrot.robot import Robot
from ilcrot.sim.drift import DriftState, OctDrift, RigTiming, SimClock
from ilcrot.sim.transmission import JointTransmission, Transmission

__all__ = ["RigSensor", "RobotStage", "ScanStats"]


@dataclass
class ScanStats:
    """Counts of what a sensor did: scans taken, retries, and rejections with their reasons."""

    scans: int = 0
    retries: int = 0
    survey_scans: int = 0
    rejected: int = 0
    moves: int = 0
    reasons: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        """The counts as a plain dict (for JSON)."""
        return {
            "scans": self.scans,
            "retries": self.retries,
            "survey_scans": self.survey_scans,
            "rejected": self.rejected,
            "moves": self.moves,
            "reasons": self.reasons[-20:],
        }

    def get_state(self) -> dict[str, Any]:
        """Every count, including all reasons (JSON-ready), for :meth:`set_state`."""
        return {**self.as_dict(), "reasons": list(self.reasons)}

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore the counts saved by :meth:`get_state`."""
        try:
            self.scans = int(state["scans"])
            self.retries = int(state["retries"])
            self.survey_scans = int(state["survey_scans"])
            self.rejected = int(state["rejected"])
            self.moves = int(state.get("moves", 0))
            self.reasons = [str(r) for r in state["reasons"]]
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"state: expected the dict ScanStats.get_state returns ({exc!r})") from exc


def joints(q: ArrayLike) -> NDArray[np.float64]:
    """``q`` checked as one pose of the IRISS: a new (4,) float64 array."""
    arr = np.asarray(q)
    if arr.dtype.kind not in "iuf":
        raise TypeError(f"q: expected real joint values, got dtype {arr.dtype}")
    if arr.shape != (4,):
        raise ValueError(f"q: expected shape (4,), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError("q: expected finite joint values")
    return arr.astype(np.float64)


def check_robot(name: str, robot: Any) -> Robot:
    """``robot`` checked as a 4-joint :class:`~ilcrot.Robot`."""
    if not isinstance(robot, Robot):
        raise TypeError(f"{name}: expected an ilcrot.Robot, got {type(robot).__name__}")
    if robot.n_joints != 4:
        raise ValueError(f"{name}: expected a 4-joint robot (q1, q2, q3, q4), got {robot.n_joints}")
    return robot


def rotation(rotvec: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rodrigues: the rotation matrix of a rotation vector (rad), in the core."""
    return np.asarray(_core.rotation_from_rotvec(np.ascontiguousarray(rotvec, dtype=np.float64)))


class RobotStage:
    """The transmission, the clock and the drift of one rig (see the module docs).

    Parameters
    ----------
    transmission : Transmission
    drift : OctDrift
    timing : RigTiming
    seed : int
        Seeds the transmission's and the drift's streams (each its own).
    """

    def __init__(self, transmission: Transmission | None, drift: OctDrift | None, timing: RigTiming | None, seed: int) -> None:
        self.transmission: Transmission = instance("transmission", transmission, Transmission, label="ilcrot.sim.Transmission", default=Transmission().ideal())
        self.drift: OctDrift = instance("drift", drift, OctDrift, label="ilcrot.sim.OctDrift", default=OctDrift().ideal())
        self.timing: RigTiming = instance("timing", timing, RigTiming, label="ilcrot.sim.RigTiming", default=RigTiming())
        self.clock = SimClock()
        self._joints = JointTransmission(self.transmission, seed)
        self._drift = DriftState(self.drift, self.clock, seed)
        self._cmd: NDArray[np.float64] | None = None

    def move(self, q: NDArray[np.float64]) -> bool:
        """Command ``q``; whether anything moved (a repeated command does not)."""
        if self._cmd is not None and np.array_equal(q, self._cmd):
            return False
        self._cmd = q.copy()
        self._joints.move(q)
        self.clock.advance(self.timing.move_time_s)
        return True

    def reached(self) -> NDArray[np.float64]:
        """Where the joints stand now."""
        return self._joints.reached()

    def scan(self) -> NDArray[np.float64]:
        """One volume's time passes; the drift (µm) at the end of it."""
        self.clock.advance(self.timing.scan_time_s)
        return self._drift.offset_um()

    def get_state(self) -> dict[str, Any]:
        """JSON-ready state of the joints, the drift and the clock."""
        return {"cmd": None if self._cmd is None else self._cmd.tolist(),
                "joints": self._joints.get_state(), "drift": self._drift.get_state()}

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`get_state` saved."""
        try:
            cmd = state["cmd"]
            self._joints.set_state(state["joints"])
            self._drift.set_state(state["drift"])
        except (KeyError, TypeError) as exc:
            raise ValueError(f"state: expected the dict RobotStage.get_state returns ({exc!r})") from exc
        self._cmd = None if cmd is None else np.asarray(cmd, dtype=np.float64).reshape(4)


class RigSensor:
    """The error-source switches of a simulated sensor, over the parts it is built from.

    A subclass keeps its constructor's arguments in ``_args`` and names its parts with
    sources in ``_PARTS`` (argument names whose values have ``without`` / ``source_names``,
    e.g. ``transmission``, ``drift``, ``scanner``); a part left ``None`` is built from its
    default by ``_default_part``.
    """

    _PARTS: tuple[str, ...] = ()
    _args: dict[str, Any]

    def _default_part(self, name: str) -> Any:
        return getattr(self, name)

    def _parts(self) -> dict[str, Any]:
        out = {}
        for name in self._PARTS:
            part = self._args.get(name)
            part = self._default_part(name) if part is None else part
            if callable(getattr(part, "without", None)):
                out[name] = part
        return out

    def source_names(self) -> tuple[str, ...]:
        """The names of the error sources of this sensor's parts."""
        names: list[str] = []
        for part in self._parts().values():
            names.extend(part.source_names())
        return tuple(names)

    def without(self, *sources: str) -> Any:
        """A new sensor, built as this one was (same seed), with the named sources off."""
        unknown = set(sources) - set(self.source_names())
        if unknown:
            raise ValueError(f"sources: unknown {sorted(unknown)}; this sensor has {list(self.source_names())}")
        parts = {name: part.without(*sources) for name, part in self._parts().items()}
        return type(self)(**{**self._args, **parts})

    def only(self, *sources: str) -> Any:
        """A new sensor with every source off but the named ones."""
        return self.without(*(s for s in self.source_names() if s not in sources))

    def ideal(self) -> Any:
        """A new sensor with every error source off."""
        return self.without(*self.source_names())
