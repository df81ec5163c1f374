"""The paper's figures, drawn from plain arrays so any run (simulated or real) can use them.

Each function takes arrays in the units its labels state, draws one figure and saves it as a
PNG when ``path`` is given; it returns the matplotlib Figure. The non-interactive Agg backend
is used, so no display is needed.

========================  =====================================================  ==========
function                  what it shows                                          paper
========================  =====================================================  ==========
``tip_paths``             tip path over the roll, before / after ILC, repeats    Fig. 5 a-c
``rms_per_iteration``     RMS tip error per kinematic-ILC iteration              Fig. 7
``tool_in_volume``        B-scan with detected surface; cloud, cylinder, tip     Fig. 6
``fast_trajectory``       tip path and its trajectory / path errors, fast run    Fig. 8
``dynamic_joints``        per joint: command, output, error over iterations      Fig. 9
========================  =====================================================  ==========
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from numpy.typing import ArrayLike  # noqa: E402

from ilcrot._internal.validate import real_array  # noqa: E402

__all__ = ["tip_paths", "rms_per_iteration", "tool_in_volume", "fast_trajectory", "dynamic_joints"]

_REPEAT_COLOURS = [plt.get_cmap("tab10")(i) for i in range(10)]  # its ten colours, RGBA


def _save(fig: Figure, path: str | Path | None) -> Figure:
    if path is not None:
        fig.savefig(path, dpi=130)
        plt.close(fig)
    return fig


def _real(name: str, value: ArrayLike) -> np.ndarray:
    """``value`` as a float array: real dtype, rectangular, finite; else an error naming ``name``."""
    return real_array(name, value, max_abs=None)


def _paths(name: str, paths: Sequence[ArrayLike]) -> list[np.ndarray]:
    if isinstance(paths, (str, bytes, np.ndarray)) or not isinstance(paths, Sequence):
        raise TypeError(f"{name}: expected a list of (n, 3) paths, got {type(paths).__name__}")
    out = [_real(f"{name}[{i}]", p) for i, p in enumerate(paths)]
    if not out or any(p.ndim != 2 or p.shape[1] != 3 or p.shape[0] == 0 for p in out):
        raise ValueError(f"{name}: expected a non-empty list of (n, 3) paths with n >= 1")
    return out


def _path3d(ax: Any, paths: list[np.ndarray], title: str, unit: str) -> None:  # a 3-D Axes
    for i, p in enumerate(paths):
        ax.plot(p[:, 0], p[:, 1], p[:, 2], color=_REPEAT_COLOURS[i % 10], lw=1.2, label=f"run {i + 1}")
        ax.scatter(*p[0], color=_REPEAT_COLOURS[i % 10], s=12, marker="o")
    ax.set_title(title, fontsize=10)
    ax.set_xlabel(f"x [{unit}]", fontsize=8, labelpad=1)
    ax.set_ylabel(f"y [{unit}]", fontsize=8, labelpad=1)
    ax.set_zlabel(f"z [{unit}]", fontsize=8, labelpad=1)
    ax.tick_params(labelsize=7, pad=0)


def tip_paths(
    before_um: Sequence[ArrayLike],
    after_um: Sequence[ArrayLike],
    *,
    roll_deg: ArrayLike | None = None,
    path: str | Path | None = None,
) -> Figure:
    """Tip path over the roll sweep before and after the kinematic ILC (paper Fig. 5 a-c).

    Parameters
    ----------
    before_um, after_um
        One ``(n, 3)`` path per repetition, tip minus its reference, in µm.
    roll_deg
        The roll angles of the ``n`` samples, used for the excursion-vs-roll panel.
    """
    before = _paths("before_um", before_um)
    after = _paths("after_um", after_um)
    fig = plt.figure(figsize=(17, 4.8))
    ax_a = fig.add_subplot(1, 4, 1, projection="3d")
    ax_b = fig.add_subplot(1, 4, 2, projection="3d")
    ax_c = fig.add_subplot(1, 4, 3, projection="3d")
    ax_d = fig.add_subplot(1, 4, 4)
    peak_b = max(float(np.max(np.linalg.norm(p, axis=1))) for p in before)
    peak_a = max(float(np.max(np.linalg.norm(p, axis=1))) for p in after)
    _path3d(ax_a, before, f"(a) before ILC: peak {peak_b:.0f} µm", "µm")
    _path3d(ax_b, after, "(b) after ILC, same scale", "µm")
    stacked = np.concatenate(before)
    lim = []
    for k in range(3):
        lo, hi = float(np.min(stacked[:, k])), float(np.max(stacked[:, k]))
        pad = max(hi - lo, 1.0) * 0.05  # a flat coordinate still gets a visible range
        lim.append((lo - pad, hi + pad))
    ax_b.set_xlim(*lim[0])
    ax_b.set_ylim(*lim[1])
    ax_b.set_zlim(*lim[2])
    _path3d(ax_c, after, f"(c) after ILC, zoomed: peak {peak_a:.1f} µm", "µm")
    n = max(len(p) for p in before + after)
    roll = np.arange(n) if roll_deg is None else _real("roll_deg", roll_deg)
    if roll.ndim != 1 or roll.size < n:
        raise ValueError(f"roll_deg: expected one angle per sample, shape ({n},), got {roll.shape}")
    # Log axis: a perfect (zero) excursion is drawn at 1 nm, far below any OCT's resolution,
    # instead of vanishing with matplotlib's "no positive values" warning.
    floor_um = 1e-3
    for i, (pb, pa) in enumerate(zip(before, after)):
        colour = _REPEAT_COLOURS[i % 10]
        ax_d.plot(roll[: len(pb)], np.maximum(np.linalg.norm(pb, axis=1), floor_um), color=colour, lw=1.0, ls="--")
        ax_d.plot(roll[: len(pa)], np.maximum(np.linalg.norm(pa, axis=1), floor_um), color=colour, lw=1.4)
    ax_d.set_yscale("log")
    ax_d.set_xlabel("roll q4 [deg]" if roll_deg is not None else "sample")
    ax_d.set_ylabel("|tip − reference| [µm]")
    ax_d.set_title("(d) excursion: dashed before, solid after", fontsize=10)
    ax_d.grid(True, which="both", alpha=0.3)
    ax_a.legend(fontsize=7, loc="upper left")
    fig.suptitle(f"Tip path during the roll, {len(before)} repetitions", fontsize=12)
    fig.tight_layout()
    fig.subplots_adjust(wspace=0.35)
    return _save(fig, path)


def rms_per_iteration(
    rms_um: ArrayLike,
    *,
    max_um: ArrayLike | None = None,
    noise_floor_um: float | None = None,
    paper: tuple[float, float] | None = (850.0, 25.0),
    threshold_um: float | None = 30.0,
    label: str = "ilcrot (simulation)",
    extra: Mapping[str, ArrayLike] | None = None,
    path: str | Path | None = None,
) -> Figure:
    """RMS tip error per kinematic-ILC iteration (paper Fig. 7); index 0 = before learning.

    ``paper`` = (start, result after 4 iterations) draws the paper's reported values;
    ``extra`` adds further labelled curves (e.g. other seeds, the learned-Jacobian variant).
    """
    r = _real("rms_um", rms_um)
    if r.ndim != 1 or r.size == 0:
        raise ValueError(f"rms_um: expected a non-empty 1-D array, got shape {r.shape}")
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    it = np.arange(r.size)
    ax.plot(it, r, "o-", color="C0", lw=2, label=f"{label}: RMS")
    if max_um is not None:
        m = _real("max_um", max_um)
        if m.shape != r.shape:
            raise ValueError(f"max_um: expected the shape of rms_um {r.shape}, got {m.shape}")
        ax.plot(it, m, "s--", color="C0", alpha=0.6, label=f"{label}: max")
    for i, (name, values) in enumerate((extra or {}).items()):
        v = _real(f"extra[{name!r}]", values)
        ax.plot(np.arange(v.size), v, "^-", color=f"C{i + 2}", lw=1.2, label=name)
    if paper is not None:
        ax.plot([0, 4], list(paper), "D", color="0.35", ms=7, label=f"paper: {paper[0]:.0f} → {paper[1]:.0f} µm in 4")
    if threshold_um is not None:
        ax.axhline(threshold_um, color="C3", ls=":", label=f"{threshold_um:.0f} µm")
    if noise_floor_um is not None:
        ax.axhline(noise_floor_um, color="0.5", ls="-.", label=f"measurement repeatability {noise_floor_um:.2g} µm")
    ax.set_yscale("log")
    ax.set_xlabel("kinematic ILC iteration")
    ax.set_ylabel("tip error over the grid [µm]")
    ax.set_xticks(it)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Convergence of the kinematic ILC")
    fig.tight_layout()
    return _save(fig, path)


def tool_in_volume(
    volume: ArrayLike,
    voxel_um: ArrayLike,
    points_um: ArrayLike,
    tip_um: ArrayLike,
    axis: ArrayLike,
    radius_um: float,
    *,
    true_tip_um: ArrayLike | None = None,
    path: str | Path | None = None,
) -> Figure:
    """The tool in an OCT volume (paper Fig. 6): a B-scan through the tip with the detected
    surface, and the point cloud with its fitted cylinder and tip.

    ``volume`` is (nx, ny, nz) in dB, ``points_um`` the segmented cloud (N, 3) in µm, ``tip_um``
    and the unit ``axis`` (shaft → tip) from the tip extraction.
    """
    vol = np.asarray(volume, dtype=np.float32)
    vox = np.asarray(voxel_um, dtype=float)
    pts = np.asarray(points_um, dtype=float)
    tip = np.asarray(tip_um, dtype=float)
    ax_dir = np.asarray(axis, dtype=float)
    if vol.ndim != 3 or vox.shape != (3,) or pts.ndim != 2 or pts.shape[1] != 3 or tip.shape != (3,):
        raise ValueError("tool_in_volume: expected volume (nx, ny, nz), voxel_um (3,), points_um (N, 3), tip_um (3,)")
    j = int(np.clip(round(tip[1] / vox[1]), 0, vol.shape[1] - 1))
    fig = plt.figure(figsize=(13, 4.8))
    ax_b = fig.add_subplot(1, 2, 1)
    extent = (0.0, vol.shape[0] * vox[0], vol.shape[2] * vox[2], 0.0)
    im = ax_b.imshow(vol[:, j, :].T, cmap="gray", aspect="auto", extent=extent)
    fig.colorbar(im, ax=ax_b, label="intensity [dB]", pad=0.01)
    near = np.abs(pts[:, 1] - j * vox[1]) <= 1.5 * vox[1]
    ax_b.scatter(pts[near, 0], pts[near, 2], s=3, color="C1", label="tool points")
    ax_b.plot(tip[0], tip[2], "x", color="C3", ms=10, mew=2, label="detected tip")
    if true_tip_um is not None:
        tt = np.asarray(true_tip_um, dtype=float)
        ax_b.plot(tt[0], tt[2], "+", color="C2", ms=12, mew=1.5, label="true tip")
    ax_b.set_xlabel("x [µm]")
    ax_b.set_ylabel("depth z [µm]")
    ax_b.set_title(f"B-scan through the tip (y = {j * vox[1]:.0f} µm)")
    ax_b.legend(fontsize=8, loc="lower left")

    ax3 = fig.add_subplot(1, 2, 2, projection="3d")
    rng = np.random.default_rng(0)
    show = pts if len(pts) <= 4000 else pts[rng.choice(len(pts), 4000, replace=False)]
    ax3.scatter(show[:, 0], show[:, 1], show[:, 2], s=1, color="C0", alpha=0.4, label="point cloud")
    # fitted cylinder: a wireframe from the shaft end of the cloud to the tip
    along = (pts - tip) @ ax_dir
    length = float(-np.min(along)) if len(pts) else 1.0
    u = ax_dir / np.linalg.norm(ax_dir)
    ref = np.array([0.0, 0.0, 1.0]) if abs(u[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = np.cross(u, ref)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(u, e1)
    s = np.linspace(-length, 0.0, 12)
    phi = np.linspace(0, 2 * np.pi, 40)
    S, P = np.meshgrid(s, phi)
    X = tip[None, None, :] + S[..., None] * u + radius_um * (np.cos(P)[..., None] * e1 + np.sin(P)[..., None] * e2)
    ax3.plot_wireframe(X[..., 0], X[..., 1], X[..., 2], color="C1", lw=0.4, alpha=0.7, label=f"cylinder r = {radius_um:.0f} µm")
    ax3.plot(*np.stack([tip - length * u, tip]).T, color="C1", lw=1.5)
    ax3.scatter(*tip, color="C3", s=40, marker="x", label="tip")
    ax3.set_xlabel("x [µm]", fontsize=8)
    ax3.set_ylabel("y [µm]", fontsize=8)
    ax3.set_zlabel("depth z [µm]", fontsize=8)
    ax3.invert_zaxis()
    ax3.tick_params(labelsize=7)
    ax3.set_title("Point cloud, fitted cylinder and tip")
    ax3.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    return _save(fig, path)


def fast_trajectory(
    t_s: ArrayLike,
    desired_um: ArrayLike,
    actual_um: ArrayLike,
    trajectory_error_um: ArrayLike,
    path_error_um: ArrayLike,
    *,
    after: tuple[ArrayLike, ArrayLike, ArrayLike] | None = None,
    paper_um: float | None = 20.0,
    path: str | Path | None = None,
) -> Figure:
    """The fast trajectory (paper Fig. 8): the tip path from the kinematics (desired vs run),
    and its trajectory and path errors over time, in µm, before the dynamic ILC and, with
    ``after`` = (tip path, trajectory error, path error) of the last iteration, after it. The
    errors span decades, so their axis is logarithmic; ``paper_um`` marks the paper's ≈ 20 µm."""
    t = np.asarray(t_s, dtype=float)
    d = np.asarray(desired_um, dtype=float)
    a = np.asarray(actual_um, dtype=float)
    fig = plt.figure(figsize=(13, 4.6))
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    ax3.plot(d[:, 0], d[:, 1], d[:, 2], color="C2", lw=1.5, label="desired tip (learned table)")
    ax3.plot(a[:, 0], a[:, 1], a[:, 2], color="C3", lw=0.8, label="tip before the dynamic ILC")
    if after is not None:
        b = np.asarray(after[0], dtype=float)
        ax3.plot(b[:, 0], b[:, 1], b[:, 2], color="C0", lw=0.8, label="tip after the dynamic ILC")
    ax3.set_xlabel("x [µm]", fontsize=8)
    ax3.set_ylabel("y [µm]", fontsize=8)
    ax3.set_zlabel("z [µm]", fontsize=8)
    ax3.tick_params(labelsize=7)
    ax3.legend(fontsize=7, loc="upper left", framealpha=0.6)
    ax3.set_title("Tip path, relative to the target tip")
    ax = fig.add_subplot(1, 2, 2)
    floor = 1e-3  # a log axis needs positive values: errors below 1 nm are drawn at 1 nm
    ax.plot(t, np.maximum(np.asarray(trajectory_error_um, dtype=float), floor), color="C3", lw=0.8, label="trajectory error, before")
    ax.plot(t, np.maximum(np.asarray(path_error_um, dtype=float), floor), color="C1", lw=0.8, label="path error, before")
    if after is not None:
        ax.plot(t, np.maximum(np.asarray(after[1], dtype=float), floor), color="C0", lw=0.8, label="trajectory error, after")
        ax.plot(t, np.maximum(np.asarray(after[2], dtype=float), floor), color="C9", lw=0.8, label="path error, after")
    if paper_um is not None:
        ax.axhline(paper_um, color="0.3", ls="--", lw=1, label=f"paper: ≈ {paper_um:g} µm")
    ax.set_yscale("log")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("tip error [µm]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=3, frameon=False)
    ax.set_title("Errors of the fast trajectory before and after the dynamic ILC")
    fig.tight_layout()
    return _save(fig, path)


def dynamic_joints(
    t_s: ArrayLike,
    reference: ArrayLike,
    commands: Sequence[ArrayLike],
    outputs: Sequence[ArrayLike],
    *,
    names: Sequence[str] = ("q1", "q2", "q3", "q4"),
    units: Sequence[str] = ("deg", "deg", "mm", "deg"),
    iterations: Sequence[int] | None = None,
    path: str | Path | None = None,
) -> Figure:
    """Per joint, the command, output and tracking error over the dynamic-ILC iterations
    (paper Fig. 9). ``reference`` is (n_joints, n); ``commands[k]`` and ``outputs[k]`` are the
    (n_joints, n) command and encoder output of the k-th iteration shown, already in the
    display ``units``; ``iterations`` numbers them in the legend (default 0, 1, 2, ...).
    """
    t = np.asarray(t_s, dtype=float)
    r = np.asarray(reference, dtype=float)
    cmds = [np.asarray(c, dtype=float) for c in commands]
    outs = [np.asarray(o, dtype=float) for o in outputs]
    if r.ndim != 2 or not outs or any(o.shape != r.shape for o in outs) or any(c.shape != r.shape for c in cmds):
        raise ValueError("dynamic_joints: expected reference, commands[k] and outputs[k] of one shape (n_joints, n)")
    nj = r.shape[0]
    last = len(outs) - 1
    numbers = list(range(len(outs))) if iterations is None else [int(i) for i in iterations]
    if len(numbers) != len(outs):
        raise ValueError(f"iterations: expected one number per output ({len(outs)}), got {len(numbers)}")
    fig, axes = plt.subplots(nj, 2, figsize=(13, 2.3 * nj + 0.6), sharex=True, squeeze=False)
    cmap = plt.get_cmap("viridis")
    for j in range(nj):
        ax_l, ax_r = axes[j]
        ax_l.plot(t, r[j], color="k", lw=1.4, label="reference q*")
        ax_l.plot(t, outs[0][j], color="C3", lw=1, label=f"output, iteration {numbers[0]}")
        ax_l.plot(t, outs[last][j], color="C2", lw=1, ls="--", label=f"output, iteration {numbers[last]}")
        ax_l.plot(t, cmds[last][j], color="C0", lw=0.8, alpha=0.8, label=f"command, iteration {numbers[last]}")
        ax_l.set_ylabel(f"{names[j]} [{units[j]}]")
        ax_l.grid(True, alpha=0.3)
        for k, o in enumerate(outs):
            colour = cmap(k / max(last, 1))
            ax_r.plot(t, o[j] - r[j], color=colour, lw=0.9, label=f"iteration {numbers[k]}" if j == nj - 1 else None)
        err0 = float(np.max(np.abs(outs[0][j] - r[j])))
        errk = float(np.max(np.abs(outs[last][j] - r[j])))
        ax_r.set_title(f"{names[j]} error: max {err0:.3g} → {errk:.3g} {units[j]}", fontsize=9)
        ax_r.set_ylabel(f"error [{units[j]}]")
        ax_r.grid(True, alpha=0.3)
    axes[0][0].legend(fontsize=7, loc="upper right", ncol=2)
    axes[-1][1].legend(fontsize=7, loc="lower right", ncol=4, framealpha=0.6)
    axes[-1][0].set_xlabel("time [s]")
    axes[-1][1].set_xlabel("time [s]")
    fig.suptitle("Dynamic ILC: command, output and tracking error per joint", fontsize=12)
    fig.tight_layout()
    return _save(fig, path)
