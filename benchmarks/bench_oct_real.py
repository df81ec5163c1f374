"""OCT on real scanners: the simulated rig's scan, volumes with artefacts, the untuned scanner.

Two ways to run it:

- ``python -m pytest benchmarks/bench_oct_real.py --benchmark-only``: pytest-benchmark timings of
  one scan of the rig (96x96x160, real beam, every artefact, 8-bit) rendered and extracted,
  beside the same scan written with NumPy and SciPy (``scipy.ndimage.gaussian_filter`` for the
  beam, the SciPy pipeline of bench_oct.py for the tip); and of ``extract_tip`` on a
  256x256x512 8-bit artefact volume beside that pipeline.
- ``python benchmarks/bench_oct_real.py [rig|artefacts|speed|all]``: the tables of BENCHMARKS.md
  (the rig's repeatability and bevel bias; accuracy on the untuned swept-source scanner and
  on artefact volumes; speed).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage

import ilcrot
import ilcrot.oct as oct_
from ilcrot.sim import OctScanner, SimulatedOct
from ilcrot.sim.sensors import default_oct_from_robot

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from _oct_scenes import BASE_TIP_UM, consistency, hexapod_offsets, swept_source_scan  # noqa: E402
from bench_oct import _best_ms, scipy_pipeline  # noqa: E402

TRUTH = ilcrot.Robot.iriss(ilcrot.IrissErrors.default())
NOMINAL = ilcrot.Robot.iriss()
HOME = np.array(ilcrot.IRISS_HOME)
T_OCT = default_oct_from_robot()
#: Every artefact of the rig on a 256 x 256 x 512 volume of 8 x 8 x 4 µm voxels.
BIG = dict(
    radius_um=120.0, shape=(256, 256, 512), voxel_um=(8.0, 8.0, 4.0), lateral_fwhm_um=22.0, axial_fwhm_um=8.0,
    refractive_index=1.336, tool_db=55.0, full_scale_db=55.0, dc_db=30.0, dc_delay_um=1100.0, saturated_um=15.0,
    mirror_fraction=0.1, streak_db=20.0, falloff_db_per_mm=1.0, jitter_um=3.0, lateral_jitter_um=3.0,
    jitter_correlation=0.9, output="uint8",
)  # fmt: skip


def pose(roll_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """The true tool frame and tip (µm) in the OCT frame at home, rolled by ``roll_deg``."""
    q = HOME.copy()
    q[3] = np.radians(roll_deg)
    p = np.asarray(TRUTH.pose(q))
    return T_OCT[:3, :3] @ p[:3, :3], T_OCT[:3, :3] @ (p[:3, 3] * 1000.0) + T_OCT[:3, 3]


# --- the reference a user would otherwise write: the same scan in NumPy and SciPy ---------------


def numpy_scan(seed: int, shape: tuple[int, int, int] = (96, 96, 160), voxel: tuple[float, float, float] = (10.0, 10.0, 9.2)) -> np.ndarray:
    """A cylinder's echo and layered tissue as a complex field, the beam by
    ``scipy.ndimage.gaussian_filter``, noise, log, 8 bits: the rig's scan written plainly."""
    rng = np.random.default_rng(seed)
    nx, ny, nz = shape
    x = np.arange(nx)[:, None] * voxel[0]
    y = np.arange(ny)[None, :] * voxel[1]
    z = np.arange(nz) * voxel[2]
    e = np.radians(32.0)
    tip, r = np.array([475.0, 475.0, 733.0]), 50.0
    # top surface of a cylinder along (-cos e, 0, sin e) through the tip, behind the tip only
    depth_top = tip[2] + (x - tip[0]) * -np.tan(e) - r / np.cos(e) * np.sqrt(np.clip(1 - ((y - tip[1]) / r) ** 2, 0, 1))
    hit = (np.abs(y - tip[1]) < r) & (x >= tip[0] - r * np.sin(e))
    sigma = 8.0 / 2.3548
    field = np.zeros(shape, np.complex64)
    field += np.where(hit[..., None], 10 ** (55 / 20) * np.exp(-0.25 * ((z - depth_top[..., None]) / sigma) ** 2), 0)
    tissue = z > 1100.0
    field[..., tissue] += (rng.standard_normal((nx, ny, tissue.sum())) + 1j * rng.standard_normal((nx, ny, tissue.sum()))) * 10
    s_lat = np.sqrt(2) * 22.0 / 2.3548 / voxel[0]
    field = ndimage.gaussian_filter(field.real, (s_lat, s_lat, 0)) + 1j * ndimage.gaussian_filter(field.imag, (s_lat, s_lat, 0))
    field += (rng.standard_normal(shape) + 1j * rng.standard_normal(shape)) / np.sqrt(2)
    db = 10 * np.log10(np.abs(field) ** 2 + 1e-30)
    return np.clip((db + 10) / 65 * 255, 0, 255).astype(np.uint8)


