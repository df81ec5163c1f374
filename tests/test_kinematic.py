"""The kinematic ILC: the paper's update, its convergence check, the loop and the command."""

from __future__ import annotations

import json
import subprocess
import sys
import warnings

import numpy as np
import pytest

import ilcrot
from ilcrot import _core
from ilcrot.kinematic import (
    ConvergenceError,
    ConvergenceWarning,
    KinematicAlgorithm,
    KinematicGrid,
    KinematicILC,
    KinematicProblem,
    SafetyWarning,
)
from ilcrot.kinematic.safety import SafetyEnvelope
from ilcrot.sim.sensors import DirectSensor

TRUTH = ilcrot.Robot.iriss(ilcrot.IrissErrors.default())
NOMINAL = ilcrot.Robot.iriss()
#: no joint limits and no trust region: for the test robots that are not IRISS
UNLIMITED = SafetyEnvelope(joint_min=(-np.inf,) * 4, joint_max=(np.inf,) * 4, max_step=(1e3,) * 3, max_tip_step_mm=1e3)


def problem(seed: int = 0, noise_um: float = 3.0, nominal: ilcrot.Robot = NOMINAL, truth: ilcrot.Robot = TRUTH, **kw: object) -> KinematicProblem:
    return KinematicProblem(nominal, DirectSensor(truth, noise_um=noise_um, seed=seed), truth=truth, **kw)  # type: ignore[arg-type]


def cartesian_robot(tool_offset_mm: float = 0.4) -> ilcrot.Robot:
    """Three prismatic joints then a roll: the tip is linear in q1..q3 at every roll."""
    half = np.pi / 2
    tool = np.eye(4)
    tool[0, 3] = tool_offset_mm  # an eccentric tip: it orbits when q4 rolls
    links = [
        {"type": "P", "theta": 0.0, "alpha": -half},
        {"type": "P", "theta": -half, "alpha": half},
        {"type": "P", "theta": 0.0, "alpha": 0.0, "d": 5.0},
        {"type": "R"},
    ]
    return ilcrot.Robot.from_dh(links, tool=tool)


def test_one_update_with_the_exact_jacobian_and_unit_gain_removes_a_linear_error() -> None:
    plant = cartesian_robot()
    p = KinematicProblem(plant, DirectSensor(plant, noise_um=0.0), home=np.array([1.0, 2.0, 3.0, 0.0]), truth=plant)
    for jac in ("analytic", "central"):
        run = KinematicILC(p, KinematicAlgorithm(jacobian=jac, max_inner_iterations=1), UNLIMITED).run(1)
        assert run.max_um[0] > 700  # the 0.4 mm eccentric tip orbits by 0.8 mm
        assert run.max_um[1] < 1e-6, f"{jac}: {run.max_um[1]} um left after one exact update"


def test_the_inner_loop_makes_the_nominal_model_predict_the_commanded_correction() -> None:
    q = KinematicGrid().joints()[:, 1:].reshape(-1, 4)
    e = np.random.default_rng(3).normal(0, 0.4, (len(q), 3))
    up = _core.kinematic_update(NOMINAL._chain, q, e, 0.7)
    np.testing.assert_allclose(NOMINAL.tip(up.q) - NOMINAL.tip(q), 0.7 * e, atol=1e-8)
    assert up.converged.all() and (up.damping == 0).all()
    assert np.isfinite(up.condition).all() and (up.condition >= 1).all()
    assert "KinematicUpdate(points=100" in repr(up)


def test_the_update_reads_fortran_ordered_joints_as_the_same_joints() -> None:
    # A Fortran-ordered array is contiguous too; its raw buffer is column-major.
    q = KinematicGrid().joints()[:, 1:].reshape(-1, 4)[:7]
    e = np.random.default_rng(4).normal(0, 0.4, (len(q), 3))
    c = _core.kinematic_update(NOMINAL._chain, q, e, 0.7)
    f = _core.kinematic_update(NOMINAL._chain, np.asfortranarray(q), np.asfortranarray(e), 0.7)
    np.testing.assert_array_equal(f.q, c.q)


def test_the_paper_result_on_the_default_robot_for_several_seeds() -> None:
    for seed in range(3):
        run = KinematicILC(problem(seed)).run(4)
        assert 700 < run.max_um[0] < 1000, "about 850 um peak at the start"
        assert run.iterations_to(25.0) is not None and run.iterations_to(25.0) <= 4
        assert run.rms_um[3] <= 10.0, "the goal beyond the paper: the noise floor in 3"
        assert not run.convergence_violated


