"""The kinematic ILC's stopping rule and gain schedule, at their boundaries: when a round is at the
noise floor, how the stochastic schedule lowers the gain there, and when the run stops (its own
rule, or the envelope's stop)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest
from ilcrot.kinematic.algorithm import KinematicAlgorithm
from ilcrot.kinematic.workspace import KinematicWorkspace


def test_a_round_is_at_the_floor_up_to_floor_ratio_times_the_converged_rms() -> None:
    a = KinematicAlgorithm(floor_ratio=2.0)
    edge = 2.0 * math.sqrt(6.0) * 3.0  # floor_ratio x sqrt(6) x noise: 14.70 um for 3 um of noise
    assert a.at_floor(edge, 3.0)
    assert not a.at_floor(edge * (1 + 1e-12), 3.0)
    assert a.at_floor(0.0, 3.0)
    assert not a.at_floor(math.nan, 3.0) and not a.at_floor(math.inf, 3.0)


def test_the_stochastic_schedule_divides_the_gain_by_the_rounds_at_the_floor() -> None:
    a = KinematicAlgorithm(gain_schedule="stochastic")
    assert a.gain(0.8, -1) == 0.8  # not at the floor
    assert a.gain(0.8, 0) == 0.8  # the first round at the floor
    assert a.gain(0.8, 1) == 0.4
    assert a.gain(0.8, 3) == 0.2
    c = KinematicAlgorithm(gain_schedule="constant")
    assert [c.gain(0.8, n) for n in (-1, 0, 3)] == [0.8, 0.8, 0.8]


def test_the_run_stops_after_max_updates_or_floor_rounds_at_the_floor() -> None:
    a = KinematicAlgorithm(max_updates=5, floor_rounds=3)
    assert not a.stop(4, 2)
    assert a.stop(5, 0) and a.stop(6, 0)
    assert a.stop(0, 3) and a.stop(0, 4)
    never = KinematicAlgorithm(max_updates=5, floor_rounds=None)
    assert not never.stop(4, 1000) and never.stop(5, 0)
    assert KinematicAlgorithm(max_updates=0, floor_rounds=None).stop(0, 0)


def _workspace(rounds: int, floor_streak: int, stop_reason: str | None, algorithm: KinematicAlgorithm) -> KinematicWorkspace:
    ws = KinematicWorkspace.__new__(KinematicWorkspace)  # only the state `finished` reads
    ws.algorithm = algorithm
    ws.h = SimpleNamespace(q=[None] * rounds, floor_streak=floor_streak, stop_reason=stop_reason)  # type: ignore[assignment]
    return ws


@pytest.mark.parametrize(
    ("rounds", "streak", "reason", "finished"),
    [
        (0, 0, None, False),  # nothing measured yet
        (0, 9, None, False),
        (3, 0, None, False),  # 2 updates done of max_updates=3
        (4, 0, None, True),  # 3 updates done
        (2, 2, None, True),  # floor_rounds=2 rounds at the floor
        (1, 2, None, True),  # already after the first round (no update yet)
        (2, 1, None, False),
        (1, 0, "stopped", True),  # the envelope stopped the run
        (0, 0, "stopped", True),
    ],
)
def test_a_run_is_finished_by_its_own_rule_after_a_round_or_by_the_envelope(rounds: int, streak: int, reason: str | None,
                                                                           finished: bool) -> None:
    a = KinematicAlgorithm(max_updates=3, floor_rounds=2)
    assert _workspace(rounds, streak, reason, a).finished is finished
