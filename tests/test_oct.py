"""ilcrot.oct: the tip against the forward model's truth, geometry properties, bad inputs."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import ilcrot
import ilcrot.oct as oct_

VOX = (8.0, 8.0, 4.0)


def _axis(elev_deg: float, az_deg: float) -> np.ndarray:
    e, a = np.radians(elev_deg), np.radians(az_deg)
    return np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(np.dot(a, b), -1.0, 1.0))))


def _arc(n: int, radius: float, arc_deg: float, noise: float, outliers: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    phi = np.radians(arc_deg) * (rng.random(n) - 0.5)
    r = radius * (1 + noise * rng.standard_normal(n))
    pts = np.column_stack([r * np.sin(phi), r * np.cos(phi), 8 * radius * (rng.random(n) - 0.5)])
    bad = rng.random(n) < outliers
    pts[bad] = rng.uniform(-2 * radius, 2 * radius, (int(bad.sum()), 3))
    return pts


# --- the tip against the truth ----------------------------------------------------------------


# tip_tol_um: 3x the tip error achieved on the case (0.035, 0.088, 0.12, 0.28, 0.24 µm)
@pytest.mark.parametrize(
    ("elev", "az", "radius", "tissue_gain", "tool_gain", "tip_tol_um"),
    [(15, 20, 60, 1, 1, 0.1), (28, 140, 150, 1, 1, 0.27), (40, 250, 250, 1, 1, 0.36), (25, 60, 100, 3, 1, 0.85),
     (35, 300, 120, 1, 1 / 3, 0.72)],
)
def test_extracted_tip_matches_the_simulated_truth(elev, az, radius, tissue_gain, tool_gain, tip_tol_um) -> None:
    scan = oct_.simulate_volume(
        [520.0, 500.0, 560.0], _axis(elev, az), radius_um=radius, shape=(128, 128, 256), voxel_um=VOX,
        seed=int(elev), tissue_gain=tissue_gain, tool_gain=tool_gain, tissue_surface_um=640.0,
    )  # fmt: skip
    tip = oct_.extract_tip(scan.volume, scan.voxel_um)
    assert np.linalg.norm(tip.tip_um - scan.tip_um) < tip_tol_um
    assert _angle_deg(tip.axis, scan.axis) < 0.0035  # achieved 0.0004-0.0011°
    assert abs(tip.radius_um / radius - 1) < 2e-4  # achieved 2-6e-5
    assert tip.inlier_fraction > 0.8 and tip.n_points > 100 and tip.shaft_at_boundary
    assert "TipResult(tip_um=" in repr(tip)


def test_tip_near_the_edge_of_the_volume_is_found() -> None:
    scan = oct_.simulate_volume([990.0, 60.0, 500.0], _axis(30, -20), radius_um=90, seed=4, tissue_surface_um=640.0)
    tip = oct_.extract_tip(scan.volume, scan.voxel_um)
    assert np.linalg.norm(tip.tip_um - scan.tip_um) < 9.0  # achieved 2.9 µm (the shaft is cut by the edge)


def test_bevelled_tip_point_in_view_is_the_tip() -> None:
    scan = oct_.simulate_volume(
        [500.0, 500.0, 520.0], _axis(20, 45), radius_um=150, bevel_deg=30.0, bevel_roll_deg=0.0, seed=2
    )
    tip = oct_.extract_tip(scan.volume, scan.voxel_um)
    assert np.linalg.norm(tip.tip_um - scan.tip_um) < 12.0


def test_memory_order_and_dtype_do_not_change_the_tip() -> None:
    scan = oct_.simulate_volume([400.0, 380.0, 500.0], _axis(25, 35), radius_um=100, shape=(96, 96, 256), seed=9)
    ref = oct_.extract_tip(scan.volume, scan.voxel_um).tip_um
    fortran = np.asfortranarray(scan.volume)
    zyx = np.ascontiguousarray(scan.volume.transpose(2, 1, 0)).transpose(2, 1, 0)  # x fastest view
    for vol in (fortran, zyx, scan.volume.astype(np.float64), scan.volume[:, ::-1, :][:, ::-1, :]):
        np.testing.assert_allclose(oct_.extract_tip(vol, scan.voxel_um).tip_um, ref, atol=0.05)


@pytest.mark.parametrize("noise", ["gaussian", "uniform"])
def test_a_solid_bright_cylinder_in_noise_is_found(noise: str) -> None:
    """A volume not from the forward model: a solid rod of 1 in Gaussian or uniform noise."""
    nx, ny, nz = 80, 60, 120
    vox = np.array([5.0, 5.0, 5.0])
    grid = np.stack(np.meshgrid(*(np.arange(n) * v for n, v in zip((nx, ny, nz), vox)), indexing="ij"), -1)
    tip, axis, r = np.array([250.0, 150.0, 300.0]), _axis(20, 10), 40.0
    d = grid - tip
    along = d @ axis
    radial = np.linalg.norm(d - along[..., None] * axis, axis=-1)
    rng = np.random.default_rng(0)
    bg = 0.05 * rng.standard_normal(grid.shape[:3]) if noise == "gaussian" else 0.4 * rng.random(grid.shape[:3])
    vol = np.where((radial <= r) & (along <= 0), 1.0, 0.0) + bg
    res = oct_.extract_tip(vol, vox)
    assert np.linalg.norm(res.tip_um - tip) < 8.0
    assert _angle_deg(res.axis, axis) < 1.0
    assert abs(res.radius_um - r) < 3.0


def test_noise_and_tissue_alone_raise_tool_not_found() -> None:
    scan = oct_.simulate_volume([-9000.0, -9000.0, 300.0], _axis(25, 45), shape=(64, 64, 256), seed=1)
    with pytest.raises(oct_.ToolNotFound):
        oct_.extract_tip(scan.volume, scan.voxel_um)
    with pytest.raises(ValueError, match="no tool"):
        oct_.extract_tip(np.zeros((16, 16, 16), np.float32), VOX)
    assert issubclass(oct_.ToolNotFound, ValueError) and ilcrot.oct.ToolNotFound is oct_.ToolNotFound


def test_simulation_is_deterministic_in_its_seed() -> None:
    a = oct_.simulate_volume([200.0, 200.0, 300.0], _axis(25, 45), shape=(32, 32, 128), seed=5).volume
    b = oct_.simulate_volume([200.0, 200.0, 300.0], _axis(25, 45), shape=(32, 32, 128), seed=5).volume
    c = oct_.simulate_volume([200.0, 200.0, 300.0], _axis(25, 45), shape=(32, 32, 128), seed=6).volume
    assert a.dtype == np.float32 and a.shape == (32, 32, 128)
    assert np.array_equal(a.view(np.uint32), b.view(np.uint32)) and not np.array_equal(a, c)


# --- geometry ---------------------------------------------------------------------------------


@settings(max_examples=25, deadline=None, derandomize=True)
@given(
    rot=st.tuples(*[st.floats(-np.pi, np.pi)] * 3),
    shift=st.tuples(*[st.floats(-1000, 1000)] * 3),
    arc=st.floats(100, 180),
    seed=st.integers(0, 10_000),
)
def test_a_rigid_motion_of_the_cloud_moves_the_fitted_cylinder_the_same_way(rot, shift, arc, seed) -> None:
    pts = _arc(1000, 120.0, arc, 0.01, 0.05, seed)
    r, t = Rotation.from_euler("xyz", rot).as_matrix(), np.array(shift)
    a = oct_.fit_cylinder(pts)
    b = oct_.fit_cylinder(pts @ r.T + t)
    assert abs(abs(np.dot(r @ a.axis, b.axis)) - 1) < 1e-7
    d = r @ a.point + t - b.point
    assert np.linalg.norm(d - np.dot(d, b.axis) * b.axis) < 0.05
    assert abs(a.radius - b.radius) < 0.05
    assert a.inliers.dtype == np.bool_ and a.inliers.shape == (1000,)
    assert a.inliers.sum() == b.inliers.sum()


def test_fit_cylinder_recovers_a_partial_arc_and_flags_outliers() -> None:
    pts = _arc(3000, 100.0, 120.0, 0.02, 0.10, 3)
    cyl = oct_.fit_cylinder(pts)
    assert _angle_deg(cyl.axis, np.array([0.0, 0.0, 1.0])) < 0.2
    assert abs(cyl.radius / 100 - 1) < 0.01
    assert 0.85 < cyl.inliers.mean() < 0.95 and 1.5 < cyl.rms < 2.5
    assert abs(oct_.fit_cylinder(pts, radius_prior=(100.0, 0.5)).radius - 100) < abs(cyl.radius - 100) + 0.5


@settings(max_examples=20, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000), scale=st.floats(0.01, 100))
def test_pca_recomposes_the_covariance(seed, scale) -> None:
    rng = np.random.default_rng(seed)
    pts = rng.standard_normal((200, 3)) @ rng.standard_normal((3, 3)) * scale
    mean, axes, var = oct_.pca(pts)
    np.testing.assert_allclose(mean, pts.mean(0), atol=1e-9 * scale)
    np.testing.assert_allclose(axes.T @ np.diag(var) @ axes, np.cov(pts.T), rtol=1e-8, atol=1e-10 * scale**2)
    np.testing.assert_allclose(axes @ axes.T, np.eye(3), atol=1e-10)
    assert np.linalg.det(axes) > 0 and var[0] >= var[1] >= var[2]


@settings(max_examples=20, deadline=None, derandomize=True)
@given(rot=st.tuples(*[st.floats(-np.pi, np.pi)] * 3), shift=st.tuples(*[st.floats(-50, 50)] * 3))
def test_register_recovers_a_known_transform(rot, shift) -> None:
    src = np.random.default_rng(1).standard_normal((30, 3)) * 10
    r, t = Rotation.from_euler("zyx", rot).as_matrix(), np.array(shift)
    reg = oct_.register(src, src @ r.T + t)
    np.testing.assert_allclose(reg.rotation, r, atol=1e-9)
    np.testing.assert_allclose(reg.translation, t, atol=1e-8)
    np.testing.assert_allclose(reg.apply(src), src @ r.T + t, atol=1e-8)
    assert reg.rms < 1e-8


def test_register_refuses_reflections() -> None:
    src = np.random.default_rng(2).standard_normal((20, 3))
    reg = oct_.register(src, src * np.array([-1.0, 1.0, 1.0]))
    assert np.linalg.det(reg.rotation) == pytest.approx(1.0)
    assert reg.rms > 0.1


def test_oct_to_robot_registration_maps_micrometres_to_millimetres() -> None:
    um = np.random.default_rng(3).uniform(0, 2000, (12, 3))
    r, t = Rotation.from_euler("xyz", [0.2, -0.4, 1.0]).as_matrix(), np.array([12.0, -3.0, 40.0])
    mm = (um * 1e-3) @ r.T + t
    reg = oct_.register_oct_to_robot(um, mm)
    np.testing.assert_allclose(reg.apply(um), mm, atol=1e-10)
    assert reg.scale == 1e-3 and reg.rms < 1e-10


# --- bad input --------------------------------------------------------------------------------


def test_bad_volumes_raise_value_or_type_errors() -> None:
    vol = np.zeros((8, 8, 8), np.float32)
    vol[1, 2, 3] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        oct_.extract_tip(vol, VOX)
    with pytest.raises(ValueError, match="3-D"):
        oct_.extract_tip(np.zeros((8, 8)), VOX)
    with pytest.raises(ValueError, match="non-empty"):
        oct_.extract_tip(np.zeros((0, 8, 8)), VOX)
    with pytest.raises(TypeError):
        oct_.extract_tip(np.zeros((4, 4, 4), complex), VOX)
    with pytest.raises(ValueError, match="voxel_um"):
        oct_.extract_tip(np.zeros((4, 4, 4)), (1.0, 2.0))
    with pytest.raises(ValueError, match="voxel_um"):
        oct_.extract_tip(np.zeros((4, 4, 4)), (1.0, -2.0, 1.0))
    with pytest.raises(ValueError, match="threshold"):
        oct_.extract_tip(np.zeros((4, 4, 4)), VOX, threshold=float("nan"))


def test_bad_points_raise_value_errors() -> None:
    for fn in (oct_.fit_cylinder, oct_.pca):
        with pytest.raises(ValueError, match=r"\(N, 3\)"):
            fn(np.zeros((10, 2)))
        with pytest.raises(ValueError):
            fn(np.zeros((0, 3)))
        with pytest.raises(ValueError, match="finite"):
            fn(np.full((10, 3), np.nan))
    with pytest.raises(ValueError, match="collinear"):
        oct_.fit_cylinder(np.outer(np.arange(20.0), [1.0, 2.0, 3.0]))
    with pytest.raises(ValueError, match="collinear"):
        oct_.register(np.outer(np.arange(5.0), [1, 0, 0]), np.outer(np.arange(5.0), [0, 1, 0]))
    with pytest.raises(ValueError, match="shape"):
        oct_.register(np.zeros((5, 3)), np.zeros((4, 3)))
    with pytest.raises(ValueError, match="seed"):
        oct_.simulate_volume([0, 0, 0], [1, 0, 0], seed=-1)
    with pytest.raises(ValueError, match="axis"):
        oct_.simulate_volume([0, 0, 0], [0, 0, 0])
    with pytest.raises(ValueError, match="bevel_deg"):
        oct_.simulate_volume([0, 0, 0], [1, 0, 0], bevel_deg=0.0, shape=(4, 4, 4))


def test_simulation_does_not_depend_on_the_number_of_threads() -> None:
    import hashlib
    import os
    import subprocess
    import sys

    code = (
        "import hashlib, ilcrot.oct as o; "
        "v = o.simulate_volume([200.0, 200.0, 300.0], [0.9, 0.1, 0.42], shape=(40, 40, 128), seed=8).volume; "
        "print(hashlib.sha256(v.tobytes()).hexdigest())"
    )
    one = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True,
        env={**os.environ, "RAYON_NUM_THREADS": "1"},
    )  # fmt: skip
    here = oct_.simulate_volume([200.0, 200.0, 300.0], [0.9, 0.1, 0.42], shape=(40, 40, 128), seed=8).volume
    assert one.stdout.strip() == hashlib.sha256(here.tobytes()).hexdigest()


def test_result_classes_are_frozen() -> None:
    cyl = oct_.fit_cylinder(_arc(200, 50.0, 150.0, 0.01, 0.0, 1))
    with pytest.raises(AttributeError):
        cyl.radius = 1.0  # type: ignore[misc]
    assert repr(cyl).startswith("Cylinder(")
