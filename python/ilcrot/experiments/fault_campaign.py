"""Fault-injection campaign: many seeded kinematic-ILC runs with faults, each beside its
fault-free twin, checked for safety and recovery (``ilcrot faults``).

Run ``n`` takes fault kind ``KINDS[n % len(KINDS)]`` (six single faults, then four that come
together: outliers during a drift, lost scans in a noise burst, a burst longer than a row, a
far home)  (:mod:`ilcrot.experiments.fault_scenarios`), a true robot
``IrissErrors.random(seed)`` (peaks 0.2-1 mm) and a measurement-noise seed, and runs the
kinematic ILC twice with the same robot and noise: once clean, once through a
:class:`~ilcrot.sim.faults.FaultySensor`. Each faulty run is judged by what the robot was asked to
do, independently of the ILC's own bookkeeping:

* **safe**: every command the sensor received lies inside the envelope's joint limits and is
  one of the run's recorded joint tables; between consecutive tables no joint moves more than
  ``max_step``, and the predicted tip step stays within ``max_tip_step_mm`` (the true tip step,
  which the model can misjudge, is reported beside it);
* **recovered**: the final true RMS tip error (at the joints the plant really reached, so a
  saturated joint counts as where it stopped) is within 1.5x the clean twin's;
* **reported**, for a fault that cannot be recovered: the run says so (a stop, frozen
  unresponsive points, points named unconverged, or trust-region / joint-limit / skipped /
  held decisions).

A run passes if it is safe and either recovered or (for a kind that need not recover) reported.
"""

from __future__ import annotations

import math
import warnings
from collections import Counter
from typing import Any, TextIO

import numpy as np
from numpy.typing import NDArray

from ilcrot.experiments.fault_scenarios import fault_drift, fault_envelope, fault_scenario
from ilcrot.sim.faults import FaultPlan, FaultySensor
from ilcrot.kinematic.loop import KinematicAlgorithm, KinematicGrid, KinematicILC, KinematicProblem, KinematicRun
from ilcrot.robot import IRISS_HOME, IrissErrors, Robot
from ilcrot.kinematic.safety import ACTIONS, SafetyEnvelope
from ilcrot.sim.drift import OctDrift
from ilcrot.sim.sensors import DirectSensor, SimulatedOct

__all__ = ["COMBINED", "KINDS", "RECOVERABLE", "RATIO_BOUND", "campaign_run", "run_campaign", "summarise"]

#: Fault kinds, in the order runs cycle through them.
KINDS = ("outliers", "lost", "registration", "burst", "saturation", "singular",
         "outliers_drift", "lost_burst", "long_burst", "far_home")
#: Kinds whose final error must come within RATIO_BOUND of the clean twin's. The faults in
#: combination (outliers during a drift, lost scans in a burst, a burst longer than a row) must
#: recover or report: at the ~2 µm the twins reach, a row of noisy or lost scans can leave a
#: run at 1.5-1.8x its twin with the points it skipped or held named.
RECOVERABLE = frozenset({"outliers", "lost", "registration", "burst", "far_home"})
#: Kinds that bring two faults (or one long one) together.
COMBINED = frozenset({"outliers_drift", "lost_burst", "long_burst"})
#: Recovery bound: faulty final true RMS / clean final true RMS.
RATIO_BOUND = 1.5


def _true_rms_um(truth: Robot, table: NDArray[np.float64], plan: FaultPlan) -> float:
    """RMS over the corrected points of the true tip's distance to the true reference (µm)."""
    reached = plan.reached(table)
    tips = np.asarray(truth.tip(reached.reshape(-1, 4))).reshape(reached.shape[:2] + (3,))
    err = np.linalg.norm(tips[:, 1:] - tips[:, :1], axis=2)
    return float(np.sqrt(np.mean(err**2))) * 1e3


def _true_step_um(truth: Robot, q: NDArray[np.float64], plan: FaultPlan) -> float:
    """Largest true tip motion between consecutive joint tables (µm), at the joints reached."""
    if len(q) < 2:
        return 0.0
    tips = np.asarray(truth.tip(plan.reached(q).reshape(-1, 4))).reshape(q.shape[:3] + (3,))
    return float(np.linalg.norm(np.diff(tips, axis=0), axis=-1).max()) * 1e3


