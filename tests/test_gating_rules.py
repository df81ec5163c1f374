"""The measurement gates of the kinematic ILC on scripted scans: which scans a point accepts,
when it is skipped or held, how many scans a reference needs and when one is replaced, and which
scans the row gate and the burst detector send back to be scanned again."""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np
import pytest
from ilcrot.hardware import ScanRejected
from ilcrot.kinematic.gating import GatedSensor
from ilcrot.kinematic.safety import SafetyEnvelope

NOISE_MM = 0.01
GATE_MM = 4.0 * NOISE_MM  # gate_sigma x sigma for sigma = the noise


class _Script:
    """A sensor answering with the given tips in turn (None: the tool was lost)."""

    def __init__(self, answers: Iterable[object]) -> None:
        self.answers = list(answers)
        self.asked: list[np.ndarray] = []

    def measure(self, q: np.ndarray) -> object:
        self.asked.append(q)
        a = self.answers.pop(0)
        if a is None:
            raise ScanRejected("no tool in the volume")
        return a


def _gated(answers: Iterable[object], **env: object) -> GatedSensor:
    return GatedSensor(_Script(answers), SafetyEnvelope(**env), NOISE_MM)  # type: ignore[arg-type]


def _actions(g: GatedSensor) -> list[tuple[int, str, int | None, int | None]]:
    return [(d.iteration, d.action, d.depth_index, d.roll_index) for d in g.decisions]


P = np.array([1.0, 2.0, 3.0])


def test_a_point_averages_the_scans_within_the_gate_of_its_prediction() -> None:
    z = np.zeros(3)  # about the origin, so that a scan on the gate is exactly on it
    inside = np.array([GATE_MM, 0.0, 0.0])  # on the gate: accepted
    outside = np.array([0.0, GATE_MM * (1 + 1e-9), 0.0])
    g = _gated([inside, outside, np.array([-0.01, 0.0, 0.0])], max_attempts=4)
    tip, held = g.point(np.zeros(4), 2, (3, 1, 2), z, NOISE_MM)
    np.testing.assert_allclose(tip, [0.015, 0.0, 0.0], rtol=0, atol=1e-15)
    assert held is None and g.scans == 3
    assert _actions(g) == [(3, "gated", 1, 2)]
    assert g.decisions[0].detail == "scan 40.0 um from the prediction (gate 4 sigma = 40.0 um): scanned again"


def test_a_gated_scan_is_reported_with_its_distance_and_the_gate_in_um() -> None:
    g = _gated([np.array([0.0, 0.0, 1.0]), np.zeros(3)])
    g.point(np.zeros(4), 1, (1, 0, 1), np.zeros(3), 0.2)
    assert g.decisions[0].detail == "scan 1000.0 um from the prediction (gate 4 sigma = 800.0 um): scanned again"


def test_without_a_prediction_every_scan_is_taken() -> None:
    g = _gated([P, P + 1.0])
    tip, held = g.point(np.zeros(4), 2, (0, 0, 1))
    np.testing.assert_allclose(tip, P + 0.5)
    assert held is None and g.decisions == []


def test_a_point_without_a_consistent_scan_in_max_attempts_tries_is_skipped() -> None:
    far = [P + [0.5 * i, 0.0, 0.0] for i in range(1, 4)]  # far, and far from one another
    g = _gated(far, max_attempts=3)
    tip, held = g.point(np.zeros(4), 1, (2, 0, 4), P, NOISE_MM)
    assert tip is None and held is None and g.scans == 3
    assert _actions(g)[-1] == (2, "skipped", 0, 4)
    assert g.decisions[-1].detail == "no consistent scan in 3 tries (3 gated): joints kept this round"


def test_rejected_scans_that_agree_with_each_other_are_held_for_the_next_round() -> None:
    there = P + [0.3, 0.0, 0.0]
    scans = [there, there + [0.005, 0.0, 0.0], there - [0.005, 0.0, 0.0], P + [0.9, 0.0, 0.0]]
    g = _gated(scans, max_attempts=4)
    tip, held = g.point(np.zeros(4), 1, (3, 1, 2), P, NOISE_MM)
    assert tip is None
    np.testing.assert_allclose(held, there, rtol=0, atol=1e-15)  # the three that agree, not the fourth
    assert _actions(g)[-1] == (3, "held", 1, 2)
    assert g.decisions[-1].detail == ("4 scans agree with each other but lie 300.0 um from the prediction: "
                                      "not applied; held as next round's prediction")


