"""``ilcrot faults``: the fault-injection campaign: seeded kinematic-ILC runs with
faults, each beside its clean twin, judged for safety and recovery; a table, a summary and
three figures."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

HELP = "fault-injection campaign: seeded faulty kinematic-ILC runs, checked for safety and recovery"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the command's arguments."""
    parser.add_argument("--runs", type=int, default=200, help="runs, cycling through the six fault kinds (default 200)")
    parser.add_argument("--seed", type=int, default=0, help="master seed of the campaign (default 0)")
    parser.add_argument("--iterations", type=int, default=4, help="kinematic ILC updates per run (default 4)")
    parser.add_argument("--measure", choices=("direct", "oct"), default="direct",
                        help="true tip plus noise (default), or a simulated OCT volume per scan (~100x slower)")
    parser.add_argument("--out", default="ilcrot-faults", help="directory for faults.csv, summary.json and the figures")
    parser.add_argument("--json", default=None, help="also write the summary JSON here ('-': stdout)")
    parser.add_argument("--quiet", action="store_true", help="no progress on stderr")


def _csv(rows: list[dict[str, object]]) -> str:
    """The rows through the sweep's CSV writer (exact floats); lists as JSON, None as an empty cell."""
    from ilcrot.experiments.sweep import table_text

    return table_text([{k: (json.dumps(v) if isinstance(v, list) else "" if v is None else v) for k, v in r.items()} for r in rows])


def run(args: argparse.Namespace) -> int:
    """Run the campaign; 0 if every run passed, 1 otherwise."""
    from ilcrot.experiments import fault_figures
    from ilcrot._internal.atomic import atomic_write
    from ilcrot.experiments.fault_campaign import run_campaign, summarise

    for name, value, lo in (("--runs", args.runs, 1), ("--seed", args.seed, 0), ("--iterations", args.iterations, 1)):
        if value < lo:
            raise ValueError(f"{name}: expected an int >= {lo}, got {value}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    progress = None if args.quiet else sys.stderr
    noise = 2.0 if args.measure == "oct" else 3.0
    rows = run_campaign(args.runs, args.seed, iterations=args.iterations, noise_um=noise, measure=args.measure,
                        progress=progress)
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
    if progress is not None:
        print(f"ilcrot faults: {a['passed']}/{a['runs']} runs passed; {a['commands']} commands, "
              f"{a['outside_limits']} outside the joint limits, {a['beyond_trust_region']} beyond the trust region; "
              f"wrote {out}/faults.csv, summary.json and 3 figures", file=progress)
    return 0 if a["passed"] == a["runs"] else 1
