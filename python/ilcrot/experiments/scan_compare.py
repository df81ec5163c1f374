"""Table error against scans spent, on the scenario's rig: the paper's algorithm, ilcrot's
default and the scan-efficient algorithm (with the model alone beneath it, and once more given
the paper's scan count), for the demo's figure and results.json's ``"scan_efficiency"``."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Literal, TextIO

import numpy as np

from ilcrot.experiments.pipeline import KinematicOutcome, robots, run_kinematic
from ilcrot.experiments.scenario import Scenario
from ilcrot.kinematic import KinematicAlgorithm, ScanEfficientConfig
from ilcrot.kinematic.model_table import midpoints, offgrid_errors
from ilcrot.kinematic.scan_curves import plot_scans_vs_error, scan_goals

__all__ = ["compare_on_rig"]


def _scan_efficient(sc: Scenario, cfg: ScanEfficientConfig, progress: TextIO | None) -> KinematicOutcome:
    return run_kinematic(sc, KinematicAlgorithm.scan_efficient(cfg), progress=progress)


def compare_on_rig(sc: Scenario, paper: KinematicOutcome, ilcrot: KinematicOutcome, path: str | Path,
                   *, progress: TextIO | None = None) -> dict[str, Any]:
    """Run the scan-efficient algorithm on ``sc``'s rig three ways (as configured, without its
    correction above the model, and with the paper's scan count as its budget), draw the
    figure to ``path`` beside the two loops already run, and return the curves, the goals
    (scans to reach the paper's error, error at its scan count) and the true error between the
    grid's roll nodes for interpolation and for the model."""
    cfg = ScanEfficientConfig()
    curves = {"paper_algorithm": paper.curve("paper's algorithm"), "ilcrot": ilcrot.curve("ilcrot default")}
    ours = _scan_efficient(sc, cfg, progress)
    curves["scan_efficient"] = ours.curve("scan-efficient")
    floor = _scan_efficient(sc, dataclasses.replace(cfg, correct=False), None).curve("model alone")
    budget = dataclasses.replace(cfg, max_scans=curves["paper_algorithm"].total_scans, uncertainty_fraction=0.05,
                                 target_um=0.01, max_rounds=100, scans_per_round=max(cfg.scans_per_round, 24))
    same = _scan_efficient(sc, budget, None)
    curves["scan_efficient_same_scans"] = same.curve("scan-efficient, the paper's scan count")
    curves["model_alone"] = floor
    plot_scans_vs_error([curves[k] for k in ("paper_algorithm", "ilcrot", "scan_efficient", "scan_efficient_same_scans")],
                        path, floor=floor, title="True table error against volume scans spent")
    truth, _, _ = robots(sc)
    grid = paper.run.grid
    d, r = np.asarray(grid.depth_mm), midpoints(grid.roll_rad)
    off = {}
    cases: tuple[tuple[str, Any, Literal["bilinear", "hermite"]], ...] = (
        ("bilinear", paper.run.table(), "bilinear"), ("hermite", paper.run.table(), "hermite"),
        ("model", ours.run.model_table(), "bilinear"))  # type: ignore[attr-defined]
    for name, table, method in cases:
        off[name] = round(float(np.sqrt(np.mean(offgrid_errors(table, truth, d, r, method) ** 2))), 4)
    return {
        "curves": {k: c.as_dict() for k, c in curves.items()},
        "goals": scan_goals(curves["paper_algorithm"], curves["scan_efficient"], curves["scan_efficient_same_scans"]),
        "offgrid_rms_um": off,
        "rounds": [rd.as_dict() for rd in ours.run.rounds],  # type: ignore[attr-defined]
        "figure": Path(path).name,
    }
