"""The trials: the same eyes through every arm, the Table I analogue, the success map over roll
amplitude x frequency and the sensitivity of each arm to every tissue parameter.

:func:`run_trials` is the entry point (``ilcrot trials`` and the demo call it); it needs the
kinematic ILC's run, which the caller has (the demo's, or one the command runs), and computes
the arms' paths from the rig once, then reuses them for every eye.
"""

from __future__ import annotations

import dataclasses
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, TextIO

import numpy as np

from ilcrot._internal.progress import Progress
from ilcrot.kinematic.loop import KinematicRun
from ilcrot.trials.config import TrialsScenario
from ilcrot.trials.eyes import EYE_COLUMNS, Eyes, draw_eyes
from ilcrot.trials.model import Outcomes, Procedure, Trace, simulate, trace
from ilcrot.trials.paths import ARMS, ArmPath, Rig, arm_paths

__all__ = ["SuccessMap", "Sensitivity", "TrialsResult", "run_trials", "PAPER"]

#: The paper's Table I: immediate successes of 10 injections per arm.
PAPER: dict[str, dict[str, int]] = {"rotation": {"successes": 9, "eyes": 10}, "straight": {"successes": 5, "eyes": 10}}


@dataclass(frozen=True)
class SuccessMap:
    """Success rate per arm over roll amplitude (rows) x frequency (columns)."""

    amplitudes_deg: tuple[float, ...]
    frequencies_hz: tuple[float, ...]
    eyes: int
    rates: dict[str, list[list[float]]]

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {"amplitudes_deg": list(self.amplitudes_deg), "frequencies_hz": list(self.frequencies_hz),
                "eyes": self.eyes, "success_rate": self.rates}


@dataclass(frozen=True)
class Sensitivity:
    """Success rate per arm with each eye parameter scaled by ``1 - change`` and ``1 + change``."""

    change: float
    eyes: int
    base: dict[str, float]
    low: dict[str, dict[str, float]]
    high: dict[str, dict[str, float]]
    #: the parameters that raised rotation's advantage most, scaled further: {parameter, factor, rates}
    beyond: tuple[dict[str, Any], ...] = ()

    def what_it_takes(self) -> dict[str, Any] | None:
        """The scaled parameter (of ``low``, ``high`` and ``beyond``) with the largest rotation
        minus straight success rate: {parameter, factor, rates}."""
        options: list[dict[str, Any]] = [{"parameter": p, "factor": 1.0 - self.change, "rates": self.low[p]} for p in self.low]
        options += [{"parameter": p, "factor": 1.0 + self.change, "rates": self.high[p]} for p in self.high]
        options += list(self.beyond)
        if not options:
            return None
        return max(options, key=lambda o: o["rates"]["rotation"] - o["rates"]["straight"])

    def rows(self) -> list[dict[str, Any]]:
        """One row per parameter: the rates at -change and +change, per arm."""
        return [{"parameter": p, "low": self.low[p], "high": self.high[p]} for p in self.low]

    def advantage(self) -> list[tuple[str, str, float]]:
        """(parameter, "low" | "high", rotation minus straight success rate), largest first."""
        out = [(p, side, rates["rotation"] - rates["straight"])
               for p in self.low for side, rates in (("low", self.low[p]), ("high", self.high[p]))]
        return sorted(out, key=lambda r: -r[2])


@dataclass(frozen=True)
class TrialsResult:
    """What :func:`run_trials` found: outcomes per eye and arm, traces, map, sensitivity."""

    settings: dict[str, Any]
    eyes: Eyes
    outcomes: Outcomes
    paths: dict[str, ArmPath]
    traces: dict[str, Trace]
    success_map: SuccessMap | None
    sensitivity: Sensitivity | None
    elapsed_s: dict[str, float] = field(default_factory=dict)

    @property
    def arms(self) -> tuple[str, ...]:
        """The arms, in report order."""
        return self.outcomes.arms

    def fisher_p(self, arm: str = "rotation", against: str = "straight") -> float:
        """Two-sided Fisher exact p of successes in ``arm`` against ``against``."""
        from ilcrot.trials.stats import fisher_exact

        n = self.eyes.n
        a, b = self.outcomes.successes(arm), self.outcomes.successes(against)
        return fisher_exact([[a, n - a], [b, n - b]])

    def favours_rotation(self) -> bool:
        """More successes with rotation than straight, and p < 0.05."""
        return self.outcomes.successes("rotation") > self.outcomes.successes("straight") and self.fisher_p() < 0.05

    def to_json(self) -> dict[str, Any]:
        """The trials JSON (docs/DESIGN.md's fields first, then everything else)."""
        from ilcrot.trials.report import result_json

        return result_json(self)

    def markdown(self) -> str:
        """The report's section: Table I analogue beside the paper, verdict, map and sensitivity."""
        from ilcrot.trials.report import markdown

        return markdown(self)

    def table_text(self) -> str:
        """The Table I analogue for a terminal."""
        from ilcrot.trials.report import table_text

        return table_text(self)

    def write_figures(self, out_dir: Any) -> list[Any]:
        """Write the trials' figures (PNG) to ``out_dir``; returns their paths."""
        from ilcrot.trials.figures import write_figures

        return write_figures(self, out_dir)


