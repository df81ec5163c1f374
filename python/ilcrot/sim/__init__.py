"""The simulated rig: everything the loops meet on a real set-up, in software.

It implements the hardware seam (:mod:`ilcrot.hardware`): :class:`SimulatedOct` and
:class:`DirectSensor` measure the true robot's tip (a :class:`~ilcrot.hardware.TipSensor`),
:class:`SimulatedServo` runs the joints' dynamics (a :class:`~ilcrot.hardware.JointServo`), and
:class:`FaultySensor` injects seeded faults around any sensor. Every error source is a
documented parameter with its value and its source.

Modules: ``sensors`` (the OCT in the loop and the direct sensor), ``stage`` (the robot side
both share), ``transmission`` (where the joints land: per-move error, backlash), ``drift`` (the
OCT-robot drift on the rig's clock), ``scanner`` (the forward model and tip extraction of one
scan), ``servo`` (joint servos), ``faults`` (fault injection).
"""

from __future__ import annotations

from ilcrot.sim.drift import OctDrift, RigTiming, SimClock
from ilcrot.sim.faults import FaultPlan, FaultySensor
from ilcrot.sim.scanner import ArtefactParams, BeamParams, OctScanner, ToolParams
from ilcrot.sim.sensors import DirectSensor, ScanStats, SimulatedOct, default_oct_from_robot
from ilcrot.sim.servo import ServoParams, SimulatedServo, ideal_servos, iriss_servos
from ilcrot.sim.transmission import Transmission

__all__ = [
    "ArtefactParams",
    "BeamParams",
    "DirectSensor",
    "FaultPlan",
    "FaultySensor",
    "OctDrift",
    "OctScanner",
    "RigTiming",
    "ScanStats",
    "ServoParams",
    "SimulatedOct",
    "SimClock",
    "SimulatedServo",
    "ToolParams",
    "Transmission",
    "default_oct_from_robot",
    "ideal_servos",
    "iriss_servos",
]
