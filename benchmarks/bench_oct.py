"""OCT benchmarks: ilcrot beside a plain NumPy/SciPy pipeline and pyransac3d, same run.

Two ways to run it:

- ``python -m pytest benchmarks/bench_oct.py --benchmark-only``: pytest-benchmark timings of
  tip extraction (ilcrot and the SciPy pipeline on the same 256x256x512 volume), the cylinder
  fit (ilcrot and pyransac3d on the same 3000-point arcs) and the forward model.
- ``python benchmarks/bench_oct.py [accuracy|cylinder|speed|all] [--poses N]``: the tables of
  BENCHMARKS.md (accuracy over random needle poses, cylinder-fit errors, speed ratios).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np
import pytest
from scipy import ndimage, optimize

import ilcrot.oct as oct_

SHAPE = (256, 256, 512)
VOX = np.array([8.0, 8.0, 4.0])


# --- scenes -----------------------------------------------------------------------------------


def random_scene(rng: np.random.Generator, condition: str, shape=SHAPE, seed: int = 0) -> oct_.SimulatedScan:
    """A needle at a random pose (elevation 15-40°, radius 60-250 µm) over retina.

    ``condition``: "nominal", "tissue 3x brighter", "tool 3x dimmer" or "tip near edge".
    The tip hovers 20-150 µm above the retinal surface, which sits at 60 % of the depth.
    """
    extent = np.array(shape) * VOX
    elev = np.radians(rng.uniform(15, 40))
    radius = rng.uniform(60, 250)
    surface = 0.6 * extent[2]
    if condition == "tip near edge":
        side = rng.integers(4)
        margin = rng.uniform(30, 80) + radius
        along = rng.uniform(0.3, 0.7)
        xy = [
            (margin, along * extent[1]),
            (extent[0] - margin, along * extent[1]),
            (along * extent[0], margin),
            (along * extent[0], extent[1] - margin),
        ][side]
        outward = [np.pi, 0.0, -np.pi / 2, np.pi / 2][side]
        az = outward + rng.uniform(-np.pi / 4, np.pi / 4)
    else:
        xy = rng.uniform(0.3, 0.7, 2) * extent[:2]
        az = rng.uniform(0, 2 * np.pi)
    axis = np.array([np.cos(elev) * np.cos(az), np.cos(elev) * np.sin(az), np.sin(elev)])
    # The lowest point of the tip's rim stays above the tissue.
    tip = np.array([xy[0], xy[1], surface - rng.uniform(20, 150) - radius * np.cos(elev)])
    gains = {"tissue 3x brighter": (3.0, 1.0), "tool 3x dimmer": (1.0, 1 / 3)}.get(condition, (1.0, 1.0))
    return oct_.simulate_volume(
        tip, axis, radius_um=radius, shape=shape, voxel_um=VOX, seed=seed,
        tissue_gain=gains[0], tool_gain=gains[1], tissue_surface_um=surface,
    )  # fmt: skip


def errors(tip: oct_.TipResult, scan: oct_.SimulatedScan) -> tuple[float, float, float]:
    """Tip error (µm), axis error (degrees), relative radius error."""
    d = float(np.linalg.norm(tip.tip_um - scan.tip_um))
    ang = float(np.degrees(np.arccos(np.clip(np.dot(tip.axis, scan.axis), -1, 1))))
    return d, ang, abs(tip.radius_um / scan.radius_um - 1)


# --- the plain NumPy/SciPy pipeline a user would otherwise write --------------------------------


def scipy_pipeline(volume: np.ndarray, voxel_um: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Threshold, ndimage.label, largest component, PCA, least_squares cylinder, farthest point.

    The threshold is ilcrot's rule (histogram mode plus twice mode minus 5th percentile), so
    both see the same voxels; the cloud is every voxel
    above it in the largest 3-D component, in µm; the cylinder is fitted by
    ``scipy.optimize.least_squares`` (soft-L1 loss) from the PCA axis.
    """
    sample = volume[::4, ::4, :].ravel()
    counts, edges = np.histogram(sample, bins=1024)
    mode = edges[np.argmax(np.convolve(counts, np.ones(5), "same"))]
    mask = volume > mode + 2 * (mode - np.percentile(sample, 5))  # ilcrot's own threshold rule
    labels, n = ndimage.label(mask)
    if n == 0:
        raise ValueError("no tool")
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    pts = np.argwhere(labels == np.argmax(sizes)) * voxel_um
    mean = pts.mean(0)
    _, vecs = np.linalg.eigh(np.cov((pts - mean).T))
    a0 = vecs[:, -1]
    e1 = np.cross(a0, [1.0, 0, 0] if abs(a0[0]) < 0.9 else [0, 1.0, 0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(a0, e1)
    rel = pts - mean
    u, v = rel @ e1, rel @ e2
    # algebraic circle start in the plane normal to the PCA axis
    A = np.column_stack([u, v, np.ones_like(u)])
    cu, cv, c = np.linalg.lstsq(A, u * u + v * v, rcond=None)[0]
    r0 = np.sqrt(max(c + (cu / 2) ** 2 + (cv / 2) ** 2, 1e-6))

    def resid(p: np.ndarray) -> np.ndarray:
        axis = a0 + p[0] * e1 + p[1] * e2
        axis = axis / np.linalg.norm(axis)
        centre = p[2] * e1 + p[3] * e2
        d = rel - centre
        return np.linalg.norm(d - np.outer(d @ axis, axis), axis=1) - p[4]

    sol = optimize.least_squares(resid, [0, 0, cu / 2, cv / 2, r0], loss="soft_l1", f_scale=voxel_um.min())
    axis = a0 + sol.x[0] * e1 + sol.x[1] * e2
    axis /= np.linalg.norm(axis)
    centre = mean + sol.x[2] * e1 + sol.x[3] * e2
    s = (pts - centre) @ axis
    if np.mean(pts[s > np.percentile(s, 95), 2]) < np.mean(pts[s < np.percentile(s, 5), 2]):
        axis, s = -axis, -s
    return centre + s.max() * axis, axis, float(sol.x[4])


# --- cylinder clouds --------------------------------------------------------------------------


def arc_cloud(rng: np.random.Generator, n: int = 3000) -> tuple[np.ndarray, np.ndarray, float]:
    """3000 points on a 100-180° arc, 2 % radial noise, 10 % outliers, random pose."""
    radius = rng.uniform(60, 250)
    arc = np.radians(rng.uniform(100, 180))
    phi = arc * (rng.random(n) - 0.5)
    r = radius * (1 + 0.02 * rng.standard_normal(n))
    length = 8 * radius
    pts = np.column_stack([r * np.sin(phi), r * np.cos(phi), length * (rng.random(n) - 0.5)])
    bad = rng.random(n) < 0.10
    pts[bad] = rng.uniform(-2 * radius, 2 * radius, (int(bad.sum()), 3)) * [1, 1, length / (4 * radius)]
    q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    q *= np.sign(np.linalg.det(q))
    return pts @ q.T + rng.uniform(-1000, 1000, 3), q[:, 2], radius


def ransac_fit(pts: np.ndarray, radius: float) -> tuple[np.ndarray, float]:
    import pyransac3d

    _, axis, r, _ = pyransac3d.Cylinder().fit(pts, thresh=0.04 * radius, maxIteration=200)
    return np.asarray(axis, dtype=float).ravel(), float(r)


def _axis_err_deg(a: np.ndarray, b: np.ndarray) -> float:
    a = a / np.linalg.norm(a)
    return float(np.degrees(np.arccos(min(1.0, abs(float(np.dot(a, b)))))))


# --- pytest-benchmark -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def volume() -> oct_.SimulatedScan:
    return random_scene(np.random.default_rng(1), "nominal", seed=1)


def test_extract_tip_ilcrot(benchmark, volume) -> None:
    tip = benchmark(oct_.extract_tip, volume.volume, volume.voxel_um)
    assert errors(tip, volume)[0] < 15


def test_extract_tip_scipy_pipeline(benchmark, volume) -> None:
    benchmark.pedantic(scipy_pipeline, (volume.volume, volume.voxel_um), rounds=3, iterations=1)


def test_one_pass_over_memory_numpy_max(benchmark, volume) -> None:
    benchmark(np.max, volume.volume)


def test_simulate_128x128x256(benchmark) -> None:
    axis = np.array([np.cos(0.4), 0.0, np.sin(0.4)])
    benchmark(oct_.simulate_volume, [512.0, 512.0, 560.0], axis, radius_um=100, shape=(128, 128, 256), seed=3)


def test_simulate_and_extract_128x128x256(benchmark) -> None:
    axis = np.array([np.cos(0.4), 0.0, np.sin(0.4)])

    def run() -> oct_.TipResult:
        s = oct_.simulate_volume([512.0, 512.0, 560.0], axis, radius_um=100, shape=(128, 128, 256), seed=3)
        return oct_.extract_tip(s.volume, s.voxel_um)

    benchmark(run)


def test_fit_cylinder_ilcrot(benchmark) -> None:
    pts, _, _ = arc_cloud(np.random.default_rng(5))
    benchmark(oct_.fit_cylinder, pts)


def test_fit_cylinder_pyransac3d(benchmark) -> None:
    pts, _, radius = arc_cloud(np.random.default_rng(5))
    benchmark.pedantic(ransac_fit, (pts, radius), rounds=3, iterations=1)


# --- tables -----------------------------------------------------------------------------------


def _best_ms(fn: Callable[[], object], repeat: int) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return 1e3 * best


def accuracy(poses: int) -> None:
    print("| condition | poses | tip median µm | tip p95 µm | tip max µm | axis max ° | radius max % | inliers min |")
    print("|---|---|---|---|---|---|---|---|")
    for c, condition in enumerate(["nominal", "tissue 3x brighter", "tool 3x dimmer", "tip near edge"]):
        rng = np.random.default_rng(100 + c)
        errs = []
        for k in range(poses):
            scan = random_scene(rng, condition, seed=1000 * c + k)
            tip = oct_.extract_tip(scan.volume, scan.voxel_um)
            errs.append((*errors(tip, scan), tip.inlier_fraction))
        e = np.array(errs)
        print(
            f"| {condition} | {poses} | {np.median(e[:, 0]):.2f} | {np.percentile(e[:, 0], 95):.2f} | "
            f"{e[:, 0].max():.2f} | {e[:, 1].max():.3f} | {100 * e[:, 2].max():.2f} | {e[:, 3].min():.3f} |"
        )


def cylinder(trials: int) -> None:
    rng = np.random.default_rng(7)
    rows = {"ilcrot.oct.fit_cylinder": [], "pyransac3d.Cylinder (200 it.)": []}
    t_il, t_rs = [], []
    for _ in range(trials):
        pts, axis, radius = arc_cloud(rng)
        t0 = time.perf_counter()
        c = oct_.fit_cylinder(pts)
        t_il.append(time.perf_counter() - t0)
        rows["ilcrot.oct.fit_cylinder"].append((_axis_err_deg(c.axis, axis), abs(c.radius / radius - 1)))
        t0 = time.perf_counter()
        a, r = ransac_fit(pts, radius)
        t_rs.append(time.perf_counter() - t0)
        rows["pyransac3d.Cylinder (200 it.)"].append((_axis_err_deg(a, axis), abs(r / radius - 1)))
    print("| fit | trials | axis p95 ° | axis max ° | radius p95 % | radius max % | ms per fit (median) |")
    print("|---|---|---|---|---|---|---|")
    for (name, e), t in zip(rows.items(), (t_il, t_rs)):
        e = np.array(e)
        print(
            f"| {name} | {trials} | {np.percentile(e[:, 0], 95):.3f} | {e[:, 0].max():.3f} | "
            f"{100 * np.percentile(e[:, 1], 95):.2f} | {100 * e[:, 1].max():.2f} | {1e3 * np.median(t):.2f} |"
        )


def speed(volumes: int) -> None:
    rng = np.random.default_rng(11)
    print("| volume | ilcrot extract_tip ms | SciPy pipeline ms | ratio | one pass (np.max) ms | ilcrot tip err µm | SciPy tip err µm |")
    print("|---|---|---|---|---|---|---|")
    for k in range(volumes):
        scan = random_scene(rng, "nominal", seed=50 + k)
        v = scan.volume
        t_il = _best_ms(lambda: oct_.extract_tip(v, scan.voxel_um), 7)
        t_sp = _best_ms(lambda: scipy_pipeline(v, scan.voxel_um), 2)
        t_pass = _best_ms(lambda: np.max(v), 7)
        e_il = errors(oct_.extract_tip(v, scan.voxel_um), scan)[0]
        tip_sp, _, _ = scipy_pipeline(v, scan.voxel_um)
        e_sp = float(np.linalg.norm(tip_sp - scan.tip_um))
        print(
            f"| 256x256x512 #{k} | {t_il:.1f} | {t_sp:.0f} | {t_sp / t_il:.0f}x | {t_pass:.1f} | {e_il:.2f} | {e_sp:.1f} |"
        )
    axis = np.array([np.cos(0.4), 0.0, np.sin(0.4)])
    small = {"shape": (128, 128, 256), "radius_um": 100, "seed": 3}
    t_sim = _best_ms(lambda: oct_.simulate_volume([512.0, 512.0, 560.0], axis, **small), 7)
    s = oct_.simulate_volume([512.0, 512.0, 560.0], axis, **small)
    t_ex = _best_ms(lambda: oct_.extract_tip(s.volume, s.voxel_um), 7)
    print(f"\n128x128x256 (the ILC's simulated sensor): simulate {t_sim:.1f} ms + extract_tip {t_ex:.1f} ms = {t_sim + t_ex:.1f} ms")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("what", choices=["accuracy", "cylinder", "speed", "all"], default="all", nargs="?")
    parser.add_argument("--poses", type=int, default=25, help="random poses per accuracy condition")
    parser.add_argument("--trials", type=int, default=100, help="clouds for the cylinder table")
    parser.add_argument("--volumes", type=int, default=3, help="volumes for the speed table")
    args = parser.parse_args()
    if args.what in ("accuracy", "all"):
        accuracy(args.poses)
    if args.what in ("cylinder", "all"):
        cylinder(args.trials)
    if args.what in ("speed", "all"):
        speed(args.volumes)


if __name__ == "__main__":
    main()