# --- pytest-benchmark -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def rig() -> tuple[OctScanner, np.ndarray, np.ndarray, np.ndarray]:
    sc = OctScanner()
    rot, tip = pose(0.0)
    return sc, rot, tip, tip - 0.5 * sc.field_um()


def test_scan_96x96x160_paper_rig_ilcrot(benchmark, rig) -> None:
    sc, rot, tip, origin = rig
    found = benchmark(sc.scan, rot, tip, origin, sc.voxel_um, 1)
    assert np.abs(found.tip_um + origin - tip).max() < 20.0


def test_scan_96x96x160_numpy_scipy(benchmark) -> None:
    def run() -> object:
        return scipy_pipeline(numpy_scan(1), np.array([10.0, 10.0, 9.2]))

    benchmark.pedantic(run, rounds=3, iterations=1)


@pytest.fixture(scope="module")
def big() -> oct_.SimulatedScan:
    e = np.radians(25.0)
    return oct_.simulate_volume([1000.0, 1000.0, 800.0], [np.cos(e) * 0.8, np.cos(e) * 0.6, np.sin(e)], seed=2, **BIG)


def test_extract_tip_256x256x512_artefacts_8bit_ilcrot(benchmark, big) -> None:
    found = benchmark(oct_.extract_tip, big.volume, big.voxel_um, refractive_index=1.336)
    assert np.linalg.norm(found.tip_um - big.tip_um) < 40.0


def test_extract_tip_256x256x512_artefacts_8bit_scipy(benchmark, big) -> None:
    # one round: the SciPy pipeline takes minutes here (the DC plane is its largest component)
    benchmark.pedantic(scipy_pipeline, (big.volume.astype(np.float32), big.voxel_um), rounds=1, iterations=1)


# --- tables -----------------------------------------------------------------------------------


def rig_figures(scans: int, seeds: int) -> None:
    print("| scanner | seed | repeatability std x, y, z µm (30 scans at home) | worst axis µm |")
    print("|---|---|---|---|")
    for name, sc in (("paper (default)", OctScanner()), ("ideal", OctScanner().ideal())):
        for seed in range(seeds):
            sensor = SimulatedOct(TRUTH, NOMINAL, seed=seed, scanner=sc)
            std = (np.array([sensor.measure(HOME) for _ in range(scans)]) * 1000.0).std(axis=0, ddof=1)
            print(f"| {name} | {seed} | {std[0]:.2f}, {std[1]:.2f}, {std[2]:.2f} | {std.max():.2f} |")
    on = OctScanner()
    off = on.without("cannula_bevel")
    print("\n| roll deg | bevel point deg (0: facing the objective) | bevel's shift of the tip found, along the axis µm |")
    print("|---|---|---|")
    shifts = []
    for roll in range(0, 201, 25):
        rot, tip = pose(roll)
        d = np.mean([(on.tip_error_um(rot, tip, s) - off.tip_error_um(rot, tip, s)) @ rot[:, 2] for s in range(4)])
        shifts.append(d)
        print(f"| {roll} | {on.bevel_roll_deg(rot):.0f} | {d:.2f} |")
    print(f"\nbevel's roll-dependent bias: {np.ptp(shifts):.2f} µm peak to peak over 0-200 deg of roll")


