"""ilcrot: iterative learning control for precise rotational needle insertion.

A robot rolls a needle about its own axis while the tip stays within a few micrometres of
where it should be. ilcrot implements the two-loop method of Foroutani et al. ("Improving
Needle Penetration via Precise Rotational Insertion Using Iterative Learning Control"):
a kinematic ILC that corrects the IRISS robot's first three joints from OCT tip
measurements, and a dynamic ILC that makes every joint track the resulting fast trajectory.

Units: millimetres and radians on the robot side, micrometres (``*_um``) on the OCT side.
"""

from __future__ import annotations

from ilcrot import oct
from ilcrot._core import __version__
from ilcrot.robot import IRISS_HOME, IRISS_TIP_DISTANCE_MM, IrissErrors, Robot

# Dynamic ILC filters (issue 5)
from ilcrot._core import (
    convergence_certificate,
    fir_from_step,
    ilc_update,
    norm_optimal_step,
    phase_only_filter,
    zero_phase_lowpass,
)
from ilcrot.kinematic import (
    ConvergenceWarning,
    KinematicAlgorithm,
    KinematicGrid,
    KinematicILC,
    KinematicProblem,
    KinematicRun,
    SafetyWarning,
)
from ilcrot.safety import SafetyEnvelope
from ilcrot.sensors import DirectSensor, SimulatedOct, TipSensor
from ilcrot.trajectory import JointTable, joint_trajectory

__all__ = [
    "__version__",
    "oct",
    # kinematics (issue 2)
    "IRISS_HOME",
    "IRISS_TIP_DISTANCE_MM",
    "IrissErrors",
    "Robot",
    # Dynamic ILC filters (issue 5)
    "convergence_certificate",
    "fir_from_step",
    "ilc_update",
    "norm_optimal_step",
    "phase_only_filter",
    "zero_phase_lowpass",
    # OCT (issue 3)
    "oct",
    # kinematic ILC (issue 4)
    "ConvergenceWarning",
    "DirectSensor",
    "JointTable",
    "KinematicAlgorithm",
    "KinematicGrid",
    "KinematicILC",
    "KinematicProblem",
    "KinematicRun",
    "SafetyEnvelope",
    "SafetyWarning",
    "SimulatedOct",
    "TipSensor",
    "joint_trajectory",
]
