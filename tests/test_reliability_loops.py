"""Bad input and misbehaving hardware at the two ILC loops: a clean error naming the culprit
(``sensor``, ``servo`` or the argument) or a finite, correctly shaped result; never a crash, a
warning turned error, or a run that silently learned from garbage (see tests/_reliability.py).

The hardware seam is user code, so every kind of wrong answer of ``TipSensor.measure(q)`` and
``JointServo.run(u)`` is tried, from the first call or later in the run (tests/_loops.py).
Exceptions raised by that code itself propagate unchanged. Every finding of RELIABILITY.md's
L-list is fixed; its case here is an ordinary test.
"""

from __future__ import annotations

import dataclasses
import io
import math
from typing import Any

import numpy as np
import pytest
from _loops import (
    DYN_CONFIG, GRID, IDENT, NOMINAL, SENSOR_BENIGN, SENSOR_REFUSED, SERVO_BENIGN,
    SERVO_REFUSED, TRUTH, USER_EXCEPTIONS, FaultySensor, FaultyServo, designed_warnings_ignored,
    quiet, raising, reference,
)
from _reliability import check
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ilcrot import IrissErrors, Robot
from ilcrot.dynamic import ActuatorLimits, DynamicILC, DynamicILCConfig, DynamicProblem, Identification
from ilcrot.kinematic import KinematicAlgorithm, KinematicGrid, KinematicILC, KinematicProblem
from ilcrot.robot import IRISS_HOME
from ilcrot.sim.sensors import DirectSensor, check_tip
from ilcrot.sim.servo import SimulatedServo, iriss_servos

