"""Tip sensors: the protocol, the direct sensor and the simulated OCT with quality gating, and
the robot side of the rig they share: transmission (per-move error, backlash), drift, clock."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import ilcrot
from ilcrot import _core
from ilcrot.sim import OctDrift, RigTiming, Transmission
from ilcrot.sim.sensors import DirectSensor, ScanRejected, SimulatedOct, TipSensor, default_oct_from_robot
from ilcrot.sim.transmission import JointTransmission

TRUTH = ilcrot.Robot.iriss(ilcrot.IrissErrors.default())
NOMINAL = ilcrot.Robot.iriss()
HOME = np.array(ilcrot.IRISS_HOME)


def test_both_sensors_are_tip_sensors() -> None:
    assert isinstance(DirectSensor(TRUTH), TipSensor)
    assert isinstance(SimulatedOct(TRUTH, NOMINAL), TipSensor)


def test_direct_sensor_is_the_true_tip_plus_seeded_noise() -> None:
    exact = DirectSensor(TRUTH, noise_um=0.0)
    np.testing.assert_array_equal(exact.measure(HOME), TRUTH.tip(HOME))
    a, b = DirectSensor(TRUTH, 5.0, seed=3), DirectSensor(TRUTH, 5.0, seed=3)
    np.testing.assert_array_equal(a.measure(HOME), b.measure(HOME))
    samples = np.array([a.measure(HOME) for _ in range(400)]) - TRUTH.tip(HOME)
    # seed 3: 4.96 µm; the estimate of sigma from 1200 draws has a standard error of 0.10 µm,
    # so 4.7-5.3 is a 3-sigma band around the 5 µm asked for
    assert 4.7 < samples.std() * 1e3 < 5.3


def test_simulated_oct_measures_the_true_tip_up_to_a_constant_registration_offset() -> None:
    # the ideal rig: no transmission error and no drift, so only the scanner and the
    # registration are left between the true tip and the measured one
    oct_ = SimulatedOct(TRUTH, NOMINAL, seed=2).ideal()
    errs = []
    for k in range(6):
        q = HOME.copy()
        q[3] += np.radians(36.0 * k)
        errs.append(oct_.measure(q) - TRUTH.tip(q))
    errs_um = np.array(errs) * 1e3
    # the registration error shifts every tip alike; what varies is the extraction noise
    # seed 2: the offset is (2.1, 9.1, -10.4) µm, at most 10.6 µm on an axis (the set-up
    # registration's 10 µm and 0.05°); what varies between rolls is at most 0.68 µm
    assert np.abs(errs_um).max() < 32.0
    assert np.abs(errs_um - errs_um.mean(axis=0)).max() < 2.0
    assert oct_.stats.scans >= 6 and oct_.stats.rejected == 0


def test_a_tool_out_of_view_is_reported_not_used() -> None:
    # a "true" robot yawed by 0.5 rad: its tip is ~8 mm from where the nominal model puts it
    far = ilcrot.Robot.iriss(ilcrot.IrissErrors(joint_offsets=(0.5, 0.0, 0.0, 0.0)))
    oct_ = SimulatedOct(far, NOMINAL, seed=0, max_retries=1)
    with pytest.raises(ScanRejected, match="no trustworthy tip"):
        oct_.measure(HOME)
    assert oct_.stats.rejected == 1 and oct_.stats.reasons


def test_a_scan_failing_the_radius_check_is_rejected() -> None:
    # the expected tool is not the one in view
    oct_ = SimulatedOct(TRUTH, NOMINAL, seed=0, radius_um=100.0, expected_radius_um=200.0, max_retries=2)
    with pytest.raises(ScanRejected, match="radius"):
        oct_.measure(HOME)


def test_bad_sensor_arguments_name_the_argument() -> None:
    with pytest.raises(ValueError, match="^noise_um"):
        DirectSensor(TRUTH, noise_um=-1.0)
    with pytest.raises(TypeError, match="^truth"):
        DirectSensor("robot")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="^q"):
        DirectSensor(TRUTH).measure(np.zeros(3))
    with pytest.raises(ValueError, match="^shape"):
        SimulatedOct(TRUTH, NOMINAL, shape=(8, 8, 8))
    with pytest.raises(ValueError, match="^voxel_um"):
        SimulatedOct(TRUTH, NOMINAL, voxel_um=(1.0, -1.0, 1.0))
    with pytest.raises(ValueError, match="^oct_from_robot"):
        SimulatedOct(TRUTH, NOMINAL, oct_from_robot=np.eye(3))
    t = default_oct_from_robot()
    np.testing.assert_allclose(t[:3, :3] @ t[:3, :3].T, np.eye(3), atol=1e-12)


# -- the robot side of the rig: transmission, drift, clock ----------------------------------
def _python_rodrigues(rotvec: np.ndarray) -> np.ndarray:
    """The Python the core's rotation replaced (kept here as its reference)."""
    angle = float(np.linalg.norm(rotvec))
    if angle == 0.0:
        return np.eye(3)
    k = rotvec / angle
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * kx + (1.0 - math.cos(angle)) * (kx @ kx)


