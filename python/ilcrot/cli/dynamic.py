"""``ilcrot dynamic``: the dynamic ILC on the simulated IRISS servos and the paper's fast
trajectory; JSON ``{"joints": [{"name", "unit", "max_error": [...]}, ...], ...}`` with index 0
before learning and ``k`` after ``k`` updates (deg for q1, q2, q4; mm for q3)."""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from typing import Any

from ilcrot.cli._common import (
    MAX_DYNAMIC_ITERATIONS,
    UsageError,
    check_config,
    check_iterations,
    check_number,
    check_output_file,
    check_seed,
    load_config,
    plural,
    show_warning,
)

HELP = "dynamic ILC: make every joint track the fast trajectory (simulated servos)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the command's options."""
    parser.add_argument("--seed", type=int, default=None, help="noise seed of the servos (default: the scenario's with --config, else 0)")
    parser.add_argument("--config", metavar="FILE",
                        help="scenario TOML (see `ilcrot scenario`): the servos, the sample rate, the iterations and the "
                             "algorithm come from it; the trajectory stays the paper's (not the demo's learned one)")
    parser.add_argument("--json", metavar="FILE", help="write the JSON here (default: stdout)")
    parser.add_argument("--iterations", type=int, default=None,
                        help=f"ILC updates, 0..{MAX_DYNAMIC_ITERATIONS} (default: the scenario's with --config, else 10)")
    parser.add_argument("--paper", action="store_true",
                        help="the paper's algorithm (DynamicILCConfig.paper()) instead of ilcrot's default")
    parser.add_argument("--method", choices=("phase_only", "norm_optimal"), default=None,
                        help="learning filter: the paper's phase-only inversion or norm-optimal "
                             "(default: the algorithm's own)")
    parser.add_argument("--gain", type=float, default=None, help="learning gain > 0 (default: the algorithm's own, 1)")
    parser.add_argument("--no-saturation-aware", action="store_true",
                        help="learn as the paper does, without projecting onto the limits")
    parser.add_argument("--roll-limit-deg", type=float, default=None, metavar="DEG",
                        help="narrow q4's position limits to +/-DEG (e.g. 95: the +/-100 deg "
                             "roll becomes infeasible)")
    parser.add_argument("--quiet", action="store_true", help="print nothing on stderr but errors")


def _check(args: argparse.Namespace) -> None:
    check_seed("--seed", args.seed)
    check_config("--config", args.config)
    check_iterations("--iterations", args.iterations, hi=MAX_DYNAMIC_ITERATIONS)
    check_number("--gain", args.gain, positive=True)
    check_number("--roll-limit-deg", args.roll_limit_deg, positive=True, hi=360.0)
    check_output_file("--json", args.json)


def _setup(args: argparse.Namespace) -> tuple[Any, Any, Any, int]:
    """(servo, trajectory, algorithm, iterations) from ``--config`` or the built-in defaults."""
    from ilcrot.dynamic import DynamicILCConfig
    from ilcrot.dynamic.trajectories import PaperTrajectory, paper_trajectory
    from ilcrot.sim.servo import SimulatedServo, iriss_servos

    if args.config is not None:
        from ilcrot.experiments.pipeline import build_servo

        sc: Any = load_config(args.config)
        if args.seed is not None:
            sc = sc.replace(seed=args.seed)
        args.seed = sc.seed
        config = sc.dynamic.paper_algorithm if args.paper else sc.dynamic.algorithm
        fs_hz = sc.trajectory.fs_hz
        params = sc.effective().servo.params()
        iterations = sc.dynamic.iterations if args.iterations is None else args.iterations
        seed = sc.seed + sc.servo.seed_offset
        if args.roll_limit_deg is None:
            servo = build_servo(sc)
            return servo, paper_trajectory(dataclasses.replace(PaperTrajectory(), fs_hz=fs_hz)), config, iterations
    else:
        args.seed = 0 if args.seed is None else args.seed
        config = DynamicILCConfig.paper() if args.paper else DynamicILCConfig()
        params, fs_hz, seed = iriss_servos(), None, args.seed
        iterations = 10 if args.iterations is None else args.iterations
    if args.roll_limit_deg is not None:
        lim = math.radians(args.roll_limit_deg)
        params = (*params[:3], dataclasses.replace(params[3], position_min=-lim, position_max=lim))
    if fs_hz is None:
        return SimulatedServo(params, seed=seed), paper_trajectory(), config, iterations
    servo = SimulatedServo(params, fs_hz=fs_hz, seed=seed)
    return servo, paper_trajectory(dataclasses.replace(PaperTrajectory(), fs_hz=fs_hz)), config, iterations


