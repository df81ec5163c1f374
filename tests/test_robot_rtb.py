"""ilcrot.Robot against roboticstoolbox-python, an independent DH implementation, on random
robots of both conventions with base and tool: poses to 1e-9, position Jacobians to 1e-8."""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
import pytest
from scipy.spatial.transform import Rotation  # type: ignore[import-untyped]

import ilcrot

rtb = pytest.importorskip("roboticstoolbox")
SE3 = pytest.importorskip("spatialmath").SE3


def random_transform(rng: np.random.Generator) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = Rotation.random(random_state=rng).as_matrix()
    t[:3, 3] = rng.uniform(-200, 200, 3)
    return t


def random_links(rng: np.random.Generator, n: int) -> list[dict[str, Any]]:
    return [
        {
            "type": "R" if rng.random() < 0.6 else "P",
            "theta": rng.uniform(-np.pi, np.pi),
            "d": rng.uniform(-300, 300),
            "a": rng.uniform(-300, 300),
            "alpha": rng.uniform(-np.pi, np.pi),
        }
        for _ in range(n)
    ]


def rtb_robot(links: list[dict[str, Any]], modified: bool, base: np.ndarray, tool: np.ndarray) -> Any:
    """The same robot in roboticstoolbox: revolute theta and prismatic d are rtb's offsets."""
    made = []
    for link in links:
        if link["type"] == "R":
            cls = rtb.RevoluteMDH if modified else rtb.RevoluteDH
            made.append(cls(d=link["d"], a=link["a"], alpha=link["alpha"], offset=link["theta"]))
        else:
            cls = rtb.PrismaticMDH if modified else rtb.PrismaticDH
            made.append(cls(theta=link["theta"], a=link["a"], alpha=link["alpha"], offset=link["d"]))
    return rtb.DHRobot(made, base=SE3(base, check=False), tool=SE3(tool, check=False))


@pytest.mark.parametrize("convention", ["standard", "modified"])
@pytest.mark.parametrize("seed", range(12))
def test_pose_and_jacobian_equal_roboticstoolbox(convention: Literal["standard", "modified"], seed: int) -> None:
    rng = np.random.default_rng(1000 * seed + (convention == "modified"))
    n = int(rng.integers(1, 8))
    links = random_links(rng, n)
    base, tool = random_transform(rng), random_transform(rng)
    ours = ilcrot.Robot.from_dh(links, convention=convention, tool=tool, base=base)
    ref = rtb_robot(links, convention == "modified", base, tool)
    qs = rng.uniform(-3, 3, (5, n))
    poses = ours.pose(qs)
    jacs = ours.jacobian(qs)
    central = ours.jacobian(qs, method="central")
    for k, q in enumerate(qs):
        expected_pose = ref.fkine(q).A
        expected_jac = ref.jacob0(q)[:3]
        np.testing.assert_allclose(ours.pose(q), expected_pose, rtol=0, atol=1e-9)
        np.testing.assert_allclose(poses[k], expected_pose, rtol=0, atol=1e-9)
        np.testing.assert_allclose(ours.tip(q), expected_pose[:3, 3], rtol=0, atol=1e-9)
        np.testing.assert_allclose(jacs[k], expected_jac, rtol=0, atol=1e-8)
        # The paper's central difference agrees too, to its O(eps^(2/3)) error on a ~2 m reach.
        np.testing.assert_allclose(central[k], expected_jac, rtol=0, atol=1e-6)


def test_spatialmath_transforms_are_accepted_as_base_and_tool() -> None:
    rng = np.random.default_rng(42)
    links = random_links(rng, 3)
    base, tool = random_transform(rng), random_transform(rng)
    with_arrays = ilcrot.Robot.from_dh(links, tool=tool, base=base)
    with_se3 = ilcrot.Robot.from_dh(links, tool=SE3(tool, check=False), base=SE3(base, check=False))
    q = rng.uniform(-1, 1, 3)
    np.testing.assert_array_equal(with_se3.pose(q), with_arrays.pose(q))


def test_iriss_chain_equals_its_roboticstoolbox_twin() -> None:
    """The nominal IRISS is the modified-DH chain its docs list."""
    links: list[dict[str, Any]] = [
        {"type": "R"},
        {"type": "R", "alpha": -np.pi / 2},
        {"type": "P", "alpha": -np.pi / 2},
        {"type": "R", "d": ilcrot.IRISS_TIP_DISTANCE_MM},
    ]
    ref = rtb_robot(
        [{"theta": 0.0, "d": 0.0, "a": 0.0, "alpha": 0.0, **link} for link in links], True, np.eye(4), np.eye(4)
    )
    robot = ilcrot.Robot.iriss()
    rng = np.random.default_rng(7)
    for q in rng.uniform(-1.5, 1.5, (20, 4)):
        np.testing.assert_allclose(robot.pose(q), ref.fkine(q).A, rtol=0, atol=1e-12)
        np.testing.assert_allclose(robot.jacobian(q), ref.jacob0(q)[:3], rtol=0, atol=1e-12)
