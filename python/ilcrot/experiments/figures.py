"""The paper's figures, drawn from plain arrays so any run (simulated or real) can use them.

(Over 400 lines: one function a figure of the paper, Figs. 5-9, sharing the validation and
saving helpers and the table of captions; split, each would carry its own copy.)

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

import textwrap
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

__all__ = ["CAPTIONS", "caption", "tip_paths", "rms_per_iteration", "tool_in_volume", "fast_trajectory", "dynamic_joints"]

#: One sentence per figure file saying what to see in it; the report prints it under the
#: figure's title (:func:`ilcrot.experiments.report.write_report` looks it up by file name).
CAPTIONS: dict[str, str] = {
    "fig5_tip_paths.png": "Before the kinematic ILC the tip orbits by hundreds of µm as the needle rolls (dashed, "
                          "against the paper's ≈ 850 µm line); after it the same roll keeps the tip within a few tens "
                          "of µm (solid), panel (b) on the same scale and (c) zoomed.",
    "fig6_tool_in_volume.png": "The scanner sees only the cannula's upper wall (cyan): the fitted axis (dashed) runs "
                               "one radius below it, and the extracted tip (red ×) is the axis's end inside the "
                               "shadowed tool, so it sits deeper than the visible surface, near the true tip (green +).",
    "fig7_rms_per_iteration.png": "The RMS tip error falls by more than an order of magnitude within 4 iterations, "
                                  "as the paper's 850 → 25 µm (grey diamonds), and levels off at the measurement "
                                  "repeatability; the dotted line is the bar the report judges against.",
    "fig8_fast_trajectory.png": "On the fast trajectory the tip errors before the dynamic ILC (warm colours) drop by "
                                "one to two decades after it (cool colours), against the paper's ≈ 20 µm line.",
    "fig9_dynamic_ilc.png": "Each joint's tracking error shrinks over the iterations (darker to lighter, log axis) to "
                            "the paper's results, 0.1° for q1 and q2 and 1° for q4 (dashed), from its starting 2° "
                            "and 50° (dotted).",
    "scans_vs_error.png": "For the same number of volume scans the scan-efficient algorithm leaves a smaller true "
                          "table error than the paper's; lower-left is better.",
    "budget.png": "The longest bars are the error sources that limit the method: each bar is the residual that "
                  "source leaves alone (log axis), against the paper's ≈ 25 µm and ≈ 1° (dashed), with every source "
                  "on ('all') and none ('none') for scale.",
    "trials_outcomes.png": "Per arm, the share of eyes in each outcome and the success rate with its 95 % Wilson "
                           "interval, beside the paper's Table I (rotation 9/10, straight 5/10).",
    "trials_traces.png": "One eye through every arm: the tip force and the tissue's deformation over time, and the "
                         "tip's depth against the retina's outer boundary and the RPE.",
    "trials_tip_paths.png": "The tip path each arm executes: its lateral excursion and its axial wobble about the "
                            "commanded insertion, the learned roll's beside the unlearned one's.",
    "trials_success_map.png": "The success rate of each rotation arm over roll amplitude and frequency, with the "
                              "paper's roll (A = 100°, 0..200° at 1 Hz) outlined.",
    "trials_sensitivity.png": "How far each tissue parameter of the model moves each arm's success rate; short bars "
                              "mean the comparison does not hinge on that parameter.",
}


def caption(name: str | Path) -> str | None:
    """The one-sentence caption of the figure file ``name`` (by its file name), or None."""
    return CAPTIONS.get(Path(name).name)

_REPEAT_COLOURS = plt.get_cmap("tab10").colors  # type: ignore[attr-defined]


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


def _path3d(ax: Any, paths: list[np.ndarray], title: str, unit: str) -> None:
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
    paper_peak_um: float | None = 850.0,
    path: str | Path | None = None,
) -> Figure:
    """Tip path over the roll sweep before and after the kinematic ILC (paper Fig. 5 a-c).

    Parameters
    ----------
    before_um, after_um
        One ``(n, 3)`` path per repetition, tip minus its reference, in µm.
    roll_deg
        The roll angles of the ``n`` samples, used for the excursion-vs-roll panel.
    paper_peak_um
        The paper's peak excursion before learning (≈ 850 µm), a dashed line in panel (d);
        None: no line.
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
    if paper_peak_um is not None:
        ax_d.axhline(paper_peak_um, color="0.3", ls="-.", lw=1, label=f"paper: ≈ {paper_peak_um:g} µm before")
        ax_d.legend(fontsize=7, loc="lower left", bbox_to_anchor=(0.0, 1.08), frameon=False)
    ax_d.set_yscale("log")
    ax_d.set_xlabel("roll q4 [deg]" if roll_deg is not None else "sample")
    ax_d.set_ylabel("|tip − reference| [µm]")
    ax_d.set_title("(d) excursion: dashed before, solid after", fontsize=10)
    ax_d.grid(True, which="both", alpha=0.3)
    handles, labels = ax_a.get_legend_handles_labels()
    fig.suptitle(f"Tip path during the roll, {len(before)} repetitions", fontsize=12)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    fig.subplots_adjust(wspace=0.35)
    fig.legend(handles, labels, fontsize=7, loc="lower center", ncol=min(len(labels), 10), frameon=False)
    return _save(fig, path)


