"""``ilcrot budget``: the error budget on the rig: the paper's algorithm and ilcrot's with every
error source alone, all of them and none; the residual each leaves, the quadrature check, and
what each of ilcrot's means buys (see :mod:`ilcrot.experiments.budget`)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ilcrot.cli._common import (
    check_config,
    check_count,
    check_output_dir,
    check_output_file,
    load_config,
)

HELP = "error budget: what limits the method on the rig, source by source, both algorithms"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``ilcrot budget``."""
    parser.add_argument("--scenario", choices=("paper", "ideal"), default=None, help="the rig (default: paper)")
    parser.add_argument("--config", metavar="FILE", help="scenario TOML (see `ilcrot scenario`)")
    parser.add_argument("--out", metavar="DIR", default="ilcrot-budget", help="directory for budget.json and budget.png (default: ./ilcrot-budget)")
    parser.add_argument("--json", metavar="FILE", help="also write the budget JSON here ('-': stdout)")
    parser.add_argument("--workers", type=int, default=None, help="processes (default: the scenario's budget.workers)")
    parser.add_argument("--quiet", action="store_true", help="print nothing on stderr but errors")


def _table(rows: list[dict[str, object]]) -> str:
    head = f"{'source':<22} {'stage':<9} {'kinematic µm':>24} {'dynamic q4 deg':>24}"
    lines = [head, f"{'':<32} {'paper':>11} {'ilcrot':>12} {'paper':>11} {'ilcrot':>12}"]
    for r in rows:
        il = r["ilcrot"]
        assert isinstance(il, dict)

        def f(v: object) -> str:
            return "n/a" if v is None else f"{float(v):.4g}"  # type: ignore[arg-type]

        lines.append(f"{r['source']!s:<22} {r['stage']!s:<9} {f(r['kinematic_um']):>11} {f(il['kinematic_um']):>12} "
                     f"{f(r['dynamic_q4_deg']):>11} {f(il['dynamic_q4_deg']):>12}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Run the budget; print its table on stderr; 0 when every row ran."""
    from ilcrot._internal.atomic import atomic_write
    from ilcrot.experiments.budget import run_budget
    from ilcrot.experiments.budget_figure import budget_bars
    from ilcrot.experiments.scenario import named_scenario

    check_count("--workers", args.workers, 1, 256)
    check_config("--config", args.config)
    check_output_file("--json", args.json)
    out = check_output_dir("--out", args.out)
    assert out is not None
    base = named_scenario(args.scenario or "paper")
    scenario = load_config(args.config, base) if args.config else base
    budget = run_budget(scenario, workers=args.workers, progress=None if args.quiet else sys.stderr)
    data = {"scenario": scenario.name, "budget": budget.as_json(), **budget.summary_json()}
    text = json.dumps(data, indent=1)
    atomic_write(out / "budget.json", (text + "\n").encode())
    budget_bars(budget, out / "budget.png")
    if args.json == "-":
        print(text)
    elif args.json is not None:
        atomic_write(Path(args.json), (text + "\n").encode())
    if not args.quiet:
        print(_table(data["budget"]), file=sys.stderr)
        for note in data["notes"]:
            print(f"ilcrot budget: {note}", file=sys.stderr)
        print(f"ilcrot budget: wrote {out / 'budget.json'} and {out / 'budget.png'} in {budget.elapsed_s:.0f} s", file=sys.stderr)
    return 0 if not any("failed" in n for n in data["notes"]) else 1
