"""Summary of a Monte Carlo sweep (:mod:`ilcrot.experiments.sweep_task` rows): statistics and one figure.

The figure has four panels: the kinematic ILC's RMS tip error before and after (empirical
CDFs, µm, with the 25 µm line of the paper), its iterations to 25 µm, the dynamic ILC's final
max tracking error per joint (CDFs, deg, with the paper's 0.1° and 1° lines) and its
iterations to the paper's result (q4 ≤ 1°, q1, q2 ≤ 0.1°). "never" counts the draws that did
not get there within the run.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

__all__ = ["sweep_summary", "summary_figure", "summary_text"]


def _column(rows: Sequence[Mapping[str, Any]], name: str) -> np.ndarray:
    try:
        return np.array([float(r[name]) for r in rows])
    except KeyError:
        raise ValueError(f"rows: expected a column {name!r} (rows of ilcrot.experiments.sweep_task.draw)") from None


def _flag(row: Mapping[str, Any], name: str) -> bool:
    """A boolean column, as a bool (from a run) or its text (from a table file)."""
    if name not in row:
        raise ValueError(f"rows: expected a column {name!r} (rows of ilcrot.experiments.sweep_task.draw)")
    v = row[name]
    return v if isinstance(v, bool) else str(v) == "True"


def _stats(x: np.ndarray) -> dict[str, float]:
    x = x[np.isfinite(x)]
    if x.size == 0:
        return {"median": math.nan, "p95": math.nan, "max": math.nan}
    return {"median": float(np.median(x)), "p95": float(np.percentile(x, 95)), "max": float(x.max())}


def _share(x: np.ndarray) -> float:
    return float(np.mean(x >= 0)) if x.size else math.nan


def sweep_summary(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Median, 95th percentile and max of the final errors; the share of draws that reached
    each threshold and the median iterations to it (over the draws that did)."""
    if not rows:
        raise ValueError("rows: expected at least one row")
    out: dict[str, Any] = {"draws": len(rows)}
    out["kin_start_peak_um"] = _stats(_column(rows, "kin_start_peak_um"))
    out["kin_final_rms_um"] = _stats(_column(rows, "kin_final_rms_um"))
    for col in ("kin_iterations_to_25um", "kin_iterations_to_30um", "dyn_iterations_to_paper"):
        it = _column(rows, col)
        reached = it[it >= 0]
        out[col] = {"reached": _share(it), "median": float(np.median(reached)) if reached.size else math.nan}
    for j in ("q1", "q2", "q3", "q4"):
        out[f"dyn_{j}_final"] = _stats(_column(rows, f"dyn_{j}_final"))
    for col in ("dyn_feasible", "dyn_converged", "kin_converged"):
        out[col] = float(np.mean([_flag(r, col) for r in rows]))
    return out


def summary_text(summary: Mapping[str, Any]) -> str:
    """A few lines for the terminal."""
    s = summary
    k, it = s["kin_final_rms_um"], s["kin_iterations_to_25um"]
    q4, q1, d = s["dyn_q4_final"], s["dyn_q1_final"], s["dyn_iterations_to_paper"]
    return "\n".join(
        [
            f"{s['draws']} draw{'s' if s['draws'] != 1 else ''}",
            f"kinematic: start peak median {s['kin_start_peak_um']['median']:.0f} µm; final RMS median "
            f"{k['median']:.1f} µm, p95 {k['p95']:.1f} µm, max {k['max']:.1f} µm; "
            f"≤ 25 µm in {100 * it['reached']:.0f} % of draws (median {it['median']:g} iteration{'' if it['median'] == 1 else 's'})",
            f"dynamic: final q4 max error median {q4['median']:.3g}°, p95 {q4['p95']:.3g}°; q1 median "
            f"{q1['median']:.3g}°; the paper's result in {100 * d['reached']:.0f} % of draws "
            f"(median {d['median']:g} iteration{'' if d['median'] == 1 else 's'}); feasible {100 * s['dyn_feasible']:.0f} %",
        ]
    )


def _cdf(ax: Any, x: np.ndarray, label: str, **kw: Any) -> None:
    x = np.sort(x[np.isfinite(x)])
    if x.size:
        ax.step(x, np.arange(1, x.size + 1) / x.size, where="post", label=label, **kw)


def _iterations_bar(ax: Any, it: np.ndarray, title: str, colour: str) -> None:
    top = int(it.max()) if (it >= 0).any() else 0
    ks = list(range(top + 1))
    counts = [int(np.sum(it == k)) for k in ks] + [int(np.sum(it < 0))]
    labels = [str(k) for k in ks] + ["never"]
    bars = ax.bar(range(len(counts)), counts, color=[colour] * len(ks) + ["0.6"])
    ax.bar_label(bars, fontsize=7)
    ax.set_xticks(range(len(counts)), labels)
    ax.set_xlabel("iterations")
    ax.set_ylabel("draws")
    ax.set_title(title, fontsize=10)
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.margins(y=0.15)


def summary_figure(rows: Sequence[Mapping[str, Any]], path: str | Path | None = None) -> Figure:
    """The sweep's summary figure (see the module docs); saved as PNG when ``path`` is given."""
    if not rows:
        raise ValueError("rows: expected at least one row")
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5), layout="constrained")
    ax = axes[0, 0]
    _cdf(ax, _column(rows, "kin_start_rms_um"), "RMS before")
    _cdf(ax, _column(rows, "kin_start_peak_um"), "peak before", ls="--")
    _cdf(ax, _column(rows, "kin_final_rms_um"), "RMS after")
    _cdf(ax, _column(rows, "kin_final_peak_um"), "peak after", ls="--")
    ax.axvline(25.0, color="k", lw=0.8, ls=":", label="25 µm (paper)")
    ax.set_xscale("log")
    ax.set_xlabel("tip error over the roll grid [µm]")
    ax.set_ylabel("fraction of draws")
    ax.set_title("kinematic ILC: tip error before and after", fontsize=10)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False)  # off the curves
    _iterations_bar(axes[0, 1], _column(rows, "kin_iterations_to_25um"), "kinematic ILC: iterations to RMS ≤ 25 µm", "C0")
    ax = axes[1, 0]
    for j, colour in zip(("q1", "q2", "q4"), ("C0", "C1", "C3")):
        _cdf(ax, _column(rows, f"dyn_{j}_final"), f"{j} after", color=colour)
        _cdf(ax, _column(rows, f"dyn_{j}_start"), f"{j} before", color=colour, ls="--", lw=0.8)
    ax.axvline(0.1, color="k", lw=0.8, ls=":", label="0.1° (q1, q2, paper)")
    ax.axvline(1.0, color="k", lw=0.8, ls="-.", label="1° (q4, paper)")
    ax.set_xscale("log")
    ax.set_xlabel("max tracking error [deg]")
    ax.set_ylabel("fraction of draws")
    ax.set_title("dynamic ILC: max joint error before and after", fontsize=10)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False)  # off the curves
    _iterations_bar(axes[1, 1], _column(rows, "dyn_iterations_to_paper"),
                    "dynamic ILC: iterations to q4 ≤ 1°, q1, q2 ≤ 0.1°", "C3")
    fig.suptitle(f"ilcrot sweep: {len(rows)} draw{'s' if len(rows) != 1 else ''} (robot errors, noise, servos)", fontsize=11)
    if path is not None:
        fig.savefig(path, dpi=130)
        plt.close(fig)
    return fig
