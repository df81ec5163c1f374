"""The scenario: every parameter of a simulated run in one TOML file.

``ilcrot scenario`` prints the default scenario with a comment on every key; ``ilcrot demo
--config FILE`` (and the sweep) load one. A scenario file need only name the keys it changes:
everything else keeps its default. Unknown keys, wrong types and out-of-range values are
errors naming the dotted key (:class:`ilcrot._internal.config.ConfigError`, a ValueError).

The sections reuse the dataclasses of the areas themselves, so a parameter has one
definition and one validation: ``robot.errors`` is an :class:`ilcrot.IrissErrors`,
``kinematic.grid`` a :class:`ilcrot.KinematicGrid`, ``kinematic.algorithm`` a
:class:`ilcrot.KinematicAlgorithm`, ``kinematic.safety`` an :class:`ilcrot.SafetyEnvelope`, ``servo.q1`` .. ``servo.q4`` are
:class:`ilcrot.sim.servo.ServoParams` and ``dynamic.algorithm`` a
:class:`ilcrot.dynamic.loop.DynamicILCConfig`; ``trials`` is an :class:`ilcrot.trials.TrialsScenario`
(eye population, procedure, map and sensitivity of the simulated insertion trials).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from ilcrot._internal.config import from_dict, load_toml, param, to_dict, to_toml
from ilcrot.dynamic.loop import DynamicILCConfig
from ilcrot.experiments.rig import error_sources, switch_off
from ilcrot.kinematic.loop import KinematicAlgorithm, KinematicGrid
from ilcrot.kinematic.safety import SafetyEnvelope
from ilcrot.robot import IRISS_TIP_DISTANCE_MM, IrissErrors, Robot
from ilcrot.sim.drift import OctDrift, RigTiming
from ilcrot.sim.scanner import ArtefactParams, BeamParams, OctScanner, ToolParams
from ilcrot.sim.servo import ServoParams, iriss_servos
from ilcrot.sim.transmission import Transmission
from ilcrot.trials.config import TrialsScenario

__all__ = [
    "Scenario",
    "RobotScenario",
    "OctScenario",
    "KinematicScenario",
    "TrajectoryScenario",
    "ServoScenario",
    "DynamicScenario",
    "RigScenario",
    "BudgetScenario",
    "SCENARIOS",
    "default_scenario",
    "ideal_scenario",
    "named_scenario",
    "paper_scenario",
    "load_scenario",
    "scenario_from_dict",
    "scenario_toml",
]

_SERVOS = iriss_servos()


@dataclass(frozen=True)
class RobotScenario:
    """The simulated IRISS: the true robot's kinematic errors and the nominal model."""

    errors: IrissErrors = param(
        IrissErrors.default(), doc="kinematic errors of the true robot (static: what the kinematic ILC learns)",
        source="fitted: the bend, collet tilt and offset are chosen so that the tip orbits 850 um (peak) over a "
               "180 deg roll at home, the paper's Fig. 5a; the RCM misses, homing offsets and lead-screw scale are "
               "estimates of assembly errors (IrissErrors.random draws others from documented spreads)",
    )
    random_errors_seed: int | None = param(
        None, doc="if set, the true robot's errors are IrissErrors.random(this seed, random_scale)", min=0
    )
    random_scale: float = param(1.0, doc="scale of the random errors", min=0.0)
    tip_distance_mm: float = param(IRISS_TIP_DISTANCE_MM, doc="tip beyond the RCM, true robot", unit="mm", min=0.0, min_exclusive=True)
    nominal_tip_distance_mm: float | None = param(
        None, doc="tip distance of the nominal model (unset: the true one)", unit="mm", min=0.0, min_exclusive=True
    )

    def true_robot(self) -> Robot:
        """The true robot of this scenario."""
        errors = (
            self.errors
            if self.random_errors_seed is None
            else IrissErrors.random(self.random_errors_seed, self.random_scale)
        )
        return Robot.iriss(errors, tip_distance_mm=self.tip_distance_mm)

    def nominal_robot(self) -> Robot:
        """The nominal model the learning gains come from."""
        d = self.tip_distance_mm if self.nominal_tip_distance_mm is None else self.nominal_tip_distance_mm
        return Robot.iriss(tip_distance_mm=d)


