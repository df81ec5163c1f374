"""One Monte Carlo draw of the simulated method: the task :func:`ilcrot.experiments.sweep.run_sweep` maps.

A draw takes a base scenario (as plain values, so it pickles cheaply to any worker) and a
draw seed ``s``, and changes what a new robot, a new day and a new set of servos would:

* **robot errors**: ``robot.random_errors_seed = s`` (:meth:`ilcrot.IrissErrors.random` at
  the scenario's ``robot.random_scale``);
* **noise**: the scenario seed (measurement noise, OCT speckle and registration error, servo
  noise) is derived from ``s`` by ``numpy.random.SeedSequence([s, 0x5EED])``, a stream
  independent of the robot-error draw (``noise_seed`` column, to rerun the draw with
  ``ilcrot demo``);
* **servos** (when ``servo_spread`` > 0): each joint's ``delay_s`` and ``natural_freq_hz``
  are multiplied by independent factors uniform in ``[1 - servo_spread, 1 + servo_spread]``
  drawn from ``SeedSequence([s, 0x5E7])`` (joint order, delay before frequency).

It then runs what ``ilcrot demo`` runs without the figures: the kinematic ILC with the
scenario's sensor (``measure``: ``"direct"``, the true tip plus noise, fast; or ``"oct"``,
simulated volumes with the registration step), the learned table interpolated into the fast
trajectory with rest padding, and the dynamic ILC on the simulated servos. Every number it
returns is a scalar column; the same seed gives the same row, bit for bit.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from typing import Any

import numpy as np

from ilcrot.experiments.scenario import Scenario, scenario_from_dict

__all__ = ["draw", "draw_scenario", "KINEMATIC_THRESHOLDS_UM", "DYNAMIC_TARGET"]

#: RMS tip errors (µm) whose first iteration is a column ``kin_iterations_to_<t>um``.
KINEMATIC_THRESHOLDS_UM = (25.0, 30.0)
#: The paper's dynamic result (display units: deg; q3 is not part of it): q4 ≤ 1°, q1, q2 ≤ 0.1°.
DYNAMIC_TARGET = {"q1": 0.1, "q2": 0.1, "q4": 1.0}

_JOINTS = ("q1", "q2", "q3", "q4")


def _noise_seed(seed: int) -> int:
    return int(np.random.SeedSequence([seed, 0x5EED]).generate_state(1)[0])


def draw_scenario(base: dict[str, Any], seed: int, *, servo_spread: float = 0.0) -> Scenario:
    """The scenario of draw ``seed``: ``base`` with drawn robot errors, noise seed and servos.

    Parameters
    ----------
    base
        The base scenario as plain values (:meth:`ilcrot.experiments.scenario.Scenario.as_dict`, or a
        partial dict: missing keys keep their defaults).
    seed
        The draw seed, a non-negative int.
    servo_spread
        Relative half-range of the servo variation (0.1: ±10 %), in [0, 1).
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"seed: expected an int, got {seed!r}")
    if seed < 0:
        raise ValueError(f"seed: expected a non-negative int, got {seed}")
    if isinstance(servo_spread, bool) or not isinstance(servo_spread, (int, float)):
        raise TypeError(f"servo_spread: expected a real number, got {servo_spread!r}")
    if not (math.isfinite(servo_spread) and 0.0 <= servo_spread < 1.0):
        raise ValueError(f"servo_spread: expected a fraction in [0, 1), got {servo_spread}")
    if not isinstance(base, dict):
        raise TypeError(f"base: expected the scenario as a dict, got {type(base).__name__}")
    sc = scenario_from_dict(base)
    robot = dataclasses.replace(sc.robot, random_errors_seed=int(seed))
    servo = sc.servo
    if servo_spread > 0.0:
        rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x5E7]))
        factors = rng.uniform(1.0 - servo_spread, 1.0 + servo_spread, size=(4, 2))
        changed: dict[str, Any] = {
            name: dataclasses.replace(p, delay_s=float(p.delay_s * f[0]), natural_freq_hz=float(p.natural_freq_hz * f[1]))
            for name, p, f in zip(_JOINTS, servo.params(), factors)
        }
        servo = dataclasses.replace(servo, **changed)
    return sc.replace(seed=_noise_seed(int(seed)), robot=robot, servo=servo)


def _first(series: Any, ok: Any) -> int:
    """First index where ``ok(series[k])`` holds, -1 if none."""
    for k, v in enumerate(series):
        if ok(v):
            return k
    return -1


