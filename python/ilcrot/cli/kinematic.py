"""``ilcrot kinematic``: the kinematic ILC on the simulated IRISS, with OCT (or direct) tips.

``--state DIR`` saves every measurement round as it completes (atomically: a kill at any
instant leaves the last complete round intact); ``--resume DIR`` continues the run saved there,
and keeps saving to it. The options that define the run (everything but ``--iterations`` and
``--json``) are stored with it and must match on resume: a difference is refused, naming the
option. A resumed run writes the same JSON bytes as one never interrupted; to make that hold,
the JSON of a run with ``--state`` or ``--resume`` leaves out the wall time ``elapsed_s``
(printed on stderr instead).
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path
from typing import Any

HELP = "kinematic ILC on the simulation: hold the tip still while the needle rolls"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``ilcrot kinematic``."""
    parser.add_argument("--seed", type=int, default=0, help="seed of the noise, the registration error and --random-robot")
    parser.add_argument("--json", metavar="FILE", help="write the results JSON here ('-' or omitted: stdout)")
    parser.add_argument("--algorithm", choices=("ilcrot", "paper", "scan_efficient"), default="ilcrot",
                        help="ilcrot's default, the paper's (alpha 1, one scan a point, 4 updates), or the scan-efficient one "
                             "(identify the error model, scan only where it matters)")
    parser.add_argument("--iterations", type=int, default=None,
                        help="ILC updates K (default: the algorithm's own stopping rule; the paper's stops after 4)")
    parser.add_argument("--measure", choices=("oct", "direct"), default="oct", help="simulated OCT scans (default) or the true tip plus noise")
    parser.add_argument("--gain", type=float, default=None, help="learning gain alpha (default: the algorithm's, 1)")
    parser.add_argument("--jacobian", choices=("central", "analytic"), default=None, help="nominal Jacobian (default: the algorithm's, central difference as the paper)")
    parser.add_argument("--learn-jacobian", action="store_true", help="learn the Jacobian from the measured tip motions (Broyden-type)")
    parser.add_argument("--averages", type=int, default=None, help="scans averaged per measurement (default: the algorithm's, 1)")
    parser.add_argument("--noise-um", type=float, default=3.0, help="noise per axis of --measure direct (um, default 3)")
    parser.add_argument("--random-robot", action="store_true", help="true robot drawn by IrissErrors.random(seed) instead of the default one")
    parser.add_argument("--error-scale", type=float, default=1.0, help="scale of IrissErrors.random (default 1)")
    parser.add_argument("--nominal-tip-distance-mm", type=float, default=None, help="tip distance of the nominal model (a wrong model; default: the true one)")
    parser.add_argument("--depth-max-mm", type=float, default=2.0, help="deepest insertion of the grid beyond home (mm, default 2)")
    parser.add_argument("--depth-step-mm", type=float, default=0.5, help="depth step of the grid (mm, default 0.5)")
    parser.add_argument("--roll-max-deg", type=float, default=200.0, help="largest roll of the grid (deg, default 200)")
    parser.add_argument("--roll-step-deg", type=float, default=10.0, help="roll step of the grid (deg, default 10)")
    parser.add_argument("--fault", choices=("outliers", "lost", "registration", "burst", "saturation", "singular"), default=None,
                        help="inject one seeded fault (ilcrot.experiments.fault_scenarios) and watch the safety envelope answer it")
    parser.add_argument("--fault-seed", type=int, default=0, help="seed of the injected fault (default 0)")
    persist = parser.add_mutually_exclusive_group()
    persist.add_argument("--state", metavar="DIR", help="save each iteration here as it completes (a new or empty directory)")
    persist.add_argument("--resume", metavar="DIR", help="continue the run saved in DIR (same options; --iterations may grow) and keep saving there")


# The options that define a run: stored with --state, compared on --resume (named as on the
# command line, so a refusal names the option to fix).
_RUN_OPTIONS = ("seed", "algorithm", "measure", "gain", "jacobian", "learn_jacobian", "averages", "noise_um", "random_robot",
                "error_scale", "nominal_tip_distance_mm", "depth_max_mm", "depth_step_mm", "roll_max_deg", "roll_step_deg",
                "fault", "fault_seed")


def run_config(args: argparse.Namespace) -> dict[str, Any]:
    """The options of ``args`` that define the run, keyed ``--option``, JSON-ready."""
    return {"--" + name.replace("_", "-"): getattr(args, name) for name in _RUN_OPTIONS}


def _open_state(args: argparse.Namespace) -> Any:
    from ilcrot._internal.state import StateError, StateStore

    directory = args.resume if args.resume is not None else args.state
    if directory is None:
        return None
    if args.resume is not None and not (Path(directory) / "manifest.json").is_file():
        raise StateError(f"--resume {directory}: no saved run there (no manifest.json); start one with --state {directory}")
    try:
        store = StateStore(directory, kind="kinematic", config=run_config(args))
    except StateError as exc:
        raise StateError(f"{'--resume' if args.resume is not None else '--state'} {exc}") from exc
    if args.resume is not None and not store.iterations:
        raise StateError(f"--resume {directory}: the run saved there stopped before its first iteration; start it again with --state")
    if args.state is not None and store.iterations:
        raise StateError(
            f"--state {directory}: already holds a run saved up to iteration {store.iterations[-1]}; "
            f"continue it with --resume {directory}, or choose a new directory"
        )
    return store


