"""What a kinematic ILC run produced: every round's joints, tips and errors, measured and true.

Index 0 is before learning, k after k updates. Two errors are reported:

* the **measured** error (``rms_um``, ``max_um``): the norm of e = r* − r as the sensor saw it,
  over the corrected grid points (all but each depth's reference roll), per round;
* the **true table error** (``true_rms_um``, ``true_max_um``, simulation only): the RMS and the
  largest, over the corrected grid points, of the distance between the true robot's tip at the
  round's commanded joints and at the reference joints of the same depth, both on the true
  *static* kinematics (no transmission error, no drift, no scan noise). It is what the table is
  worth: the tip error a perfect joint servo would leave when it plays the table. The
  non-repeatable errors of the rig (scan noise, per-move error, backlash, drift) enter it only
  through what the loop learnt from them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ilcrot.kinematic.problem import KinematicGrid
from ilcrot.kinematic.safety import ACTIONS, Decision, SafetyEnvelope
from ilcrot.kinematic.table import JointTable

__all__ = ["KinematicRun"]


def _rounded(values: list[float]) -> list[float | None]:
    """µm to 4 decimals for JSON; None for a round nothing could be measured in (NaN)."""
    return [round(v, 4) if math.isfinite(v) else None for v in values]


@dataclass
class KinematicRun:
    """Everything a run produced; index 0 = before learning, k = after k updates.

    Attributes
    ----------
    grid : KinematicGrid
    q : (K+1, n_depth, n_roll, 4) ndarray
        The joint table of every iteration (rad, mm).
    tips_mm : (K+1, n_depth, n_roll, 3) ndarray
        Measured tips (robot frame, mm); the reference column holds the reference. NaN where
        the safety envelope skipped the point (no consistent scan; see ``decisions``).
    errors_mm : (K+1, n_depth, n_roll, 3) ndarray
        e = reference − measured tip (NaN where skipped).
    reference_mm : (n_depth, 3) ndarray
        The reference tip per depth (measured at the first roll; with
        ``remeasure_reference`` the last round's).
    rms_um, max_um : list of float
        RMS and largest measured error norm (µm) over the grid points that are corrected (all
        but the reference roll), per iteration.
    true_rms_um, true_max_um : list of float or None
        The true table error of each round (simulation only; see the module docs).
    contraction : (K, n_depth, n_roll) ndarray
        Estimated ‖I − J*·L‖₂ per update and grid point, J* = J_nom + the correction learned
        from the measured tip motions (NaN in the reference column). With ``learn_jacobian``
        the gain inverts that same estimate, so this is ~0 by construction; the guard there is
        the measured error growth (see ``violations``).
    condition : (K, n_depth, n_roll) ndarray
        Condition number of the Jacobian each update used.
    damping : (K, n_depth, n_roll) ndarray
        DLS damping used (0: exact inverse).
    convergence_violated : bool
        Whether the convergence condition was broken (or estimated broken) anywhere.
    violations : list of str
        What broke it, where.
    scans : int
        Scans the loop took (``sensor.measure`` calls: references, grid points, rescans).
    sensor_stats : dict
        The sensor's own counts (volumes, retries, rejections), if it keeps them.
    elapsed_s : float
        Wall time of the run.
    safety : SafetyEnvelope
        The envelope the run kept to.
    decisions : list of Decision
        Every decision of the envelope (lost and gated scans, skipped and held points, scaled
        and clipped updates, frozen points, gain halvings, a stop), in order.
    learning_gain : list of float
        The gain α of each update (halved on divergence).
    tip_step_mm : (K, n_depth, n_roll) ndarray
        Predicted tip motion ‖J*·δq‖ of each update (0 in the reference column).
    frozen : (n_depth, n_roll − 1) bool ndarray
        Points frozen as unresponsive.
    stop_reason : str or None
        Why the envelope stopped the run early (None: it ran every iteration).
    moves : int
        Motions without a scan the loop commanded (approaches).
    noise_um : float
        The measurement noise per axis (µm) the run worked with (given, or estimated from
        its first round).
    """

    grid: KinematicGrid
    q: NDArray[np.float64]
    tips_mm: NDArray[np.float64]
    errors_mm: NDArray[np.float64]
    reference_mm: NDArray[np.float64]
    rms_um: list[float]
    max_um: list[float]
    true_rms_um: list[float] | None
    true_max_um: list[float] | None
    contraction: NDArray[np.float64]
    condition: NDArray[np.float64]
    damping: NDArray[np.float64]
    convergence_violated: bool
    violations: list[str]
    scans: int
    sensor_stats: dict[str, Any]
    elapsed_s: float
    safety: SafetyEnvelope = field(default_factory=SafetyEnvelope)
    decisions: list[Decision] = field(default_factory=list)
    learning_gain: list[float] = field(default_factory=list)
    tip_step_mm: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0, 0)))
    frozen: NDArray[np.bool_] = field(default_factory=lambda: np.zeros((0, 0), dtype=bool))
    stop_reason: str | None = None
    moves: int = 0
    noise_um: float = math.nan

    @property
    def stopped(self) -> bool:
        """Whether the safety envelope stopped the run before its last iteration."""
        return self.stop_reason is not None

    def decision_counts(self) -> dict[str, int]:
        """How many times each envelope action was taken (:data:`ilcrot.kinematic.safety.ACTIONS` order)."""
        counts = {name: 0 for name in ACTIONS}
        for d in self.decisions:
            counts[d.action] = counts.get(d.action, 0) + 1
        return counts

    def safety_summary(self) -> dict[str, Any]:
        """The envelope's record, JSON-ready: counts, every decision, the gain of each update,
        the largest predicted tip step per update, frozen points and why the run stopped."""
        return {
            "counts": self.decision_counts(),
            "learning_gain": [float(g) for g in self.learning_gain],
            "tip_step_max_mm": [round(float(t.max()), 6) if t.size else 0.0 for t in self.tip_step_mm],
            "skipped_points": [int((~np.isfinite(e[:, 1:]).all(axis=-1)).sum()) for e in self.errors_mm],
            "frozen_points": [[int(i), int(j) + 1] for i, j in np.argwhere(self.frozen)],
            "stopped": self.stop_reason,
            "decisions": [d.as_dict() for d in self.decisions],
        }

    @property
    def iterations(self) -> int:
        """Number of updates K."""
        return len(self.rms_um) - 1

    def table(self, iteration: int = -1) -> JointTable:
        """The joint table of one iteration (default: the last) for interpolation."""
        if isinstance(iteration, bool) or not isinstance(iteration, (int, np.integer)):
            raise TypeError(f"iteration: expected an int, got {iteration!r}")
        if not -len(self.q) <= iteration < len(self.q):
            raise ValueError(f"iteration: expected -{len(self.q)}..{len(self.q) - 1}, got {iteration}")
        return JointTable(depth_mm=np.asarray(self.grid.depth_mm), roll_rad=self.grid.roll_rad, q=self.q[iteration].copy())

    def iterations_to(self, threshold_um: float, *, true: bool = False) -> int | None:
        """First iteration whose RMS error is ≤ ``threshold_um`` (None if never)."""
        series = self.true_rms_um if true else self.rms_um
        if series is None:
            raise ValueError("true: this run has no true errors (no truth robot in the problem)")
        for k, v in enumerate(series):
            if v <= threshold_um:
                return k
        return None

    def summary(self) -> dict[str, Any]:
        """The run as results.json's RUN: ``{"rms_um", "max_um", "true_rms_um", "scans"}``
        (µm per round, 4 decimals; ``true_rms_um`` None without a truth robot)."""
        return {
            "rms_um": _rounded(self.rms_um),
            "max_um": _rounded(self.max_um),
            "true_rms_um": None if self.true_rms_um is None else _rounded(self.true_rms_um),
            "scans": self.scans,
        }

    def to_json(self, *, timing: bool = True) -> dict[str, Any]:
        """The docs/DESIGN.md kinematic JSON: ``{"rms_um": [...], "max_um": [...], ...}``.

        ``timing=False`` leaves out the wall time ``elapsed_s``, the one field that differs
        between runs of the same seed (and between a resumed and an uninterrupted run).
        """
        out: dict[str, Any] = {
            "rms_um": _rounded(self.rms_um),
            "max_um": _rounded(self.max_um),
        }
        if self.true_rms_um is not None and self.true_max_um is not None:
            out["true_rms_um"] = _rounded(self.true_rms_um)
            out["true_max_um"] = _rounded(self.true_max_um)
        out.update(
            {
                "iterations": self.iterations,
                "grid": {"depth_mm": list(self.grid.depth_mm), "roll_deg": list(self.grid.roll_deg)},
                "contraction_max": [float(np.nanmax(c)) if np.isfinite(c).any() else None for c in self.contraction],
                "condition_max": [float(np.nanmax(c)) for c in self.condition],
                "damped_points": [int((d > 0).sum()) for d in self.damping],
                "convergence_violated": self.convergence_violated,
                "violations": self.violations,
                "scans": self.scans,
                "moves": self.moves,
                "noise_um": round(self.noise_um, 4) if math.isfinite(self.noise_um) else None,
                "sensor": self.sensor_stats,
                "safety": self.safety_summary(),
                **({"elapsed_s": round(self.elapsed_s, 3)} if timing else {}),
                "reference_mm": self.reference_mm.tolist(),
                "q_final": self.q[-1].tolist(),
            }
        )
        return out
