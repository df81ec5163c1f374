"""``ilcrot sweep``: Monte Carlo over scenario draws (robot errors, noise, servos).

Draw ``s`` (for ``s`` in ``seed0 .. seed0 + draws - 1``) is :func:`ilcrot.experiments.sweep_task.draw`
of the scenario; the draws run in parallel on this machine (``--workers``, default: the CPU
count) or on a Dask cluster (``--scheduler tcp://host:8786``, needs ``ilcrot[dask]``), and
give the same table either way. Writes ``DIR/sweep.csv`` (one row per draw, in seed order),
``DIR/sweep_summary.png`` and, with ``--json``, the summary statistics.

``--study trials`` runs a trials study instead (:mod:`ilcrot.experiments.sweep_trials`):
``--draws`` eyes of seed ``--seed0`` through the four arms, in chunks of 100 eyes, with the
arms' paths computed once from the scenario; writes ``DIR/trials_sweep.csv`` and, with
``--json``, the trials JSON's ``arms`` and ``fisher_p``.
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

from ilcrot.cli._common import (
    MAX_DYNAMIC_ITERATIONS,
    UsageError,
    check_config,
    check_count,
    check_iterations,
    check_output_dir,
    check_output_file,
    check_seed,
    load_config,
    plural,
)

HELP = "Monte Carlo over scenario draws (robot errors, noise, servos): a table and a summary figure"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``ilcrot sweep``."""
    parser.add_argument("--draws", type=int, default=100, metavar="N", help="number of draws (default: 100)")
    parser.add_argument("--seed0", type=int, default=0, metavar="S", help="seed of the first draw (default: 0)")
    parser.add_argument("--config", metavar="FILE", help="base scenario TOML (see `ilcrot scenario`); default: built in")
    parser.add_argument("--workers", type=int, metavar="W", help="local worker processes (default: the CPU count)")
    parser.add_argument("--scheduler", metavar="ADDRESS", help="run on this dask.distributed scheduler (tcp://host:port)")
    parser.add_argument("--measure", choices=("direct", "oct"), default="direct",
                        help="tip measurement in the kinematic ILC: true tip plus noise (default, fast) or simulated OCT")
    parser.add_argument("--servo-spread", type=float, default=0.1, metavar="F",
                        help="servo delay and natural frequency drawn within ±F of the scenario's (default: 0.1; 0: fixed)")
    parser.add_argument("--kinematic-iterations", type=int, metavar="K", help="kinematic ILC updates (default: the scenario's)")
    parser.add_argument("--dynamic-iterations", type=int, metavar="K", help="dynamic ILC updates (default: the scenario's)")
    parser.add_argument("--out", metavar="DIR", default="ilcrot-sweep", help="output directory (default: ./ilcrot-sweep)")
    parser.add_argument("--json", metavar="FILE", help="also write the summary statistics as JSON ('-': stdout)")
    parser.add_argument("--quiet", action="store_true", help="print nothing on stderr but errors")
    parser.add_argument("--study", choices=("method", "trials"), default="method",
                        help="what to sweep: the method's draws (default) or a trials study of --draws eyes")


def _check(args: argparse.Namespace) -> None:
    check_count("--draws", args.draws, 1, 1_000_000)
    check_seed("--seed0", args.seed0)
    check_count("--workers", args.workers, 1, 1024)
    if args.workers is not None and args.scheduler is not None:
        raise UsageError("--workers: not used with --scheduler (the cluster's workers run the draws)")
    if not (math.isfinite(args.servo_spread) and 0.0 <= args.servo_spread < 1.0):
        raise UsageError(f"--servo-spread: expected a fraction in [0, 1), got {args.servo_spread:g}")
    check_iterations("--kinematic-iterations", args.kinematic_iterations)
    check_iterations("--dynamic-iterations", args.dynamic_iterations, hi=MAX_DYNAMIC_ITERATIONS)
    check_config("--config", args.config)
    check_output_file("--json", args.json)
    check_output_dir("--out", args.out)