def test_the_core_rotation_is_the_python_rodrigues_it_replaced_and_scipys() -> None:
    rng = np.random.default_rng(5)
    for v in [np.zeros(3), *rng.normal(0, 1.5, (50, 3)), np.array([1e-12, 0.0, 0.0])]:
        r = _core.rotation_from_rotvec(v)
        np.testing.assert_allclose(r, _python_rodrigues(v), atol=1e-15)  # 2e-16 achieved
        np.testing.assert_allclose(r, Rotation.from_rotvec(v).as_matrix(), atol=1e-14)
    with pytest.raises(ValueError, match="^rotvec"):
        _core.rotation_from_rotvec(np.array([np.nan, 0.0, 0.0]))


def test_repeated_scans_without_moving_see_the_same_joint_error_and_each_move_a_fresh_one() -> None:
    rig = Transmission(backlash=(0.0,) * 4)
    sensor = DirectSensor(TRUTH, noise_um=0.0, seed=1, transmission=rig)
    first = sensor.measure(HOME)
    assert (sensor.measure(HOME) == first).all() and sensor.stats.moves == 1
    other = HOME + np.array([1e-3, 0.0, 0.0, 0.0])
    tips = []
    for _ in range(300):
        sensor.measure(other)
        tips.append(sensor.measure(HOME))
    spread_um = np.linalg.norm(np.array(tips) - TRUTH.tip(HOME), axis=1) * 1e3
    # 0.25 mrad on yaw and pitch at 20 mm, 3 um on insertion: ~7 um RMS (7.1 achieved)
    assert 5.5 < np.sqrt(np.mean(spread_um**2)) < 9.0
    assert sensor.stats.moves == 601 and sensor.stats.scans == 602


def test_backlash_lands_a_joint_by_its_width_apart_from_the_two_sides() -> None:
    b = 8e-4
    joints = JointTransmission(Transmission(repeatability=(0.0,) * 4, backlash=(b, 0.0, 0.0, 0.0)))
    target = np.array(HOME)
    joints.move(target - 0.01)
    from_below = joints.move(target)
    joints.move(target + 0.01)
    from_above = joints.move(target)
    assert from_above[0] - from_below[0] == pytest.approx(b, rel=1e-9)
    assert from_below[0] == pytest.approx(target[0] - b / 2, rel=1e-12)
    # a reversal smaller than the play does not move the joint
    before = joints.move(target + 1e-4)
    assert before[0] == from_above[0]
    # approached from one side, it lands the same way every time
    lands = []
    for _ in range(5):
        joints.move(target - 0.01)
        lands.append(joints.move(target)[0])
    assert lands == [lands[0]] * 5


def test_an_ideal_transmission_lands_exactly_on_every_command() -> None:
    joints = JointTransmission(Transmission().ideal())
    rng = np.random.default_rng(0)
    for q in rng.normal(0, 0.3, (20, 4)):
        assert (joints.move(q) == q).all()
    assert Transmission().ideal().is_ideal and not Transmission().is_ideal


def test_the_drift_grows_with_the_scans_and_moves_of_the_clock() -> None:
    drift = OctDrift(linear_um_per_min=(0.3, 0.0, -0.3), random_walk_um_per_sqrt_min=0.0)
    timing = RigTiming(scan_time_s=3.0, move_time_s=1.0)
    sensor = DirectSensor(TRUTH, noise_um=0.0, seed=0, drift=drift, timing=timing)
    first = sensor.measure(HOME)
    for _ in range(19):
        sensor.measure(HOME)
    # 20 scans of 3 s and one move of 1 s: 61 s on the clock, 0.3 um/min for 60 s between the first and last
    assert sensor.stage.clock.now_s == pytest.approx(61.0)
    moved_um = (sensor.measure(HOME) - first) * 1e3
    np.testing.assert_allclose(moved_um, [0.3, 0.0, -0.3], atol=1e-9)


