"""The error budget: what limits the method on the rig, and by how much each of ilcrot's means
pushes it.

Each row runs the paper's algorithm and ilcrot's on the scenario's rig with one set of error
sources on: ``"all"`` (the rig as it is), ``"none"`` (every source off: the ideal rig), and
every source alone. A row records the residual each leaves:

* **kinematic**: the true table error at the end of the kinematic ILC (µm; the RMS over the
  corrected grid points of the true tip at the learned joints against the true reference, see
  :class:`ilcrot.KinematicRun`), on the budget's grid (``budget.grid``: a residual is an RMS
  over points, so a coarser grid estimates the same one for a fraction of the scans);
* **dynamic**: q4's max tracking error, averaged over iterations 6 to the last (deg), on the
  fast trajectory of the uncorrected table (the joints' tracking error does not depend on the
  sub-degree corrections the kinematic ILC adds to it).

The two stages are independent (the kinematic ILC never runs the servos, the dynamic ILC
never scans), so a row only reruns the stage whose sources it changes: a servo source alone
leaves the kinematic residual of the "none" row, exactly. Sources that add independently add
in quadrature above the floor the ideal rig leaves:

    Q = sqrt(none² + Σ_s (alone_s² − none²)),

and :func:`quadrature` compares Q with the "all" row (0.7-1.3x when the sources do not
interact). A second table switches each of ilcrot's means off on the full rig, one at a time.
"""

from __future__ import annotations

import dataclasses
import math
import multiprocessing
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Any, TextIO

import numpy as np
from numpy.typing import NDArray

from ilcrot._internal.progress import Progress
from ilcrot.dynamic import DynamicILCConfig
from ilcrot._internal.workers import ignore_sigint
from ilcrot.experiments.pipeline import fast_trajectory, robots, run_dynamic, run_kinematic
from ilcrot.experiments.rig import error_sources, only_sources, switch_off
from ilcrot.experiments.scenario import Scenario
from ilcrot.kinematic import JointTable, KinematicAlgorithm
from ilcrot.kinematic.algorithm import MEANS as KINEMATIC_MEANS

__all__ = ["DYNAMIC_MEANS", "Budget", "BudgetRow", "MeanRow", "quadrature", "run_budget"]

#: ilcrot's means beyond the paper in the dynamic ILC, each with the field values that switch it off.
DYNAMIC_MEANS: dict[str, dict[str, Any]] = {
    "norm_optimal": {"method": "phase_only"},
    "align": {"align": False},
    "decreasing_gain": {"decreasing_gain": False},
    "saturation_aware": {"saturation_aware": False},
}

#: First iteration of the dynamic residual's window (the paper reports iteration 6).
DYNAMIC_FIRST = 6


@dataclass(frozen=True)
class BudgetRow:
    """One row: the residuals with ``source`` alone (or all, or none) on the rig.

    ``kinematic_um`` / ``dynamic_q4_deg`` are the paper's algorithm's; ``ilcrot_*`` ilcrot's.
    ``stage`` says which stage the source lives in (``"kinematic"``, ``"dynamic"``, ``"both"``).
    """

    source: str
    stage: str
    kinematic_um: float
    dynamic_q4_deg: float
    ilcrot_kinematic_um: float
    ilcrot_dynamic_q4_deg: float

    def as_dict(self) -> dict[str, Any]:
        """DESIGN's budget row ``{"source", "kinematic_um", "dynamic_q4_deg"}`` (the paper's
        algorithm), with ilcrot's under ``"ilcrot"``."""
        return {
            "source": self.source,
            "stage": self.stage,
            "kinematic_um": _r(self.kinematic_um),
            "dynamic_q4_deg": _r(self.dynamic_q4_deg),
            "ilcrot": {"kinematic_um": _r(self.ilcrot_kinematic_um), "dynamic_q4_deg": _r(self.ilcrot_dynamic_q4_deg)},
        }


@dataclass(frozen=True)
class MeanRow:
    """ilcrot on the full rig with one of its means switched off."""

    mean: str
    stage: str
    residual: float
    unit: str

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {"mean": self.mean, "stage": self.stage, "residual": _r(self.residual), "unit": self.unit}


