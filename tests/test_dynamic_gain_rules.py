"""The dynamic ILC's per-joint decisions between trials, on hand-made states: the decreasing gain
at the non-repeatable floor, the estimate of that floor, and the output segments reported where
a joint sat at a limit the reference does not explain."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from ilcrot.dynamic.config import DynamicILCConfig
from ilcrot.dynamic.problem import ActuatorLimits
from ilcrot.dynamic.workspace import DynamicWorkspace


def _workspace(config: DynamicILCConfig, nj: int = 3) -> DynamicWorkspace:
    ws = DynamicWorkspace.__new__(DynamicWorkspace)  # only the state the rules read
    ws.config = config
    ws._noise = np.full(nj, np.inf)
    ws._since_floor = np.zeros(nj, dtype=np.int64)
    ws._prev = None
    return ws


def test_the_gain_falls_as_one_over_one_plus_the_updates_at_the_floor_down_to_min_gain() -> None:
    ws = _workspace(DynamicILCConfig(learning_gain=0.8, floor_ratio=2.0, min_gain=0.2))
    e = np.ones((3, 10)) * np.array([[1.0], [2.0], [2.0 + 1e-9]])  # RMS 1, 2 and just above 2
    np.testing.assert_array_equal(ws._gains(e), [0.8] * 3)  # no floor estimated yet
    ws._noise = np.array([1.0, 1.0, 1.0])  # floor 2 x 1
    gains = [ws._gains(e) for _ in range(5)]
    np.testing.assert_allclose(gains[0], [0.4, 0.4, 0.8], rtol=1e-15)
    np.testing.assert_allclose(gains[1], [0.8 / 3, 0.8 / 3, 0.8], rtol=1e-15)
    np.testing.assert_allclose(gains[3], [0.8 / 5, 0.8 / 5, 0.8], rtol=1e-15)
    np.testing.assert_allclose(gains[4], [0.16, 0.16, 0.8], rtol=1e-15)  # 1/6 < min_gain 0.2
    np.testing.assert_array_equal(ws._since_floor, [5, 5, 0])
    # leaving the floor gives the full gain back
    np.testing.assert_allclose(ws._gains(e * 10), [0.8] * 3, rtol=1e-15)
    np.testing.assert_array_equal(ws._since_floor, [0, 0, 0])


def test_a_constant_gain_ignores_the_floor() -> None:
    ws = _workspace(DynamicILCConfig(learning_gain=0.7, decreasing_gain=False))
    ws._noise = np.ones(3)
    np.testing.assert_array_equal(ws._gains(np.zeros((3, 4))), [0.7] * 3)
    np.testing.assert_array_equal(ws._since_floor, [0, 0, 0])


def test_the_floor_is_the_smallest_unexplained_change_between_trials() -> None:
    ws = _workspace(DynamicILCConfig(), nj=2)
    ws.model = SimpleNamespace(h_raw=np.array([0.5, 0.25]))  # what a change of command explains
    u0, y0 = np.zeros((2, 6)), np.zeros((2, 6))
    ws._nonrepeatable(u0, y0)
    assert np.isinf(ws._noise).all()  # one trial: nothing to compare
    u1 = np.zeros((2, 6))
    u1[:, 2] = 1.0
    explained = np.zeros((2, 6))
    explained[:, 2:4] = [0.5, 0.25]  # h_raw convolved with the change
    extra = np.array([[0.2] * 6, [-0.4] * 6])
    ws._nonrepeatable(u1, explained + extra)
    np.testing.assert_allclose(ws._noise, [0.2 / math.sqrt(2.0), 0.4 / math.sqrt(2.0)], rtol=1e-12)
    # the next pair (same command): a change of 1.0 does not raise joint 0's, one of 0.1 lowers joint 1's
    ws._nonrepeatable(u1, explained + extra + np.array([[1.0] * 6, [0.1] * 6]))
    np.testing.assert_allclose(ws._noise, [0.2 / math.sqrt(2.0), 0.1 / math.sqrt(2.0)], rtol=1e-12)
    assert ws._prev is not None and ws._prev[0] is u1


def _segments_workspace(mask: np.ndarray, frozen: np.ndarray) -> DynamicWorkspace:
    ws = _workspace(DynamicILCConfig(), nj=1)
    ws.aware = True
    ws.problem = SimpleNamespace(limits=(ActuatorLimits(-1.0, 2.0, 5.0),), names=("q4",), units=("rad",), fs_hz=100.0)
    ws.ref_mask = mask
    ws.out_frozen = frozen
    return ws


def test_an_output_at_a_limit_away_from_an_infeasible_reference_is_a_segment() -> None:
    n = 1000
    ref = np.zeros((1, n), dtype=bool)
    ref[0, 100:110] = True  # the reference's own infeasible stretch
    frozen = np.zeros((1, n), dtype=bool)
    frozen[0, 300:306] = True  # within 200 samples of it: explained by it
    frozen[0, 320:330] = True  # beyond: a segment of its own
    frozen[0, 600:602] = True  # two samples: too short to report
    frozen[0, 700:703] = True  # three: reported
    errors = np.zeros((2, 1, n))
    errors[-1, 0, 320:330] = np.linspace(-0.3, 0.1, 10)
    errors[0, 0, 320:330] = 9.0  # an earlier trial's error is not what is left
    outputs = np.zeros((2, 1, n))
    outputs[-1, 0, 320:330] = -1.9
    outputs[-1, 0, 700:703] = [1.0, 2.5, 1.0]
    segs = _segments_workspace(ref, frozen)._output_segments(errors, outputs)
    assert [(s.joint, s.unit, s.kind, s.start_s, s.end_s) for s in segs] == [("q4", "rad", "output", 3.2, 3.3), ("q4", "rad", "output", 7.0, 7.03)]
    first, second = segs
    assert (first.demand, first.limit, first.excess, first.max_error) == (1.9, 2.0, 0.3, 0.3)
    assert (second.demand, second.limit, second.excess, second.max_error) == (2.5, 2.0, 0.0, 0.0)


def test_the_reference_explains_the_output_for_200_samples_either_side_of_its_stretch() -> None:
    n = 800
    ref = np.zeros((1, n), dtype=bool)
    ref[0, 400:410] = True
    frozen = np.zeros((1, n), dtype=bool)
    frozen[0, 197:200] = True  # the three samples just before 400 - 200
    frozen[0, 610:613] = True  # from 410 + 200 on
    frozen[0, 300:500] = True  # inside: explained
    ones = np.ones((1, 1, n))
    segs = _segments_workspace(ref, frozen)._output_segments(ones, ones)
    assert [(s.start_s, s.end_s) for s in segs] == [(1.97, 2.0), (6.1, 6.13)]


def test_no_output_segments_without_limits_or_saturation_awareness() -> None:
    frozen = np.ones((1, 50), dtype=bool)
    ws = _segments_workspace(np.zeros((1, 50), dtype=bool), frozen)
    errors = outputs = np.ones((1, 1, 50))
    assert len(ws._output_segments(errors, outputs)) == 1
    ws.aware = False
    assert ws._output_segments(errors, outputs) == []
    ws.aware = True
    ws.problem = SimpleNamespace(limits=None, names=("q4",), units=("rad",), fs_hz=100.0)
    assert ws._output_segments(errors, outputs) == []


def test_each_update_starts_at_the_reference_and_the_frozen_samples_accumulate_over_trials() -> None:
    import dataclasses

    from ilcrot.dynamic import DynamicILC, DynamicProblem
    from ilcrot.dynamic.learning import output_saturated
    from ilcrot.dynamic.trajectories import paper_trajectory
    from ilcrot.sim.servo import SimulatedServo, iriss_servos

    ps = list(iriss_servos())  # a roll range of +/-95 deg under the trajectory's +/-100 deg
    ps[3] = dataclasses.replace(ps[3], position_min=math.radians(-95.0), position_max=math.radians(95.0))
    r = paper_trajectory()
    r[:, 0] -= 1e-4  # a first sample unlike the second, so that the hold is seen
    ilc = DynamicILC(DynamicProblem(r, SimulatedServo(tuple(ps), seed=1)), DynamicILCConfig(method="phase_only"))
    ws = ilc.start()
    seen = np.zeros(r.shape, dtype=bool)
    for _ in range(3):
        step = ws.step()
        np.testing.assert_array_equal(ws.u[:, 0], r[:, 0])  # the trial starts at rest at the reference
        seen |= output_saturated(ws.problem, ws.config, step.output)
        np.testing.assert_array_equal(ws.out_frozen, seen)
    assert seen.any()


def test_a_servo_answer_that_is_not_a_position_is_named_by_its_joint() -> None:
    from ilcrot.dynamic import DynamicProblem

    class _Nan:
        def run(self, u: np.ndarray) -> np.ndarray:
            y = u.copy()
            y[1, 3] = np.nan
            return y

    ws = _workspace(DynamicILCConfig(), nj=2)
    ws.problem = DynamicProblem(np.zeros((2, 8)), _Nan(), names=("yaw", "roll"), units=("rad", "rad"))
    ws.u = np.zeros((2, 8))
    with pytest.raises(ValueError, match=r"returned nan for roll at sample 3"):
        ws.step()
