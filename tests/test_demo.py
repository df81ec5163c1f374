"""The demo runs the whole pipeline, the paper's algorithm beside ilcrot's, and writes what the
report quotes (a reduced scenario: a small grid, short trajectory, few eyes)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from ilcrot.experiments.demo import FIGURES, run_demo
from ilcrot.experiments.report import _fmt
from ilcrot.experiments.scenario import ideal_scenario, scenario_from_dict

SMALL = {
    "kinematic": {"iterations": 2, "repeats": 2, "grid": {"depth_mm": [0.0, 1.0], "roll_deg": [0.0, 60.0, 120.0, 180.0]}},
    "trajectory": {"duration_s": 3.0, "roll_amplitude_deg": 90.0, "roll_center_deg": 90.0, "depth_end_mm": 1.0, "fade_s": 0.5},
    "dynamic": {"iterations": 2, "algorithm": {"taps": 400, "identification": {"duration_s": 0.6, "repeats": 1}},
                "paper_algorithm": {"taps": 400, "identification": {"duration_s": 0.6, "repeats": 1}}},
    "budget": {"grid": {"depth_mm": [0.0, 1.0], "roll_deg": [0.0, 90.0, 180.0]}, "workers": 1},
    "trials": {"eyes": 12, "map_eyes": 0, "sensitivity_eyes": 0},
}


@pytest.fixture(scope="module")
def demo(tmp_path_factory: pytest.TempPathFactory):  # noqa: ANN201
    out = tmp_path_factory.mktemp("demo")
    return run_demo(scenario_from_dict(SMALL), out, progress=None)


def test_the_demo_writes_the_papers_figures_the_budget_the_trials_two_reports_and_results(demo) -> None:  # noqa: ANN001
    names = {p.name for p in demo.files}
    assert {"report.md", "report.html", "results.json"} <= names
    assert {name for name, _ in FIGURES} <= names
    assert any(n.startswith("trials") and n.endswith(".png") for n in names)
    assert all(p.stat().st_size > 0 for p in demo.files)


def test_results_json_follows_the_documented_layout(demo) -> None:  # noqa: ANN001
    results = json.loads((demo.out_dir / "results.json").read_text())
    assert results["scenario"]["name"] == "paper"
    for alg in ("paper_algorithm", "ilcrot"):
        run = results["kinematic"][alg]
        assert {"rms_um", "max_um", "true_rms_um", "scans"} <= set(run) and isinstance(run["scans"], int)
        assert len(run["rms_um"]) == 3  # iterations = 2: before, after 1, after 2
        assert [j["name"] for j in results["dynamic"][alg]["joints"]] == ["q1", "q2", "q3", "q4"]
        assert len(results["dynamic"][alg]["joints"][3]["max_error"]) == 3
    sources = {r["source"] for r in results["budget"]}
    assert {"all", "none", "joint_repeatability", "servo_start_jitter"} <= sources
    assert all({"kinematic_um", "dynamic_q4_deg"} <= set(r) for r in results["budget"])
    assert {a["name"] for a in results["trials"]["arms"]} == {"straight", "rotation", "rotation_no_dynamic_ilc", "rotation_no_ilc"}
    assert 0.0 <= results["trials"]["fisher_p"] <= 1.0


def test_the_report_quotes_every_number_of_results_json(demo) -> None:  # noqa: ANN001
    results = json.loads((demo.out_dir / "results.json").read_text())
    report = (demo.out_dir / "report.md").read_text()
    for row in results["comparisons"]:
        line = next(ln for ln in report.splitlines() if ln.startswith(f"| {row['quantity']} |"))
        assert f"{_fmt(row['ours'])} {row['unit']}" in line, row["quantity"]
        if row["paper_algorithm"] is not None:
            assert f"{_fmt(row['paper_algorithm'])} {row['unit']}" in line, row["quantity"]


# (kinematic, dynamic q4) bounds on final / first error: 3x what the small scenario achieves,
# kinematic true RMS 694 -> 22.2 µm (paper, 0.032) and 20.3 µm (ilcrot, 0.029); q4's largest
# error 63.6 -> 6.65 (paper, 0.105) and 2.96 (ilcrot, 0.047)
DROPS = {"paper_algorithm": (0.096, 0.31), "ilcrot": (0.088, 0.14)}


def test_learning_reduces_both_errors_for_both_algorithms_on_the_small_scenario(demo) -> None:  # noqa: ANN001
    for alg, (kin_drop, q4_drop) in DROPS.items():
        kin, dyn = demo.results["kinematic"][alg], demo.results["dynamic"][alg]
        assert kin["true_rms_um"][-1] < kin_drop * kin["true_rms_um"][0], alg
        q4 = next(j for j in dyn["joints"] if j["name"] == "q4")
        assert q4["max_error"][-1] < q4_drop * q4["max_error"][0], alg
    reg = demo.results["registration"]
    # The registration maps the OCT to the *nominal* robot, so it absorbs the robot's own error
    # at home (hundreds of µm, ~1°): it need not come closer to the true transform, only fit
    # its points and stay within the loop's convergence (achieved: 11.7 µm, 1.7°).
    assert reg["residual_um"] < 30 and reg["rotation_error_deg"]["after"] < 5.0


def test_same_scenario_same_numbers(demo, tmp_path: Path) -> None:  # noqa: ANN001
    again = run_demo(scenario_from_dict(SMALL), tmp_path, progress=None, budget=False, trials=False)
    for key in ("kinematic", "dynamic", "registration", "fast_trajectory"):
        a, b = json.loads(json.dumps(demo.results[key])), json.loads(json.dumps(again.results[key]))
        for alg in ("paper_algorithm", "ilcrot"):
            for d in (a, b):
                if isinstance(d.get(alg), dict):
                    d[alg].pop("elapsed_s", None)
        assert a == b, key


def test_the_ideal_scenario_has_every_source_off() -> None:
    sc = ideal_scenario()
    assert sc.name == "ideal" and set(sc.sources_off) == set(sc.sources())
    eff = sc.effective()
    assert eff.rig.transmission.repeatability == (0.0, 0.0, 0.0, 0.0)
    assert all(p.start_jitter_samples == 0.0 and p.friction == 0.0 for p in eff.servo.params())


def test_demo_command_rejects_a_bad_scenario(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[kinematic]\nrepeat = 3\n")
    res = subprocess.run([sys.executable, "-m", "ilcrot", "demo", "--config", str(bad), "--out", str(tmp_path / "o")],
                         capture_output=True, text=True)
    assert res.returncode == 2 and "kinematic.repeat: unknown key" in res.stderr
