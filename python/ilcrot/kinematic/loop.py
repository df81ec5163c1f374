"""The kinematic ILC loop: hold the tip still while the needle rolls (paper, "Compensating
Kinematic Errors" and "Kinematic Loop Implementation").

Problem / algorithm / workspace, as IterativeLearningControl2.jl has it:
``ws = KinematicILC(problem, algorithm).start()`` holds everything a round needs
(:class:`~ilcrot.kinematic.workspace.KinematicWorkspace`); ``ws.step()`` performs one round
(the update the last round asked for, then the measurement; the first round measures before
any update), ``ws.result()`` is the :class:`KinematicRun` so far, and ``run(K)`` is
``start()``, K + 1 steps and ``result()``, bit for bit; ``run()`` stops by the algorithm's own
rule. A lab can drive ``step()`` itself between slow scans. Progress lines and checkpoints are
observers of the steps.

A gain that breaks the convergence condition ‖I − J*·L‖ < 1 (on the nominal model before the
run, or on the Jacobian estimated from the measurements during it) raises a
:class:`ConvergenceWarning` and sets ``convergence_violated`` in the result (or raises
:class:`ConvergenceError` with ``on_violation="raise"``); it is never run silently.

Checkpoints (``--state DIR`` / ``--resume DIR``, :mod:`ilcrot.kinematic.checkpoints`): each
round is saved as it completes, with the sensor's state; a resumed run rebuilds the rounds and
continues, giving the same result, bit for bit, as one never interrupted (except the wall time
``elapsed_s``).
"""

from __future__ import annotations

import dataclasses

from collections.abc import Sequence
from typing import Any, TextIO

from ilcrot._internal.state import StateStore
from ilcrot._internal.validate import instance
from ilcrot._internal.validate import integer as _int
from ilcrot.kinematic.algorithm import KinematicAlgorithm
from ilcrot.kinematic.checkpoints import load_rounds, save_round
from ilcrot.kinematic.envelope import ConvergenceError, ConvergenceWarning, SafetyWarning
from ilcrot.kinematic.problem import KinematicGrid, KinematicProblem
from ilcrot.kinematic.result import KinematicRun
from ilcrot.kinematic.safety import SafetyEnvelope
from ilcrot.kinematic.scan_efficient import ScanEfficientConfig, run_scan_efficient, start_scan_efficient
from ilcrot.kinematic.workspace import KinematicWorkspace, Observer

__all__ = [
    "ConvergenceError",
    "ConvergenceWarning",
    "KinematicAlgorithm",
    "KinematicGrid",
    "KinematicILC",
    "KinematicProblem",
    "KinematicRun",
    "KinematicWorkspace",
    "SafetyWarning",
]

