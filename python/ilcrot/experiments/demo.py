"""``ilcrot demo``: the whole method on the simulated rig, the paper's algorithm beside ilcrot's,
with the paper's figures, the error budget, the insertion trials and a report.

The pipeline, as the paper runs it on the real robot, twice on the same rig (same seed, same
robot, same noise streams): once with the paper's algorithms, once with ilcrot's.

1. **Registration.** The robot is commanded to a few tip positions around home; each tip is
   measured by the simulated OCT in scanner coordinates and the rigid OCT-to-robot registration
   is fitted to them. The scanner starts from a rough set-up estimate (1°, 0.2 mm).
2. **Kinematic ILC** with the OCT in the loop over the grid of roll angles and depths, then the
   roll measured again, before and after, five times (the paper's Fig. 5).
3. **Interpolation** of the learned table into the fast trajectory q*(t).
4. **Identification and dynamic ILC** on the simulated servos.
5. **The error budget** (:mod:`ilcrot.experiments.budget`) and the **insertion trials**
   (:mod:`ilcrot.trials`).

Everything is seeded by the scenario, so the same scenario gives the same numbers.
"""

from __future__ import annotations

import math
import sys
import time
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np
from numpy.typing import NDArray

from ilcrot._core import __version__
from ilcrot.dynamic import result_json
from ilcrot._internal.workers import ignore_sigint
from ilcrot.experiments import figures
from ilcrot.experiments.budget import Budget, run_budget
from ilcrot.experiments.demo_report import comparisons, report_sections
from ilcrot.experiments.metrics import path_error, trajectory_error
from ilcrot.experiments.pipeline import (
    DynamicOutcome,
    KinematicOutcome,
    fast_trajectory,
    register_scanner,
    robots,
    run_dynamic,
    run_kinematic,
)
from ilcrot.experiments.report import write_json, write_report
from ilcrot.experiments.scan_compare import compare_on_rig
from ilcrot.experiments.scenario import Scenario, paper_scenario
from ilcrot.experiments.sources_table import scenario_sources
from ilcrot.kinematic import KinematicRun
from ilcrot.sim.sensors import default_oct_from_robot

__all__ = ["DemoResult", "fast_trajectory", "register_scanner", "run_demo"]

#: The figures in the paper's order, then the ones beyond it: (file, caption).
FIGURES = (
    ("fig5_tip_paths.png", "Fig. 5 — tip path during the roll before and after the kinematic ILC (ilcrot), 5 repetitions"),
    ("fig6_tool_in_volume.png", "Fig. 6 — the tool in an OCT volume: B-scan, segmented surface, cylinder and tip"),
    ("fig7_rms_per_iteration.png", "Fig. 7 — RMS tip error per kinematic ILC iteration, the paper's algorithm and ilcrot's"),
    ("fig8_fast_trajectory.png", "Fig. 8 — the fast trajectory: tip path, trajectory and path errors before and after the dynamic ILC"),
    ("fig9_dynamic_ilc.png", "Fig. 9 — dynamic ILC: command, output and error per joint over the iterations"),
    ("scans_vs_error.png", "Beyond the paper: true table error against volume scans spent, three algorithms on the same rig"),
    ("budget.png", "The error budget: the residual each source of the rig leaves alone, both algorithms"),
)


@dataclass(frozen=True)
class DemoResult:
    """What a demo run wrote: the output directory, the results and the files."""

    out_dir: Path
    results: dict[str, Any]
    files: tuple[Path, ...]


class _Stages:
    """Progress of the demo's stages on a text stream (stderr by default)."""

    def __init__(self, stream: TextIO | None, total: int) -> None:
        self.stream, self.total, self.k, self.t0 = stream, total, 0, time.perf_counter()

    def __call__(self, what: str) -> None:
        self.k += 1
        if self.stream is not None:
            elapsed = time.perf_counter() - self.t0
            bar = "#" * self.k + "." * (self.total - self.k)
            print(f"ilcrot demo [{bar}] {self.k}/{self.total} {what} (t = {elapsed:.0f} s)", file=self.stream, flush=True)


@dataclass
class _Runs:
    """Everything the demo ran, for the figures, the report and results.json."""

    sc: Scenario
    paper: KinematicOutcome
    ilcrot: KinematicOutcome
    q_ref: NDArray[np.float64] = field(default_factory=lambda: np.zeros((4, 0)))
    dyn_paper: DynamicOutcome | None = None
    dyn_ilcrot: DynamicOutcome | None = None
    extra: dict[str, Any] = field(default_factory=dict)


def _roll_paths(sensor: Any, table: NDArray[np.float64], reference_mm: NDArray[np.float64], repeats: int) -> list[NDArray[np.float64]]:
    """The measured tip over the roll (one depth's row of a joint table), ``repeats`` times, µm."""
    return [(np.array([sensor.measure(q) for q in table]) - reference_mm) * 1000.0 for _ in range(repeats)]