def _unconverged(rows: list[dict[str, Any]]) -> str:
    """One line on the draws that did not converge, were stopped or were infeasible ("" if none)."""
    what = {"kin_converged": "kinematic ILC unconverged", "kin_stopped": "stopped by the safety envelope",
            "dyn_converged": "dynamic ILC uncertified", "dyn_feasible": "trajectory infeasible"}
    parts = []
    for key, label in what.items():
        bad = [r for r in rows if key in r and (bool(r[key]) if key == "kin_stopped" else r[key] is False)]
        if bad:
            parts.append(f"{label} in {plural(len(bad), 'draw')}")
    return "; ".join(parts) + f" of {len(rows)}" if parts else ""


def _finite(value: Any) -> Any:
    """``value`` with NaN (a statistic over no draws) as None, so the JSON is standard."""
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def run(args: argparse.Namespace) -> int:
    """Run the sweep, write the table and the figure, print the summary on stderr."""
    from ilcrot.experiments.scenario import default_scenario
    from ilcrot.experiments.sweep import run_sweep, write_table
    from ilcrot.experiments.sweep_summary import (
        summary_figure,
        summary_text,
        sweep_summary,
    )
    from ilcrot.experiments.sweep_task import draw, draw_scenario

    _check(args)
    scenario = load_config(args.config) if args.config else default_scenario()
    if args.study == "trials":
        return _trials(args, scenario)
    task = functools.partial(
        draw, base=scenario.as_dict(), measure=args.measure, servo_spread=args.servo_spread,
        kinematic_iterations=args.kinematic_iterations, dynamic_iterations=args.dynamic_iterations,
    )
    draw_scenario(task.keywords["base"], args.seed0, servo_spread=args.servo_spread)  # fail here, not in every worker
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    seeds = list(range(args.seed0, args.seed0 + args.draws))
    rows = run_sweep(task, seeds, workers=args.workers, scheduler=args.scheduler, progress=not args.quiet)
    elapsed = time.perf_counter() - t0
    table = write_table(rows, out / "sweep.csv")
    figure = out / "sweep_summary.png"
    summary_figure(rows, figure)
    summary = sweep_summary(rows)
    summary["elapsed_s"] = elapsed
    where = f"on {args.scheduler}" if args.scheduler else f"with {args.workers or 'all'} local workers"
    if not args.quiet:
        print(f"ilcrot sweep: {summary_text(summary)}", file=sys.stderr)
        print(f"ilcrot sweep: {plural(args.draws, 'draw')} {where} in {elapsed:.1f} s; wrote {table} and {figure}", file=sys.stderr)
    failed = _unconverged(rows)
    if failed:
        print(f"ilcrot sweep: {failed} (see {table})", file=sys.stderr)
    if args.json:
        text = json.dumps(_finite(summary), indent=2, allow_nan=False)
        if args.json == "-":
            print(text)
        else:
            Path(args.json).write_text(text + "\n", encoding="utf-8")
    return 0


def _trials(args: argparse.Namespace, scenario: Any) -> int:
    """``--study trials``: --draws eyes through the four arms, the paths computed once here."""
    from ilcrot.experiments.sweep import write_table
    from ilcrot.experiments.sweep_trials import learned_run, run_trials_sweep

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    run = learned_run(scenario, measure=args.measure, progress=None if args.quiet else sys.stderr)
    rows, summary = run_trials_sweep(scenario, run, eyes=args.draws, seed=args.seed0, workers=args.workers,
                                     scheduler=args.scheduler, progress=not args.quiet)
    summary["elapsed_s"] = time.perf_counter() - t0
    table = write_table(rows, out / "trials_sweep.csv")
    rates = ", ".join(f"{a['name']} {a['successes']}/{a['eyes']}" for a in summary["arms"])
    if not args.quiet:
        print(f"ilcrot sweep: trials of {plural(args.draws, 'eye')}: {rates}; rotation vs straight Fisher p = {summary['fisher_p']:.3g}; "
              f"{summary['elapsed_s']:.1f} s; wrote {table}", file=sys.stderr)
    if args.json:
        text = json.dumps(summary, indent=2, allow_nan=False)
        if args.json == "-":
            print(text)
        else:
            Path(args.json).write_text(text + "\n", encoding="utf-8")
    return 0