def rms_per_iteration(
    rms_um: ArrayLike,
    *,
    max_um: ArrayLike | None = None,
    noise_floor_um: float | None = None,
    paper: tuple[float, float] | None = (850.0, 25.0),
    threshold_um: float | None = 30.0,
    threshold_label: str | None = None,
    label: str = "ilcrot (simulation)",
    extra: Mapping[str, ArrayLike] | None = None,
    path: str | Path | None = None,
) -> Figure:
    """RMS tip error per kinematic-ILC iteration (paper Fig. 7); index 0 = before learning.

    ``paper`` = (start, result after 4 iterations) draws the paper's reported values (its
    representative trial, 850 → 25 µm); ``threshold_um`` is the bar the report judges against
    (default the paper's "below 30 µm within 4-5 iterations" over repeated runs), labelled
    ``threshold_label`` or by default as that; ``extra`` adds further labelled curves (e.g.
    other seeds, the learned-Jacobian variant). The legend sits below the axes, off the data.
    """
    r = _real("rms_um", rms_um)
    if r.ndim != 1 or r.size == 0:
        raise ValueError(f"rms_um: expected a non-empty 1-D array, got shape {r.shape}")
    fig, ax = plt.subplots(figsize=(7.0, 5.6))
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
        ax.plot([0, 4], list(paper), "D", color="0.35", ms=7,
                label=f"paper, one trial: {paper[0]:.0f} → {paper[1]:.0f} µm in 4 iterations")
    if threshold_um is not None:
        text = threshold_label or f"bar: {threshold_um:g} µm (paper: every run below it within 4-5 iterations)"
        ax.axhline(threshold_um, color="C3", ls=":", label=text)
    if noise_floor_um is not None:
        ax.axhline(noise_floor_um, color="0.5", ls="-.", label=f"measurement repeatability {noise_floor_um:.2g} µm")
    ax.set_yscale("log")
    ax.set_xlabel("kinematic ILC iteration")
    ax.set_ylabel("tip error over the grid [µm]")
    ax.set_xticks(it)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, frameon=False)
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
    """The tool in an OCT volume (paper Fig. 6): a B-scan through the tip marking the visible
    surface (the first echo), the fitted axis and the extracted tip, with a sentence saying
    why the tip lies deeper than the surface; and the point cloud with its fitted cylinder.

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
    fig = plt.figure(figsize=(13, 5.4))
    ax_b = fig.add_subplot(1, 2, 1)
    extent = (0.0, vol.shape[0] * vox[0], vol.shape[2] * vox[2], 0.0)
    im = ax_b.imshow(vol[:, j, :].T, cmap="gray", aspect="auto", extent=extent)
    fig.colorbar(im, ax=ax_b, label="intensity [dB]", pad=0.01)
    u = ax_dir / np.linalg.norm(ax_dir)
    along = (pts - tip) @ u
    length = float(-np.min(along)) if len(pts) else 1.0
    surface = _visible_surface(pts, j * vox[1], vox)
    if surface.size:  # drawn 3 voxels above the echo, so the echo itself stays visible
        ax_b.plot(surface[:, 0], surface[:, 1] - 3 * vox[2], color="c", lw=0.9, ls=":",
                  label="visible surface (first echo, line just above it)")
    shaft = np.stack([tip - length * u, tip])
    ax_b.plot(shaft[:, 0], shaft[:, 2], color="C1", ls="--", lw=1.4, label="fitted axis")
    ax_b.plot(tip[0], tip[2], "x", color="C3", ms=10, mew=2, label="extracted tip")
    if true_tip_um is not None:
        tt = np.asarray(true_tip_um, dtype=float)
        ax_b.plot(tt[0], tt[2], "+", color="C2", ms=12, mew=1.5, label="true tip")
    ax_b.set_xlim(extent[0], extent[1])
    ax_b.set_ylim(extent[2], extent[3])
    ax_b.set_xlabel("x [µm]")
    ax_b.set_ylabel("depth z [µm]")
    ax_b.set_title(f"B-scan through the tip (y = {j * vox[1]:.0f} µm)")
    ax_b.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=2, frameon=False)
    fig.text(0.01, 0.01, textwrap.fill(_why_deeper(surface, tip, radius_um), 150), fontsize=8, ha="left", va="bottom")

    ax3 = fig.add_subplot(1, 2, 2, projection="3d")
    rng = np.random.default_rng(0)
    show = pts if len(pts) <= 4000 else pts[rng.choice(len(pts), 4000, replace=False)]
    ax3.scatter(show[:, 0], show[:, 1], show[:, 2], s=1, color="C0", alpha=0.4, label="point cloud")
    # fitted cylinder: a wireframe from the shaft end of the cloud to the tip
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
    ax3.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.02), ncol=3, frameon=False)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    return _save(fig, path)


def _visible_surface(points_um: np.ndarray, y_um: float, voxel_um: np.ndarray) -> np.ndarray:
    """(x, z) of the shallowest tool point per x column within 1.5 voxels of the B-scan at
    ``y_um``: the surface the beam sees first, the cannula's upper wall."""
    near = points_um[np.abs(points_um[:, 1] - y_um) <= 1.5 * voxel_um[1]]
    if not len(near):
        return np.zeros((0, 2))
    cols = np.round(near[:, 0] / voxel_um[0]).astype(int)
    out = [(c * voxel_um[0], float(near[cols == c, 2].min())) for c in np.unique(cols)]
    return np.array(out, dtype=float)


