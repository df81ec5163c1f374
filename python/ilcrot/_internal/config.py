"""Typed, documented, range-checked configuration read from and written to TOML.

A configuration section is a frozen dataclass whose fields are declared with :func:`param`,
which records a one-line doc string, a unit and the admissible range. :func:`from_dict`
builds such a dataclass (recursively) from the nested mapping a TOML file parses into and
rejects unknown keys, wrong types and out-of-range values with a :class:`ConfigError` that
names the dotted key; :func:`to_toml` prints a configuration back as TOML, every key
commented with its doc, unit and range, so that ``ilcrot scenario`` output is a valid,
self-explaining scenario file.

Why frozen dataclasses and not pydantic v2 models (decided 2026-12-15 by measurement,
``python benchmarks/config_pydantic.py``): pydantic validates the default scenario's nested
dataclasses 22x faster (0.73 ms against 16.3 ms), but a scenario is read once per run of
seconds to minutes, so the 16 ms do not matter; pydantic would be a new runtime dependency
(a compiled wheel, 144 ms of import) for every user; and what this module adds is what a
plain pydantic model lacks: ``param(source=...)`` on every rig parameter, the rig classes'
``ErrorSources`` switches built on :func:`dataclasses.replace`, errors naming the dotted TOML
key, and TOML written back with every key's doc, unit and range. A JSON schema for editors
needs no conversion: ``pydantic.TypeAdapter(Scenario).json_schema()`` reads these
dataclasses as they are.

The module is over 400 lines because reading, checking and writing the config are one
contract (a key's type, range and comment must agree in both directions); it splits by
direction only at the cost of that agreement.
"""

from __future__ import annotations

import dataclasses
import math
import re
import sys
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on 3.10 only
    import tomli as tomllib

__all__ = ["ConfigError", "Source", "param", "from_dict", "to_dict", "to_toml", "load_toml", "replace", "sources"]

T = TypeVar("T")


class ConfigError(ValueError):
    """A configuration value is unknown, of the wrong type or out of range.

    The message starts with the dotted key (``servo.q4.delay_s``) and says what was expected.
    """