@dataclass(frozen=True)
class OctScenario:
    """The simulated OCT scanner in the kinematic loop and its registration to the robot."""

    measure: Literal["oct", "direct"] = param("oct", doc="tip measurement: simulated OCT scans, or the true tip plus noise")
    shape: tuple[int, int, int] = param((96, 96, 160), doc="voxels per scan (x, y, z)", min=16)
    voxel_um: tuple[float, float, float] = param((10.0, 10.0, 9.2), doc="voxel size (depth optical: the Telesto II 1060LR's 9.2 µm pitch)", unit="µm", min=0.0, min_exclusive=True)
    beam: BeamParams = param(BeamParams(), doc="the scanner's beam: point spread, refraction, galvo fan")
    tool: ToolParams = param(ToolParams(), doc="the tool the scanner images: the paper's cannula on a 25 G shaft")
    artefacts: ArtefactParams = param(ArtefactParams(), doc="what the scanner adds to every volume: DC line, mirror, streaks, motion, 8 bit")
    registration_points: int = param(8, doc="commanded tip positions used to register the OCT to the robot", min=4)
    registration_spread_mm: float = param(0.25, doc="spread of the registration positions around home", unit="mm", min=0.0, min_exclusive=True)
    direct_noise_um: tuple[float, float, float] = param(
        (8.0, 8.0, 4.0), doc="noise per axis (x, y, z) of measure = 'direct', a stand-in for the OCT's", unit="µm", min=0.0,
        source="estimate: needle-tip localisation in OCT of 7-25 um (Zhou 2018/2023, Dehghani 2023, Wu 2025); "
               "per-scan noise 5-10 um lateral, 3-5 um axial",
    )

    def scanner(self) -> OctScanner:
        """The rig's scanner: this sampling, beam, tool and artefacts."""
        return OctScanner(shape=self.shape, voxel_um=self.voxel_um, beam=self.beam, tool=self.tool, artefacts=self.artefacts)


@dataclass(frozen=True)
class KinematicScenario:
    """The kinematic ILC: grid, algorithm and how long to run it."""

    iterations: int | None = param(None, doc="kinematic ILC updates (unset: each algorithm's own stopping rule; the paper's stops after 4)", min=0, max=50)
    repeats: int = param(5, doc="repetitions of the roll measured before and after ILC (the paper's Fig. 5: 5)", min=1, max=20)
    grid: KinematicGrid = param(KinematicGrid(), doc="roll angles and insertion depths of the grid")
    algorithm: KinematicAlgorithm = param(KinematicAlgorithm(), doc="ilcrot's algorithm: gains, Jacobian, approach, averaging, stopping rule")
    paper_algorithm: KinematicAlgorithm = param(
        KinematicAlgorithm.paper(), doc="the paper's algorithm, run beside ilcrot's on the same rig (alpha = 1, central J, one scan a point)"
    )
    safety: SafetyEnvelope = param(SafetyEnvelope(), doc="joint limits, trust region, measurement gates, divergence")


