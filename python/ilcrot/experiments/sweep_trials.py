"""Trials studies of many eyes, locally or on Dask: the task :func:`ilcrot.experiments.sweep.run_sweep` maps.

The arms' paths depend on the robot and the session, not on the eye: they are computed once
(:func:`prepare`), and each task puts one chunk of eyes through them. Eye ``i`` is drawn from
``SeedSequence([seed, i])`` whatever the chunking, so a 1000-eye sweep gives, eye for eye, the
outcomes of ``run_trials(eyes=1000)`` with the same seed. A row per chunk: its first eye, its
size, the count of every mode per arm (``<arm>_<mode>``) and the modes eye by eye
(``<arm>_modes``, one letter an eye: s success, n no entry, o overshoot, l leak).
"""

from __future__ import annotations

import dataclasses
import functools
import sys
import warnings
from collections.abc import Mapping, Sequence
from typing import Any, TextIO

import numpy as np

from ilcrot.experiments.scenario import Scenario
from ilcrot.kinematic.loop import ConvergenceWarning, KinematicILC, KinematicProblem, KinematicRun
from ilcrot.sim.sensors import DirectSensor
from ilcrot.trials import ARMS, MODES, ArmPath, EyePopulation, Procedure, Rig, arm_paths, draw_eyes, simulate
from ilcrot.trials.stats import fisher_exact, wilson_interval

__all__ = ["learned_run", "prepare", "trials_chunk", "run_trials_sweep", "trials_summary"]

_LETTER = {"success": "s", "no_entry": "n", "overshoot": "o", "leak": "l"}


def learned_run(scenario: Scenario, *, measure: str | None = None, progress: TextIO | None = None) -> KinematicRun:
    """The kinematic ILC of ``scenario`` as ``ilcrot demo`` runs it: OCT registration then the
    loop with the OCT (``measure = "oct"``), or the true tip plus noise (``"direct"``); default:
    the scenario's ``oct.measure``."""
    from ilcrot.experiments.pipeline import build_sensor

    how = scenario.oct.measure if measure is None else measure
    if how not in ("oct", "direct"):
        raise ValueError(f"measure: expected 'oct' or 'direct', got {how!r}")
    truth, nominal = scenario.robot.true_robot(), scenario.robot.nominal_robot()
    home = np.asarray(KinematicProblem(nominal, DirectSensor(truth)).home)
    sensor: Any
    if how == "oct":
        # The scenario's whole rig (scanner, transmission, drift, clock), as the demo builds it.
        rig = scenario.effective()
        sensor = build_sensor(rig.replace(oct=dataclasses.replace(rig.oct, measure="oct")), truth, nominal, home)[0]
    else:
        sensor = DirectSensor(truth, noise_um=scenario.oct.direct_noise_um, seed=scenario.seed)
    problem = KinematicProblem(nominal, sensor, grid=scenario.kinematic.grid, home=home, truth=truth)
    k = scenario.kinematic
    with warnings.catch_warnings():
        warnings.simplefilter("always", ConvergenceWarning)
        warnings.showwarning = lambda msg, *a, **kw: print(f"warning: {msg}", file=progress or sys.stderr)
        return KinematicILC(problem, k.algorithm, k.safety).run(k.iterations, progress=progress)


def prepare(scenario: Scenario, run: KinematicRun, *, roll_amplitude_deg: float | None = None,
            roll_frequency_hz: float | None = None) -> dict[str, ArmPath]:
    """The four arms' paths of ``scenario`` on the tables of ``run`` (the roll: as ``run_trials`` picks it)."""
    t, tr = scenario.trials, scenario.trajectory
    amp = next(v for v in (roll_amplitude_deg, t.roll_amplitude_deg, tr.roll_amplitude_deg) if v is not None)
    freq = next(v for v in (roll_frequency_hz, t.roll_frequency_hz, tr.roll_frequency_hz) if v is not None)
    return arm_paths(Rig.from_scenario(scenario), run, amplitude_deg=float(amp), frequency_hz=float(freq),
                     step_s=t.step_s, cutoff_hz=t.cutoff_hz)


def trials_chunk(chunk: int, *, paths: Mapping[str, ArmPath], population: EyePopulation, procedure: Procedure,
                 seed: int, eyes_per_chunk: int, total: int) -> dict[str, Any]:
    """The row of chunk ``chunk``: eyes ``chunk * eyes_per_chunk`` .. (at most ``total``) through every arm."""
    first = chunk * eyes_per_chunk
    n = min(eyes_per_chunk, total - first)
    if n < 1:
        raise ValueError(f"chunk: {chunk} starts at eye {first}, past the {total} eyes of the study")
    out = simulate(draw_eyes(population, n, seed, start=first), paths, procedure)
    row: dict[str, Any] = {"first_eye": first, "eyes": n}
    for arm in out.arms:
        for mode, count in out.counts(arm).items():
            row[f"{arm}_{mode}"] = count
        row[f"{arm}_modes"] = "".join(_LETTER[m] for m in out.modes(arm))
    return row


def trials_summary(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The trials JSON's ``arms`` and ``fisher_p`` from sweep rows (from a run or a table file)."""
    n = sum(int(r["eyes"]) for r in rows)
    arms: list[dict[str, Any]] = []
    successes: dict[str, int] = {}
    for arm in ARMS:
        counts = {m: sum(int(r[f"{arm}_{m}"]) for r in rows) for m in MODES}
        k = successes[arm] = counts["success"]
        lo, hi = wilson_interval(k, n)
        arms.append({"name": arm, "eyes": n, "successes": k, "failures": {m: c for m, c in counts.items() if m != "success"},
                     "success_rate": k / n, "wilson_95": [lo, hi]})
    kr, ks = successes["rotation"], successes["straight"]
    return {"arms": arms, "fisher_p": fisher_exact([[kr, n - kr], [ks, n - ks]])}


def run_trials_sweep(scenario: Scenario, run: KinematicRun, *, eyes: int, seed: int = 0, eyes_per_chunk: int = 100,
                     workers: int | None = None, scheduler: str | None = None, progress: bool = True) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """A trials study of ``eyes`` eyes in chunks, locally (``workers``) or on a Dask ``scheduler``;
    returns the rows (one per chunk) and :func:`trials_summary`."""
    from ilcrot.experiments.sweep import run_sweep

    for name, v, lo in (("eyes", eyes, 1), ("seed", seed, 0), ("eyes_per_chunk", eyes_per_chunk, 1)):
        if isinstance(v, bool) or not isinstance(v, int):
            raise TypeError(f"{name}: expected an int, got {v!r}")
        if v < lo:
            raise ValueError(f"{name}: expected an int >= {lo}, got {v}")
    paths = prepare(scenario, run)
    t = scenario.trials
    task = functools.partial(trials_chunk, paths=paths, population=t.population, procedure=t.procedure, seed=seed,
                             eyes_per_chunk=eyes_per_chunk, total=eyes)
    chunks = list(range((eyes + eyes_per_chunk - 1) // eyes_per_chunk))
    rows = run_sweep(task, chunks, workers=workers, scheduler=scheduler, progress=progress)
    return rows, trials_summary(rows)
