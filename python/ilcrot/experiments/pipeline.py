"""The pieces every experiment assembles from a scenario: the robots, the sensor on the rig (with
its registration), a kinematic run, the fast trajectory, the servos and a dynamic run.

The demo, the error budget, the sweeps and the trials build their runs from these, so the same
scenario gives the same rig everywhere. Each takes the scenario as it is; call
:meth:`ilcrot.experiments.scenario.Scenario.effective` first to apply ``sources_off`` (the
functions here do it themselves where they build the rig).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any, TextIO

import numpy as np
from numpy.typing import NDArray

from ilcrot import oct as oct_
from ilcrot.dynamic import DynamicILC, DynamicILCConfig, DynamicILCResult, DynamicProblem, noise_floor
from ilcrot.experiments.scenario import Scenario
from ilcrot.kinematic import ConvergenceWarning, KinematicAlgorithm, KinematicGrid, KinematicILC, KinematicProblem, KinematicRun
from ilcrot.kinematic.scan_curves import Curve, ScanCounter, curve_of
from ilcrot.kinematic.scan_efficient import ScanEfficientRun
from ilcrot.kinematic.table import JointTable, joint_trajectory
from ilcrot.robot import IRISS_HOME, Robot
from ilcrot.sim.sensors import DirectSensor, SimulatedOct
from ilcrot.sim.servo import SimulatedServo

__all__ = [
    "DynamicOutcome",
    "KinematicOutcome",
    "build_sensor",
    "build_servo",
    "fast_trajectory",
    "register_scanner",
    "robots",
    "run_dynamic",
    "run_kinematic",
]

#: The rough set-up registration the scanner starts from, before :func:`register_scanner`
#: fits the real one: a manual alignment's 1 degree and 0.2 mm.
SETUP_REGISTRATION_ERROR_DEG = 1.0
SETUP_REGISTRATION_ERROR_UM = 200.0


def robots(sc: Scenario) -> tuple[Robot, Robot, NDArray[np.float64]]:
    """(true robot, nominal model, home joints) of the scenario."""
    return sc.robot.true_robot(), sc.robot.nominal_robot(), np.array(IRISS_HOME, dtype=np.float64)


def register_scanner(sensor: Any, nominal: Robot, home: NDArray[np.float64], scenario: Scenario) -> dict[str, Any]:
    """Fit the OCT-to-robot registration from tips measured at commanded poses around ``home``
    (``scenario.oct.registration_points`` of them, ``registration_spread_mm`` apart), install
    it in ``sensor`` (a :class:`ilcrot.SimulatedOct`) and return its residual and, the
    simulation knowing the truth, its error before and after."""
    n = scenario.oct.registration_points
    spread_mm = scenario.oct.registration_spread_mm
    reach_mm = float(np.linalg.norm(nominal.tip(home)))
    rng = np.random.default_rng([scenario.seed, 0x2E6])
    # Yaw, pitch and insertion offsets of about `spread_mm` at the tip, in a seeded pattern
    # that is never degenerate (the first four span all three directions).
    pattern = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [-1, -1, -1]], dtype=float)
    extra = rng.uniform(-1.0, 1.0, size=(max(n - 4, 0), 3))
    offsets = np.vstack([pattern, extra])[:n] * spread_mm
    qs = np.repeat(home[None, :], n, axis=0)
    qs[:, 0] += offsets[:, 0] / reach_mm
    qs[:, 1] += offsets[:, 1] / reach_mm
    qs[:, 2] += offsets[:, 2]
    before = sensor.registration_error()
    measured_um = np.array([sensor.measure_oct_um(q) for q in qs])
    commanded_mm = np.asarray(nominal.tip(qs))
    rigid = oct_.register_oct_to_robot(measured_um, commanded_mm)
    sensor.set_registration(rigid)
    after = sensor.registration_error()
    return {
        "points": n,
        "residual_um": float(rigid.rms) * 1000.0,
        "rotation_error_deg": {"before": before[0], "after": after[0]},
        "translation_error_um": {"before": before[1], "after": after[1]},
    }


def build_sensor(sc: Scenario, truth: Robot, nominal: Robot, home: NDArray[np.float64]) -> tuple[Any, dict[str, Any] | None]:
    """The scenario's tip sensor on its rig, and its registration record (None for ``direct``).

    ``oct.measure = "oct"``: a :class:`~ilcrot.SimulatedOct` with the rig's transmission,
    drift and clock, starting from a rough set-up registration that :func:`register_scanner`
    then fits from commanded poses, as a lab does. ``"direct"``: the true tip plus the
    per-axis noise ``oct.direct_noise_um``, through the same transmission and drift.
    """
    eff = sc.effective()
    rig = eff.rig
    if eff.oct.measure == "direct":
        sensor: Any = DirectSensor(truth, noise_um=eff.oct.direct_noise_um, seed=eff.seed,
                                   transmission=rig.transmission, drift=rig.drift, timing=rig.timing)
        return sensor, None
    sensor = SimulatedOct(
        truth, nominal, seed=eff.seed, scanner=eff.oct.scanner(),
        registration_error_deg=SETUP_REGISTRATION_ERROR_DEG, registration_error_um=SETUP_REGISTRATION_ERROR_UM,
        transmission=rig.transmission, drift=rig.drift, timing=rig.timing,
    )
    return sensor, register_scanner(sensor, nominal, home, eff)


@dataclass(frozen=True)
class KinematicOutcome:
    """A kinematic run on the scenario's rig, with the sensor that measured it and the scans
    the loop had taken after each round (``scans_after_round[k]``, registration excluded)."""

    run: KinematicRun
    sensor: Any
    registration: dict[str, Any] | None
    scans_after_round: tuple[int, ...] = ()

    def curve(self, label: str) -> Curve:
        """The run's true table error against the scans it took to form each table (table k is
        formed from rounds 0..k-1), for the error-against-scans figure."""
        true = self.run.true_rms_um or []
        if isinstance(self.run, ScanEfficientRun):
            return curve_of(self.run, label=label)
        scans = (0, *self.scans_after_round[: max(len(true) - 1, 0)])
        return Curve(label, tuple(int(s) for s in scans), tuple(float(v) for v in true), int(self.run.scans))


def run_kinematic(sc: Scenario, algorithm: KinematicAlgorithm, *, grid: KinematicGrid | None = None,
                  progress: TextIO | None = None) -> KinematicOutcome:
    """Build the scenario's rig afresh (same seed, same rig) and run ``algorithm`` on it, for
    ``kinematic.iterations`` updates or, unset, by the algorithm's own stopping rule."""
    eff = sc.effective()
    truth, nominal, home = robots(eff)
    sensor, registration = build_sensor(eff, truth, nominal, home)
    counter = ScanCounter(sensor)
    problem = KinematicProblem(nominal, counter, grid=grid or eff.kinematic.grid, home=home, truth=truth)
    after: list[int] = []
    with warnings.catch_warnings():
        warnings.simplefilter("always", ConvergenceWarning)
        if progress is not None:
            warnings.showwarning = lambda msg, *a, **k: print(f"warning: {msg}", file=progress)
        else:
            warnings.simplefilter("ignore", ConvergenceWarning)
        ilc = KinematicILC(problem, algorithm, eff.kinematic.safety)
        if algorithm.efficient is not None:
            run = ilc.run(eff.kinematic.iterations, progress=progress)
        else:
            run = _stepped(ilc, eff.kinematic.iterations, progress, lambda ws, k: after.append(counter.count))
    return KinematicOutcome(run, sensor, registration, tuple(after))


