"""Seeded fault injection: each fault happens as planned, reproducibly and resumably."""

from __future__ import annotations

import json
import math
import re
from typing import Any

import numpy as np
import pytest

import ilcrot
from ilcrot.experiments.fault_scenarios import (
    DEFAULT_RUN_SCANS,
    SATURATION_Q1_RAD,
    SINGULAR_Q2_MIN_RAD,
    fault_scenario,
    fault_scenarios,
)
from ilcrot.sim.faults import FaultPlan, FaultySensor
from ilcrot.kinematic import KinematicILC, KinematicProblem
from ilcrot.oct import ToolNotFound, register
from ilcrot.sim.sensors import DirectSensor, ScanRejected, TipSensor

TRUTH = ilcrot.Robot.iriss(ilcrot.IrissErrors.default())
NOMINAL = ilcrot.Robot.iriss()
HOME = np.array(ilcrot.IRISS_HOME)


def poses(n: int, seed: int = 0) -> np.ndarray:
    """n joint vectors scattered around home (rolls over a turn, small yaw/pitch/insertion)."""
    rng = np.random.default_rng(seed)
    q = np.tile(HOME, (n, 1))
    q += rng.uniform([-0.05, -0.05, -1.0, -math.pi], [0.05, 0.05, 2.0, math.pi], (n, 4))
    return q


def exact(plan: FaultPlan, inner_seed: int = 0) -> FaultySensor:
    return FaultySensor(DirectSensor(TRUTH, noise_um=0.0, seed=inner_seed), plan)


def scan_all(sensor: FaultySensor, qs: np.ndarray) -> list[Any]:
    """Every scan's tip, or the exception type it raised."""
    out: list[Any] = []
    for q in qs:
        try:
            out.append(sensor.measure(q))
        except ValueError as exc:
            out.append(type(exc))
    return out


class Spy:
    """An inner sensor that remembers the joints it was asked to measure."""

    def __init__(self, reject: int | None = None) -> None:
        self.seen: list[np.ndarray] = []
        self.reject = reject

    def measure(self, q: Any) -> np.ndarray:
        self.seen.append(np.array(q, dtype=np.float64))
        if self.reject is not None and len(self.seen) == self.reject:
            raise ScanRejected("spy: rejected")
        return np.zeros(3)


def test_a_faulty_sensor_is_a_tip_sensor_and_passes_the_inner_stats_through() -> None:
    sensor = exact(FaultPlan())
    assert isinstance(sensor, TipSensor)
    sensor.measure(HOME)
    assert sensor.stats is sensor.inner.stats and sensor.stats.scans == 1
    assert not hasattr(FaultySensor(Spy()), "stats")


def test_an_empty_plan_leaves_every_scan_as_the_inner_sensor_measures_it() -> None:
    qs = poses(50)
    plain = DirectSensor(TRUTH, noise_um=3.0, seed=4)
    faulty = FaultySensor(DirectSensor(TRUTH, noise_um=3.0, seed=4), FaultPlan(seed=4))
    np.testing.assert_array_equal([faulty.measure(q) for q in qs], [plain.measure(q) for q in qs])
    assert faulty.injected == []


def test_outliers_hit_the_planned_fraction_with_magnitudes_in_the_planned_range() -> None:
    n, plan = 4000, FaultPlan(outlier_fraction=0.05, outlier_mm=(0.5, 2.0), seed=11)
    sensor, qs = exact(plan), poses(n)
    offsets = np.array([sensor.measure(q) for q in qs]) - TRUTH.tip(qs)
    norms = np.linalg.norm(offsets, axis=1)
    logged = {f["scan"]: f["magnitude"] for f in sensor.injected}
    assert {f["kind"] for f in sensor.injected} == {"outlier"}
    # binomial(4000, 0.05): 200 +/- 14; four standard deviations either side
    assert 145 <= len(logged) <= 255
    hit = np.array(sorted(logged))
    np.testing.assert_allclose(norms[hit], [logged[k] for k in hit], rtol=1e-9)
    assert np.all(np.delete(norms, hit) < 1e-12)
    assert 0.5 <= norms[hit].min() and norms[hit].max() <= 2.0
    assert abs(norms[hit].mean() - 1.25) < 0.1  # uniform on [0.5, 2]: mean 1.25, sd of mean 0.03
    directions = offsets[hit] / norms[hit, None]
    assert np.linalg.norm(directions.mean(axis=0)) < 0.25  # isotropic: mean direction ~ 0


