"""What the kinematic ILC learns: the grid of insertion depths and roll angles, and the problem
(nominal model, sensor, grid, home pose, and in a simulation the true robot).

The paper's grid: roll 0-200° in 10° steps, depth 0-2 mm in 0.5 mm steps; the first roll of
each depth is the reference orientation whose tip the others must hold.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ilcrot._internal.validate import increasing
from ilcrot._internal.validate import real as _real
from ilcrot.hardware import TipSensor
from ilcrot.robot import IRISS_HOME, Robot

__all__ = ["KinematicGrid", "KinematicProblem"]


def _axis(name: str, values: ArrayLike) -> tuple[float, ...]:
    return tuple(float(v) for v in increasing(name, values, flatten=True))


@dataclass(frozen=True)
class KinematicGrid:
    """The grid of insertion depths and roll angles (paper: roll 0-200° in 10°, depth 0-2 mm
    in 0.5 mm). Both are offsets from the home pose: q3 = q3_home + depth, q4 = q4_home + roll.
    The first roll is the reference orientation.

    Attributes
    ----------
    depth_mm : tuple of float
        Insertion depths of the grid, mm beyond the home insertion, strictly increasing.
    roll_deg : tuple of float
        Roll angles of the grid, degrees from the home roll, strictly increasing; the first is
        the reference orientation.
    """

    depth_mm: tuple[float, ...] = (0.0, 0.5, 1.0, 1.5, 2.0)
    roll_deg: tuple[float, ...] = tuple(float(r) for r in range(0, 201, 10))

    def __post_init__(self) -> None:
        object.__setattr__(self, "depth_mm", _axis("depth_mm", self.depth_mm))
        object.__setattr__(self, "roll_deg", _axis("roll_deg", self.roll_deg))
        if len(self.roll_deg) < 2:
            raise ValueError("roll_deg: expected at least two rolls (the first is the reference)")

    @classmethod
    def from_ranges(cls, depth_max_mm: float = 2.0, depth_step_mm: float = 0.5, roll_max_deg: float = 200.0, roll_step_deg: float = 10.0) -> KinematicGrid:
        """A regular grid 0..max in steps (both ends included)."""
        for name, v in (("depth_step_mm", depth_step_mm), ("roll_step_deg", roll_step_deg)):
            _real(name, v, lo=0.0, lo_open=True)
        _real("depth_max_mm", depth_max_mm, lo=0.0)
        _real("roll_max_deg", roll_max_deg, lo=0.0, lo_open=True)
        nd = int(math.floor(depth_max_mm / depth_step_mm + 1e-9)) + 1
        nr = int(math.floor(roll_max_deg / roll_step_deg + 1e-9)) + 1
        return cls(tuple(i * depth_step_mm for i in range(nd)), tuple(j * roll_step_deg for j in range(nr)))

    @property
    def shape(self) -> tuple[int, int]:
        """(n_depth, n_roll)."""
        return (len(self.depth_mm), len(self.roll_deg))

    @property
    def roll_rad(self) -> NDArray[np.float64]:
        """Roll nodes in rad."""
        return np.asarray(np.radians(self.roll_deg), dtype=np.float64)

    def joints(self, home: ArrayLike = IRISS_HOME) -> NDArray[np.float64]:
        """The uncorrected joint table (n_depth, n_roll, 4) around ``home``."""
        h = np.asarray(home, dtype=np.float64)
        q = np.broadcast_to(h, self.shape + (4,)).copy()
        q[:, :, 2] += np.asarray(self.depth_mm)[:, None]
        q[:, :, 3] += self.roll_rad[None, :]
        return q


@dataclass
class KinematicProblem:
    """What is being learned: model, plant (through the sensor), grid and home pose.

    Attributes
    ----------
    robot : Robot
        The nominal model the learning gain comes from (``Robot.iriss()``).
    sensor : TipSensor
        Measures the true tip (mm, robot frame) at given joints; if it also has ``move(q)``
        (a motion without a scan), the loop can approach each point from one side.
    grid : KinematicGrid
        Depths and rolls.
    home : (4,) array
        Joints at depth 0 and roll 0 (default ``IRISS_HOME``).
    truth : Robot, optional
        The true robot, in a simulation only: the run then also reports the *true* table
        error (:attr:`ilcrot.KinematicRun.true_rms_um`).
    """

    robot: Robot
    sensor: TipSensor
    grid: KinematicGrid = field(default_factory=KinematicGrid)
    home: NDArray[np.float64] = field(default_factory=lambda: np.array(IRISS_HOME, dtype=np.float64))
    truth: Robot | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.robot, Robot):
            raise TypeError(f"robot: expected an ilcrot.Robot, got {type(self.robot).__name__}")
        if self.robot.n_joints != 4:
            raise ValueError(f"robot: expected 4 joints (q1, q2, q3, q4), got {self.robot.n_joints}")
        if not callable(getattr(self.sensor, "measure", None)):
            raise TypeError(f"sensor: expected a TipSensor with measure(q), got {type(self.sensor).__name__}")
        if not isinstance(self.grid, KinematicGrid):
            raise TypeError(f"grid: expected a KinematicGrid, got {type(self.grid).__name__}")
        try:
            h = np.asarray(self.home)
        except ValueError as exc:  # ragged nesting
            raise ValueError(f"home: expected 4 finite joint values, got {self.home!r}") from exc
        if h.dtype.kind not in "iuf" or h.shape != (4,) or not np.isfinite(h).all():
            raise ValueError(f"home: expected 4 finite joint values, got {self.home!r}")
        self.home = h.astype(np.float64)
        if self.truth is not None and not isinstance(self.truth, Robot):
            raise TypeError(f"truth: expected an ilcrot.Robot or None, got {type(self.truth).__name__}")
        if self.truth is not None and self.truth.n_joints != 4:
            raise ValueError(f"truth: expected 4 joints (q1, q2, q3, q4), got {self.truth.n_joints}")
