"""The OCT forward model: volumes of a needle over layered tissue, for the simulation."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ilcrot import _core
from ilcrot._internal import validate


@dataclass(frozen=True)
class SimulatedScan:
    """A rendered volume with the truth it was rendered from."""

    volume: NDArray[np.float32] | NDArray[np.uint8]
    """dB as float32 (0 dB = mean noise intensity), or 8-bit log intensity; shape (nx, ny, nz)."""
    voxel_um: NDArray[np.float64]
    """Voxel size (dx, dy, dz) of the image, µm; dz is optical depth (n times geometric)."""
    tip_um: NDArray[np.float64]
    """True tip (geometric µm): the cannula's centre-line point at its farthest axial extent."""
    axis: NDArray[np.float64]
    """True unit axis, shaft to tip."""
    radius_um: float
    """True radius of the part carrying the tip, µm."""
    refractive_index: float = 1.0
    """Group index of the medium: ``extract_tip(..., refractive_index=...)`` gives geometric µm."""


#: The forward model's scalar keywords that always have a value.
_SCALARS = (
    "radius_um", "bevel_deg", "bevel_roll_deg", "tissue_gain", "tool_gain", "noise_floor_db", "tool_db",
    "tissue_db", "center_nm", "bandwidth_nm", "tool_diffuse_fraction", "tool_lobe_deg", "curvature_radius_um",
    "attenuation_per_mm", "lateral_fwhm_um", "refractive_index", "shaft_radius_um", "zero_delay_um", "dc_db",
    "dc_delay_um", "saturated_um", "mirror_fraction", "streak_db", "falloff_db_per_mm", "jitter_um",
    "lateral_jitter_um", "jitter_correlation", "window_low_db",
)  # fmt: skip


