"""The safety envelope's decisions between two rounds of the kinematic ILC, each on a hand-made
history: when the gain is halved and when the run stops, which points are frozen as
unresponsive, which are named unconverged, and what the next round is predicted to see."""

from __future__ import annotations

import math
import warnings
from types import SimpleNamespace

import numpy as np
import pytest
from ilcrot.kinematic.checkpoints import RunHistory
from ilcrot.kinematic.envelope import ConvergenceError, EnvelopeSteps, SafetyWarning
from ilcrot.kinematic.safety import SafetyEnvelope

NOISE_MM = 0.01


class _Steps(EnvelopeSteps):
    """The envelope's steps on a grid of ``nd`` depths by ``nr`` rolls (the first the reference)."""

    def __init__(self, nd: int = 2, nr: int = 6, *, on_violation: str = "warn", scan_averages: int = 1,
                 safety: SafetyEnvelope | None = None) -> None:
        self.problem = SimpleNamespace(grid=SimpleNamespace(shape=(nd, nr)))
        self.algorithm = SimpleNamespace(on_violation=on_violation, scan_averages=scan_averages)
        self.safety = SafetyEnvelope() if safety is None else safety


def _history(m: int) -> RunHistory:
    h = RunHistory()
    h.unresponsive = np.zeros(m, dtype=np.int64)
    h.frozen = np.zeros(m, dtype=bool)
    h.retract = np.zeros(m, dtype=bool)
    h.cum_pred = np.zeros((m, 3))
    h.cum_meas = np.zeros((m, 3))
    return h


def test_a_corrected_point_is_named_by_its_depth_and_roll_index() -> None:
    s = _Steps(nd=3, nr=5)  # four corrected points a depth
    assert [s._where(f) for f in (0, 3, 4, 7, 9, 11)] == [(0, 1), (0, 4), (1, 1), (1, 4), (2, 2), (2, 4)]


def _diverge(s: _Steps, h: RunHistory, now: list[float], before: list[float], k: int = 3) -> list[str]:
    violations: list[str] = []
    s._check_divergence(h, k, np.array(now), np.array(before), NOISE_MM, violations)
    return violations


def test_an_rms_error_rising_past_the_ratio_halves_the_gain_even_near_the_noise() -> None:
    # before: 9 sigma everywhere (no point counts as above the noise); now 10.5 and 11.5 sigma
    s, h = _Steps(), _history(10)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert _diverge(s, h, [0.105] * 10, [0.09] * 10) == []  # x1.17 < divergence_ratio 1.2
    assert h.gain == 1.0 and h.halvings == 0 and h.decisions == []
    assert _diverge(s, h, [0.115] * 10, [0.09] * 10) == []  # x1.28
    assert h.gain == 0.5 and h.halvings == 1
    (d,) = h.decisions
    assert (d.iteration, d.action, d.depth_index, d.roll_index) == (3, "gain_halved", None, None)
    assert d.detail == "the RMS error grew from 90.00 to 115.00 um: learning gain halved to 0.5"
    # an RMS below 10 sigma is the noise, however much it grew
    h2 = _history(10)
    _diverge(s, h2, [0.095] * 10, [0.05] * 10)
    assert h2.halvings == 0


def test_the_divergence_check_compares_only_points_measured_in_both_rounds() -> None:
    s, h = _Steps(), _history(10)
    # one point grew tenfold, nine stayed at 9 sigma: the RMS rises x1.9 (no spread: one point)
    now, before = [0.9] + [0.09] * 8 + [math.nan], [0.09] * 9 + [0.09]
    _diverge(s, h, now, before)
    assert h.halvings == 1
    h2 = _history(10)
    _diverge(s, h2, [math.nan] * 10, before)
    assert h2.halvings == 0 and h2.decisions == []


def test_an_error_growing_at_more_than_a_fifth_of_the_points_above_the_noise_is_a_violation() -> None:
    s, h = _Steps(), _history(10)
    before = [0.2] * 10  # 20 sigma
    with pytest.warns(UserWarning):
        v = _diverge(s, h, [0.22] * 3 + [0.2] * 7, before)  # 3 of 10 grew by 10 %
    assert v == [("iteration 3: the error grew at 3 of 10 grid points with errors above the noise; "
                  "learning_gain=1 is too large for this plant")]
    assert h.halvings == 1
    h2 = _history(10)
    assert _diverge(s, h2, [0.22] * 2 + [0.2] * 8, before) == []  # 2 of 10: not more than a fifth
    assert _diverge(s, h2, [0.2 * 1.04] * 10, before) == []  # within 5 %
    assert h2.halvings == 0
    # points at or below 10 sigma before do not count, however they grew
    assert _diverge(s, _history(4), [0.3, 0.3, 0.2, 0.2], [0.1, 0.1, 0.2, 0.2]) == []


