"""The dynamic ILC's saturation decisions, each against a hand-computed case: where the reference
is infeasible, what the output's saturated samples are, the margins the projection keeps, and the
mask helpers behind them."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from ilcrot.dynamic.config import DynamicILCConfig
from ilcrot.dynamic.learning import (
    feasible_reference,
    output_saturated,
    project,
    reference_infeasible,
    update,
)
from ilcrot.dynamic.problem import ActuatorLimits, DynamicProblem
from ilcrot.dynamic.saturation import InfeasibleSegment, dilate, dilate_rows, runs

FS_HZ = 100.0
# asymmetric ranges, so that hi - lo and hi + lo differ
LIMITS = (ActuatorLimits(-1.0, 3.0, 2.0), ActuatorLimits(-2.0, 0.5, 50.0))


class _Servo:
    """A servo without parameters: the problem takes its limits as given (or none)."""

    def run(self, u: np.ndarray) -> np.ndarray:
        return u


def _problem(reference: np.ndarray, limits: tuple[ActuatorLimits, ...] | None = LIMITS) -> DynamicProblem:
    return DynamicProblem(reference, _Servo(), fs_hz=FS_HZ, limits=limits, names=("a", "b")[: len(reference)],
                          units=("rad", "mm")[: len(reference)])


def test_the_reference_is_masked_beyond_the_range_and_reported_where_too_fast() -> None:
    r = np.zeros((2, 40))
    r[0, 10:15] = [3.0, 3.5, 4.0, 3.5, 3.0]  # at the limit (not beyond), then up to 1 above it
    r[1, 20:23] = -2.5  # 0.5 below position_min
    r[1, 30:] = 0.0
    mask, segs = reference_infeasible(_problem(r))
    want = np.zeros_like(mask)
    want[0, 11:14] = True  # exactly at position_max is reachable
    want[1, 20:23] = True
    np.testing.assert_array_equal(mask, want)
    pos = [(s.joint, s.start_s, s.end_s, s.demand, s.limit, s.excess) for s in segs if s.kind == "position"]
    assert pos == [("a", 0.11, 0.14, 4.0, 3.0, 1.0), ("b", 0.2, 0.23, -2.5, -2.0, 0.5)]
    # joint a's central differences at 100 Hz reach (3.5 - 0) / 2 x 100 = 175 /s on the way up
    # and down (0 at its peak) against a top speed of 2 /s: two stretches, reported, never masked
    rate = [(s.start_s, s.end_s, s.demand, s.limit, s.excess) for s in segs if s.kind == "rate" and s.joint == "a"]
    assert rate == [(0.09, 0.12, 175.0, 2.0, 173.0), (0.13, 0.16, 175.0, 2.0, 173.0)]
    assert all(np.isnan(s.max_error) for s in segs)


def test_a_reference_inside_the_limits_or_without_any_is_feasible() -> None:
    r = np.vstack([np.linspace(-0.5, 2.5, 400), np.linspace(0.2, -1.5, 400)])  # 0.75 /s and 0.43 /s
    mask, segs = reference_infeasible(_problem(r))
    assert not mask.any() and segs == []
    mask, segs = reference_infeasible(_problem(r, None))
    assert not mask.any() and segs == []


def test_the_feasible_reference_keeps_a_margin_of_the_range_at_both_ends() -> None:
    cfg = DynamicILCConfig(position_margin=0.1)
    r = np.array([[-5.0, 0.0, 5.0], [-5.0, 0.0, 5.0]])
    # margins 0.1 x (3 - (-1)) = 0.4 and 0.1 x (0.5 - (-2)) = 0.25
    np.testing.assert_allclose(feasible_reference(_problem(r), cfg), [[-0.6, 0.0, 2.6], [-1.75, 0.0, 0.25]], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(feasible_reference(_problem(r, None), cfg), r)


def test_the_projection_keeps_the_position_margin_and_the_rate_margin() -> None:
    cfg = DynamicILCConfig(position_margin=0.1, rate_margin=0.25)
    u = np.vstack([np.linspace(0.0, 10.0, 200), np.linspace(0.0, -10.0, 200)])
    p = project(_problem(u), cfg, u)
    # joint a: 0.75 x 2 /s at 100 Hz is 0.015 a sample, its top 3 - 0.4
    np.testing.assert_allclose(np.diff(p[0])[:5], 0.015, rtol=1e-12)
    assert p[0].max() == pytest.approx(2.6, abs=1e-12)
    # joint b: fast enough (0.375 a sample) to reach its bottom, -2 + 0.25
    assert p[1].min() == pytest.approx(-1.75, abs=1e-12)
    assert np.abs(np.diff(p[1])).max() <= 0.375 + 1e-12


def test_the_output_at_rest_is_saturated_from_the_edge_of_the_margin_on() -> None:
    cfg = DynamicILCConfig(position_margin=0.1, rate_margin=0.25)
    tol = (0.1 * 4.0, 0.1 * 2.5)  # 0.1 of each joint's range
    for edge, inward in ((3.0 - tol[0], -1e-9), (-1.0 + tol[0], 1e-9)):
        for y0, want in ((edge, True), (edge + inward, False)):
            y = np.array([[y0] * 5, [0.0] * 5])
            np.testing.assert_array_equal(output_saturated(_problem(y), cfg, y), [[want] * 5, [False] * 5])
    for edge, inward in ((0.5 - tol[1], -1e-9), (-2.0 + tol[1], 1e-9)):
        for y0, want in ((edge, True), (edge + inward, False)):
            y = np.array([[0.0] * 5, [y0] * 5])
            np.testing.assert_array_equal(output_saturated(_problem(y), cfg, y), [[False] * 5, [want] * 5])
    y = np.zeros((2, 5))
    assert not output_saturated(_problem(y, None), cfg, y).any()


def test_the_output_is_saturated_from_the_rate_margin_below_the_top_speed_on() -> None:
    cfg = DynamicILCConfig(position_margin=0.1, rate_margin=0.25)
    # at 96 Hz a step of 2^-6 a sample is exactly 1.5 /s: (1 - 0.25) x joint a's top speed of 2 /s
    fs = 96.0
    k = np.arange(40, dtype=np.float64)
    for per_sample, want in ((2.0**-6, True), (2.0**-6 * 1.2, True), (2.0**-6 * (1 - 1e-6), False)):
        y = np.vstack([k * per_sample, np.zeros(40)])
        p = DynamicProblem(y, _Servo(), fs_hz=fs, limits=LIMITS, names=("a", "b"), units=("rad", "mm"))
        np.testing.assert_array_equal(output_saturated(p, cfg, y), np.vstack([np.full(40, want), np.zeros(40, dtype=bool)]))


def test_the_update_says_an_overflow_names_the_learning_gain() -> None:
    cfg = DynamicILCConfig(method="phase_only", cutoff_hz=None)
    e = np.full((1, 8), 1e10)
    with pytest.raises(ValueError, match=r"^learning_gain: the update overflowed float64 .* of order 1$"):
        update(np.zeros((1, 8)), e, np.array([[1.0, 0.5]]), cfg, FS_HZ, np.array([1e308]))


def test_runs_finds_every_stretch_the_last_one_included() -> None:
    mask = np.array([True, True, False, False, True, False, True, True])
    assert runs(mask) == [(0, 2), (4, 5), (6, 8)]
    assert runs(mask[2:6]) == [(2, 3)]
    assert runs(np.zeros(4, dtype=bool)) == []


def test_dilate_widens_each_stretch_by_its_own_amounts_inside_the_array() -> None:
    mask = np.zeros(12, dtype=bool)
    mask[2] = True
    mask[7:9] = True
    want = np.zeros(12, dtype=bool)
    want[0:4] = True  # 2 before the first stretch, 1 after
    want[5:10] = True
    np.testing.assert_array_equal(dilate(mask, 2, 1), want)
    np.testing.assert_array_equal(dilate(mask, 0, 0), mask)
    np.testing.assert_array_equal(dilate(mask, 20, 20), np.ones(12, dtype=bool))
    two = np.stack([mask, np.roll(mask, 1)])
    np.testing.assert_array_equal(dilate_rows(two, 1), np.stack([dilate(mask, 1, 1), dilate(np.roll(mask, 1), 1, 1)]))


def test_an_infeasible_segment_is_frozen() -> None:
    seg = InfeasibleSegment("a", "rad", "position", 0.0, 1.0, 4.0, 3.0, 1.0, 0.5)
    with pytest.raises(dataclasses.FrozenInstanceError):
        seg.excess = 0.0  # type: ignore[misc]