def test_run_keeps_every_iteration() -> None:
    run = KinematicILC(problem()).run(3)
    nd, nr = run.grid.shape
    assert run.q.shape == (4, nd, nr, 4) and run.tips_mm.shape == (4, nd, nr, 3)
    assert run.errors_mm.shape == (4, nd, nr, 3) and len(run.rms_um) == len(run.max_um) == 4
    assert run.contraction.shape == (3, nd, nr)
    np.testing.assert_array_equal(run.q[0], run.grid.joints())
    # the reference roll is never moved, the others are
    np.testing.assert_array_equal(run.q[-1][:, 0], run.q[0][:, 0])
    assert np.abs(run.q[-1][:, 1:, :3] - run.q[0][:, 1:, :3]).max() > 1e-3
    np.testing.assert_array_equal(run.q[-1][..., 3], run.q[0][..., 3])
    js = run.to_json()
    assert js["rms_um"][0] > js["rms_um"][-1] and len(js["q_final"]) == nd


def test_a_gain_that_breaks_the_convergence_condition_is_reported() -> None:
    with pytest.warns(ConvergenceWarning) as record:
        run = KinematicILC(problem(), KinematicAlgorithm(learning_gain=2.5)).run(2)
    assert any("learning_gain=2.5" in str(w.message) and "nominal" in str(w.message) for w in record)
    assert run.convergence_violated and run.violations
    # the error grew after the first update (|1 - 2.5| = 1.5): the envelope halved the gain
    assert run.rms_um[1] > run.rms_um[0]
    assert run.learning_gain == [2.5, 1.25]
    assert run.decision_counts()["gain_halved"] == 1
    with pytest.raises(ConvergenceError, match="learning_gain"):
        KinematicILC(problem(), KinematicAlgorithm(learning_gain=2.5, on_violation="raise")).run(2)


def test_a_gain_the_nominal_model_accepts_but_the_plant_does_not_is_caught_from_the_data() -> None:
    # The nominal model thinks the reach is 7 mm (true 20): alpha = 1 on it overshoots ~3x.
    # (The learned Jacobian would fix the model and the stochastic gains slow the last steps:
    # both off, so that the envelope alone has to catch it.)
    bad = ilcrot.Robot.iriss(tip_distance_mm=7.0)
    with pytest.warns(ConvergenceWarning) as record:
        run = KinematicILC(problem(nominal=bad), KinematicAlgorithm().without("learned_jacobian", "stochastic_gains")).run(4)
    assert any("the error grew" in str(w.message) for w in record)
    assert not any("nominal model" in str(w.message) for w in record)
    assert run.convergence_violated
    # the envelope: scans ~3x off the predicted motion are held (not applied) for a round, the
    # growth halves the gain, and with it the contraction estimated from the data is < 1
    counts = run.decision_counts()
    assert counts["held"] > 0 and counts["gain_halved"] == 1 and not run.stopped
    assert run.learning_gain[1:] == [0.5, 0.5, 0.5]
    assert 0.3 < np.nanmax(run.contraction[2]) < 0.7
    assert run.rms_um[-1] < 0.5 * run.rms_um[0]


def test_a_convergent_gain_raises_no_warning() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error", ConvergenceWarning)
        run = KinematicILC(problem(), KinematicAlgorithm(learning_gain=0.5)).run(2)
    assert run.rms_um[2] < 0.3 * run.rms_um[0]
    assert np.nanmax(run.contraction) < 0.6


def test_the_learned_jacobian_rescues_a_30_percent_wrong_model() -> None:
    wrong = ilcrot.Robot.iriss(tip_distance_mm=14.0)
    plain = KinematicILC(problem(nominal=wrong), KinematicAlgorithm(learn_jacobian=False)).run(4)
    learned = KinematicILC(problem(nominal=wrong), KinematicAlgorithm(learn_jacobian=True)).run(4)
    assert plain.iterations_to(25.0) in (4, 5, None)
    assert learned.iterations_to(25.0) == 2
    # its contraction estimate sees the model error
    assert 0.3 < np.nanmax(plain.contraction[1]) < 0.6


def test_scan_averaging_lowers_the_noise_floor() -> None:
    one = KinematicILC(problem(noise_um=6.0), KinematicAlgorithm(noise_um=6.0)).run(3)
    four = KinematicILC(problem(noise_um=6.0), KinematicAlgorithm(scan_averages=4, noise_um=6.0)).run(3)
    assert four.rms_um[-1] < 0.65 * one.rms_um[-1]


def test_analytic_and_central_jacobians_learn_the_same() -> None:
    a = KinematicILC(problem(), KinematicAlgorithm(jacobian="analytic")).run(2)
    c = KinematicILC(problem(), KinematicAlgorithm(jacobian="central")).run(2)
    np.testing.assert_allclose(a.q, c.q, atol=1e-9)