def test_lost_scans_raise_tool_not_found_at_the_planned_rate() -> None:
    n, sensor = 2000, exact(FaultPlan(lost_fraction=0.05, seed=3))
    results = scan_all(sensor, poses(n))
    lost = [k for k, r in enumerate(results) if r is ToolNotFound]
    assert 60 <= len(lost) <= 140  # binomial(2000, 0.05): 100 +/- 10
    assert lost == [f["scan"] for f in sensor.injected if f["kind"] == "lost"]
    assert all(isinstance(r, np.ndarray) for k, r in enumerate(results) if k not in set(lost))
    assert issubclass(ToolNotFound, ValueError)


def test_the_burst_hits_exactly_the_planned_window() -> None:
    plan = FaultPlan(burst_start=37, burst_length=8, burst_noise_um=50.0, seed=2)
    sensor, qs = exact(plan), poses(120)
    offsets_um = (np.array([sensor.measure(q) for q in qs]) - TRUTH.tip(qs)) * 1e3
    noisy = np.flatnonzero(np.linalg.norm(offsets_um, axis=1) > 0)
    assert noisy.tolist() == list(range(37, 45))
    assert [f["scan"] for f in sensor.injected] == list(range(37, 45))
    assert 15.0 < offsets_um[37:45].std() < 100.0  # 50 um per axis, from 24 values


def test_the_registration_error_rotates_every_tip_by_exactly_the_planned_angle() -> None:
    pivot = (1.0, -2.0, 3.0)
    sensor = exact(FaultPlan(registration_deg=1.0, registration_pivot_mm=pivot, seed=5))
    qs = poses(30)
    measured, true = np.array([sensor.measure(q) for q in qs]), np.asarray(TRUTH.tip(qs))
    fit = register(true - pivot, measured - pivot)
    angle = math.degrees(math.acos(np.clip((np.trace(fit.rotation) - 1.0) / 2.0, -1.0, 1.0)))
    assert angle == pytest.approx(1.0, abs=1e-6)
    np.testing.assert_allclose(fit.translation, 0.0, atol=1e-9)
    np.testing.assert_allclose(fit.rotation, sensor.registration_rotation, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(sensor.registration_axis), 1.0)
    assert sensor.injected == []  # systematic, not a per-scan fault


def test_saturation_clamps_the_joint_before_the_inner_sensor_sees_it() -> None:
    spy = Spy()
    sensor = FaultySensor(spy, FaultPlan(saturation=(0, -0.01, 0.02)))
    qs = np.array([HOME + [dq1, 0.01, 0.5, 1.0] for dq1 in (-0.03, 0.0, 0.015, 0.05)])
    for q in qs:
        sensor.measure(q)
    seen = np.array(spy.seen)
    np.testing.assert_array_equal(seen[:, 0], [-0.01, 0.0, 0.015, 0.02])
    np.testing.assert_array_equal(seen[:, 1:], qs[:, 1:])
    np.testing.assert_array_equal(sensor.commands, qs)  # the log keeps what was commanded
    sat = [(f["scan"], f["joint"], f["magnitude"]) for f in sensor.injected]
    assert sat == [(0, 0, pytest.approx(0.02)), (3, 0, pytest.approx(0.03))]
    assert FaultPlan(saturation={0: (-0.01, 0.02)}) == FaultPlan(saturation=[(0, -0.01, 0.02)])


def test_the_commands_log_records_every_q_even_lost_and_rejected_scans() -> None:
    sensor = FaultySensor(Spy(reject=3), FaultPlan(lost_fraction=0.5, seed=1))
    qs = poses(20)
    results = scan_all(sensor, qs)
    assert any(r is ToolNotFound for r in results) and results[2] is ScanRejected
    np.testing.assert_array_equal(sensor.commands, qs)
    assert sensor.scans == 20