def _why_deeper(surface: np.ndarray, tip: np.ndarray, radius_um: float) -> str:
    """The sentence under Fig. 6 saying why the extracted tip lies below the visible surface."""
    head = "Why they differ: the beam sees only the tool's upper wall, so the fitted axis lies one radius "
    head += f"({radius_um:.0f} µm) below the visible surface and the extracted tip is the axis's end, inside the tool"
    if surface.size:
        k = int(np.argmin(np.abs(surface[:, 0] - tip[0])))
        head += f": here {tip[2] - surface[k, 1]:.0f} µm deeper than the surface above it"
    return head + " (the bevel and the shadow below the wall hide the rest)."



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
    ax3.plot(a[:, 0], a[:, 1], a[:, 2], color="C3", lw=0.8, label="tip before the dynamic ILC")
    if after is not None:
        b = np.asarray(after[0], dtype=float)
        ax3.plot(b[:, 0], b[:, 1], b[:, 2], color="C0", lw=2.0, label="tip after the dynamic ILC")
    # the desired path last and dashed, so the run that follows it does not hide it
    ax3.plot(d[:, 0], d[:, 1], d[:, 2], color="k", lw=0.9, ls="--", label="desired tip (learned table)")
    ax3.set_xlabel("x [µm]", fontsize=8)
    ax3.set_ylabel("y [µm]", fontsize=8)
    ax3.set_zlabel("z [µm]", fontsize=8)
    ax3.tick_params(labelsize=7)
    ax3.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.02), ncol=2, frameon=False)
    ax3.set_title("Tip path, relative to the target tip")
    ax = fig.add_subplot(1, 2, 2)
    # Envelopes (the max over windows of 1/400 of the run), trajectory error solid and path
    # error dashed: drawn sample by sample, the noise fills the decades below and each pair
    # hides one of its curves behind the other.
    series = [(trajectory_error_um, "C3", "-", "trajectory error, before"), (path_error_um, "C1", "--", "path error, before")]
    if after is not None:
        series += [(after[1], "C0", "-", "trajectory error, after"), (after[2], "C9", "--", "path error, after")]
    for values, colour, style, name in series:
        tc, env = _envelope(t, np.asarray(values, dtype=float))
        ax.plot(tc, np.maximum(env, 1e-3), color=colour, ls=style, lw=1.1, label=name)  # 1 nm floor for the log axis
    if paper_um is not None:
        ax.axhline(paper_um, color="0.3", ls="--", lw=1, label=f"paper: ≈ {paper_um:g} µm")
    ax.set_yscale("log")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("tip error envelope [µm]")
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
    paper_before: Sequence[float | None] | None = (2.0, 2.0, None, 50.0),
    paper_after: Sequence[float | None] | None = (0.1, 0.1, None, 1.0),
    path: str | Path | None = None,
) -> Figure:
    """Per joint, the command, output and tracking error over the dynamic-ILC iterations
    (paper Fig. 9). ``reference`` is (n_joints, n); ``commands[k]`` and ``outputs[k]`` are the
    (n_joints, n) command and encoder output of the k-th iteration shown, already in the
    display ``units``; ``iterations`` numbers them in the legend (default 0, 1, 2, ...).

    The errors span decades (the paper: q1-q2 from ≈ 2° to < 0.1°, q4 from ≈ 50° to ≈ 1°), so
    the right column shows |error| on a log axis, with ``paper_before`` (dotted) and
    ``paper_after`` (dashed) per joint, in its unit (None: the paper gives none, e.g. q3 in mm).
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
    before = list(paper_before or [None] * nj) + [None] * nj
    after = list(paper_after or [None] * nj) + [None] * nj
    fig, axes = plt.subplots(nj, 2, figsize=(13, 2.3 * nj + 1.4), sharex=True, squeeze=False)
    cmap = plt.get_cmap("viridis")
    for j in range(nj):
        ax_l, ax_r = axes[j]
        ax_l.plot(t, r[j], color="k", lw=1.4, label="reference q*")
        ax_l.plot(t, outs[0][j], color="C3", lw=1, label=f"output, iteration {numbers[0]}")
        ax_l.plot(t, outs[last][j], color="C2", lw=1, ls="--", label=f"output, iteration {numbers[last]}")
        ax_l.plot(t, cmds[last][j], color="C0", lw=0.8, alpha=0.8, label=f"command, iteration {numbers[last]}")
        ax_l.set_ylabel(f"{names[j]} [{units[j]}]")
        ax_l.grid(True, alpha=0.3)
        _joint_errors(ax_r, t, [o[j] - r[j] for o in outs], numbers, cmap, j == nj - 1)
        for value, style, when in ((before[j], ":", "before"), (after[j], "--", "after")):
            if value is not None:
                ax_r.axhline(value, color="k", ls=style, lw=1, label=f"paper {when}: {value:g} {units[j]}")
        err0 = float(np.max(np.abs(outs[0][j] - r[j])))
        errk = float(np.max(np.abs(outs[last][j] - r[j])))
        ax_r.set_title(f"{names[j]} |error|: max {err0:.3g} → {errk:.3g} {units[j]}", fontsize=9)
        ax_r.set_ylabel(f"|error| envelope [{units[j]}]")
        marks = [h for h in ax_r.get_lines() if str(h.get_label()).startswith("paper")]
        if marks:  # beside the panel, off the data
            ax_r.legend(handles=marks, fontsize=6, loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False)
    handles, labels = axes[0][0].get_legend_handles_labels()
    its, it_labels = axes[-1][1].get_legend_handles_labels()
    keep = [(h, lb) for h, lb in zip(its, it_labels) if lb.startswith("iteration")]
    axes[-1][0].set_xlabel("time [s]")
    axes[-1][1].set_xlabel("time [s]")
    fig.suptitle("Dynamic ILC: command, output and tracking error per joint", fontsize=12)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    fig.legend(handles + [h for h, _ in keep], labels + [lb for _, lb in keep], fontsize=7, loc="lower center",
               ncol=min(len(labels) + len(keep), 8), frameon=False)
    return _save(fig, path)


def _envelope(t: np.ndarray, values: np.ndarray, windows: int = 400) -> tuple[np.ndarray, np.ndarray]:
    """(window centres, max of |values| in each window): ``windows`` windows over the run."""
    w = max(1, t.size // windows)
    n = (t.size // w) * w
    return t[:n].reshape(-1, w).mean(axis=1), np.abs(values[:n]).reshape(-1, w).max(axis=1)


def _joint_errors(ax: Any, t: np.ndarray, errors: list[np.ndarray], numbers: list[int], cmap: Any, labelled: bool) -> None:
    """|error| of one joint per iteration on a log axis, as its envelope (the max over windows
    of 1/400 of the run: sample noise would otherwise fill the decades below it); exact zeros
    are drawn at 1e-5 of the peak."""
    peak = max(float(np.max(np.abs(e))) for e in errors) or 1.0
    last = len(errors) - 1
    for k, e in enumerate(errors):
        centres, env = _envelope(t, e)
        ax.plot(centres, np.maximum(env, 1e-5 * peak), color=cmap(k / max(last, 1)), lw=1.0,
                label=f"iteration {numbers[k]}" if labelled else None)
    ax.set_yscale("log")
    ax.grid(True, which="both", alpha=0.3)
