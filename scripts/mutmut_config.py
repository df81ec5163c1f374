"""mutmut 2 hooks for scripts/mutmut.sh (mutmut imports ``mutmut_config`` from its working
directory; the driver copies this file there).

``MUTMUT_FUNCTIONS`` (comma-separated qualified names, e.g. ``KinematicAlgorithm.stop``)
restricts the mutants to the lines of those functions: the decision logic of a module whose
other functions are validation, serialisation or report text. Empty: every line.
"""

from __future__ import annotations

import ast
import functools
import os
from typing import Any


@functools.cache
def _spans(filename: str, mtime_ns: int) -> tuple[tuple[str, int, int], ...]:
    """(qualified name, first line, last line) of every function of ``filename`` (1-based)."""
    with open(filename, encoding="utf-8") as f:
        tree = ast.parse(f.read())
    out: list[tuple[str, int, int]] = []

    def walk(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                name = f"{prefix}{child.name}"
                if not isinstance(child, ast.ClassDef):
                    first = min([child.lineno, *(d.lineno for d in child.decorator_list)])
                    out.append((name, first, child.end_lineno or child.lineno))
                walk(child, name + ".")

    walk(tree, "")
    return tuple(out)


def selected(filename: str, line: int) -> bool:
    """Whether line ``line`` (1-based) of ``filename`` lies in a function of ``MUTMUT_FUNCTIONS``."""
    wanted = {w.strip() for w in os.environ.get("MUTMUT_FUNCTIONS", "").split(",") if w.strip()}
    if not wanted:
        return True
    spans = _spans(filename, os.stat(filename).st_mtime_ns)
    return any(name in wanted and a <= line <= b for name, a, b in spans)


def pre_mutation(context: Any) -> None:
    """Skip the mutants outside the selected functions (they count as skipped, not as run)."""
    if not selected(context.filename, context.current_line_index + 1):
        context.skip = True
