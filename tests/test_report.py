"""Reports quote the same numbers as results.json, and the HTML stands alone."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pytest

from ilcrot.experiments.report import Comparison, write_json, write_report


def test_comparison_verdicts() -> None:
    assert Comparison("rms", "~25 µm", 20.0, "µm", target=25.0).met is True
    assert Comparison("rms", "~25 µm", 30.0, "µm", target=25.0).met is False
    assert Comparison("rate", "90 %", 95.0, "%", target=90.0, lower_is_better=False).met is True
    assert Comparison("start", "850 µm", 840.0, "µm").met is None
    assert Comparison("rms", "~25 µm", float("nan"), "µm", target=25.0).met is False


def test_report_markdown_and_self_contained_html(tmp_path: Path) -> None:
    fig, ax = plt.subplots()
    ax.plot([0, 1], [1, 0])
    png = tmp_path / "fig.png"
    fig.savefig(png)
    plt.close(fig)
    rows = [Comparison("RMS after 4 iterations", "~25 µm", 7.5, "µm", target=25.0, paper_algorithm=21.0),
            Comparison("wall time", "—", 12.0, "s")]
    table = "| a | b |\n|---|---|\n| 1 | 2 |"
    md, page = write_report(
        tmp_path / "out", title="ilcrot demo", comparisons=rows,
        sections=[("Notes", "Some prose.\n- a point\n- another\n\n" + table)], figures=[("Fig. 7", png)],
    )
    text = md.read_text()
    assert "| RMS after 4 iterations | ~25 µm | 21 µm | 7.5 µm | ≤ 25 µm | met |" in text
    assert "| wall time | — | — | 12 s |  |  |" in text  # no algorithm behind it: a dash
    assert "](../fig.png)" in text
    body = page.read_text()
    assert "data:image/png;base64," in body and "<li>a point</li>" in body and 'src="fig.png"' not in body
    assert "<th>a</th><th>b</th></tr><tr><td>1</td><td>2</td>" in body  # a markdown table in a section


def test_results_json_round_trips_numpy_values_and_refuses_nan(tmp_path: Path) -> None:
    path = write_json(tmp_path / "results.json", {"rms_um": np.array([850.0, 20.0]), "n": np.int64(3)})
    assert json.loads(path.read_text()) == {"rms_um": [850.0, 20.0], "n": 3}
    with pytest.raises(ValueError):
        write_json(tmp_path / "bad.json", {"x": float("nan")})
    assert json.loads(path.read_text())["rms_um"] == [850.0, 20.0]  # a failed write leaves the old file


def test_report_shows_figures_in_the_papers_order_each_with_its_caption(tmp_path: Path) -> None:
    from ilcrot.experiments.figures import CAPTIONS

    fig, ax = plt.subplots()
    ax.plot([0, 1], [1, 0])
    names = ["budget.png", "fig7_rms_per_iteration.png", "fig5_tip_paths.png", "fig6_tool_in_volume.png", "own.png"]
    for n in names:
        fig.savefig(tmp_path / n)
    plt.close(fig)
    entries = [(f"title of {n}", tmp_path / n) for n in names[:-1]] + [("mine", tmp_path / "own.png", "My own sentence.")]
    md, page = write_report(tmp_path / "out", title="t", comparisons=[], figures=entries)
    text = md.read_text()
    order = [text.index(f"### title of {n}") for n in ("fig5_tip_paths.png", "fig6_tool_in_volume.png",
                                                       "fig7_rms_per_iteration.png", "budget.png")]
    assert order == sorted(order) and text.index("### mine") > order[-1]  # 5, 6, 7, then the rest as given
    assert f"*{CAPTIONS['fig7_rms_per_iteration.png']}*" in text and "*My own sentence.*" in text
    body = page.read_text()
    assert body.index('id="fig5_tip_paths"') < body.index('id="fig6_tool_in_volume"') < body.index('id="fig7_rms_per_iteration"')
    assert body.count('<p class="caption">') == 5