def param(
    default: Any,
    *,
    doc: str,
    unit: str | None = None,
    min: float | None = None,  # noqa: A002 - reads naturally at the call site
    max: float | None = None,  # noqa: A002
    min_exclusive: bool = False,
    choices: tuple[Any, ...] | None = None,
    source: str | None = None,
) -> Any:
    """Declare a configuration field with its documentation and admissible range.

    Parameters
    ----------
    default
        The default value (immutable: numbers, strings, tuples, frozen dataclasses).
    doc
        One line saying what the value is, printed as a comment by :func:`to_toml`.
    unit
        The unit, e.g. ``"mm"``, ``"rad"``, ``"Hz"``; ``None`` for dimensionless values.
    min, max
        Inclusive bounds checked on every number (each element of a tuple);
        ``min_exclusive=True`` makes the lower bound strict.
    choices
        The admissible values of a string (or other) field.
    source
        Where the default value comes from, for the simulated rig's parameters: a
        publication, datasheet or the paper (``"Wilson et al. 2018, Int J Med Robot"``), the
        words ``"estimate: <reason>"``, or ``"fitted: <to what>"`` for a value chosen so that
        the simulation reproduces one of the paper's observations. :func:`sources` lists them.
    """
    meta = {
        "doc": doc,
        "unit": unit,
        "min": min,
        "max": max,
        "min_exclusive": min_exclusive,
        "choices": choices,
        "source": source,
    }
    if dataclasses.is_dataclass(default):
        return dataclasses.field(default_factory=lambda: default, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", None) or str(tp).replace("typing.", "")


def _check_range(key: str, value: float, meta: Mapping[str, Any]) -> None:
    lo, hi = meta.get("min"), meta.get("max")
    if not math.isfinite(value):
        raise ConfigError(f"{key}: expected a finite number, got {value!r}")
    if lo is not None:
        if meta.get("min_exclusive") and not value > lo:
            raise ConfigError(f"{key}: expected a value > {lo}, got {value!r}")
        if not meta.get("min_exclusive") and not value >= lo:
            raise ConfigError(f"{key}: expected a value >= {lo}, got {value!r}")
    if hi is not None and not value <= hi:
        raise ConfigError(f"{key}: expected a value <= {hi}, got {value!r}")


def _coerce(key: str, tp: Any, value: Any, meta: Mapping[str, Any], base: Any = None) -> Any:
    """Return ``value`` converted to ``tp``, or raise ConfigError naming ``key``.

    ``base`` is the current value of the field: a partial table for a dataclass field keeps
    the keys it does not name from it."""
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(tp)
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _coerce(key, arg, value, meta, base)
            except ConfigError as exc:
                errors.append(str(exc))
        raise ConfigError(errors[0] if len(errors) == 1 else f"{key}: {'; '.join(errors)}")
    if origin is typing.Literal:
        allowed = typing.get_args(tp)
        if value not in allowed or isinstance(value, bool) != any(isinstance(a, bool) for a in allowed if a == value):
            raise ConfigError(f"{key}: expected one of {', '.join(map(repr, allowed))}, got {value!r}")
        return value
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        if isinstance(value, tp):
            return value
        if not isinstance(value, Mapping):
            raise ConfigError(f"{key}: expected a table of {_type_name(tp)} settings, got {value!r}")
        return from_dict(tp, value, path=key, base=base if isinstance(base, tp) else None)
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key}: expected true or false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key}: expected an integer, got {value!r}")
        _check_range(key, float(value), meta)
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{key}: expected a number, got {value!r}")
        _check_range(key, float(value), meta)
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key}: expected a string, got {value!r}")
        choices = meta.get("choices")
        if choices is not None and value not in choices:
            raise ConfigError(f"{key}: expected one of {', '.join(map(repr, choices))}, got {value!r}")
        return value
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{key}: expected an array, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            elem_types = [args[0]] * len(value)
        else:
            if len(value) != len(args):
                raise ConfigError(f"{key}: expected an array of {len(args)} values, got {len(value)}")
            elem_types = list(args)
        return tuple(
            _coerce(f"{key}[{i}]", et, v, meta) for i, (et, v) in enumerate(zip(elem_types, value))
        )
    raise ConfigError(f"{key}: unsupported configuration type {_type_name(tp)}")  # pragma: no cover


def _default_instance(cls: type) -> Any:
    try:
        return cls()
    except TypeError:  # required fields: there is no default instance
        return None


def from_dict(cls: type[T], data: Mapping[str, Any], *, path: str = "", base: T | None = None) -> T:
    """Build the configuration dataclass ``cls`` from a nested mapping.

    Keys missing from ``data`` keep their value in ``base`` (default: ``cls()``, the
    defaults), at every depth: a table naming one key of a nested section changes only that
    key. Unknown keys, wrong types and values out of range raise :class:`ConfigError` naming
    the dotted key (prefixed by ``path``).
    """
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"cls: expected a dataclass type, got {cls!r}")
    if not isinstance(data, Mapping):
        raise ConfigError(f"{path or '<root>'}: expected a table, got {data!r}")
    hints = _hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        where = f"{path}." if path else ""
        known = ", ".join(sorted(fields))
        raise ConfigError(f"{where}{unknown[0]}: unknown key (known keys here: {known})")
    if base is None:
        base = _default_instance(cls)
    kwargs = {} if base is None else {name: getattr(base, name) for name in fields}
    for name, value in data.items():
        key = f"{path}.{name}" if path else name
        current = None if base is None else getattr(base, name)
        kwargs[name] = _coerce(key, hints[name], value, fields[name].metadata, current)
    try:
        return cls(**kwargs)
    except ConfigError:
        raise
    except ValueError as exc:  # a dataclass' own __post_init__ cross-field check
        raise ConfigError(f"{path or '<root>'}: {exc}") from exc


