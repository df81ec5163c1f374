"""``ilcrot faults``: the fault-injection campaign: seeded kinematic-ILC runs with
faults, each beside its clean twin, judged for safety and recovery; a table, a summary and
three figures."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any
from pathlib import Path

from ilcrot.cli._common import (
    MAX_ITERATIONS,
    check_config,
    check_count,
    check_iterations,
    check_output_dir,
    check_output_file,
    check_seed,
    load_config,
    plural,
)

HELP = "fault-injection campaign: seeded faulty kinematic-ILC runs, checked for safety and recovery"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the command's arguments."""
    parser.add_argument("--runs", type=int, default=200, help="runs, cycling through the fault kinds (default 200)")
    parser.add_argument("--seed", type=int, default=0, help="master seed of the campaign (default 0)")
    parser.add_argument("--iterations", type=int, default=None,
                        help=f"kinematic ILC updates per run, 1..{MAX_ITERATIONS} (default: the scenario's with --config, else 4)")
    parser.add_argument("--measure", choices=("direct", "oct"), default=None,
                        help="true tip plus noise (default), or a simulated OCT volume per scan (~100x slower)")
    parser.add_argument("--config", metavar="FILE",
                        help="scenario TOML (see `ilcrot scenario`): its grid, measurement, direct noise and iterations "
                             "(each run's robot stays the campaign's seeded random draw)")
    parser.add_argument("--out", default="ilcrot-faults", help="directory for faults.csv, summary.json and the figures")
    parser.add_argument("--json", default=None, help="also write the summary JSON here ('-': stdout)")
    parser.add_argument("--quiet", action="store_true", help="print nothing on stderr but errors")


def _csv(rows: list[dict[str, object]]) -> str:
    """The rows through the sweep's CSV writer (exact floats); lists as JSON, None as an empty cell."""
    from ilcrot.experiments.sweep import table_text

    return table_text([{k: (json.dumps(v) if isinstance(v, list) else "" if v is None else v) for k, v in r.items()} for r in rows])


def _campaign(args: argparse.Namespace, grid: Any, noise: float) -> list[dict[str, object]]:
    """The runs in order, with progress and the time left on a terminal."""
    from ilcrot._internal.progress import Progress
    from ilcrot.experiments.fault_campaign import campaign_run

    rows = []
    with Progress("ilcrot faults", args.runs, quiet=args.quiet) as bar:
        for i in range(args.runs):
            rows.append(campaign_run(i, args.seed, iterations=args.iterations, noise_um=noise, grid=grid, measure=args.measure))
            bar.update(1, f"{sum(not r['passed'] for r in rows)} failed")
    return rows


def run(args: argparse.Namespace) -> int:
    """Run the campaign; 0 if every run passed, 1 otherwise."""
    from ilcrot._internal.atomic import atomic_write
    from ilcrot.experiments import fault_figures
    from ilcrot.experiments.fault_campaign import summarise

    check_count("--runs", args.runs, 1, 100000)
    check_seed("--seed", args.seed)
    check_iterations("--iterations", args.iterations, lo=1)
    check_config("--config", args.config)
    check_output_file("--json", args.json)
    out = check_output_dir("--out", args.out)
    assert out is not None
    grid, noise = None, None
    if args.config is not None:

        sc = load_config(args.config)
        grid, noise = sc.kinematic.grid, float(max(sc.oct.direct_noise_um))
        args.measure = args.measure or sc.oct.measure
        if args.iterations is None:
            args.iterations = sc.kinematic.iterations or 4
    args.measure = args.measure or "direct"
    args.iterations = 4 if args.iterations is None else args.iterations
    if noise is None:
        noise = 2.0 if args.measure == "oct" else 3.0
    progress = None if args.quiet else sys.stderr
    rows = _campaign(args, grid, noise)
    summary = summarise(rows)
    summary.update({"seed": args.seed, "iterations": args.iterations, "measure": args.measure})
    text = json.dumps(summary, indent=1)
    atomic_write(out / "faults.csv", _csv(rows).encode())
    atomic_write(out / "summary.json", (text + "\n").encode())
    fault_figures.recovery(rows, out / "fault_recovery.png")
    fault_figures.decisions(rows, out / "fault_decisions.png")
    fault_figures.examples(rows, out / "fault_examples.png")
    if args.json == "-":
        print(text)
    elif args.json is not None:
        atomic_write(Path(args.json), (text + "\n").encode())
    a = summary["all"]
    if progress is not None or a["passed"] != a["runs"]:
        print(f"ilcrot faults: {a['passed']}/{plural(a['runs'], 'run')} passed; {a['commands']} commands, "
              f"{a['outside_limits']} outside the joint limits, {a['beyond_trust_region']} beyond the trust region; "
              f"wrote {out}/faults.csv, summary.json and 3 figures", file=sys.stderr)
    return 0 if a["passed"] == a["runs"] else 1
