"""The simulated OCT in the kinematic loop: the paper rig's tip sensor.

:class:`SimulatedOct` moves the true robot through the rig's transmission
(:mod:`ilcrot.sim.stage`), renders a volume around the predicted tip and extracts the tip
(:class:`~ilcrot.sim.scanner.OctScanner`), and registers it back to the robot frame with an
estimated registration that carries a seeded calibration error of its own. A scan whose
quality figures are bad is re-centred and re-measured, and reported (:class:`ScanRejected`) if
it stays bad: never silently used.

Units: mm and rad on the robot side, µm (``*_um``) on the OCT side; the registration is the one
place where they meet.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ilcrot._internal.validate import integer, real
from ilcrot.hardware import ScanRejected
from ilcrot.robot import Robot
from ilcrot.sim.drift import OctDrift, RigTiming
from ilcrot.sim.scanner import OctScanner
from ilcrot.sim.stage import (
    RigSensor,
    RobotStage,
    ScanStats,
    check_robot,
    joints,
    rotation,
)
from ilcrot.sim.transmission import Transmission

__all__ = ["SimulatedOct", "default_oct_from_robot"]


def default_oct_from_robot(beam_rotation_deg: float = 0.0) -> NDArray[np.float64]:
    """The simulated rig's true OCT-from-robot transform (4×4; rotation, translation in µm).

    The OCT looks down the robot's ``-z`` (its depth ``z`` is ``-z_robot``) and its en-face axes
    are turned by ``beam_rotation_deg`` about the beam. The default 0° puts the scan's x axis
    along the needle's projection at home, as a rig is usually set up (it also keeps the forward
    model fastest: an oblique needle costs it up to 4x per volume).
    """
    flip = np.diag([1.0, -1.0, -1.0])  # robot z up -> OCT z (depth) down
    turn = rotation(np.array([0.0, 0.0, math.radians(real("beam_rotation_deg", beam_rotation_deg))]))
    t = np.eye(4)
    t[:3, :3] = turn @ flip
    t[:3, 3] = [12_000.0, 9_000.0, 0.0]
    return t


class SimulatedOct(RigSensor):
    """The simulated OCT in the loop: the paper rig by default.

    A scan sees the true robot at the joints it really reached for the command (the
    transmission: per-move non-repeatability and backlash), through the true OCT-from-robot
    transform displaced by the OCT-robot drift at the rig's clock; the scanner renders that
    volume and extracts the tip (:class:`~ilcrot.sim.scanner.OctScanner`), and the estimated
    registration maps it back to the robot frame. Every error source has a switch:
    ``SimulatedOct(truth, nominal).ideal()`` is the error-free rig, ``.without("oct_drift")``
    the paper rig without drift, ``.source_names()`` lists them.

    Parameters
    ----------
    truth : Robot
        The true robot the scanner sees.
    nominal : Robot
        The nominal model, used only to place the scan field around the predicted tip
        (prediction = nominal tip, shifted by the offset measured at the nearest joints seen
        so far; a lab's "where did I last see the tool").
    seed : int, default 0
        Seeds the registration error, every scan's speckle and noise, the transmission and
        the drift (each its own stream).
    shape : (int, int, int), default (96, 96, 160)
        Voxels per scan (x, y, z).
    voxel_um : (float, float, float), default (10, 10, 9.2)
        Voxel size (µm) as the scanner states it (depth optical: the Telesto II 1060LR samples
        9.2 µm in air); with the default shape a 0.95 × 0.95 × 1.10 mm field (geometric, in
        BSS) around the predicted tip: 1.5 M voxels per scan and extraction.
    radius_um : float, optional
        Radius (µm) of the simulated tool's tip; default the scanner's tool (the paper's
        polyimide cannula, ~50 µm).
    expected_radius_um : float, optional
        The radius the quality gate expects (default ``radius_um``): a lab's tool catalogue.
    oct_from_robot : (4, 4) array, optional
        True rigid transform from robot to OCT coordinates, both in µm (a robot point in mm is
        multiplied by 1000 first); default :func:`default_oct_from_robot`.
    registration_error_deg, registration_error_um : float, default 0.05 and 10
        Standard deviations of the calibration error in the *estimated* registration
        (rotation per axis, degrees; translation per axis, µm). A translation error shifts
        every tip alike and cancels in the error to the reference; a rotation error turns the
        measured errors and so enters the convergence condition.
    max_retries : int, default 2
        Re-measurements (re-centred on the last tip found) of a scan that fails the quality bar.
    max_residual_um : float, default 20
        Largest cylinder-fit residual accepted.
    min_inlier_fraction : float, default 0.5
        Smallest fraction of cylinder inliers accepted.
    radius_tolerance : float, default 0.25
        Largest relative deviation of the fitted radius from ``radius_um``.
    edge_margin_um : float, default 60
        A tip closer than this to the field's lateral or depth edge is re-centred and rescanned.
    scanner : OctScanner, optional
        The simulated scanner (forward model and tip extraction); when given, it replaces
        ``shape``, ``voxel_um`` and ``radius_um``.
    transmission : Transmission, optional
        Where the joints land (default ``Transmission()``, the paper rig's).
    drift : OctDrift, optional
        The OCT-robot drift (default ``OctDrift()``, the paper rig's).
    timing : RigTiming, optional
        Scan and move times of the rig's clock (default ``RigTiming()``).
    """

    _PARTS = ("transmission", "drift", "scanner")

    def __init__(
        self,
        truth: Robot,
        nominal: Robot,
        seed: int = 0,
        *,
        shape: tuple[int, int, int] = (96, 96, 160),
        voxel_um: tuple[float, float, float] = (10.0, 10.0, 9.2),
        radius_um: float | None = None,
        expected_radius_um: float | None = None,
        oct_from_robot: ArrayLike | None = None,
        registration_error_deg: float = 0.05,
        registration_error_um: float = 10.0,
        max_retries: int = 2,
        max_residual_um: float = 20.0,
        min_inlier_fraction: float = 0.5,
        radius_tolerance: float = 0.25,
        edge_margin_um: float = 60.0,
        scanner: OctScanner | None = None,
        transmission: Transmission | None = None,
        drift: OctDrift | None = None,
        timing: RigTiming | None = None,
    ) -> None:
        from ilcrot import (
            oct as _oct,  # the OCT area; imported lazily so direct runs skip it
        )

        self._args = {k: v for k, v in locals().items() if k not in ("self", "_oct", "__class__")}
        self._oct = _oct
        self.truth = check_robot("truth", truth)
        self.nominal = check_robot("nominal", nominal)
        if scanner is not None and not isinstance(scanner, OctScanner):
            raise TypeError(f"scanner: expected an ilcrot.sim.OctScanner or None, got {type(scanner).__name__}")
        radius = None if radius_um is None else real("radius_um", radius_um, lo=0.0)
        self.scanner = scanner or OctScanner(shape=shape, voxel_um=voxel_um, radius_um=radius)
        self.shape = self.scanner.shape
        self.voxel_um = self.scanner.voxel_um
        self.radius_um = self.scanner.radius_um
        self.expected_radius_um = self.radius_um if expected_radius_um is None else real("expected_radius_um", expected_radius_um, lo=0.0)
        if oct_from_robot is None:
            t_true = default_oct_from_robot()
        else:
            t_true = np.asarray(oct_from_robot, dtype=np.float64)
            if t_true.shape != (4, 4) or not np.isfinite(t_true).all():
                raise ValueError(f"oct_from_robot: expected a finite (4, 4) transform, got shape {t_true.shape}")
        self._r_true = t_true[:3, :3].copy()
        self._t_true = t_true[:3, 3].copy()
        rng = np.random.default_rng([seed, 0x0C7])
        err_rot = rotation(np.radians(real("registration_error_deg", registration_error_deg, lo=0.0)) * rng.standard_normal(3))
        err_t = real("registration_error_um", registration_error_um, lo=0.0) * rng.standard_normal(3)
        # The estimated registration: the true one composed with a small rigid error.
        self._r_est = err_rot @ self._r_true
        self._t_est = err_rot @ self._t_true + err_t
        self._seed = int(seed)
        self.stage = RobotStage(Transmission() if transmission is None else transmission,
                                OctDrift() if drift is None else drift, timing, self._seed)
        integer("max_retries", max_retries, 0)
        self.max_retries = int(max_retries)
        self.max_residual_um = real("max_residual_um", max_residual_um, lo=0.0)
        self.min_inlier_fraction = real("min_inlier_fraction", min_inlier_fraction, lo=0.0)
        self.radius_tolerance = real("radius_tolerance", radius_tolerance, lo=0.0)
        self.edge_margin_um = real("edge_margin_um", edge_margin_um, lo=0.0)
        # Where the tool was found before: joints and measured-minus-nominal tip offsets.
        self._seen_q: list[NDArray[np.float64]] = []
        self._seen_offset: list[NDArray[np.float64]] = []
        self.stats = ScanStats()

    # -- frames -------------------------------------------------------------------------
    def _to_oct_true(self, p_mm: NDArray[np.float64]) -> NDArray[np.float64]:
        return self._r_true @ (p_mm * 1000.0) + self._t_true

    def _to_oct_est(self, p_mm: NDArray[np.float64]) -> NDArray[np.float64]:
        return self._r_est @ (p_mm * 1000.0) + self._t_est

    def _to_robot_est(self, p_um: NDArray[np.float64]) -> NDArray[np.float64]:
        return (self._r_est.T @ (p_um - self._t_est)) / 1000.0

    # -- one scan -----------------------------------------------------------------------
    def _scan(self, q: NDArray[np.float64], centre_um: NDArray[np.float64], voxel_um: NDArray[np.float64]) -> tuple[Any, NDArray[np.float64]]:
        """Scan a field centred on ``centre_um`` (OCT frame) with the robot where it stands
        (commanded ``q``); returns (TipResult, field origin)."""
        pose = np.asarray(self.truth.pose(self.stage.reached()))
        origin = centre_um - 0.5 * self.scanner.field_um(voxel_um)
        self.stats.scans += 1
        drift_um = self.stage.scan()
        scan_seed = int(np.random.default_rng([self._seed, self.stats.scans]).integers(2**63))
        res = self.scanner.scan(self._r_true @ pose[:3, :3], self._to_oct_true(pose[:3, 3]) + drift_um, origin, voxel_um, scan_seed)
        return res, origin

    def _default_part(self, name: str) -> Any:
        return self.scanner if name == "scanner" else getattr(self.stage, name)

    def move(self, q: ArrayLike) -> None:
        """Move to ``q`` without a scan (e.g. to approach a point from one side)."""
        if self.stage.move(joints(q)):
            self.stats.moves += 1

    def _problem(self, res: Any, voxel_um: NDArray[np.float64]) -> str | None:
        """Why a TipResult is not trustworthy, or None if it is."""
        field_um = self.scanner.field_um(voxel_um)
        tip = np.asarray(res.tip_um, dtype=np.float64)
        margin = np.minimum(tip, field_um - tip)
        if (margin < self.edge_margin_um).any():
            return f"tip {np.round(tip, 1).tolist()} um within {self.edge_margin_um} um of the field edge"
        if float(res.residual_um) > self.max_residual_um:
            return f"cylinder residual {float(res.residual_um):.1f} um > {self.max_residual_um}"
        frac = getattr(res, "inlier_fraction", None)
        if frac is not None and float(frac) < self.min_inlier_fraction:
            return f"inlier fraction {float(frac):.2f} < {self.min_inlier_fraction}"
        if self.expected_radius_um > 0:
            rel = abs(float(res.radius_um) - self.expected_radius_um) / self.expected_radius_um
            if rel > self.radius_tolerance:
                return f"fitted radius {float(res.radius_um):.1f} um, expected {self.expected_radius_um} um"
        if getattr(res, "shaft_at_boundary", True) is False:
            return "the shaft does not leave the field: the tip direction is ambiguous"
        return None

    def _nearest_offset(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        if not self._seen_q:
            return np.zeros(3)
        # Joint distance in mm of tip motion: yaw/pitch by the reach, roll by ~1 mm/rad.
        w = np.array([20.0, 20.0, 1.0, 1.0])
        d = np.abs((np.asarray(self._seen_q) - q) * w).sum(axis=1)
        return self._seen_offset[int(np.argmin(d))]

    def set_registration(self, registration: Any) -> None:
        """Use an estimated OCT-to-robot registration from now on.

        ``registration`` is what :func:`ilcrot.oct.register_oct_to_robot` returns (a ``Rigid``
        with ``p_mm = 1e-3 * R @ p_um + t_mm``), e.g. fitted to tips measured with
        :meth:`measure_oct_um` at commanded poses. It replaces the seeded calibration error.
        """
        rot = np.asarray(getattr(registration, "rotation", None), dtype=np.float64)
        t_mm = np.asarray(getattr(registration, "translation", None), dtype=np.float64)
        if rot.shape != (3, 3) or t_mm.shape != (3,) or not (np.isfinite(rot).all() and np.isfinite(t_mm).all()):
            raise ValueError("registration: expected a Rigid with a finite (3, 3) rotation and (3,) translation")
        if not np.allclose(rot @ rot.T, np.eye(3), atol=1e-9) or np.linalg.det(rot) < 0:
            raise ValueError("registration: expected a proper rotation (orthonormal, det +1)")
        self._r_est = rot.T.copy()
        self._t_est = -self._r_est @ (1000.0 * t_mm)
        self._seen_q.clear()
        self._seen_offset.clear()

    def registration_error(self) -> tuple[float, float]:
        """How far the estimated registration is from the truth: (rotation in degrees,
        translation in µm at the robot origin). Only a simulation can know this."""
        d_rot = self._r_est @ self._r_true.T
        angle = float(np.degrees(np.arccos(np.clip((np.trace(d_rot) - 1.0) / 2.0, -1.0, 1.0))))
        return angle, float(np.linalg.norm(self._t_est - self._t_true))

    def measure_oct_um(self, q: ArrayLike) -> NDArray[np.float64]:
        """The tip as the scanner reports it: (3,) µm in the OCT frame, before registration.

        The scan field is still placed with the current registration estimate; a
        registration needs only a rough one (the field is ~1 mm wide and lost tools are
        surveyed).
        """
        return self._to_oct_est(self.measure(q))

    def measure(self, q: ArrayLike) -> NDArray[np.float64]:
        """Scan around the predicted tip, extract it, map it to the robot frame (mm).

        Raises
        ------
        ScanRejected
            The tool was not found, or the scan failed the quality bar, after every retry.
        """
        qq = joints(q)
        self.move(qq)
        nominal_mm = np.asarray(self.nominal.tip(qq), dtype=np.float64)
        predicted_mm = nominal_mm + self._nearest_offset(qq)
        centre = self._to_oct_est(predicted_mm)
        voxel = self.voxel_um
        reason = ""
        for attempt in range(self.max_retries + 1):
            if attempt:
                self.stats.retries += 1
            try:
                res, origin = self._scan(qq, centre, voxel)
            except self._oct.ToolNotFound as exc:
                # Lost the tool: survey a field 4x wider, then come back to full resolution.
                reason = f"tool not found ({exc})"
                self.stats.survey_scans += 1
                try:
                    res, origin = self._scan(qq, centre, self.voxel_um * np.array([4.0, 4.0, 2.0]))
                except self._oct.ToolNotFound:
                    continue
                centre = origin + np.asarray(res.tip_um, dtype=np.float64)
                continue
            found = origin + np.asarray(res.tip_um, dtype=np.float64)
            problem = self._problem(res, voxel)
            if problem is None:
                tip_mm = self._to_robot_est(found)
                self._seen_q.append(qq)
                self._seen_offset.append(tip_mm - nominal_mm)
                return tip_mm
            reason = problem
            centre = found  # re-centre on what was found and rescan
        self.stats.rejected += 1
        self.stats.reasons.append(reason)
        raise ScanRejected(
            f"q={np.round(qq, 6).tolist()}: no trustworthy tip after {self.max_retries + 1} scans "
            f"(last: {reason}); check the scan field and the tool"
        )

    def get_state(self) -> dict[str, Any]:
        """What continuing bit-identically needs (JSON-ready): the scan counts (every scan's
        noise is seeded by ``[seed, scan number]``), the tool positions seen so far (they place
        the next scan fields) and the registration estimate in use. ``set_state(get_state())``
        on a sensor built with the same arguments makes its next scans those this one would."""
        return {
            "kind": "simulated_oct",
            "seed": self._seed,
            "stats": self.stats.get_state(),
            "seen_q": [q.tolist() for q in self._seen_q],
            "seen_offset": [o.tolist() for o in self._seen_offset],
            "r_est": self._r_est.tolist(),
            "t_est": self._t_est.tolist(),
            "stage": self.stage.get_state(),
        }

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`get_state` saved (ValueError if it is another sensor's or
        another seed's)."""
        if not isinstance(state, dict) or state.get("kind") != "simulated_oct":
            raise ValueError("state: expected the dict SimulatedOct.get_state returns")
        if state.get("seed") != self._seed:
            raise ValueError(f"state: saved by a SimulatedOct of seed {state.get('seed')!r}, this one has seed {self._seed}")
        try:
            seen_q = [np.asarray(q, dtype=np.float64).reshape(4) for q in state["seen_q"]]
            seen_off = [np.asarray(o, dtype=np.float64).reshape(3) for o in state["seen_offset"]]
            r_est = np.asarray(state["r_est"], dtype=np.float64).reshape(3, 3)
            t_est = np.asarray(state["t_est"], dtype=np.float64).reshape(3)
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"state: expected the dict SimulatedOct.get_state returns ({exc!r})") from exc
        if len(seen_q) != len(seen_off):
            raise ValueError("state: seen_q and seen_offset differ in length")
        self.stats.set_state(state.get("stats", {}))
        if "stage" in state:
            self.stage.set_state(state["stage"])
        self._seen_q, self._seen_offset = seen_q, seen_off
        self._r_est, self._t_est = r_est, t_est

    def __repr__(self) -> str:
        field_mm = self.voxel_um * (np.asarray(self.shape) - 1) / 1000.0
        return (
            f"SimulatedOct(shape={self.shape}, voxel_um={self.voxel_um.tolist()}, "
            f"field_mm={np.round(field_mm, 2).tolist()}, scans={self.stats.scans}, "
            f"rejected={self.stats.rejected})"
        )
