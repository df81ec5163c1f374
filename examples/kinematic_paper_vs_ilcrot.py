"""The paper's kinematic algorithm beside ilcrot's default on the paper rig, over several robots
and rig seeds: measured RMS after 4 updates, the true table error at the end, the scans spent.

    python examples/kinematic_paper_vs_ilcrot.py            # the OCT's noise 8/8/4 µm, measured directly
    python examples/kinematic_paper_vs_ilcrot.py --oct      # the simulated OCT in the loop (slow)
    python examples/kinematic_paper_vs_ilcrot.py --means    # ilcrot without each of its means, in turn
    python examples/kinematic_paper_vs_ilcrot.py --quick    # one robot, one seed (the test suite's)

The rig: per-move joint non-repeatability, backlash and OCT-robot drift (``Transmission()``,
``OctDrift()``); robots: the default IRISS (850 µm excursion) and ``IrissErrors.random(seed)``.
"""

import sys
import warnings

import ilcrot
from ilcrot.sim import DirectSensor, OctDrift, SimulatedOct, Transmission

use_oct = "--oct" in sys.argv
nominal = ilcrot.Robot.iriss()


def measured_run(truth: ilcrot.Robot, seed: int, algorithm: ilcrot.KinematicAlgorithm) -> ilcrot.KinematicRun:
    if use_oct:
        sensor = SimulatedOct(truth, nominal, seed=seed)
    else:
        sensor = DirectSensor(truth, noise_um=(8.0, 8.0, 4.0), seed=seed, transmission=Transmission(), drift=OctDrift())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ilcrot.ConvergenceWarning)
        warnings.simplefilter("ignore", ilcrot.SafetyWarning)
        return ilcrot.KinematicILC(ilcrot.KinematicProblem(nominal, sensor, truth=truth), algorithm).run()


if "--means" in sys.argv:
    truth = ilcrot.Robot.iriss(ilcrot.IrissErrors.default())
    print("true table error (um), default robot, seeds 0-2")
    for label, algorithm in [("ilcrot", ilcrot.KinematicAlgorithm()), ("paper", ilcrot.KinematicAlgorithm.paper())] + [
            (f"ilcrot without {m}", ilcrot.KinematicAlgorithm().without(m)) for m in ilcrot.kinematic.MEANS]:
        runs = [measured_run(truth, seed, algorithm) for seed in range(3)]
        print(f"{label:>34}: " + "  ".join(f"{r.true_rms_um[-1]:5.1f}" for r in runs if r.true_rms_um)
              + f"   scans {runs[0].scans}")
    sys.exit(0)

quick = "--quick" in sys.argv
robots = {"default": ilcrot.IrissErrors.default(), **{f"random({s})": ilcrot.IrissErrors.random(s) for s in (1, 2, 3)}}
if quick:
    robots = {"default": robots["default"]}
seeds = (0,) if use_oct or quick else (0, 1, 2)
print(f"{'robot':>10} {'seed':>4} | {'paper: meas@4':>13} {'true':>6} {'scans':>5} | {'ilcrot: true':>12} {'scans':>5} | "
      f"{'true ratio':>10} {'scan ratio':>10}")
for name, errors in robots.items():
    truth = ilcrot.Robot.iriss(errors)
    for seed in seeds:
        p = measured_run(truth, seed, ilcrot.KinematicAlgorithm.paper())
        o = measured_run(truth, seed, ilcrot.KinematicAlgorithm())
        assert p.true_rms_um is not None and o.true_rms_um is not None
        print(f"{name:>10} {seed:>4} | {p.rms_um[4]:13.1f} {p.true_rms_um[-1]:6.1f} {p.scans:5d} | {o.true_rms_um[-1]:12.1f} "
              f"{o.scans:5d} | {o.true_rms_um[-1] / p.true_rms_um[-1]:10.2f} {o.scans / p.scans:10.2f}", flush=True)
