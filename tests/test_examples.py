"""The examples run as written, each on a reduced case where it has one, and print or write what
their docstrings promise; the hardware template's ``--dry-run`` drives the template's own code
on the simulation."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _run(args: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, *args], check=True, capture_output=True, text=True, cwd=cwd)


@pytest.mark.parametrize("name", ["fig6_tool_in_volume.py", "fig9_dynamic_ilc.py"])
def test_figure_example_runs_and_writes_its_figure(name: str, tmp_path: Path) -> None:
    out = tmp_path / "fig.png"
    _run([str(EXAMPLES / name), str(out)], tmp_path)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000


def test_fig7_prints_a_falling_rms_and_draws_it(tmp_path: Path) -> None:
    res = _run([str(EXAMPLES / "fig7_kinematic_convergence.py"), str(tmp_path / "f.png")], tmp_path)
    assert (tmp_path / "f.png").stat().st_size > 10_000
    rms = [float(v) for v in re.search(r"RMS per iteration \(µm\): \[(.*)\]", res.stdout)[1].split(",")]  # type: ignore[index]
    # achieved: 641.2 -> 11.6 µm (0.018)
    assert len(rms) == 5 and rms[-1] < 0.054 * rms[0], rms


def test_full_pipeline_example_runs_the_demo_on_a_reduced_scenario(tmp_path: Path) -> None:
    from ilcrot.experiments.scenario import scenario_from_dict, scenario_toml
    from test_demo import SMALL

    toml = tmp_path / "small.toml"
    toml.write_text(scenario_toml(scenario_from_dict(SMALL)), encoding="utf-8")
    res = _run([str(EXAMPLES / "fig5_fig8_full_pipeline.py"), str(tmp_path / "demo"), str(toml)], tmp_path)
    for fig in ("fig5_tip_paths.png", "fig8_fast_trajectory.png"):
        assert str(tmp_path / "demo" / fig) in res.stdout and (tmp_path / "demo" / fig).stat().st_size > 10_000


def test_paper_vs_ilcrot_example_shows_ilcrot_below_the_paper_algorithm(tmp_path: Path) -> None:
    res = _run([str(EXAMPLES / "kinematic_paper_vs_ilcrot.py"), "--quick"], tmp_path)
    rows = [ln for ln in res.stdout.splitlines() if ln.strip().startswith("default")]
    assert len(rows) == 1, res.stdout
    # ilcrot's true table error over the paper algorithm's: achieved 4.3 / 21.0 µm = 0.21
    ratio = float(rows[0].split("|")[-1].split()[0])
    assert 0.07 < ratio < 0.63, rows


def test_hardware_template_dry_run_drives_the_template(tmp_path: Path) -> None:
    res = _run([str(EXAMPLES / "hardware_template.py"), "--dry-run"], tmp_path)
    assert "dynamic max error per iteration" in res.stdout
    rms = [float(v) for v in re.search(r"kinematic RMS per iteration \(µm\): \[(.*)\]", res.stdout)[1].split(",")]  # type: ignore[index]
    # achieved: 642.1 -> 12.5 µm (0.019) with the simulated OCT in the loop
    assert len(rms) == 5 and rms[-1] < 0.058 * rms[0], rms
    assert (tmp_path / "learned_command.npy").stat().st_size > 0


def test_the_lab_sensor_of_the_template_moves_without_a_scan() -> None:
    import importlib.util

    from ilcrot.hardware import can_move

    spec = importlib.util.spec_from_file_location("hardware_template", EXAMPLES / "hardware_template.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    moved: list[list[float]] = []

    class Lab(mod.LabOctSensor):  # type: ignore[misc, name-defined]
        def move_and_settle(self, q):
            moved.append(list(q))

    sensor = Lab(None, None, voxel_um=(8.0, 8.0, 4.0))
    assert can_move(sensor)
    sensor.move([0.0, 0.5, 1.0, 0.0])
    assert moved == [[0.0, 0.5, 1.0, 0.0]]


def test_every_example_compiles() -> None:
    for path in sorted(EXAMPLES.glob("*.py")):
        compile(path.read_text(encoding="utf-8"), str(path), "exec")
