"""The safety envelope's settings and limits at their boundaries: which settings it accepts, the
default envelope of a robot, the grid check and the per-pose test of a step."""

from __future__ import annotations

import math

import ilcrot
import numpy as np
import pytest
from ilcrot.kinematic.safety import EnvelopeError, SafetyEnvelope, limit_step, row_fit
from ilcrot.robot import IRISS_JOINT_MAX, IRISS_JOINT_MIN


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"joint_min": (0.0, 0.0, 0.0, 1.0), "joint_max": (1.0, 1.0, 1.0, 1.0)}, "joint_max"),  # equal: no room
        ({"max_step": (0.1, 0.0, 0.1)}, "max_step"),
        ({"max_step": (0.1, 0.1)}, "max_step"),  # three steps: q1, q2, q3
        ({"joint_min": (0.0, 0.0, 0.0)}, "joint_min"),
        ({"joint_max": (1.0, 1.0, 1.0, 1.0, 1.0)}, "joint_max"),
        ({"max_tip_step_mm": 0.0}, "max_tip_step_mm"),
        ({"gate_sigma": 0.0}, "gate_sigma"),
        ({"model_uncertainty": -1e-9}, "model_uncertainty"),
        ({"max_attempts": 0}, "max_attempts"),
        ({"divergence_ratio": 1.0}, "divergence_ratio"),
        ({"max_halvings": -1}, "max_halvings"),
        ({"unresponsive_ratio": 0.0}, "unresponsive_ratio"),
        ({"unresponsive_ratio": 1.0}, "unresponsive_ratio"),
    ],
)
def test_an_envelope_setting_on_the_wrong_side_of_its_bound_is_refused(kwargs: dict[str, object], name: str) -> None:
    with pytest.raises(ValueError, match=f"^{name}: "):
        SafetyEnvelope(**kwargs)  # type: ignore[arg-type]


def test_the_loosest_accepted_settings_are_kept_as_given_and_as_tuples_of_floats() -> None:
    env = SafetyEnvelope(joint_min=[-1, -1, -1, -1], joint_max=np.array([0, 0, 0, 1e-12]), max_step=[1, 2, 3],
                         max_tip_step_mm=1e-12, gate_sigma=1e-12, model_uncertainty=0.0, max_attempts=1,
                         divergence_ratio=1.0 + 1e-12, max_halvings=0, unresponsive_ratio=1.0 - 1e-12)
    assert env.joint_min == (-1.0,) * 4 and type(env.joint_min) is tuple and type(env.joint_min[0]) is float
    assert env.joint_max == (0.0, 0.0, 0.0, 1e-12) and type(env.joint_max) is tuple
    assert env.max_step == (1.0, 2.0, 3.0) and type(env.max_step) is tuple and type(env.max_step[0]) is float
    assert hash(env) == hash(SafetyEnvelope(**{f: getattr(env, f) for f in env.__dataclass_fields__}))


def test_the_iriss_envelope_keeps_its_limits_and_another_robot_gets_a_step_per_joint_type() -> None:
    iriss = SafetyEnvelope.for_robot(ilcrot.Robot.iriss(), max_attempts=7)
    assert iriss.joint_min == tuple(IRISS_JOINT_MIN) and iriss.joint_max == tuple(IRISS_JOINT_MAX)
    assert iriss.max_attempts == 7 and iriss.max_step == SafetyEnvelope().max_step
    mixed = ilcrot.Robot.from_dh([{"type": "R", "alpha": -np.pi / 2}, {"type": "P", "theta": -np.pi / 2, "alpha": np.pi / 2},
                                  {"type": "R", "d": 5.0}, {"type": "R"}])
    env = SafetyEnvelope.for_robot(mixed, max_step=(0.5, 0.5, 0.5))
    assert env.max_step == (0.5, 0.5, 0.5) and env.joint_min == (-math.inf,) * 4
    assert SafetyEnvelope.for_robot(mixed).max_step == (math.radians(5.0), 2.0, math.radians(5.0))