@dataclass
class Budget:
    """The budget's rows, its means table and the quadrature check of both stages."""

    rows: list[BudgetRow]
    means: list[MeanRow]
    elapsed_s: float
    notes: list[str] = field(default_factory=list)

    def row(self, source: str) -> BudgetRow:
        """The row of ``source`` (``"all"``, ``"none"`` or a source's name)."""
        for r in self.rows:
            if r.source == source:
                return r
        raise KeyError(source)

    def quadrature(self) -> dict[str, dict[str, float]]:
        """Q (see the module docs), the "all" residual and their ratio, per stage and algorithm."""
        out: dict[str, dict[str, float]] = {}
        for key in ("kinematic_um", "dynamic_q4_deg", "ilcrot_kinematic_um", "ilcrot_dynamic_q4_deg"):
            stage = "dynamic" if "dynamic" in key else "kinematic"
            alone = [getattr(r, key) for r in self.rows if r.source not in ("all", "none") and r.stage in (stage, "both")]
            q = quadrature(getattr(self.row("none"), key), alone)
            total = getattr(self.row("all"), key)
            out[key] = {"quadrature": q, "all": total, "ratio": q / total if total > 0 else math.nan}
        return out

    def as_json(self) -> list[dict[str, Any]]:
        """results.json's ``"budget"``: one row a source, plus "all" and "none"."""
        return [r.as_dict() for r in self.rows]

    def summary_json(self) -> dict[str, Any]:
        """The means table, the quadrature check and the notes (results.json's ``"budget_summary"``)."""
        return {
            "means": [m.as_dict() for m in self.means],
            "quadrature": {k: {kk: _r(vv) for kk, vv in v.items()} for k, v in self.quadrature().items()},
            "notes": self.notes,
            "elapsed_s": round(self.elapsed_s, 1),
        }


def _r(v: float) -> float | None:
    return round(float(v), 4) if math.isfinite(v) else None


def quadrature(none: float, alone: Sequence[float]) -> float:
    """sqrt(none² + Σ (a² − none²)): the residual of independent sources above the ideal floor."""
    return math.sqrt(max(none**2 + sum(a**2 - none**2 for a in alone), 0.0))


# --- the work, as picklable tasks ------------------------------------------------------------


#: Servo seeds a dynamic row averages over: one trial's max error is a draw of the start
#: jitter, so single runs scatter by tens of percent.
DYNAMIC_SEEDS = 3


def _kinematic_task(sc: Scenario, algorithm: KinematicAlgorithm) -> tuple[float, str | None]:
    try:
        run = run_kinematic(sc, algorithm, grid=sc.budget.grid).run
    except ValueError as exc:  # a row the rig cannot run is reported, not fatal to the budget
        return math.nan, f"{type(exc).__name__}: {exc}"
    return (float(run.true_rms_um[-1]) if run.true_rms_um else math.nan), None


def _dynamic_task(sc: Scenario, q_ref: NDArray[np.float64], config: DynamicILCConfig) -> tuple[float, str | None]:
    values = []
    for k in range(DYNAMIC_SEEDS):
        s = sc.replace(servo=dataclasses.replace(sc.servo, seed_offset=sc.servo.seed_offset + 1000 * k))
        try:
            res = run_dynamic(s, q_ref, config, floor_repeats=2).result
        except ValueError as exc:
            return math.nan, f"{type(exc).__name__}: {exc}"
        first = min(DYNAMIC_FIRST, res.max_error.shape[0] - 1)
        values.append(float(res.tracking_error(first)[3]))
    return float(np.mean(values)), None


def _uncorrected_trajectory(sc: Scenario) -> NDArray[np.float64]:
    """The fast trajectory of the uncorrected table (the grid's nominal joints)."""
    _, _, home = robots(sc)
    grid = sc.kinematic.grid
    return fast_trajectory(JointTable(depth_mm=np.asarray(grid.depth_mm), roll_rad=grid.roll_rad, q=grid.joints(home)), sc)


def _stage_of(keys: list[str]) -> str:
    dyn = [k.startswith("servo.") for k in keys]
    return "dynamic" if all(dyn) else "kinematic" if not any(dyn) else "both"


def _row_scenarios(sc: Scenario) -> list[tuple[str, str, Scenario]]:
    sources = error_sources(sc)
    rows = [("all", "both", sc), ("none", "both", switch_off(sc, list(sources)))]
    rows += [(name, _stage_of(keys), only_sources(sc, [name])) for name, keys in sources.items()]
    return rows


def _stage_key(sc: Scenario, stage: str) -> tuple[str, ...]:
    """The sources of ``stage`` still on in ``sc``: two rows with the same key share a run."""
    eff = sc.effective()
    sources = error_sources(eff)
    on = []
    for name, keys in sources.items():
        if (_stage_of(keys) == "dynamic") != (stage == "dynamic"):
            continue
        off = switch_off(eff, [name])
        if off != eff:
            on.append(name)
    return tuple(sorted(on))


