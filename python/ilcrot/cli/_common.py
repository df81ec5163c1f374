"""Checks shared by the commands, so every user error is one line naming the flag, found
before any work starts.

Every check raises :class:`UsageError` (a ValueError) or an OSError whose message starts with
the flag (``--json: ...``); :func:`ilcrot.cli.main` prints it as
``ilcrot <command>: error: <message>`` and exits with status 2.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import sys
from pathlib import Path
from typing import Any, NoReturn

__all__ = [
    "MAX_DYNAMIC_ITERATIONS",
    "MAX_ITERATIONS",
    "UsageError",
    "check_config",
    "check_count",
    "check_iterations",
    "check_number",
    "check_output_dir",
    "check_output_file",
    "check_seed",
    "check_state_dir",
    "one_line_errors",
    "plural",
    "show_warning",
    "with_micro",
]

#: The most ILC updates a command runs, as the scenario caps ``kinematic.iterations`` (50) and
#: ``dynamic.iterations`` (100): more would run for hours without learning anything new.
MAX_ITERATIONS = 50
MAX_DYNAMIC_ITERATIONS = 100


class UsageError(ValueError):
    """A user error on the command line; its message starts with the flag to fix."""


def one_line_errors(parser: argparse.ArgumentParser, prog: str) -> None:
    """Make argparse report its own errors (unknown flag, missing value, bad int) as one line,
    ``<prog>: error: <message>`` on stderr, exit status 2, without the usage block."""

    def error(message: str) -> NoReturn:
        parser.exit(2, f"{prog}: error: {message}\n")

    parser.error = error  # type: ignore[method-assign]


def plural(n: int, word: str) -> str:
    """``plural(1, "iteration")`` -> ``"1 iteration"``; ``plural(2, "draw")`` -> ``"2 draws"``."""
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


def check_seed(flag: str, value: int | None) -> None:
    """A seed is an int in 0 .. 2**63 - 1 (numpy's seeds are non-negative)."""
    if value is not None and not 0 <= value < 2**63:
        raise UsageError(f"{flag}: expected a seed in 0..2**63-1, got {value}")


def check_count(flag: str, value: int | None, lo: int = 1, hi: int | None = None) -> None:
    """An int in ``lo .. hi`` (``hi`` None: no upper bound)."""
    if value is None:
        return
    if value < lo or (hi is not None and value > hi):
        span = f"{lo}..{hi}" if hi is not None else f">= {lo}"
        raise UsageError(f"{flag}: expected an int {span}, got {value}")


def check_iterations(flag: str, value: int | None, lo: int = 0, hi: int = MAX_ITERATIONS) -> None:
    """ILC updates: an int in ``lo .. hi`` (default the kinematic cap of the scenario)."""
    check_count(flag, value, lo, hi)


def check_number(flag: str, value: float | None, *, lo: float | None = None, hi: float | None = None,
                 positive: bool = False) -> None:
    """A finite number, > 0 with ``positive``, within ``lo .. hi`` when given."""
    if value is None:
        return
    bad = not math.isfinite(value) or (positive and value <= 0)
    bad = bad or (lo is not None and value < lo) or (hi is not None and value > hi)
    if bad:
        parts = ["a finite number"] + (["> 0"] if positive else [])
        if lo is not None or hi is not None:
            parts.append(f"in {'-inf' if lo is None else f'{lo:g}'}..{'inf' if hi is None else f'{hi:g}'}")
        raise UsageError(f"{flag}: expected {' '.join(parts)}, got {value:g}")


def check_config(flag: str, path: str | None) -> None:
    """A scenario file that exists and is a file."""
    if path is not None and not Path(path).is_file():
        raise OSError(f"{flag}: no such file: {path}")


def _writable_dir(flag: str, directory: Path, what: str) -> None:
    if not directory.is_dir():
        raise OSError(f"{flag}: the directory of {what} does not exist: {directory}")
    if not os.access(directory, os.W_OK | os.X_OK):
        raise OSError(f"{flag}: cannot write into {directory}")


def check_output_file(flag: str, path: str | None) -> None:
    """An output file that can be written: ``-`` (stdout), or a path whose directory exists and
    is writable and which is not itself a directory."""
    if path is None or path == "-":
        return
    p = Path(path)
    if p.is_dir():
        raise OSError(f"{flag}: {path} is a directory; expected a file name")
    if p.exists() and not os.access(p, os.W_OK):
        raise OSError(f"{flag}: cannot overwrite {path}")
    _writable_dir(flag, p.resolve().parent, path)


def check_output_dir(flag: str, path: str | None) -> Path | None:
    """An output directory: created (with its parents) now, so a path that cannot be written
    fails before the work rather than after it; returns it."""
    if path is None:
        return None
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise OSError(f"{flag}: {path} exists and is not a directory")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OSError(f"{flag}: cannot create {path}: {exc.strerror or exc}") from None
    if not os.access(p, os.W_OK | os.X_OK):
        raise OSError(f"{flag}: cannot write into {path}")
    return p


def check_state_dir(flag: str, path: str | None) -> None:
    """A state directory for a new run: new (its parent writable) or empty."""
    if path is None:
        return
    p = Path(path)
    if p.exists():
        if not p.is_dir():
            raise OSError(f"{flag}: {path} exists and is not a directory; expected a new or empty directory")
        if (p / "manifest.json").is_file():
            return  # a saved run: the command refuses it with the --resume hint
        if any(p.iterdir()):
            raise UsageError(f"{flag}: {path} is not empty; expected a new or empty directory")
        if not os.access(p, os.W_OK | os.X_OK):
            raise OSError(f"{flag}: cannot write into {path}")
        return
    parent = p.resolve().parent
    while not parent.exists():
        parent = parent.parent
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OSError(f"{flag}: cannot create {path} (no write access to {parent})")



_UM = re.compile(r"(?<=[\d)\]]) um\b")


def with_micro(text: str) -> str:
    """``"12.5 um"`` -> ``"12.5 µm"``: the library's ASCII messages in the unit the reports use."""
    return _UM.sub(" µm", text)


def show_warning(message: Warning | str, *_: object, **__: object) -> None:
    """A ``warnings.showwarning`` for the commands: one line ``warning: ...`` on stderr."""
    print(f"warning: {with_micro(str(message))}", file=sys.stderr)


def load_config(path: str, base: Any = None) -> Any:
    """The scenario of ``--config FILE`` (on ``base``), its errors prefixed with the flag."""
    from ilcrot.experiments.scenario import load_scenario

    check_config("--config", path)
    try:
        return load_scenario(path, base=base) if base is not None else load_scenario(path)
    except ValueError as exc:
        raise UsageError(f"--config {path}: {exc}") from None
    except OSError as exc:
        raise OSError(f"--config {path}: {exc.strerror or exc}") from None
