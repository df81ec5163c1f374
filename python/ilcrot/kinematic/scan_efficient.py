"""The scan-efficient kinematic ILC: identify the robot's error model from a few well-chosen
scans, predict the whole table from it, and scan only where the prediction needs it.

Each measurement of the kinematic loop is an OCT volume (seconds on the paper's Telesto). The
paper's loop scans every grid point every round; the errors it learns point by point are few
and physical (:mod:`ilcrot.kinematic.identify`). :func:`run_scan_efficient`:

1. scans a sparse, well-conditioned subset of the grid (greedy D-optimal design,
   :mod:`ilcrot.kinematic.design`);
2. identifies the error model from every scan so far (robust, with uncertainty);
3. predicts the whole table: for every grid point the joints that hold the identified tip at
   the reference, by the ILC update (``_core.kinematic_update``) on the identified model, inside
   the safety envelope's step limits;
4. where a point's scans show a residual above the noise (an error the model does not
   contain), corrects that point by the same update on the residual (the paper's ILC, per
   point, on top of the model) and scans it again to check;
5. stops when the predicted table error (with its uncertainty) is below the target; otherwise
   scans the points whose prediction is uncertain beyond the noise (the design again) and the
   neighbours of unexplained residuals, and goes back to 2.

Every round is reported (:class:`RoundReport`: scans spent, the predicted table error with its
uncertainty, which points were scanned, which corrected). The result is a
:class:`ScanEfficientRun`, a :class:`~ilcrot.kinematic.loop.KinematicRun` with the same fields
(index 0 = the uncorrected table, k = the table after k identifications) plus the rounds, and
the identified model for off-grid joints (:mod:`ilcrot.kinematic.model_table`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, TextIO

import numpy as np
from numpy.typing import NDArray

from ilcrot._internal.validate import instance, integer, real, reals
from ilcrot.kinematic.design import Criterion
from ilcrot.kinematic.identify import Identification, Loss
from ilcrot.kinematic.problem import KinematicProblem
from ilcrot.kinematic.result import KinematicRun
from ilcrot.kinematic.safety import SafetyEnvelope

__all__ = ["RoundReport", "ScanEfficientConfig", "ScanEfficientRun", "run_scan_efficient", "start_scan_efficient"]


@dataclass(frozen=True)
class ScanEfficientConfig:
    """How the scan-efficient algorithm spends its scans.

    Attributes
    ----------
    initial_scans : int
        Scans of the first design (on the uncorrected table). The uncorrected grid shows the
        model 8 numbers (the tip's position, the needle's direction and insertion scale, the
        roll orbit's radius and phase), so a few times 8/3 are enough.
    scans_per_round : int
        Scans of each later round at most (verification of corrected points first, then the
        design among the points whose prediction is uncertain).
    target_um : float, optional
        Stop when the predicted RMS table error plus twice its standard deviation is below
        this (µm). Default half the error of one scan, ``0.5·‖noise‖``: the paper's loop, which
        takes one scan a point, cannot get below about ‖noise‖.
    max_scans : int, optional
        Budget of scans (default: the grid's point count, one paper round).
    max_rounds : int
        Identification rounds at most.
    criterion : {"d_optimal", "table"}
        The design's criterion (information gain, or the drop of the predicted table error).
    correct : bool
        Correct, with the ILC update, what the model cannot explain where repeated scans show
        it above their noise (:mod:`ilcrot.kinematic.residual_field`; False: the model alone,
        e.g. to show its floor).
    uncertainty_fraction : float
        A point is worth scanning while its predicted error's standard deviation exceeds this
        fraction of one scan's noise ‖noise‖.
    noise_um : float
        Noise per axis expected before the first scan (µm), for the first design only; later
        rounds use the noise the residuals show.
    registration, drift : bool
        Identify the registration's rigid error (default) and its drift (time unit: 100 scans).
    loss : {"huber", "cauchy", "squared"}
        Robust loss of the identification.
    prior_scale : float
        Width of the identification's prior, in typical errors of a real set-up.
    approach_offset : tuple of 4 float, optional
        With a sensor that has ``move(q)``: move to ``q + approach_offset`` before each scan, so
        every point is approached from the same side and backlash takes up alike (default
        from below by ``KinematicAlgorithm``'s ``approach_step``; None: no approach).
    condition_limit, damping : float
        Of the damped inverse in the update (as :class:`~ilcrot.kinematic.loop.KinematicAlgorithm`).
    """

    initial_scans: int = 18
    scans_per_round: int = 12
    target_um: float | None = None
    max_scans: int | None = None
    max_rounds: int = 10
    criterion: Criterion = "d_optimal"
    correct: bool = True
    uncertainty_fraction: float = 0.5
    noise_um: float = 3.0
    registration: bool = True
    drift: bool = False
    loss: Loss = "huber"
    prior_scale: float = 3.0
    approach_offset: tuple[float, float, float, float] | None = (-3e-3, -3e-3, -0.03, -0.01)
    condition_limit: float = 1e4
    damping: float = 1e-2

    def __post_init__(self) -> None:
        integer("initial_scans", self.initial_scans, 1)
        integer("scans_per_round", self.scans_per_round, 1)
        if self.target_um is not None:
            real("target_um", self.target_um, lo=0.0, lo_open=True)
        if self.max_scans is not None:
            integer("max_scans", self.max_scans, 1)
        integer("max_rounds", self.max_rounds, 1)
        if self.criterion not in ("d_optimal", "table"):
            raise ValueError(f"criterion: expected 'd_optimal' or 'table', got {self.criterion!r}")
        for name in ("correct", "registration", "drift"):
            if not isinstance(getattr(self, name), bool):
                raise TypeError(f"{name}: expected a bool, got {getattr(self, name)!r}")
        real("uncertainty_fraction", self.uncertainty_fraction, lo=0.0, lo_open=True)
        real("noise_um", self.noise_um, lo=0.0, lo_open=True)
        if self.loss not in ("huber", "cauchy", "squared"):
            raise ValueError(f"loss: expected 'huber', 'cauchy' or 'squared', got {self.loss!r}")
        real("prior_scale", self.prior_scale, lo=0.0, lo_open=True)
        if self.approach_offset is not None:
            object.__setattr__(self, "approach_offset", reals("approach_offset", self.approach_offset, 4))
        real("condition_limit", self.condition_limit, lo=1.0)
        real("damping", self.damping, lo=0.0)


@dataclass(frozen=True)
class RoundReport:
    """One round: the scans it took and what the model then predicts for the whole table.

    Attributes
    ----------
    round : int
        0 = the first design (on the uncorrected table).
    scans, scans_total : int
        Scans this round, and all so far.
    points : tuple of (int, int)
        The grid points (depth index, roll index) scanned, in order.
    lost : int
        Scans that returned no tip (the point is left for a later round).
    predicted_rms_um, predicted_rms_sigma_um : float
        The predicted RMS true table error after this round's identification, and its
        standard deviation (from the parameters' covariance and the corrections' noise).
    predicted_point_max_um : float
        The largest predicted standard deviation of one point's error.
    noise_um : tuple of 3 float
        The noise the residuals show, per robot axis.
    residual_rms_um : float
        RMS of the model's residuals over every scan so far.
    structured : bool
        Whether the residuals have structure in roll and depth beyond noise (what the model
        cannot explain).
    corrected : tuple of (int, int)
        Points the ILC update corrects beyond the model (by more than a quarter of one scan's
        noise).
    floor_um : float
        The model's floor: the RMS of the repeatable residual it cannot explain (0 until
        repeated scans show one).
    repeat_noise_um : tuple of 3 float
        Spread of repeated scans of the same point, per axis (0 until there are repeats).
    unobservable : int
        Parameter combinations the scans cannot separate (see the identification).
    """

    round: int
    scans: int
    scans_total: int
    points: tuple[tuple[int, int], ...]
    lost: int
    predicted_rms_um: float
    predicted_rms_sigma_um: float
    predicted_point_max_um: float
    noise_um: tuple[float, float, float]
    residual_rms_um: float
    structured: bool
    corrected: tuple[tuple[int, int], ...]
    floor_um: float
    repeat_noise_um: tuple[float, float, float]
    unobservable: int

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {
            "round": self.round,
            "scans": self.scans,
            "scans_total": self.scans_total,
            "points": [list(p) for p in self.points],
            "lost": self.lost,
            "predicted_rms_um": round(self.predicted_rms_um, 4),
            "predicted_rms_sigma_um": round(self.predicted_rms_sigma_um, 4),
            "predicted_point_max_um": round(self.predicted_point_max_um, 4),
            "noise_um": [round(v, 4) for v in self.noise_um],
            "residual_rms_um": round(self.residual_rms_um, 4),
            "structured": self.structured,
            "corrected": [list(p) for p in self.corrected],
            "floor_um": round(self.floor_um, 4),
            "repeat_noise_um": [round(v, 4) for v in self.repeat_noise_um],
            "unobservable": self.unobservable,
        }


@dataclass
class ScanEfficientRun(KinematicRun):
    """A :class:`~ilcrot.kinematic.loop.KinematicRun` of the scan-efficient algorithm.

    Index 0 of ``q``, ``true_rms_um``, ... is the uncorrected table, index k the table after
    the k-th identification. ``tips_mm`` and ``errors_mm`` hold the scans taken *at* each
    table (NaN at points not scanned), so ``rms_um[k]`` is the measured RMS error over the
    points scanned at table k, NaN for the last table, which is predicted and not scanned.

    ``scans`` counts the ``measure(q)`` calls, as every run's does (``lost``: those that
    returned no tip; ``sensor_stats``: the sensor's own counts, a simulated OCT's retries
    included).

    Attributes
    ----------
    rounds : list of RoundReport
        One per identification round.
    scans_spent : list of int
        Scans spent before each table was formed (0 for the uncorrected one).
    predicted_rms_um, predicted_rms_sigma_um : list of float
        The predicted RMS true error of each table (NaN for the uncorrected one).
    corrections_mm : (n_depth, n_roll, 3) ndarray
        The ILC's per-point tip correction on top of the model (0 where none).
    identification : Identification or None
        The last identification.
    home : (4,) ndarray
        The problem's home pose (the reference column's joints at depth 0).
    finish_reason : str or None
        Why it finished (the target reached, the budget spent, ...). ``stop_reason`` keeps the
        meaning it has in every run: a stop of the safety envelope.
    lost : int
        Scans that returned no tip.
    """

    rounds: list[RoundReport] = field(default_factory=list)
    scans_spent: list[int] = field(default_factory=list)
    predicted_rms_um: list[float] = field(default_factory=list)
    predicted_rms_sigma_um: list[float] = field(default_factory=list)
    corrections_mm: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0, 3)))
    identification: Identification | None = None
    home: NDArray[np.float64] = field(default_factory=lambda: np.zeros(4))
    finish_reason: str | None = None
    lost: int = 0

    def to_json(self, *, timing: bool = True) -> dict[str, Any]:
        """The kinematic JSON of :class:`KinematicRun`, plus ``"algorithm"``, the rounds,
        the scans spent per table, the predicted errors and the identification."""
        out = super().to_json(timing=timing)
        out.update({
            "algorithm": "scan_efficient",
            "rounds": [r.as_dict() for r in self.rounds],
            "scans_spent": list(self.scans_spent),
            "predicted_rms_um": [None if not math.isfinite(v) else round(v, 4) for v in self.predicted_rms_um],
            "predicted_rms_sigma_um": [None if not math.isfinite(v) else round(v, 4) for v in self.predicted_rms_sigma_um],
            "identification": None if self.identification is None else self.identification.as_dict(),
            "finish_reason": self.finish_reason,
            "lost": self.lost,
            "scans_per_round": [r.scans for r in self.rounds],
        })
        return out

    def model_table(self) -> Any:
        """The identified model as a drop-in :class:`~ilcrot.kinematic.table.JointTable` that
        computes joints anywhere in the grid's range (:class:`ilcrot.kinematic.model_table.ModelTable`)."""
        from ilcrot.kinematic.model_table import ModelTable

        if self.identification is None:
            raise ValueError("model_table: this run identified no model")
        return ModelTable.of_run(self)