def test_same_seed_same_stream_and_the_stream_is_independent_of_the_inner_noise() -> None:
    plan = FaultPlan(outlier_fraction=0.2, lost_fraction=0.1, burst_start=5, seed=9)
    qs = poses(200)
    a, b = exact(plan, inner_seed=0), FaultySensor(DirectSensor(TRUTH, noise_um=3.0, seed=77), plan)
    ra, rb = scan_all(a, qs), scan_all(b, qs)
    assert a.injected == b.injected  # another inner noise stream, the same faults
    assert [r if isinstance(r, type) else None for r in ra] == [r if isinstance(r, type) else None for r in rb]
    c = exact(plan)
    rc = scan_all(c, qs)
    assert c.injected == a.injected
    for x, y in zip(ra, rc):
        if isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y)
    other = exact(FaultPlan(outlier_fraction=0.2, lost_fraction=0.1, burst_start=5, seed=10))
    scan_all(other, qs)
    assert other.injected != a.injected


def test_get_state_set_state_mid_stream_continues_identically_through_json() -> None:
    plan = FaultPlan(outlier_fraction=0.1, lost_fraction=0.1, burst_start=40, burst_length=20,
                     registration_deg=0.5, saturation=(1, 1.0, 1.06), seed=21)
    qs = poses(120)
    first = FaultySensor(DirectSensor(TRUTH, noise_um=3.0, seed=8), plan)
    scan_all(first, qs[:50])
    saved = json.loads(json.dumps(first.get_state(), allow_nan=False))
    resumed = FaultySensor(DirectSensor(TRUTH, noise_um=3.0, seed=8), plan)
    resumed.set_state(saved)
    ra, rb = scan_all(first, qs[50:]), scan_all(resumed, qs[50:])
    for x, y in zip(ra, rb):
        if isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y)
        else:
            assert x is y
    assert resumed.injected == first.injected and resumed.scans == first.scans == 120
    np.testing.assert_array_equal(resumed.commands, first.commands)
    assert resumed.stats.scans == first.stats.scans


def test_set_state_refuses_another_plans_or_another_sensors_state() -> None:
    state = exact(FaultPlan(seed=1)).get_state()
    with pytest.raises(ValueError, match="plan"):
        exact(FaultPlan(seed=2)).set_state(state)
    with pytest.raises(ValueError, match="FaultySensor.get_state"):
        exact(FaultPlan()).set_state(DirectSensor(TRUTH).get_state())
    with pytest.raises(ValueError, match="set_state"):
        FaultySensor(Spy(), FaultPlan(seed=1)).set_state(state)


@pytest.mark.parametrize(
    ("field", "value", "error"),
    [
        ("outlier_fraction", 1.5, ValueError),
        ("outlier_fraction", "0.05", TypeError),
        ("outlier_mm", (2.0, 0.5), ValueError),
        ("outlier_mm", (0.5,), ValueError),
        ("lost_fraction", -0.1, ValueError),
        ("lost_fraction", float("nan"), ValueError),
        ("burst_start", -1, ValueError),
        ("burst_start", 2.5, TypeError),
        ("burst_length", 0, ValueError),
        ("burst_noise_um", -5.0, ValueError),
        ("registration_deg", 181.0, ValueError),
        ("registration_pivot_mm", (0.0, 0.0), ValueError),
        ("saturation", (5, 0.0, 1.0), ValueError),
        ("saturation", (0, 1.0, -1.0), ValueError),
        ("saturation", [(0, 0.0, 1.0), (0, 0.0, 2.0)], ValueError),
        ("saturation", 3.0, TypeError),
        ("seed", True, TypeError),
        ("seed", -1, ValueError),
    ],
)
def test_a_bad_plan_field_raises_naming_the_field(field: str, value: Any, error: type) -> None:
    with pytest.raises(error, match=re.escape(field)):
        FaultPlan(**{field: value})


def test_the_plan_round_trips_through_its_dict() -> None:
    plan = FaultPlan(outlier_fraction=0.05, burst_start=3, saturation={2: (-1.0, 1.0)}, seed=4)
    assert FaultPlan(**json.loads(json.dumps(plan.as_dict()))) == plan


