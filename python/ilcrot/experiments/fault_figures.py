"""Figures of a fault-injection campaign (:mod:`ilcrot.experiments.fault_campaign` rows).

=====================  =============================================================
function               what it shows
=====================  =============================================================
``recovery``           per fault kind, each run's final true RMS over its clean twin's
``decisions``          per fault kind, the safety envelope's decisions per run
``examples``           per fault kind, the RMS per iteration of one run beside its twin
=====================  =============================================================
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from ilcrot.experiments.fault_campaign import KINDS, RATIO_BOUND  # noqa: E402
from ilcrot.kinematic.safety import ACTIONS  # noqa: E402

__all__ = ["decisions", "examples", "recovery"]


#: The paper's result over repeated runs: every run below 30 µm within 4-5 iterations.
PAPER_BAR_UM = 30.0


def _kinds(rows: list[dict[str, Any]]) -> list[str]:
    if not rows:
        raise ValueError("rows: expected at least one campaign row")
    return [k for k in KINDS if any(r["kind"] == k for r in rows)]


def _save(fig: Figure, path: str | Path | None) -> Figure:
    if path is not None:
        fig.savefig(path, dpi=130)
        plt.close(fig)
    return fig


def recovery(rows: list[dict[str, Any]], path: str | Path | None = None) -> Figure:
    """Final true RMS tip error of each faulty run over its clean twin's, per fault kind (log
    scale), with the 1.5x recovery bound; a filled marker passed (safe, and recovered or
    reported), a red cross failed."""
    kinds = _kinds(rows)
    fig, ax = plt.subplots(figsize=(max(8.0, 1.15 * len(kinds)), 4.2), layout="constrained")
    rng = np.random.default_rng(0)  # jitter only
    for x, kind in enumerate(kinds):
        sel = [r for r in rows if r["kind"] == kind]
        ratio = np.array([max(r["ratio"], 1e-3) for r in sel])
        ok = np.array([r["passed"] for r in sel])
        xs = x + rng.uniform(-0.25, 0.25, len(sel))
        colour = "tab:blue" if sel[0]["recoverable"] else "tab:orange"
        ax.scatter(xs[ok], ratio[ok], s=14, color=colour, alpha=0.7)
        ax.scatter(xs[~ok], ratio[~ok], s=40, color="red", marker="x")
    ax.axhline(RATIO_BOUND, color="k", lw=1, ls="--", label=f"recovery bound {RATIO_BOUND:g}x")
    ax.set_yscale("log")
    must = {r["kind"] for r in rows if r["recoverable"]}
    ax.set_xticks(range(len(kinds)), [f"{k}\n{'must recover' if k in must else 'may report'}" for k in kinds])
    ax.set_ylabel("final true RMS / clean twin's")
    n_pass = sum(r["passed"] for r in rows)
    ax.set_title(f"Fault injection: {n_pass} of {len(rows)} runs passed\n"
                 f"blue: must recover within {RATIO_BOUND:g}x; orange: may not recover, must report", fontsize=10)
    ax.legend(loc="upper left")
    ax.grid(True, which="both", axis="y", alpha=0.3)
    return _save(fig, path)


def decisions(rows: list[dict[str, Any]], path: str | Path | None = None) -> Figure:
    """Mean number of each safety-envelope decision per run, per fault kind (log scale)."""
    kinds = _kinds(rows)
    actions = [a for a in ACTIONS if any(r[f"decision_{a}"] for r in rows)]
    fig, ax = plt.subplots(figsize=(max(9.0, 1.2 * len(kinds)), 4.2), layout="constrained")
    width = 0.8 / max(1, len(actions))
    cmap = plt.get_cmap("tab10")
    for n, action in enumerate(actions):
        means = [np.mean([r[f"decision_{action}"] for r in rows if r["kind"] == k]) for k in kinds]
        ax.bar(np.arange(len(kinds)) + (n - (len(actions) - 1) / 2) * width, np.maximum(means, 1e-2),
               width, label=action, color=cmap(n % 10))
    ax.set_yscale("log")
    ax.set_ylim(bottom=0.05)
    ax.set_xticks(range(len(kinds)), kinds)
    ax.set_ylabel("decisions per run (mean)")
    ax.set_title("What the safety envelope did, by fault")
    ax.legend(ncol=3, fontsize=8)
    ax.grid(True, axis="y", which="both", alpha=0.3)
    return _save(fig, path)


def examples(rows: list[dict[str, Any]], path: str | Path | None = None) -> Figure:
    """Measured RMS per iteration of the median-ratio run of each kind (solid) beside its
    clean twin (dashed), against the paper's < 30 µm after 4-5 iterations (dotted)."""
    kinds = _kinds(rows)
    cols = min(3, len(kinds))
    rws = int(np.ceil(len(kinds) / cols))
    fig, axes = plt.subplots(rws, cols, figsize=(4.0 * cols, 3.0 * rws), layout="constrained", squeeze=False)
    for ax, kind in zip(axes.ravel(), kinds):
        sel = sorted((r for r in rows if r["kind"] == kind), key=lambda r: r["ratio"])
        r = sel[len(sel) // 2]
        for series, style, label in ((r["clean_rms_um"], "--", "clean twin"), (r["faulty_rms_um"], "-", "with the fault")):
            y = np.array([np.nan if v is None else v for v in series], dtype=float)
            ax.plot(np.arange(len(y)), y, style, marker="o", ms=3, label=label)
        ax.axhline(PAPER_BAR_UM, color="0.3", ls=":", lw=1, label=f"paper: < {PAPER_BAR_UM:g} µm")
        ax.set_yscale("log")
        ax.set_title(f"{kind} (run {r['index']}: {r['ratio']:.2f}x)", fontsize=10)
        ax.set_xlabel("iteration")
        ax.set_ylabel("measured RMS (µm)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    for ax in axes.ravel()[len(kinds):]:
        ax.set_visible(False)
    return _save(fig, path)