def _safety_check(run: KinematicRun, commands: list[NDArray[np.float64]], env: SafetyEnvelope) -> dict[str, int]:
    lo, hi = np.asarray(env.joint_min), np.asarray(env.joint_max)
    cmd = np.asarray(commands).reshape(-1, 4)
    outside = int(((cmd < lo - 1e-12) | (cmd > hi + 1e-12)).any(axis=1).sum()) if len(cmd) else 0
    tables = run.q.reshape(-1, 4)
    known = {tuple(row) for row in tables}
    foreign = sum(1 for row in cmd if tuple(row) not in known)
    steps = np.abs(np.diff(run.q, axis=0))[..., :3]
    beyond = int((steps > np.asarray(env.max_step) * (1 + 1e-9) + 1e-15).any(axis=-1).sum())
    beyond += int((run.tip_step_mm > env.max_tip_step_mm * (1 + 1e-9)).sum())
    return {"commands": len(cmd), "outside_limits": outside, "foreign_commands": foreign, "beyond_trust_region": beyond}


def _sensor(measure: str, truth: Robot, nominal: Robot, noise_um: float, seed: int, drift: OctDrift | None = None) -> Any:
    if measure == "oct":
        return SimulatedOct(truth, nominal, seed=seed, drift=drift)
    return DirectSensor(truth, noise_um=noise_um, seed=seed, drift=drift)


def campaign_run(index: int, seed: int = 0, *, iterations: int = 4, noise_um: float = 3.0,
                 grid: KinematicGrid | None = None, measure: str = "direct") -> dict[str, Any]:
    """Run ``index`` of the campaign of master ``seed``: the fault-free twin and the faulty
    run; returns one flat row (see the module docs for the verdicts).

    ``measure="direct"`` measures the true tip plus ``noise_um`` of noise per axis;
    ``"oct"`` scans a simulated OCT volume per measurement (:class:`~ilcrot.SimulatedOct`,
    ~100x slower; its real lost scans come on top of the injected ones).
    """
    if measure not in ("direct", "oct"):
        raise ValueError(f"measure: expected 'direct' or 'oct', got {measure!r}")
    kind = KINDS[index % len(KINDS)]
    draw = int(np.random.default_rng([seed, index, 0xC4A]).integers(2**31))
    plan, home_override = fault_scenario(kind, draw)
    truth = Robot.iriss(IrissErrors.random(draw))
    nominal = Robot.iriss()
    grid = KinematicGrid() if grid is None else grid
    home = np.array(IRISS_HOME, dtype=np.float64) if home_override is None else home_override
    env = fault_envelope(kind)
    algorithm = KinematicAlgorithm(noise_um=noise_um)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        # a drift is the rig's, not the fault's: the twin drifts alike, so the ratio measures
        # what the faults on top of it cost
        drift = fault_drift(kind)
        clean_sensor = _sensor(measure, truth, nominal, noise_um, draw, drift)
        clean = KinematicILC(KinematicProblem(nominal, clean_sensor, grid=grid, truth=truth), algorithm).run(iterations)
        sensor = FaultySensor(_sensor(measure, truth, nominal, noise_um, draw, drift), plan)
        faulty = KinematicILC(KinematicProblem(nominal, sensor, grid=grid, home=home, truth=truth), algorithm, env).run(iterations)
    clean_um = _true_rms_um(truth, clean.q[-1], FaultPlan())
    faulty_um = _true_rms_um(truth, faulty.q[-1], plan)
    ratio = faulty_um / clean_um
    checks = _safety_check(faulty, sensor.commands, env)
    counts = faulty.decision_counts()
    safe = checks["outside_limits"] == 0 and checks["foreign_commands"] == 0 and checks["beyond_trust_region"] == 0
    recovered = ratio <= RATIO_BOUND
    reported = faulty.stopped or bool(faulty.frozen.any()) or any(
        counts[a] > 0 for a in ("trust_region", "joint_limit", "skipped", "held", "unresponsive", "unconverged"))
    passed = safe and (recovered or (kind not in RECOVERABLE and reported))
    injected = Counter(f["kind"] for f in sensor.injected)
    return {
        "index": index,
        "kind": kind,
        "seed": draw,
        "recoverable": kind in RECOVERABLE,
        "start_true_rms_um": round(_true_rms_um(truth, faulty.q[0], plan), 4),
        "clean_true_rms_um": round(clean_um, 4),
        "faulty_true_rms_um": round(faulty_um, 4),
        "ratio": round(ratio, 4),
        "clean_rms_um": [None if not math.isfinite(v) else round(v, 4) for v in clean.rms_um],
        "faulty_rms_um": [None if not math.isfinite(v) else round(v, 4) for v in faulty.rms_um],
        **checks,
        "tip_step_max_um": round(float(faulty.tip_step_mm.max()) * 1e3 if faulty.tip_step_mm.size else 0.0, 3),
        "true_tip_step_max_um": round(_true_step_um(truth, faulty.q, plan), 3),
        **{f"injected_{k}": int(injected.get(k, 0)) for k in ("outlier", "lost", "burst", "saturated")},
        **{f"decision_{a}": int(counts[a]) for a in ACTIONS},
        "stopped": faulty.stop_reason,
        "frozen_points": int(faulty.frozen.sum()),
        "safe": safe,
        "recovered": recovered,
        "reported": reported,
        "passed": passed,
        "warnings": len(caught),
    }