def test_lost_scans_are_retried_and_counted_as_tries() -> None:
    g = _gated([None, None, P], max_attempts=3)
    tip, _ = g.point(np.zeros(4), 1, (4, 2, 1), P, NOISE_MM)
    np.testing.assert_allclose(tip, P)
    assert _actions(g) == [(4, "lost_scan", 2, 1)] * 2
    assert g.decisions[0].detail == "scanned again: no tool in the volume"
    g2 = _gated([None, None], max_attempts=2)
    assert g2.point(np.zeros(4), 1, (0, 1, 1), P, NOISE_MM) == (None, None)
    assert _actions(g2)[-1] == (0, "skipped", 1, 1)


def test_a_scan_is_taken_at_a_copy_of_the_joints_after_the_approach() -> None:
    moves: list[np.ndarray] = []
    g = _gated([P, P, P])
    g.approach = moves.append
    q = np.arange(4.0)
    g.point(q, 3, (0, 0, 1))
    assert len(moves) == 3 and g.sensor.asked[0] is not q
    np.testing.assert_array_equal(g.sensor.asked[0], q)
    events: list[str] = []
    g2 = _gated([P, P, P])
    g2.approach, g2.reapproach = (lambda _q: events.append("move")), False
    scan = g2.sensor.measure
    g2.sensor.measure = lambda q_: (events.append("scan"), scan(q_))[1]  # type: ignore[method-assign]
    g2.point(q, 3, (0, 0, 1))
    assert events == ["move", "scan", "scan", "scan"]  # only before the first scan of the point


def test_held_needs_at_least_two_agreeing_scans_and_a_majority() -> None:
    g = _gated([])
    assert g._consistent([P]) is None
    np.testing.assert_allclose(g._consistent([P, P + 0.001]), P + 0.0005)
    # two of four agree: half is enough ((4 + 1) // 2 = 2)
    np.testing.assert_allclose(g._consistent([P, P, P + 1.0, P - 1.0]), P)
    # one of three near the median: not enough
    assert g._consistent([P, P + 1.0, P + 2.0]) is None
    edge = 4.0 * NOISE_MM * math.sqrt(2.0)  # gate_sigma x sigma x sqrt(2) from the median
    z, e = np.zeros(3), np.array([edge, 0.0, 0.0])
    np.testing.assert_allclose(g._consistent([z, z, e]), e / 3)
    np.testing.assert_allclose(g._consistent([z, z, e * (1 + 1e-9)]), z)


def test_a_reference_is_the_mean_of_scans_that_agree_with_their_median() -> None:
    g = _gated([P, P + [0.002, 0, 0]])
    np.testing.assert_allclose(g.reference(np.zeros(4), 1, (0, 2, 0)), P + [0.001, 0, 0])  # at least 2 scans
    assert g.scans == 2 and g.decisions == []
    bad = P + [0.5, 0, 0]
    g2 = _gated([P, bad, P + [0.002, 0, 0]])
    np.testing.assert_allclose(g2.reference(np.zeros(4), 1, (0, 2, 0)), P + [0.001, 0, 0])
    assert _actions(g2) == [(0, "gated", 2, 0)]
    assert g2.decisions[0].detail == "1 reference scans disagree with the others: replaced"


def test_a_reference_needs_a_two_thirds_majority_within_max_attempts_times_the_scans() -> None:
    # P, bad, P: two agree but are only 2 of 3 (a majority of 2/3 exactly is enough)
    g = _gated([P, P + [0.5, 0, 0], P], max_attempts=2)
    assert g.reference(np.zeros(4), 2, (0, 0, 0)) is not None
    # 2 of 4 agree: not enough; nothing better in 2 x 2 tries
    g2 = _gated([P, P + [0.5, 0, 0], P + [1.0, 0, 0], P], max_attempts=2)
    assert g2.reference(np.zeros(4), 2, (1, 3, 0)) is None
    assert g2.scans == 4 and _actions(g2) == [(1, "skipped", 3, 0)]
    assert g2.decisions[0].detail == "no 2 consistent reference scans in 4 tries"
    # lost scans use up tries too
    g3 = _gated([None, P, None, P], max_attempts=2)
    np.testing.assert_allclose(g3.reference(np.zeros(4), 1, (0, 0, 0)), P)