def simulate_volume(
    tip_um: ArrayLike,
    axis: ArrayLike,
    *,
    radius_um: float = 150.0,
    shape: tuple[int, int, int] = (128, 128, 256),
    voxel_um: ArrayLike = (8.0, 8.0, 4.0),
    seed: int = 0,
    bevel_deg: float = 90.0,
    bevel_roll_deg: float = 0.0,
    tissue_gain: float = 1.0,
    tool_gain: float = 1.0,
    tissue_surface_um: float | None = None,
    noise_floor_db: float = 0.0,
    tool_db: float = 50.0,
    tissue_db: float = 28.0,
    center_nm: float = 1060.0,
    bandwidth_nm: float = 100.0,
    tool_diffuse_fraction: float = 0.3,
    tool_lobe_deg: float = 15.0,
    curvature_radius_um: float = 12_000.0,
    attenuation_per_mm: float = 1.5,
    lateral_fwhm_um: float = 0.0,
    axial_fwhm_um: float | None = None,
    refractive_index: float = 1.0,
    retina_index: float | None = None,
    fan_per_mm: tuple[float, float] = (0.0, 0.0),
    shaft_radius_um: float = 0.0,
    free_length_um: float | None = None,
    shaft_db: float | None = None,
    zero_delay_um: float = 0.0,
    full_scale_db: float | None = None,
    dc_db: float = 0.0,
    dc_delay_um: float = 1000.0,
    saturated_um: float = 0.0,
    mirror_fraction: float = 0.0,
    streak_db: float = 0.0,
    falloff_db_per_mm: float = 0.0,
    jitter_um: float = 0.0,
    lateral_jitter_um: float = 0.0,
    jitter_correlation: float = 0.0,
    output: str = "float32",
    window_low_db: float = -10.0,
) -> SimulatedScan:
    """Render an OCT volume of a tool over layered retina, as a real scanner would.

    Per A-scan the beam is cast against the meshed tool (parry); the first surface met gives
    an echo (a specular phasor and a diffuse part, partly developed speckle) with the source's
    axial point spread; beneath the tool only noise returns (the shadow); the retina (bands
    down to the RPE at ~300 µm, choroid, sclera, attenuated) is a field of complex Gaussian
    scatterers. The complex field is convolved with the lateral point spread, so speckle takes
    the grain of both resolutions. Then motion, fall-off, detector noise, streaks, the DC line,
    the detector's full scale and the saturated rows at zero delay; log-compressed to dB, or
    to 8 bits. Same seed, same bits, whatever the number of threads. The defaults are an ideal
    scanner: a pencil beam in air without artefacts.

    Parameters
    ----------
    tip_um : array_like (3,)
        True tip in the scan frame (geometric µm): the centre-line point at the tool's
        farthest axial extent (for a bevel, at the axial position of its sharp point).
    axis : array_like (3,)
        Direction from shaft to tip (normalised here); +z points into the eye.
    radius_um : float
        Radius of the tube that carries the tip (µm).
    shape, voxel_um
        Volume shape (nx, ny, nz) and voxel size (dx, dy, dz) in µm; dz is the image's
        optical depth step (a geometric depth d shows as ``refractive_index * d``).
    seed : int
        Seed of every random draw (>= 0).
    bevel_deg : float
        Angle between the tip face and the axis, in (0, 90]; 90 is a flat, square-cut tip.
    bevel_roll_deg : float
        Where the bevel's sharp point sits about the axis: 0 facing the objective, 180 below.
    tissue_gain, tool_gain : float
        Linear intensity multipliers of the tissue's and the tool's signal.
    tissue_surface_um : float, optional
        Geometric depth of the retinal surface at the scan's lateral centre; default 60 % of
        the depth range.
    noise_floor_db : float
        Mean noise intensity in dB (an overall gain offset of the volume).
    tool_db, tissue_db : float
        Tip tube's echo at normal incidence and RPE intensity, dB above the noise floor.
    center_nm, bandwidth_nm : float
        Source centre wavelength and bandwidth (FWHM), nm: the axial resolution when
        ``axial_fwhm_um`` is not given.
    tool_diffuse_fraction : float
        Share of the tip tube's echo power that is diffuse (partly developed speckle), 0..1.
    tool_lobe_deg : float
        Width (standard deviation) of the tip tube's specular lobe versus incidence, degrees:
        its roughness (the shaft's is 15°).
    curvature_radius_um : float
        Fundus radius of curvature; the surface rises towards the objective off centre.
    attenuation_per_mm : float
        Tissue attenuation coefficient (1/mm); the round trip costs ``exp(-2 mu d)``.
    lateral_fwhm_um : float
        Lateral resolution, FWHM of the intensity point spread (µm); 0: a pencil beam.
    axial_fwhm_um : float, optional
        Axial resolution in air, FWHM (µm); default from ``center_nm`` and ``bandwidth_nm``.
    refractive_index, retina_index : float
        Group index of the medium the tool is in (1.336 for vitreous/BSS) and of the retina
        (1.38; default: ``refractive_index``).
    fan_per_mm : (float, float)
        Beam tilt per mm of lateral offset from the scan centre (rad/mm), x and y galvo.
    shaft_radius_um : float
        Radius of a wider shaft behind the tip tube (µm); 0: a plain needle.
    free_length_um : float, optional
        Length of the tip tube out of the shaft (µm); default: the tube runs through the scan.
    shaft_db : float, optional
        Shaft echo at normal incidence, dB above the noise floor; default ``tool_db``.
    zero_delay_um : float
        Zero delay relative to the scan's first row (optical µm, <= 0).
    full_scale_db : float, optional
        Detector full scale above the mean noise (dB): intensities clip to it; required for
        saturated rows and 8-bit output (the window's top). Default: no clipping.
    dc_db, dc_delay_um : float
        DC / reference line above the mean noise (dB; 0: none) and its delay (optical µm).
    saturated_um : float
        Saturated band at the zero delay (optical µm; 0: none).
    mirror_fraction : float
        Intensity ratio of the complex-conjugate image of what lies above the zero delay.
    streak_db : float
        Level (dB above the mean noise) of the streak along an A-scan whose specular echo
        reaches full scale (0: none).
    falloff_db_per_mm : float
        Sensitivity fall-off with delay (dB per optical mm).
    jitter_um, lateral_jitter_um : float
        Standard deviation of each B-scan's axial (optical µm) and lateral (µm, per axis)
        motion.
    jitter_correlation : float
        Correlation of the motion from one B-scan to the next, in [0, 1).
    output : {"float32", "uint8"}
        dB as float32, or 8-bit log intensity over [``window_low_db``, ``full_scale_db``].
    window_low_db : float
        Bottom of the 8-bit window relative to the mean noise (dB).
    """
    tip = validate.vec3("tip_um", tip_um)
    ax = np.asarray(validate.vec3("axis", axis))
    norm = float(np.linalg.norm(ax))
    if not (1e-12 <= norm < math.inf):
        raise ValueError(f"axis: expected a finite non-zero direction, got {ax.tolist()}")
    ax = ax / norm
    shp = _shape(shape)
    vox = validate.vec3("voxel_um", voxel_um, positive=True)
    if not math.isfinite(math.hypot(*(n * v for n, v in zip(shp, vox)))):
        raise ValueError(f"voxel_um: the scan's extent shape * voxel_um = {shp} * {vox} um overflows")
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or not 0 <= int(seed) < 2**64:
        raise ValueError(f"seed: expected an integer in [0, 2**64), got {seed!r}")
    given = dict(locals())
    p = {k: validate.real(k, given[k], finite=False) for k in _SCALARS}
    if output not in ("float32", "uint8"):
        raise ValueError(f"output: expected 'float32' or 'uint8', got {output!r}")
    optional = {"tissue_surface_um": tissue_surface_um, "axial_fwhm_um": axial_fwhm_um,
                "retina_index": retina_index, "free_length_um": free_length_um,
                "shaft_db": shaft_db, "full_scale_db": full_scale_db}  # fmt: skip
    for k, v in optional.items():
        if v is not None:
            p[k] = validate.real(k, v, finite=False)
    fan = _pair(fan_per_mm, "fan_per_mm")
    _check_model(p, output)
    params = {("medium_index" if k == "refractive_index" else k): v for k, v in p.items()}
    params.setdefault("retina_index", p["refractive_index"])
    params.setdefault("shaft_db", p["tool_db"])
    params["fan_x_per_mm"], params["fan_y_per_mm"] = fan
    volume = _core.oct_simulate_volume(tip, tuple(ax.tolist()), shp, vox, int(seed), params, output == "uint8")
    return SimulatedScan(volume, np.asarray(vox), np.asarray(tip), ax, p["radius_um"], p["refractive_index"])


