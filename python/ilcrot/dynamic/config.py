"""The algorithm of the dynamic ILC: the paper's update ``u <- Q(u + gain F e)`` and the means
ilcrot adds to it on a rig whose trials do not repeat exactly, each a field that can be switched
off so the error budget can measure what it buys.

:meth:`DynamicILCConfig.paper` is the paper's algorithm (phase-only inversion, gain 1,
Blackman-Harris taper, zero-phase Q, one step run, no saturation handling); ``DynamicILCConfig()``
is ilcrot's default, which adds:

- ``saturation_aware``: project the command onto the actuator limits and freeze learning where
  a joint cannot follow (the paper's stated limit);
- ``align``: trial alignment of the encoder records before learning (each trial's start jitter
  is estimated and taken out of the error the update learns from, so it is not learned);
- ``decreasing_gain``: once a joint's error has reached the non-repeatable floor, the gain
  falls as ``gain / (1 + m)`` after ``m`` such updates, down to ``min_gain``
  x ``gain``: the command becomes an average of past corrections instead of chasing each trial's
  noise (stochastic approximation);
- ``identification.repeats``: step runs averaged for the FIR model;
- ``cutoff_hz``: a Q filter wide enough (20 Hz) to leave the trajectory's content alone; the
  paper's (fitted, 4 Hz) keeps its ~1 deg residual in q4, the price of keeping gain-1 learning
  from chasing noise that ilcrot pays with decreasing gains instead.
"""

from __future__ import annotations

import collections.abc
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from ilcrot._internal.validate import integer, real

__all__ = ["PAPER_Q_CUTOFF_HZ", "DynamicILCConfig", "Identification"]

#: The Q cutoff of :meth:`DynamicILCConfig.paper`, Hz. Fitted: the paper gives none; 4 Hz
#: reproduces its ~1 deg q4 residual after 6 iterations (see :meth:`DynamicILCConfig.paper`).
PAPER_Q_CUTOFF_HZ = 4.0


def _flag(name: str, value: object) -> None:
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name}: expected a bool, got {value!r}")


@dataclass(frozen=True)
class Identification:
    """The step run that identifies each joint's FIR ``h`` (paper: ``h(n) = g(n) - g(n-1)``).

    The step must stay in the servo's linear range: the output's peak speed for a step ``s`` is
    about ``s * wn * 0.5`` (second-order lag, zeta ~ 0.8), so the defaults (0.5 deg on yaw and
    pitch, 0.2 mm on the insertion, 5 deg on the roll) stay below a tenth of the rate limits and
    far inside the position limits; :meth:`DynamicILC.identify` checks this on the measured run.

    Parameters
    ----------
    step : tuple of float or None
        Step height per joint in joint units (rad / mm); None: the defaults above (4 joints) or
        1 % of each joint's position range.
    settle_s : float
        Rest before the step, s (the baseline is averaged over it).
    duration_s : float
        Recording after the step, s (must cover ``taps``).
    repeats : int
        Step runs averaged (non-repeatable noise drops as ``1/sqrt(repeats)``; the paper: 1).
    """

    step: tuple[float, ...] | None = None
    settle_s: float = 0.2
    duration_s: float = 1.5
    repeats: int = 4

    def __post_init__(self) -> None:
        if self.step is not None:
            if isinstance(self.step, (str, bytes)) or not isinstance(self.step, (collections.abc.Sequence, np.ndarray)):
                raise TypeError(f"identification.step: expected a sequence of step heights or None, got {self.step!r}")
            steps = tuple(real("identification.step", v) for v in self.step)
            if not steps or any(v == 0.0 for v in steps):
                raise ValueError(f"identification.step: expected non-zero step heights, got {self.step!r}")
            object.__setattr__(self, "step", steps)
        real("identification.settle_s", self.settle_s, lo=0.0)
        real("identification.duration_s", self.duration_s, lo=0.0, lo_open=True)
        integer("identification.repeats", self.repeats, 1, 1000)


