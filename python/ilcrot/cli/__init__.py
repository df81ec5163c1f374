"""The ``ilcrot`` command line.

Each subcommand lives in its own module under :mod:`ilcrot.cli`, which provides
``HELP`` (one line), ``add_arguments(parser)`` and ``run(args) -> int``. Modules are imported
only when their command runs, so ``ilcrot --help`` stays fast.

Errors a user can fix (bad arguments, unreadable files, invalid scenarios) are printed as one
line, ``ilcrot <command>: error: ...``, with exit status 2; machine output (JSON) goes to the
file named by ``--json`` or to stdout, progress and messages to stderr.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from types import ModuleType

from ilcrot._core import __version__

#: command name -> module under ilcrot.cli
COMMANDS: dict[str, str] = {
    "demo": "demo",
    "budget": "budget",
    "dynamic": "dynamic",
    "faults": "faults",
    "kinematic": "kinematic",
    "scenario": "scenario",
    "sweep": "sweep",
    "tip": "tip",
    "trials": "trials",
}


def _load(name: str) -> ModuleType:
    return importlib.import_module(f"ilcrot.cli.{COMMANDS[name]}")


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser with every registered subcommand."""
    parser = argparse.ArgumentParser(
        prog="ilcrot",
        description="Iterative learning control for precise rotational needle insertion.",
    )
    parser.add_argument("--version", action="version", version=f"ilcrot {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        module = _load(name)
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the process exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    module = _load(args.command)
    try:
        return int(module.run(args) or 0)
    except (ValueError, TypeError, OSError) as exc:
        print(f"ilcrot {args.command}: error: {exc}", file=sys.stderr)
        return 2
