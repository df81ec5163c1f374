"""``ilcrot kinematic``: the kinematic ILC on the simulated IRISS, with OCT (or direct) tips."""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from typing import Any

HELP = "kinematic ILC on the simulation: hold the tip still while the needle rolls"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``ilcrot kinematic``."""
    parser.add_argument("--seed", type=int, default=0, help="seed of the noise, the registration error and --random-robot")
    parser.add_argument("--json", metavar="FILE", help="write the results JSON here ('-' or omitted: stdout)")
    parser.add_argument("--iterations", type=int, default=4, help="ILC updates K (default 4, as the paper)")
    parser.add_argument("--measure", choices=("oct", "direct"), default="oct", help="simulated OCT scans (default) or the true tip plus noise")
    parser.add_argument("--gain", type=float, default=1.0, help="learning gain alpha (default 1)")
    parser.add_argument("--jacobian", choices=("central", "analytic"), default="central", help="nominal Jacobian (default: central difference, as the paper)")
    parser.add_argument("--learn-jacobian", action="store_true", help="learn the Jacobian from the measured tip motions (Broyden-type)")
    parser.add_argument("--averages", type=int, default=1, help="scans averaged per measurement (default 1)")
    parser.add_argument("--noise-um", type=float, default=3.0, help="noise per axis of --measure direct (um, default 3)")
    parser.add_argument("--random-robot", action="store_true", help="true robot drawn by IrissErrors.random(seed) instead of the default one")
    parser.add_argument("--error-scale", type=float, default=1.0, help="scale of IrissErrors.random (default 1)")
    parser.add_argument("--nominal-tip-distance-mm", type=float, default=None, help="tip distance of the nominal model (a wrong model; default: the true one)")


def run(args: argparse.Namespace) -> int:
    """Run the loop; JSON to --json or stdout, progress on stderr."""
    import ilcrot
    from ilcrot.kinematic import ConvergenceWarning, KinematicAlgorithm, KinematicILC, KinematicProblem
    from ilcrot.sensors import DirectSensor, SimulatedOct

    if args.iterations < 0:
        raise ValueError(f"--iterations: expected an int >= 0, got {args.iterations}")
    if args.averages < 1:
        raise ValueError(f"--averages: expected an int >= 1, got {args.averages}")
    errors = ilcrot.IrissErrors.random(args.seed, args.error_scale) if args.random_robot else ilcrot.IrissErrors.default()
    truth = ilcrot.Robot.iriss(errors)
    nominal = ilcrot.Robot.iriss() if args.nominal_tip_distance_mm is None else ilcrot.Robot.iriss(tip_distance_mm=args.nominal_tip_distance_mm)
    sensor: Any
    if args.measure == "oct":
        sensor = SimulatedOct(truth, nominal, seed=args.seed)
        noise_um = 2.0
    else:
        sensor = DirectSensor(truth, noise_um=args.noise_um, seed=args.seed)
        noise_um = max(args.noise_um, 0.5)
    problem = KinematicProblem(nominal, sensor, truth=truth)
    algorithm = KinematicAlgorithm(
        learning_gain=args.gain,
        jacobian=args.jacobian,
        learn_jacobian=args.learn_jacobian,
        scan_averages=args.averages,
        noise_um=noise_um,
    )
    print(f"kinematic ILC: {args.measure} measurement, {problem.grid.shape[0]} depths x {problem.grid.shape[1]} rolls, "
          f"gain {args.gain}, {args.iterations} iterations", file=sys.stderr)
    with warnings.catch_warnings():
        warnings.simplefilter("always", ConvergenceWarning)
        warnings.showwarning = lambda msg, cat, *a, **k: print(f"warning: {msg}", file=sys.stderr)
        result = KinematicILC(problem, algorithm).run(args.iterations, progress=sys.stderr)
    out = result.to_json()
    out.update({"seed": args.seed, "measure": args.measure, "learning_gain": args.gain, "learn_jacobian": args.learn_jacobian})
    text = json.dumps(out, indent=1)
    if args.json in (None, "-"):
        print(text)
    else:
        with open(args.json, "w", encoding="utf-8") as fh:
            fh.write(text + "\n")
    print(f"kinematic ILC: rms {out['rms_um'][0]:.1f} -> {out['rms_um'][-1]:.1f} um in {result.elapsed_s:.1f} s", file=sys.stderr)
    return 0
