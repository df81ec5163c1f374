"""The ``ilcrot`` command line.

Each subcommand lives in its own module under :mod:`ilcrot.cli`, which provides
``HELP`` (one line), ``add_arguments(parser)`` and ``run(args) -> int``. Modules are imported
only when their command runs, so ``ilcrot --help`` stays fast.

Errors a user can fix (bad arguments, unreadable files, invalid scenarios) are printed as one
line, ``ilcrot <command>: error: ...``, with exit status 2; machine output (JSON) goes to the
file named by ``--json`` or to stdout, progress and messages to stderr. Ctrl-C prints one
line, what was saved and how to continue, and exits with status 130. A module may define
``interrupted(args, argv) -> str`` to say what it saved (``ilcrot kinematic --state``).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence
from types import ModuleType

from ilcrot._core import __version__
from ilcrot.cli._common import one_line_errors, with_micro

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
    one_line_errors(parser, "ilcrot")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        module = _load(name)
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
        one_line_errors(p, f"ilcrot {name}")  # after the module's own, so every command says it alike
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the process exit status."""
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if args.command is None:
        if extra:
            print(f"ilcrot: error: unrecognized arguments: {' '.join(extra)} (see ilcrot --help)", file=sys.stderr)
        else:
            parser.print_help(sys.stderr)
        return 2
    if extra:  # said by the command they were given to, on one line
        print(f"ilcrot {args.command}: error: unrecognized arguments: {' '.join(extra)} (see ilcrot {args.command} --help)",
              file=sys.stderr)
        return 2
    module = _load(args.command)
    try:
        return int(module.run(args) or 0)
    except (ValueError, TypeError, OSError) as exc:
        print(f"ilcrot {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        hook = getattr(module, "interrupted", None)
        said = hook(args, list(sys.argv[1:] if argv is None else argv)) if hook is not None else _unsaved(args)
        lead = "\n" if sys.stderr.isatty() else ""  # past the terminal's echoed ^C
        print(f"{lead}ilcrot {args.command}: interrupted; {said}", file=sys.stderr)
        return 130


def _unsaved(args: argparse.Namespace) -> str:
    """What an interrupted command without saved state leaves behind."""
    out = getattr(args, "out", None)
    if isinstance(out, str) and os.path.isdir(out) and os.listdir(out):
        return f"nothing was saved to resume from; the files in {out} may be incomplete or from an earlier run (run the command again)"
    return "nothing was saved (run the command again)"


def _one_line(exc: BaseException) -> str:
    """The error's message on one line (a multi-line message is joined with "; ")."""
    if isinstance(exc, OSError) and exc.strerror and exc.filename:  # not "[Errno 2] ...": the file, then why
        return with_micro(f"{exc.filename}: {exc.strerror.lower()}")
    text = str(exc) or type(exc).__name__
    return with_micro("; ".join(part.strip() for part in text.splitlines() if part.strip()))
