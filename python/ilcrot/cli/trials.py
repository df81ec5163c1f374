"""``ilcrot trials``: simulated subretinal injections, the paper's Table I from a needle-tissue model.

Runs the kinematic ILC on the scenario's robot (as ``ilcrot demo`` does), computes the four
arms' executed tip paths once, and puts ``--eyes`` seeded eyes through each. Prints the Table I
analogue (stdout; stderr when the JSON goes to stdout), writes the figures and ``trials.md``
to ``--out`` and the trials JSON to ``--json``. Every option is checked before any work
starts; a bad one is a single line naming it, exit status 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any, NoReturn

from ilcrot.cli._common import check_output_dir, check_output_file, load_config

HELP = "simulated insertion trials: the paper's Table I (rotation vs straight) from a needle-tissue model"


def _one_line_error(self: argparse.ArgumentParser, message: str) -> NoReturn:
    print(f"ilcrot trials: error: {message}", file=sys.stderr)
    sys.exit(2)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``ilcrot trials`` (values are converted in :func:`check`, so that every error is one line)."""
    parser.error = _one_line_error.__get__(parser)  # type: ignore[method-assign]
    parser.add_argument("--eyes", metavar="N", help="eyes per arm (default: the scenario's trials.eyes, 100)")
    parser.add_argument("--seed", metavar="S", help="seed of the eye population (default: the scenario's trials.seed, 0)")
    parser.add_argument("--roll-amplitude-deg", metavar="A", help="roll amplitude: the roll swings 0..2A (default: the scenario's, 100)")
    parser.add_argument("--roll-frequency-hz", metavar="F", help="roll frequency (default: the scenario's, 1)")
    parser.add_argument("--json", metavar="FILE", help="write the trials JSON here ('-': stdout)")
    parser.add_argument("--out", metavar="DIR", default="ilcrot-trials", help="figures and trials.md (default: ./ilcrot-trials)")
    parser.add_argument("--config", metavar="FILE", help="scenario TOML (see `ilcrot scenario`); default: built in")
    parser.add_argument("--no-map", action="store_true", help="skip the success map over roll amplitude x frequency")
    parser.add_argument("--no-sensitivity", action="store_true", help="skip the sensitivity study")
    parser.add_argument("--quiet", action="store_true", help="print nothing on stderr but errors")


def _int(flag: str, text: str | None, lo: int, hi: int | None = None) -> int | None:
    if text is None:
        return None
    try:
        value = int(text)
    except ValueError:
        raise ValueError(f"{flag}: expected an integer, got {text!r}") from None
    if value < lo or (hi is not None and value > hi):
        raise ValueError(f"{flag}: expected an integer in [{lo}, {hi if hi is not None else 'inf'}], got {value}")
    return value


def _float(flag: str, text: str | None, *, positive: bool) -> float | None:
    if text is None:
        return None
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{flag}: expected a number, got {text!r}") from None
    if not math.isfinite(value) or value < 0 or (positive and value == 0):
        raise ValueError(f"{flag}: expected a finite number {'> 0' if positive else '>= 0'}, got {text}")
    return value


def check(args: argparse.Namespace) -> dict[str, Any]:
    """Every option converted and checked, the scenario loaded; raises ValueError / OSError naming the flag."""
    from ilcrot.experiments.scenario import default_scenario

    opts: dict[str, Any] = {
        "eyes": _int("--eyes", args.eyes, 1, 100000),
        "seed": _int("--seed", args.seed, 0),
        "roll_amplitude_deg": _float("--roll-amplitude-deg", args.roll_amplitude_deg, positive=False),
        "roll_frequency_hz": _float("--roll-frequency-hz", args.roll_frequency_hz, positive=True),
    }
    scenario = load_config(args.config) if args.config else default_scenario()
    amp = next(v for v in (opts["roll_amplitude_deg"], scenario.trials.roll_amplitude_deg, scenario.trajectory.roll_amplitude_deg)
               if v is not None)
    roll = scenario.kinematic.grid.roll_deg
    if 2.0 * amp > roll[-1] - roll[0] + 1e-9:
        raise ValueError(f"--roll-amplitude-deg: the roll 0..2A must fit the learned grid's {roll[-1] - roll[0]:g}°, "
                         f"so A <= {(roll[-1] - roll[0]) / 2:g}; got {amp:g}")
    check_output_file("--json", args.json)
    out = check_output_dir("--out", args.out)
    return {**opts, "scenario": scenario, "out": out}


def run(args: argparse.Namespace) -> int:
    """Check the options, run the trials, print the table, write the JSON and the figures."""
    opts = check(args)
    from ilcrot._internal.progress import message
    from ilcrot.experiments.sweep_trials import learned_run
    from ilcrot.trials import run_trials

    sc = opts["scenario"]
    progress = None if args.quiet else sys.stderr
    message(f"ilcrot trials: kinematic ILC on the scenario's robot ({sc.oct.measure} measurement)", quiet=args.quiet)
    run_ = learned_run(sc, progress=progress)
    res = run_trials(
        sc, run_, eyes=opts["eyes"], seed=opts["seed"], roll_amplitude_deg=opts["roll_amplitude_deg"],
        roll_frequency_hz=opts["roll_frequency_hz"], with_map=not args.no_map, with_sensitivity=not args.no_sensitivity,
        progress=progress,
    )
    data = res.to_json()
    text = json.dumps(data, indent=1, allow_nan=False)
    table_stream = sys.stderr if args.json == "-" else sys.stdout
    print(res.table_text(), file=table_stream, end="")
    if args.json == "-":
        print(text)
    elif args.json is not None:
        Path(args.json).write_text(text + "\n", encoding="utf-8")
    files = res.write_figures(opts["out"])
    md = opts["out"] / "trials.md"
    md.write_text("# Simulated insertion trials\n\n" + res.markdown(), encoding="utf-8")
    message(f"ilcrot trials: wrote {len(files)} figures and {md.name} to {opts['out']} in {res.elapsed_s['total_s']:.0f} s",
            quiet=args.quiet)
    return 0