def _trace_eye(outcomes: Outcomes) -> int:
    """The eye whose traces show most: the first whose straight and rotation outcomes differ,
    else the first whose outcome differs between any arms, else eye 0."""
    arms = outcomes.arms
    if "straight" in arms and "rotation" in arms:
        hits = np.flatnonzero(outcomes.codes[:, arms.index("straight")] != outcomes.codes[:, arms.index("rotation")])
        if hits.size:
            return int(hits[0])
    hits = np.flatnonzero(np.any(outcomes.codes != outcomes.codes[:, :1], axis=1))
    return int(hits[0]) if hits.size else 0


def _rates(outcomes: Outcomes) -> dict[str, float]:
    n = outcomes.codes.shape[0]
    return {a: outcomes.successes(a) / n for a in outcomes.arms}


def success_map(rig: Rig, run: KinematicRun, eyes: Eyes, procedure: Procedure, *, amplitudes_deg: Sequence[float],
                frequencies_hz: Sequence[float], step_s: float, cutoff_hz: float, straight: Mapping[str, ArmPath],
                straight_joints: tuple[Any, list[str]], progress: TextIO | None = None) -> SuccessMap:
    """Success rates of every arm over amplitude x frequency (the straight arm: one value)."""
    rot_arms = [a for a in ARMS if a != "straight"]
    rates: dict[str, list[list[float]]] = {a: [] for a in ARMS}
    base = _rates(simulate(eyes, straight, procedure))["straight"]
    cells = len(amplitudes_deg) * len(frequencies_hz)
    with Progress("ilcrot trials: success map", cells, quiet=progress is None, stream=progress) as bar:
        for amp in amplitudes_deg:
            rows: dict[str, list[float]] = {a: [] for a in ARMS}
            for f in frequencies_hz:
                paths = arm_paths(rig, run, amplitude_deg=float(amp), frequency_hz=float(f), step_s=step_s,
                                  cutoff_hz=cutoff_hz, arms=rot_arms, straight=straight_joints)
                r = _rates(simulate(eyes, paths, procedure))
                for a in rot_arms:
                    rows[a].append(r[a])
                rows["straight"].append(base)
                bar.update(1, f"A = {amp:g} deg, f = {f:g} Hz: rotation {r['rotation']:.2f}")
            for a in ARMS:
                rates[a].append(rows[a])
    return SuccessMap(tuple(map(float, amplitudes_deg)), tuple(map(float, frequencies_hz)), eyes.n, rates)


def _scaled_procedure(procedure: Procedure, name: str, factor: float) -> Procedure:
    value = getattr(procedure, name) * factor
    return dataclasses.replace(procedure, **{name: min(value, 1.0) if name == "slicing_share" else value})


#: How far the parameters that matter most are pushed beyond the ±change study.
BEYOND_FACTORS: tuple[float, ...] = (0.25, 0.5, 2.0, 3.0, 4.0)


def _scaled_rates(eyes: Eyes, paths: Mapping[str, ArmPath], procedure: Procedure, name: str, factor: float) -> dict[str, float]:
    if name.startswith("procedure."):
        return _rates(simulate(eyes, paths, _scaled_procedure(procedure, name.split(".", 1)[1], factor)))
    return _rates(simulate(eyes.scaled(name, factor), paths, procedure))


def sensitivity(eyes: Eyes, paths: Mapping[str, ArmPath], procedure: Procedure, change: float, *, beyond: int = 3) -> Sensitivity:
    """Success rate per arm with each eye parameter, then each procedure parameter
    (``procedure.<name>``; the slicing share capped at 1), scaled by 1 ± ``change``; then the
    ``beyond`` parameters whose change raised rotation's advantage over straight most, scaled by
    :data:`BEYOND_FACTORS`."""
    base = _rates(simulate(eyes, paths, procedure))
    names = [*EYE_COLUMNS, *(f"procedure.{f.name}" for f in dataclasses.fields(procedure))]
    low = {p: _scaled_rates(eyes, paths, procedure, p, 1.0 - change) for p in names}
    high = {p: _scaled_rates(eyes, paths, procedure, p, 1.0 + change) for p in names}
    edge = base["rotation"] - base["straight"]

    def helped(p: str) -> float:
        return max(r["rotation"] - r["straight"] - edge for r in (low[p], high[p]))

    top = sorted(names, key=lambda p: -helped(p))[:beyond]
    further = tuple({"parameter": p, "factor": f, "rates": _scaled_rates(eyes, paths, procedure, p, f)}
                    for p in top for f in BEYOND_FACTORS)
    return Sensitivity(change, eyes.n, base, low, high, further)