@dataclass(frozen=True)
class TrajectoryScenario:
    """The fast trajectory: a sinusoidal roll with a simultaneous insertion, from the learned table."""

    duration_s: float = param(10.0, doc="length of the trajectory", unit="s", min=0.0, min_exclusive=True)
    fs_hz: float = param(1000.0, doc="servo sample rate", unit="Hz", min=0.0, min_exclusive=True)
    roll_amplitude_deg: float = param(100.0, doc="roll amplitude (the paper: ±100°)", unit="deg", min=0.0)
    roll_center_deg: float = param(100.0, doc="roll centre (with amplitude 100: 0..200°, the grid)", unit="deg")
    roll_frequency_hz: float = param(1.0, doc="roll frequency (1 Hz: ~630°/s peak, the paper's ~50° starting q4 error)", unit="Hz", min=0.0, min_exclusive=True)
    depth_start_mm: float = param(0.0, doc="insertion at the start", unit="mm", min=0.0)
    depth_end_mm: float = param(2.0, doc="insertion at the end (the paper: 2 mm)", unit="mm", min=0.0)
    insertion: Literal["linear", "min_jerk"] = param("min_jerk", doc="insertion profile: constant speed, or minimum jerk (at rest at both ends)")
    interpolation: Literal["bilinear", "hermite"] = param("hermite", doc="table interpolation: the paper's bilinear or C¹ Hermite")
    fade_s: float = param(1.0, doc="minimum-jerk fade-in and fade-out of the roll's swing", unit="s", min=0.0)
    rest_s: float = param(0.5, doc="rest at the start pose before the motion (the servo's delay and settling)", unit="s", min=0.0)


def _servo_param(j: int) -> Any:
    return param(_SERVOS[j], doc=f"servo of {_SERVOS[j].name}")


@dataclass(frozen=True)
class ServoScenario:
    """The simulated joint servos (delay, lag, rate limit, saturation, quantisation, noise)."""

    q1: ServoParams = _servo_param(0)
    q2: ServoParams = _servo_param(1)
    q3: ServoParams = _servo_param(2)
    q4: ServoParams = _servo_param(3)
    seed_offset: int = param(1, doc="the servos' noise seed is scenario.seed + this", min=0)

    def params(self) -> tuple[ServoParams, ServoParams, ServoParams, ServoParams]:
        """The four servos in joint order."""
        return (self.q1, self.q2, self.q3, self.q4)


@dataclass(frozen=True)
class DynamicScenario:
    """The dynamic ILC: algorithm and how long to run it."""

    iterations: int = param(10, doc="dynamic ILC updates (the paper: 6)", min=0, max=100)
    algorithm: DynamicILCConfig = param(DynamicILCConfig(), doc="ilcrot's algorithm: learning filter, Q filter, alignment, gains, saturation")
    paper_algorithm: DynamicILCConfig = param(
        DynamicILCConfig.paper(), doc="the paper's algorithm, run beside ilcrot's on the same servos (phase-only, gain 1, Blackman-Harris, zero-phase Q)"
    )


@dataclass(frozen=True)
class RigScenario:
    """The kinematic stage of the simulated rig: where the joints land for a command, the drift
    between OCT and robot, and the rig's clock (the scanner's errors are under ``oct``, the
    servos' under ``servo``)."""

    transmission: Transmission = param(Transmission(), doc="per-move joint non-repeatability and backlash")
    drift: OctDrift = param(OctDrift(), doc="drift between the OCT and the robot on the rig's clock")
    timing: RigTiming = param(RigTiming(), doc="time of a volume scan and of a move (the drift's clock)")


@dataclass(frozen=True)
class BudgetScenario:
    """The error budget: both algorithms on the rig with every source alone and with none."""

    grid: KinematicGrid = param(
        KinematicGrid(depth_mm=(0.0, 1.0, 2.0), roll_deg=(0.0, 40.0, 80.0, 120.0, 160.0, 200.0)),
        doc="grid of the budget's kinematic runs (a residual is an RMS over points: a coarser grid estimates the same one)",
    )
    workers: int = param(2, doc="processes running the budget's rows in parallel", min=1, max=64)


