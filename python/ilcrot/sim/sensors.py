"""Tip sensors: how the kinematic ILC measures the needle tip (docs/DESIGN.md, "Hardware seam").

The loop only needs :class:`TipSensor`: ``measure(q) -> tip (3,) mm in the robot frame``.
A lab implements it with its own robot, scanner, segmentation and registration; the
simulation provides two:

* :class:`SimulatedOct` (the default, :mod:`ilcrot.sim.oct_sensor`): the paper rig: the true
  robot through the rig's transmission, seen through the drifting OCT-robot transform, a
  volume rendered and its tip extracted, registered back with an estimated registration;
* :class:`DirectSensor`: the true tip plus seeded Gaussian noise (``--measure direct``), for
  fast Monte Carlo studies at a chosen noise floor, with the transmission and the drift as
  options.

Both can ``move(q)`` without a scan, and share the robot side of the rig
(:class:`~ilcrot.sim.stage.RobotStage`).

Units: mm and rad on the robot side, µm (``*_um``) on the OCT side; the registration is the one
place where they meet.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ilcrot._internal.validate import real, reals
from ilcrot.hardware import ScanRejected, TipSensor, check_tip
from ilcrot.robot import Robot
from ilcrot.sim.drift import OctDrift, RigTiming
from ilcrot.sim.oct_sensor import SimulatedOct, default_oct_from_robot
from ilcrot.sim.stage import RigSensor, RobotStage, ScanStats, check_robot, joints
from ilcrot.sim.transmission import Transmission

__all__ = [
    "DirectSensor",
    "ScanRejected",
    "ScanStats",
    "SimulatedOct",
    "TipSensor",
    "check_tip",
    "default_oct_from_robot",
]







def _noise_triple(value: Any) -> tuple[float, float, float]:
    """``noise_um`` as one σ per axis: a number (the same on every axis) or three."""
    if isinstance(value, (tuple, list, np.ndarray)):
        v = reals("noise_um", value, 3)
        if min(v) < 0:
            raise ValueError(f"noise_um: expected 3 values >= 0 (µm per axis), got {v}")
        return (v[0], v[1], v[2])
    n = real("noise_um", value, lo=0.0)
    return (n, n, n)


def _seed_word(seed: Any) -> int:
    """The seed as the first word of the rig's own streams (transmission, drift)."""
    return int(seed) if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool) and seed >= 0 else 0


class DirectSensor(RigSensor):
    """The true tip plus seeded Gaussian noise: ``measure(q) = truth.tip(q) + N(0, noise_um)``.

    By default nothing else: the joints land where commanded and the frame does not drift.
    Give ``transmission`` and ``drift`` (e.g. ``Transmission()`` and ``OctDrift()``, the
    paper rig's) to measure the tip at the joints the robot really reached
    (:mod:`ilcrot.sim.transmission`) and displaced by the OCT-robot drift
    (:mod:`ilcrot.sim.drift`, taken in the robot frame), on a clock advanced by every scan
    and move.

    Parameters
    ----------
    truth : Robot
        The true robot (e.g. ``Robot.iriss(IrissErrors.default())``).
    noise_um : float or (3,) float, default 3.0
        Standard deviation (µm) of the measurement noise, the same on every axis or one per
        axis (x, y, z); 0 gives exact tips.
    seed : int, default 0
        Seed of the noise (and of the transmission's and the drift's own streams); same seed
        and same sequence of calls, same bits.
    transmission : Transmission, optional
        Per-move non-repeatability and backlash; default none.
    drift : OctDrift, optional
        OCT-robot drift; default none.
    timing : RigTiming, optional
        Scan and move times of the clock; default ``RigTiming()``.
    """

    _PARTS = ("transmission", "drift")

    def __init__(self, truth: Robot, noise_um: float | tuple[float, float, float] = 3.0, seed: int = 0, *,
                 transmission: Transmission | None = None, drift: OctDrift | None = None,
                 timing: RigTiming | None = None) -> None:
        self.truth = check_robot("truth", truth)
        triple = _noise_triple(noise_um)
        self.noise_um: float | tuple[float, float, float] = triple[0] if len(set(triple)) == 1 and not isinstance(noise_um, (tuple, list, np.ndarray)) else triple
        self._noise_mm = np.asarray(triple) * 1e-3
        if isinstance(seed, (bool, np.bool_, float, str, bytes)):
            raise TypeError(f"seed: expected a non-negative int, got {seed!r}")
        try:
            self._rng = np.random.default_rng(seed)
        except (TypeError, ValueError) as exc:
            raise type(exc)(f"seed: expected a non-negative int, got {seed!r} ({exc})") from exc
        self._seed = int(seed) if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool) else None
        self.stage = RobotStage(transmission, drift, timing, _seed_word(seed))
        self._args = {"truth": truth, "noise_um": noise_um, "seed": seed, "transmission": transmission,
                      "drift": drift, "timing": timing}
        self.stats = ScanStats()

    def _default_part(self, name: str) -> Any:
        return getattr(self.stage, name)

    def move(self, q: ArrayLike) -> None:
        """Move to ``q`` without a scan (e.g. to approach a point from one side)."""
        if self.stage.move(joints(q)):
            self.stats.moves += 1

    def measure(self, q: ArrayLike) -> NDArray[np.float64]:
        """The true tip at the joints reached for ``q``, plus drift and noise (mm, robot frame)."""
        self.move(q)
        self.stats.scans += 1
        drift_mm = self.stage.scan() * 1e-3
        tip = np.asarray(self.truth.tip(self.stage.reached()), dtype=np.float64)
        return tip + drift_mm + self._rng.normal(0.0, self._noise_mm, 3)

    def get_state(self) -> dict[str, Any]:
        """What continuing bit-identically needs (JSON-ready): the noise generator's state,
        the rig's (joints, drift, clock) and the counts. ``set_state(get_state())`` on a
        sensor built with the same arguments makes its next measurements those this one would
        make."""
        return {"kind": "direct", "seed": self._seed, "rng": self._rng.bit_generator.state,
                "stage": self.stage.get_state(), "stats": self.stats.get_state()}

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`get_state` saved (ValueError if it is not a DirectSensor's)."""
        if not isinstance(state, dict) or state.get("kind") != "direct":
            raise ValueError("state: expected the dict DirectSensor.get_state returns")
        saved_seed = state.get("seed")
        if saved_seed is not None and self._seed is not None and saved_seed != self._seed:
            raise ValueError(f"state: saved by a DirectSensor of seed {saved_seed!r}, this one has seed {self._seed}")
        try:
            self._rng.bit_generator.state = state["rng"]
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"state: the noise generator's state does not fit this sensor ({exc!r})") from exc
        if "stage" in state:
            self.stage.set_state(state["stage"])
        self.stats.set_state(state.get("stats", {}))

    def __repr__(self) -> str:
        return f"DirectSensor(noise_um={self.noise_um}, scans={self.stats.scans})"