def start_scan_efficient(
    problem: KinematicProblem,
    config: ScanEfficientConfig | None = None,
    *,
    safety: SafetyEnvelope | None = None,
    progress: TextIO | None = None,
) -> Any:
    """The workspace of a scan-efficient run: ``ws.step()`` runs one round (the first scans
    the initial design) and returns whether another follows; ``ws.result()`` is the
    :class:`ScanEfficientRun` so far. ``run_scan_efficient`` is ``start`` + steps until done +
    ``result``, bit for bit. Arguments as :func:`run_scan_efficient`."""
    from ilcrot.kinematic.scan_rounds import Rounds

    problem = instance("problem", problem, KinematicProblem)
    cfg = instance("config", config, ScanEfficientConfig, default=ScanEfficientConfig())
    env = instance("safety", safety, SafetyEnvelope,
                   default=SafetyEnvelope.for_robot(problem.robot) if safety is None else None)
    if progress is not None and not callable(getattr(progress, "write", None)):
        raise TypeError(f"progress: expected a text stream with write() or None, got {type(progress).__name__}")
    return Rounds(problem, cfg, env, progress)


def run_scan_efficient(
    problem: KinematicProblem,
    config: ScanEfficientConfig | None = None,
    *,
    safety: SafetyEnvelope | None = None,
    progress: TextIO | None = None,
) -> ScanEfficientRun:
    """Run the scan-efficient kinematic ILC on ``problem`` (module docs).

    Parameters
    ----------
    problem : KinematicProblem
        Nominal IRISS model, sensor (any :class:`~ilcrot.hardware.TipSensor`), grid, home and,
        in a simulation, the true robot (for the true errors).
    config : ScanEfficientConfig, optional
        Defaults: :class:`ScanEfficientConfig`.
    safety : SafetyEnvelope, optional
        Joint limits and step limits of every table (default that of ``problem.robot``).
    progress : text stream, optional
        One line per round.

    Raises
    ------
    ValueError
        The robot is not a nominal IRISS (the error model is the IRISS's), or the grid leaves
        the envelope.
    """
    ws = start_scan_efficient(problem, config, safety=safety, progress=progress)
    ws.run()
    result: ScanEfficientRun = ws.result()
    return result