def test_every_scenario_is_a_seeded_plan_with_an_optional_home() -> None:
    names = set(fault_scenarios())
    assert names == {"outliers", "lost", "registration", "burst", "saturation", "singular",
                     "outliers_drift", "lost_burst", "long_burst", "far_home"}
    for name in names:
        plan, home = fault_scenario(name, 3)
        again = fault_scenario(name, 3)
        assert isinstance(plan, FaultPlan) and plan == again[0] and plan.seed == 3
        assert (home is None) == (again[1] is None) and (home is None or np.array_equal(home, again[1]))
    starts = {fault_scenario("burst", s)[0].burst_start for s in range(20)}
    assert len(starts) > 10 and all(0 <= s <= DEFAULT_RUN_SCANS - 8 for s in starts if s is not None)
    with pytest.raises(ValueError, match="name"):
        fault_scenario("gremlins")


def test_the_singular_home_is_1_to_3_degrees_from_the_yaw_singularity() -> None:
    homes = [fault_scenario("singular", seed)[1] for seed in range(20)]
    assert all(h is not None and math.radians(1.0) <= h[1] <= math.radians(3.0) for h in homes)
    assert all(h is not None and h[1] > SINGULAR_Q2_MIN_RAD for h in homes)

    def cond2(q: np.ndarray) -> float:  # yaw and pitch columns: both mm/rad
        return float(np.linalg.cond(np.asarray(NOMINAL.jacobian(q))[:, :2]))

    home = homes[0]
    assert home is not None
    assert cond2(home) == pytest.approx(1.0 / math.sin(home[1]), rel=1e-9)
    assert cond2(home) > 15 * cond2(HOME)


def test_the_saturation_bound_leaves_part_of_the_needed_yaw_correction_out_of_reach() -> None:
    sensor = DirectSensor(TRUTH, noise_um=3.0, seed=0)
    run = KinematicILC(KinematicProblem(NOMINAL, sensor, truth=TRUTH)).run(3)
    need = np.abs(run.q[-1, :, 1:, 0] - HOME[0])
    assert need.max() > 1.5 * SATURATION_Q1_RAD
    assert 0.3 < (need > SATURATION_Q1_RAD).mean() < 0.9
    plan, _ = fault_scenario("saturation", 0)
    assert plan.saturation == ((0, HOME[0] - SATURATION_Q1_RAD, HOME[0] + SATURATION_Q1_RAD),)


@pytest.mark.filterwarnings("ignore::ilcrot.kinematic.ConvergenceWarning")  # the faults break it
def test_a_kinematic_run_stopped_and_resumed_sees_the_fault_stream_an_uninterrupted_one_sees(tmp_path: Any) -> None:
    from ilcrot.kinematic import KinematicGrid
    from ilcrot._internal.state import StateStore

    plan = FaultPlan(outlier_fraction=0.05, burst_start=30, registration_deg=0.5, saturation=(0, -0.012, 0.012), seed=6)
    grid = KinematicGrid(depth_mm=(0.0, 1.0), roll_deg=(0.0, 45.0, 90.0, 135.0, 180.0))

    def run(k: int, store: StateStore | None, resume: bool = False) -> tuple[Any, FaultySensor]:
        sensor = FaultySensor(DirectSensor(TRUTH, noise_um=3.0, seed=1), plan)
        problem = KinematicProblem(NOMINAL, sensor, grid=grid, truth=TRUTH)
        return KinematicILC(problem).run(k, state=store, resume=resume), sensor

    def store(name: str) -> StateStore:
        return StateStore(tmp_path / name, kind="faults-test", config=plan.as_dict())

    full, full_sensor = run(4, None)
    run(2, store("s"))
    resumed, resumed_sensor = run(4, store("s"), resume=True)
    np.testing.assert_array_equal(resumed.rms_um, full.rms_um)
    np.testing.assert_array_equal(resumed.q, full.q)
    assert resumed.violations == full.violations
    assert resumed_sensor.injected == full_sensor.injected and len(full_sensor.injected) > 0
    np.testing.assert_array_equal(resumed_sensor.commands, full_sensor.commands)
    # reference (2 scans per depth), then 5 rounds, plus the safety envelope's re-scans
    assert len(full_sensor.commands) > 2 * 2 + 5 * 2 * 4
    assert resumed.decisions == full.decisions and resumed.decision_counts()["gated"] > 0