class KinematicILC:
    """The kinematic ILC of the paper with its extensions, inside a safety envelope:
    ``safety`` (default ``SafetyEnvelope.for_robot(problem.robot)``: the IRISS limits for the
    IRISS, none for another robot) bounds every command and gates every scan.

    Examples
    --------
    >>> import ilcrot
    >>> truth = ilcrot.Robot.iriss(ilcrot.IrissErrors.default())
    >>> problem = ilcrot.KinematicProblem(ilcrot.Robot.iriss(), ilcrot.DirectSensor(truth, seed=1), truth=truth)
    >>> run = ilcrot.KinematicILC(problem, ilcrot.KinematicAlgorithm()).run(3)
    >>> run.rms_um[0] > 300 and run.rms_um[-1] < 10
    True
    """

    def __init__(self, problem: KinematicProblem, algorithm: KinematicAlgorithm | None = None,
                 safety: SafetyEnvelope | None = None) -> None:
        problem = instance("problem", problem, KinematicProblem)
        algorithm = instance("algorithm", algorithm, KinematicAlgorithm, default=KinematicAlgorithm())
        safety = instance("safety", safety, SafetyEnvelope, label="ilcrot.kinematic.safety.SafetyEnvelope",
                          default=SafetyEnvelope.for_robot(problem.robot) if safety is None else None)
        self.problem = problem
        self.algorithm = algorithm
        self.safety = safety

    def start(self, *, progress: TextIO | None = None, state: StateStore | None = None, resume: bool = False,
              iterations: int | None = None, observers: Sequence[Observer] = ()) -> KinematicWorkspace:
        """A workspace ready for its first :meth:`KinematicWorkspace.step`.

        Parameters
        ----------
        progress : file, optional
            Where to print one line per round (e.g. ``sys.stderr``).
        state : StateStore, optional
            Save each round as it completes (atomically), with the sensor's ``get_state()``
            (a sensor without one is taken to be stateless, as real hardware is).
        resume : bool
            Continue the run saved in ``state`` from its last saved round (at most round
            ``iterations``, if given) instead of starting afresh; the sensor must be built as it
            was (same seed).
        iterations : int, optional
            Only with ``resume``: the rounds to load at most (a run resumed to fewer updates
            than were saved).
        observers : sequence of callables
            Called as ``observer(workspace, k)`` after each round k.

        Raises
        ------
        StateError
            ``resume`` with nothing saved, or saved rounds that are missing or do not fit this grid.
        """
        if progress is not None and not callable(getattr(progress, "write", None)):
            raise TypeError(f"progress: expected a text stream with write() or None, got {type(progress).__name__}")
        if self.algorithm.efficient is not None:  # its own workspace: step() returns whether another round follows
            if state is not None or resume:
                raise ValueError("state: the scan-efficient algorithm does not save checkpoints yet; start it without state")
            ws: Any = start_scan_efficient(self.problem, self._scan_efficient_config(iterations), safety=self.safety,
                                           progress=progress)
            return ws  # type: ignore[no-any-return]
        if state is not None and not isinstance(state, StateStore):
            raise TypeError(f"state: expected an ilcrot._internal.state.StateStore or None, got {type(state).__name__}")
        if not isinstance(resume, bool):
            raise TypeError(f"resume: expected a bool, got {resume!r}")
        if resume and state is None:
            raise ValueError("resume: needs state=StateStore(...) holding the run to continue")
        obs = list(observers)
        if progress is not None:
            obs.append(progress_printer(progress))
        if state is not None:
            obs.append(checkpoint_saver(state))
        history = None
        if resume and state is not None:
            k_max = self.algorithm.max_updates if iterations is None else iterations
            history = load_rounds(state, max(k_max, 0), self.problem.grid.shape, self.problem.sensor)
        workspace = KinematicWorkspace(self.problem, self.algorithm, self.safety, history, obs)
        if history is not None and progress is not None and state is not None:
            print(f"kinematic ILC: resumed from {state.directory} after iteration {len(history.q) - 1}", file=progress)
        return workspace

    def run(self, iterations: int | None = None, *, progress: TextIO | None = None, state: StateStore | None = None,
            resume: bool = False) -> KinematicRun:
        """Run ``iterations`` ILC updates (K), measuring before the first and after each.

        Parameters
        ----------
        iterations : int, optional
            Number of updates K ≥ 0; the run makes K + 1 measurement rounds. None: the
            algorithm's own stopping rule (:meth:`KinematicAlgorithm.stop`).
        progress, state, resume
            As for :meth:`start`.

        Returns
        -------
        KinematicRun

        Raises
        ------
        ConvergenceError
            With ``on_violation="raise"``, when the gain breaks the convergence condition.
        ValueError
            From the sensor, when its answer breaks the protocol.
        StateError
            ``resume`` with nothing saved, or saved rounds that do not fit this grid.
        """
        k_max = None if iterations is None else _int("iterations", iterations, 0)
        if self.algorithm.efficient is not None:
            return self._run_scan_efficient(k_max, progress, state, resume)
        ws = self.start(progress=progress, state=state, resume=resume, iterations=k_max)
        if k_max is None:
            while not ws.finished and ws.step():
                pass
        else:
            while ws.rounds <= k_max and ws.step():
                pass
        return ws.result()


    def _scan_efficient_config(self, iterations: int | None) -> ScanEfficientConfig:
        cfg = self.algorithm.efficient
        assert cfg is not None
        if iterations is not None:  # rounds beyond the first design: the count of updates
            cfg = dataclasses.replace(cfg, max_rounds=max(iterations, 1))
        return cfg

    def _run_scan_efficient(self, iterations: int | None, progress: TextIO | None, state: StateStore | None,
                            resume: bool) -> KinematicRun:
        if state is not None or resume:
            raise ValueError("state: the scan-efficient algorithm does not save checkpoints yet; run it without --state/--resume")
        return run_scan_efficient(self.problem, self._scan_efficient_config(iterations), safety=self.safety, progress=progress)


def progress_printer(stream: TextIO) -> Observer:
    """An observer printing one line per round to ``stream``."""

    def observe(ws: KinematicWorkspace, k: int) -> None:
        h = ws.h
        n_dec = sum(1 for d in h.decisions if d.iteration == k)
        print(f"kinematic ILC: iteration {k}: rms {h.rms_um[-1]:8.2f} µm, max {h.max_um[-1]:8.2f} µm"
              + (f" (true rms {h.true_rms_um[-1]:.2f} µm)" if h.true_rms_um else "")
              + (f"; {n_dec} safety decision{'s' if n_dec != 1 else ''}" if n_dec else ""), file=stream)

    return observe


def checkpoint_saver(store: StateStore) -> Observer:
    """An observer saving each round to ``store`` as it completes."""

    def observe(ws: KinematicWorkspace, k: int) -> None:
        save_round(store, k, ws.h, ws.problem.sensor)

    return observe
