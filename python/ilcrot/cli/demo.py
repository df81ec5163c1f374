"""``ilcrot demo``: the whole pipeline on the simulation, the paper's algorithm beside ilcrot's,
with figures, the error budget, the insertion trials, reports and results.json."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ilcrot.cli._common import (
    check_config,
    check_output_dir,
    check_output_file,
    load_config,
)

HELP = "run the whole method on the simulation: figures, budget, trials, report.md/html and results.json"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``ilcrot demo``."""
    parser.add_argument("--scenario", choices=("paper", "ideal"), default=None,
                        help="the rig: 'paper' (default: every error source at its sourced value) or 'ideal' (none)")
    parser.add_argument("--config", metavar="FILE", help="scenario TOML (see `ilcrot scenario`); keys it names override --scenario")
    parser.add_argument("--out", metavar="DIR", default="ilcrot-demo", help="output directory (default: ./ilcrot-demo)")
    parser.add_argument("--no-budget", action="store_true", help="skip the error budget")
    parser.add_argument("--no-trials", action="store_true", help="skip the insertion trials")
    parser.add_argument("--readme", metavar="FILE", help="rewrite the results table of this README (between its results markers) from the run")
    parser.add_argument("--quiet", action="store_true", help="print nothing on stderr but errors")


def run(args: argparse.Namespace) -> int:
    """Run the demo and print where its outputs are."""
    from ilcrot.experiments.demo import run_demo
    from ilcrot.experiments.scenario import named_scenario

    check_config("--config", args.config)
    check_output_dir("--out", args.out)
    if args.readme is not None:
        from ilcrot.experiments.readme import readme_block

        check_output_file("--readme", args.readme)
        try:
            readme_block(Path(args.readme).read_text(encoding="utf-8"))  # checked before the work starts
        except (OSError, ValueError) as exc:
            raise ValueError(f"--readme: {exc}") from None
    base = named_scenario(args.scenario or "paper")
    scenario = load_config(args.config, base) if args.config else base
    result = run_demo(scenario, args.out, progress=None if args.quiet else sys.stderr,
                      budget=not args.no_budget, trials=not args.no_trials)
    if not args.quiet:
        for c in result.results["comparisons"]:
            if c["met"] is False:
                print(f"ilcrot demo: not met: {c['quantity']}: {c['ours']:.4g} {c['unit']}", file=sys.stderr)
    if args.readme is not None:
        from ilcrot.experiments.readme import update_readme

        update_readme(args.readme, result.results)
    print(result.out_dir / "report.html")
    return 0