def artefacts(volumes: int) -> None:
    offsets = hexapod_offsets(volumes)
    found, t = [], []
    for k, off in enumerate(offsets):
        scan = swept_source_scan(off, seed=k)
        t0 = time.perf_counter()
        try:
            found.append(oct_.extract_tip(scan.volume, scan.voxel_um).tip_um)
        except oct_.ToolNotFound:
            found.append(np.full(3, np.nan))
        t.append(time.perf_counter() - t0)
    share, rms = consistency(np.array(found), BASE_TIP_UM + offsets)
    print("| volumes | consistent with the hexapod | inlier RMS x, y, z µm | refused | ms per volume (median) |")
    print("|---|---|---|---|---|")
    refused = int(np.isnan(np.array(found)).any(axis=1).sum())
    print(f"| {volumes} | {100 * share:.1f} % | {rms[0]:.1f}, {rms[1]:.1f}, {rms[2]:.1f} | {refused} | {1e3 * np.median(t):.1f} |")


def speed(repeat: int, scipy_big: bool) -> None:
    sc = OctScanner()
    rot, tip = pose(0.0)
    origin = tip - 0.5 * sc.field_um()
    t_il = _best_ms(lambda: sc.scan(rot, tip, origin, sc.voxel_um, 1), repeat)
    t_ref = _best_ms(lambda: scipy_pipeline(numpy_scan(1), np.array([10.0, 10.0, 9.2])), 2)
    sim = sc.render(rot, tip, origin, sc.voxel_um, 1)
    t_ex = _best_ms(lambda: sc.extract(sim.volume, sim.voxel_um), repeat)
    print("| what | ilcrot ms | NumPy/SciPy ms | ratio |")
    print("|---|---|---|---|")
    print(f"| scan 96x96x160, paper rig: render + extract | {t_il:.1f} (extract {t_ex:.1f}) | {t_ref:.0f} | {t_ref / t_il:.0f}x |")
    e = np.radians(25.0)
    big = oct_.simulate_volume([1000.0, 1000.0, 800.0], [np.cos(e) * 0.8, np.cos(e) * 0.6, np.sin(e)], seed=2, **BIG)
    t_big = _best_ms(lambda: oct_.extract_tip(big.volume, big.voxel_um, refractive_index=1.336), repeat)
    err = np.linalg.norm(oct_.extract_tip(big.volume, big.voxel_um, refractive_index=1.336).tip_um - big.tip_um)
    if not scipy_big:  # the SciPy pipeline takes minutes here: the DC plane is its largest component
        print(f"| extract_tip 256x256x512 8-bit, every artefact | {t_big:.1f} (tip err {err:.1f} µm) | (--scipy) | |")
        return
    t0 = time.perf_counter()
    sp_tip, _, _ = scipy_pipeline(big.volume.astype(np.float32), big.voxel_um)
    t_sp = 1e3 * (time.perf_counter() - t0)
    print(f"| extract_tip 256x256x512 8-bit, every artefact | {t_big:.1f} (tip err {err:.1f} µm) | {t_sp:.0f} "
          f"(tip err {np.linalg.norm(sp_tip - big.tip_um):.0f} µm) | {t_sp / t_big:.0f}x |")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("what", choices=["rig", "artefacts", "speed", "all"], default="all", nargs="?")
    parser.add_argument("--scans", type=int, default=30, help="scans at one pose for the repeatability")
    parser.add_argument("--seeds", type=int, default=3, help="sensor seeds for the repeatability")
    parser.add_argument("--volumes", type=int, default=120, help="swept-source volumes")
    parser.add_argument("--repeat", type=int, default=7, help="timings to take the best of")
    parser.add_argument("--scipy", action="store_true", help="time the SciPy pipeline on the 256x256x512 artefact volume too (minutes)")
    args = parser.parse_args()
    if args.what in ("rig", "all"):
        rig_figures(args.scans, args.seeds)
    if args.what in ("artefacts", "all"):
        artefacts(args.volumes)
    if args.what in ("speed", "all"):
        speed(args.repeat, args.scipy)


if __name__ == "__main__":
    main()