def _repeatability_um(paths: list[NDArray[np.float64]]) -> float:
    """RMS (over the poses) of the spread of repeated measurements of one pose, µm."""
    stack = np.stack(paths)  # (repeats, n, 3)
    if len(stack) < 2:
        return float("nan")
    return float(np.sqrt(np.mean(np.sum(np.var(stack, axis=0, ddof=1), axis=1))))


def _tool_points(volume: NDArray[np.float32] | NDArray[np.uint8], voxel_um: NDArray[np.float64], found: Any) -> NDArray[np.float64]:
    """The strong echoes within 1.5 radii of the fitted centre line, behind the tip, µm."""
    pts = np.argwhere(volume >= found.threshold) * voxel_um
    rel = pts - np.asarray(found.tip_um)
    along = rel @ np.asarray(found.axis)
    radial = np.linalg.norm(rel - along[:, None] * np.asarray(found.axis), axis=1)
    kept: NDArray[np.float64] = pts[(radial <= 1.5 * found.radius_um) & (along <= voxel_um.max())]
    return kept


def _fig5(runs: _Runs, path: Path) -> dict[str, Any]:
    """Fig. 5: the roll at the first depth, before and after ilcrot's learning, measured again."""
    run, sensor, sc = runs.ilcrot.run, runs.ilcrot.sensor, runs.sc
    ref0 = run.reference_mm[0]
    before = _roll_paths(sensor, run.q[0][0], ref0, sc.kinematic.repeats)
    after = _roll_paths(sensor, run.q[-1][0], ref0, sc.kinematic.repeats)
    figures.tip_paths(before, after, roll_deg=np.asarray(sc.kinematic.grid.roll_deg), path=path)
    return {"repeatability_um": _repeatability_um(after),
            "peak_before_um": float(max(np.linalg.norm(p, axis=1).max() for p in before)),
            "peak_after_um": float(max(np.linalg.norm(p, axis=1).max() for p in after))}


