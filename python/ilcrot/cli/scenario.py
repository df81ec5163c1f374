"""``ilcrot scenario``: print the default scenario (or a loaded one) as commented TOML."""

from __future__ import annotations

import argparse
import sys

from ilcrot.cli._common import check_config, check_output_file, load_config

HELP = "print the default scenario as commented TOML (edit it, then pass it to --config)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``ilcrot scenario``."""
    parser.add_argument("--config", metavar="FILE", help="print this scenario file, validated and completed with defaults")
    parser.add_argument("--scenario", choices=("paper", "ideal"), default=None, help="start from this named scenario (default: paper)")
    parser.add_argument("--sources", action="store_true", help="print the rig's sources table (markdown: every parameter, value and source) instead of TOML")
    parser.add_argument("--out", metavar="FILE", help="write to FILE instead of stdout")
    parser.add_argument("--quiet", action="store_true", help="print nothing on stderr but errors")


def run(args: argparse.Namespace) -> int:
    """Print (or write) the scenario."""
    from ilcrot.experiments.scenario import named_scenario, scenario_toml
    from ilcrot.experiments.sources_table import sources_markdown

    check_config("--config", args.config)
    check_output_file("--out", args.out)
    base = named_scenario(args.scenario or "paper")
    scenario = load_config(args.config, base) if args.config else base
    text = sources_markdown(scenario) if args.sources else scenario_toml(scenario)
    if args.out:
        with open(args.out, "w", encoding="utf-8") as fh:
            fh.write(text)
        if not args.quiet:
            print(f"ilcrot scenario: wrote {args.out}", file=sys.stderr)
    else:
        sys.stdout.write(text)
    return 0