def run_budget(
    scenario: Scenario,
    *,
    workers: int | None = None,
    progress: TextIO | None = sys.stderr,
) -> Budget:
    """Run the budget of ``scenario`` (see the module docs) in ``workers`` processes
    (default ``budget.workers``; 1 runs in this process)."""
    t0 = time.perf_counter()
    base = scenario.effective().replace(sources_off=())
    q_ref = _uncorrected_trajectory(base)
    algos = {"paper": (base.kinematic.paper_algorithm, base.dynamic.paper_algorithm),
             "ilcrot": (base.kinematic.algorithm, base.dynamic.algorithm)}
    rows = _row_scenarios(base)
    jobs: dict[tuple[str, tuple[str, ...], str], tuple[Callable[..., Outcome], tuple[Any, ...]]] = {}
    row_keys = []
    for name, stage, sc in rows:
        kk, dk = ("kinematic", _stage_key(sc, "kinematic")), ("dynamic", _stage_key(sc, "dynamic"))
        row_keys.append((name, stage, kk, dk))
        for alg, (ka, da) in algos.items():
            jobs.setdefault((kk[0], kk[1], alg), (_kinematic_task, (sc, ka)))
            jobs.setdefault((dk[0], dk[1], alg), (_dynamic_task, (sc, q_ref, da)))
    means_jobs: dict[tuple[str, str, str], tuple[Callable[..., Outcome], tuple[Any, ...]]] = {("mean", m, "kinematic"): (_kinematic_task, (base, base.kinematic.algorithm.without(m))) for m in KINEMATIC_MEANS}
    means_jobs.update({("mean", m, "dynamic"): (_dynamic_task, (base, q_ref, _dynamic_without(base.dynamic.algorithm, m)))
                       for m in DYNAMIC_MEANS})
    outcomes = _execute({**jobs, **means_jobs}, workers or base.budget.workers, progress)
    results = {k: v for k, (v, _) in outcomes.items()}
    failures = [f"{'/'.join(str(p) for p in k if p)}: {err}" for k, (_, err) in outcomes.items() if err]
    budget_rows = [
        BudgetRow(name, stage, results[(*kk, "paper")], results[(*dk, "paper")], results[(*kk, "ilcrot")], results[(*dk, "ilcrot")])
        for name, stage, kk, dk in row_keys
    ]
    means = [MeanRow(m, kind, results[("mean", m, kind)], "µm" if kind == "kinematic" else "deg") for (_, m, kind) in means_jobs]
    budget = Budget(budget_rows, means, time.perf_counter() - t0)
    budget.notes = _notes(budget) + _grid_note(base) + [f"a run failed and is left out (null): {f}" for f in failures]
    return budget


def _grid_note(sc: Scenario) -> list[str]:
    """Why the budget's grid is not the whole story, when it is coarser than the loop's."""
    n = len(sc.budget.grid.depth_mm) * len(sc.budget.grid.roll_deg)
    full = len(sc.kinematic.grid.depth_mm) * len(sc.kinematic.grid.roll_deg)
    if n >= full:
        return []
    return [
        f"the kinematic rows run on the budget's grid, {n} points against the loop's {full}: a run about "
        f"{full / n:.0f}x shorter, so what acts over time (the drift; against it, re-measured references and "
        "re-approaches) weighs less here than in a full run; set budget.grid to kinematic.grid for full-length rows"
    ]


def _dynamic_without(config: DynamicILCConfig, mean: str) -> DynamicILCConfig:
    return dataclasses.replace(config, **DYNAMIC_MEANS[mean])


Outcome = tuple[float, "str | None"]


def _execute(jobs: dict[Any, tuple[Callable[..., Outcome], tuple[Any, ...]]], workers: int,
             progress: TextIO | None) -> dict[Any, Outcome]:
    """Run every job (slowest first), in ``workers`` processes when more than one."""
    order = sorted(jobs, key=lambda k: 0 if jobs[k][0] is _kinematic_task else 1)
    out: dict[Any, Outcome] = {}
    with Progress("ilcrot budget", len(order), quiet=progress is None, stream=progress) as bar:
        if workers <= 1:
            for key in order:
                fn, args = jobs[key]
                out[key] = fn(*args)
                bar.update()
            return out
        ctx = multiprocessing.get_context("spawn")  # a forked child can deadlock in rayon
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=ignore_sigint) as pool:
            futures: dict[Future[Outcome], Any] = {pool.submit(jobs[k][0], *jobs[k][1]): k for k in order}
            for fut in _as_completed(futures):
                out[futures[fut]] = fut.result()
                bar.update()
    return out


def _as_completed(futures: dict[Future[Outcome], Any]) -> Any:
    from concurrent.futures import as_completed

    return as_completed(futures)


def _notes(b: Budget) -> list[str]:
    """Why a quadrature check falls outside 0.7-1.3x, where it does."""
    notes = []
    for key, v in b.quadrature().items():
        ratio = v["ratio"]
        if math.isfinite(ratio) and not 0.7 <= ratio <= 1.3:
            who = "ilcrot" if key.startswith("ilcrot") else "the paper's algorithm"
            stage = "dynamic" if "dynamic" in key else "kinematic"
            worst = max((r for r in b.rows if r.source not in ("all", "none")), key=lambda r: getattr(r, key))
            notes.append(
                f"{stage} residual of {who}: the sources alone add up to {ratio:.2f}x the all-on residual "
                f"({'they interact' if ratio < 0.7 else 'the all-on run is better than the sum'}; the largest alone "
                f"is {worst.source}, {getattr(worst, key):.3g})"
            )
    return notes
