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

from ilcrot.cli._common import (
    MAX_ITERATIONS,
    UsageError,
    check_config,
    check_count,
    check_iterations,
    check_number,
    check_output_file,
    check_seed,
    check_state_dir,
    load_config,
    plural,
    show_warning,
)

HELP = "kinematic ILC on the simulation: hold the tip still while the needle rolls"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``ilcrot kinematic``."""
    parser.add_argument("--seed", type=int, default=None,
                        help="seed of the noise, the registration error and --random-robot (default: the scenario's with --config, else 0)")
    parser.add_argument("--config", metavar="FILE",
                        help="scenario TOML (see `ilcrot scenario`): the robot, the OCT rig and its registration, the grid, the "
                             "safety envelope and the iterations come from it, as in `ilcrot demo`")
    parser.add_argument("--json", metavar="FILE", help="write the results JSON here ('-' or omitted: stdout)")
    parser.add_argument("--algorithm", choices=("ilcrot", "paper", "scan_efficient"), default="ilcrot",
                        help="ilcrot's default, the paper's (alpha 1, one scan a point, 4 updates), or the scan-efficient one "
                             "(identify the error model, scan only where it matters)")
    parser.add_argument("--iterations", type=int, default=None,
                        help=f"ILC updates K, 0..{MAX_ITERATIONS} (default: the scenario's with --config, else the algorithm's own "
                             "stopping rule; the paper's stops after 4)")
    parser.add_argument("--measure", choices=("oct", "direct"), default=None,
                        help="simulated OCT scans (default) or the true tip plus noise")
    parser.add_argument("--gain", type=float, default=None, help="learning gain alpha > 0 (default: the algorithm's, 1)")
    parser.add_argument("--jacobian", choices=("central", "analytic"), default=None, help="nominal Jacobian (default: the algorithm's, central difference as the paper)")
    parser.add_argument("--learn-jacobian", action="store_true", help="learn the Jacobian from the measured tip motions (Broyden-type)")
    parser.add_argument("--averages", type=int, default=None, help="scans averaged per measurement, >= 1 (default: the algorithm's, 1)")
    parser.add_argument("--noise-um", type=float, default=3.0, help="noise per axis of --measure direct (µm, default 3)")
    parser.add_argument("--random-robot", action="store_true", help="true robot drawn by IrissErrors.random(seed) instead of the default one")
    parser.add_argument("--error-scale", type=float, default=1.0, help="scale of IrissErrors.random (default 1)")
    parser.add_argument("--nominal-tip-distance-mm", type=float, default=None, help="tip distance of the nominal model (a wrong model; default: the true one)")
    parser.add_argument("--depth-max-mm", type=float, default=None, help="deepest insertion of the grid beyond home (mm, default 2)")
    parser.add_argument("--depth-step-mm", type=float, default=None, help="depth step of the grid (mm, default 0.5)")
    parser.add_argument("--roll-max-deg", type=float, default=None, help="largest roll of the grid (deg, default 200)")
    parser.add_argument("--roll-step-deg", type=float, default=None, help="roll step of the grid (deg, default 10)")
    parser.add_argument("--fault", choices=("outliers", "lost", "registration", "burst", "saturation", "singular"), default=None,
                        help="inject one seeded fault (ilcrot.experiments.fault_scenarios) and watch the safety envelope answer it")
    parser.add_argument("--fault-seed", type=int, default=0, help="seed of the injected fault (default 0)")
    parser.add_argument("--quiet", action="store_true", help="print nothing on stderr but errors")
    persist = parser.add_mutually_exclusive_group()
    persist.add_argument("--state", metavar="DIR", help="save each iteration here as it completes (a new or empty directory)")
    persist.add_argument("--resume", metavar="DIR", help="continue the run saved in DIR (same options; --iterations may grow) and keep saving there")


# The options that define a run: stored with --state, compared on --resume (named as on the
# command line, so a refusal names the option to fix).
_RUN_OPTIONS = ("seed", "config", "algorithm", "measure", "gain", "jacobian", "learn_jacobian", "averages", "noise_um", "random_robot",
                "error_scale", "nominal_tip_distance_mm", "depth_max_mm", "depth_step_mm", "roll_max_deg", "roll_step_deg",
                "fault", "fault_seed")


def run_config(args: argparse.Namespace) -> dict[str, Any]:
    """The options of ``args`` that define the run, keyed ``--option``, JSON-ready (``--config``
    by the SHA-256 of the file's bytes: an edited scenario is another run)."""
    out = {"--" + name.replace("_", "-"): getattr(args, name) for name in _RUN_OPTIONS}
    if args.config is not None:
        import hashlib

        out["--config"] = hashlib.sha256(Path(args.config).read_bytes()).hexdigest()
    return out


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


def _check(args: argparse.Namespace) -> None:
    """Every option in range and every path usable, before any work (UsageError naming the flag)."""
    for flag, value in (("--seed", args.seed), ("--fault-seed", args.fault_seed)):
        check_seed(flag, value)
    check_config("--config", args.config)
    check_iterations("--iterations", args.iterations)
    check_count("--averages", args.averages, 1, 1000)
    check_number("--gain", args.gain, positive=True)
    check_number("--noise-um", args.noise_um, lo=0.0, hi=1000.0)
    check_number("--error-scale", args.error_scale, lo=0.0, hi=100.0)
    check_number("--nominal-tip-distance-mm", args.nominal_tip_distance_mm, positive=True, hi=1000.0)
    for flag in ("--depth-max-mm", "--depth-step-mm", "--roll-max-deg", "--roll-step-deg"):
        check_number(flag, getattr(args, flag[2:].replace("-", "_")), positive=flag != "--depth-max-mm",
                     lo=0.0 if flag == "--depth-max-mm" else None)
    check_output_file("--json", args.json)
    check_state_dir("--state", args.state)
    if args.config is not None:
        for flag, given in (("--random-robot", args.random_robot), ("--error-scale", args.error_scale != 1.0),
                            ("--nominal-tip-distance-mm", args.nominal_tip_distance_mm is not None)):
            if given:
                raise UsageError(f"{flag}: not used with --config (the scenario's [robot] section sets the robot)")


def _scenario(args: argparse.Namespace) -> Any:
    """The scenario of ``--config`` with ``--seed`` and ``--measure`` applied (None without it);
    fills in the defaults the run is stored under."""
    if args.config is None:
        args.seed = 0 if args.seed is None else args.seed
        args.measure = args.measure or "oct"
        for name, default in (("depth_max_mm", 2.0), ("depth_step_mm", 0.5), ("roll_max_deg", 200.0), ("roll_step_deg", 10.0)):
            if getattr(args, name) is None:
                setattr(args, name, default)
        return None
    import dataclasses


    sc: Any = load_config(args.config)
    if args.seed is not None:
        sc = sc.replace(seed=args.seed)
    if args.measure is not None:
        sc = sc.replace(oct=dataclasses.replace(sc.oct, measure=args.measure))
    args.seed, args.measure = sc.seed, sc.oct.measure
    if args.iterations is None:
        args.iterations = sc.kinematic.iterations
    return sc


def _grid(args: argparse.Namespace, sc: Any) -> Any:
    from ilcrot.kinematic.loop import KinematicGrid

    given = [getattr(args, n) for n in ("depth_max_mm", "depth_step_mm", "roll_max_deg", "roll_step_deg")]
    if sc is not None and all(v is None for v in given):
        return sc.kinematic.grid
    if sc is not None:
        raise UsageError("--depth-max-mm: the grid options are not used with --config (set [kinematic.grid] in the scenario)")
    try:
        return KinematicGrid.from_ranges(*given)
    except ValueError as exc:
        raise UsageError(f"--depth-max-mm/--depth-step-mm/--roll-max-deg/--roll-step-deg: {exc}") from exc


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
            try:
                dataclasses.replace(base, **{field: value})
            except (TypeError, ValueError) as exc:  # the algorithm's message names its field; the user knows the flag
                raise UsageError(f"{flag}: {str(exc).replace(field, flag)}") from None
    if args.learn_jacobian:
        changes["learn_jacobian"] = True
    return dataclasses.replace(base, **changes)


def _rig(args: argparse.Namespace, sc: Any) -> tuple[Any, Any, Any, Any, float | None]:
    """(truth, nominal, home or None, sensor, noise_um) of the scenario or of the flags."""
    from ilcrot.robot import IrissErrors, Robot
    from ilcrot.sim.sensors import DirectSensor, SimulatedOct

    if sc is not None:
        from ilcrot.experiments.pipeline import build_sensor, robots

        eff = sc.effective()
        truth, nominal, home = robots(eff)
        sensor, _ = build_sensor(eff, truth, nominal, home)
        return truth, nominal, home, sensor, None if args.measure == "oct" else max(min(eff.oct.direct_noise_um), 0.5)
    errors = IrissErrors.random(args.seed, args.error_scale) if args.random_robot else IrissErrors.default()
    truth = Robot.iriss(errors)
    nominal = Robot.iriss() if args.nominal_tip_distance_mm is None else Robot.iriss(tip_distance_mm=args.nominal_tip_distance_mm)
    if args.measure == "oct":
        return truth, nominal, None, SimulatedOct(truth, nominal, seed=args.seed), None  # noise estimated from round 0
    return truth, nominal, None, DirectSensor(truth, noise_um=args.noise_um, seed=args.seed), max(args.noise_um, 0.5)


#: The state store of the run in progress, for the Ctrl-C line (see :func:`interrupted`).
_STORE: list[Any] = []


def interrupted(args: argparse.Namespace, argv: list[str]) -> str:
    """What a Ctrl-C leaves: the iterations saved and the command that continues them."""
    import shlex

    store = _STORE[-1] if _STORE else None
    if store is None or not store.iterations:
        hint = "" if args.state or args.resume else "; run with --state DIR to make a run resumable"
        return "nothing was saved" + hint
    words, k = list(argv), 0
    while k < len(words):
        if words[k] == "--state":
            words[k] = "--resume"
        elif words[k].startswith("--state="):
            words[k] = "--resume=" + words[k][len("--state="):]
        k += 1
    last = store.iterations[-1]
    return (f"iterations 0..{last} saved in {store.directory} ({plural(last, 'update')}); continue with: "
            f"ilcrot {shlex.join(words)}")


def _printer(quiet: bool, bar: Any) -> Any:
    """An observer: one line per round (µm) and the progress bar's step."""
    from ilcrot._internal.progress import message

    def observe(ws: Any, k: int) -> None:
        h = ws.h
        n_dec = sum(1 for d in h.decisions if d.iteration == k)
        bar.close()
        message(f"kinematic ILC: iteration {k}: rms {h.rms_um[-1]:8.2f} µm, max {h.max_um[-1]:8.2f} µm"
                + (f" (true rms {h.true_rms_um[-1]:.2f} µm)" if h.true_rms_um else "")
                + (f"; {plural(n_dec, 'safety decision')}" if n_dec else ""), quiet=quiet)
        bar.update(1, f"iteration {k}")

    return observe


def _resume_note(args: argparse.Namespace, store: Any, k_max: int) -> str:
    saved = store.iterations[-1]
    if k_max < saved:
        return (f"--resume {args.resume}: {plural(saved, 'iteration')} saved there; the run stops at {k_max} "
                f"({'--iterations' if args.iterations is not None else 'the algorithm'}), so it uses the first {k_max} "
                f"and runs none; give --iterations {saved} or more to continue it")
    return f"--resume {args.resume}: {plural(saved, 'iteration')} saved there; running up to {k_max}"


def _execute(args: argparse.Namespace, ilc: Any, store: Any) -> Any:
    """The loop, round by round, with progress and the resume notes."""
    from ilcrot._internal.progress import Progress, message

    quiet = args.quiet
    k_max = args.iterations if args.iterations is not None else ilc.algorithm.max_updates
    if ilc.algorithm.efficient is not None:
        if store is not None:
            raise UsageError("--state: the scan-efficient algorithm does not save checkpoints yet; run it without --state/--resume")
        return ilc.run(args.iterations, progress=None if quiet else sys.stderr)
    if store is not None and args.resume is not None:
        message(_resume_note(args, store, k_max), quiet=quiet)
    saved = store.iterations[-1] if store is not None and args.resume is not None else None
    with Progress("kinematic ILC", k_max + 1, quiet=quiet) as bar:
        ws = ilc.start(state=store, resume=args.resume is not None, iterations=args.iterations,
                       observers=[_printer(quiet, bar)])
        bar.done = ws.rounds
        while (ws.rounds <= k_max if args.iterations is not None else not ws.finished) and ws.step():
            pass
    if saved is not None:
        ran = max(ws.rounds - 1 - saved, 0)
        message(f"kinematic ILC: resumed from {store.directory} after iteration {min(saved, ws.rounds - 1)}, "
                f"ran {plural(ran, 'more iteration')}", quiet=quiet)
    return ws.result()


def _summary(args: argparse.Namespace, result: Any, out: dict[str, Any]) -> str:
    counts = {k: v for k, v in result.decision_counts().items() if v}
    last = next((v for v in reversed(out["rms_um"]) if v is not None), None)
    return (f"kinematic ILC: rms {_um(out['rms_um'][0])} -> {_um(last)} µm ({plural(result.scans, 'scan')}) in "
            f"{result.elapsed_s:.1f} s" + (f"; safety: {', '.join(f'{k} {v}' for k, v in counts.items())}" if counts else "")
            + (f"; STOPPED: {result.stop_reason}" if result.stopped else ""))


def run(args: argparse.Namespace) -> int:
    """Run the loop; JSON to --json or stdout, progress on stderr."""
    from ilcrot._internal.progress import message
    from ilcrot.kinematic.loop import (
        ConvergenceWarning,
        KinematicILC,
        KinematicProblem,
        SafetyWarning,
    )

    _check(args)
    sc = _scenario(args)
    grid = _grid(args, sc)
    algorithm = _algorithm(args, None)
    store = _open_state(args)
    _STORE.append(store)
    truth, nominal, home, sensor, noise_um = _rig(args, sc)
    algorithm = _algorithm(args, noise_um)
    safety: Any = sc.kinematic.safety if sc is not None else None
    fault: dict[str, Any] | None = None
    if args.fault is not None:
        from ilcrot.experiments.fault_scenarios import fault_envelope, fault_scenario
        from ilcrot.sim.faults import FaultySensor

        plan, home = fault_scenario(args.fault, args.fault_seed)
        sensor = FaultySensor(sensor, plan)
        safety = fault_envelope(args.fault)
        fault = {"kind": args.fault, "plan": plan.as_dict()}
    problem = KinematicProblem(nominal, sensor, grid=grid, truth=truth, **({} if home is None else {"home": home}))
    message(f"kinematic ILC: {args.algorithm} algorithm, {args.measure} measurement, {problem.grid.shape[0]} depths x "
            f"{problem.grid.shape[1]} rolls, " + (plural(args.iterations, "iteration") if args.iterations is not None
                                                  else "its own stopping rule"), quiet=args.quiet)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore" if args.quiet else "always", ConvergenceWarning)
        warnings.simplefilter("ignore" if args.quiet else "always", SafetyWarning)
        warnings.showwarning = show_warning
        result = _execute(args, KinematicILC(problem, algorithm, safety), store)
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
    summary = _summary(args, result, out)
    counts = result.decision_counts()
    if result.stopped or counts.get("unconverged", 0) or counts.get("unresponsive", 0):
        print(summary, file=sys.stderr)  # a stop, frozen or unconverged points: said even under --quiet
    else:
        message(summary, quiet=args.quiet)
    return 0
