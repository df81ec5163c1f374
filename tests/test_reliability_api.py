"""Bad input at every public entry of ilcrot.Robot and IrissErrors: a clean, named error or a
finite, correctly shaped result; never a panic or a crash (see tests/_reliability.py).

Random shapes, dtypes (int, float32, bool, complex, object, str), NaN, inf, huge values,
empty batches, Fortran order and strided views; seeded (``derandomize=True``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from _reliability import check, finite_shape
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import ilcrot
from ilcrot import IrissErrors, Robot

N_EXAMPLES = 300
SETTINGS = settings(
    derandomize=True,
    database=None,  # no replay of saved failures: every run tries exactly the same inputs
    max_examples=N_EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

SPECIAL = [math.nan, math.inf, -math.inf, 1e308, -1e308, 1e154, 0.0, -0.0, 5e-324, 1.0]
floats = st.one_of(
    st.floats(-10, 10),
    st.sampled_from(SPECIAL),
    st.floats(allow_nan=True, allow_infinity=True),
)
#: values a robot must accept: finite and of ordinary size (mm, rad)
SANE = 1e6

DTYPES = ["float64", "float32", "float16", "int64", "int8", "uint8", "bool", "complex128", "object", "str"]


def _robots() -> list[Robot]:
    return [
        Robot.iriss(),
        Robot.iriss(IrissErrors.default()),
        Robot.from_dh([{"type": "R", "a": 1.0}, {"type": "P", "alpha": 0.3}], convention="modified"),
        Robot.from_dh([{"type": "R", "d": 0.5, "a": 2.0, "alpha": 1.2}] * 7),
    ]


ROBOTS = _robots()


@st.composite
def arrays(draw: st.DrawFn, n: int) -> tuple[Any, bool]:
    """A q-like input and whether it is a valid joint array for ``n`` joints.

    Returns a numpy array (any dtype, any memory layout) or, sometimes, a nested list.
    """
    kind = draw(st.sampled_from(["one", "batch", "scalar", "3d", "wrong_n", "empty"]))
    m = draw(st.integers(0, 5))
    shape: tuple[int, ...] = {
        "one": (n,),
        "batch": (m, n),
        "scalar": (),
        "3d": (m, n, draw(st.integers(0, 3))),
        "wrong_n": draw(st.sampled_from([(n + 1,), (max(n - 1, 0),), (m, n + 2), (n, m + 7)])),
        "empty": (0, n),
    }[kind]
    dtype = draw(st.sampled_from(DTYPES))
    size = int(np.prod(shape, dtype=np.int64))
    values = draw(st.lists(floats, min_size=size, max_size=size))
    base = np.array(values, dtype=np.float64).reshape(shape)
    layout = draw(st.sampled_from(["C", "F", "strided", "list"]))
    if dtype == "str":
        arr: Any = base.astype(str)
    elif dtype == "object":
        arr = base.astype(object)
    else:
        with np.errstate(all="ignore"):
            arr = base.astype(dtype)
    if layout == "F":
        arr = np.asfortranarray(arr)
    elif layout == "strided" and arr.ndim >= 1:
        wide = np.repeat(arr, 2, axis=-1)
        arr = wide[..., ::2]
        assert not arr.flags.c_contiguous or arr.size <= 1
    elif layout == "list":
        arr = arr.tolist()
    as_f = np.asarray(arr)
    got = as_f.shape  # a list of an empty batch is (0,), not (0, n)
    valid_shape = got == (n,) or (len(got) == 2 and got[1] == n)
    valid = (
        valid_shape
        and as_f.dtype.kind in "iuf"
        and bool(np.isfinite(as_f.astype(np.float64)).all())
        and bool((np.abs(as_f.astype(np.float64)) < SANE).all())
    )
    return arr, valid


def _out_shape(q: Any, tail: tuple[int, ...]) -> tuple[int, ...]:
    shape = np.asarray(q).shape
    return tail if len(shape) == 1 else (shape[0], *tail)


@pytest.mark.parametrize("robot", ROBOTS, ids=lambda r: repr(r)[:40])
@SETTINGS
@given(data=st.data())
def test_pose_tip_jacobian_accept_good_q_and_name_q_otherwise(robot: Robot, data: st.DataObject) -> None:
    n = robot.n_joints
    q, valid = data.draw(arrays(n))
    check("Robot.pose", robot.pose, q, names=["q"], must_succeed=valid, validate=_v(q, (4, 4)))
    check("Robot.tip", robot.tip, q, names=["q"], must_succeed=valid, validate=_v(q, (3,)))
    for method in ("analytic", "central"):
        check(
            "Robot.jacobian",
            robot.jacobian,
            q,
            method=method,
            names=["q"],
            must_succeed=valid,
            validate=_v(q, (3, n)),
        )
    check(
        "Robot.tip_and_jacobian",
        robot.tip_and_jacobian,
        q,
        names=["q"],
        must_succeed=valid,
        validate=lambda out: (_v(q, (3,))(out[0]), _v(q, (3, n))(out[1])),
    )


def _v(q: Any, tail: tuple[int, ...]) -> Any:
    def validate(out: Any) -> None:
        finite_shape(_out_shape(q, tail))(out)

    return validate


steps = st.one_of(
    st.none(),
    floats,
    st.lists(floats, min_size=0, max_size=9),
    st.sampled_from(["abc", 1j, True, [1j, 1.0], object()]),
)
methods = st.one_of(st.sampled_from(["analytic", "central", "Central", "", "numeric"]), st.integers(), st.none())


@pytest.mark.parametrize("robot", ROBOTS[:3], ids=lambda r: repr(r)[:40])
@SETTINGS
@given(method=methods, step=steps, q_scale=st.floats(-3, 3))
def test_jacobian_method_and_step_are_checked(robot: Robot, method: Any, step: Any, q_scale: float) -> None:
    n = robot.n_joints
    q = np.full(n, q_scale)
    ok_method = isinstance(method, str) and method in ("analytic", "central")
    ok_step = step is None or (method == "central" and _steps_ok(step, n))
    check(
        "Robot.jacobian(method, step)",
        robot.jacobian,
        q,
        method=method,
        step=step,
        names=["method", "step"],
        must_succeed=ok_method and ok_step,
        validate=finite_shape((3, n)),
    )


def _steps_ok(step: Any, n: int) -> bool:
    try:
        a = np.asarray(step, dtype=np.float64)
    except (TypeError, ValueError):
        return False
    if np.asarray(step).dtype.kind not in "iuf":
        return False
    if a.ndim == 0:
        a = np.full(n, float(a))
    return a.shape == (n,) and bool(np.isfinite(a).all() and (a >= 1e-12).all() and (a < SANE).all())


@pytest.mark.parametrize("robot", ROBOTS, ids=lambda r: repr(r)[:40])
@SETTINGS
@given(data=st.data(), range_rad=st.one_of(floats, st.sampled_from(["x", None, True, 1j])), joint=st.one_of(st.none(), st.integers(-9, 9), st.sampled_from([1.0, "0", True])))
def test_roll_excursion_and_orbit(robot: Robot, data: st.DataObject, range_rad: Any, joint: Any) -> None:
    n = robot.n_joints
    q, valid = data.draw(arrays(n))
    jt = robot.joint_types
    ok_joint = joint is None and jt[-1] == "R" or (
        isinstance(joint, int) and not isinstance(joint, bool) and -n <= joint < n and jt[joint] == "R"
    )
    ok_range = isinstance(range_rad, float) and math.isfinite(range_rad) and 0 <= range_rad < SANE
    ok, out = check(
        "Robot.roll_excursion",
        robot.roll_excursion,
        q,
        range_rad=range_rad,
        joint=joint,
        names=["q", "range_rad", "joint"],
        must_succeed=valid and ok_joint and ok_range,
    )
    if ok:
        arr = np.asarray(out)
        assert arr.shape == _out_shape(q, ())
        assert np.isfinite(arr).all() and (arr >= 0).all()
    rolls = data.draw(st.one_of(st.lists(floats, max_size=6), st.sampled_from([[], "ab", [[0.1]], [1j], 0.3])))
    ok_rolls = (
        isinstance(rolls, list)
        and all(isinstance(r, float) and math.isfinite(r) and abs(r) < SANE for r in rolls)
        and not any(isinstance(r, list) for r in rolls)
    )
    single = valid and np.ndim(q) == 1
    check(
        "Robot.roll_orbit",
        robot.roll_orbit,
        q,
        rolls,
        joint=joint,
        names=["q", "roll_rad", "joint"],
        must_succeed=single and ok_joint and ok_rolls,
        validate=finite_shape((len(rolls) if isinstance(rolls, list) else 0, 3)),
    )


link_values = st.one_of(floats, st.sampled_from(["1", None, [1.0], 1j, True, np.float32(2.0), np.int64(3)]))
link = st.dictionaries(
    st.sampled_from(["type", "theta", "d", "a", "alpha", "typ", "offset", 0]),
    st.one_of(st.sampled_from(["R", "P", "r", "X", 1]), link_values),
    max_size=6,
)
transforms = st.one_of(
    st.none(),
    st.just(np.eye(4)),
    st.just(np.eye(4)[:, ::-1].copy()),
    st.just(np.eye(3)),
    st.just(np.full((4, 4), np.nan)),
    st.just(np.eye(4, dtype=complex)),
    st.just(np.asfortranarray(np.diag([1.0, -1.0, -1.0, 1.0]))),
    st.just("eye"),
    st.just(np.eye(4) * 2),
)


def _link_ok(lk: dict[Any, Any]) -> bool:
    if set(lk) - {"type", "theta", "d", "a", "alpha"} or lk.get("type") not in ("R", "P"):
        return False
    for k, v in lk.items():
        if k == "type":
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
            return False
        if not (math.isfinite(v) and abs(v) < SANE):
            return False
    return True


@SETTINGS
@given(
    links=st.one_of(
        st.lists(link, max_size=5),
        st.lists(st.fixed_dictionaries({"type": st.sampled_from(["R", "P"])}, optional={"theta": floats, "d": floats, "a": floats, "alpha": floats}), min_size=1, max_size=6),
        st.sampled_from(["RR", None, 3, {"type": "R"}, [["R"]], [None]]),
    ),
    convention=st.sampled_from(["standard", "modified", "craig", None, ["standard"]]),
    tool=transforms,
    base=transforms,
)
def test_from_dh_names_the_bad_link_key_or_transform(links: Any, convention: Any, tool: Any, base: Any) -> None:
    good_t = [t is None or (isinstance(t, np.ndarray) and t.dtype.kind == "f" and t.shape == (4, 4) and np.isfinite(t).all() and np.allclose(t[:3, :3] @ t[:3, :3].T, np.eye(3)) and np.linalg.det(t[:3, :3]) > 0) for t in (tool, base)]
    valid = (
        isinstance(links, list)
        and len(links) > 0
        and all(isinstance(lk, dict) and _link_ok(lk) for lk in links)
        and convention in ("standard", "modified")
        and all(good_t)
    )
    ok, robot = check(
        "Robot.from_dh",
        Robot.from_dh,
        links,
        convention=convention,
        tool=tool,
        base=base,
        names=["links", "convention", "tool", "base"],
        must_succeed=valid,
    )
    if ok:
        n = robot.n_joints
        q = np.zeros((2, n))
        check("Robot.tip", robot.tip, q, names=["q"], validate=finite_shape((2, 3)))
        check("Robot.jacobian", robot.jacobian, q, names=["q"], validate=finite_shape((2, 3, n)))


error_values = st.one_of(
    floats,
    st.lists(floats, max_size=5),
    st.sampled_from(["ab", None, [[0.0, 0.0]], [0.0, [0.0]], 1j, [1j, 0.0], True, (0.0, 0.0)]),
)
FIELDS = [
    "joint_offsets",
    "q1_axis_offset_mm",
    "q2_axis_offset_mm",
    "q3_scale",
    "q4_axis_offset_mm",
    "q4_axis_tilt_rad",
    "tool_tip_offset_mm",
    "tool_tilt_rad",
]


@SETTINGS
@given(field=st.sampled_from(FIELDS), value=error_values, tip=st.one_of(floats, st.sampled_from(["20", None, True])))
def test_iriss_errors_and_tip_distance(field: str, value: Any, tip: Any) -> None:
    ok, errors = check("IrissErrors(...)", IrissErrors, **{field: value}, names=[field])
    ok_tip = isinstance(tip, float) and math.isfinite(tip) and 0 < tip < 1e3
    for e in ([errors] if ok else []) + [None]:
        ok_r, robot = check(
            "Robot.iriss",
            Robot.iriss,
            e,
            tip_distance_mm=tip,
            names=["tip_distance_mm", "errors", *FIELDS],
            must_succeed=ok_tip and e is None,
        )
        if ok_r:
            check(
                "Robot.tip",
                robot.tip,
                ilcrot.IRISS_HOME,
                names=["q"],
                validate=finite_shape((3,)),
            )


@SETTINGS
@given(
    seed=st.one_of(st.integers(-5, 2**70), st.sampled_from([1.5, "1", None, True])),
    scale=st.one_of(floats, st.sampled_from(["1", None, True, 1j])),
)
def test_iriss_errors_random(seed: Any, scale: Any) -> None:
    ok_seed = isinstance(seed, int) and not isinstance(seed, bool) and seed >= 0
    ok_scale = isinstance(scale, float) and math.isfinite(scale) and 0 <= scale <= 100
    ok, errors = check(
        "IrissErrors.random",
        IrissErrors.random,
        seed,
        scale,
        names=["seed", "scale"],
        must_succeed=ok_seed and ok_scale,
    )
    if ok:
        check(
            "Robot.iriss",
            Robot.iriss,
            errors,
            names=["errors", "tip_distance_mm", *FIELDS],
            must_succeed=scale <= 100,
        )


def test_overflowing_pose_is_a_value_error_naming_q_not_an_infinite_tip() -> None:
    robot = Robot.from_dh([{"type": "P", "d": 1e308}, {"type": "P", "d": 1e308}, {"type": "R", "a": 1.0}])
    for call in (robot.pose, robot.tip, robot.jacobian, lambda q: robot.jacobian(q, "central"), robot.roll_excursion):
        with pytest.raises(ValueError, match=r"^q: pose 0: the result is (inf|NaN)"):
            call(np.zeros(3))


def test_ragged_and_non_finite_inputs_name_their_argument() -> None:
    robot = Robot.iriss()
    with pytest.raises(ValueError, match="^q: "):
        robot.tip([0.0, [1.0], 0.0, 0.0])
    with pytest.raises(ValueError, match="^roll_rad: expected finite"):
        robot.roll_orbit(ilcrot.IRISS_HOME, [0.0, math.nan])
    with pytest.raises(ValueError, match="^joint_offsets: "):
        IrissErrors(joint_offsets=[0.0, [0.0]])  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="^seed: "):
        IrissErrors.random(-1)
    with pytest.raises(ValueError, match="^step: expected finite steps >= 1e-12"):
        robot.jacobian(ilcrot.IRISS_HOME, method="central", step=5e-324)  # (q+h)-(q-h) = 0: 0/0
    with pytest.raises(ValueError, match="^method: "):
        robot.jacobian(ilcrot.IRISS_HOME, method=np.array(["analytic", "central"]))  # type: ignore[arg-type]
