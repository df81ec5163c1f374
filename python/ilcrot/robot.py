"""Robot kinematics: serial chains from DH parameters, the IRISS model and its "true" twin.

Units are millimetres and radians. Joint vectors are ``(n,)`` for one pose and ``(m, n)`` for
``m`` poses; every result batches the same way, computed in Rust without a Python loop.

Frames of the IRISS (:meth:`Robot.iriss`): the base origin is the remote centre of motion
(RCM), ``z`` points up towards the OCT objective, so the OCT looks along ``-z`` and depth is
``-z_base``. The tool frame's origin is the needle tip and its ``z`` axis is the needle axis,
pointing shaft -> tip::

    pose = robot.pose(q)
    needle_axis = pose[:3, 2]          # unit, shaft -> tip, base frame
    tip = pose[:3, 3]                  # == robot.tip(q), mm

The module is over 400 lines because it is one public unit, ``ilcrot.robot``: the robot and
the error model it is built from, most of the length their parameters' documentation; the
numerics are in ``crates/ilc_core``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, fields
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ilcrot import _core
from ilcrot._internal.validate import real as _real
from ilcrot._internal.validate import reals

__all__ = ["IRISS_HOME", "IRISS_JOINT_MAX", "IRISS_JOINT_MIN", "IRISS_TIP_DISTANCE_MM", "IrissErrors", "Robot"]

#: Home pose ``(q1, q2, q3, q4)`` = ``(0 rad, pi/3 rad, 0 mm, 0 rad)``: the needle is 60 deg from
#: vertical, i.e. 30 deg below the OCT's en-face plane (elevation 30 deg), pointing towards
#: ``-x`` and down; far from the yaw singularity of a vertical needle (``q2 = 0``). Read-only.
IRISS_HOME: NDArray[np.float64] = np.array(_core.IRISS_HOME, dtype=np.float64)
IRISS_HOME.setflags(write=False)

#: Default distance (mm) from the RCM to the tip at ``q3 = 0``.
IRISS_TIP_DISTANCE_MM: float = float(_core.IRISS_TIP_DISTANCE_MM)

#: Joint limits of the IRISS (q1 rad, q2 rad, q3 mm, q4 rad): yaw ±30°, pitch 15-105°,
#: insertion -10..30 mm, roll ±360°. The kinematic ILC's safety envelope and the simulated
#: servos stop there.
IRISS_JOINT_MIN: tuple[float, float, float, float] = (math.radians(-30.0), math.radians(15.0), -10.0, math.radians(-360.0))
IRISS_JOINT_MAX: tuple[float, float, float, float] = (math.radians(30.0), math.radians(105.0), 30.0, math.radians(360.0))

_DH_KEYS = ("type", "theta", "d", "a", "alpha")

# Smallest central-difference step (ilc_core::jacobian::MIN_STEP): below it q + h and q - h
# round to the same value and the difference quotient is 0/0.
_MIN_STEP = 1e-12

# One standard deviation per component of IrissErrors.random (scale = 1), with its reason.
_RANDOM_SIGMA: dict[str, tuple[float, ...]] = {
    # Homing / encoder-index repeatability left after a DH calibration: ~0.1 deg on the arcs,
    # 30 um on the lead screw; the tool's roll zero is set by hand in its collet (~3 deg).
    "joint_offsets": (1.5e-3, 1.5e-3, 0.03, 0.05),
    # Machining and assembly of the RCM mechanism: axes miss the RCM by tens of um.
    "q1_axis_offset_mm": (0.025, 0.025),
    "q2_axis_offset_mm": (0.025, 0.025),
    # Lead-screw pitch tolerance and belt stretch, ~0.2 %.
    "q3_scale": (0.002,),
    # Collet radial runout (30 um) and angular runout of the tool in the roll stage (0.3 deg,
    # 100 um at 20 mm).
    "q4_axis_offset_mm": (0.03, 0.03),
    "q4_axis_tilt_rad": (5e-3, 5e-3),
    # Needle bend: thin cannulae on a 20 mm shaft bend by 100-300 um; the tip tangent of a
    # circular bend turns by 2e/L (~0.015 rad).
    "tool_tip_offset_mm": (0.15, 0.15),
    "tool_tilt_rad": (0.01, 0.01),
}


@dataclass(frozen=True)
class IrissErrors:
    """Kinematic errors of a real IRISS that its nominal model misses (mm, rad).

    All zero (``q3_scale`` = 1) is the nominal robot exactly. The true robot is
    ``T(q) = Π (A_i M_i(s_i q_i + o_i) B_i) · tool`` with these errors inserted as rigid factors
    (see ``crates/ilc_core/src/iriss.rs``).

    Attributes
    ----------
    joint_offsets : tuple of 4 float
        Joint zero offsets ``o_i`` of q1..q4 in (rad, rad, mm, rad): a joint commanded to ``q``
        sits at ``s q + o``.
    q1_axis_offset_mm : tuple of 2 float
        ``(x, y)`` displacement (mm, base frame) of the yaw axis from the RCM.
    q2_axis_offset_mm : tuple of 2 float
        Displacement (mm) of the pitch axis from the RCM, perpendicular to itself, in the pitch
        joint frame's ``(x, y)``.
    q3_scale : float
        Scale of the insertion joint (dimensionless, 1 = perfect).
    q4_axis_offset_mm : tuple of 2 float
        ``(x, y)`` offset (mm) of the tool axis from the roll (q4) axis at the roll stage.
    q4_axis_tilt_rad : tuple of 2 float
        Tilt (rad) of the tool axis relative to the roll axis, about the roll frame's ``x`` then
        ``y``, pivoting at the roll stage (``q3`` beyond the RCM).
    tool_tip_offset_mm : tuple of 2 float
        Eccentric tip of a bent tool: offset ``e`` (mm) perpendicular to the tool axis, in the
        tool's ``(x, y)``.
    tool_tilt_rad : tuple of 2 float
        Tilt ``beta`` (rad) of the tip's tangent about the tool ``x`` then ``y``: turns the
        needle axis (``pose[:3, 2]``) without moving the tip.
    """

    joint_offsets: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    q1_axis_offset_mm: tuple[float, float] = (0.0, 0.0)
    q2_axis_offset_mm: tuple[float, float] = (0.0, 0.0)
    q3_scale: float = 1.0
    q4_axis_offset_mm: tuple[float, float] = (0.0, 0.0)
    q4_axis_tilt_rad: tuple[float, float] = (0.0, 0.0)
    tool_tip_offset_mm: tuple[float, float] = (0.0, 0.0)
    tool_tilt_rad: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "q3_scale":
                if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
                    raise TypeError(f"q3_scale: expected a real number, got {value!r}")
                if not math.isfinite(value) or value == 0:
                    raise ValueError(f"q3_scale: expected a finite non-zero scale, got {value!r}")
                object.__setattr__(self, f.name, float(value))
            else:
                n = len(_RANDOM_SIGMA[f.name])
                object.__setattr__(self, f.name, reals(f.name, value, n))

    @classmethod
    def zero(cls) -> IrissErrors:
        """No error: the true robot equals the nominal one."""
        return cls()

    @classmethod
    def default(cls) -> IrissErrors:
        """The default true robot: 850 um peak tip excursion over a 180 deg roll at
        :data:`IRISS_HOME` with the default tip distance, as the paper measured.

        Mostly a bent needle (e = 200 um, tangent tilt 2e/L) and a 0.55 deg tool tilt in the
        roll collet, plus RCM misses, homing offsets and a 0.3 % lead-screw scale error.
        """
        values: dict[str, Any] = dict(_core.iriss_default_errors())
        return cls(**values)

    @classmethod
    def random(cls, seed: int, scale: float = 1.0) -> IrissErrors:
        """Errors drawn from independent normal distributions, deterministically from ``seed``.

        One standard deviation per component (``scale`` = 1): joint offsets 1.5 mrad, 1.5 mrad,
        30 um, 50 mrad (homing repeatability; the roll zero set by hand); RCM misses 25 um
        (machining and assembly); q3 scale 0.2 % (lead-screw pitch); tool offset in the collet
        30 um and tilt 5 mrad (runout); tip eccentricity 150 um and tangent tilt 10 mrad
        (needle bend). The resulting peak roll excursion is typically 0.2-1 mm, the paper's
        range of starting errors. Draw order: the fields in declaration order, each component
        in order, one ``rng.standard_normal`` per component.

        Parameters
        ----------
        seed : int
            Seed of ``numpy.random.default_rng``; same seed, same errors.
        scale : float, default 1.0
            Multiplies every deviation (0 gives :meth:`zero`).
        """
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
            raise TypeError(f"seed: expected an int, got {seed!r}")
        if isinstance(scale, bool) or not isinstance(scale, (int, float, np.floating, np.integer)):
            raise TypeError(f"scale: expected a real number, got {scale!r}")
        if seed < 0:
            raise ValueError(f"seed: expected a non-negative int, got {seed!r}")
        if not (math.isfinite(scale) and scale >= 0):
            raise ValueError(f"scale: expected a finite non-negative factor, got {scale!r}")
        rng = np.random.default_rng(seed)
        values: dict[str, Any] = {}
        for f in fields(cls):
            sigma = np.asarray(_RANDOM_SIGMA[f.name])
            draw = scale * sigma * rng.standard_normal(sigma.shape)
            values[f.name] = 1.0 + float(draw[0]) if f.name == "q3_scale" else tuple(draw)
        try:
            return cls(**values)
        except ValueError as exc:  # a huge scale overflows a draw, or zeroes q3_scale
            raise ValueError(f"scale: {scale!r} gives unusable errors ({exc})") from exc

    def as_dict(self) -> dict[str, Any]:
        """The fields as a plain dict (tuples and floats), e.g. for JSON."""
        return asdict(self)


def _asarray(name: str, value: Any) -> NDArray[Any]:
    """``np.asarray(value)``, with numpy's own error for ragged nesting renamed to ``name``."""
    try:
        return np.asarray(value)
    except ValueError as exc:
        raise ValueError(f"{name}: expected a rectangular array of real numbers ({exc})") from exc


