"""Template: run ilcrot's two learning loops on your own robot and OCT scanner.

ilcrot's loops talk to hardware through two small protocols (``ilcrot.TipSensor`` and
``ilcrot.sim.servo.JointServo``). Implement the methods marked ``LAB:`` below for your rig and
run this file; everything else (registration, learning, interpolation, identification,
certificates, saturation handling) is ilcrot's.

Safety: these loops move a needle. Run them first with the needle in air, with your robot's
own joint limits and velocity limits active, and check every commanded table before it is
sent (``KinematicRun.q``, ``DynamicILCResult.commands``).

    python examples/hardware_template.py --dry-run     # exercises the template on the simulation
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from numpy.typing import ArrayLike, NDArray

import ilcrot
import ilcrot.oct
from ilcrot.dynamic import DynamicILC, DynamicILCConfig, DynamicProblem
from ilcrot.sim.servo import JointServo, iriss_servos
from ilcrot.kinematic.table import joint_trajectory


class LabOctSensor:
    """A ``TipSensor``: ``measure(q) -> tip (3,) mm in the robot frame``.

    One call = move the robot to ``q``, wait for it to settle, acquire an OCT volume around the
    tip, extract the tip and map it into the robot frame with the registration.
    """

    def __init__(self, robot_io: object, scanner_io: object, voxel_um: tuple[float, float, float]) -> None:
        self.robot_io = robot_io  # LAB: your robot connection
        self.scanner_io = scanner_io  # LAB: your OCT connection (e.g. ThorImage SDK)
        self.voxel_um = np.asarray(voxel_um, dtype=float)
        self.registration: object | None = None  # an ilcrot.oct.Rigid, OCT µm -> robot mm

    # LAB: the three calls your rig must provide ------------------------------------------
    def move_and_settle(self, q: NDArray[np.float64]) -> None:
        """Command joints q (rad, rad, mm, rad), block until the encoders settle."""
        raise NotImplementedError("LAB: command the robot and wait for it to settle")

    def acquire_volume(self) -> NDArray[np.float32]:
        """Acquire one volume (nx, ny, nz) in dB, indexed (x, y, z), z the depth.

        A saved Thorlabs file works too: ``ilcrot.oct.load_volume(path).volume``.
        """
        raise NotImplementedError("LAB: acquire an OCT volume around the tip")

    def scan_origin_um(self) -> NDArray[np.float64]:
        """Position (µm, scanner frame) of voxel (0, 0, 0) of the last volume."""
        raise NotImplementedError("LAB: report where the scan field was placed")

    # ilcrot does the rest ------------------------------------------------------------------
    def move(self, q: ArrayLike) -> None:
        """A motion without a scan: the loop approaches every grid point from one side this
        way, so backlash lands the joints the same way each time (``TipSensor``'s optional
        ``move``; without it the approach is skipped)."""
        self.move_and_settle(np.asarray(q, dtype=float))

    def measure_oct_um(self, q: ArrayLike) -> NDArray[np.float64]:
        """The tip in scanner coordinates (µm), for the registration."""
        self.move_and_settle(np.asarray(q, dtype=float))
        found = ilcrot.oct.extract_tip(self.acquire_volume(), self.voxel_um)  # raises ToolNotFound
        if found.inlier_fraction < 0.5 or found.residual_um > 20.0:
            raise ValueError(f"scan rejected: {found!r}")  # never learn from a bad scan
        return self.scan_origin_um() + np.asarray(found.tip_um)

    def measure(self, q: ArrayLike) -> NDArray[np.float64]:
        """The tip in the robot frame (mm): what the kinematic ILC learns from."""
        if self.registration is None:
            raise RuntimeError("register the scanner first (register_scanner)")
        return self.registration.apply(self.measure_oct_um(q)[None, :])[0]


class LabServo:
    """A ``JointServo``: ``run(u) -> y``, command trajectories in, encoder trajectories out.

    ``u`` is (4, n): q1, q2 (rad), q3 (mm), q4 (rad) at the servo rate (1 kHz by default);
    ``y`` must be the encoders sampled on the same clock, same shape, same units.
    """

    def __init__(self, robot_io: object, fs_hz: float = 1000.0) -> None:
        self.robot_io = robot_io  # LAB: your robot connection
        self.fs_hz = fs_hz

    def run(self, u: NDArray[np.float64]) -> NDArray[np.float64]:
        """Stream ``u`` to the position controllers and record the encoders."""
        raise NotImplementedError("LAB: stream the command, record the encoders on the same clock")


def register_scanner(sensor: LabOctSensor, nominal: ilcrot.Robot, home: NDArray[np.float64]) -> object:
    """Fit the OCT-to-robot registration from tips measured at a few commanded poses."""
    reach = float(np.linalg.norm(nominal.tip(home)))
    offsets_mm = 0.25 * np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [-1, -1, 0], [1, -1, -1]], dtype=float)
    qs = np.repeat(home[None, :], len(offsets_mm), axis=0)
    qs[:, :2] += offsets_mm[:, :2] / reach  # yaw, pitch: tip moves ~ reach * angle
    qs[:, 2] += offsets_mm[:, 2]  # insertion
    measured_um = np.array([sensor.measure_oct_um(q) for q in qs])
    rigid = ilcrot.oct.register_oct_to_robot(measured_um, nominal.tip(qs))
    print(f"registration residual {1000 * rigid.rms:.1f} µm", file=sys.stderr)
    sensor.registration = rigid
    return rigid


def main(sensor: ilcrot.TipSensor, servo: JointServo, nominal: ilcrot.Robot) -> None:
    """The paper's two loops on any sensor and servo."""
    # 1. kinematic ILC: hold the tip still over the grid of rolls and depths
    problem = ilcrot.KinematicProblem(nominal, sensor)
    # LAB: your robot's joint limits (rad, rad, mm, rad) and how far one update may move it; every
    # command the ILC sends stays inside, and every scan is checked before it is learned from
    safety = ilcrot.SafetyEnvelope(
        joint_min=tuple(s.position_min for s in iriss_servos()),
        joint_max=tuple(s.position_max for s in iriss_servos()),
        max_tip_step_mm=1.0,
    )
    run = ilcrot.KinematicILC(problem, ilcrot.KinematicAlgorithm(learning_gain=0.8), safety).run(4, progress=sys.stderr)
    print("kinematic RMS per iteration (µm):", [round(v, 1) for v in run.rms_um])
    print("safety decisions:", {k: v for k, v in run.decision_counts().items() if v} or "none", file=sys.stderr)
    if run.stopped:
        raise SystemExit(f"the safety envelope stopped the kinematic ILC: {run.stop_reason}")
    # 2. the fast trajectory from the learned table
    q_ref = joint_trajectory(run.table(), duration_s=10.0, roll_frequency_hz=1.0, insertion="min_jerk", fade_s=1.0)
    rest = np.repeat(q_ref[:, :1], 500, axis=1)
    q_ref = np.concatenate([rest, q_ref, np.repeat(q_ref[:, -1:], 500, axis=1)], axis=1)
    # 3. dynamic ILC: identify each joint from a small step, then learn its command
    dyn = DynamicILC(DynamicProblem(q_ref, servo), DynamicILCConfig(saturation_aware=True))
    result = dyn.run(6, progress=True)
    print("dynamic max error per iteration (rad / mm):", np.round(result.max_error[:, :], 5).tolist())
    if not result.feasible:
        for seg in result.infeasible:
            print(f"infeasible: {seg.joint} {seg.kind} {seg.start_s:.2f}-{seg.end_s:.2f} s, excess {seg.excess:.3g}")
    np.save("learned_command.npy", result.commands[-1])  # what to stream during surgery


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dry-run", action="store_true", help="run the template on the simulation instead of a rig")
    args = parser.parse_args()
    nominal = ilcrot.Robot.iriss()
    if args.dry_run:
        from ilcrot.sim.servo import SimulatedServo

        truth = ilcrot.Robot.iriss(ilcrot.IrissErrors.default())
        sim_sensor = ilcrot.SimulatedOct(truth, nominal, seed=0)  # set-up registration: 0.05°, 10 µm
        home = np.asarray(ilcrot.IRISS_HOME)
        qs = home + np.array([[0, 0, 0, 0], [0.012, 0, 0, 0], [0, 0.012, 0, 0], [0, 0, 0.25, 0], [-0.01, -0.01, 0, 0]])
        sim_sensor.set_registration(ilcrot.oct.register_oct_to_robot(np.array([sim_sensor.measure_oct_um(q) for q in qs]), nominal.tip(qs)))
        main(sim_sensor, SimulatedServo(seed=0), nominal)
    else:
        robot_io = scanner_io = None  # LAB: open your connections here
        lab_sensor = LabOctSensor(robot_io, scanner_io, voxel_um=(8.0, 8.0, 4.0))
        register_scanner(lab_sensor, nominal, np.asarray(ilcrot.IRISS_HOME))
        main(lab_sensor, LabServo(robot_io), nominal)