def test_a_violation_raises_when_asked_to() -> None:
    s, h = _Steps(on_violation="raise"), _history(10)
    with pytest.raises(ConvergenceError, match=r"^iteration 3: the error grew at 10 of 10 grid points"):
        _diverge(s, h, [0.4] * 10, [0.2] * 10)
    v: list[str] = []
    with pytest.raises(ConvergenceError, match="^not recorded$"):
        s._violation("not recorded", v, record=False)
    assert v == []


def test_the_gain_is_halved_max_halvings_times_then_the_run_stops() -> None:
    s, h = _Steps(safety=SafetyEnvelope(max_halvings=1)), _history(10)
    _diverge(s, h, [0.115] * 10, [0.09] * 10, k=1)
    assert (h.gain, h.halvings, h.stop_reason) == (0.5, 1, None)
    with pytest.warns(SafetyWarning) as caught:
        _diverge(s, h, [0.115] * 10, [0.09] * 10, k=2)
    assert (h.gain, h.halvings) == (0.5, 1)
    reason = ("iteration 2: the RMS error grew from 90.00 to 115.00 um after 1 halvings of the learning gain "
              "(now 0.5); stopped with the joints of the last round")
    assert h.stop_reason == reason
    last = h.decisions[-1]
    assert (last.iteration, last.action, last.depth_index, last.roll_index, last.detail) == (2, "stopped", None, None, reason)
    assert str(caught[0].message) == f"kinematic ILC stopped: {reason}"


def test_the_envelope_warns_from_where_its_check_was_called() -> None:
    s, h = _Steps(safety=SafetyEnvelope(max_halvings=0)), _history(10)
    with pytest.warns(UserWarning) as caught:
        s._check_divergence(h, 1, np.full(10, 0.4), np.full(10, 0.2), NOISE_MM, [])
    assert [w.category.__name__ for w in caught] == ["ConvergenceWarning", "SafetyWarning"]
    assert [(w.filename, w.lineno) for w in caught] == [(__file__, caught[0].lineno)] * 2
    assert caught[0].lineno == test_the_envelope_warns_from_where_its_check_was_called.__code__.co_firstlineno + 3


