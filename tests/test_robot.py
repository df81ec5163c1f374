"""ilcrot.Robot, ilcrot.IrissErrors and ilcrot.IRISS_HOME: shapes, batching, the IRISS
geometry and errors, and the errors raised on bad input."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import ilcrot
from ilcrot import IRISS_HOME, IrissErrors, Robot

PLANAR = [{"type": "R", "a": 100.0}, {"type": "R", "a": 50.0}, {"type": "P", "alpha": 0.3}]


# --- construction -------------------------------------------------------------------------


def test_missing_dh_values_default_to_zero() -> None:
    explicit = Robot.from_dh([{"type": "R", "theta": 0.0, "d": 0.0, "a": 100.0, "alpha": 0.0}])
    short = Robot.from_dh([{"type": "R", "a": 100.0}])
    np.testing.assert_array_equal(explicit.pose([0.4]), short.pose([0.4]))


def test_planar_arm_reaches_where_geometry_says() -> None:
    robot = Robot.from_dh(PLANAR[:2])
    np.testing.assert_allclose(robot.tip([0.0, np.pi / 2]), [100.0, 50.0, 0.0], atol=1e-12)
    assert robot.n_joints == 2 and robot.joint_types == ("R", "R")


def test_base_and_tool_compose_outside_the_links() -> None:
    base = np.eye(4)
    base[:3, 3] = [1.0, 2.0, 3.0]
    tool = np.eye(4)
    tool[:3, 3] = [0.0, 0.0, 10.0]
    plain = Robot.from_dh(PLANAR)
    both = Robot.from_dh(PLANAR, tool=tool, base=base)
    q = [0.1, -0.2, 5.0]
    np.testing.assert_allclose(both.pose(q), base @ plain.pose(q) @ tool, atol=1e-12)


@pytest.mark.parametrize(
    ("links", "exc", "match"),
    [
        ([], ValueError, "links: expected at least one link"),
        ("RRP", TypeError, "links: expected a sequence"),
        ({"type": "R"}, TypeError, "links: expected a sequence"),
        ([["R", 0.0]], TypeError, r"links\[0\]: expected a dict"),
        ([{"type": "R"}, {"type": "R", "length": 3.0}], ValueError, r"links\[1\]: unknown key.*length"),
        ([{"a": 1.0}], ValueError, r"links\[0\]: missing key 'type'"),
        ([{"type": "X"}], ValueError, r"links\[0\]\['type'\]: expected 'R' or 'P'"),
        ([{"type": 1}], TypeError, r"links\[0\]\['type'\]"),
        ([{"type": "R"}, {"type": "P", "d": "3"}], TypeError, r"links\[1\]\['d'\]: expected a real number"),
        ([{"type": "R", "alpha": True}], TypeError, r"links\[0\]\['alpha'\]"),
        ([{"type": "R", "a": float("nan")}], ValueError, r"links\[0\]\['a'\]: expected a finite"),
    ],
)
def test_bad_links_name_the_link_and_key(links: object, exc: type[Exception], match: str) -> None:
    with pytest.raises(exc, match=match):
        Robot.from_dh(links)  # type: ignore[arg-type]


def test_bad_convention_base_and_tool_are_rejected() -> None:
    with pytest.raises(ValueError, match="convention"):
        Robot.from_dh(PLANAR, convention="craig")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"tool: expected shape \(4, 4\)"):
        Robot.from_dh(PLANAR, tool=np.eye(3))
    with pytest.raises(ValueError, match="base: expected a rigid transform"):
        Robot.from_dh(PLANAR, base=np.diag([2.0, 1.0, 1.0, 1.0]))
    with pytest.raises(ValueError, match="base"):
        Robot.from_dh(PLANAR, base=np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [1, 0, 0, 1]]))
    with pytest.raises(TypeError, match="tool"):
        Robot.from_dh(PLANAR, tool=[["a"] * 4] * 4)


# --- shapes and batching ------------------------------------------------------------------


def test_single_and_batched_results_agree_exactly() -> None:
    robot = Robot.iriss(IrissErrors.default())
    qs = np.random.default_rng(3).uniform(-1, 1, (7, 4))
    poses, tips, jacs = robot.pose(qs), robot.tip(qs), robot.jacobian(qs)
    assert poses.shape == (7, 4, 4) and tips.shape == (7, 3) and jacs.shape == (7, 3, 4)
    both = robot.tip_and_jacobian(qs)
    for k, q in enumerate(qs):
        np.testing.assert_array_equal(robot.pose(q), poses[k])
        np.testing.assert_array_equal(robot.tip(q), tips[k])
        np.testing.assert_array_equal(robot.jacobian(q), jacs[k])
        np.testing.assert_array_equal(both[0][k], tips[k])
        np.testing.assert_array_equal(both[1][k], jacs[k])
    np.testing.assert_array_equal(tips, poses[:, :3, 3])


def test_large_parallel_batches_equal_serial_ones() -> None:
    robot = Robot.iriss(IrissErrors.random(5))
    qs = np.random.default_rng(4).uniform(-1, 1, (10_000, 4))
    small = np.concatenate([robot.jacobian(qs[i : i + 1000]) for i in range(0, 10_000, 1000)])
    np.testing.assert_array_equal(robot.jacobian(qs), small)


def test_non_contiguous_and_integer_inputs_are_accepted() -> None:
    robot = Robot.iriss()
    qs = np.asfortranarray(np.random.default_rng(5).uniform(-1, 1, (6, 4)))
    np.testing.assert_array_equal(robot.tip(qs), robot.tip(np.ascontiguousarray(qs)))
    np.testing.assert_array_equal(robot.tip(qs[::2]), robot.tip(qs)[::2])
    np.testing.assert_array_equal(robot.tip([0, 1, 0, 0]), robot.tip([0.0, 1.0, 0.0, 0.0]))


@settings(max_examples=60, derandomize=True, deadline=None)
@given(
    q=arrays(
        np.float64,
        st.one_of(st.just((4,)), st.tuples(st.integers(0, 6), st.just(4))),
        elements=st.floats(-10, 10),
    )
)
def test_result_shapes_follow_the_joint_array(q: np.ndarray) -> None:
    robot = Robot.iriss()
    lead = q.shape[:-1]
    assert robot.pose(q).shape == (*lead, 4, 4)
    assert robot.tip(q).shape == (*lead, 3)
    assert robot.jacobian(q).shape == (*lead, 3, 4)
    assert robot.jacobian(q, method="central").shape == (*lead, 3, 4)
    assert np.shape(robot.roll_excursion(q)) == lead


@pytest.mark.parametrize(
    ("q", "exc", "match"),
    [
        (np.zeros(3), ValueError, r"q: expected shape \(4,\) or \(m, 4\), got \(3,\)"),
        (np.zeros((2, 5)), ValueError, r"got \(2, 5\)"),
        (np.zeros((2, 2, 4)), ValueError, r"got \(2, 2, 4\)"),
        (5.0, ValueError, r"got \(\)"),
        ("1234", TypeError, "q: expected an array"),
        (np.array(["a", "b", "c", "d"]), TypeError, "q: expected real joint values"),
        ([0.0, 1.0, 0.0, 1j], TypeError, "q: expected real"),
        ([0.0, np.nan, 0.0, 0.0], ValueError, "q: .*joint 1 is NaN"),
        ([[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, np.inf, 0.0]], ValueError, "q: pose 1, joint 2 is inf"),
    ],
)
def test_bad_joint_values_are_rejected_by_every_entry(q: object, exc: type[Exception], match: str) -> None:
    robot = Robot.iriss()
    for call in (robot.pose, robot.tip, robot.jacobian, robot.roll_excursion, robot.tip_and_jacobian):
        with pytest.raises(exc, match=match):
            call(q)  # type: ignore[operator, arg-type]


def test_bad_jacobian_method_and_step() -> None:
    robot = Robot.iriss()
    with pytest.raises(ValueError, match="method: expected 'analytic' or 'central'"):
        robot.jacobian(IRISS_HOME, method="forward")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="step: only used with method='central'"):
        robot.jacobian(IRISS_HOME, step=1e-6)
    with pytest.raises(ValueError, match=r"step: expected a scalar or shape \(4,\)"):
        robot.jacobian(IRISS_HOME, method="central", step=[1e-6, 1e-6])
    for bad in (0.0, -1e-6, np.inf, [1e-6, 1e-6, np.nan, 1e-6]):
        with pytest.raises(ValueError, match="step: expected finite steps"):
            robot.jacobian(IRISS_HOME, method="central", step=bad)
    with pytest.raises(TypeError, match="step"):
        robot.jacobian(IRISS_HOME, method="central", step="small")


def test_central_difference_with_user_steps_matches_analytic() -> None:
    robot = Robot.iriss(IrissErrors.default())
    exact = robot.jacobian(IRISS_HOME)
    for step in (None, 1e-5, [1e-6, 1e-5, 1e-4, 1e-6]):
        np.testing.assert_allclose(robot.jacobian(IRISS_HOME, "central", step), exact, atol=1e-7)
    # A huge step shows the O(h^2) truncation error: proof the step is really used.
    assert np.abs(robot.jacobian(IRISS_HOME, "central", 0.3) - exact).max() > 1e-2


# --- the IRISS ----------------------------------------------------------------------------


def test_iriss_home_is_read_only_and_points_the_needle_down_at_30_degrees() -> None:
    assert IRISS_HOME.shape == (4,) and not IRISS_HOME.flags.writeable
    pose = Robot.iriss().pose(IRISS_HOME)
    axis = pose[:3, 2]  # needle axis, shaft -> tip
    assert math.isclose(np.degrees(np.arcsin(-axis[2])), 30.0, abs_tol=1e-9)
    # The tip is tip_distance_mm beyond the RCM along that axis.
    np.testing.assert_allclose(pose[:3, 3], ilcrot.IRISS_TIP_DISTANCE_MM * axis, atol=1e-12)


def test_tip_distance_and_insertion_move_the_tip_along_the_needle() -> None:
    robot = Robot.iriss(tip_distance_mm=12.5)
    q = np.array([0.4, 0.9, 1.5, 2.0])
    pose = robot.pose(q)
    np.testing.assert_allclose(pose[:3, 3], (12.5 + 1.5) * pose[:3, 2], atol=1e-12)
    for bad in (0.0, -3.0, math.inf):
        with pytest.raises(ValueError, match="tip_distance_mm"):
            Robot.iriss(tip_distance_mm=bad)
    with pytest.raises(TypeError, match="errors"):
        Robot.iriss(errors={"q3_scale": 1.0})  # type: ignore[arg-type]


def test_zero_errors_give_the_nominal_robot_exactly() -> None:
    qs = np.random.default_rng(8).uniform(-1.5, 1.5, (50, 4))
    nominal, truth = Robot.iriss(), Robot.iriss(IrissErrors.zero())
    np.testing.assert_array_equal(nominal.pose(qs), truth.pose(qs))
    np.testing.assert_array_equal(nominal.jacobian(qs), truth.jacobian(qs))
    assert IrissErrors.random(3, scale=0.0) == IrissErrors.zero()


def test_default_errors_orbit_850_um_over_a_180_degree_roll() -> None:
    robot = Robot.iriss(IrissErrors.default())
    peak_um = 1e3 * float(robot.roll_excursion(IRISS_HOME))
    assert abs(peak_um - 850.0) < 1.0
    rolls = np.radians(np.linspace(0.0, 180.0, 18001))
    orbit = robot.roll_orbit(IRISS_HOME, rolls)
    sampled_um = 1e3 * np.linalg.norm(orbit - orbit[0], axis=1).max()
    assert abs(sampled_um - peak_um) < 1e-6
    assert 1e3 * float(Robot.iriss().roll_excursion(IRISS_HOME)) < 1e-9


def test_roll_orbit_size_is_a_property_of_the_tool_not_the_pose() -> None:
    robot = Robot.iriss(IrissErrors.default())
    qs = np.random.default_rng(10).uniform(-1.5, 1.5, (100, 4))
    peaks = np.asarray(robot.roll_excursion(qs))
    np.testing.assert_allclose(peaks, robot.roll_excursion(IRISS_HOME), rtol=1e-9)


def test_roll_excursion_over_short_ranges_is_the_chord() -> None:
    robot = Robot.iriss(IrissErrors.default())
    full = float(robot.roll_excursion(IRISS_HOME))
    assert math.isclose(robot.roll_excursion(IRISS_HOME, range_rad=np.pi / 3), full * math.sin(np.pi / 6))
    assert robot.roll_excursion(IRISS_HOME, range_rad=0.0) == 0.0
    with pytest.raises(ValueError, match="joint 2 is prismatic"):
        robot.roll_excursion(IRISS_HOME, joint=2)
    with pytest.raises(ValueError, match="joint: expected an index"):
        robot.roll_excursion(IRISS_HOME, joint=4)
    with pytest.raises(ValueError, match="range_rad"):
        robot.roll_excursion(IRISS_HOME, range_rad=-1.0)
    with pytest.raises(ValueError, match="q: expected shape"):
        robot.roll_orbit(np.zeros((2, 4)), [0.0, 1.0])


def test_random_errors_are_deterministic_and_scale_linearly() -> None:
    a, b, c = IrissErrors.random(11), IrissErrors.random(11), IrissErrors.random(12)
    assert a == b and a != c
    half = IrissErrors.random(11, scale=0.5)
    assert half.tool_tip_offset_mm == tuple(0.5 * v for v in a.tool_tip_offset_mm)
    assert math.isclose(half.q3_scale - 1.0, 0.5 * (a.q3_scale - 1.0))
    # Typical starts of the paper: 200 um to over 1000 um.
    peaks_um = [1e3 * float(Robot.iriss(IrissErrors.random(s)).roll_excursion(IRISS_HOME)) for s in range(200)]
    assert 300 < np.median(peaks_um) < 700
    assert np.percentile(peaks_um, 90) > 700


def test_iriss_errors_validate_their_fields() -> None:
    with pytest.raises(ValueError, match="joint_offsets: expected 4 values"):
        IrissErrors(joint_offsets=(0.0, 0.0))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="tool_tip_offset_mm: expected finite"):
        IrissErrors(tool_tip_offset_mm=(math.nan, 0.0))
    with pytest.raises(TypeError, match="q4_axis_tilt_rad"):
        IrissErrors(q4_axis_tilt_rad=("a", "b"))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="q3_scale"):
        IrissErrors(q3_scale=0.0)
    with pytest.raises(TypeError, match="q3_scale"):
        IrissErrors(q3_scale="1")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="seed"):
        IrissErrors.random(1.5)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="scale"):
        IrissErrors.random(1, scale=-1.0)
    e = IrissErrors(joint_offsets=np.zeros(4))  # type: ignore[arg-type]
    assert e.joint_offsets == (0.0, 0.0, 0.0, 0.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        e.q3_scale = 2.0  # type: ignore[misc]


def test_robots_survive_pickling() -> None:
    import pickle

    q = np.random.default_rng(9).uniform(-1, 1, (5, 4))
    for robot in (Robot.iriss(IrissErrors.random(2), tip_distance_mm=15.0), Robot.iriss()):
        clone = pickle.loads(pickle.dumps(robot))
        np.testing.assert_array_equal(clone.pose(q), robot.pose(q))
    base = np.eye(4)
    base[:3, 3] = [1.0, 2.0, 3.0]
    arm = Robot.from_dh(PLANAR, convention="modified", base=base)
    clone = pickle.loads(pickle.dumps(arm))
    np.testing.assert_array_equal(clone.pose(q[:, :3]), arm.pose(q[:, :3]))


def test_repr_names_the_model_and_joints() -> None:
    text = repr(Robot.iriss(IrissErrors.default()))
    assert "IRISS true" in text and "RRPR" in text and "n_joints=4" in text
    assert "standard DH" in repr(Robot.from_dh(PLANAR))


def test_general_form_chain_equals_its_dh_special_case() -> None:
    """T = base * prod(A_i M_i(s q + o) B_i) * tool with standard-DH A, B and s = 1, o = 0 is
    the DH robot; a joint scale and offset act as s q + o."""
    from ilcrot import _core

    def rz(t: float) -> np.ndarray:
        m = np.eye(4)
        m[:2, :2] = [[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]]
        return m

    def tx(a: float) -> np.ndarray:
        m = np.eye(4)
        m[0, 3] = a
        return m

    # Standard DH revolute link: A = Rz(theta), B = Tz(d) Tx(a) Rx(alpha); here theta = 0.2, a = 100.
    before = np.stack([rz(0.2), np.eye(4)])
    after = np.stack([tx(100.0), tx(50.0)])
    dh = Robot.from_dh([{"type": "R", "theta": 0.2, "a": 100.0}, {"type": "R", "a": 50.0}])
    general = Robot(_core.KinematicChain.from_links(["R", "R"], before, after, [1.0, 1.0], [0.0, 0.0], np.eye(4), np.eye(4)))
    q = np.array([0.3, -0.7])
    np.testing.assert_allclose(general.pose(q), dh.pose(q), atol=1e-12)
    scaled = Robot(_core.KinematicChain.from_links(["R", "R"], before, after, [2.0, 1.0], [0.0, 0.1], np.eye(4), np.eye(4)))
    np.testing.assert_allclose(scaled.pose(q), dh.pose([0.6, -0.6]), atol=1e-12)
    with pytest.raises(ValueError, match=r"before: expected shape \(2, 4, 4\)"):
        _core.KinematicChain.from_links(["R", "R"], before[:1], after, [1.0, 1.0], [0.0, 0.0], np.eye(4), np.eye(4))
    with pytest.raises(ValueError, match=r"links: link 0: scale must be finite and non-zero"):
        _core.KinematicChain.from_links(["R", "R"], before, after, [0.0, 1.0], [0.0, 0.0], np.eye(4), np.eye(4))
    with pytest.raises(ValueError, match=r"kinds\[1\]"):
        _core.KinematicChain.from_links(["R", "Q"], before, after, [1.0, 1.0], [0.0, 0.0], np.eye(4), np.eye(4))
    with pytest.raises(TypeError, match="cannot be pickled"):
        import pickle

        pickle.dumps(general)