def _stepped(ilc: KinematicILC, iterations: int | None, progress: TextIO | None, observer: Any) -> KinematicRun:
    """``ilc.run(iterations)``, step by step with ``observer`` called after each round."""
    ws = ilc.start(progress=progress, observers=[observer])
    if iterations is None:
        while not ws.finished and ws.step():
            pass
    else:
        while ws.rounds <= iterations and ws.step():
            pass
    return ws.result()


def fast_trajectory(source: KinematicRun | JointTable, scenario: Scenario) -> NDArray[np.float64]:
    """The fast trajectory q*(t) (4, n) from a joint table (or a run's learned one) and the
    scenario's trajectory section, with ``rest_s`` of rest at both ends."""
    tr = scenario.trajectory
    q = joint_trajectory(
        source.table() if isinstance(source, KinematicRun) else source,
        duration_s=tr.duration_s,
        fs_hz=tr.fs_hz,
        roll_amplitude_deg=tr.roll_amplitude_deg,
        roll_center_deg=tr.roll_center_deg,
        roll_frequency_hz=tr.roll_frequency_hz,
        depth_start_mm=tr.depth_start_mm,
        depth_end_mm=tr.depth_end_mm,
        insertion=tr.insertion,
        method=tr.interpolation,
        fade_s=tr.fade_s,
    )
    rest = int(round(tr.rest_s * tr.fs_hz))
    # Rest at both ends: nothing can be learned before the servo's delay has passed.
    return np.concatenate([np.repeat(q[:, :1], rest, axis=1), q, np.repeat(q[:, -1:], rest, axis=1)], axis=1)


def build_servo(sc: Scenario) -> SimulatedServo:
    """The scenario's simulated servos (``sources_off`` applied), seeded by the scenario."""
    eff = sc.effective()
    return SimulatedServo(eff.servo.params(), fs_hz=eff.trajectory.fs_hz, seed=eff.seed + eff.servo.seed_offset)


@dataclass(frozen=True)
class DynamicOutcome:
    """A dynamic run on the scenario's servos, and the servos' non-repeatable floor."""

    ilc: DynamicILC
    result: DynamicILCResult
    floor: NDArray[np.float64]


def run_dynamic(sc: Scenario, q_ref: NDArray[np.float64], config: DynamicILCConfig, *,
                progress: TextIO | None = None, floor_repeats: int = 20) -> DynamicOutcome:
    """Run ``config`` on fresh servos of the scenario (same seed, same servos) tracking
    ``q_ref`` for ``dynamic.iterations`` updates; the floor is measured on the last command
    with a second set of the same servos (a lab measures it the same way: repeated runs)."""
    servo = build_servo(sc)
    ilc = DynamicILC(DynamicProblem(q_ref, servo, fs_hz=sc.trajectory.fs_hz), config)
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        if progress is not None:
            warnings.showwarning = lambda msg, *a, **k: print(f"warning: {msg}", file=progress)
        else:
            warnings.simplefilter("ignore")
        result = ilc.run(sc.dynamic.iterations, progress=progress is not None)
    floor = noise_floor(build_servo(sc), result.commands[-1], repeats=floor_repeats)
    return DynamicOutcome(ilc, result, floor)
