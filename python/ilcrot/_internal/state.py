"""Crash-safe persistence of an iterative run: ``--state DIR`` and ``--resume DIR``.

A :class:`StateStore` keeps one file per completed iteration (``iter_0003.npz``: the arrays
of that iteration) and a ``manifest.json`` naming the run (its kind and configuration) and
every saved iteration with the SHA-256 of its file. Every file is written to a temporary
name, flushed to disk and renamed into place, and the manifest is renamed last, so a process
killed at any instant (even ``kill -9`` in the middle of a write) leaves the previous state
whole: what the manifest lists is always complete and verified on load.

Resuming checks that the stored configuration equals the caller's, so a run is never
continued under different parameters by mistake.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ilcrot._internal.atomic import atomic_write


__all__ = ["StateStore", "StateError", "Checkpoint"]

_MANIFEST = "manifest.json"
_FORMAT = 1


class StateError(ValueError):
    """A state directory cannot be used: another run's, a different configuration, or damaged."""


@dataclass(frozen=True)
class Checkpoint:
    """One saved iteration: its index, arrays and JSON metadata."""

    iteration: int
    arrays: dict[str, np.ndarray]
    meta: dict[str, Any]


def _canonical(config: Mapping[str, Any]) -> str:
    return json.dumps(config, sort_keys=True, separators=(",", ":"), default=str)


class StateStore:
    """The saved iterations of one run in ``directory``.

    Parameters
    ----------
    directory
        Where the state lives; created if missing.
    kind
        What run this is (e.g. ``"kinematic"``); a directory of another kind is refused.
    config
        The run's configuration as JSON-ready values; a directory saved under another
        configuration is refused with the first differing key named.
    """

    def __init__(self, directory: str | Path, *, kind: str, config: Mapping[str, Any]) -> None:
        if not isinstance(directory, (str, os.PathLike)):
            raise TypeError(f"directory: expected a path, got {type(directory).__name__}")
        if not isinstance(config, Mapping):
            raise TypeError(f"config: expected a mapping of JSON-ready values, got {type(config).__name__}")
        self.directory = Path(directory)
        self.kind = kind
        self.config = json.loads(_canonical(config))
        self.directory.mkdir(parents=True, exist_ok=True)
        manifest = self._read_manifest()
        if manifest is None:
            self._iterations: dict[int, str] = {}
            self._write_manifest()
            return
        if manifest.get("kind") != kind:
            raise StateError(f"{self.directory}: holds a {manifest.get('kind')!r} run, not a {kind!r} run")
        if _canonical(manifest.get("config", {})) != _canonical(self.config):
            key = _first_difference(manifest.get("config", {}), self.config)
            raise StateError(
                f"{self.directory}: saved under a different configuration (first difference at {key!r}: saved "
                f"{_lookup(manifest.get('config', {}), key)!r}, given {_lookup(self.config, key)!r}); "
                "resume with the configuration it was saved with, or use a new directory"
            )
        self._iterations = {int(k): v for k, v in manifest.get("iterations", {}).items()}

    # -- manifest -------------------------------------------------------------------------
    def _read_manifest(self) -> dict[str, Any] | None:
        path = self.directory / _MANIFEST
        if not path.exists():
            return None
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as exc:
            raise StateError(f"{path}: unreadable manifest ({exc})") from exc
        if not isinstance(data, dict) or data.get("format") != _FORMAT:
            raise StateError(f"{path}: not an ilcrot state manifest of format {_FORMAT}")
        return data

    def _write_manifest(self) -> None:
        data = {
            "format": _FORMAT,
            "kind": self.kind,
            "config": self.config,
            "iterations": {str(k): v for k, v in sorted(self._iterations.items())},
        }
        atomic_write(self.directory / _MANIFEST, (json.dumps(data, indent=1) + "\n").encode())

    # -- public ---------------------------------------------------------------------------
    @property
    def iterations(self) -> list[int]:
        """The saved iteration indices, ascending."""
        return sorted(self._iterations)

    def save(self, iteration: int, arrays: Mapping[str, Any], meta: Mapping[str, Any] | None = None) -> Path:
        """Save one completed iteration atomically and return its file.

        ``arrays`` are stored exactly (npz, no pickling); ``meta`` must be JSON-ready.
        Saving an index again replaces it.
        """
        if isinstance(iteration, bool) or not isinstance(iteration, (int, np.integer)) or iteration < 0:
            raise ValueError(f"iteration: expected a non-negative integer, got {iteration!r}")
        if not isinstance(arrays, Mapping):
            raise TypeError(f"arrays: expected a mapping of name -> array, got {type(arrays).__name__}")
        if meta is not None and not isinstance(meta, Mapping):
            raise TypeError(f"meta: expected a mapping of JSON-ready values, got {type(meta).__name__}")
        bad = [k for k in arrays if not isinstance(k, str) or "\x00" in k]
        if bad:
            # npz members are zip names: a NUL would silently truncate the name on load.
            raise ValueError(f"arrays: expected names that are strings without NUL characters, got {bad[0]!r}")
        buf = io.BytesIO()
        try:
            payload = {f"a_{k}": np.asarray(v) for k, v in arrays.items()}
        except ValueError as exc:
            raise ValueError(f"arrays: expected rectangular numeric arrays ({exc})") from exc
        if any(v.dtype.kind not in "biufcmMSU" for v in payload.values()):
            raise ValueError("arrays: expected numeric arrays, got an object array")
        try:
            meta_json = json.dumps(dict(meta or {}), allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise type(exc)(f"meta: expected JSON-ready values ({exc})") from exc
        payload["meta"] = np.frombuffer(meta_json.encode(), dtype=np.uint8)
        # numpy's stub types **kwds against its allow_pickle keyword; every value is an array.
        np.savez(buf, **payload)  # type: ignore[arg-type]
        data = buf.getvalue()
        name = f"iter_{int(iteration):04d}.npz"
        path = self.directory / name
        atomic_write(path, data)
        self._iterations[int(iteration)] = hashlib.sha256(data).hexdigest()
        self._write_manifest()
        return path

    def load(self, iteration: int) -> Checkpoint:
        """Load a saved iteration, verifying its checksum."""
        if iteration not in self._iterations:
            raise StateError(f"{self.directory}: iteration {iteration} was not saved (saved: {self.iterations})")
        path = self.directory / f"iter_{iteration:04d}.npz"
        try:
            data = path.read_bytes()
        except OSError as exc:
            raise StateError(f"{path}: listed in the manifest but unreadable ({exc})") from exc
        if hashlib.sha256(data).hexdigest() != self._iterations[iteration]:
            raise StateError(f"{path}: checksum mismatch, the file was changed or damaged after it was saved")
        with np.load(io.BytesIO(data), allow_pickle=False) as npz:
            arrays = {k[2:]: npz[k] for k in npz.files if k.startswith("a_")}
            meta = json.loads(npz["meta"].tobytes().decode())
        return Checkpoint(iteration, arrays, meta)

    def latest(self) -> Checkpoint | None:
        """The last saved iteration, or None for a fresh directory."""
        return self.load(self.iterations[-1]) if self._iterations else None


def _first_difference(a: Any, b: Any, prefix: str = "") -> str:
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b)):
            if key not in a or key not in b or a[key] != b[key]:
                return _first_difference(a.get(key), b.get(key), f"{prefix}.{key}" if prefix else key)
    return prefix or "<root>"


def _lookup(config: Any, key: str) -> Any:
    """The value at a dotted ``key`` of :func:`_first_difference` (None where absent)."""
    value = config
    for part in key.split("."):
        value = value.get(part) if isinstance(value, dict) else None
    return value
