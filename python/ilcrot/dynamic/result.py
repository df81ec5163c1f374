"""The result of a dynamic ILC run and its JSON (docs/DESIGN.md's dynamic JSON)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ilcrot.dynamic.certificate import Certificate
from ilcrot.dynamic.config import DynamicILCConfig
from ilcrot.dynamic.problem import DynamicProblem
from ilcrot.dynamic.saturation import InfeasibleSegment

__all__ = ["DynamicILCResult", "result_json"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class DynamicILCResult:
    """Every iteration of a run: index 0 is before learning, ``k`` after ``k`` updates.

    ``commands``, ``outputs``, ``errors``: (iterations + 1, n_joints, n) in joint units;
    ``max_error``: (iterations + 1, n_joints); ``h``: (n_joints, taps) identified FIR;
    ``certificates``: per joint, on the identified plant and (in simulation) the true one;
    ``feasible`` False with ``infeasible`` naming where the actuators cannot follow;
    ``max_error_reachable``: like ``max_error`` over the samples whose reference is inside the
    position limits (where learning can still act); ``gains``: (iterations + 1, n_joints), the
    gain each joint's update after that iteration used; ``shifts``: (iterations + 1,), each
    trial's start shift the alignment estimated, samples (zeros without alignment).
    """

    names: tuple[str, ...]
    units: tuple[str, ...]
    method: str
    config: DynamicILCConfig
    commands: Array
    outputs: Array
    errors: Array
    max_error: Array
    h: Array
    certificates: tuple[Certificate, ...]
    converges: bool
    feasible: bool
    infeasible: tuple[InfeasibleSegment, ...]
    max_error_reachable: Array
    gains: Array = field(default_factory=lambda: np.zeros((0, 0)))
    shifts: Array = field(default_factory=lambda: np.zeros(0))

    def _scale(self) -> Array:
        return np.array([180.0 / math.pi if u == "rad" else 1.0 for u in self.units])

    def tracking_error(self, first: int = 6, last: int | None = None, how: str = "mean") -> Array:
        """Each joint's max error over the iterations ``first..last`` (inclusive; ``last`` None:
        the last one), reduced by ``how`` (``"mean"`` or ``"max"`` over those iterations), in
        display units (deg / mm): the figure the goals and the error budget compare."""
        n = self.max_error.shape[0] - 1
        stop = n if last is None else last
        if not (isinstance(first, int) and isinstance(stop, int) and 0 <= first <= stop <= n):
            raise ValueError(f"first, last: expected 0 <= first <= last <= {n}, got {first}, {last}")
        if how not in ("mean", "max"):
            raise ValueError(f"how: expected 'mean' or 'max', got {how!r}")
        window = self.max_error[first : stop + 1] * self._scale()[None, :]
        return np.asarray(window.mean(axis=0) if how == "mean" else window.max(axis=0))

    def max_error_display(self, reachable_only: bool = False) -> Array:
        """``max_error`` (or, with ``reachable_only``, the max over samples where the reference
        is inside the position limits) in display units: deg for revolute joints, mm for
        prismatic ones."""
        m = self.max_error_reachable if reachable_only else self.max_error
        return np.asarray(m * self._scale()[None, :])


def _segment_json(s: InfeasibleSegment) -> dict[str, Any]:
    """An infeasible segment in display units (deg, deg/s for revolute joints)."""
    k = 180.0 / math.pi if s.unit == "rad" else 1.0
    unit = "deg" if s.unit == "rad" else "mm"
    return {"joint": s.joint, "kind": s.kind, "start_s": s.start_s, "end_s": s.end_s,
            "unit": unit + ("/s" if s.kind == "rate" else ""), "demand": s.demand * k,
            "limit": s.limit * k, "excess": s.excess * k, "max_error": s.max_error * k}


def result_json(result: DynamicILCResult, problem: DynamicProblem, *, noise_floor: Array | None = None) -> dict[str, Any]:
    """The docs/DESIGN.md dynamic JSON of a run: ``{"joints": [{"name", "unit", "max_error": [...]},
    ...], ...}``, index 0 before learning, ``k`` after ``k`` updates, in display units (deg for
    revolute joints, mm for prismatic ones); ``noise_floor`` (joint units, e.g. from
    :meth:`DynamicILC.noise_floor`) adds each joint's non-repeatable floor."""
    shown = result.max_error_display()
    reachable = result.max_error_display(reachable_only=True)
    scale = np.array([180.0 / math.pi if u == "rad" else 1.0 for u in result.units])
    joints = []
    for j, (n, u) in enumerate(zip(result.names, result.units)):
        entry: dict[str, Any] = {
            "name": n,
            "unit": "deg" if u == "rad" else "mm",
            "max_error": [float(v) for v in shown[:, j]],
            "max_error_reachable": [float(v) for v in reachable[:, j]],
        }
        if noise_floor is not None:
            entry["noise_floor"] = float(np.asarray(noise_floor)[j] * scale[j])
        joints.append(entry)
    config = result.config
    return {
        "joints": joints,
        "method": result.method,
        "learning_gain": config.learning_gain,
        "taps": config.taps,
        "window": config.window,
        "q_filter": {"cutoff_hz": config.cutoff_hz, "order": config.order},
        "saturation_aware": config.saturation_aware,
        "align": config.align,
        "decreasing_gain": config.decreasing_gain,
        "gains": [[float(g) for g in row] for row in result.gains],
        "shifts_samples": [float(v) for v in result.shifts],
        "fs_hz": problem.fs_hz,
        "n_samples": int(problem.reference.shape[1]),
        "certificate": [
            {"joint": c.joint, "plant": c.plant, "max_contraction": c.max_contraction,
             "max_safe_gain": c.max_safe_gain, "converges": c.converges}
            for c in result.certificates
        ],
        "converges": result.converges,
        "feasible": result.feasible,
        "infeasible": [_segment_json(s) for s in result.infeasible],
    }
