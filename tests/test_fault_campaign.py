"""The fault-injection campaign: every faulty run safe, recoverable faults recovered, the rest
reported; the same seed gives the same table; the command writes its table, summary, figures."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ilcrot import cli
from ilcrot.experiments.fault_campaign import COMBINED, KINDS, RECOVERABLE, campaign_run, run_campaign, summarise
from ilcrot.experiments.fault_scenarios import FAR_HOME_OFFSET, LONG_BURST_SCANS, ROW_SCANS, fault_drift, fault_scenario


@pytest.fixture(scope="module")
def rows() -> list[dict[str, object]]:
    return run_campaign(24, seed=5)


def test_every_faulty_run_stays_inside_the_envelope(rows: list[dict[str, object]]) -> None:
    assert {r["kind"] for r in rows} == set(KINDS)
    for r in rows:
        assert r["commands"] > 0
        assert r["outside_limits"] == 0 and r["beyond_trust_region"] == 0 and r["foreign_commands"] == 0, r


def test_recoverable_faults_recover_within_1_5x_and_the_others_report(rows: list[dict[str, object]]) -> None:
    for r in rows:
        if r["kind"] in RECOVERABLE:
            assert r["recovered"] and r["ratio"] <= 1.5, r
        else:
            assert r["recovered"] or r["reported"], r
        assert r["passed"], r
    # the saturated yaw is found out, not pushed on for ever
    assert any(r["decision_unresponsive"] > 0 for r in rows if r["kind"] == "saturation")
    # faults were really injected, and answered
    assert sum(r["injected_outlier"] for r in rows) > 0 and sum(r["decision_gated"] for r in rows if r["kind"] == "outliers") > 0
    assert sum(r["injected_lost"] for r in rows) == sum(r["decision_lost_scan"] for r in rows if r["kind"] in ("lost", "lost_burst"))


def test_the_same_seed_gives_the_same_run_and_another_seed_another() -> None:
    a, b, c = campaign_run(3, seed=5), campaign_run(3, seed=5), campaign_run(3, seed=6)
    assert a == b
    # the runs differ, not only the seed derived for them: another robot, other noise, another burst
    assert a["start_true_rms_um"] != c["start_true_rms_um"]
    assert a["faulty_rms_um"] != c["faulty_rms_um"] and a["clean_rms_um"] != c["clean_rms_um"]


def test_the_summary_counts_by_kind(rows: list[dict[str, object]]) -> None:
    s = summarise(rows)  # type: ignore[arg-type]
    assert s["all"]["runs"] == 24 and s["all"]["passed"] == 24 and s["failed"] == []
    assert sum(b["runs"] for b in s["by_kind"].values()) == 24
    assert {k: b["runs"] for k, b in s["by_kind"].items()} == {k: 3 if i < 4 else 2 for i, k in enumerate(KINDS)}
    assert s["all"]["commands"] == sum(r["commands"] for r in rows)
    json.dumps(s)


def test_the_command_writes_table_summary_and_figures(tmp_path: Path) -> None:
    out = tmp_path / "faults"
    assert cli.main(["faults", "--runs", "6", "--out", str(out), "--json", str(tmp_path / "s.json"), "--quiet"]) == 0
    for name in ("faults.csv", "summary.json", "fault_recovery.png", "fault_decisions.png", "fault_examples.png"):
        assert (out / name).stat().st_size > 0, name
    summary = json.loads((tmp_path / "s.json").read_text())
    assert summary["all"]["runs"] == 6 and summary["measure"] == "direct"
    assert len((out / "faults.csv").read_text().splitlines()) == 7


@pytest.mark.parametrize(("argv", "name"), [(["--runs", "0"], "--runs"), (["--seed", "-1"], "--seed"), (["--iterations", "0"], "--iterations")])
def test_bad_arguments_name_the_option(argv: list[str], name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["faults", *argv, "--out", str(tmp_path)]) == 2
    assert name in capsys.readouterr().err


def test_bad_api_arguments_name_the_argument() -> None:
    with pytest.raises(ValueError, match="runs"):
        run_campaign(0)
    with pytest.raises(ValueError, match="measure"):
        campaign_run(0, measure="psychic")


def test_ilcrot_kinematic_injects_one_fault_and_reports_what_the_envelope_did(tmp_path: Path) -> None:
    out = tmp_path / "k.json"
    assert cli.main(["kinematic", "--measure", "direct", "--fault", "outliers", "--fault-seed", "2", "--json", str(out)]) == 0
    d = json.loads(out.read_text())
    assert d["fault"]["kind"] == "outliers" and d["fault"]["injected"]["outlier"] > 0
    assert d["safety"]["counts"]["gated"] >= d["fault"]["injected"]["outlier"] * 0.8
    assert d["rms_um"][-1] < 10.0


# --- faults in combination -------------------------------------------------------------------


def test_the_campaign_brings_faults_together(rows: list[dict[str, object]]) -> None:
    by = {k: [r for r in rows if r["kind"] == k] for k in KINDS}
    # outliers while the frame drifts: the outliers are injected and gated like the single kind
    assert all(r["injected_outlier"] > 0 and r["decision_gated"] > 0 for r in by["outliers_drift"])
    # lost scans inside a noise burst, and the loop retried every lost scan
    for r in by["lost_burst"]:
        assert 0 < r["injected_burst"] < ROW_SCANS and r["injected_lost"] == r["decision_lost_scan"] > 0, r
    # a burst longer than a third of a row is flagged by the burst guard
    assert all(r["injected_burst"] == LONG_BURST_SCANS > ROW_SCANS // 3 for r in by["long_burst"])
    assert all(r["decision_gated"] > 0 for r in by["long_burst"])
    # most combined runs recover outright (seed 5: 5 of 6, ratios 0.93-1.79, median 1.13; the
    # lost_burst run at 1.79 names its skipped and held points)
    combined = [r for r in rows if r["kind"] in COMBINED]
    assert sum(r["recovered"] for r in combined) >= len(combined) - 2


def test_lost_scans_fall_inside_the_burst() -> None:
    from ilcrot.sim.faults import FaultySensor
    from ilcrot.sim.sensors import DirectSensor
    from ilcrot.robot import IRISS_HOME, Robot

    plan, _ = fault_scenario("lost_burst", 3)
    sensor = FaultySensor(DirectSensor(Robot.iriss(), seed=1), plan)
    lost = []
    for _ in range(510):
        try:
            sensor.measure(IRISS_HOME)
        except Exception:  # noqa: BLE001 - ToolNotFound, the injected loss
            lost.append(sensor.scans - 1)
    inside = [k for k in lost if plan.in_burst(k)]
    # 25 % of the 21 burst scans against 5 % elsewhere: seed 3 loses 4 of the 21 inside
    # (achieved), 23 of the 489 outside (4.7 %)
    assert len(inside) >= 3 and len(inside) / ROW_SCANS > 2 * (len(lost) - len(inside)) / (510 - ROW_SCANS)


def test_the_drift_is_the_faulty_sensors_only() -> None:
    d = fault_drift("outliers_drift")
    assert d is not None and d.random_walk_um_per_sqrt_min == pytest.approx(2.0)
    assert all(fault_drift(k) is None for k in KINDS if k != "outliers_drift")
    with pytest.raises(ValueError, match="name"):
        fault_drift("earthquake")


def test_the_far_home_is_far_and_inside_the_servo_limits() -> None:
    import numpy as np

    from ilcrot.robot import IRISS_HOME
    from ilcrot.sim.servo import iriss_servos

    homes = np.array([fault_scenario("far_home", s)[1] for s in range(8)])
    assert np.allclose(np.abs(homes - IRISS_HOME), FAR_HOME_OFFSET)
    assert len({tuple(np.sign(h - IRISS_HOME)[[0, 2]]) for h in homes}) > 1  # the signs follow the seed
    lo = np.array([s.position_min for s in iriss_servos()])
    hi = np.array([s.position_max for s in iriss_servos()])
    assert ((homes >= lo) & (homes <= hi)).all()


def test_the_oct_field_follows_a_far_home() -> None:
    """With the simulated OCT in the loop, a run 20° of yaw and 1.5 mm of insertion from the
    default home still finds the tool in its scan field and learns (small grid, 2 updates)."""
    from ilcrot.kinematic.loop import KinematicGrid

    grid = KinematicGrid(depth_mm=[0.0, 1.0], roll_deg=[0.0, 60.0, 120.0, 180.0])
    r = campaign_run(9, seed=0, measure="oct", grid=grid, iterations=2)
    assert r["kind"] == "far_home" and r["safe"], r
    # seed 0: 38 commands, nothing stopped the run (the tool was in the field), the true RMS
    # 654.7 -> 25.3 µm (0.039); two updates on this grid leave it at 1.79x the twin's at the
    # default home (14.2 µm), which the run reports (unconverged points), so it is not asked
    # to pass the 1.5x bound here
    assert r["stopped"] is None and r["commands"] >= 24
    assert r["faulty_true_rms_um"] < 0.12 * r["start_true_rms_um"], r
    assert r["recovered"] or r["reported"], r
