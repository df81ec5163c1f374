"""The trials' figures (PNG, matplotlib's Agg backend, no display needed).

===========================  ==========================================================
file                         what it shows
===========================  ==========================================================
``trials_outcomes.png``      per arm: outcome modes, success rate with 95 % Wilson interval, the paper's
``trials_traces.png``        one eye through every arm: tip force and tissue deformation over time
``trials_tip_paths.png``     every arm's executed tip path: lateral excursion and axial wobble
``trials_success_map.png``   success rate over roll amplitude x frequency, per rotation arm
``trials_sensitivity.png``   success rate per arm at -/+ the change of each tissue parameter
===========================  ==========================================================
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from ilcrot.trials.model import MODES  # noqa: E402
from ilcrot.trials.stats import wilson_interval  # noqa: E402

if TYPE_CHECKING:
    from ilcrot.trials.study import TrialsResult

__all__ = ["write_figures", "outcomes_figure", "traces_figure", "tip_paths_figure", "map_figure", "sensitivity_figure"]

_COLOURS = {"success": "#2ca02c", "no_entry": "#7f7f7f", "overshoot": "#d62728", "leak": "#ff7f0e"}
_ARM_COLOURS = {"straight": "C0", "rotation": "C2", "rotation_no_dynamic_ilc": "C1", "rotation_no_ilc": "C3"}


def _save(fig: Figure, path: Path) -> Path:
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def outcomes_figure(res: TrialsResult) -> Figure:
    """Stacked outcome modes per arm, success rate with its Wilson interval, the paper's rates."""
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2), layout="constrained")
    n = res.eyes.n
    x = np.arange(len(res.arms))
    bottom = np.zeros(len(res.arms))
    for m in MODES:
        h = np.array([res.outcomes.counts(a)[m] for a in res.arms]) / n
        ax.bar(x, h, bottom=bottom, color=_COLOURS[m], label=m.replace("_", " "))
        bottom += h
    ax.set_xticks(x, [a.replace("_", "\n") for a in res.arms], fontsize=8)
    ax.set_ylabel("share of eyes")
    ax.set_title(f"outcomes, {n} eyes per arm", fontsize=10)
    ax.legend(fontsize=7, loc="upper right")
    for i, a in enumerate(res.arms):
        k = res.outcomes.successes(a)
        lo, hi = wilson_interval(k, n)
        bx.errorbar(i, k / n, yerr=[[k / n - lo], [hi - k / n]], fmt="o", color=_ARM_COLOURS[a], capsize=4)
    for name, xi in (("straight", 0), ("rotation", 1)):
        p = {"straight": 0.5, "rotation": 0.9}[name]
        lo, hi = wilson_interval(int(round(10 * p)), 10)
        bx.errorbar(xi + 0.2, p, yerr=[[p - lo], [hi - p]], fmt="s", mfc="white", color="k", capsize=3,
                    label="paper (10 injections)" if name == "straight" else None)
    bx.set_xticks(x, [a.replace("_", "\n") for a in res.arms], fontsize=8)
    bx.set_ylim(0, 1.05)
    bx.set_ylabel("success rate (95 % Wilson)")
    bx.set_title(f"success rate; rotation vs straight: Fisher p = {res.fisher_p():.3g}", fontsize=10)
    bx.legend(fontsize=7)
    return fig


def _window(res: TrialsResult) -> tuple[float, float]:
    """From just before the first contact to just after the last arm has stopped, s."""
    starts, ends = [], []
    for tr in res.traces.values():
        t, f = tr.column("t_s"), tr.column("tip_force_mn")
        touched = np.flatnonzero(f > 0)
        starts.append(t[touched[0]] if touched.size else t[0])
        stop = tr.metrics.get("stop_time_s", float("nan"))
        ends.append(stop if np.isfinite(stop) else t[-1])
    return max(0.0, min(starts) - 0.5), max(ends) + 0.5


def traces_figure(res: TrialsResult) -> Figure:
    """Tip force, tissue deformation under the tip and the tip's depth in the tissue, one eye in every arm."""
    fig, axes = plt.subplots(3, 1, figsize=(10, 8.5), sharex=True, layout="constrained")
    eye = next(iter(res.traces.values())).eye
    for a, tr in res.traces.items():
        t = tr.column("t_s")
        label = f"{a}: {tr.mode.replace('_', ' ')}"
        axes[0].plot(t, tr.column("tip_force_mn"), color=_ARM_COLOURS[a], lw=1.0, label=label)
        axes[1].plot(t, tr.column("deformation_um"), color=_ARM_COLOURS[a], lw=1.0, label=label)
        axes[2].plot(t, tr.column("depth_um"), color=_ARM_COLOURS[a], lw=1.0, label=label)
    retina = float(res.eyes.column("retina_um")[eye])
    rpe = retina + float(res.eyes.column("subretinal_um")[eye])
    axes[2].axhline(0.0, color="k", lw=0.6, ls=":")
    axes[2].axhline(retina, color="k", lw=0.8, ls="--", label="retina's outer boundary")
    axes[2].axhline(rpe, color="#8c564b", lw=0.8, ls="-.", label="RPE")
    axes[2].set_ylim(-0.3 * rpe, 1.6 * rpe)
    axes[0].set_ylabel("tip force [mN]")
    axes[0].set_title(f"eye {eye}: force on the tip, deformation of the tissue under it, the tip's depth in the tissue", fontsize=10)
    axes[0].legend(fontsize=7)
    axes[1].set_ylabel("tissue deformation [µm]")
    axes[2].set_ylabel("tip depth past the ILM,\ntissue coordinates [µm]")
    axes[2].legend(fontsize=7, loc="upper left")
    axes[2].set_xlabel("time [s]")
    axes[2].set_xlim(*_window(res))
    return fig


