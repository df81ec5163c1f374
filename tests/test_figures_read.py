"""Figures read at a glance: the paper's numbers marked, log axes where errors span decades,
before and after both shown, legends off the data, Fig. 6 explaining its marks, and one
sentence of caption per figure of the report."""

from __future__ import annotations

import numpy as np
from ilcrot.experiments import figures
from ilcrot.experiments.metrics import path_error, trajectory_error
from matplotlib.figure import Figure


def _labels(ax: object) -> list[str]:
    return [str(line.get_label()) for line in ax.get_lines()]  # type: ignore[attr-defined]


def _hlines(ax: object) -> list[float]:
    """y of every horizontal line (axhline) in ``ax``."""
    ys = []
    for line in ax.get_lines():  # type: ignore[attr-defined]
        y = np.asarray(line.get_ydata(), dtype=float)
        if y.size == 2 and y[0] == y[1] and list(line.get_xdata()) == [0, 1]:
            ys.append(float(y[0]))
    return ys


def _legend_off_axes(fig: Figure, ax: object) -> bool:
    fig.canvas.draw()
    legend = ax.get_legend()  # type: ignore[attr-defined]
    if legend is None:
        return True
    box, inner = legend.get_window_extent(), ax.get_window_extent()  # type: ignore[attr-defined]
    return not box.overlaps(inner)


def test_fig5_marks_the_papers_850_um_on_a_log_axis() -> None:
    roll = np.arange(0, 201, 10.0)
    th = np.radians(roll)
    before = [np.stack([400 * (np.cos(th) - 1), 400 * np.sin(th), 0 * th], 1)]
    after = [np.random.default_rng(0).normal(0, 5, (21, 3))]
    fig = figures.tip_paths(before, after, roll_deg=roll)
    ax_d = fig.axes[3]
    assert ax_d.get_yscale() == "log" and 850.0 in _hlines(ax_d)
    assert any("paper" in lb and "850" in lb for lb in _labels(ax_d))


def test_fig7_marks_the_paper_and_the_bar_with_the_legend_below_the_data() -> None:
    fig = figures.rms_per_iteration([640, 20, 9.6, 9.6, 8.1], max_um=[850, 40, 20, 20, 18], noise_floor_um=3.0)
    ax = fig.axes[0]
    labels = _labels(ax)
    assert ax.get_yscale() == "log"
    assert any("850 → 25 µm" in lb for lb in labels)  # the paper's trial
    bar = next(lb for lb in labels if lb.startswith("bar"))
    assert "30 µm" in bar and 30.0 in _hlines(ax)  # the line says the number it is drawn at
    assert _legend_off_axes(fig, ax)


def test_fig6_marks_surface_axis_and_tip_and_says_why_they_differ() -> None:
    rng = np.random.default_rng(0)
    vol = rng.normal(-20, 3, (32, 16, 64)).astype(np.float32)
    x = np.linspace(0, 200, 300)
    top = np.stack([x, np.full(300, 64.0), 150 - 0.5 * x], 1)  # the upper wall the beam sees
    axis = np.array([1.0, 0.0, -0.5]) / np.linalg.norm([1.0, 0.0, -0.5])
    tip = top[-1] + np.array([0.0, 0.0, 20.0])  # one radius below the wall
    fig = figures.tool_in_volume(vol, (8, 8, 4), top, tip, axis, 20.0, true_tip_um=tip)
    labels = _labels(fig.axes[0])
    for mark in ("visible surface", "fitted axis", "extracted tip", "true tip"):
        assert any(lb.startswith(mark) for lb in labels), labels
    note = " ".join(t.get_text() for t in fig.texts).replace("\n", " ")
    assert "Why they differ" in note and "20 µm deeper" in note and "one radius (20 µm)" in note, note
    assert not any(c.get_label() == "tool points" for c in fig.axes[0].collections)  # no dots over the echo


def test_fig8_shows_before_and_after_against_the_papers_20_um() -> None:
    t = np.arange(2000) / 1000
    d = np.stack([np.sin(t), np.cos(t), 0 * t], 1)
    a = np.roll(d, 30, axis=0)
    b = np.roll(d, 3, axis=0)
    fig = figures.fast_trajectory(t, d, a, trajectory_error(d, a), path_error(d, a),
                                  after=(b, trajectory_error(d, b), path_error(d, b)))
    ax = fig.axes[1]
    labels = _labels(ax)
    assert ax.get_yscale() == "log" and 20.0 in _hlines(ax)
    assert {"trajectory error, before", "trajectory error, after", "path error, before", "path error, after"} <= set(labels)
    assert _legend_off_axes(fig, ax)


def test_fig9_errors_on_log_axes_with_the_papers_targets() -> None:
    t = np.arange(1000) / 1000
    ref = np.stack([np.sin(t), np.cos(t), t, 100 * np.sin(t)])
    outs = [ref + 2.0 * np.sin(7 * t), ref + 0.01 * np.sin(7 * t), ref + 1e-5 * np.sin(7 * t)]
    fig = figures.dynamic_joints(t, ref, outs, outs, iterations=[0, 1, 6])
    right = fig.axes[1::2]
    assert all(ax.get_yscale() == "log" for ax in right)  # iterations 6-10 no longer sit on zero
    assert 0.1 in _hlines(right[0]) and 0.1 in _hlines(right[1]) and 1.0 in _hlines(right[3])
    assert 2.0 in _hlines(right[0]) and 50.0 in _hlines(right[3])
    assert _hlines(right[2]) == []  # q3 (mm): the paper gives no number
    iterations = [str(h.get_text()) for h in fig.legends[0].get_texts()]
    assert "iteration 0" in iterations and "iteration 6" in iterations


def test_every_figure_of_the_demo_has_a_one_sentence_caption() -> None:
    from ilcrot.experiments.demo import FIGURES

    names = [n for n, _ in FIGURES] + ["trials_outcomes.png", "trials_traces.png", "trials_tip_paths.png",
                                       "trials_success_map.png", "trials_sensitivity.png"]
    for name in names:
        text = figures.caption(name)
        assert text, name
        body = text.rstrip(".")
        assert text.endswith(".") and ". " not in body, (name, text)  # one sentence
    assert figures.caption("somewhere/fig7_rms_per_iteration.png") == figures.CAPTIONS["fig7_rms_per_iteration.png"]
    assert figures.caption("unknown.png") is None
