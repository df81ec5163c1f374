"""``ilcrot sweep``: the table and the figure, bad arguments, and the same table on a Dask cluster."""

from __future__ import annotations

import functools
import subprocess
import sys
from pathlib import Path

import pytest

from ilcrot.cli import main
from ilcrot.experiments.scenario import scenario_from_dict
from ilcrot.experiments.sweep import read_table, run_sweep, table_text
from ilcrot.experiments.sweep_task import draw, draw_scenario

# A draw in ~0.05 s: 2 depths x 4 rolls, 2 kinematic iterations; a 2 s trajectory, 2 dynamic
# iterations with 300 taps.
SMALL = {
    "kinematic": {"iterations": 2, "grid": {"depth_mm": [0.0, 1.0], "roll_deg": [0.0, 60.0, 120.0, 180.0]}},
    "trajectory": {"duration_s": 2.0, "roll_amplitude_deg": 90.0, "roll_center_deg": 90.0, "depth_end_mm": 1.0,
                   "fade_s": 0.5, "rest_s": 0.3},
    "dynamic": {"iterations": 2, "algorithm": {"taps": 300, "n_freq": 257, "identification": {"duration_s": 0.6, "repeats": 1}}},
}
SMALL_TOML = """
[kinematic]
iterations = 2
[kinematic.grid]
depth_mm = [0.0, 1.0]
roll_deg = [0.0, 60.0, 120.0, 180.0]
[trajectory]
duration_s = 2.0
roll_amplitude_deg = 90.0
roll_center_deg = 90.0
depth_end_mm = 1.0
fade_s = 0.5
rest_s = 0.3
[dynamic]
iterations = 2
[dynamic.algorithm]
taps = 300
n_freq = 257
[dynamic.algorithm.identification]
duration_s = 0.6
repeats = 1
"""


@pytest.fixture
def config(tmp_path: Path) -> Path:
    p = tmp_path / "small.toml"
    p.write_text(SMALL_TOML)
    return p


def test_the_toml_and_the_dict_are_the_same_scenario(config: Path) -> None:
    from ilcrot.experiments.scenario import load_scenario

    assert load_scenario(config) == scenario_from_dict(SMALL)


