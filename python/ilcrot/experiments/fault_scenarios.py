"""The named fault kinds a fault-injection campaign draws from.

Each kind is a function ``seed -> (FaultPlan, home override or None)``: the plan for an
:class:`ilcrot.sim.faults.FaultySensor` (its random parameters drawn from the seed) and, for the
faults that are not the sensor's, the home pose to run the kinematic ILC from instead of
``IRISS_HOME``. The bounds are chosen against the default true robot (``IrissErrors.default()``)
on the default grid (5 depths x 21 rolls) and the servo limits of ``iriss_servos()``.

Besides the six single faults, four kinds bring faults together as a session does: outliers
while the OCT frame drifts against the robot (``"outliers_drift"``; the drift is the sensor's,
see :func:`fault_drift`), lost scans inside a noise burst (``"lost_burst"``), a burst longer
than a whole row of the grid (``"long_burst"``) and a run from a home far from the default,
where the scan field has to follow the tool (``"far_home"``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from ilcrot._internal.validate import integer as _int
from ilcrot.kinematic.safety import SafetyEnvelope
from ilcrot.robot import IRISS_HOME
from ilcrot.sim.drift import OctDrift
from ilcrot.sim.faults import FAULT_STREAM_TAG, FaultPlan

__all__ = [
    "DEFAULT_RUN_SCANS",
    "DRIFT_SCALE",
    "FAR_HOME_OFFSET",
    "LONG_BURST_SCANS",
    "ROW_SCANS",
    "SATURATION_Q1_RAD",
    "SINGULAR_Q2_DEG",
    "SINGULAR_Q2_MIN_RAD",
    "ScenarioFn",
    "fault_drift",
    "fault_envelope",
    "fault_scenario",
    "fault_scenarios",
]

#: Scans of the default kinematic run (5 x 21 grid, 4 updates): 10 reference scans, then
#: 5 rounds of 100 corrected points. The burst scenario places its window inside it.
DEFAULT_RUN_SCANS = 510

#: Scans of one row of the default grid (21 rolls at one depth).
ROW_SCANS = 21

#: Length (scans) of the long burst: a whole row and a half, far beyond a third of a row.
LONG_BURST_SCANS = 32

#: How many times the paper rig's OCT-robot drift (``OctDrift()``: 0.15-0.25 µm/min linear,
#: 0.4 µm/sqrt(min) random walk) the drift of ``"outliers_drift"`` runs at: a rig warming up
#: (~1 µm/min), ~25 µm over the ~25 min of a default run's 510 scans.
DRIFT_SCALE = 5.0

#: Offset (rad, rad, mm, rad) of the far home from ``IRISS_HOME``, each component's sign drawn
#: from the seed: 0.35 rad (20°) of yaw, 0.3 rad (17°) of pitch away from the servo's 15° stop
#: side, 1.5 mm deeper; all within the IRISS servo limits.
FAR_HOME_OFFSET = (0.35, 0.3, 1.5, 0.0)

ScenarioFn = Callable[[int], tuple[FaultPlan, NDArray[np.float64] | None]]

#: q1 clamp (rad) of the saturation scenario, either side of the home yaw: about half the
#: largest correction the default true robot's converged table needs (19.7 mrad, near roll
#: 80°); 64 of its 100 corrected grid points need more than 10 mrad, so they stay out of reach
#: (the measured RMS stalls near 90 µm while the commanded q1 winds up by ~10 mrad a round).
SATURATION_Q1_RAD = 0.010

#: Range (deg) of the singular scenario's home pitch, 1-3° from the yaw singularity at q2 = 0.
SINGULAR_Q2_DEG = (1.0, 3.0)

#: Lower pitch limit (rad) of the envelope a run from the singular home needs (the IRISS servos
#: stop at 15°): below every home pitch the scenario draws.
SINGULAR_Q2_MIN_RAD = math.radians(0.5)


def _outliers(seed: int) -> tuple[FaultPlan, None]:
    """5 % of the scans off by 0.5-2 mm in a random direction."""
    return FaultPlan(outlier_fraction=0.05, outlier_mm=(0.5, 2.0), seed=seed), None


def _lost(seed: int) -> tuple[FaultPlan, None]:
    """5 % of the scans lose the tool (ToolNotFound)."""
    return FaultPlan(lost_fraction=0.05, seed=seed), None


def _registration(seed: int) -> tuple[FaultPlan, None]:
    """The registration is off by 1° about a seeded axis through the RCM."""
    return FaultPlan(registration_deg=1.0, seed=seed), None


def _burst(seed: int, *, n_scans: int = DEFAULT_RUN_SCANS) -> tuple[FaultPlan, None]:
    """8 scans with 50 µm of extra noise per axis, starting at a seeded scan of the run."""
    start = int(np.random.default_rng([seed, FAULT_STREAM_TAG, 2]).integers(0, _int("n_scans", n_scans, 8) - 8 + 1))
    return FaultPlan(burst_start=start, burst_length=8, burst_noise_um=50.0, seed=seed), None


def _saturated(seed: int) -> tuple[FaultPlan, None]:
    """The yaw servo saturates at ±SATURATION_Q1_RAD about the home yaw (the default home)."""
    q1 = float(IRISS_HOME[0])
    return FaultPlan(saturation=(0, q1 - SATURATION_Q1_RAD, q1 + SATURATION_Q1_RAD), seed=seed), None


def _singular(seed: int) -> tuple[FaultPlan, NDArray[np.float64]]:
    """No sensor fault; the home pitch 1-3° (drawn from the seed) from the yaw singularity at
    q2 = 0, where yaw stops moving the tip.

    The yaw column of the tip Jacobian has length ``r sin q2`` against ``r`` for the pitch
    column (``r``: RCM to tip), so ``cond(J[:, :2]) = 1 / sin q2``: 19-57 here, 1.15 at the
    default home (the full ``cond(J[:, :3])`` is ``r`` / (1 mm/mm) whatever q2 is, a scale, not
    a singularity). The IRISS servos stop at 15°, so a run from this home needs a wider pitch
    limit (:data:`SINGULAR_Q2_MIN_RAD`), as a robot that reaches it would have: the yaw
    corrections it asks for are ``1 / sin q2`` times larger, which the trust region has to hold.
    """
    draw = float(np.random.default_rng([seed, FAULT_STREAM_TAG, 3]).random())
    home = np.array(IRISS_HOME, dtype=np.float64)
    home[1] = math.radians(SINGULAR_Q2_DEG[0] + draw * (SINGULAR_Q2_DEG[1] - SINGULAR_Q2_DEG[0]))
    return FaultPlan(seed=seed), home


def _outliers_drift(seed: int) -> tuple[FaultPlan, None]:
    """The outliers of ``"outliers"`` while the OCT frame drifts (:func:`fault_drift`)."""
    return _outliers(seed)


def _lost_burst(seed: int, *, n_scans: int = DEFAULT_RUN_SCANS) -> tuple[FaultPlan, None]:
    """A row-long burst of 50 µm noise in which a quarter of the scans are lost, on top of the
    5 % lost anywhere in the run (5 % alone misses a 21-scan burst one time in three)."""
    length = ROW_SCANS
    start = int(np.random.default_rng([seed, FAULT_STREAM_TAG, 4]).integers(0, _int("n_scans", n_scans, length) - length + 1))
    return FaultPlan(lost_fraction=0.05, burst_start=start, burst_length=length, burst_noise_um=50.0,
                     burst_lost_fraction=0.25, seed=seed), None


def _long_burst(seed: int, *, n_scans: int = DEFAULT_RUN_SCANS) -> tuple[FaultPlan, None]:
    """:data:`LONG_BURST_SCANS` scans with 50 µm of extra noise per axis, from a seeded scan."""
    length = LONG_BURST_SCANS
    start = int(np.random.default_rng([seed, FAULT_STREAM_TAG, 5]).integers(0, _int("n_scans", n_scans, length) - length + 1))
    return FaultPlan(burst_start=start, burst_length=length, burst_noise_um=50.0, seed=seed), None


def _far_home(seed: int) -> tuple[FaultPlan, NDArray[np.float64]]:
    """No sensor fault; the run starts from a home :data:`FAR_HOME_OFFSET` away from
    ``IRISS_HOME`` (signs of yaw and insertion from the seed; pitch always up, away from the
    servos' 15° stop), so the tool, and the OCT field that follows it, are far from where the
    registration was made."""
    signs = np.where(np.random.default_rng([seed, FAULT_STREAM_TAG, 6]).random(2) < 0.5, -1.0, 1.0)
    home = np.array(IRISS_HOME, dtype=np.float64)
    dq = np.asarray(FAR_HOME_OFFSET, dtype=np.float64)
    home += [signs[0] * dq[0], dq[1], signs[1] * dq[2], dq[3]]
    return FaultPlan(seed=seed), home


_SCENARIOS: dict[str, ScenarioFn] = {
    "outliers": _outliers,
    "lost": _lost,
    "registration": _registration,
    "burst": _burst,
    "saturation": _saturated,
    "singular": _singular,
    "outliers_drift": _outliers_drift,
    "lost_burst": _lost_burst,
    "long_burst": _long_burst,
    "far_home": _far_home,
}


def fault_drift(name: str) -> OctDrift | None:
    """The OCT-robot drift the sensors of a run of fault kind ``name`` (the faulty one and its
    clean twin alike: the drift is the rig's condition, the faults come on top) have:
    :data:`DRIFT_SCALE` times the paper rig's for ``"outliers_drift"``, None (the sensor's own,
    none for a direct measurement) for every other kind."""
    if name not in _SCENARIOS:
        raise ValueError(f"name: expected one of {sorted(_SCENARIOS)}, got {name!r}")
    if name != "outliers_drift":
        return None
    d = OctDrift()
    x, y, z = d.linear_um_per_min
    return replace(d, linear_um_per_min=(DRIFT_SCALE * x, DRIFT_SCALE * y, DRIFT_SCALE * z),
                   random_walk_um_per_sqrt_min=DRIFT_SCALE * d.random_walk_um_per_sqrt_min)


def fault_envelope(name: str) -> SafetyEnvelope:
    """The safety envelope a run of fault kind ``name`` keeps to: the IRISS default, with the
    pitch limit lowered to :data:`SINGULAR_Q2_MIN_RAD` for ``"singular"`` (its home is below
    the servos' 15°)."""
    if name not in _SCENARIOS:
        raise ValueError(f"name: expected one of {sorted(_SCENARIOS)}, got {name!r}")
    env = SafetyEnvelope()
    if name == "singular":
        q1_min, _, q3_min, q4_min = env.joint_min
        env = replace(env, joint_min=(q1_min, SINGULAR_Q2_MIN_RAD, q3_min, q4_min))
    return env


def fault_scenarios() -> dict[str, ScenarioFn]:
    """The named fault kinds: ``name -> (seed -> (FaultPlan, home override or None))``."""
    return dict(_SCENARIOS)


def fault_scenario(name: str, seed: int = 0) -> tuple[FaultPlan, NDArray[np.float64] | None]:
    """The plan and home override of fault kind ``name`` (see :func:`fault_scenarios`)."""
    if name not in _SCENARIOS:
        raise ValueError(f"name: expected one of {sorted(_SCENARIOS)}, got {name!r}")
    return _SCENARIOS[name](_int("seed", seed, 0))
