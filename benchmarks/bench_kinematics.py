"""Tip + position Jacobian per pose on the IRISS chain: ilcrot (batched, Rust) beside
roboticstoolbox-python's DHRobot ``fkine`` + ``jacob0`` (a Python loop, as a user would write
it), in the same run.

    python -m pytest benchmarks/bench_kinematics.py --benchmark-only -s   # pytest-benchmark
    python benchmarks/bench_kinematics.py                                   # quick table

The rtb benchmark prints the per-pose times and their ratio, and fails if ilcrot is not at least
100x faster per pose.
"""

from __future__ import annotations

import sys
import timeit
import warnings
from typing import Any

import numpy as np

import ilcrot

M_BATCH = 10_000  # poses per ilcrot call
M_RTB = 200  # poses per rtb loop (it is ~1000x slower)
_PER_POSE_US: dict[str, float] = {}


def iriss_rtb() -> Any:
    """The nominal IRISS as a roboticstoolbox DHRobot (modified DH, as in iriss.rs)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import roboticstoolbox as rtb
    return rtb.DHRobot(
        [
            rtb.RevoluteMDH(),
            rtb.RevoluteMDH(alpha=-np.pi / 2),
            rtb.PrismaticMDH(alpha=-np.pi / 2),
            rtb.RevoluteMDH(d=ilcrot.IRISS_TIP_DISTANCE_MM),
        ],
        name="IRISS",
    )


def poses(m: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return ilcrot.IRISS_HOME + rng.uniform(-0.5, 0.5, (m, 4))


def ilcrot_batch(robot: ilcrot.Robot, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return robot.tip_and_jacobian(q)


def rtb_loop(robot: Any, q: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    return [(robot.fkine(qk).t, robot.jacob0(qk)[:3]) for qk in q]


def _check_same(robot: ilcrot.Robot, ref: Any, q: np.ndarray) -> None:
    tips, jac = ilcrot_batch(robot, q)
    for k, (t, j) in enumerate(rtb_loop(ref, q)):
        np.testing.assert_allclose(tips[k], t, atol=1e-9)
        np.testing.assert_allclose(jac[k], j, atol=1e-9)


def test_ilcrot_tip_jacobian_batched(benchmark: Any) -> None:
    robot = ilcrot.Robot.iriss()
    q = poses(M_BATCH)
    benchmark.group = "IRISS tip + Jacobian per pose"
    benchmark.extra_info["poses_per_call"] = M_BATCH
    benchmark(ilcrot_batch, robot, q)
    _PER_POSE_US["ilcrot"] = 1e6 * benchmark.stats.stats.mean / M_BATCH
    benchmark.extra_info["per_pose_us"] = _PER_POSE_US["ilcrot"]


def test_ilcrot_tip_jacobian_single_call(benchmark: Any) -> None:
    robot = ilcrot.Robot.iriss()
    q = poses(1)[0]
    benchmark.group = "IRISS tip + Jacobian per pose"
    benchmark.extra_info["poses_per_call"] = 1
    benchmark(ilcrot_batch, robot, q)
    benchmark.extra_info["per_pose_us"] = 1e6 * benchmark.stats.stats.mean


def test_rtb_fkine_jacob0_loop(benchmark: Any) -> None:
    robot, ref = ilcrot.Robot.iriss(), iriss_rtb()
    q = poses(M_RTB)
    _check_same(robot, ref, q[:20])
    benchmark.group = "IRISS tip + Jacobian per pose"
    benchmark.extra_info["poses_per_call"] = M_RTB
    benchmark.pedantic(rtb_loop, args=(ref, q), rounds=5, iterations=1)
    rtb_us = 1e6 * benchmark.stats.stats.mean / M_RTB
    ours_us = _PER_POSE_US.get("ilcrot") or _time_ilcrot_us()
    ratio = rtb_us / ours_us
    benchmark.extra_info.update(per_pose_us=rtb_us, ilcrot_per_pose_us=ours_us, ratio=ratio)
    print(f"\nIRISS tip + Jacobian per pose: ilcrot {ours_us:.3f} us, rtb {rtb_us:.1f} us, ratio {ratio:.0f}x")
    assert ratio >= 100, f"ilcrot only {ratio:.0f}x faster than rtb per pose"


def _time_ilcrot_us(m: int = M_BATCH) -> float:
    robot, q = ilcrot.Robot.iriss(), poses(m)
    runs = timeit.repeat(lambda: ilcrot_batch(robot, q), number=20, repeat=5)
    return 1e6 * min(runs) / 20 / m


def _time_rtb_us(m: int = M_RTB) -> float:
    ref, q = iriss_rtb(), poses(m)
    runs = timeit.repeat(lambda: rtb_loop(ref, q), number=1, repeat=3)
    return 1e6 * min(runs) / m


if __name__ == "__main__":
    _check_same(ilcrot.Robot.iriss(), iriss_rtb(), poses(20))
    ours, ref = _time_ilcrot_us(), _time_rtb_us()
    robot = ilcrot.Robot.iriss()
    one = min(timeit.repeat(lambda: robot.tip_and_jacobian(ilcrot.IRISS_HOME), number=2000, repeat=5)) / 2000 * 1e6
    print(f"ilcrot batched ({M_BATCH} poses): {ours:.3f} us/pose")
    print(f"ilcrot single call:              {one:.2f} us/pose")
    print(f"rtb fkine + jacob0 loop:         {ref:.1f} us/pose")
    print(f"ratio (rtb / ilcrot batched):    {ref / ours:.0f}x")
    sys.exit(0 if ref / ours >= 100 else 1)
