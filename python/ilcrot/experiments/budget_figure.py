"""The error budget as bars: the residual each source of the rig leaves alone, both algorithms,
beside the all-on and ideal rows (kinematic µm on the left, dynamic q4 degrees on the right)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from ilcrot.experiments.budget import Budget  # noqa: E402

__all__ = ["budget_bars"]


def _panel(ax: Axes, labels: list[str], paper: list[float], ilcrot: list[float], unit: str, paper_ref: float | None) -> None:
    y = np.arange(len(labels))
    ax.barh(y - 0.2, paper, height=0.4, color="0.55", label="paper's algorithm")
    ax.barh(y + 0.2, ilcrot, height=0.4, color="C0", label="ilcrot")
    ax.set_yticks(y, labels, fontsize=8)
    ax.invert_yaxis()
    ax.set_xscale("log")
    ax.set_xlabel(unit)
    if paper_ref is not None:
        ax.axvline(paper_ref, color="C3", ls="--", lw=1, label=f"the paper: {paper_ref:g}")
    ax.grid(True, axis="x", which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")


def budget_bars(budget: Budget, path: str | Path | None = None) -> Figure:
    """Two panels of horizontal bars (log scale: residuals span decades) with the paper's
    ~25 µm and ~1° marked; a stage's panel shows its own sources with "all" and "none"."""
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8))
    for ax, stage, key, unit, ref in ((axes[0], "kinematic", "kinematic_um", "true table error [µm]", 25.0),
                                      (axes[1], "dynamic", "dynamic_q4_deg", "q4 max error, iterations 6+ [deg]", 1.0)):
        rows = [r for r in budget.rows if r.source in ("all", "none") or r.stage == stage]
        floor = 1e-4  # a log axis needs positive bars
        _panel(ax, [r.source for r in rows], [max(getattr(r, key), floor) for r in rows],
               [max(getattr(r, "ilcrot_" + key), floor) for r in rows], unit, ref)
        ax.set_title(f"{stage} stage: each source alone")
    fig.suptitle("Error budget of the simulated rig", fontsize=11)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return fig