def _fig6(runs: _Runs, path: Path) -> dict[str, Any]:
    """Fig. 6: one volume of the rig's scanner (its beam, the paper's cannula, its artefacts)
    with the tool at a learned pose, and what the extraction found in it. The volume's depth
    is optical; the figure and the errors are in geometric µm (depth / the medium's index)."""
    sc, run = runs.sc.effective(), runs.ilcrot.run
    truth, _, _ = robots(sc)
    pose = np.asarray(truth.pose(run.q[-1][0][len(sc.kinematic.grid.roll_deg) // 2]))
    seed = int(np.random.default_rng([sc.seed, 0xF16]).integers(2**31))
    scanner = sc.oct.scanner()
    rotation = default_oct_from_robot()[:3, :3] @ pose[:3, :3]  # the tool frame in the scanner's
    field_um = scanner.field_um()
    tip_in_field = (0.5 + np.array([0.15, 0.0, 0.1])) * field_um
    scan = scanner.render(rotation, tip_in_field, np.zeros(3), scanner.voxel_um, seed)
    found = scanner.extract(scan.volume, scan.voxel_um)
    voxel_geo = np.asarray(scan.voxel_um, dtype=np.float64) / np.array([1.0, 1.0, scanner.beam.medium_index])
    figures.tool_in_volume(scan.volume, voxel_geo, _tool_points(scan.volume, voxel_geo, found),
                           found.tip_um, found.axis, found.radius_um, true_tip_um=scan.tip_um, path=path)
    return {"tip_error_um": float(np.linalg.norm(np.asarray(found.tip_um) - scan.tip_um)),
            "radius_um": float(found.radius_um), "n_points": int(found.n_points), "residual_um": float(found.residual_um),
            "shape": list(scanner.shape), "voxel_um": [float(v) for v in scanner.voxel_um]}


def _fast(runs: _Runs) -> dict[str, Any]:
    """The tip along the fast trajectory: off the insertion line (kinematics and interpolation),
    and its trajectory and path errors before and after the dynamic ILC (true kinematics of the
    encoder joints)."""
    assert runs.dyn_ilcrot is not None
    sc, q_ref, res = runs.sc, runs.q_ref, runs.dyn_ilcrot.result
    truth, _, _ = robots(sc)
    desired = np.asarray(truth.tip(q_ref.T))
    tips = [np.asarray(truth.tip(res.outputs[k].T)) for k in (0, -1)]
    decim = max(1, q_ref.shape[1] // 2500)  # the desired polyline at ≤ 2500 segments
    path = [path_error(desired[::decim], t) * 1000.0 for t in tips]
    traj = [trajectory_error(desired, t) * 1000.0 for t in tips]
    hold = {}
    for name, out in (("paper_algorithm", runs.paper), ("ilcrot", runs.ilcrot)):
        line = np.asarray(truth.tip(out.run.q[-1][:, 0, :]))
        hold[name] = float((path_error(line, np.asarray(truth.tip(fast_trajectory(out.run, sc).T))) * 1000.0).max())
    runs.extra["fast_arrays"] = (desired, tips, traj, path)
    return {
        "duration_s": float(q_ref.shape[1] / sc.trajectory.fs_hz),
        "hold_um_max": hold,
        "trajectory_error_um_max": {"before": float(traj[0].max()), "after": float(traj[1].max())},
        "path_error_um_max": {"before": float(path[0].max()), "after": float(path[1].max())},
    }


def _figures(runs: _Runs, out: Path, budget: Budget | None) -> list[Path]:
    """Figs. 7-9 and the budget's bars (5 and 6 are drawn where their data is measured)."""
    from ilcrot.experiments.budget_figure import budget_bars

    files = [out / name for name, _ in FIGURES]
    p, k = runs.paper.run, runs.ilcrot.run
    extra = {"paper's algorithm, measured": p.rms_um, "paper's algorithm, true": p.true_rms_um or [],
             "ilcrot, true (simulation only)": k.true_rms_um or []}
    figures.rms_per_iteration(k.rms_um, max_um=k.max_um, noise_floor_um=runs.extra["fig5"]["repeatability_um"],
                              extra=extra, path=files[2])
    desired, tips, traj, path = runs.extra["fast_arrays"]
    t = np.arange(runs.q_ref.shape[1]) / runs.sc.trajectory.fs_hz
    figures.fast_trajectory(t, (desired - desired[0]) * 1000.0, (tips[0] - desired[0]) * 1000.0, traj[0], path[0],
                            after=((tips[1] - desired[0]) * 1000.0, traj[1], path[1]), path=files[3])
    assert runs.dyn_ilcrot is not None
    res, n = runs.dyn_ilcrot.result, runs.sc.dynamic.iterations
    shown = sorted({0, 1, 2, min(6, n), n})
    figures.dynamic_joints(t, _display(runs.q_ref), [_display(res.commands[j]) for j in shown],
                           [_display(res.outputs[j]) for j in shown], iterations=shown, path=files[4])
    written = files[:5]
    if budget is not None:
        budget_bars(budget, files[6])
        written.append(files[6])
    return written


def _display(q: NDArray[np.float64]) -> NDArray[np.float64]:
    """Joints in display units: deg for q1, q2, q4 and mm for q3."""
    out = np.degrees(q)
    out[2] = q[2]
    return out


def _kinematic(sc: Scenario, stage: _Stages, progress: TextIO | None) -> tuple[KinematicOutcome, KinematicOutcome]:
    stage("kinematic ILC, the paper's algorithm, with the OCT in the loop")
    paper = run_kinematic(sc, sc.kinematic.paper_algorithm, progress=progress)
    stage("kinematic ILC, ilcrot's algorithm, on the same rig")
    ilcrot = run_kinematic(sc, sc.kinematic.algorithm, progress=progress)
    return paper, ilcrot


def _dynamic(runs: _Runs, stage: _Stages, progress: TextIO | None) -> None:
    sc = runs.sc
    runs.q_ref = fast_trajectory(runs.ilcrot.run, sc)
    stage("dynamic ILC, the paper's algorithm, on the fast trajectory")
    runs.dyn_paper = run_dynamic(sc, runs.q_ref, sc.dynamic.paper_algorithm, progress=progress)
    stage("dynamic ILC, ilcrot's algorithm, on the same servos")
    runs.dyn_ilcrot = run_dynamic(sc, runs.q_ref, sc.dynamic.algorithm, progress=progress)


def _kinematic_json(run: KinematicRun) -> dict[str, Any]:
    out = run.summary()
    out.update({"true_max_um": run.to_json()["true_max_um"] if run.true_rms_um else None,
                "iterations": run.iterations, "elapsed_s": round(run.elapsed_s, 2),
                "iterations_to_25um": run.iterations_to(25.0), "stop_reason": run.stop_reason,
                "safety": run.safety_summary()})
    return out


def _dynamic_json(outcome: DynamicOutcome) -> dict[str, Any]:
    out = result_json(outcome.result, outcome.ilc.problem, noise_floor=outcome.floor)
    first = min(6, outcome.result.max_error.shape[0] - 1)
    out["tracking_error_6_to_last"] = [float(v) for v in outcome.result.tracking_error(first)]
    return out


def _results(runs: _Runs, budget: Budget | None, trials: Any, elapsed: float) -> dict[str, Any]:
    assert runs.dyn_paper is not None and runs.dyn_ilcrot is not None
    sc = runs.sc
    return {
        "scenario": {"name": sc.name, **sc.as_dict()},
        "kinematic": {"paper_algorithm": _kinematic_json(runs.paper.run), "ilcrot": _kinematic_json(runs.ilcrot.run)},
        "dynamic": {"paper_algorithm": _dynamic_json(runs.dyn_paper), "ilcrot": _dynamic_json(runs.dyn_ilcrot)},
        "budget": budget.as_json() if budget is not None else [],
        "budget_summary": budget.summary_json() if budget is not None else None,
        "trials": trials.to_json() if trials is not None else None,
        "registration": runs.ilcrot.registration,
        "fast_trajectory": runs.extra["fast"],
        "roll_measured": runs.extra["fig5"],
        "oct_example": runs.extra["fig6"],
        "scan_efficiency": runs.extra["scans"],
        "sources": [{"key": s.key, "kind": s.kind, "source": s.source} for s in scenario_sources(sc)],
        "version": __version__,
        "seed": sc.seed,
        "elapsed_s": round(elapsed, 1),
    }


def _start_budget(sc: Scenario, with_budget: bool) -> tuple[ProcessPoolExecutor | None, Future[Budget] | None]:
    """The budget runs in a worker process of its own (its rows in more) while the demo goes on."""
    if not with_budget:
        return None, None
    import multiprocessing

    pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"), initializer=ignore_sigint)
    return pool, pool.submit(run_budget, sc, progress=None)


def run_demo(
    scenario: Scenario | None = None,
    out_dir: str | Path = "ilcrot-demo",
    *,
    progress: TextIO | None = sys.stderr,
    budget: bool = True,
    trials: bool = True,
) -> DemoResult:
    """Run the whole pipeline on the simulation and write figures, reports and results.json.

    Parameters
    ----------
    scenario
        The scenario (default: :func:`ilcrot.experiments.scenario.paper_scenario`).
    out_dir
        Where to write the figures, ``report.md``, ``report.html`` and ``results.json``.
    progress
        Stream for progress lines (None: quiet).
    budget, trials
        Run the error budget and the insertion trials (both on by default).
    """
    sc = scenario or paper_scenario()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    stage = _Stages(progress, 9)
    pool, budget_future = _start_budget(sc, budget)
    try:
        paper, ilcrot = _kinematic(sc, stage, progress)
        runs = _Runs(sc, paper, ilcrot)
        stage(f"measuring the roll before and after, {sc.kinematic.repeats} times; a tool volume")
        runs.extra["fig5"] = _fig5(runs, out / FIGURES[0][0])
        runs.extra["fig6"] = _fig6(runs, out / FIGURES[1][0])
        stage("scan-efficient kinematic ILC: identify the robot, scan only where it matters")
        runs.extra["scans"] = compare_on_rig(sc, paper, ilcrot, out / FIGURES[5][0])
        _dynamic(runs, stage, progress)
        runs.extra["fast"] = _fast(runs)
        stage("insertion trials")
        trial_result = _trials(runs, progress) if trials else None
        stage("error budget (every source alone, both algorithms)")
        the_budget = budget_future.result() if budget_future is not None else None
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
    stage("figures and report")
    files = [out / FIGURES[0][0], out / FIGURES[1][0], out / FIGURES[5][0], *(_figures(runs, out, the_budget)[2:])]
    if trial_result is not None:
        files += trial_result.write_figures(out)
    elapsed = time.perf_counter() - t0
    results = _results(runs, the_budget, trial_result, elapsed)
    rows = comparisons(results)
    results["comparisons"] = [r.as_dict() for r in rows]
    shown = [(cap, out / name) for name, cap in FIGURES if (out / name).exists()]
    shown += [(f"Insertion trials — {p.stem.replace('_', ' ')}", p) for p in files if p.name.startswith("trials")]
    md, page = write_report(out, title=f"ilcrot {__version__} demo: precise rotational insertion on the simulated IRISS",
                            comparisons=rows, sections=report_sections(results, trial_result), figures=shown)
    res_path = write_json(out / "results.json", results)
    if progress is not None:
        print(f"ilcrot demo: wrote {len(files)} figures, {md.name}, {page.name} and {res_path.name} to {out} "
              f"in {elapsed:.0f} s", file=progress)
    return DemoResult(out, results, (*files, md, page, res_path))


def _trials(runs: _Runs, progress: TextIO | None) -> Any:
    from ilcrot.trials import run_trials

    return run_trials(runs.sc.effective(), runs.ilcrot.run, progress=progress)


def _finite(v: float | None) -> float | None:
    return v if v is not None and math.isfinite(v) else None