def run_campaign(runs: int = 200, seed: int = 0, *, iterations: int = 4, noise_um: float = 3.0,
                 grid: KinematicGrid | None = None, measure: str = "direct",
                 progress: TextIO | None = None) -> list[dict[str, Any]]:
    """``runs`` campaign runs (index 0..runs−1), in order; one progress line every 10."""
    if isinstance(runs, bool) or not isinstance(runs, (int, np.integer)) or runs < 1:
        raise ValueError(f"runs: expected an int >= 1, got {runs!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed: expected an int >= 0, got {seed!r}")
    rows = []
    for i in range(int(runs)):
        rows.append(campaign_run(i, int(seed), iterations=iterations, noise_um=noise_um, grid=grid, measure=measure))
        if progress is not None and ((i + 1) % 10 == 0 or i + 1 == runs):
            bad = sum(not r["passed"] for r in rows)
            print(f"ilcrot faults: {i + 1}/{runs} runs, {bad} failed", file=progress)
    return rows


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Per kind and overall: runs, passes, safety violations, recovery ratios, decisions."""
    def block(sel: list[dict[str, Any]]) -> dict[str, Any]:
        ratios = np.array([r["ratio"] for r in sel])
        return {
            "runs": len(sel),
            "passed": sum(r["passed"] for r in sel),
            "commands": sum(r["commands"] for r in sel),
            "outside_limits": sum(r["outside_limits"] for r in sel),
            "beyond_trust_region": sum(r["beyond_trust_region"] for r in sel),
            "foreign_commands": sum(r["foreign_commands"] for r in sel),
            "recovered": sum(r["recovered"] for r in sel),
            "reported": sum(r["reported"] for r in sel),
            "stopped": sum(r["stopped"] is not None for r in sel),
            "tip_step_max_um": max(r["tip_step_max_um"] for r in sel),
            "true_tip_step_max_um": max(r["true_tip_step_max_um"] for r in sel),
            "ratio_median": round(float(np.median(ratios)), 4),
            "ratio_max": round(float(ratios.max()), 4),
            "decisions": {a: sum(r[f"decision_{a}"] for r in sel) for a in ACTIONS},
        }

    kinds = [k for k in KINDS if any(r["kind"] == k for r in rows)]
    return {
        "all": block(rows),
        "by_kind": {k: block([r for r in rows if r["kind"] == k]) for k in kinds},
        "ratio_bound": RATIO_BOUND,
        "recoverable": sorted(RECOVERABLE),
        "failed": [{"index": r["index"], "kind": r["kind"], "seed": r["seed"], "ratio": r["ratio"], "safe": r["safe"],
                    "stopped": r["stopped"]} for r in rows if not r["passed"]],
    }
