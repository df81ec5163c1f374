"""Identification of each joint's FIR model from step runs (paper, "Dynamics Loop
Implementation": ``h(n) = g(n) - g(n-1)``, cropped and tapered by Blackman-Harris).

The servo is user code, so every step run is checked: an answer in other units (deg for rad,
encoder counts), a joint outside its limits before the step, or a step that leaves the linear
range is an error naming ``servo`` or ``identification.step``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ilcrot import _core
from ilcrot._internal.validate import samples
from ilcrot.dynamic.config import DynamicILCConfig
from ilcrot.dynamic.problem import ActuatorLimits, DynamicProblem
from ilcrot.hardware import servo_output

__all__ = ["Model", "identify"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Model:
    """What the identification found: the FIR ``h`` (n_joints, taps) of each joint's unit step
    response (tapered as configured: the learning filter), the same FIR untapered ``h_raw`` (the
    model that predicts a trial), and each joint's delay (first sample past 2 % of the settled
    step), samples."""

    h: Array
    h_raw: Array
    delay_samples: NDArray[np.int64]


def _steps(problem: DynamicProblem, config: DynamicILCConfig) -> Array:
    nj = problem.reference.shape[0]
    ident = config.identification
    if ident.step is not None:
        if len(ident.step) != nj:
            raise ValueError(f"identification.step: expected {nj} step heights, got {len(ident.step)}")
        return np.asarray(ident.step, dtype=np.float64)
    if nj == 4:
        d = math.radians
        return np.array([d(0.5), d(0.5), 0.2, d(5.0)])
    if problem.limits is None:
        raise ValueError("identification.step: give step heights or actuator limits")
    return np.array([0.01 * (x.position_max - x.position_min) for x in problem.limits])


def _check_gain(problem: DynamicProblem, settled: Array) -> None:
    """Refuse step responses that do not settle near the step (``settled``: per joint, in step
    heights)."""
    for j in np.flatnonzero(~((settled > 0.5) & (settled < 2.0))):
        raise ValueError(
            f"servo: the step response of {(problem.names or ())[j]} settles at {settled[j]:.4g} "
            "times the step, expected about 1 (a position servo); check that run(u) returns positions "
            "in the units of u (rad / mm), and that identification.duration_s covers the settling"
        )


def _check_run(problem: DynamicProblem, limits: tuple[ActuatorLimits, ...], u: Array, y: Array,
               resp: Array, steps: Array, settle: int) -> None:
    """The checks of one step run against the actuator limits."""
    names = problem.names or ()
    # A servo answering in other units also looks like a step too large: where the commanded
    # step stays inside the limits, a gain far from 1 is the servo's.
    inside = np.array([lim.position_min <= u[j].min() and u[j].max() <= lim.position_max
                       for j, lim in enumerate(limits)])
    _check_gain(problem, np.where(inside, resp[:, -50:].mean(axis=1), 1.0))
    speed = np.abs(np.diff(y, axis=1)).max(axis=1) * problem.fs_hz
    for j, lim in enumerate(limits):
        rest = y[j, :settle]
        if rest.max() > lim.position_max or rest.min() < lim.position_min:
            raise ValueError(
                f"servo: run(u) reports {names[j]} at {rest.mean():.4g} before the step, "
                f"outside its position limits {lim.position_min:.4g}..{lim.position_max:.4g} "
                f"(commanded {u[j, 0]:.4g}); check the units of run(u)'s output and the limits"
            )
        if speed[j] > 0.5 * lim.rate_limit or y[j].max() >= lim.position_max or y[j].min() <= lim.position_min:
            raise ValueError(
                f"identification.step: the step of {steps[j]:g} on {names[j]} leaves the linear range "
                f"(peak speed {speed[j]:.4g} of {lim.rate_limit:.4g} unit/s); use a smaller step"
            )


def identify(problem: DynamicProblem, config: DynamicILCConfig) -> Model:
    """Identify each joint's FIR from ``config.identification.repeats`` averaged step runs.

    The step starts from the reference's first sample; the response is normalised by the step
    height. Raises ValueError when a run leaves the linear range (output speed above half the
    rate limit, or a position limit reached) or does not settle near the step.
    """
    ident, fs = config.identification, problem.fs_hz
    settle = max(1, samples("identification.settle_s", ident.settle_s, fs))
    length = samples("identification.duration_s", ident.duration_s, fs)
    if length < config.taps:
        raise ValueError(
            f"identification.duration_s: expected at least taps/fs = {config.taps / fs} s, got {ident.duration_s}"
        )
    steps = _steps(problem, config)
    r0 = problem.reference[:, :1]
    u = np.repeat(r0, settle + length, axis=1)
    u[:, settle:] += steps[:, None]
    g = np.zeros((r0.shape[0], length))
    for _ in range(ident.repeats):
        y = servo_output(problem.servo.run(u.copy()), u, problem.names or ())
        resp = (y[:, settle:] - y[:, :settle].mean(axis=1, keepdims=True)) / steps[:, None]
        g += resp
        if problem.limits is not None:
            _check_run(problem, problem.limits, u, y, resp, steps, settle)
    g /= ident.repeats
    h = np.asarray(_core.fir_from_step(g, config.taps, window=config.window))
    # A position servo settles at the step it is given (DC gain 1). Far from 1: run(u) returns
    # other units (deg for rad, encoder counts, um for mm), nothing, or a joint still moving at
    # the end of the step run. Learning from such an h would be wrong.
    settled = g[:, -50:].mean(axis=1)
    _check_gain(problem, settled)
    final = np.maximum(np.abs(settled), 1e-12)
    delays = np.array([int(np.argmax(np.abs(g[j]) > 0.02 * final[j])) for j in range(g.shape[0])])
    h_raw = h if config.window is None else np.asarray(_core.fir_from_step(g, config.taps, window=None))
    return Model(h=h, h_raw=h_raw, delay_samples=delays)