def _halvings(now: float, before: float) -> int:
    """Halvings after one check of a single point (its RMS is its error, exactly)."""
    h = _history(1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        _diverge(_Steps(), h, [now], [before])
    return h.halvings


def test_the_rms_must_rise_past_the_ratio_and_past_ten_sigma_strictly() -> None:
    assert _halvings(1.2 * 0.09, 0.09) == 0  # exactly divergence_ratio times
    assert _halvings(1.2 * 0.09 * (1 + 1e-12), 0.09) == 1
    assert _halvings(10.0 * NOISE_MM, 0.05) == 0  # exactly 10 sigma
    assert _halvings(10.5 * NOISE_MM, 0.05) == 1


def test_growth_counts_strictly_beyond_five_percent_at_points_strictly_above_ten_sigma() -> None:
    s = _Steps()
    before = [0.2] * 10
    h = _history(10)
    assert _diverge(s, h, [1.05 * 0.2] * 3 + [0.2] * 7, before) == [] and h.halvings == 0
    # 10.5 sigma before counts as above the noise (growth x1.095: no RMS divergence)
    with pytest.warns(UserWarning):
        assert len(_diverge(s, h, [0.115] * 10, [0.105] * 10)) == 1
    # a single point above the noise that grew is a fifth and more of one
    h1 = _history(10)
    with pytest.warns(UserWarning):
        assert len(_diverge(s, h1, [0.22] + [0.05] * 9, [0.2] + [0.05] * 9)) == 1
    assert h1.halvings == 1


def test_each_divergence_halves_the_gain_again_until_max_halvings() -> None:
    s, h = _Steps(safety=SafetyEnvelope(max_halvings=2)), _history(1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for k in (1, 2, 3):
            _diverge(s, h, [0.5], [0.2], k=k)
    assert (h.halvings, h.gain) == (2, 0.25)
    assert [d.action for d in h.decisions] == ["gain_halved", "gain_halved", "stopped"]


def _responsive(s: _Steps, h: RunHistory, motion: np.ndarray, moved: np.ndarray, k: int = 2) -> None:
    """One round in which the points were predicted to move by ``motion`` and moved by ``moved``."""
    base = np.zeros_like(motion)
    h.pred_motion.append(motion)
    h.pred.append(base + motion)
    s._check_responsive(h, k, base + moved, NOISE_MM)


def test_a_point_that_moves_less_than_half_as_predicted_twice_running_is_frozen() -> None:
    s, h = _Steps(nd=1, nr=5), _history(4)
    motion = np.tile([0.1, 0.0, 0.0], (4, 1))  # 10 sigma
    # point 0 moves 0.3 of it, 1 exactly half, 2 just under half, 3 all of it
    moved = motion * np.array([[0.3], [0.5], [0.499], [1.0]])
    _responsive(s, h, motion, moved, k=1)
    np.testing.assert_array_equal(h.unresponsive, [1, 0, 1, 0])
    assert not h.frozen.any() and h.decisions == []
    np.testing.assert_array_equal(h.cum_pred[[1, 3]], 0.0)  # a responsive point starts afresh
    np.testing.assert_allclose(h.cum_pred[[0, 2]], motion[[0, 2]])
    _responsive(s, h, motion, moved, k=2)
    np.testing.assert_array_equal(h.unresponsive, [2, 0, 2, 0])
    np.testing.assert_array_equal(h.frozen, [True, False, True, False])
    np.testing.assert_array_equal(h.retract, h.frozen)
    assert [(d.iteration, d.action, d.depth_index, d.roll_index) for d in h.decisions] == [
        (2, "unresponsive", 0, 1), (2, "unresponsive", 0, 3)]
    assert h.decisions[0].detail == ("the tip moved 0.30 of the predicted 200.0 um twice running (a saturated joint or a "
                                     "slipped tool?): frozen, its last step undone (no wind-up); not recovered")
    # a frozen point is not judged again
    _responsive(s, h, motion, moved, k=3)
    assert len(h.decisions) == 2 and h.unresponsive[0] == 2


def test_small_steps_add_up_before_a_point_is_judged() -> None:
    s, h = _Steps(nd=1, nr=2), _history(1)
    step = np.array([[0.04, 0.0, 0.0]])  # 4 sigma: not judged alone
    _responsive(s, h, step, 0.0 * step)
    assert h.unresponsive[0] == 0
    np.testing.assert_allclose(h.cum_pred, 0.0)  # within 6 sigma of the noise: not even counted
    step = np.array([[0.061, 0.0, 0.0]])  # 6.1 sigma: counted, and the sum (6.1 sigma) is judged
    _responsive(s, h, step, 0.0 * step)
    assert h.unresponsive[0] == 1
    np.testing.assert_allclose(h.cum_meas, 0.0)


def test_a_step_of_exactly_six_sigma_is_left_out_and_an_unseen_point_is_not_judged() -> None:
    s, h = _Steps(nd=1, nr=3), _history(2)
    motion = np.array([[0.06, 0.0, 0.0], [0.5, 0.0, 0.0]])
    seen_nan = np.array([[0.0, 0.0, 0.0], [math.nan, 0.0, 0.0]])
    h.pred_motion.append(motion)
    h.pred.append(motion.copy())
    s._check_responsive(h, 1, seen_nan, NOISE_MM)
    np.testing.assert_array_equal(h.cum_pred, 0.0)
    np.testing.assert_array_equal(h.unresponsive, [0, 0])


def test_the_moved_part_counts_only_along_the_predicted_motion() -> None:
    s, h = _Steps(nd=1, nr=2), _history(1)
    motion = np.array([[0.1, 0.0, 0.0]])
    sideways = np.array([[0.0, 0.2, 0.0]])  # moved, but not where it was sent
    _responsive(s, h, motion, sideways)
    assert h.unresponsive[0] == 1
    np.testing.assert_allclose(h.cum_meas, sideways)


def test_points_beyond_the_gate_of_a_converged_point_are_named_at_the_end() -> None:
    s = _Steps(nd=2, nr=4)
    limit = 4.0 * NOISE_MM * math.sqrt(2.0)  # gate_sigma x sigma x sqrt(2): 56.6 um
    err = np.zeros((2, 4, 3))
    err[:, 0] = 1.0  # the reference column is never judged
    err[0, 2, 0] = limit * 1.01
    err[1, 3, 1] = -limit * 1.5
    err[1, 1, 2] = limit * 0.99
    got = s._unconverged(7, err, NOISE_MM)
    assert [(d.iteration, d.action, d.depth_index, d.roll_index) for d in got] == [(7, "unconverged", 0, 2), (7, "unconverged", 1, 3)]
    assert got[0].detail == "ends 57.1 um off (a converged point is within 56.6 um)"
    # a point exactly on the gate is converged
    on = np.zeros((1, 2, 3))
    on[0, 1, 0] = limit
    assert s._unconverged(1, on, NOISE_MM) == []
    # the figures in um, to a tenth (a 0.1 mm noise puts the gate at 565.7 um)
    far = np.zeros((1, 2, 3))
    far[0, 1, 2] = 1.0
    assert s._unconverged(1, far, 0.1)[0].detail == "ends 1000.0 um off (a converged point is within 565.7 um)"


ENV = SafetyEnvelope(joint_min=(-1.0,) * 4, joint_max=(1.0,) * 4, max_step=(0.1, 0.1, 0.1), max_tip_step_mm=1.0,
                     model_uncertainty=0.3)


def test_the_envelope_step_limits_the_update_and_names_each_point_it_changed() -> None:
    s = _Steps(nd=1, nr=5, safety=ENV, scan_averages=4)
    h = _history(4)
    q = np.zeros((4, 4))
    q[3, 0] = 0.95
    q_new = q.copy()
    q_new[0, 0] = 0.05  # inside
    q_new[1, 0] = 0.4  # four times max_step: scaled by 0.25
    q_new[2, 1] = 0.05  # not ok: kept
    q_new[3, 0] = 1.03  # past the joint limit: clipped
    jac = np.tile(2.0 * np.eye(3), (4, 1, 1))
    ok = np.array([True, True, False, True])
    tips = np.tile([1.0, 2.0, 3.0], (4, 1))
    held = np.full((4, 3), math.nan)
    safe = s._envelope_step(h, 5, q, q_new, jac, ok, tips, held, NOISE_MM, 0.5)
    want = q.copy()
    want[0, 0], want[1, 0], want[3, 0] = 0.05, 0.1, 1.0
    np.testing.assert_allclose(safe, want, rtol=0, atol=1e-12)
    assert [(d.iteration, d.action, d.depth_index, d.roll_index, d.detail) for d in h.decisions] == [
        (5, "trust_region", 0, 2, "update scaled by 0.250 into the trust region"),
        (5, "joint_limit", 0, 4, "update clipped at a joint limit")]
    motion = np.zeros((4, 3))
    motion[:, 0] = 2.0 * (want - q)[:, 0]
    np.testing.assert_allclose(h.pred_motion[-1], motion, atol=1e-12)
    np.testing.assert_allclose(h.pred[-1], tips + motion, atol=1e-12)
    np.testing.assert_allclose(h.tip_step[-1], np.abs(motion[:, 0]), atol=1e-12)
    sigma = np.sqrt(NOISE_MM**2 * (1.0 + 1.0 / 4) + (0.3 * np.abs(motion[:, 0])) ** 2)
    np.testing.assert_allclose(h.pred_sigma[-1], sigma, rtol=1e-12)
    assert h.gains == [0.5]


def test_a_held_point_is_predicted_where_it_was_held_and_an_unseen_one_where_it_was_predicted() -> None:
    s = _Steps(nd=1, nr=4, safety=ENV)
    h = _history(3)
    h.pred.append(np.tile([7.0, 8.0, 9.0], (3, 1)))
    h.pred_sigma.append(np.array([0.5, 0.6, 0.7]))
    q = np.zeros((3, 4))
    q_new = q.copy()
    q_new[:, 0] = 0.05
    jac = np.tile(np.eye(3), (3, 1, 1))
    tips = np.array([[1.0, 1.0, 1.0], [2.0, 2.0, 2.0], [math.nan] * 3])
    held = np.array([[math.nan] * 3, [4.0, 4.0, 4.0], [math.nan] * 3])
    s._envelope_step(h, 1, q, q_new, jac, np.ones(3, dtype=bool), tips, held, NOISE_MM, 1.0)
    np.testing.assert_allclose(h.pred[-1], [[1.05, 1.0, 1.0], [4.0, 4.0, 4.0], [7.0, 8.0, 9.0]], atol=1e-12)
    assert h.pred_sigma[-1][1] == pytest.approx(NOISE_MM * math.sqrt(2.0), rel=1e-12)
    assert h.pred_sigma[-1][2] == 0.7
    np.testing.assert_allclose(h.pred_motion[-1], [[0.05, 0, 0], [0, 0, 0], [0, 0, 0]], atol=1e-12)
    np.testing.assert_allclose(h.tip_step[-1], [0.05, 0.0, 0.0], atol=1e-12)
    # without an earlier prediction an unseen point has none
    h2 = _history(3)
    s._envelope_step(h2, 0, q, q_new, jac, np.ones(3, dtype=bool), tips, held, NOISE_MM, 1.0)
    assert np.isnan(h2.pred[-1][2]).all() and np.isnan(h2.pred_sigma[-1][2])


def test_a_point_found_unresponsive_goes_back_to_its_joints_before_its_last_step() -> None:
    s = _Steps(nd=1, nr=3, safety=ENV)
    h = _history(2)
    before = np.zeros((1, 3, 4))
    before[0, 1:, 0] = [0.01, 0.02]
    h.q = [before, before + 0.03]
    h.retract = np.array([False, True])
    q = np.full((2, 4), 0.03)
    safe = s._envelope_step(h, 2, q, q + 0.05, np.tile(np.eye(3), (2, 1, 1)), np.ones(2, dtype=bool),
                            np.zeros((2, 3)), np.full((2, 3), math.nan), NOISE_MM, 1.0)
    np.testing.assert_allclose(safe[0], [0.08, 0.08, 0.08, 0.03])
    np.testing.assert_allclose(safe[1], [0.02, 0.0, 0.0, 0.0])
    assert not h.retract.any()
    # with a single round there is no earlier step to undo
    h1 = _history(2)
    h1.q = [before]
    h1.retract = np.array([False, True])
    safe1 = s._envelope_step(h1, 1, q, q + 0.05, np.tile(np.eye(3), (2, 1, 1)), np.ones(2, dtype=bool),
                             np.zeros((2, 3)), np.full((2, 3), math.nan), NOISE_MM, 1.0)
    np.testing.assert_allclose(safe1[1], [0.08, 0.08, 0.08, 0.03])
    assert not h1.retract.any()


def test_a_summed_motion_of_exactly_six_sigma_is_not_judged() -> None:
    s, h = _Steps(nd=1, nr=2), _history(1)
    sigma = 2.0**-7  # dyadic, so that 13 sigma - 7 sigma is exactly 6 sigma
    for step in (13.0, -7.0):
        motion = np.array([[step * sigma, 0.0, 0.0]])
        h.pred_motion.append(motion)
        h.pred.append(motion.copy())
        s._check_responsive(h, 1, np.zeros((1, 3)), sigma)  # it did not move at all
    assert h.cum_pred[0, 0] == 6.0 * sigma
    assert h.unresponsive[0] == 1 and not h.frozen[0]  # judged after the first step only


def test_a_step_scaled_by_no_more_than_the_rounding_tolerance_is_not_reported() -> None:
    s = _Steps(nd=1, nr=3, safety=ENV)
    h = _history(2)
    q = np.zeros((2, 4))
    q_new = q.copy()
    # the trust region scales these by exactly 1 - 1e-12 and by 1 - 2e-12
    q_new[0, 0] = 0.1 / (1.0 - 1e-12)
    q_new[1, 0] = 0.1 / (1.0 - 2e-12)
    s._envelope_step(h, 1, q, q_new, np.tile(np.eye(3), (2, 1, 1)), np.ones(2, dtype=bool), np.zeros((2, 3)),
                     np.full((2, 3), math.nan), NOISE_MM, 1.0)
    assert [(d.action, d.roll_index) for d in h.decisions] == [("trust_region", 2)]
