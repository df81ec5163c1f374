"""The hardware seam: what the two loops need from a robot and a scanner, and the checks the
loops put on the answers.

A lab swaps the simulation (:mod:`ilcrot.sim`) for its own rig by implementing two small
protocols:

* :class:`TipSensor`: ``measure(q) -> tip (3,) mm in the robot frame`` (move to ``q``, take an
  OCT volume, segment it, register it), optionally ``move(q)`` (a motion without a scan, e.g.
  to approach a point from one side; :func:`can_move`);
* :class:`JointServo`: ``run(u) -> y`` (command trajectories in, encoder trajectories out).

Both are user code, so the loops check every answer (:func:`check_tip`, :func:`servo_output`)
before they learn from it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ilcrot._internal.validate import MAX_ABS

__all__ = ["JointServo", "ScanRejected", "TipSensor", "can_move", "check_tip", "servo_output"]

Array = NDArray[np.float64]


#: Largest tip coordinate accepted from a sensor, mm (a physical length is far below it; as
#: in :mod:`ilcrot.experiments.metrics`, squares and differences of such values cannot overflow).
_MAX_TIP_MM = 1e150


@runtime_checkable
class TipSensor(Protocol):
    """Anything that measures the needle tip at joint values ``q``.

    ``measure(q)`` takes ``q`` (4,) = (q1 rad, q2 rad, q3 mm, q4 rad), moves the robot there
    (or assumes it is there), and returns the measured tip (3,) in mm in the robot frame.
    It raises ``ValueError`` (e.g. :class:`ScanRejected`) when it cannot give a trustworthy
    measurement. :func:`check_tip` is the check a loop puts on the answer.

    Optionally, ``move(q)`` commands a motion to ``q`` without a scan (it returns nothing). The
    kinematic ILC uses it to approach every point from one side, so that backlash lands the
    joints the same way each time; a sensor without it is measured all the same (the approach
    is then skipped). It is not part of this protocol's runtime check: see :func:`can_move`.
    """

    def measure(self, q: ArrayLike) -> NDArray[np.float64]: ...


def can_move(sensor: Any) -> bool:
    """Whether ``sensor`` has the optional ``move(q)`` of :class:`TipSensor`."""
    return callable(getattr(sensor, "move", None))


class ScanRejected(ValueError):
    """A scan stayed below the quality bar after every retry; the message says why."""


def _real_answer(what: str, value: Any, expected: str, unit: str) -> NDArray[Any]:
    """What user code returned as an array of real numbers, or an error starting ``what``."""
    try:
        raw = np.asarray(value)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{what} must return {expected}; it returned a ragged sequence ({exc})") from exc
    if raw.dtype.kind not in "iuf":
        raise TypeError(f"{what} must return real numbers ({unit}), got {type(value).__name__} of dtype {raw.dtype}")
    return raw


def check_tip(value: Any) -> NDArray[np.float64]:
    """What a :class:`TipSensor`'s ``measure(q)`` returned, checked: a new (3,) float64 array.

    The sensor is user code (a lab's scanner pipeline), so the loop checks its answer before it
    learns from it: ``TypeError`` for anything but real numbers (None, str, complex, bool,
    dict, ...), ``ValueError`` for a ragged sequence, the wrong shape, NaN, ±inf or a value
    beyond 1e150 mm. Every message starts with ``sensor:``.
    """
    what = "sensor: measure(q)"
    raw = _real_answer(what, value, "3 numbers (mm)", "mm")
    if raw.shape != (3,):
        raise ValueError(f"{what} must return the tip as shape (3,) (mm, robot frame), got shape {raw.shape}")
    tip = np.array(raw, dtype=np.float64)
    if not np.isfinite(tip).all():
        raise ValueError(f"{what} must return 3 finite values (mm), got {tip.tolist()}")
    if np.abs(tip).max() > _MAX_TIP_MM:
        raise ValueError(f"{what} returned {tip.tolist()}: not a physical position (|x| <= {_MAX_TIP_MM:g} mm)")
    return tip


@runtime_checkable
class JointServo(Protocol):
    """What the dynamic ILC needs from a robot: run a command trajectory, return the encoders.

    ``run(u)`` takes commands of shape (n_joints, n_samples) at the servo's sampling rate
    (rad / mm) and returns the measured joint trajectories of the same shape. The dynamic ILC
    hands it a copy (it may write into ``u``), copies and checks the answer
    (:func:`servo_output`: real, finite, ``u``'s shape), and lets the
    servo's own exceptions through unchanged.
    """

    def run(self, u: Array) -> Array:  # pragma: no cover - protocol
        """Execute the commands ``u`` (n_joints, n_samples) and return the encoder readings."""
        ...


def servo_output(y: Any, u: NDArray[np.float64], names: Sequence[str]) -> NDArray[np.float64]:
    """What ``servo.run(u)`` returned, checked: float64 of ``u``'s shape, finite, a copy.

    Integers are accepted (they are real numbers; an encoder count in the wrong units is caught
    by the identification's gain check, see :meth:`ilcrot.dynamic.loop.DynamicILC.identify`).
    """
    what = "servo: run(u)"
    raw = _real_answer(what, y, f"an array of shape {u.shape}", "encoder positions")
    if raw.shape != u.shape:
        raise ValueError(f"{what} must return u's shape {u.shape} (n_joints, n_samples), got {raw.shape}")
    out = np.array(raw, dtype=np.float64)
    bad = ~np.isfinite(out)
    if bad.any():
        j, k = (int(i) for i in np.argwhere(bad)[0])
        raise ValueError(f"{what} returned {out[j, k]} for {names[j]} at sample {k}: expected finite positions")
    big = np.abs(out) > MAX_ABS
    if big.any():
        j, k = (int(i) for i in np.argwhere(big)[0])
        raise ValueError(f"{what} returned {out[j, k]:g} for {names[j]} at sample {k}: not a physical position "
                         f"(|y| <= {MAX_ABS:g})")
    return out