def tip_paths_figure(res: TrialsResult) -> Figure:
    """Every arm's tip: lateral path (µm) and axial travel minus the commanded insertion over time."""
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.5), layout="constrained")
    for a, p in res.paths.items():
        lat = p.lateral_um - p.lateral_um[0]
        ax.plot(lat[:, 0], lat[:, 1], color=_ARM_COLOURS[a], lw=0.8, label=a)
        wobble = p.axial_um - p.commanded_um
        bx.plot(p.t_s, wobble - wobble[0], color=_ARM_COLOURS[a], lw=0.8, label=a)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("lateral x [µm]")
    ax.set_ylabel("lateral y [µm]")
    ax.set_title("executed tip, normal to the needle", fontsize=10)
    ax.legend(fontsize=7)
    bx.set_xlabel("time [s]")
    bx.set_ylabel("axial travel - commanded insertion [µm]")
    bx.set_title("executed tip along the needle, about the command", fontsize=10)
    return fig


def _mark_paper(ax: Any, amplitudes_deg: list[float], frequencies_hz: list[float]) -> None:
    """Outline the cell of the paper's roll, +/-100 deg (A = 100) at 1 Hz, when the map has it."""
    if 100.0 in amplitudes_deg and 1.0 in frequencies_hz:
        i, j = amplitudes_deg.index(100.0), frequencies_hz.index(1.0)
        ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, ec="k", lw=2, label="the paper's roll"))
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(0.0, -0.18), frameon=False)


def map_figure(res: TrialsResult) -> Figure:
    """Success rate over amplitude x frequency for the three rotation arms."""
    m = res.success_map
    if m is None:
        raise ValueError("res: this result has no success map (run_trials(with_map=True))")
    arms = [a for a in res.arms if a != "straight"]
    fig, axes = plt.subplots(1, len(arms), figsize=(4 * len(arms), 3.8), layout="constrained", squeeze=False)
    base = m.rates["straight"][0][0]
    for ax, a in zip(axes[0], arms):
        data = np.array(m.rates[a])
        im = ax.imshow(data, origin="lower", vmin=0, vmax=1, cmap="RdYlGn", aspect="auto")
        for (i, j), v in np.ndenumerate(data):
            ax.text(j, i, f"{100 * v:.0f}", ha="center", va="center", fontsize=7)
        ax.set_xticks(range(len(m.frequencies_hz)), [f"{f:g}" for f in m.frequencies_hz])
        ax.set_yticks(range(len(m.amplitudes_deg)), [f"{x:g}" for x in m.amplitudes_deg])
        ax.set_xlabel("roll frequency [Hz]")
        ax.set_ylabel("roll amplitude A [deg] (roll 0..2A)")
        ax.set_title(f"{a} (straight: {100 * base:.0f} %)", fontsize=9)
        _mark_paper(ax, list(m.amplitudes_deg), list(m.frequencies_hz))
    fig.colorbar(im, ax=axes[0].tolist(), label=f"success rate, {m.eyes} eyes")
    return fig


def sensitivity_figure(res: TrialsResult) -> Figure:
    """Success rate per arm with each parameter at -change and +change (horizontal segments)."""
    s = res.sensitivity
    if s is None:
        raise ValueError("res: this result has no sensitivity study (run_trials(with_sensitivity=True))")
    params = list(s.low)
    fig, ax = plt.subplots(figsize=(9, 0.32 * len(params) + 1.6), layout="constrained")
    y = np.arange(len(params))
    for k, a in enumerate(res.arms):
        off = (k - 1.5) * 0.18
        lo = np.array([s.low[p][a] for p in params])
        hi = np.array([s.high[p][a] for p in params])
        ax.hlines(y + off, np.minimum(lo, hi), np.maximum(lo, hi), color=_ARM_COLOURS[a], lw=2)
        ax.plot(lo, y + off, "<", color=_ARM_COLOURS[a], ms=4)
        ax.plot(hi, y + off, ">", color=_ARM_COLOURS[a], ms=4, label=f"{a} (base {100 * s.base[a]:.0f} %)")
        ax.axvline(s.base[a], color=_ARM_COLOURS[a], lw=0.6, ls=":")
    ax.set_yticks(y, params, fontsize=7)
    ax.set_xlim(-0.02, 1.02)
    ax.set_xlabel(f"success rate ({s.eyes} eyes); < : parameter -{100 * s.change:.0f} %, > : +{100 * s.change:.0f} %")
    fig.legend(fontsize=7, loc="outside upper center", ncols=2)
    return fig


def write_figures(res: TrialsResult, out_dir: Any) -> list[Path]:
    """Write every figure the result has to ``out_dir`` (created); returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = [
        _save(outcomes_figure(res), out / "trials_outcomes.png"),
        _save(traces_figure(res), out / "trials_traces.png"),
        _save(tip_paths_figure(res), out / "trials_tip_paths.png"),
    ]
    if res.success_map is not None:
        files.append(_save(map_figure(res), out / "trials_success_map.png"))
    if res.sensitivity is not None:
        files.append(_save(sensitivity_figure(res), out / "trials_sensitivity.png"))
    return files
