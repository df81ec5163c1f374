"""Volumes of a scanner the extraction is not tuned to, and how to score tips against motion.

A swept-source Thorlabs system at 1310 nm as a lab might have it: 64 x 64 x 512 voxels of
8-bit log intensity over 3 x 3 x 2.8 mm (47 µm lateral voxels: the spot, 30 µm, is smaller),
12 µm axial resolution, a 0.31 mm (30 G) steel needle in air over a flat phantom, held by a
hexapod that steps it through known offsets. Every artefact is on, with settings unlike the
simulated rig's: a strong DC line at a depth the needle crosses, saturated rows at zero
delay, a bright mirror image of the shaft where it rises above the zero delay, streaks, a
steeper fall-off, B-scan motion, a tighter 8-bit window. Shared by tests/test_oct_artefacts.py and benchmarks/bench_oct.py.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

import ilcrot.oct as oct_

SHAPE = (64, 64, 512)
VOXEL_UM = (46.875, 46.875, 5.5)
#: The needle at the hexapod's zero: tip (µm, scan frame), axis elevation and azimuth (deg).
BASE_TIP_UM = np.array([1400.0, 1550.0, 850.0])
ELEVATION_DEG, AZIMUTH_DEG = 28.0, 215.0

SWEPT_SOURCE: dict[str, Any] = dict(
    radius_um=155.0, center_nm=1310.0, bandwidth_nm=100.0, axial_fwhm_um=12.0, lateral_fwhm_um=30.0,
    refractive_index=1.0, tool_db=48.0, tool_diffuse_fraction=0.4, noise_floor_db=3.0,
    tissue_surface_um=1900.0, tissue_db=22.0, curvature_radius_um=math.inf, attenuation_per_mm=3.0,
    zero_delay_um=-10.0, full_scale_db=45.0, window_low_db=-6.0, dc_db=32.0, dc_delay_um=720.0,
    saturated_um=30.0, mirror_fraction=0.3, streak_db=18.0, falloff_db_per_mm=3.0, jitter_um=3.0,
    output="uint8",
)  # fmt: skip


def hexapod_offsets(n: int, seed: int = 0) -> NDArray[np.float64]:
    """``n`` known hexapod offsets (µm): a 3-D grid of 150 µm steps, shuffled, then seeded
    random positions, within ±450 µm laterally and ±300 µm in depth."""
    grid = np.array([[x, y, z] for x in (-300, -150, 0, 150, 300) for y in (-300, 0, 300) for z in (-150, 0, 150)],
                    dtype=np.float64)  # fmt: skip
    rng = np.random.default_rng(seed)
    rng.shuffle(grid)
    extra = rng.uniform([-450, -450, -300], [450, 450, 300], size=(max(n - len(grid), 0), 3))
    return np.vstack([grid, extra])[:n]


def needle_axis() -> NDArray[np.float64]:
    e, a = math.radians(ELEVATION_DEG), math.radians(AZIMUTH_DEG)
    return np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])


def swept_source_scan(offset_um: NDArray[np.float64], seed: int) -> oct_.SimulatedScan:
    """The volume with the needle moved by ``offset_um`` from the hexapod's zero."""
    return oct_.simulate_volume(BASE_TIP_UM + offset_um, needle_axis(), shape=SHAPE, voxel_um=VOXEL_UM, seed=seed,
                                **SWEPT_SOURCE)  # fmt: skip


def consistency(found: NDArray[np.float64], known: NDArray[np.float64], tol_um: float = 75.0,
                seed: int = 0) -> tuple[float, NDArray[np.float64]]:
    """How well tips follow the known motion: the rigid map from found to known tips that
    most tips fit within ``tol_um`` on every axis (seeded RANSAC over 4-tip subsets, then a
    refit on its inliers). Returns (share of all volumes that are inliers, per-axis RMS of the
    inliers' residuals in µm). Rows of ``found`` may be NaN (no tip: an outlier)."""
    ok = np.flatnonzero(np.isfinite(found).all(axis=1))
    if len(ok) < 4:
        return 0.0, np.full(3, np.inf)
    rng = np.random.default_rng(seed)

    def inliers(reg: Any) -> NDArray[np.bool_]:
        res = reg.apply(found[ok]) - known[ok]
        return np.asarray((np.abs(res) <= tol_um).all(axis=1))

    best = np.zeros(len(ok), dtype=bool)
    for _ in range(200):
        pick = rng.choice(len(ok), 4, replace=False)
        try:
            cand = inliers(oct_.register(found[ok[pick]], known[ok[pick]]))
        except ValueError:  # a degenerate subset
            continue
        if cand.sum() > best.sum():
            best = cand
    if best.sum() < 4:
        return 0.0, np.full(3, np.inf)
    for _ in range(3):  # refit on the inliers until they settle
        reg = oct_.register(found[ok[best]], known[ok[best]])
        new = inliers(reg)
        if (new == best).all() or new.sum() < 4:
            break
        best = new
    res = reg.apply(found[ok[best]]) - known[ok[best]]
    return float(best.sum() / len(found)), np.sqrt(np.mean(res**2, axis=0))
