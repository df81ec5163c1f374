"""Monte Carlo sweeps: one task per seed, in parallel here or on a Dask cluster.

A sweep runs ``task(seed) -> {column: value}`` for every seed and returns the rows ordered by
seed, whatever finished first, so a local run and a cluster run of the same seeds give the
same table byte for byte (the task must be deterministic in its seed, as every ilcrot
simulation is). Locally it uses a process pool (``workers`` processes, default: the CPU
count), started with ``spawn`` so that a task using ilcrot's threaded core is safe after the
parent has used it too; with ``scheduler="tcp://host:8786"`` it submits to a
``dask.distributed`` scheduler (the optional extra ``pip install "ilcrot[dask]"``).
"""

from __future__ import annotations

import csv
import io
import math
import multiprocessing
import numbers
import os
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

from ilcrot._internal.progress import Progress
from ilcrot._internal.workers import ignore_sigint

__all__ = ["run_sweep", "table_text", "write_table", "read_table"]

Row = dict[str, Any]


def _check_row(seed: int, row: Any) -> Row:
    if not isinstance(row, Mapping):
        raise TypeError(f"task: expected a mapping of column -> value for seed {seed}, got {type(row).__name__}")
    return {"seed": seed, **dict(row)}


def _progress(bar: Progress, done: int) -> None:
    """The shared progress line (drawn on a terminal only), with the time left."""
    bar.update(done - bar.done)


def run_sweep(
    task: Callable[[int], Mapping[str, Any]],
    seeds: Sequence[int],
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
) -> list[Row]:
    """Run ``task`` for every seed; return ``[{"seed": s, **task(s)}, ...]`` in seed order.

    Parameters
    ----------
    task
        A picklable, deterministic function of the seed (a module-level function or a
        ``functools.partial`` of one).
    seeds
        The seeds, distinct non-negative integers.
    workers
        Local worker processes (default ``os.cpu_count()``); 1 runs in this process.
    scheduler
        Address of a ``dask.distributed`` scheduler; the sweep then runs there.
    progress
        Show a progress bar on stderr.
    """
    if not callable(task):
        raise TypeError(f"task: expected a function of the seed, got {type(task).__name__}")
    if isinstance(seeds, (str, bytes)) or not isinstance(seeds, Sequence):
        raise TypeError(f"seeds: expected a sequence of ints, got {type(seeds).__name__}")
    if not all(isinstance(s, numbers.Integral) and not isinstance(s, bool) for s in seeds):
        raise TypeError(f"seeds: expected ints, got {list(seeds)!r}")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)):
        raise TypeError(f"workers: expected a positive int or None, got {workers!r}")
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("seeds: expected at least one seed, got none")
    if len(set(seeds)) != len(seeds) or min(seeds) < 0:
        raise ValueError("seeds: expected distinct non-negative integers")
    if workers is not None and workers < 1:
        raise ValueError(f"workers: expected a positive integer, got {workers}")
    results: dict[int, Row] = {}
    with Progress("ilcrot sweep", len(seeds), quiet=not progress) as bar:
        _run(task, seeds, workers, scheduler, results, bar)
    return [results[s] for s in sorted(seeds)]


def _run(task: Callable[[int], Mapping[str, Any]], seeds: list[int], workers: int | None, scheduler: str | None,
         results: dict[int, Row], bar: Progress) -> None:
    """Fill ``results`` (seed -> row) on the scheduler, in this process, or in a local pool."""
    if scheduler is not None:
        try:
            from distributed import Client, as_completed as dask_completed
        except ImportError as exc:  # pragma: no cover - depends on the optional extra
            raise ImportError('scheduler: dask.distributed is not installed; pip install "ilcrot[dask]"') from exc
        # distributed ships no type hints for these two
        with Client(scheduler) as client:  # type: ignore[no-untyped-call]
            futures = client.map(task, seeds, pure=False)
            seed_of = {f.key: s for f, s in zip(futures, seeds)}
            for future in dask_completed(futures):  # type: ignore[no-untyped-call]
                s = seed_of[future.key]
                results[s] = _check_row(s, future.result())
                _progress(bar, len(results))
    elif (workers or os.cpu_count() or 1) == 1:
        for s in seeds:
            results[s] = _check_row(s, task(s))
            _progress(bar, len(results))
    else:
        # "spawn", not fork: a forked child inherits the parent's rayon and BLAS thread pools
        # without their threads, and deadlocks on its first parallel call.
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=workers or os.cpu_count(), mp_context=context,
                                 initializer=ignore_sigint) as pool:
            pending = {pool.submit(task, s): s for s in seeds}
            for future in as_completed(pending):
                s = pending[future]
                results[s] = _check_row(s, future.result())
                _progress(bar, len(results))


def _columns(rows: Sequence[Row]) -> list[str]:
    cols: list[str] = []
    for row in rows:
        for key in row:
            if key not in cols:
                cols.append(key)
    return cols


def _cell(value: Any) -> str:
    if isinstance(value, float):
        return "nan" if math.isnan(value) else repr(value)
    return str(value)


def table_text(rows: Sequence[Row]) -> str:
    """The rows as CSV text (floats written with ``repr``, so values round-trip exactly)."""
    if isinstance(rows, (str, bytes)) or not isinstance(rows, Sequence) or not all(isinstance(r, Mapping) for r in rows):
        raise TypeError("rows: expected a sequence of mappings (column -> value)")
    buf = io.StringIO()
    cols = _columns(rows)
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(cols)
    for row in rows:
        writer.writerow([_cell(row.get(c, "")) for c in cols])
    return buf.getvalue()


def write_table(rows: Sequence[Row], path: str | Path) -> Path:
    """Write the rows to ``path`` as CSV and return the path."""
    p = Path(path)
    p.write_text(table_text(rows), encoding="utf-8")
    return p


def read_table(path: str | Path) -> list[dict[str, str]]:
    """Read a table written by :func:`write_table` (values as strings)."""
    with Path(path).open(newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))