def test_the_random_walk_of_the_drift_spreads_as_the_square_root_of_time() -> None:
    ends = []
    for seed in range(200):
        sensor = DirectSensor(TRUTH, noise_um=0.0, seed=seed, drift=OctDrift(linear_um_per_min=(0.0,) * 3),
                              timing=RigTiming(scan_time_s=60.0, move_time_s=0.0))
        start = sensor.measure(HOME)
        for _ in range(15):
            end = sensor.measure(HOME)
        ends.append((end - start) * 1e3)
    # 0.4 um/sqrt(min) over 15 min: 1.55 um per axis (1.52 achieved)
    assert 1.2 < np.std(ends) < 1.9


def test_the_paper_rig_drifts_2_to_10_um_over_a_paper_length_session() -> None:
    sensor = DirectSensor(TRUTH, noise_um=0.0, seed=3, drift=OctDrift())
    start = sensor.measure(HOME)
    for _ in range(509):  # the paper's 510 scans, 2 s each, one move
        end = sensor.measure(HOME)
    assert 16.0 < sensor.stage.clock.now_s / 60.0 < 18.0
    assert 2.0 < np.linalg.norm(end - start) * 1e3 < 10.0  # 4.9 um achieved


def test_the_direct_sensor_takes_a_noise_per_axis() -> None:
    sensor = DirectSensor(TRUTH, noise_um=(8.0, 8.0, 4.0), seed=2)
    samples = (np.array([sensor.measure(HOME) for _ in range(2000)]) - TRUTH.tip(HOME)) * 1e3
    np.testing.assert_allclose(samples.std(axis=0), [8.0, 8.0, 4.0], rtol=0.08)  # ~2 % achieved
    with pytest.raises(ValueError, match="^noise_um"):
        DirectSensor(TRUTH, noise_um=(1.0, -1.0, 1.0))
    with pytest.raises(ValueError, match="^noise_um"):
        DirectSensor(TRUTH, noise_um=(1.0, 1.0))


def test_the_default_direct_sensor_is_the_true_tip_plus_noise_with_or_without_moves() -> None:
    a, b = DirectSensor(TRUTH, 3.0, seed=4), DirectSensor(TRUTH, 3.0, seed=4)
    for k in range(5):
        q = HOME + 0.01 * k
        b.move(q - 0.003)  # a motion without a scan draws nothing
        np.testing.assert_array_equal(a.measure(q), b.measure(q))


def test_every_source_of_the_rig_has_a_name_and_a_switch() -> None:
    oct_ = SimulatedOct(TRUTH, NOMINAL, seed=1)
    assert {"joint_repeatability", "joint_backlash", "oct_drift"} <= set(oct_.source_names())
    ideal = oct_.ideal()
    assert ideal.stage.transmission.is_ideal and ideal.stage.drift.is_ideal
    no_drift = oct_.without("oct_drift")
    assert no_drift.stage.drift.is_ideal and no_drift.stage.transmission == Transmission()
    only = oct_.only("joint_backlash")
    assert only.stage.transmission.repeatability == (0.0,) * 4 and only.stage.transmission.backlash == Transmission().backlash
    with pytest.raises(ValueError, match="^sources"):
        oct_.without("no_such_source")
    direct = DirectSensor(TRUTH, seed=0, transmission=Transmission(), drift=OctDrift())
    assert direct.ideal().stage.transmission.is_ideal and direct.without("joint_backlash").stage.drift == OctDrift()
    for name in ("transmission", "drift"):
        with pytest.raises(TypeError, match=f"^{name}"):
            DirectSensor(TRUTH, **{name: object()})  # type: ignore[arg-type]


def test_every_rig_value_is_declared_with_a_source() -> None:
    from ilcrot._internal.config import sources

    for cls in (Transmission, OctDrift, RigTiming):
        found = sources(cls())
        assert {f.name for f in dataclasses.fields(cls)} == {s.key for s in found}, cls
        assert all(s.source for s in found)


def test_a_rig_sensor_saved_mid_session_continues_bit_for_bit_through_json() -> None:
    def build() -> DirectSensor:
        return DirectSensor(TRUTH, noise_um=(8.0, 8.0, 4.0), seed=6, transmission=Transmission(), drift=OctDrift())

    a, b = build(), build()
    qs = [HOME + np.array([0.001 * k, -0.001 * k, 0.01 * k, 0.1 * k]) for k in range(12)]
    for q in qs[:6]:
        a.measure(q)
    b.set_state(json.loads(json.dumps(a.get_state())))
    for q in qs[6:]:
        a.move(q - 0.002)
        b.move(q - 0.002)
        np.testing.assert_array_equal(a.measure(q), b.measure(q))
