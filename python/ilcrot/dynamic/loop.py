"""The dynamic ILC: make every joint track the fast trajectory (paper, "Compensating Motor
Dynamic" and "Dynamics Loop Implementation").

Problem / algorithm / workspace, as IterativeLearningControl2.jl does it:

- :class:`~ilcrot.dynamic.problem.DynamicProblem` holds the reference ``q*(t)``, the servo (any
  :class:`ilcrot.hardware.JointServo`), the sampling rate and the actuator limits;
- :class:`~ilcrot.dynamic.config.DynamicILCConfig` holds the algorithm (``paper()`` is the
  paper's, the default ilcrot's);
- ``ws = DynamicILC(problem, config).start()`` identifies each joint from step runs, certifies
  convergence per frequency and returns a :class:`~ilcrot.dynamic.workspace.DynamicWorkspace`;
  ``ws.step()`` runs one trial and prepares the next command; ``ws.result()`` gathers them.
  :meth:`DynamicILC.run` is ``start()``, ``iterations + 1`` steps and ``result()``, bit for bit,
  with progress and any other observer called after every step.

Each joint is its own SISO loop, as the paper argues (high gear reduction, little coupling).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ilcrot.dynamic.certificate import Certificate, ConvergenceWarning, certify
from ilcrot._internal.validate import integer, real_array
from ilcrot.dynamic.config import DynamicILCConfig, Identification
from ilcrot.dynamic.floor import noise_floor
from ilcrot.dynamic.identify import Model, identify
from ilcrot.dynamic.problem import ActuatorLimits, DynamicProblem
from ilcrot.dynamic.result import DynamicILCResult, result_json
from ilcrot.dynamic.saturation import InfeasibleSegment
from ilcrot.dynamic.workspace import DynamicWorkspace, Step

__all__ = [
    "ActuatorLimits",
    "Certificate",
    "ConvergenceWarning",
    "DynamicILC",
    "DynamicILCConfig",
    "DynamicILCResult",
    "DynamicProblem",
    "DynamicWorkspace",
    "Identification",
    "InfeasibleSegment",
    "Observer",
    "Step",
    "certify",
    "print_progress",
    "result_json",
]

Array = NDArray[np.float64]

#: Called after every step of :meth:`DynamicILC.run` with the workspace and the step.
Observer = Callable[[DynamicWorkspace, Step], None]


def print_progress(ws: DynamicWorkspace, step: Step) -> None:
    """An observer printing each trial's max error per joint (deg / mm) to stderr."""
    p = ws.problem
    print(f"dynamic ILC iteration {step.iteration}: max error " + ", ".join(
        f"{n} {v * (180 / math.pi if un == 'rad' else 1):.4g}"
        for n, v, un in zip(p.names or (), step.max_error, p.units or ())), file=sys.stderr)


class DynamicILC:
    """The dynamic ILC of one problem with one algorithm (see the module docstring)."""

    def __init__(self, problem: DynamicProblem, config: DynamicILCConfig | None = None) -> None:
        if not isinstance(problem, DynamicProblem):
            raise TypeError(f"problem: expected a DynamicProblem, got {type(problem).__name__}")
        if config is not None and not isinstance(config, DynamicILCConfig):
            raise TypeError(f"config: expected a DynamicILCConfig or None, got {type(config).__name__}")
        self.problem = problem
        self.config = config or DynamicILCConfig()
        n = problem.reference.shape[1]
        if self.config.cutoff_hz is not None and n <= 3 * (self.config.order + 1):
            raise ValueError(
                f"reference, order: an order-{self.config.order} Q filter needs more than "
                f"{3 * (self.config.order + 1)} samples for its padding; the reference has {n}"
            )
        self.model: Model | None = None

    @property
    def h(self) -> Array | None:
        """The identified FIR (n_joints, taps), None before :meth:`identify`."""
        return None if self.model is None else self.model.h

    @property
    def delay_samples(self) -> NDArray[np.int64] | None:
        """Each joint's identified delay, samples, None before :meth:`identify`."""
        return None if self.model is None else self.model.delay_samples

    def identify(self) -> Array:
        """Identify each joint's FIR ``h`` (n_joints, taps) from averaged step runs (see
        :func:`ilcrot.dynamic.identify.identify`)."""
        self.model = identify(self.problem, self.config)
        return self.model.h

    def certificates(self, *, warn: bool = True) -> tuple[Certificate, ...]:
        """Certificates per joint on the identified plant and, for a simulated servo, the true
        linear model; warns with :class:`ConvergenceWarning` where one exceeds 1."""
        h = self.h if self.h is not None else self.identify()
        p, c = self.problem, self.config
        names = p.names or ()
        true_h = None
        if hasattr(p.servo, "impulse_response"):
            true_h = real_array("servo: impulse_response(taps)", p.servo.impulse_response(max(4 * c.taps, 4000)), copy=True)
            if true_h.ndim != 2 or true_h.shape[0] != h.shape[0] or true_h.shape[1] < 1:
                raise ValueError(
                    f"servo: impulse_response(taps) must return (n_joints, taps) = ({h.shape[0]}, taps), "
                    f"got {true_h.shape}"
                )
        certs: list[Certificate] = []
        for j in range(h.shape[0]):
            plants = [("identified", h[j])] + ([("true", true_h[j])] if true_h is not None else [])
            for plant, g in plants:
                certs.append(certify(h[j], g, c.learning_gain, joint=names[j], plant=plant, method=c.method,
                                     rho=c.rho, cutoff_hz=c.cutoff_hz, fs_hz=p.fs_hz, order=c.order,
                                     n_freq=c.n_freq, warn=warn))
        return tuple(certs)

    def start(self) -> DynamicWorkspace:
        """Identify (unless done), certify, and return the workspace of a fresh run."""
        if self.model is None:
            self.identify()
        certs = self.certificates()
        assert self.model is not None
        return DynamicWorkspace(self, self.model, certs)

    def run(self, iterations: int = 10, *, progress: bool = False,
            observers: Sequence[Observer] = ()) -> DynamicILCResult:
        """``start()``, then ``iterations + 1`` trials (iteration 0 runs the reference as the
        command), then ``result()``. ``progress`` prints each trial (an observer); every
        observer is called as ``observer(workspace, step)`` after each trial.

        With ``saturation_aware``, the command is projected onto the limits after every update,
        learning aims at the reference clipped into them, and the infeasible stretches are
        reported.
        """
        integer("iterations", iterations, 0)
        if not isinstance(progress, (bool, np.bool_)):
            raise TypeError(f"progress: expected a bool, got {progress!r}")
        watchers = [*observers, *([print_progress] if progress else [])]
        if not all(callable(w) for w in watchers):
            raise TypeError(f"observers: expected callables (workspace, step), got {observers!r}")
        ws = self.start()
        for _ in range(iterations + 1):
            step = ws.step()
            for watch in watchers:
                watch(ws, step)
        return ws.result()

    def noise_floor(self, command: ArrayLike, repeats: int = 20) -> Array:
        """The servo's non-repeatable floor per joint (joint units) from ``repeats`` runs of
        ``command`` (see :func:`ilcrot.dynamic.floor.noise_floor`)."""
        integer("repeats", repeats, 2, 1000)
        u = real_array("command", command, copy=True)
        if u.shape != self.problem.reference.shape:
            raise ValueError(f"command: expected the reference's shape {self.problem.reference.shape}, got {u.shape}")
        return noise_floor(self.problem.servo, u, repeats, names=self.problem.names)