def _check_config(obj: Any) -> None:
    if not dataclasses.is_dataclass(obj) or isinstance(obj, type):
        raise TypeError(f"obj: expected a configuration dataclass instance, got {type(obj).__name__}")


def to_dict(obj: Any) -> dict[str, Any]:
    """Return a configuration dataclass as nested plain dicts, lists and scalars."""
    _check_config(obj)
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            out[f.name] = to_dict(value)
        elif isinstance(value, tuple):
            out[f.name] = list(value)
        else:
            out[f.name] = value
    return out


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        text = repr(value)
        return text if any(c in text for c in ".en") else f"{text}.0"
    if isinstance(value, str):
        escaped = value.replace("\\", "\\\\").replace('"', '\\"')
        return f'"{escaped}"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} as TOML")  # pragma: no cover


def _comment(meta: Mapping[str, Any]) -> str:
    parts = [meta.get("doc") or ""]
    if meta.get("unit"):
        parts.append(f"[{meta['unit']}]")
    lo, hi = meta.get("min"), meta.get("max")
    if lo is not None or hi is not None:
        lo_s = "-inf" if lo is None else f"{lo:g}"
        hi_s = "inf" if hi is None else f"{hi:g}"
        parts.append(f"range {'(' if meta.get('min_exclusive') else '['}{lo_s}, {hi_s}]")
    if meta.get("choices"):
        parts.append("one of " + ", ".join(map(str, meta["choices"])))
    if meta.get("source"):
        parts.append(f"(source: {meta['source']})")
    return " ".join(p for p in parts if p)


def _first_paragraph(text: str | None) -> str:
    lines = []
    for line in (text or "").strip().splitlines():
        if not line.strip():
            break
        lines.append(line.strip())
    return " ".join(lines)


def _numpydoc_fields(cls: type) -> dict[str, str]:
    """Field descriptions from the ``Parameters`` / ``Attributes`` section of a numpydoc class
    docstring: ``name : type`` followed by indented text (first sentence kept)."""
    doc = (cls.__doc__ or "").expandtabs()
    out: dict[str, str] = {}
    lines = doc.splitlines()
    in_section = False
    names: list[str] = []
    text: list[str] = []
    base_indent = 0

    def flush() -> None:
        if names and text:
            sentence = re.split(r"(?<=[\w)\]])\.\s+(?=[A-Z])", " ".join(text))[0].rstrip(".")
            for n in names:
                out.setdefault(n, sentence)

    for i, line in enumerate(lines):
        stripped = line.strip()
        if stripped in ("Parameters", "Attributes") and i + 1 < len(lines) and set(lines[i + 1].strip()) == {"-"}:
            flush()
            in_section, names, text = True, [], []
            base_indent = len(line) - len(line.lstrip())
            continue
        if not in_section or set(stripped) == {"-"}:
            continue
        indent = len(line) - len(line.lstrip())
        if stripped and indent == base_indent:
            if i + 1 < len(lines) and set(lines[i + 1].strip()) == {"-"}:  # the next section
                flush()
                in_section, names, text = False, [], []
                continue
            flush()
            names = [n.strip() for n in stripped.split(":")[0].split(",")]
            text = []
        elif stripped and indent > base_indent:
            text.append(stripped)
    flush()
    return out