def test_a_reference_off_its_row_is_measured_again_and_kept_only_if_it_agrees() -> None:
    predicted = P.copy()
    reference = np.array([P + [0.3, 0, 0], P])
    g = _gated([P + [0.001, 0, 0]] * 4)
    g._recheck_reference(np.zeros(4), 0, reference, predicted, NOISE_MM, 1)
    np.testing.assert_allclose(reference[0], P + [0.001, 0, 0])  # 2 x averages = 2 scans
    assert g.scans == 2 and _actions(g) == [(0, "gated", 0, 0)]
    assert g.decisions[0].detail == "reference 300.0 um off the row's smooth fit: measured again"
    reference = np.array([P + [0.3, 0, 0], P])
    g2 = _gated([P + [0.3, 0, 0]] * 4)
    g2._recheck_reference(np.zeros(4), 0, reference, predicted, NOISE_MM, 1)
    assert np.isnan(reference[0]).all() and not np.isnan(reference[1]).any()
    assert _actions(g2) == [(0, "gated", 0, 0), (0, "skipped", 0, 0)]
    # the gate of the new reference is gate_sigma x hypot(sigma, noise)
    edge = 4.0 * math.hypot(NOISE_MM, NOISE_MM)
    for off, kept in ((edge * 0.999, True), (edge * 1.001, False)):
        reference = np.array([P + [0.3, 0, 0]])
        g3 = _gated([P + [off, 0, 0]] * 2)
        g3._recheck_reference(np.zeros(4), 0, reference, predicted, NOISE_MM, 1)
        assert bool(np.isfinite(reference[0]).all()) is kept


def test_a_cluster_of_flagged_scans_marks_its_neighbours_in_scan_order() -> None:
    order = [(0, j) for j in range(1, 21)]
    flags = np.zeros(21, dtype=bool)
    flags[[6, 7, 8, 9, 10]] = True  # 5 flagged within 8 consecutive scans (positions 5..9)
    flagged = {0: (None, None, None, flags)}
    out = GatedSensor._disturbed(order, flagged, (1, 21))
    want = np.zeros((1, 21), dtype=bool)
    want[0, 2:15] = True  # 4 scans either side of the cluster
    np.testing.assert_array_equal(out, want)
    # the same five spread over 8 scans (positions 0..7 of a window of 8): still a cluster
    flags2 = np.zeros(21, dtype=bool)
    flags2[[1, 3, 5, 7, 8]] = True
    assert GatedSensor._disturbed(order, {0: (None, None, None, flags2)}, (1, 21))[0, 1:13].all()
    # four flagged, or five spread over 9 scans: no burst
    flags3 = np.zeros(21, dtype=bool)
    flags3[[1, 3, 5, 7, 9]] = True
    assert not GatedSensor._disturbed(order, {0: (None, None, None, flags3)}, (1, 21)).any()
    flags4 = np.zeros(21, dtype=bool)
    flags4[[6, 7, 8, 9]] = True
    assert not GatedSensor._disturbed(order, {0: (None, None, None, flags4)}, (1, 21)).any()
    # a row without a fit flags nothing
    assert not GatedSensor._disturbed(order, {}, (1, 21)).any()


def _circle(n: int, radius: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    roll = np.linspace(0.0, 1.5, n)
    return roll, np.column_stack([radius * np.cos(roll), radius * np.sin(roll), np.zeros(n)])


def test_the_row_gate_flags_a_tip_off_the_smooth_fit_beyond_gate_sigma() -> None:
    roll, tips = _circle(12)
    tips[5, 2] += 0.5
    g = _gated([])
    flags = g._row_flags(tips[None], roll, NOISE_MM, np.zeros((1, 12), dtype=bool))
    values, _, off, bad = flags[0]
    assert np.flatnonzero(bad).tolist() == [5]
    assert off[5] == pytest.approx(0.5, rel=0.05)
    np.testing.assert_allclose(np.delete(values, 5, axis=0), np.delete(tips, 5, axis=0), atol=1e-6)
    # a NaN tip is neither fitted nor flagged; fewer than six valid tips give no fit
    tips[7] = np.nan
    _, _, off, bad = g._row_flags(tips[None], roll, NOISE_MM, np.zeros((1, 12), dtype=bool))[0]
    assert not bad[7] and off[7] == 0.0
    assert g._row_flags(tips[None, :5], roll[:5], NOISE_MM, np.zeros((1, 5), dtype=bool)) == {}


def test_the_row_gate_leaves_out_excluded_tips_unless_that_is_more_than_a_third() -> None:
    roll, tips = _circle(12)
    tips[3, 0] += 0.2
    g = _gated([])
    excl = np.zeros((1, 12), dtype=bool)
    excl[0, 3] = True
    _, _, off, bad = g._row_flags(tips[None], roll, NOISE_MM, excl)[0]
    assert bad[3] and off[3] == pytest.approx(0.2, rel=0.05)
    # excluding 5 of 12 (more than a third) fits every valid tip instead: the same flags as none
    many = np.zeros((1, 12), dtype=bool)
    many[0, [0, 1, 2, 3, 4]] = True
    a = g._row_flags(tips[None], roll, NOISE_MM, many)[0]
    b = g._row_flags(tips[None], roll, NOISE_MM, np.zeros((1, 12), dtype=bool))[0]
    np.testing.assert_array_equal(a[3], b[3])
    np.testing.assert_allclose(a[0], b[0])