def test_the_cli_writes_the_table_and_the_figure(tmp_path: Path, config: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    code = main(["sweep", "--draws", "6", "--seed0", "3", "--config", str(config), "--workers", "2", "--out", str(out),
                 "--json", "-"])
    assert code == 0
    rows = read_table(out / "sweep.csv")
    assert [int(r["seed"]) for r in rows] == [3, 4, 5, 6, 7, 8]
    for r in rows:
        assert float(r["kin_start_rms_um"]) > float(r["kin_final_rms_um"])
        assert float(r["dyn_q4_start"]) > float(r["dyn_q4_final"])
        assert int(r["kin_iterations_to_25um"]) >= -1 and r["dyn_feasible"] in ("True", "False")
    png = (out / "sweep_summary.png").read_bytes()
    assert png.startswith(b"\x89PNG") and len(png) > 20_000
    captured = capsys.readouterr()
    assert '"draws": 6' in captured.out
    assert "6 draws" in captured.err and "final RMS median" in captured.err


def test_a_draw_is_deterministic_and_draws_differ() -> None:
    a, b, c = draw(11, base=SMALL), draw(11, base=SMALL), draw(12, base=SMALL)
    assert table_text([a]) == table_text([b])
    assert a["kin_start_rms_um"] != c["kin_start_rms_um"] and a["noise_seed"] != c["noise_seed"]


def test_the_servo_draw_stays_within_the_spread() -> None:
    base = scenario_from_dict(SMALL)
    for seed in range(20):
        sc = draw_scenario(SMALL, seed, servo_spread=0.2)
        for p, p0 in zip(sc.servo.params(), base.servo.params()):
            assert 0.8 * p0.delay_s <= p.delay_s <= 1.2 * p0.delay_s
            assert 0.8 * p0.natural_freq_hz <= p.natural_freq_hz <= 1.2 * p0.natural_freq_hz
        assert sc.robot.random_errors_seed == seed
    fixed = draw_scenario(SMALL, 5, servo_spread=0.0)
    assert fixed.servo == base.servo


@pytest.mark.parametrize(
    ("argv", "named"),
    [
        (["--draws", "0"], "--draws"),
        (["--seed0", "-1"], "--seed0"),
        (["--workers", "0"], "--workers"),
        (["--servo-spread", "1.5"], "--servo-spread"),
        (["--kinematic-iterations", "-2"], "--kinematic-iterations"),
        (["--measure", "laser"], "--measure"),
        (["--draws", "many"], "--draws"),
    ],
)
def test_bad_arguments_exit_2_naming_the_argument(tmp_path: Path, argv: list[str], named: str) -> None:
    res = subprocess.run([sys.executable, "-m", "ilcrot", "sweep", "--out", str(tmp_path / "o"), *argv],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    assert named in res.stderr
    assert not (tmp_path / "o" / "sweep.csv").exists()


def test_a_bad_config_exits_2_naming_the_key(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[kinematic]\niteration = 3\n")
    res = subprocess.run([sys.executable, "-m", "ilcrot", "sweep", "--config", str(bad), "--out", str(tmp_path / "o")],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and "kinematic.iteration" in res.stderr


@pytest.mark.parametrize("kwargs", [{"servo_spread": 1.0}, {"servo_spread": -0.1}])
def test_bad_servo_spread(kwargs: dict[str, float]) -> None:
    with pytest.raises(ValueError, match="servo_spread"):
        draw_scenario(SMALL, 0, **kwargs)


def test_bad_measure() -> None:
    with pytest.raises(ValueError, match="measure"):
        draw(0, base=SMALL, measure="laser")


def test_200_draws_on_a_local_cluster_give_the_same_table_as_the_local_run() -> None:
    distributed = pytest.importorskip("distributed")
    task = functools.partial(draw, base=SMALL, measure="direct", servo_spread=0.1)
    seeds = list(range(200))
    local = run_sweep(task, seeds, workers=2, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        remote = run_sweep(task, seeds, scheduler=cluster.scheduler_address, progress=False)
    assert len(local) == 200
    assert table_text(remote) == table_text(local)


def test_the_cli_on_a_scheduler_writes_the_same_table_as_locally(tmp_path: Path, config: Path) -> None:
    distributed = pytest.importorskip("distributed")
    common = ["sweep", "--draws", "4", "--config", str(config), "--quiet"]
    assert main([*common, "--workers", "1", "--out", str(tmp_path / "local")]) == 0
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        assert main([*common, "--scheduler", cluster.scheduler_address, "--out", str(tmp_path / "dask")]) == 0
    assert (tmp_path / "dask" / "sweep.csv").read_text() == (tmp_path / "local" / "sweep.csv").read_text()
    assert (tmp_path / "dask" / "sweep_summary.png").exists()


def test_workers_and_scheduler_together_are_an_error(tmp_path: Path) -> None:
    res = subprocess.run([sys.executable, "-m", "ilcrot", "sweep", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1",
                          "--out", str(tmp_path / "o")], capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and "--workers" in res.stderr


def test_the_summary_reads_a_table_file_as_well_as_the_rows(tmp_path: Path) -> None:
    from ilcrot.experiments.sweep import write_table
    from ilcrot.experiments.sweep_summary import summary_figure, sweep_summary

    rows = run_sweep(functools.partial(draw, base=SMALL), [0, 1, 2], workers=1, progress=False)
    back = read_table(write_table(rows, tmp_path / "t.csv"))
    assert sweep_summary(back) == sweep_summary(rows)
    summary_figure(back, tmp_path / "s.png")
    assert (tmp_path / "s.png").stat().st_size > 20_000


def test_the_summary_names_a_missing_column() -> None:
    from ilcrot.experiments.sweep_summary import summary_figure, sweep_summary

    with pytest.raises(ValueError, match="kin_start_peak_um"):
        sweep_summary([{"seed": 0}])
    with pytest.raises(ValueError, match="at least one row"):
        summary_figure([])