def _transform(name: str, value: Any) -> NDArray[np.float64]:
    if value is None:
        return np.eye(4)
    if not isinstance(value, np.ndarray) and hasattr(value, "A"):  # spatialmath SE3
        value = value.A
    arr = _asarray(name, value)
    if arr.dtype.kind not in "iuf":
        raise TypeError(f"{name}: expected a 4 x 4 real array, got {arr.dtype}")
    if arr.shape != (4, 4):
        raise ValueError(f"{name}: expected shape (4, 4), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name}: expected finite values")
    return np.ascontiguousarray(arr, dtype=np.float64)


class Robot:
    """A serial robot: pose, tip and position Jacobian, batched over poses (mm, rad).

    Build one with :meth:`from_dh` or :meth:`iriss`. The tip is the tool frame origin:
    ``robot.tip(q) == robot.pose(q)[:3, 3]``; for the IRISS ``robot.pose(q)[:3, 2]`` is the
    needle axis pointing shaft -> tip.
    """

    __slots__ = ("_chain", "_spec")

    def __init__(self, chain: _core.KinematicChain, _spec: tuple[Any, ...] | None = None) -> None:
        if not isinstance(chain, _core.KinematicChain):
            raise TypeError("chain: expected an ilcrot._core.KinematicChain; use Robot.from_dh or Robot.iriss")
        self._chain = chain
        # How to rebuild this robot (classmethod name and arguments): makes it picklable, so
        # it can travel to worker processes (multiprocessing, Dask).
        self._spec = _spec

    def __reduce__(self) -> tuple[Any, ...]:
        if self._spec is None:
            raise TypeError("this Robot was built from a raw chain and cannot be pickled")
        return (_rebuild, self._spec)

    @classmethod
    def from_dh(
        cls,
        links: Sequence[Mapping[str, Any]],
        convention: Literal["standard", "modified"] = "standard",
        tool: ArrayLike | None = None,
        base: ArrayLike | None = None,
    ) -> Robot:
        """A robot from Denavit-Hartenberg parameters.

        Parameters
        ----------
        links : sequence of dict
            One dict per link: ``{"type": "R" | "P", "theta": rad, "d": mm, "a": mm,
            "alpha": rad}``. ``"type"`` is required; a missing ``theta``, ``d``, ``a`` or
            ``alpha`` is 0. Revolute: ``theta_i = theta + q_i``; prismatic: ``d_i = d + q_i``.
            Other keys are errors.
        convention : {"standard", "modified"}
            ``"standard"``: ``Rz(theta) Tz(d) Tx(a) Rx(alpha)``; ``"modified"`` (Craig):
            ``Rx(alpha) Tx(a) Rz(theta) Tz(d)``.
        tool, base : (4, 4) array or spatialmath SE3, optional
            Rigid transforms; ``tool`` follows the last link (its origin is the tip), ``base``
            precedes the first. Identity when omitted.

        Raises
        ------
        TypeError
            ``links`` is not a sequence of dicts, or a value has the wrong type.
        ValueError
            Unknown key, bad joint type, non-finite value, empty ``links``, or a transform that
            is not rigid; the message names the link index and key.
        """
        if isinstance(links, (str, bytes, Mapping)) or not isinstance(links, Sequence):
            raise TypeError(f"links: expected a sequence of dicts, got {type(links).__name__}")
        if len(links) == 0:
            raise ValueError("links: expected at least one link, got none")
        if not isinstance(convention, str) or convention not in ("standard", "modified"):
            raise ValueError(f"convention: expected 'standard' or 'modified', got {convention!r}")
        cols: dict[str, list[Any]] = {k: [] for k in _DH_KEYS}
        for i, link in enumerate(links):
            if not isinstance(link, Mapping):
                raise TypeError(f"links[{i}]: expected a dict, got {type(link).__name__}")
            unknown = set(link) - set(_DH_KEYS)
            if unknown:
                raise ValueError(f"links[{i}]: unknown key(s) {sorted(map(str, unknown))}; expected {list(_DH_KEYS)}")
            if "type" not in link:
                raise ValueError(f"links[{i}]: missing key 'type' ('R' or 'P')")
            kind = link["type"]
            if not isinstance(kind, str):
                raise TypeError(f"links[{i}]['type']: expected 'R' or 'P', got {kind!r}")
            if kind not in ("R", "P"):
                raise ValueError(f"links[{i}]['type']: expected 'R' or 'P', got {kind!r}")
            cols["type"].append(kind)
            for key in _DH_KEYS[1:]:
                cols[key].append(_real(f"links[{i}][{key!r}]", link.get(key, 0.0)))
        chain = _core.KinematicChain.from_dh(
            cols["type"],
            cols["theta"],
            cols["d"],
            cols["a"],
            cols["alpha"],
            convention == "modified",
            _transform("base", base),
            _transform("tool", tool),
        )
        clean = [{"type": t, "theta": th, "d": d, "a": a, "alpha": al} for t, th, d, a, al in zip(*cols.values())]
        return cls(chain, ("from_dh", clean, convention, _transform("tool", tool), _transform("base", base)))

    @classmethod
    def iriss(cls, errors: IrissErrors | None = None, tip_distance_mm: float = IRISS_TIP_DISTANCE_MM) -> Robot:
        """The IRISS: nominal when ``errors`` is None, else the "true" robot with ``errors``.

        Joints: q1 yaw (rad), q2 pitch (rad), q3 insertion (prismatic, mm), q4 tool roll (rad),
        all axes through the RCM at the base origin; the tip sits ``tip_distance_mm + q3``
        beyond the RCM along the needle. With ``q1 = 0`` the needle direction is
        ``(-sin q2, 0, -cos q2)``.
        """
        if errors is not None and not isinstance(errors, IrissErrors):
            raise TypeError(f"errors: expected ilcrot.IrissErrors or None, got {type(errors).__name__}")
        dist = _real("tip_distance_mm", tip_distance_mm)
        payload = None if errors is None else {k: list(v) if isinstance(v, tuple) else v for k, v in errors.as_dict().items()}
        return cls(_core.KinematicChain.iriss(dist, payload), ("iriss", errors, dist))

    @property
    def n_joints(self) -> int:
        """Number of joints."""
        return int(self._chain.n_joints)

    @property
    def joint_types(self) -> tuple[str, ...]:
        """Joint kinds from the base: ``"R"`` (revolute, rad) or ``"P"`` (prismatic, mm)."""
        return tuple(self._chain.joint_types)

    def __repr__(self) -> str:
        return f"Robot({self._chain!r}, n_joints={self.n_joints})"

    def _q(self, q: ArrayLike) -> tuple[NDArray[np.float64], bool]:
        if isinstance(q, (str, bytes)):
            raise TypeError(f"q: expected an array of joint values, got {type(q).__name__}")
        arr = _asarray("q", q)
        if arr.dtype.kind not in "iuf":
            raise TypeError(f"q: expected real joint values, got dtype {arr.dtype}")
        n = self.n_joints
        if arr.ndim == 1 and arr.shape[0] == n:
            return np.ascontiguousarray(arr[None, :], dtype=np.float64), True
        if arr.ndim == 2 and arr.shape[1] == n:
            return np.ascontiguousarray(arr, dtype=np.float64), False
        raise ValueError(f"q: expected shape ({n},) or (m, {n}), got {arr.shape}")

    def pose(self, q: ArrayLike) -> NDArray[np.float64]:
        """Tool pose(s) in the base frame: ``(n,)`` -> ``(4, 4)``, ``(m, n)`` -> ``(m, 4, 4)``."""
        q2, single = self._q(q)
        out = self._chain.poses(q2)
        return out[0] if single else out

    def tip(self, q: ArrayLike) -> NDArray[np.float64]:
        """Tip (tool frame origin, mm, base frame): ``(n,)`` -> ``(3,)``, ``(m, n)`` -> ``(m, 3)``."""
        q2, single = self._q(q)
        out = self._chain.tips(q2)
        return out[0] if single else out

    def _method(self, method: str, step: ArrayLike | None) -> tuple[bool, list[float] | None]:
        if not isinstance(method, str) or method not in ("analytic", "central"):
            raise ValueError(f"method: expected 'analytic' or 'central', got {method!r}")
        if step is None:
            return method == "central", None
        if method != "central":
            raise ValueError("step: only used with method='central'")
        arr = _asarray("step", step)
        if arr.dtype.kind not in "iuf":
            raise TypeError(f"step: expected a positive number or {self.n_joints} of them, got {arr.dtype}")
        if arr.ndim == 0:
            arr = np.full(self.n_joints, float(arr))
        if arr.shape != (self.n_joints,):
            raise ValueError(f"step: expected a scalar or shape ({self.n_joints},), got {arr.shape}")
        if not (np.isfinite(arr).all() and (arr >= _MIN_STEP).all()):
            raise ValueError(f"step: expected finite steps >= {_MIN_STEP:g}, got {arr!r}")
        return True, [float(v) for v in arr]

    def jacobian(
        self,
        q: ArrayLike,
        method: Literal["analytic", "central"] = "analytic",
        step: ArrayLike | None = None,
    ) -> NDArray[np.float64]:
        """Position Jacobian ``d tip / d q`` in the base frame (mm/rad, mm/mm).

        Parameters
        ----------
        q : (n,) or (m, n) array
            Joint values.
        method : {"analytic", "central"}
            ``"analytic"``: ``s z_i x (p_tip - p_i)`` (revolute), ``s z_i`` (prismatic).
            ``"central"``: the paper's ``(FK(q + dq_i) - FK(q - dq_i)) / (2 dq_i)``.
        step : float or (n,) array, optional
            Central-difference step per joint (rad or mm). Default
            ``cbrt(eps) * max(1, |q_i|)`` (~6e-6), which balances the O(h^2) truncation error
            against the O(eps/h) rounding error.

        Returns
        -------
        (3, n) or (m, 3, n) array
        """
        central, steps = self._method(method, step)
        q2, single = self._q(q)
        out = self._chain.jacobians(q2, central, steps)
        return out[0] if single else out

    def tip_and_jacobian(
        self,
        q: ArrayLike,
        method: Literal["analytic", "central"] = "analytic",
        step: ArrayLike | None = None,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(tip(q), jacobian(q, method, step))`` from one pass (the kinematic ILC's inner loop)."""
        central, steps = self._method(method, step)
        q2, single = self._q(q)
        tips, jac = self._chain.tips_jacobians(q2, central, steps)
        return (tips[0], jac[0]) if single else (tips, jac)

    def _roll_joint(self, joint: int | None) -> int:
        if joint is None:
            joint = self.n_joints - 1
        if isinstance(joint, bool) or not isinstance(joint, (int, np.integer)):
            raise TypeError(f"joint: expected an int, got {joint!r}")
        if not -self.n_joints <= joint < self.n_joints:
            raise ValueError(f"joint: expected an index in [-{self.n_joints}, {self.n_joints}), got {joint}")
        joint = int(joint) % self.n_joints
        if self.joint_types[joint] != "R":
            raise ValueError(f"joint: joint {joint} is prismatic; a roll needs a revolute joint")
        return joint

    def roll_excursion(
        self, q: ArrayLike, range_rad: float = math.pi, joint: int | None = None
    ) -> float | NDArray[np.float64]:
        """Peak tip displacement (mm) when ``joint`` (default: the last, the IRISS roll q4)
        turns by ``r`` in ``[0, range_rad]`` from ``q``: ``max_r |tip(q + r e_j) - tip(q)|``.

        Exact, not sampled: the tip moves on a circle of radius ``rho`` (its distance to the
        joint axis), so the peak is ``2 rho sin(min(|s| range, pi) / 2)``. ``(n,)`` -> float,
        ``(m, n)`` -> ``(m,)``. Multiply by 1000 for micrometres.
        """
        j = self._roll_joint(joint)
        rng = _real("range_rad", range_rad)
        if rng < 0:
            raise ValueError(f"range_rad: expected a non-negative roll range, got {rng}")
        q2, single = self._q(q)
        out = self._chain.roll_excursion(q2, j, rng)
        return float(out[0]) if single else out

    def roll_orbit(self, q: ArrayLike, roll_rad: ArrayLike, joint: int | None = None) -> NDArray[np.float64]:
        """Tips (mm) with ``joint`` (default: the last) turned by each of ``roll_rad`` from the
        single pose ``q`` (n,): ``(k,)`` rolls -> ``(k, 3)`` tips."""
        j = self._roll_joint(joint)
        q2, single = self._q(q)
        if not single:
            raise ValueError(f"q: expected shape ({self.n_joints},) for one pose, got {np.shape(q)}")
        rolls = _asarray("roll_rad", roll_rad)
        if rolls.dtype.kind not in "iuf":
            raise TypeError(f"roll_rad: expected real angles, got dtype {rolls.dtype}")
        if rolls.ndim != 1:
            raise ValueError(f"roll_rad: expected shape (k,), got {rolls.shape}")
        if not np.isfinite(rolls).all():
            raise ValueError(f"roll_rad: expected finite angles, got {rolls!r}")
        qs = np.repeat(q2, rolls.shape[0], axis=0)
        qs[:, j] += rolls
        return self.tip(qs)


def _rebuild(kind: str, *args: Any) -> Robot:
    """Unpickles a :class:`Robot` from the constructor call recorded in ``Robot._spec``."""
    if kind == "from_dh":
        return Robot.from_dh(*args)
    if kind == "iriss":
        return Robot.iriss(*args)
    raise ValueError(f"cannot rebuild a Robot from {kind!r}")