def _algorithm(args: argparse.Namespace, config: Any) -> Any:
    changes: dict[str, Any] = {}
    for flag, field, value in (("--method", "method", args.method), ("--gain", "learning_gain", args.gain)):
        if value is not None:
            try:
                dataclasses.replace(config, **{field: value})
            except (TypeError, ValueError) as exc:  # the config names its field; the user knows the flag
                raise UsageError(f"{flag}: {str(exc).replace(field, flag)}") from None
            changes[field] = value
    if args.no_saturation_aware:
        changes["saturation_aware"] = False
    return dataclasses.replace(config, **changes)


def _observer(quiet: bool, bar: Any) -> Any:
    """One line per trial (deg for q1, q2, q4; mm for q3) and the progress bar's step."""
    from ilcrot._internal.progress import message

    def observe(ws: Any, step: Any) -> None:
        p = ws.problem
        bar.close()
        message(f"dynamic ILC: iteration {step.iteration}: max error " + ", ".join(
            f"{n} {v * (180 / math.pi if un == 'rad' else 1):.4g} {'deg' if un == 'rad' else un}"
            for n, v, un in zip(p.names or (), step.max_error, p.units or ())), quiet=quiet)
        bar.update(1, f"iteration {step.iteration}")

    return observe


def _summaries(out: dict[str, Any]) -> list[str]:
    """One line each for infeasible stretches and an unproven convergence."""
    lines = []
    segs = out.get("infeasible") or []
    if segs:
        joints = sorted({s["joint"] for s in segs})
        lines.append(f"dynamic ILC: the trajectory is infeasible in {plural(len(segs), 'segment')} "
                     f"({', '.join(joints)}: beyond the actuators' limits; see \"infeasible\" in the JSON)")
    if out.get("converges") is False:
        lines.append("dynamic ILC: convergence is not certified for every joint (see \"certificate\" in the JSON)")
    return lines


def run(args: argparse.Namespace) -> int:
    """Run the loop and write the JSON; progress goes to stderr."""
    import warnings

    from ilcrot._internal.progress import Progress, message
    from ilcrot.dynamic import DynamicILC, DynamicProblem, result_json

    _check(args)
    servo, q_ref, config, iterations = _setup(args)
    config = _algorithm(args, config)
    ilc = DynamicILC(DynamicProblem(q_ref, servo, fs_hz=servo.fs_hz), config)
    message("dynamic ILC: identifying each joint from a step run", quiet=args.quiet)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore" if args.quiet else "always")
        warnings.showwarning = show_warning
        with Progress("dynamic ILC", iterations + 1, quiet=args.quiet) as bar:
            res = ilc.run(iterations, observers=[_observer(args.quiet, bar)])
    floor = ilc.noise_floor(res.commands[-1])
    out = result_json(res, ilc.problem, noise_floor=floor)
    out["seed"] = args.seed
    text = json.dumps(out, indent=2)
    if args.json and args.json != "-":
        with open(args.json, "w", encoding="utf-8") as fh:
            fh.write(text + "\n")
        message(f"dynamic ILC: wrote {args.json}", quiet=args.quiet)
    else:
        print(text)
    for line in _summaries(out):
        print(line, file=sys.stderr)  # said even under --quiet: the result is not what was asked for
    return 0