def to_toml(obj: Any, *, header: str = "") -> str:
    """Write a configuration dataclass as commented TOML that :func:`load_toml` reads back."""
    _check_config(obj)
    lines: list[str] = [f"# {line}" if line else "#" for line in header.splitlines()]

    def emit(node: Any, table: str) -> None:
        scalars = [f for f in dataclasses.fields(node) if not dataclasses.is_dataclass(getattr(node, f.name))]
        tables = [f for f in dataclasses.fields(node) if dataclasses.is_dataclass(getattr(node, f.name))]
        described = _numpydoc_fields(type(node))
        if table and scalars:
            if lines:
                lines.append("")
            doc = _first_paragraph(type(node).__doc__)
            if doc:
                lines.append(f"# {doc}")
            lines.append(f"[{table}]")
        for f in scalars:
            value = getattr(node, f.name)
            meta = f.metadata if f.metadata.get("doc") else {**f.metadata, "doc": described.get(f.name, "")}
            comment = _comment(meta)
            tail = f"  # {comment}" if comment else ""
            if value is None:  # TOML has no null: an unset optional value is left at its default
                lines.append(f"# {f.name} = (unset){tail}")
            else:
                lines.append(f"{f.name} = {_toml_value(value)}{tail}")
        for f in tables:
            emit(getattr(node, f.name), f"{table}.{f.name}" if table else f.name)

    emit(obj, "")
    return "\n".join(lines) + "\n"


def load_toml(cls: type[T], path: str | Path, *, base: T | None = None) -> T:
    """Read the configuration dataclass ``cls`` from the TOML file ``path``; keys the file does
    not name keep their values in ``base`` (default: the class's defaults).

    Raises
    ------
    OSError
        The file cannot be read.
    ConfigError
        The file is not valid TOML (with the parser's line and column), or a key is unknown,
        of the wrong type or out of range.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{p}: not a UTF-8 text file ({exc})") from exc
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: not valid TOML: {exc}") from exc
    try:
        return from_dict(cls, data, base=base)
    except ConfigError as exc:
        raise ConfigError(f"{p}: {exc}") from exc


def replace(obj: T, **changes: Any) -> T:
    """Return a copy of ``obj`` with dotted-key changes, e.g. ``replace(s, **{"servo.q4.delay_s": 0.02})``,
    validated like a file."""
    data = to_dict(obj)
    for dotted, value in changes.items():
        node = data
        *parents, leaf = dotted.split(".")
        for part in parents:
            if part not in node or not isinstance(node[part], dict):
                raise ConfigError(f"{dotted or '<empty key>'}: unknown key")
            node = node[part]
        if leaf not in node:
            raise ConfigError(f"{dotted or '<empty key>'}: unknown key")
        node[leaf] = value
    return from_dict(type(obj), data)


@dataclasses.dataclass(frozen=True)
class Source:
    """One documented parameter of a configuration: its dotted key, value, unit, what it is
    and where the value comes from (see :func:`param`)."""

    key: str
    value: Any
    unit: str | None
    doc: str
    source: str | None

    @property
    def kind(self) -> str:
        """``"fitted"`` (chosen to reproduce the paper), ``"estimate"``, ``"sourced"`` (a
        publication, datasheet or the paper) or ``"none"`` (no source given)."""
        if not self.source:
            return "none"
        head = self.source.split(":", 1)[0].strip().lower()
        return head if head in ("fitted", "estimate") else "sourced"


def sources(obj: Any, *, prefix: str = "") -> list[Source]:
    """Every field of a configuration dataclass (recursively) that declares a ``source``, in
    field order: the rig's sources table is printed from this list."""
    _check_config(obj)
    out: list[Source] = []
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        key = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            if f.metadata.get("source"):  # a whole section with one source (e.g. a fitted robot)
                out.append(Source(key, value, f.metadata.get("unit"), f.metadata.get("doc") or "", f.metadata["source"]))
            out.extend(sources(value, prefix=key + "."))
        elif isinstance(value, tuple) and value and all(dataclasses.is_dataclass(v) for v in value):
            for i, v in enumerate(value):
                out.extend(sources(v, prefix=f"{key}[{i}]."))
        elif f.metadata.get("source"):
            out.append(Source(key, value, f.metadata.get("unit"), f.metadata.get("doc") or "", f.metadata["source"]))
    return out

