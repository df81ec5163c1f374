"""The servo's non-repeatable floor: how far apart repeated runs of one command land.

No learning can take out what does not repeat: encoder noise and quantisation, a trial's start
jitter, a trial's gain variation. The floor of a joint is measured the way a lab can measure it
on its own robot, by running one command ``repeats`` times:

``floor = sqrt(mean over pairs a < b of max_t |y_a(t) - y_b(t)|^2) / sqrt(2)``

For independent trials, ``y_a - y_b`` has sqrt(2) times the spread of one trial about the
mean trial, so the floor is the (RMS over trials of the) largest deviation a single trial has
from what the servo does on average: the tracking error of a perfectly learned command.
All pairs are used so that a few runs give a steady figure; fewer than ~10 runs give a floor
that is noisy and low (the square root of a noisy mean of squares).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ilcrot._internal.validate import integer, real_array
from ilcrot.hardware import JointServo, servo_output

__all__ = ["noise_floor"]

Array = NDArray[np.float64]


def noise_floor(servo: JointServo, command: ArrayLike, repeats: int = 20, *,
                names: Sequence[str] | None = None) -> Array:
    """Non-repeatable floor per joint (joint units) from ``repeats`` runs of ``command``.

    Parameters
    ----------
    servo : JointServo
        The robot (or a simulated servo); it runs ``command`` ``repeats`` times.
    command : array (n_joints, n)
        The command to repeat, rad / mm (e.g. a run's last learned command).
    repeats : int
        Runs, 2..1000 (each pair of runs is one sample of the spread; 20 keep the estimate
        within ~10 % and take 4 minutes of a 12 s trajectory on a robot).
    names : sequence of str, optional
        Joint names for the servo's error messages.

    Returns
    -------
    array (n_joints,)
        ``sqrt(mean_{a<b} max_t |y_a - y_b|^2) / sqrt(2)``, joint units.
    """
    integer("repeats", repeats, 2, 1000)
    u = real_array("command", command, copy=True)
    if u.ndim != 2 or u.shape[1] < 1:
        raise ValueError(f"command: expected shape (n_joints, n), got {u.shape}")
    if not callable(getattr(servo, "run", None)):
        raise TypeError(f"servo: expected a JointServo with run(u), got {type(servo).__name__}")
    joint_names = tuple(names) if names is not None else tuple(f"q{i + 1}" for i in range(u.shape[0]))
    ys = [servo_output(servo.run(u.copy()), u, joint_names) for _ in range(repeats)]
    sq = [np.abs(ys[a] - ys[b]).max(axis=1) ** 2 for a in range(repeats) for b in range(a + 1, repeats)]
    return np.asarray(np.sqrt(np.mean(sq, axis=0)) / math.sqrt(2.0), dtype=np.float64)
