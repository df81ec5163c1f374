"""The paper's figures are drawn from plain arrays and saved as PNG files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ilcrot.experiments import figures
from ilcrot.experiments.metrics import path_error, trajectory_error

PNG = b"\x89PNG\r\n\x1a\n"


def _pixels(path: Path) -> np.ndarray:
    from matplotlib.image import imread

    assert path.read_bytes()[:8] == PNG, path
    return np.asarray(imread(path))[..., :3]


def is_png(path: Path) -> bool:
    """A PNG of a readable figure (at least 600 x 400 px) with something drawn on it: more than
    3 % of its pixels not white and more than 3 colours (a blank or axes-only frame has fewer)."""
    img = _pixels(path)
    h, w = img.shape[:2]
    inked = (img < 0.95).any(axis=-1).mean()
    colours = len(np.unique((img * 15).round().reshape(-1, 3), axis=0))
    return w >= 600 and h >= 400 and inked > 0.03 and colours > 3


def test_every_figure_is_written_as_a_png(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    roll = np.arange(0, 201, 10.0)
    th = np.radians(roll)
    before = [np.stack([400 * (np.cos(th) - 1), 400 * np.sin(th), 0 * th], 1) for _ in range(5)]
    after = [rng.normal(0, 5, (21, 3)) for _ in range(5)]
    figures.tip_paths(before, after, roll_deg=roll, path=tmp_path / "a.png")
    figures.rms_per_iteration([600, 100, 20, 8], max_um=[850, 150, 30, 12], noise_floor_um=5, path=tmp_path / "b.png")
    vol = rng.normal(-20, 3, (32, 16, 64)).astype(np.float32)
    pts = np.stack([np.linspace(0, 200, 300), np.full(300, 64.0), np.linspace(150, 50, 300)], 1)
    axis = (pts[-1] - pts[0]) / np.linalg.norm(pts[-1] - pts[0])
    figures.tool_in_volume(vol, (8, 8, 4), pts, pts[-1], axis, 20.0, true_tip_um=pts[-1], path=tmp_path / "c.png")
    t = np.arange(2000) / 1000
    d = np.stack([np.sin(t), np.cos(t), 0 * t], 1)
    a = np.roll(d, 30, axis=0)
    figures.fast_trajectory(t, d, a, trajectory_error(d, a), path_error(d, a), path=tmp_path / "d.png")
    ref = np.stack([np.sin(t), np.cos(t), t, 100 * np.sin(t)])
    figures.dynamic_joints(t, ref, [ref, ref], [np.roll(ref, 20, 1), ref], path=tmp_path / "e.png")
    for k in "abcde":
        assert is_png(tmp_path / f"{k}.png"), k


def test_a_figure_draws_its_data() -> None:
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        a, b = Path(d) / "a.png", Path(d) / "b.png"
        figures.rms_per_iteration([600, 100, 20, 8], noise_floor_um=5, path=a)
        figures.rms_per_iteration([600, 300, 200, 150], noise_floor_um=5, path=b)
        pa, pb = _pixels(a), _pixels(b)
    # another curve, other pixels: the figure is drawn from the numbers, not a fixed frame
    assert pa.shape == pb.shape and (np.abs(pa - pb) > 0.1).any(axis=-1).mean() > 0.002


def test_figures_reject_misshapen_input() -> None:
    with pytest.raises(ValueError, match="before_um"):
        figures.tip_paths([np.zeros((3, 2))], [np.zeros((3, 3))])
    with pytest.raises(ValueError, match="rms_um"):
        figures.rms_per_iteration([])
    with pytest.raises(ValueError, match="dynamic_joints"):
        figures.dynamic_joints(np.arange(3), np.zeros((4, 3)), [np.zeros((4, 3))], [np.zeros((4, 2))])