def test_same_seed_same_bits() -> None:
    a = KinematicILC(problem(seed=7)).run(2)
    b = KinematicILC(problem(seed=7)).run(2)
    np.testing.assert_array_equal(a.q, b.q)
    assert a.rms_um == b.rms_um


def test_a_sensor_that_never_finds_the_tool_stops_the_run_with_its_message() -> None:
    class Broken:
        def __init__(self) -> None:
            self.calls = 0

        def measure(self, q: object) -> np.ndarray:
            self.calls += 1
            raise ilcrot.sim.sensors.ScanRejected("no tool in view")

    sensor = Broken()
    with pytest.warns(SafetyWarning, match="no tool in view"):
        run = KinematicILC(KinematicProblem(NOMINAL, sensor)).run(1)
    assert run.stopped and "no grid point could be measured" in (run.stop_reason or "")
    assert run.iterations == 0 and run.q.shape[0] == 1, "nothing was updated"
    # every reference was tried max_attempts x 2 times, then nothing else was commanded
    assert sensor.calls == len(KinematicGrid().depth_mm) * SafetyEnvelope().max_attempts * 2
    assert run.to_json()["rms_um"] == [None]


def test_a_sensor_that_breaks_its_contract_raises_naming_the_sensor() -> None:
    class Wrong:
        def measure(self, q: object) -> np.ndarray:
            return np.zeros(2)

    with pytest.raises(ValueError, match="^sensor"):
        KinematicILC(KinematicProblem(NOMINAL, Wrong())).run(1)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"learning_gain": 0.0}, "learning_gain"),
        ({"learning_gain": float("nan")}, "learning_gain"),
        ({"jacobian": "forward"}, "jacobian"),
        ({"step": -1.0}, "step"),
        ({"damping": -1.0}, "damping"),
        ({"condition_limit": 0.5}, "condition_limit"),
        ({"inner_tolerance_mm": 0.0}, "inner_tolerance_mm"),
        ({"max_inner_iterations": 0}, "max_inner_iterations"),
        ({"scan_averages": 0}, "scan_averages"),
        ({"on_violation": "ignore"}, "on_violation"),
        ({"noise_um": 0.0}, "noise_um"),
    ],
)
def test_bad_algorithm_settings_name_the_argument(kwargs: dict[str, object], name: str) -> None:
    with pytest.raises(ValueError, match=f"^{name}"):
        KinematicAlgorithm(**kwargs)  # type: ignore[arg-type]


def test_bad_problems_and_grids_name_the_argument() -> None:
    with pytest.raises(ValueError, match="^roll_deg"):
        KinematicGrid(roll_deg=(0.0, 10.0, 10.0))
    with pytest.raises(ValueError, match="^roll_deg"):
        KinematicGrid(roll_deg=(0.0,))
    with pytest.raises(ValueError, match="^depth_mm"):
        KinematicGrid(depth_mm=())
    with pytest.raises(TypeError, match="^sensor"):
        KinematicProblem(NOMINAL, object())  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="^robot"):
        KinematicProblem("iriss", DirectSensor(TRUTH))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="^home"):
        KinematicProblem(NOMINAL, DirectSensor(TRUTH), home=np.zeros(3))
    with pytest.raises(ValueError, match="^iterations"):
        KinematicILC(problem()).run(-1)
    with pytest.raises(ValueError, match="^error_mm"):
        _core.kinematic_update(NOMINAL._chain, np.zeros((2, 4)), np.zeros((3, 3)), 1.0)
    with pytest.raises(ValueError, match="^q"):
        _core.kinematic_update(NOMINAL._chain, np.zeros((2, 3)), np.zeros((2, 3)), 1.0)


def test_run_k_is_start_then_k_plus_one_steps_then_result_bit_for_bit() -> None:
    for algorithm in (KinematicAlgorithm(), KinematicAlgorithm.paper()):
        whole = KinematicILC(problem(seed=4), algorithm).run(3)
        ws = KinematicILC(problem(seed=4), algorithm).start()
        for _ in range(4):
            assert ws.step()
        stepped = ws.result()
        for name in ("q", "tips_mm", "errors_mm", "reference_mm", "contraction", "condition", "damping", "tip_step_mm"):
            np.testing.assert_array_equal(getattr(stepped, name), getattr(whole, name), err_msg=name)
        assert stepped.to_json(timing=False) == whole.to_json(timing=False)


def test_a_workspace_reports_every_round_as_it_goes() -> None:
    ws = KinematicILC(problem(seed=2)).start()
    with pytest.raises(ValueError, match="^result"):
        ws.result()
    ws.step()
    first = ws.result()
    assert first.iterations == 0 and first.rms_um[0] > 400 and ws.rounds == 1
    ws.step()
    assert ws.result().iterations == 1 and ws.result().rms_um[1] < 0.2 * first.rms_um[0]