SETTINGS = settings(derandomize=True, database=None, max_examples=300, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
NAN, INF = math.nan, math.inf


# --- validators ------------------------------------------------------------------------------


def _kinematic_ok(k: int) -> Any:
    def validate(run: Any) -> None:
        # k updates, or fewer if the safety envelope stopped the run (an odd setting, e.g. a
        # noise of 1 nm against the sensor's 3 um: no scan agrees with its prediction)
        nd, nr = GRID.shape
        rounds = k + 1 if not run.stopped else run.q.shape[0]
        assert 1 <= rounds <= k + 1 and run.q.shape == (rounds, nd, nr, 4) and np.isfinite(run.q).all()
        # a skipped point's tip is NaN (never applied); nothing is infinite
        assert run.tips_mm.shape == (rounds, nd, nr, 3) and not np.isinf(run.tips_mm).any()
        assert len(run.rms_um) == rounds and all(math.isfinite(v) or run.stopped for v in run.rms_um + run.max_um)

    return validate


def _dynamic_ok(k: int, shape: tuple[int, int]) -> Any:
    def validate(res: Any) -> None:
        for arr in (res.commands, res.outputs, res.errors):
            assert arr.shape == (k + 1, *shape) and arr.dtype == np.float64 and np.isfinite(arr).all()
        assert res.max_error.shape == (k + 1, shape[0]) and np.isfinite(res.max_error).all()

    return validate


def _k_run(sensor: Any, algorithm: KinematicAlgorithm | None = None, k: int = 2, **problem: Any) -> Any:
    p = KinematicProblem(NOMINAL, sensor, **{"grid": GRID, "truth": TRUTH, **problem})
    return KinematicILC(p, algorithm or KinematicAlgorithm()).run(k)


def _d_run(servo: Any, config: DynamicILCConfig = DYN_CONFIG, k: int = 2, **problem: Any) -> Any:
    return DynamicILC(DynamicProblem(reference(), servo, **problem), config).run(k)


# --- the kinematic loop's sensor ---------------------------------------------------------------

SENSOR_FUZZED = {**SENSOR_REFUSED, **SENSOR_BENIGN}


@SETTINGS
@given(kind=st.sampled_from(sorted(SENSOR_FUZZED)), start=st.integers(1, 12), k=st.integers(1, 3), learn=st.booleans())
def test_kinematic_loop_names_the_sensor_for_every_wrong_answer(kind: str, start: int, k: int, learn: bool) -> None:
    alg = KinematicAlgorithm(scan_averages=1, reference_averages=1, learn_jacobian=learn)  # averaging: L2
    check(f"KinematicILC.run(sensor: {'benign' if kind in SENSOR_BENIGN else 'refused'})",
          quiet(_k_run), FaultySensor(SENSOR_FUZZED[kind], start), alg, k, names=["sensor"],
          must_succeed=kind in SENSOR_BENIGN, validate=_kinematic_ok(k))


@SETTINGS
@given(kind=st.sampled_from(sorted(SENSOR_FUZZED)),
       tip=st.lists(st.floats(-50, 50), min_size=3, max_size=3))
def test_check_tip_takes_three_real_numbers_and_names_the_sensor_otherwise(kind: str, tip: list[float]) -> None:
    """The check a loop (or a lab's own code) puts on a sensor's answer: ilcrot.sim.sensors.check_tip."""
    answer = SENSOR_FUZZED[kind](np.array(tip), 1)
    ok, out = check("sensors.check_tip", check_tip, answer, names=["sensor"], must_succeed=kind in SENSOR_BENIGN)
    assert ok == (kind in SENSOR_BENIGN), f"{kind}: {out!r}"
    if ok:
        assert out.shape == (3,) and out.dtype == np.float64 and np.isfinite(out).all()
        assert out is not answer


def test_direct_sensor_seed_is_checked() -> None:
    for seed in (-1, "1", 1.5, True, [-1]):
        assert not check("DirectSensor(seed)", DirectSensor, TRUTH, seed=seed, names=["seed"])[0]
    for seed in (0, 7, np.int64(3), 2**70):
        check("DirectSensor(seed)", DirectSensor, TRUTH, seed=seed, names=["seed"], must_succeed=True)


@pytest.mark.parametrize("kind", sorted(SENSOR_REFUSED))
def test_kinematic_loop_refuses_each_wrong_sensor_answer(kind: str) -> None:
    with pytest.raises((ValueError, TypeError), match=r"\bsensor\b"):
        quiet(_k_run)(FaultySensor(SENSOR_REFUSED[kind], start=5))


@pytest.mark.parametrize("kind", ["None", "shape (4,)", "shape (2,)", "empty"])
def test_a_wrong_answer_among_averaged_scans_names_the_sensor(kind: str) -> None:
    with pytest.raises((ValueError, TypeError), match=r"\bsensor\b"):
        quiet(_k_run)(FaultySensor(SENSOR_REFUSED[kind], start=2))  # the 2nd of the reference's 2 scans


@pytest.mark.parametrize("name", sorted(USER_EXCEPTIONS))
@pytest.mark.parametrize("start", [1, 7])
def test_kinematic_loop_lets_the_sensors_own_exceptions_through_unchanged(name: str, start: int) -> None:
    exc = USER_EXCEPTIONS[name]()
    with pytest.raises(type(exc)) as got:
        quiet(_k_run)(FaultySensor(raising(exc), start))
    assert got.value is exc


def test_a_sensor_that_writes_into_q_cannot_change_the_joint_table() -> None:
    class Clipping(FaultySensor):  # e.g. a driver that clips the request to its limits in place
        def measure(self, q: Any) -> Any:
            tip = super().measure(q)
            q[...] = 0.0
            return tip

    clean, dirty = quiet(_k_run)(FaultySensor()), quiet(_k_run)(Clipping())
    np.testing.assert_array_equal(dirty.q, clean.q)


@pytest.mark.parametrize("scale", [1e3, 1e6])
def test_a_sensor_in_micrometres_never_gets_joints_outside_the_servo_limits(scale: float) -> None:
    sensor = FaultySensor(lambda t, n: t * scale, start=1)
    try:
        quiet(_k_run)(sensor, k=3)
    except ValueError:
        pass  # refusing is fine; what matters is what was commanded before
    lo = np.array([p.position_min for p in iriss_servos()])
    hi = np.array([p.position_max for p in iriss_servos()])
    seen = np.array(sensor.seen)
    assert ((seen >= lo) & (seen <= hi)).all(), f"commanded {seen.min(axis=0)} .. {seen.max(axis=0)}"


# --- the kinematic loop's own arguments --------------------------------------------------------

G, B, O = "good", "bad", "odd"
#: field -> (values that must be accepted, values that must be refused by the constructor,
#: values that may go either way). Values that crash today are in K_ALGORITHM_OPEN (L5).
K_ALGORITHM: dict[str, tuple[list[Any], list[Any], list[Any]]] = {
    "learning_gain": ([0.5, 1.0, 1, np.float32(0.8)], [0.0, -1, NAN, INF, "1", None, True, 1j], [1e308, 5e-324, 1.99, 2.5]),
    "jacobian": (["central", "analytic"], ["Central", 3, None, ["central"]], []),
    "step": ([None, 1e-6, 1e-3], [0.0, -1.0, NAN, "x", True], [5e-324, 1e-13, 10.0]),
    "damping": ([0.0, 1e-2, 1.0], [-1, NAN, INF, "x", None], [1e308]),
    "condition_limit": ([1.0, 1e4, 1e308], [0.5, -1, NAN, INF, "x"], []),
    "inner_tolerance_mm": ([1e-9, 1e-3], [0.0, -1, NAN, "x"], [5e-324, 1e308]),
    "max_inner_iterations": ([1, 50], [0, -1, 1.5, True, "1", None], [2**63 - 1]),
    "learn_jacobian": ([True, False], [1, "yes", None], [np.bool_(True)]),
    "jacobian_pool_deg": ([0.0, 60.0, 1e308], [-1, NAN, INF, "x"], []),
    "jacobian_pool_mm": ([0.0, 0.3, 1e308], [-1, NAN, INF, "x"], []),
    "jacobian_prior": ([0.3, 1.0], [0.0, -1, NAN, "x"], [1e-3, 100.0]),
    "noise_um": ([None, 3.0, 0.5], [0.0, -1, NAN, "x"], [1e-3, 1e3]),
    "scan_averages": ([1, 2], [0, -1, 1.5, True, None], []),
    "reference_averages": ([None, 1, 3], [0, 1.5, True, "2"], []),
    "on_violation": (["warn", "raise"], ["x", None, 3], []),
    "approach": ([True, False], [1, "yes", None], []),
    "approach_step": ([(3e-3, 3e-3, 0.03, 0.01), [1e-3] * 4], [(0.0,) * 4, (-1e-3,) * 4, (NAN,) * 4, "x", (1e-3,) * 3, None], []),
    "reapproach": ([True, False], [1, None], []),
    "remeasure_reference": ([True, False], [0, "no"], []),
    "gain_schedule": (["constant", "stochastic"], ["Stochastic", None, 1], []),
    "floor_ratio": ([1.0, 3.0], [0.0, -1, NAN, INF, "x", None], [1e-300, 1e300]),
    "roll_smoothing": ([None, 0, 2], [-1, 1.5, True, "2", 21], []),
    "reference_line": ([True, False], [1, None], []),
    "max_updates": ([0, 4], [-1, 1.5, True, None], []),
    "floor_rounds": ([None, 1, 6], [0, 1.5, True, "6"], []),
}
#: Values that crash or blame the wrong name today (L5), with what they raise.
K_ALGORITHM_OPEN = [
    ("max_inner_iterations", 2**70),  # OverflowError: int too big to convert
    ("jacobian_pool_deg", 5e-324),  # RuntimeWarning: overflow encountered in divide
    ("jacobian_pool_mm", 5e-324),  # the same
    ("jacobian_prior", 5e-324),  # ZeroDivisionError
    ("jacobian_prior", 1e308),  # OverflowError (34, 'Numerical result out of range')
    ("noise_um", 1e200),  # the same
    ("noise_um", 5e-324),  # ValueError naming regularization_mm2 (a Rust argument)
    ("step", 1e308),  # ValueError: the nominal Jacobian is singular ... set a damping > 0
]


def _k_fields(cases: dict[str, Any], k: int = 1) -> Any:
    return quiet(lambda: _k_run(FaultySensor(), KinematicAlgorithm(**cases), k))


def test_every_kinematic_algorithm_field_takes_good_values_and_names_itself_for_bad_ones() -> None:
    for name, (good, bad, odd) in K_ALGORITHM.items():
        extra = {"jacobian": "central"} if name == "step" else {}
        for kind, values in ((G, good), (B, bad), (O, odd)):
            for v in values:
                names = [name, "learning_gain"] if kind == O else [name]  # a gain-breaking value: ConvergenceError
                ok, _ = check(f"KinematicAlgorithm field ({kind})", _k_fields({name: v, **extra}), names=names,
                              must_succeed=kind == G, validate=_kinematic_ok(1))
                assert kind != B or not ok, f"{name}={v!r} was accepted"


@SETTINGS
@given(picks=st.lists(st.sampled_from([(n, kind, v) for n, pools in K_ALGORITHM.items()
                                       for kind, vals in zip((G, B, O), pools) for v in vals]), min_size=2, max_size=3))
def test_kinematic_algorithm_field_combinations(picks: list[tuple[str, str, Any]]) -> None:
    fields = {n: v for n, _, v in picks}
    kinds = {n: kind for n, kind, _ in picks}
    clash = fields.get("jacobian") == "analytic" and fields.get("step") is not None
    check("KinematicAlgorithm fields (combined)", _k_fields(fields), names=[*fields, "learning_gain"],
          must_succeed=all(kinds[n] == G for n in fields) and not clash, validate=_kinematic_ok(1))


@pytest.mark.parametrize(("name", "value"), K_ALGORITHM_OPEN, ids=[f"{n}={v!r}" for n, v in K_ALGORITHM_OPEN])
def test_extreme_algorithm_values_are_named_errors_or_runs(name: str, value: Any) -> None:
    try:
        run = _k_fields({name: value}, 2)()  # 2 updates: the learned Jacobian's regularisation runs
    except (ValueError, TypeError) as exc:
        assert name in str(exc), str(exc)
    else:
        _kinematic_ok(2)(run)


K_PROBLEM: dict[str, tuple[list[Any], list[Any], list[Any]]] = {
    "home": ([IRISS_HOME, list(IRISS_HOME), np.asarray(IRISS_HOME, dtype=np.float32)],
             [None, "abcd", np.zeros(3), np.zeros(4) + 0j, [NAN] * 4, np.zeros((1, 4))], []),
    "grid": ([GRID, KinematicGrid((0.0,), (0.0, 30.0))], [None, "x", (0.0, 1.0)], []),
    "robot": ([NOMINAL, Robot.iriss(IrissErrors.default())],
              [None, "x", Robot.from_dh([{"type": "R", "a": 1.0}] * 3)], [Robot.from_dh([{"type": "P"}] * 4)]),
    "sensor": ([FaultySensor()], [None, object(), 3], []),
    "truth": ([None, TRUTH], ["x", 3], []),
}


def test_every_kinematic_problem_field_is_checked() -> None:
    for name, (good, bad, odd) in K_PROBLEM.items():
        for kind, values in ((G, good), (B, bad), (O, odd)):
            for v in values:
                fields = {"robot": NOMINAL, "sensor": FaultySensor(), "grid": GRID, "truth": TRUTH, name: v}
                run = quiet(lambda: KinematicILC(KinematicProblem(**fields), KinematicAlgorithm(on_violation="raise")).run(1))
                ok, _ = check(f"KinematicProblem field ({kind})", run, names=[name, "learning_gain"] if kind == O else [name],
                              must_succeed=kind == G, validate=None)
                assert kind != B or not ok, f"{name}={v!r} was accepted"


RUN_ARGS: dict[str, tuple[list[Any], list[Any]]] = {
    "iterations": ([0, 1, 2, np.int64(1), None], [-1, 1.5, "2", True]),
    "progress": ([None, io.StringIO()], []),
    "state": ([None], ["dir", 3]),
    "resume": ([False], [1, "yes", None, True]),  # True: needs a state
}


def test_kinematic_run_arguments_are_checked() -> None:
    for name, (good, bad) in RUN_ARGS.items():
        for kind, values in ((G, good), (B, bad)):
            for v in values:
                ilc = KinematicILC(KinematicProblem(NOMINAL, FaultySensor(), GRID, truth=TRUTH))
                ok, _ = check(f"KinematicILC.run({kind} argument)", quiet(ilc.run), **{"iterations": 1, name: v},
                              names=[name], must_succeed=kind == G)
                assert kind != B or not ok, f"{name}={v!r} was accepted"


@SETTINGS
@given(depth=st.lists(st.one_of(st.floats(-5, 5), st.sampled_from([NAN, INF, 1e308])), min_size=0, max_size=4),
       roll=st.lists(st.one_of(st.floats(-200, 200), st.sampled_from([NAN, -INF, 1e308])), min_size=0, max_size=5),
       dtype=st.sampled_from(["float64", "float64", "float32", "int64", "bool", "complex128", "str", "object"]),
       tidy=st.booleans())
def test_kinematic_grid_takes_increasing_finite_axes_only(depth: list[float], roll: list[float], dtype: str, tidy: bool) -> None:
    if tidy:  # half the time sorted and without repeats, so valid grids are drawn too
        depth, roll = sorted(set(depth)), sorted(set(roll))
    with np.errstate(all="ignore"):
        d, r = np.array(depth, dtype=np.float64).astype(dtype), np.array(roll, dtype=np.float64).astype(dtype)
    def valid(a: np.ndarray, n: int) -> bool:
        f = a.astype(np.float64) if a.dtype.kind in "iuf" else None
        return f is not None and f.size >= n and bool(np.isfinite(f).all() and (np.diff(f) > 0).all())
    check("KinematicGrid(depth_mm, roll_deg)", KinematicGrid, d, r, names=["depth_mm", "roll_deg"],
          must_succeed=valid(d, 1) and valid(r, 2))


@pytest.mark.parametrize("case", ["home ragged", "home 1e300", "grid 1e300", "grid ragged", "truth 3 joints", "progress=3"])
def test_problem_values_that_slip_through_are_named_errors(case: str) -> None:
    name = "depth_mm" if case == "grid ragged" else case.split()[0].split("=")[0]  # KinematicGrid's own argument
    with pytest.raises((ValueError, TypeError), match=rf"\b{name}\b"):
        with designed_warnings_ignored():
            if case == "home ragged":
                KinematicProblem(NOMINAL, FaultySensor(), GRID, home=[0.0, [1.0], 0.0, 0.0])
            elif case == "grid ragged":
                KinematicGrid([0.0, [1.0]], (0.0, 30.0))
            elif case == "progress=3":
                KinematicILC(KinematicProblem(NOMINAL, FaultySensor(), GRID)).run(1, progress=3)  # type: ignore[arg-type]
            else:
                kw: dict[str, Any] = {"home": [0.0, 1.0, 1e300, 0.0]} if case == "home 1e300" else (
                    {"grid": KinematicGrid((0.0, 1e300), (0.0, 30.0))} if case == "grid 1e300"
                    else {"truth": Robot.from_dh([{"type": "R", "a": 1.0}] * 3)})
                KinematicILC(KinematicProblem(NOMINAL, FaultySensor(), **{"grid": GRID, **kw})).run(1)


# --- the dynamic loop's servo ------------------------------------------------------------------

SERVO_FUZZED = {**SERVO_REFUSED, **SERVO_BENIGN}


@SETTINGS
@given(kind=st.sampled_from(sorted(SERVO_FUZZED)), start=st.integers(1, 4), k=st.integers(1, 2),
       method=st.sampled_from(["phase_only", "norm_optimal"]), limits=st.booleans(), aware=st.booleans())
def test_dynamic_loop_names_the_servo_for_every_wrong_answer(kind: str, start: int, k: int, method: str, limits: bool, aware: bool) -> None:
    cfg = dataclasses.replace(DYN_CONFIG, method=method, saturation_aware=aware)
    lim = tuple(ActuatorLimits.of(p) for p in iriss_servos()) if limits else None
    # scaled and constant answers are caught at identification (call 1); later they are plausible
    # positions that learning copes with or not, so the fault starts there for those kinds.
    first = 1 if kind in ("degrees for rad", "zeros", "constant", "int64 (truncated rad)", "int64 counts (1e-3 quantum)") else start
    check(f"DynamicILC.run(servo: {'benign' if kind in SERVO_BENIGN else 'refused'})", quiet(_d_run),
          FaultyServo(SERVO_FUZZED[kind], first), cfg, k, limits=lim, names=["servo"],
          must_succeed=kind in SERVO_BENIGN, validate=_dynamic_ok(k, (4, reference().shape[1])))


@pytest.mark.parametrize("kind", sorted(SERVO_REFUSED))
def test_dynamic_loop_refuses_each_wrong_servo_answer(kind: str) -> None:
    with pytest.raises((ValueError, TypeError), match=r"\bservo\b"):
        quiet(_d_run)(FaultyServo(SERVO_REFUSED[kind], start=1))


@pytest.mark.parametrize("name", sorted(USER_EXCEPTIONS))
@pytest.mark.parametrize("start", [1, 3])
def test_dynamic_loop_lets_the_servos_own_exceptions_through_unchanged(name: str, start: int) -> None:
    exc = USER_EXCEPTIONS[name]()
    with pytest.raises(type(exc)) as got:
        quiet(_d_run)(FaultyServo(raising(exc), start))
    assert got.value is exc


def test_a_servo_that_writes_into_u_or_reuses_its_buffer_cannot_change_the_run() -> None:
    class Sloppy:  # scribbles over its input, and hands back the same buffer every time
        def __init__(self) -> None:
            self.base, self.buf = SimulatedServo(seed=1), None

        def run(self, u: np.ndarray) -> np.ndarray:
            y = self.base.run(u)
            u[...] = 0.0
            self.buf = y if self.buf is None or self.buf.shape != y.shape else self.buf
            self.buf[...] = y
            return self.buf

    clean, sloppy = quiet(_d_run)(FaultyServo()), quiet(_d_run)(Sloppy())
    for a, b in ((clean.commands, sloppy.commands), (clean.outputs, sloppy.outputs), (clean.h, sloppy.h)):
        np.testing.assert_array_equal(a, b)
    assert not np.array_equal(sloppy.outputs[0], sloppy.outputs[-1])


# --- the dynamic loop's own arguments ----------------------------------------------------------

LIMITS = tuple(ActuatorLimits.of(p) for p in iriss_servos())
D_CONFIG: dict[str, tuple[list[Any], list[Any], list[Any]]] = {
    "learning_gain": ([0.5, 1, np.float32(0.7)], ["1", None, True, 1j, 0.0, -1.0, NAN, INF, [1.0]], [1e308, 5e-324, 3.0]),
    "taps": ([300, np.int64(400)], [2.5, "3", True, 0, -1, None, 400.0], [10**9, 2**70, 1]),
    "window": ([None, "blackmanharris"], ["x", 3, "Blackmanharris"], []),
    "cutoff_hz": ([None, 20.0, 50, 100.0], [0.0, -1.0, NAN, INF, "20", True, 1j], [1e308, 5e-324, 499.9, 500.0, 600.0]),
    "order": ([1, 2, 4], [0, -1, 2.5, True, None, "2"], [100, 2**70]),
    "method": (["phase_only", "norm_optimal"], [3, None, "x", ["phase_only"]], []),
    "rho": ([0.05, 1, 1e-3], ["x", None, 0.0, -1, NAN, INF, True], [1e308, 5e-324]),
    "saturation_aware": ([True, False, np.bool_(True)], ["yes", None, 1, 0.5], []),
    "position_margin": ([0.0, 0.002, 0.1], [-1.0, 0.5, 0.6, NAN, "x", 1e308, None], [0.49]),
    "rate_margin": ([0.0, 0.03, 0.5], [-1.0, 1.0, 2.0, NAN, "x", None], [0.999]),
    "align": ([True, False, np.bool_(False)], ["yes", None, 1, 0.5], []),
    "align_max_samples": ([0.5, 3.0, 10], [0.0, -1.0, NAN, INF, "3", None, True], [1000.0, 1e-300]),
    "align_window": ([0, 3, np.int64(5)], [-1, 2.5, "3", None, True], [10**6, 1]),
    "decreasing_gain": ([True, False], ["yes", None, 1], []),
    "floor_ratio": ([1.0, 2.0, 5], [0.0, -1.0, NAN, INF, "2", None, True], [1e6, 1e-300]),
    "min_gain": ([0.1, 0.2, 1.0], [0.0, -0.5, 1.5, NAN, "x", None, True], [1e-300]),
    "identification": ([IDENT], [None, "x", {}], []),
    "n_freq": ([2, 65, 2049], [0, 1, -1, 2.5, 2**70, 10**8, True], []),
}
D_IDENT: dict[str, tuple[list[Any], list[Any], list[Any]]] = {
    "step": ([None, (0.01, 0.01, 0.1, 0.05), [0.01] * 4, np.full(4, 0.01)],
             ["abcd", (0.0,) * 4, (NAN,) * 4, (1j,) * 4, 3.0, (True,) * 4, ()], [(1.0,), (0.01,) * 5, (-0.01,) * 4, (10.0,) * 4, (1e-300,) * 4]),
    "settle_s": ([0.0, 0.02, 0.1], [-1.0, NAN, "x", None, INF], [1e308, 1e5]),
    "duration_s": ([0.45, 0.5], [NAN, -1.0, 0.0, "x", None], [1e308, 1e6, 0.1]),
    "repeats": ([1, 2], [0, 1.5, "2", True, 2**70, None], []),
}
D_PROBLEM: dict[str, tuple[list[Any], list[Any], list[Any]]] = {
    "fs_hz": ([1000.0, 1000, 2000.0], ["1000", None, 0.0, -1.0, NAN, INF, True], [1e308, 5e-324, 10.0]),
    "limits": ([None, LIMITS, list(LIMITS)], ["abcd", (1, 2, 3, 4), 5], [(ActuatorLimits(-1.0, 1.0, 1.0),) * 4, LIMITS[:3]]),
    "names": ([None, ("a", "b", "c", "d")], [(1, 2, 3, 4), ("a",) * 4, "abcd", ("a", "b")], []),
    "units": ([None, ("rad", "rad", "mm", "rad")], [("deg",) * 4, "rad", (1,) * 4, ("rad",)], []),
    "servo": ([SimulatedServo(seed=2)], [None, object(), "servo"], []),
    "reference": ([reference().tolist(), reference().astype(np.float32), np.asfortranarray(reference())],
                  ["abc", reference() + 0j, [[1.0, 2.0], [3.0]], None, reference()[None], reference() * NAN,
                   reference() * 1e300, reference()[:, :1], reference() > 0], [reference()[:3], reference()[:, :8]]),
}
#: what an "odd" value may be refused as, besides its own name
RELATED = {"cutoff_hz": ["fs_hz"], "order": ["cutoff_hz", "reference"], "taps": ["identification.duration_s"],
           "fs_hz": ["identification.settle_s", "identification.duration_s", "cutoff_hz", "identification.step"],
           "limits": ["identification.step"], "step": ["servo"], "reference": ["limits", "names", "units", "identification.step"]}


def _dyn(config: dict[str, Any], ident: dict[str, Any], problem: dict[str, Any], k: int = 1) -> Any:
    def go() -> Any:
        cfg = DynamicILCConfig(**{"taps": 400, "n_freq": 65, "identification": Identification(
            **{"settle_s": 0.02, "duration_s": 0.45, "repeats": 1, **ident}), **config})
        kw = {"reference": reference(), "servo": SimulatedServo(seed=1), **problem}
        return DynamicILC(DynamicProblem(**kw), cfg).run(k)

    return quiet(go)


def test_every_dynamic_field_takes_good_values_and_names_itself_for_bad_ones() -> None:
    for where, pools in (("DynamicILCConfig", D_CONFIG), ("Identification", D_IDENT), ("DynamicProblem", D_PROBLEM)):
        for name, (good, bad, odd) in pools.items():
            label = f"identification.{name}" if where == "Identification" else name
            for kind, values in ((G, good), (B, bad), (O, odd)):
                for v in values:
                    parts: dict[str, dict[str, Any]] = {"DynamicILCConfig": {}, "Identification": {}, "DynamicProblem": {}}
                    parts[where][name] = v
                    names = [label, *RELATED.get(name, [])] if kind == O else [label]
                    ok, out = check(f"{where} field ({kind})", _dyn(parts["DynamicILCConfig"], parts["Identification"],
                                    parts["DynamicProblem"]), names=names, must_succeed=kind == G)
                    assert kind != B or not ok, f"{label}={v!r} was accepted"
                    if ok:
                        _dynamic_ok(1, out.commands.shape[1:])(out)


def test_dynamic_run_and_noise_floor_arguments_are_checked() -> None:
    ilc = DynamicILC(DynamicProblem(reference(), SimulatedServo(seed=1)), DYN_CONFIG)
    for kind, values in ((G, [0, 1, np.int64(1)]), (B, [-1, 1.5, "2", True, None])):
        for v in values:
            ok, _ = check(f"DynamicILC.run(iterations, {kind})", quiet(ilc.run), v, names=["iterations"], must_succeed=kind == G)
            assert kind != B or not ok
    for v in (3, "x", None):
        assert not check("DynamicILC.run(progress, bad)", quiet(ilc.run), 1, progress=v, names=["progress"])[0]
    problem = DynamicProblem(reference(), SimulatedServo())
    for args in ((None,), ({},), (problem, {}), (problem, "phase_only")):
        assert not check("DynamicILC(problem, config), bad", DynamicILC, *args, names=["problem", "config"])[0]
    cmd = reference()
    for kind, (command, repeats) in ((G, (cmd, 2)), (B, (cmd, 1)), (B, (cmd, 2.0)), (B, (cmd[:3], 2)),
                                     (B, (cmd + 0j, 2)), (B, (cmd * NAN, 2)), (B, ("x", 2)), (B, (cmd, 10**6))):
        ok, out = check(f"DynamicILC.noise_floor ({kind})", ilc.noise_floor, command, repeats,
                        names=["command", "repeats"], must_succeed=kind == G)
        assert kind != B or not ok
        if ok:
            assert out.shape == (4,) and np.isfinite(out).all()


@SETTINGS
@given(picks=st.lists(st.sampled_from([(w, n, kind, v) for w, pools in (("c", D_CONFIG), ("i", D_IDENT), ("p", D_PROBLEM))
                                       for n, ps in pools.items() for kind, vals in zip((G, B, O), ps) for v in vals]),
                      min_size=2, max_size=3))
def test_dynamic_field_combinations(picks: list[tuple[str, str, str, Any]]) -> None:
    parts: dict[str, dict[str, Any]] = {"c": {}, "i": {}, "p": {}}
    names: list[str] = []
    for w, n, _, v in picks:
        parts[w][n] = v
        names += [f"identification.{n}" if w == "i" else n, *RELATED.get(n, [])]
    # a good value may still be refused beside another one (taps=300 with duration_s=0.1, ...)
    check("dynamic fields (combined)", _dyn(parts["c"], parts["i"], parts["p"]), names=names)