@dataclass(frozen=True)
class DynamicILCConfig:
    """The algorithm of the dynamic ILC, with documented defaults (ilcrot's; see
    :meth:`paper` for the paper's).

    Parameters
    ----------
    learning_gain : float
        ``gain`` in ``u <- Q(u + gain F e)`` (1.0: the paper).
    taps : int
        FIR length of the identified ``h`` (1000 samples = 1 s at 1 kHz: covers delay and
        settling of every default joint).
    window : {"blackmanharris", None}
        Taper of the FIR tail (paper: Blackman-Harris).
    cutoff_hz : float or None
        Q filter cutoff, Hz (None: no Q). 20 Hz passes the trajectory's harmonics (<= 3 Hz)
        untouched and keeps the learned noise down.
    order : int
        Butterworth order of Q (applied forward and backward).
    method : {"phase_only", "norm_optimal"}
        ``F = H(z^-1)`` (the paper) or ``(H^T H + rho I)^-1 H^T`` (regularised inverse).
    rho : float
        Weight of ``||u_{j+1} - u_j||^2`` against ``||e_{j+1}||^2`` for ``"norm_optimal"``
        (dimensionless, the plant's DC gain being 1).
    saturation_aware : bool
        Detect, project and freeze at the actuator limits, and report infeasible segments.
    position_margin : float
        Fraction of each joint's range kept free at both ends when projecting the command.
    rate_margin : float
        Fraction of the rate limit kept free when projecting, and the tolerance for calling
        an output sample rate-limited.
    align : bool
        Trial alignment: estimate each trial's time shift (one for all joints, a start jitter)
        against the previous trial and the model, and learn from the record shifted to the
        trials' mean timing.
    align_max_samples : float
        Largest shift the alignment accepts, samples; a larger estimate is clipped.
    align_window : int
        Trials the alignment's mean timing averages over, the latest ones (0: all trials).
    decreasing_gain : bool
        Lower each joint's gain as ``gain / (1 + m)`` once its error has reached the
        non-repeatable floor.
    floor_ratio : float
        A joint is at its floor when the RMS of the error it learns from is at most this
        multiple of the RMS of a trial's non-repeatable part (estimated from the change between
        trials that the change of command does not explain).
    min_gain : float
        Lowest gain of the decreasing schedule, as a fraction of ``learning_gain`` (keeps a slow
        drift tracked).
    identification : Identification
        The step run.
    n_freq : int
        Frequencies of the certificate's grid (0 .. fs/2).
    """

    learning_gain: float = 1.0
    taps: int = 1000
    window: Literal["blackmanharris"] | None = "blackmanharris"
    cutoff_hz: float | None = 20.0
    order: int = 2
    method: Literal["phase_only", "norm_optimal"] = "norm_optimal"
    rho: float = 0.05
    saturation_aware: bool = True
    position_margin: float = 0.002
    rate_margin: float = 0.03
    align: bool = True
    align_max_samples: float = 3.0
    align_window: int = 0
    decreasing_gain: bool = True
    floor_ratio: float = 2.0
    min_gain: float = 0.2
    identification: Identification = field(default_factory=Identification)
    n_freq: int = 2049

    def __post_init__(self) -> None:
        if not isinstance(self.method, str) or self.method not in ("phase_only", "norm_optimal"):
            raise ValueError(
                f"method: expected 'phase_only' or 'norm_optimal', got {self.method!r}"
            )
        real("learning_gain", self.learning_gain, lo=0.0, lo_open=True)
        integer("taps", self.taps, 1)
        if self.window is not None and (not isinstance(self.window, str) or self.window != "blackmanharris"):
            raise ValueError(f"window: expected None or 'blackmanharris', got {self.window!r}")
        if self.cutoff_hz is not None:
            real("cutoff_hz", self.cutoff_hz, lo=0.0, lo_open=True)
        integer("order", self.order, 1)
        real("rho", self.rho, lo=0.0, lo_open=True)
        for name in ("saturation_aware", "align", "decreasing_gain"):
            _flag(name, getattr(self, name))
        real("position_margin", self.position_margin, lo=0.0, hi=0.5, hi_open=True)
        real("rate_margin", self.rate_margin, lo=0.0, hi=1.0, hi_open=True)
        real("align_max_samples", self.align_max_samples, lo=0.0, lo_open=True, hi=1000.0)
        integer("align_window", self.align_window, 0, 10**6)
        real("floor_ratio", self.floor_ratio, lo=0.0, lo_open=True, hi=1e6)
        real("min_gain", self.min_gain, lo=0.0, lo_open=True, hi=1.0)
        if not isinstance(self.identification, Identification):
            raise TypeError(
                f"identification: expected an ilcrot.dynamic.Identification, got {type(self.identification).__name__}"
            )
        integer("n_freq", self.n_freq, 2, 2**20)

    @classmethod
    def paper(cls) -> DynamicILCConfig:
        """The paper's algorithm: phase-only inversion ``F = H(z^-1)`` with gain 1, the FIR
        from one step run tapered by Blackman-Harris, the zero-phase Q filter; no saturation
        handling, no alignment, a constant gain.

        The paper names Q "a zero phase low pass filter" without its cutoff. :data:`PAPER_Q_CUTOFF_HZ`
        (4 Hz, just above the fast trajectory's 1-2 Hz content, the usual place for it) is
        fitted: it reproduces the paper's ~1 deg of q4 after 6 iterations, the residual a Q
        applied to the command every iteration leaves, ``e = (1 - Q) / (1 - Q + Q F G) r``
        (0.4 % of the 100 deg roll at 1 Hz, more on the fade's side bands).
        """
        return cls(
            learning_gain=1.0, window="blackmanharris", cutoff_hz=PAPER_Q_CUTOFF_HZ, method="phase_only",
            saturation_aware=False, align=False, decreasing_gain=False, identification=Identification(repeats=1),
        )