@dataclass(frozen=True)
class Scenario:
    """Every parameter of a simulated ilcrot run."""

    name: str = param("paper", doc="name of the scenario (results.json): 'paper', 'ideal' or your own")
    seed: int = param(0, doc="master seed: OCT speckle and noise, registration error, servo noise", min=0)
    sources_off: tuple[str, ...] = param(
        (), doc="error sources of the rig switched off (see `ilcrot budget` for their names); the 'ideal' scenario has all of them"
    )
    robot: RobotScenario = param(RobotScenario(), doc="the robot")
    rig: RigScenario = param(RigScenario(), doc="the kinematic stage of the rig")
    oct: OctScenario = param(OctScenario(), doc="the OCT")
    kinematic: KinematicScenario = param(KinematicScenario(), doc="the kinematic ILC")
    trajectory: TrajectoryScenario = param(TrajectoryScenario(), doc="the fast trajectory")
    servo: ServoScenario = param(ServoScenario(), doc="the servos")
    dynamic: DynamicScenario = param(DynamicScenario(), doc="the dynamic ILC")
    trials: TrialsScenario = param(TrialsScenario(), doc="the simulated insertion trials")
    budget: BudgetScenario = param(BudgetScenario(), doc="the error budget")

    def effective(self) -> Scenario:
        """The scenario with ``sources_off`` applied: every named source switched off in every
        section that carries it (ValueError naming an unknown source)."""
        try:
            return switch_off(self, self.sources_off) if self.sources_off else self
        except ValueError as exc:
            raise ValueError(f"sources_off: {exc}") from exc

    def sources(self) -> dict[str, list[str]]:
        """The rig's error sources: name -> the scenario keys of the sections carrying it."""
        return error_sources(self)

    def as_dict(self) -> dict[str, Any]:
        """The scenario as nested plain values (for results.json)."""
        return to_dict(self)

    def replace(self, **changes: Any) -> Scenario:
        """A copy with top-level sections or values replaced (``dataclasses.replace``)."""
        return dataclasses.replace(self, **changes)


def default_scenario() -> Scenario:
    """The default scenario: the paper's set-up on the simulated IRISS (:func:`paper_scenario`)."""
    return Scenario()


def paper_scenario() -> Scenario:
    """The paper's set-up on the simulated rig with every error source on, at its sourced value."""
    return Scenario(name="paper")


def ideal_scenario() -> Scenario:
    """The paper's set-up with every non-repeatable error source switched off: the robot lands
    where it is commanded, the OCT images with a pencil beam, the servos are linear and
    repeatable (the static kinematic errors the ILC learns stay). For unit tests and the
    budget's "none" row."""
    base = Scenario()
    return base.replace(name="ideal", sources_off=tuple(base.sources()))


#: The named scenarios of ``ilcrot demo --scenario``.
SCENARIOS = {"paper": paper_scenario, "ideal": ideal_scenario}


def named_scenario(name: str) -> Scenario:
    """The scenario called ``name`` (one of :data:`SCENARIOS`)."""
    if name not in SCENARIOS:
        raise ValueError(f"scenario: expected one of {', '.join(SCENARIOS)}, got {name!r}")
    return SCENARIOS[name]()


def load_scenario(path: str | Path, *, base: Scenario | None = None) -> Scenario:
    """Read a scenario TOML file; keys it does not name keep their values in ``base`` (default:
    the default scenario).

    Raises
    ------
    OSError
        The file cannot be read.
    ilcrot._internal.config.ConfigError
        Invalid TOML, or an unknown key, wrong type or out-of-range value (named).
    """
    return load_toml(Scenario, path, base=base)


def scenario_from_dict(data: dict[str, Any]) -> Scenario:
    """Build a scenario from nested plain values (as :meth:`Scenario.as_dict` gives)."""
    return from_dict(Scenario, data)


def scenario_toml(scenario: Scenario | None = None) -> str:
    """The scenario as commented TOML (the default one if None)."""
    return to_toml(
        scenario or default_scenario(),
        header=(
            "ilcrot scenario: every parameter of a simulated run.\n"
            "Load it with `ilcrot demo --config FILE`; a file need only name the keys it changes.\n"
            "Robot side in mm and rad, OCT side in µm."
        ),
    )