def draw(
    seed: int,
    *,
    base: dict[str, Any],
    measure: str = "direct",
    servo_spread: float = 0.1,
    kinematic_iterations: int | None = None,
    dynamic_iterations: int | None = None,
) -> dict[str, Any]:
    """Run draw ``seed`` of the method and return its scalar results.

    Parameters
    ----------
    seed
        The draw seed (see the module docs for what it draws).
    base
        The base scenario as plain values.
    measure
        ``"direct"`` (true tip plus the scenario's noise) or ``"oct"`` (simulated OCT volumes).
    servo_spread
        Relative half-range of the servo delay and natural-frequency variation (0: none).
    kinematic_iterations, dynamic_iterations
        Override the scenario's iteration counts (None: the scenario's).

    Returns
    -------
    dict
        Columns (µm for the tip, deg for q1, q2, q4 and mm for q3):
        ``noise_seed``; ``q<j>_delay_ms``, ``q<j>_freq_hz`` (the drawn servos);
        ``kin_start_peak_um``, ``kin_start_rms_um``, ``kin_final_rms_um``,
        ``kin_final_peak_um``, ``kin_final_true_rms_um``, ``kin_iterations_to_25um``,
        ``kin_iterations_to_30um`` (-1: never), ``kin_converged`` (no convergence violation),
        ``kin_safety_decisions`` (decisions of the safety envelope), ``kin_stopped`` (it stopped the run);
        ``dyn_q<j>_start``, ``dyn_q<j>_final`` (max tracking error); ``dyn_iterations_to_paper``
        (first iteration with q4 ≤ 1° and q1, q2 ≤ 0.1°, -1: never); ``dyn_feasible``,
        ``dyn_converged`` (the convergence certificate); ``warnings`` (how many the run gave).
    """
    from ilcrot.experiments.pipeline import build_sensor, fast_trajectory
    from ilcrot.dynamic.loop import DynamicILC, DynamicProblem
    from ilcrot.kinematic.loop import KinematicILC, KinematicProblem
    from ilcrot.sim.sensors import DirectSensor
    from ilcrot.sim.servo import SimulatedServo

    if measure not in ("direct", "oct"):
        raise ValueError(f"measure: expected 'direct' or 'oct', got {measure!r}")
    sc = draw_scenario(base, seed, servo_spread=servo_spread)
    k_iter = sc.kinematic.iterations if kinematic_iterations is None else kinematic_iterations
    d_iter = sc.dynamic.iterations if dynamic_iterations is None else dynamic_iterations
    truth, nominal = sc.robot.true_robot(), sc.robot.nominal_robot()
    row: dict[str, Any] = {"noise_seed": sc.seed}
    for p in sc.servo.params():
        row[f"{p.name}_delay_ms"] = float(p.delay_s) * 1000.0
        row[f"{p.name}_freq_hz"] = float(p.natural_freq_hz)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        home = np.asarray(KinematicProblem(nominal, DirectSensor(truth)).home)
        if measure == "oct":
            # The scenario's whole rig (scanner, transmission, drift, clock), from the rough set-up
            # registration that register_scanner then fits, as the demo builds it.
            rig = sc.effective()
            sensor: Any = build_sensor(rig.replace(oct=dataclasses.replace(rig.oct, measure="oct")), truth, nominal, home)[0]
        else:
            sensor = DirectSensor(truth, noise_um=sc.oct.direct_noise_um, seed=sc.seed)
        problem = KinematicProblem(nominal, sensor, grid=sc.kinematic.grid, home=home, truth=truth)
        run = KinematicILC(problem, sc.kinematic.algorithm, sc.kinematic.safety).run(k_iter)
        q_ref = fast_trajectory(run, sc)
        fs = sc.trajectory.fs_hz
        servo = SimulatedServo(sc.servo.params(), fs_hz=fs, seed=sc.seed + sc.servo.seed_offset)
        dres = DynamicILC(DynamicProblem(q_ref, servo, fs_hz=fs), sc.dynamic.algorithm).run(d_iter)
    row.update(
        kin_start_peak_um=float(run.max_um[0]),
        kin_start_rms_um=float(run.rms_um[0]),
        kin_final_rms_um=float(run.rms_um[-1]),
        kin_final_peak_um=float(run.max_um[-1]),
        kin_final_true_rms_um=float(run.true_rms_um[-1]) if run.true_rms_um else math.nan,
    )
    for t in KINEMATIC_THRESHOLDS_UM:
        row[f"kin_iterations_to_{t:g}um"] = _first(run.rms_um, lambda v, t=t: v <= t)
    row["kin_converged"] = not run.convergence_violated
    row["kin_safety_decisions"] = len(run.decisions)
    row["kin_stopped"] = run.stopped
    err = dres.max_error_display()  # (iterations + 1, joints), deg / mm
    names = list(dres.names)
    for j, n in enumerate(names):
        row[f"dyn_{n}_start"] = float(err[0, j])
        row[f"dyn_{n}_final"] = float(err[-1, j])
    cols = [(names.index(n), lim) for n, lim in DYNAMIC_TARGET.items() if n in names]
    row["dyn_iterations_to_paper"] = _first(err, lambda e: all(e[j] <= lim for j, lim in cols))
    row["dyn_feasible"] = bool(dres.feasible)
    row["dyn_converged"] = bool(dres.converges)
    row["warnings"] = len(caught)
    return row