def test_a_table_on_its_limits_passes_and_one_past_them_is_named() -> None:
    env = SafetyEnvelope(joint_min=(-1.0, -2.0, -3.0, -4.0), joint_max=(1.0, 2.0, 3.0, 4.0))
    q = np.zeros((2, 3, 4))
    q[0, 0] = [-1.0, -2.0, -3.0, -4.0]
    q[1, 2] = [1.0, 2.0, 3.0, 4.0]
    env.check_table(q)
    q[1, 2, 2] = 3.5
    with pytest.raises(EnvelopeError, match=r"^grid: joint q3 = 3\.5 at grid point \(1, 2\) is outside the safety "
                                            r"envelope \[-3, 3\]; move home"):
        env.check_table(q)
    q[1, 2, 2] = 3.0
    q[0, 1, 0] = -1.25
    with pytest.raises(EnvelopeError, match=r"^grid: joint q1 = -1\.25 at grid point \(0, 1\) is outside the safety envelope \[-1, 1\]"):
        env.check_table(q)


def test_a_step_is_inside_up_to_each_limit_and_not_beyond() -> None:
    env = SafetyEnvelope(joint_min=(-1.0,) * 4, joint_max=(1.0,) * 4, max_step=(0.1, 0.2, 0.3), max_tip_step_mm=0.5)
    jac = np.tile(np.eye(3), (8, 1, 1))
    prev = np.zeros((8, 4))
    q = np.zeros((8, 4))
    q[0, :3] = [0.1, 0.2, 0.3]  # every step at its bound, the tip's 0.374 < 0.5
    q[1, 0] = 0.1 + 1e-6  # q1 past its step
    q[2, 1] = -0.2 - 1e-6
    q[3, 2] = 0.3 + 1e-6
    q[4, 3] = 1e-6  # q4 never moves
    prev[5] = [0.95, 0, 0, 0]
    q[5] = [1.0, 0, 0, 0]  # onto the joint limit
    prev[6] = [0.95, 0, 0, 0]
    q[6] = [1.0 + 1e-6, 0, 0, 0]  # past it
    jac[7] = 6.0 * np.eye(3)
    q[7, 0] = 0.1  # within max_step, but the tip moves 0.6 > 0.5
    np.testing.assert_array_equal(env.inside(q, prev, jac), [True, False, False, False, False, True, False, False])
    low = q.copy()
    low[5, 0], prev[5, 0] = -1.0, -0.95
    assert env.inside(low[5:6], prev[5:6], jac[5:6]).all()


def test_limit_step_and_row_fit_hand_their_arguments_to_the_core_and_their_answers_back() -> None:
    env = SafetyEnvelope(joint_min=(-1.0,) * 4, joint_max=(1.0,) * 4, max_step=(0.1, 0.1, 0.1), max_tip_step_mm=10.0)
    q = np.zeros((2, 4))
    q_new = np.array([[0.4, 0.0, 0.0, 0.0], [0.05, 0.0, 0.0, 0.0]])
    safe, scale, clipped = limit_step(q, q_new, np.tile(np.eye(3), (2, 1, 1)), env)
    np.testing.assert_allclose(safe, [[0.1, 0, 0, 0], [0.05, 0, 0, 0]], atol=1e-15)
    np.testing.assert_allclose(scale, [0.25, 1.0], rtol=1e-12)
    assert isinstance(safe, np.ndarray) and clipped.dtype == bool and not clipped.any()
    roll = np.linspace(0.0, 2.0, 12)
    tips = np.column_stack([np.cos(roll), np.sin(roll), np.zeros(12)])
    fit = row_fit(roll, tips, np.ones(12, dtype=bool), 1e-3)
    assert fit is not None
    np.testing.assert_allclose(fit[0], tips, atol=1e-9)
    assert isinstance(fit[1], np.ndarray) and fit[1].shape == (12,) and (fit[1] >= 1e-3).all()
    assert row_fit(roll[:5], tips[:5], np.ones(5, dtype=bool), 1e-3) is None  # fewer than six points
