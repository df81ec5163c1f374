"""Monte Carlo of the kinematic ILC over seeded true robots.

    python benchmarks/kinematic_monte_carlo.py [--count 100] [--iterations 5] [--measure direct|oct]
        [--learn-jacobian] [--nominal-tip-distance-mm D] [--json FILE]

Robot i is ``IrissErrors.random(seed=i, scale=s_i)``, with s_i chosen so that its starting
peak tip excursion over the grid is 200 + 1300·i/(count−1) µm (the paper's 200-1000+ µm range,
widened to 1500 µm): first drawn at scale 1, its peak measured exactly, then redrawn (same
seed) at the scale that gives the target (three secant steps). Measurement: the true tip plus 3 µm noise per axis
(``direct``, the default) or the simulated OCT (``oct``, ~40 s a robot). Prints the
distribution of iterations to 30 µm and 25 µm and of the final errors, as in BENCHMARKS.md.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

import ilcrot
from ilcrot.kinematic import KinematicAlgorithm, KinematicGrid, KinematicILC, KinematicProblem
from ilcrot.sim.sensors import DirectSensor, SimulatedOct


def start_peak_um(truth: ilcrot.Robot, grid: KinematicGrid) -> float:
    q = grid.joints()
    tips = np.asarray(truth.tip(q.reshape(-1, 4))).reshape(q.shape[:2] + (3,))
    return float(np.linalg.norm(tips - tips[:, :1], axis=2).max() * 1e3)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--count", type=int, default=100)
    ap.add_argument("--iterations", type=int, default=5)
    ap.add_argument("--measure", choices=("direct", "oct"), default="direct")
    ap.add_argument("--noise-um", type=float, default=3.0)
    ap.add_argument("--learn-jacobian", action="store_true")
    ap.add_argument("--nominal-tip-distance-mm", type=float, default=None)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    grid = KinematicGrid()
    nominal = ilcrot.Robot.iriss() if args.nominal_tip_distance_mm is None else ilcrot.Robot.iriss(tip_distance_mm=args.nominal_tip_distance_mm)
    rows = []
    t0 = time.perf_counter()
    for i in range(args.count):
        target = 200.0 + 1300.0 * i / max(1, args.count - 1)
        scale = 1.0
        for _ in range(3):  # the peak is nearly linear in the scale: a few secant steps
            scale *= target / start_peak_um(ilcrot.Robot.iriss(ilcrot.IrissErrors.random(i, scale)), grid)
        truth = ilcrot.Robot.iriss(ilcrot.IrissErrors.random(i, scale))
        sensor = (
            DirectSensor(truth, noise_um=args.noise_um, seed=10_000 + i)
            if args.measure == "direct"
            else SimulatedOct(truth, nominal, seed=10_000 + i)
        )
        noise = args.noise_um if args.measure == "direct" else 2.0
        run = KinematicILC(
            KinematicProblem(nominal, sensor, grid=grid, truth=truth),
            KinematicAlgorithm(learn_jacobian=args.learn_jacobian, noise_um=noise),
        ).run(args.iterations)
        rows.append(
            {
                "seed": i,
                "start_peak_um": start_peak_um(truth, grid),
                "rms_um": run.rms_um,
                "max_um": run.max_um,
                "true_rms_um": run.true_rms_um,
                "to_30_max": next((k for k, v in enumerate(run.max_um) if v <= 30.0), None),
                "to_30_rms": run.iterations_to(30.0),
                "to_25_rms": run.iterations_to(25.0),
                "violated": run.convergence_violated,
            }
        )
        print(f"robot {i:3d}: start peak {rows[-1]['start_peak_um']:7.1f} um, rms "
              + " ".join(f"{v:7.1f}" for v in run.rms_um), file=sys.stderr)
    elapsed = time.perf_counter() - t0
    peaks = np.array([r["start_peak_um"] for r in rows])
    final_rms = np.array([r["rms_um"][-1] for r in rows])
    final_max = np.array([r["max_um"][-1] for r in rows])

    def hist(key: str) -> dict[str, int]:
        out: dict[str, int] = {}
        for r in rows:
            k = "never" if r[key] is None else str(r[key])
            out[k] = out.get(k, 0) + 1
        return dict(sorted(out.items()))

    summary = {
        "count": len(rows),
        "measure": args.measure,
        "learn_jacobian": args.learn_jacobian,
        "start_peak_um": [round(float(peaks.min()), 1), round(float(peaks.max()), 1)],
        "iterations_to_rms_30um": hist("to_30_rms"),
        "iterations_to_max_30um": hist("to_30_max"),
        "iterations_to_rms_25um": hist("to_25_rms"),
        "all_rms_below_30um_within_5": all(r["to_30_rms"] is not None and r["to_30_rms"] <= 5 for r in rows),
        "final_rms_um_percentiles_50_95_100": [round(float(np.percentile(final_rms, p)), 2) for p in (50, 95, 100)],
        "final_max_um_percentiles_50_95_100": [round(float(np.percentile(final_max, p)), 2) for p in (50, 95, 100)],
        "violations": sum(r["violated"] for r in rows),
        "elapsed_s": round(elapsed, 1),
    }
    print(json.dumps(summary, indent=1))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump({"summary": summary, "robots": rows}, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
