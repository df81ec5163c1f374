"""The scan-efficient algorithm's stopping rule on hand-made states: the target (reached only once
repeated scans have judged the model), the round limit and the scan budget, in that order."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
from ilcrot.kinematic.scan_efficient import ScanEfficientConfig
from ilcrot.kinematic.scan_rounds import REPEAT_DOF, Rounds


def _rounds(cfg: ScanEfficientConfig, *, repeat_dof: int = REPEAT_DOF, calls: int = 10, budget: int = 100,
            noise_um: float = 3.0, field_noise_um: float = 3.0, repeat_noise_um: float = 3.0) -> Rounds:
    r = Rounds.__new__(Rounds)  # only the state the stopping rule reads
    r.cfg = cfg
    r.repeat_dof = repeat_dof
    r.calls, r.budget = calls, budget
    # per axis, so that each noise's norm is the given figure
    r.model = SimpleNamespace(noise_um=np.full(3, noise_um / math.sqrt(3.0)))
    r.field_noise_mm = np.full(3, field_noise_um * 1e-3 / math.sqrt(3.0))
    r.repeat_noise_mm = np.full(3, repeat_noise_um * 1e-3 / math.sqrt(3.0))
    return r


def test_the_run_stops_at_the_target_with_twice_the_uncertainty_once_repeats_judged_the_model() -> None:
    r = _rounds(ScanEfficientConfig(target_um=2.0))
    reason, chosen, repeats = r._next(1, 1.0, 0.5)  # 1 + 2 x 0.5 = the target: reached
    assert reason == "the predicted table error 1.00 +- 0.50 um is below the target 2.00 um"
    assert chosen.size == 0 and repeats == []


def test_the_default_target_is_half_the_noise_of_one_scan_the_smaller_of_fit_and_repeats() -> None:
    # the fit's noise 4 um, re-approached poses scatter by 3 um: the target is 1.5 um
    r = _rounds(ScanEfficientConfig(), field_noise_um=4.0, repeat_noise_um=3.0)
    assert r._next(1, 1.1, 0.2)[0] == "the predicted table error 1.10 +- 0.20 um is below the target 1.50 um"
    r = _rounds(ScanEfficientConfig(), field_noise_um=3.0, repeat_noise_um=4.0)
    assert r._next(1, 1.1, 0.2)[0].endswith("below the target 1.50 um")
    # without the correction the identification's own noise stands for the fit's
    r = _rounds(ScanEfficientConfig(correct=False), noise_um=2.0, field_noise_um=9.0, repeat_noise_um=5.0)
    assert r._next(1, 0.5, 0.25)[0].endswith("below the target 1.00 um")


def test_max_rounds_and_the_budget_end_a_run_whose_target_is_not_reached() -> None:
    cfg = ScanEfficientConfig(target_um=2.0, max_rounds=4)
    assert _rounds(cfg)._next(4, 5.0, 0.0)[0] == "max_rounds=4 reached"
    assert _rounds(cfg)._next(5, 1.0, 0.0)[0] != "max_rounds=4 reached"  # the target first
    assert _rounds(cfg, calls=100, budget=100)._next(3, 5.0, 0.0)[0] == "the budget of 100 scans is spent"
    assert _rounds(cfg, calls=101, budget=100)._next(3, 5.0, 0.0)[0] == "the budget of 100 scans is spent"
    # unjudged, a run under the target goes on to the limits
    assert _rounds(cfg, repeat_dof=REPEAT_DOF - 1)._next(4, 0.1, 0.0)[0] == "max_rounds=4 reached"
    assert _rounds(cfg, repeat_dof=REPEAT_DOF - 1, calls=100)._next(3, 0.1, 0.0)[0] == "the budget of 100 scans is spent"


def test_a_finished_run_takes_no_further_step() -> None:
    r = _rounds(ScanEfficientConfig())
    r.finish_reason = None
    assert not r.finished
    r.finish_reason = "max_rounds=4 reached"
    assert r.finished and r.step() is False