def _um(v: float | None) -> str:
    return "n/a" if v is None else f"{v:.1f}"


def _algorithm(args: argparse.Namespace, noise_um: float | None) -> Any:
    """The algorithm of ``--algorithm``, with the overrides given on the command line."""
    import dataclasses

    from ilcrot.kinematic import KinematicAlgorithm

    base = {"ilcrot": KinematicAlgorithm(), "paper": KinematicAlgorithm.paper(),
            "scan_efficient": KinematicAlgorithm.scan_efficient()}[args.algorithm]
    changes: dict[str, Any] = {"noise_um": noise_um}
    for flag, field, value in (("--gain", "learning_gain", args.gain), ("--jacobian", "jacobian", args.jacobian),
                               ("--averages", "scan_averages", args.averages)):
        if value is not None:
            changes[field] = value
    if args.learn_jacobian:
        changes["learn_jacobian"] = True
    try:
        return dataclasses.replace(base, **changes)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"--gain/--jacobian/--averages: {exc}") from exc


def run(args: argparse.Namespace) -> int:
    """Run the loop; JSON to --json or stdout, progress on stderr."""
    from ilcrot.robot import IrissErrors, Robot
    from ilcrot.kinematic.loop import (
        ConvergenceWarning,
        KinematicGrid,
        KinematicILC,
        KinematicProblem,
        SafetyWarning,
    )
    from ilcrot.sim.sensors import DirectSensor, SimulatedOct

    if args.iterations is not None and not 0 <= args.iterations <= 50:
        raise ValueError(f"--iterations: expected an int in 0..50, got {args.iterations}")
    if args.averages is not None and args.averages < 1:
        raise ValueError(f"--averages: expected an int >= 1, got {args.averages}")
    try:
        grid = KinematicGrid.from_ranges(args.depth_max_mm, args.depth_step_mm, args.roll_max_deg, args.roll_step_deg)
    except ValueError as exc:
        raise ValueError(f"grid options (--depth-max-mm, --depth-step-mm, --roll-max-deg, --roll-step-deg): {exc}") from exc
    store = _open_state(args)
    errors = IrissErrors.random(args.seed, args.error_scale) if args.random_robot else IrissErrors.default()
    truth = Robot.iriss(errors)
    nominal = Robot.iriss() if args.nominal_tip_distance_mm is None else Robot.iriss(tip_distance_mm=args.nominal_tip_distance_mm)
    sensor: Any
    noise_um: float | None
    if args.measure == "oct":
        sensor = SimulatedOct(truth, nominal, seed=args.seed)
        noise_um = None  # the paper rig's noise, estimated from the first round
    else:
        sensor = DirectSensor(truth, noise_um=args.noise_um, seed=args.seed)
        noise_um = max(args.noise_um, 0.5)
    home: Any = None
    safety: Any = None
    fault: dict[str, Any] | None = None
    if args.fault is not None:
        from ilcrot.experiments.fault_scenarios import fault_envelope, fault_scenario
        from ilcrot.sim.faults import FaultySensor

        if args.fault_seed < 0:
            raise ValueError(f"--fault-seed: expected an int >= 0, got {args.fault_seed}")
        plan, home = fault_scenario(args.fault, args.fault_seed)
        sensor = FaultySensor(sensor, plan)
        safety = fault_envelope(args.fault)
        fault = {"kind": args.fault, "plan": plan.as_dict()}
    problem = KinematicProblem(nominal, sensor, grid=grid, truth=truth, **({} if home is None else {"home": home}))
    algorithm = _algorithm(args, noise_um)
    print(f"kinematic ILC: {args.algorithm} algorithm, {args.measure} measurement, {problem.grid.shape[0]} depths x "
          f"{problem.grid.shape[1]} rolls, " + (f"{args.iterations} iterations" if args.iterations is not None else "its own stopping rule"),
          file=sys.stderr)
    with warnings.catch_warnings():
        warnings.simplefilter("always", ConvergenceWarning)
        warnings.simplefilter("always", SafetyWarning)
        warnings.showwarning = lambda msg, cat, *a, **k: print(f"warning: {msg}", file=sys.stderr)
        result = KinematicILC(problem, algorithm, safety).run(
            args.iterations, progress=sys.stderr, state=store, resume=args.resume is not None
        )
    out = result.to_json(timing=store is None)
    out.update({"seed": args.seed, "measure": args.measure, "algorithm": args.algorithm,
                "learning_gain": algorithm.learning_gain, "learn_jacobian": algorithm.learn_jacobian})
    if fault is not None:
        fault["injected"] = sensor.counts()
        out["fault"] = fault
    text = json.dumps(out, indent=1)
    if args.json in (None, "-"):
        print(text)
    else:
        with open(args.json, "w", encoding="utf-8") as fh:
            fh.write(text + "\n")
    counts = {k: v for k, v in result.decision_counts().items() if v}
    last = next((v for v in reversed(out["rms_um"]) if v is not None), None)
    print(f"kinematic ILC: rms {_um(out['rms_um'][0])} -> {_um(last)} um ({result.scans} scans) in {result.elapsed_s:.1f} s"
          + (f"; safety: {', '.join(f'{k} {v}' for k, v in counts.items())}" if counts else "")
          + (f"; STOPPED: {result.stop_reason}" if result.stopped else ""), file=sys.stderr)
    return 0