def _pair(value: Any, name: str) -> tuple[float, float]:
    try:
        items = list(value)
    except TypeError:
        raise TypeError(f"{name}: expected two real numbers (x, y), got {value!r}") from None
    if len(items) != 2:
        raise ValueError(f"{name}: expected two real numbers (x, y), got {value!r}")
    x, y = (validate.real(name, v, finite=False) for v in items)
    if not (math.isfinite(x) and math.isfinite(y) and abs(x) <= 0.1 and abs(y) <= 0.1):
        raise ValueError(f"{name}: expected finite tilts of at most 0.1 rad/mm, got {value!r}")
    return x, y


def _shape(shape: Any) -> tuple[int, int, int]:
    try:
        items = list(shape)
    except TypeError:
        raise TypeError(f"shape: expected three positive ints (nx, ny, nz), got {shape!r}") from None
    if len(items) != 3 or any(isinstance(n, (bool, np.bool_)) or not isinstance(n, (int, np.integer)) for n in items):
        raise TypeError(f"shape: expected three positive ints (nx, ny, nz), got {shape!r}")
    nx, ny, nz = (int(n) for n in items)
    if min(nx, ny, nz) < 1 or nx * ny * nz > 1 << 31:
        raise ValueError(f"shape: expected three positive sizes of at most 2^31 voxels in all, got {shape!r}")
    return nx, ny, nz


def _check_model(p: dict[str, float], output: str) -> None:
    """The forward model's scalars, each checked under its own name."""
    for k in ("radius_um", "tissue_gain", "tool_gain", "center_nm", "bandwidth_nm"):
        if not (math.isfinite(p[k]) and p[k] > 0):
            raise ValueError(f"{k}: expected a positive finite number, got {p[k]!r}")
    finite = ("bevel_roll_deg", "noise_floor_db", "tool_db", "tissue_db", "tissue_surface_um", "shaft_db",
              "dc_delay_um", "window_low_db")  # fmt: skip
    for k in finite:
        if k in p and not math.isfinite(p[k]):
            raise ValueError(f"{k}: expected a finite number, got {p[k]!r}")
    if not 0 <= p["jitter_correlation"] < 1:
        raise ValueError(f"jitter_correlation: expected a correlation in [0, 1), got {p['jitter_correlation']!r}")
    if not 0 < p["tool_lobe_deg"] <= 90:
        raise ValueError(f"tool_lobe_deg: expected a lobe width in (0, 90] degrees, got {p['tool_lobe_deg']!r}")
    if not 0 < p["bevel_deg"] <= 90:
        raise ValueError(f"bevel_deg: expected an angle in (0, 90] degrees, got {p['bevel_deg']!r}")
    for k in ("tool_diffuse_fraction", "mirror_fraction"):
        if not 0 <= p[k] <= 1:
            raise ValueError(f"{k}: expected a share in [0, 1], got {p[k]!r}")
    if not p["curvature_radius_um"] > 0:  # inf: a flat fundus
        raise ValueError(f"curvature_radius_um: expected a positive radius (inf: flat), got {p['curvature_radius_um']!r}")
    nonneg = ("attenuation_per_mm", "lateral_fwhm_um", "shaft_radius_um", "dc_db", "saturated_um", "streak_db",
              "falloff_db_per_mm", "jitter_um", "lateral_jitter_um")  # fmt: skip
    for k in nonneg:
        if not (math.isfinite(p[k]) and p[k] >= 0):
            raise ValueError(f"{k}: expected a finite number >= 0, got {p[k]!r}")
    for k in ("axial_fwhm_um", "free_length_um"):
        if k in p and not (math.isfinite(p[k]) and p[k] > 0):
            raise ValueError(f"{k}: expected a positive finite length, got {p[k]!r}")
    for k in ("refractive_index", "retina_index"):
        if k in p and not (math.isfinite(p[k]) and 1 <= p[k] <= 3):
            raise ValueError(f"{k}: expected a group index in [1, 3], got {p[k]!r}")
    if not (math.isfinite(p["zero_delay_um"]) and p["zero_delay_um"] <= 0):
        raise ValueError(f"zero_delay_um: expected the zero delay at or above the first row (<= 0 um), got {p['zero_delay_um']!r}")
    full = p.get("full_scale_db")
    if full is not None and not (math.isfinite(full) and full > p["window_low_db"]):
        raise ValueError(f"full_scale_db: expected a finite level above window_low_db {p['window_low_db']}, got {full!r}")
    if full is None and (output == "uint8" or p["saturated_um"] > 0):
        raise ValueError("full_scale_db: 8-bit output and saturated rows need the detector's full scale (dB above the noise)")


# --- files ----------------------------------------------------------------------------------
