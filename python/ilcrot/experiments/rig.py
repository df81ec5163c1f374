"""The rig's error sources across a whole scenario: list them, switch them off, keep one.

Every parameter section of the simulated rig mixes in :class:`ilcrot.sim.sources.ErrorSources`
and names its sources. A scenario nests such sections (the transmission, the drift, the
scanner's beam, tool and artefacts, each servo); the functions here walk the nesting, so the
scenario need not know which section carries which source: the ``ideal`` rig is the scenario
with every source off, and the error budget runs it with every source alone.
"""

from __future__ import annotations

import dataclasses
from typing import Any, TypeVar

from ilcrot.sim.sources import ErrorSources

__all__ = ["error_sources", "only_sources", "switch_off"]

T = TypeVar("T")


def _children(obj: Any) -> list[tuple[str, Any]]:
    if not dataclasses.is_dataclass(obj) or isinstance(obj, type):
        return []
    return [(f.name, getattr(obj, f.name)) for f in dataclasses.fields(obj)]


def error_sources(obj: Any, prefix: str = "") -> dict[str, list[str]]:
    """Every error source carried anywhere inside ``obj``: name -> the dotted keys of the
    sections that carry it, in field order."""
    out: dict[str, list[str]] = {}
    if isinstance(obj, ErrorSources):
        for name in type(obj).SOURCES:
            out.setdefault(name, []).append(prefix.rstrip(".") or type(obj).__name__)
    for name, value in _children(obj):
        items = enumerate(value) if isinstance(value, tuple) else [(None, value)]
        for i, v in items:
            key = f"{prefix}{name}" + ("" if i is None else f"[{i}]")
            for src, keys in error_sources(v, key + ".").items():
                out.setdefault(src, []).extend(keys)
    return out


def switch_off(obj: T, sources: tuple[str, ...] | list[str] | set[str] | frozenset[str]) -> T:
    """A copy of ``obj`` with the named sources off in every section that carries them.

    Raises
    ------
    ValueError
        A name that no section of ``obj`` carries (naming it and the known ones).
    """
    names = tuple(sources)
    known = error_sources(obj)
    unknown = [n for n in names if n not in known]
    if unknown:
        raise ValueError(f"sources: unknown error source(s) {unknown}; this rig has {sorted(known)}")
    out: T = _switch(obj, names)
    return out


def _switch(obj: Any, names: tuple[str, ...]) -> Any:
    changes: dict[str, Any] = {}
    for name, value in _children(obj):
        if isinstance(value, tuple) and value and all(dataclasses.is_dataclass(v) for v in value):
            new: Any = tuple(_switch(v, names) for v in value)
        elif dataclasses.is_dataclass(value) and not isinstance(value, type):
            new = _switch(value, names)
        else:
            continue
        if new != value:
            changes[name] = new
    out = dataclasses.replace(obj, **changes) if changes else obj
    return out.without(*names) if isinstance(out, ErrorSources) else out


def only_sources(obj: T, sources: tuple[str, ...] | list[str]) -> T:
    """A copy of ``obj`` with every source off except the named ones."""
    keep = set(sources)
    known = error_sources(obj)
    unknown = [n for n in keep if n not in known]
    if unknown:
        raise ValueError(f"sources: unknown error source(s) {sorted(unknown)}; this rig has {sorted(known)}")
    out: T = _switch(obj, tuple(n for n in known if n not in keep))
    return out