def _settings(sc: Any, t: TrialsScenario, n: int, seed: int, amp: float, freq: float) -> dict[str, Any]:
    from ilcrot._internal.config import to_dict

    return {"eyes": n, "seed": seed, "roll_amplitude_deg": amp, "roll_frequency_hz": freq,
            "roll_range_deg": [0.0, 2.0 * amp], "step_s": t.step_s, "cutoff_hz": t.cutoff_hz,
            "procedure": to_dict(t.procedure), "population": to_dict(t.population),
            "insertion": {"duration_s": sc.trajectory.duration_s, "depth_mm": [sc.trajectory.depth_start_mm, sc.trajectory.depth_end_mm],
                          "profile": sc.trajectory.insertion, "rest_s": sc.trajectory.rest_s},
            "dynamic_iterations": sc.dynamic.iterations, "scenario_seed": sc.seed}


def run_trials(
    scenario: Any,
    run: KinematicRun,
    *,
    eyes: int | None = None,
    seed: int | None = None,
    roll_amplitude_deg: float | None = None,
    roll_frequency_hz: float | None = None,
    with_map: bool = True,
    with_sensitivity: bool = True,
    progress: TextIO | None = sys.stderr,
) -> TrialsResult:
    """Run the trials of ``scenario`` on the tables of ``run``.

    Parameters
    ----------
    scenario : ilcrot.experiments.scenario.Scenario
        Robot, servos, trajectory, dynamic ILC and the ``trials`` section.
    run : KinematicRun
        The kinematic ILC's run on this scenario's robot (learned and nominal tables).
    eyes, seed, roll_amplitude_deg, roll_frequency_hz : optional
        Override the ``trials`` section (and, for the roll, the trajectory section).
    with_map, with_sensitivity : bool
        Compute the success map (``trials.map_eyes`` eyes per cell) and the sensitivity study.
    progress : text stream or None
        Where progress lines go.
    """
    if not isinstance(run, KinematicRun):
        raise TypeError(f"run: expected a KinematicRun, got {type(run).__name__}")
    t: TrialsScenario = scenario.trials
    n = t.eyes if eyes is None else eyes
    s = t.seed if seed is None else seed
    amp = next(v for v in (roll_amplitude_deg, t.roll_amplitude_deg, scenario.trajectory.roll_amplitude_deg) if v is not None)
    freq = next(v for v in (roll_frequency_hz, t.roll_frequency_hz, scenario.trajectory.roll_frequency_hz) if v is not None)
    t0 = time.perf_counter()
    rig = Rig.from_scenario(scenario)
    learned = run.table()
    straight_q = rig.reference(learned, 0.0, float(freq))
    straight_joints = rig.execute(straight_q, learn=True)
    paths = arm_paths(rig, run, amplitude_deg=float(amp), frequency_hz=float(freq), step_s=t.step_s, cutoff_hz=t.cutoff_hz,
                      straight=straight_joints)
    t1 = time.perf_counter()
    population = draw_eyes(t.population, n, s)
    outcomes = simulate(population, paths, t.procedure)
    t2 = time.perf_counter()
    if progress is not None:
        print(f"ilcrot trials: {n} eyes x {len(ARMS)} arms: paths {t1 - t0:.1f} s, insertions {t2 - t1:.2f} s", file=progress, flush=True)
    k = _trace_eye(outcomes)
    traces = {a: trace(population, k, paths[a], t.procedure) for a in ARMS}
    smap = None
    if with_map and t.map_eyes > 0:
        amps = [a for a in t.map_amplitudes_deg if 2.0 * a <= float(np.degrees(learned.roll_rad[-1] - learned.roll_rad[0])) + 1e-9]
        smap = success_map(rig, run, draw_eyes(t.population, t.map_eyes, s), t.procedure, amplitudes_deg=amps,
                           frequencies_hz=t.map_frequencies_hz, step_s=t.step_s, cutoff_hz=t.cutoff_hz,
                           straight={"straight": paths["straight"]}, straight_joints=straight_joints, progress=progress)
    t3 = time.perf_counter()
    sens = None
    if with_sensitivity and t.sensitivity_eyes > 0:
        sens = sensitivity(draw_eyes(t.population, t.sensitivity_eyes, s), paths, t.procedure, t.sensitivity_change)
    t4 = time.perf_counter()
    elapsed = {"paths_s": t1 - t0, "insertions_s": t2 - t1, "map_s": t3 - t2, "sensitivity_s": t4 - t3, "total_s": t4 - t0}
    return TrialsResult(_settings(scenario, t, n, s, float(amp), float(freq)), population, outcomes, paths, traces, smap, sens, elapsed)