def test_run_without_a_count_stops_by_the_algorithms_own_rule() -> None:
    paper = KinematicILC(problem(seed=1), KinematicAlgorithm.paper()).run()
    assert paper.iterations == 4, "the paper's own stop: 4 updates"
    # ilcrot's: once six rounds were at the noise floor (here from round 1 on), at most 7 updates
    ours = KinematicILC(problem(seed=1)).run()
    assert ours.iterations == 6 and ours.rms_um[1] < 30.0
    early = KinematicILC(problem(seed=1), KinematicAlgorithm(floor_rounds=2)).run()
    assert early.iterations == 2 and early.rms_um[-1] < 15.0
    capped = KinematicILC(problem(seed=1), KinematicAlgorithm(floor_rounds=None, max_updates=3)).run()
    assert capped.iterations == 3


def test_every_point_is_approached_from_one_side_when_the_sensor_can_move() -> None:
    sensor = DirectSensor(TRUTH, noise_um=3.0, seed=0)
    run = KinematicILC(KinematicProblem(NOMINAL, sensor, truth=TRUTH)).run(1)
    assert run.moves == run.scans == sensor.stats.scans, "one approach before every scan"
    assert sensor.stats.moves == 2 * run.scans  # the approach, then the move to the point
    alone = KinematicILC(KinematicProblem(NOMINAL, DirectSensor(TRUTH, noise_um=3.0, seed=0), truth=TRUTH),
                         KinematicAlgorithm(reapproach=False, scan_averages=2)).run(1)
    assert alone.moves < alone.scans


def test_a_sensor_without_move_runs_the_default_algorithm_all_the_same() -> None:
    class MeasureOnly:
        def __init__(self) -> None:
            self.inner = DirectSensor(TRUTH, noise_um=3.0, seed=3)

        def measure(self, q: object) -> np.ndarray:
            return self.inner.measure(q)  # type: ignore[arg-type]

    run = KinematicILC(KinematicProblem(NOMINAL, MeasureOnly(), truth=TRUTH)).run(3)
    assert run.moves == 0 and run.rms_um[-1] < 10.0


def test_the_algorithms_means_switch_off_one_by_one() -> None:
    from ilcrot.kinematic import MEANS

    ours = KinematicAlgorithm()
    assert set(ours.means()) == set(MEANS)
    assert KinematicAlgorithm.paper().means() == ()
    for mean in MEANS:
        assert mean not in ours.without(mean).means()
    with pytest.raises(ValueError, match="^means"):
        ours.without("magic")
    paper = KinematicAlgorithm.paper()
    assert (paper.learning_gain, paper.jacobian, paper.scan_averages, paper.max_updates) == (1.0, "central", 1, 4)


def test_the_noise_is_estimated_from_the_first_round() -> None:
    for noise in (2.0, 8.0):
        run = KinematicILC(problem(seed=5, noise_um=noise)).run(0)
        assert run.noise_um == pytest.approx(noise, rel=0.25)  # within 10 % achieved
    given = KinematicILC(problem(seed=5), KinematicAlgorithm(noise_um=4.0)).run(0)
    assert given.noise_um == 4.0


def test_the_run_summary_is_results_json_s_run() -> None:
    run = KinematicILC(problem(seed=1)).run(2)
    summary = run.summary()
    assert set(summary) == {"rms_um", "max_um", "true_rms_um", "scans"}
    assert len(summary["true_rms_um"]) == 3 and summary["scans"] == run.scans > 300


def test_grid_from_ranges_is_the_paper_grid() -> None:
    g = KinematicGrid.from_ranges()
    assert g == KinematicGrid() and g.shape == (5, 21)
    assert KinematicGrid.from_ranges(1.0, 0.25, 180.0, 20.0).shape == (5, 10)


def test_command_writes_the_design_json(tmp_path) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "k.json"
    r = subprocess.run(
        [sys.executable, "-m", "ilcrot", "kinematic", "--measure", "direct", "--seed", "2", "--iterations", "3", "--json", str(out)],
        capture_output=True, text=True, check=True,
    )
    data = json.loads(out.read_text())
    assert len(data["rms_um"]) == len(data["max_um"]) == 4
    assert data["rms_um"][0] > 400 and data["rms_um"][-1] < 25
    assert "iteration 3" in r.stderr
    bad = subprocess.run([sys.executable, "-m", "ilcrot", "kinematic", "--iterations", "-1"], capture_output=True, text=True)
    assert bad.returncode == 2 and "--iterations" in bad.stderr
