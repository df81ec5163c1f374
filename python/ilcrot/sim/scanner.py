"""The simulated scanner: an OCT volume of the tool at its true pose, and the tip extracted from it.

:class:`OctScanner` is the imaging half of :class:`ilcrot.sim.SimulatedOct`: given the tool's
true pose in the OCT frame (µm) and the scan field, it renders a volume with the OCT forward
model (:func:`ilcrot.oct.simulate_volume`) and runs the same tip extraction a lab runs on its
own volumes (:func:`ilcrot.oct.extract_tip`). Where the robot stands, how the scan field is
placed and how the tip is registered back to the robot are :class:`SimulatedOct`'s.

Its defaults are the paper's rig: a Telesto II 1060LR with the LSM04BB objective
(:class:`BeamParams`), the MedOne 25/48 G nanocannula (:class:`ToolParams`: a polyimide tip on
a 25 G shaft, cut slightly off square) and the artefacts of a real spectral-domain scanner
(:class:`ArtefactParams`). Every value carries its source; every error source has a name and
a switch (``.without(name)``, ``.only(name)``, ``.ideal()``; :meth:`OctScanner.ideal` is a
pencil beam, a square-cut tip and no artefacts).

**The true tip** is the point of the cannula's centre line at its farthest extent along its
axis (for the bevel, the axial position of its sharp point): the robot's tool tip. The
extraction reports where the visible top of the cannula ends; a bevel whose point is not on
top ends behind the true tip, and as the tool rolls the gap changes: a roll-dependent bias of
up to ``2 r tan(bevel_tilt_deg)`` the ILC cannot see.

Units: µm, OCT frame (z is depth, growing away from the objective). The scan's voxel size is
the scanner's (depth optical, in air); :meth:`OctScanner.field_um` and the tips returned are
geometric (depth divided by the medium's index).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ilcrot._internal.config import param
from ilcrot._internal.validate import instance
from ilcrot.sim.sources import ErrorSources

__all__ = ["ArtefactParams", "BeamParams", "OctScanner", "ToolParams"]

#: Axial resolution of the ideal scanner: the coherence length of 1060 nm / 100 nm (µm).
_IDEAL_AXIAL_FWHM_UM = 4.96


@dataclass(frozen=True)
class BeamParams(ErrorSources):
    """The scanner's beam: point spread, refraction and galvo fan (Telesto II 1060LR, LSM04BB)."""

    lateral_fwhm_um: float = param(
        22.0, doc="lateral resolution: FWHM of the intensity point spread (0: a pencil beam)", unit="µm",
        min=0.0, max=200.0, source="estimate: LSM04BB, f = 54 mm at 1060 nm, NA ~0.03: a 20-25 µm spot",
    )  # fmt: skip
    axial_fwhm_um: float = param(
        8.0, doc="axial resolution in air: FWHM of the intensity point spread", unit="µm", min=1.0, max=50.0,
        source="estimate: 7-10 µm in air for the 1060 nm source; no datasheet at hand",
    )  # fmt: skip
    medium_index: float = param(
        1.336, doc="group index of the vitreous / BSS the tool is in (optical depth = n x geometric)",
        min=1.0, max=2.0, source="Lai et al. 2025, arXiv 2507.13650",
    )  # fmt: skip
    retina_index: float = param(
        1.38, doc="group index of the retina", min=1.0, max=2.0, source="Lai et al. 2025, arXiv 2507.13650",
    )  # fmt: skip
    fan_per_mm: tuple[float, float] = param(
        (0.0017, -0.0017), doc="beam tilt per mm of lateral offset from the scan centre (x, y galvo)",
        unit="rad/mm", min=-0.1, max=0.1,
        source="estimate: galvo mirrors ~5 mm either side of the LSM04BB's back focal plane: 5 mm / (54 mm)^2",
    )  # fmt: skip

    SOURCES: ClassVar[dict[str, tuple[str, ...]]] = {
        "oct_lateral_psf": ("lateral_fwhm_um",),
        "oct_axial_psf": ("axial_fwhm_um",),
        "oct_refraction": ("medium_index", "retina_index"),
        "oct_galvo_fan": ("fan_per_mm",),
    }

    def _off_value(self, field: str) -> Any:
        """Off: the ideal scanner's coherence length (1060 / 100 nm), index 1 (air)."""
        if field == "axial_fwhm_um":
            return _IDEAL_AXIAL_FWHM_UM
        if field in ("medium_index", "retina_index"):
            return 1.0
        return super()._off_value(field)


@dataclass(frozen=True)
class ToolParams(ErrorSources):
    """The paper's tool: a polyimide cannula tip on a 25 G steel shaft (MedOne 25/48 G)."""

    tip_radius_um: float = param(
        50.0, doc="radius of the polyimide cannula (~100 µm OD)", unit="µm", min=5.0, max=500.0,
        source="estimate: tip OD 40-110 µm, no MedOne specification at hand (36-42 G cannulas: Abid 2022, BOE 13:850)",
    )  # fmt: skip
    free_length_um: float = param(
        3000.0, doc="cannula length out of the shaft", unit="µm", min=100.0, max=20_000.0,
        source="estimate: 1-5 mm free length",
    )  # fmt: skip
    shaft_radius_um: float = param(
        255.0, doc="radius of the 25 G shaft (0.51 mm OD)", unit="µm", min=0.0, max=2000.0, source="gauge tables: 25 G",
    )  # fmt: skip
    bevel_tilt_deg: float = param(
        2.0, doc="tilt of the cut tip face from square (a slight bevel; 0: square cut)", unit="deg", min=0.0,
        max=60.0, source="estimate: a blunt-cut polyimide tip square to a few degrees",
    )  # fmt: skip
    bevel_orientation_deg: float = param(
        30.0, doc="where the bevel's point sits about the axis, from the tool frame's x axis", unit="deg",
        source="estimate: arbitrary mounting of the cannula in the tool holder",
    )  # fmt: skip
    tip_db: float = param(
        55.0, doc="polyimide echo at normal incidence above the mean noise", unit="dB", min=0.0, max=120.0,
        source="estimate: polyimide (n ~1.7) in saline reflects 1.4 %, ~15 dB below steel; so a cannula tilted "
        "30 deg stands 25-35 dB above the noise, as tools in intraoperative volumes do",
    )  # fmt: skip
    tip_diffuse_fraction: float = param(
        0.5, doc="share of the polyimide echo that is diffuse (partly developed speckle)", min=0.0, max=1.0,
        source="estimate: a cut polymer surface with volume scattering",
    )  # fmt: skip
    shaft_db: float = param(
        70.0, doc="steel echo at normal incidence above the mean noise", unit="dB", min=0.0, max=120.0,
        source="estimate: 15 dB above polyimide (Fresnel); polished steel saturates an SD-OCT at normal incidence",
    )  # fmt: skip

    SOURCES: ClassVar[dict[str, tuple[str, ...]]] = {"cannula_bevel": ("bevel_tilt_deg",)}


@dataclass(frozen=True)
class ArtefactParams(ErrorSources):
    """What a real spectral-domain scanner adds to every volume (see :mod:`oct_geom::artefacts`)."""

    zero_delay_um: float = param(
        0.0, doc="zero delay relative to the scan's first row (<= 0: at or above it)", unit="µm", max=0.0,
        source="estimate: the reference arm set so the zero delay sits at the top of the scan, for sensitivity",
    )  # fmt: skip
    full_scale_db: float = param(
        55.0, doc="detector full scale above the mean noise (intensities clip to it; the 8-bit window's top)",
        unit="dB", min=10.0, max=120.0, source="estimate: SD-OCT B-scans show 50-60 dB between noise and saturation",
    )  # fmt: skip
    dc_db: float = param(
        30.0, doc="DC / reference line above the mean noise", unit="dB", min=0.0, max=120.0,
        source="estimate: a fixed-pattern line well above the noise, below the tool",
    )  # fmt: skip
    dc_delay_um: float = param(
        520.0, doc="optical delay of the DC line below the zero delay", unit="µm", min=0.0,
        source="estimate: a fixed depth of the system; placed inside the scanned depth so every scan shows it",
    )  # fmt: skip
    saturated_um: float = param(
        15.0, doc="saturated band at the zero delay (optical)", unit="µm", min=0.0, max=1000.0,
        source="estimate: the DC term spans the first 2-3 rows of a spectral-domain image",
    )  # fmt: skip
    mirror_fraction: float = param(
        0.1, doc="intensity of the complex-conjugate image of what lies above the zero delay, relative",
        min=0.0, max=1.0, source="estimate: dispersion mismatch blurs and weakens the conjugate by ~10 dB",
    )  # fmt: skip
    streak_db: float = param(
        20.0, doc="level of the streak along an A-scan whose specular echo reaches full scale", unit="dB",
        min=0.0, max=120.0, source="estimate: saturated line-camera spectra smear over the whole A-scan",
    )  # fmt: skip
    falloff_db_per_mm: float = param(
        1.0, doc="sensitivity fall-off with optical delay", unit="dB/mm", min=0.0, max=20.0,
        source="estimate: ~10 dB over the 9.4 mm range of the Telesto II 1060LR",
    )  # fmt: skip
    jitter_um: float = param(
        3.0, doc="standard deviation of each B-scan's axial motion (optical)", unit="µm", min=0.0, max=100.0,
        source="estimate: an ex-vivo eye in BSS on the table and a robot-held tool vibrate by a few µm; per-scan "
        "noise of 3-5 µm axial, 5-10 µm lateral is what OCT tip localisation shows (Zhou 2018/2023)",
    )  # fmt: skip
    lateral_jitter_um: float = param(
        7.0, doc="standard deviation of each B-scan's lateral motion, per axis", unit="µm", min=0.0, max=100.0,
        source="estimate: the middle of the 5-10 µm lateral per-scan noise of OCT tip localisation (Zhou 2018/2023); "
        "3 µm, as the axial motion, gave 3.5 µm lateral repeatability, below that range",
    )  # fmt: skip
    jitter_correlation: float = param(
        0.9, doc="correlation of the motion from one B-scan to the next", min=0.0, max=0.99,
        source="estimate: vibration and pulsation are slower than a B-scan (~10 ms): correlated over ~10 B-scans",
    )  # fmt: skip
    log8bit: bool = param(True, doc="8-bit log-compressed output (as exported)", source="estimate: 8-bit exports")
    window_low_db: float = param(
        -10.0, doc="bottom of the 8-bit window relative to the mean noise", unit="dB", min=-60.0, max=0.0,
        source="estimate: exports keep the noise texture visible",
    )  # fmt: skip

    SOURCES: ClassVar[dict[str, tuple[str, ...]]] = {
        "oct_dc_line": ("dc_db",),
        "oct_zero_delay": ("saturated_um",),
        "oct_mirror": ("mirror_fraction",),
        "oct_streaks": ("streak_db",),
        "oct_falloff": ("falloff_db_per_mm",),
        "oct_motion": ("jitter_um", "lateral_jitter_um"),
        "oct_8bit": ("log8bit",),
    }


class OctScanner:
    """Forward model and tip extraction for one scan field of ``shape`` voxels.

    Parameters
    ----------
    shape : (int, int, int), default (96, 96, 160)
        Voxels per scan (x, y, z), each >= 16.
    voxel_um : (float, float, float), default (10, 10, 9.2)
        Voxel size (µm) at full resolution, as the scanner states it (depth optical, in air;
        the Telesto II 1060LR samples 9.4 mm over 1024 pixels); :meth:`scan` may be given a
        coarser one (a survey).
    radius_um : float, optional
        Radius of the tool's tip (µm); default ``tool.tip_radius_um``.
    beam, tool, artefacts : BeamParams, ToolParams, ArtefactParams
        The rig's parameters; the defaults are the paper's rig.
    retina_clearance_um : float, default 500
        The retina's surface lies this far (geometric µm) below the true tip: the kinematic
        ILC learns with the tip held clear of the retina (an estimate; the opaque tool shadows
        what lies beneath it, so the value does not move the tip found).
    """

    def __init__(
        self,
        *,
        shape: tuple[int, int, int] = (96, 96, 160),
        voxel_um: ArrayLike = (10.0, 10.0, 9.2),
        radius_um: float | None = None,
        beam: BeamParams | None = None,
        tool: ToolParams | None = None,
        artefacts: ArtefactParams | None = None,
        retina_clearance_um: float = 500.0,
    ) -> None:
        from ilcrot import oct as _oct  # imported lazily so runs with a DirectSensor skip it

        self._oct = _oct
        shp = tuple(int(s) for s in np.asarray(shape).ravel())
        if len(shp) != 3 or min(shp) < 16:
            raise ValueError(f"shape: expected 3 voxel counts >= 16, got {shape!r}")
        self.shape: tuple[int, int, int] = (shp[0], shp[1], shp[2])
        vox = np.asarray(voxel_um, dtype=np.float64)
        if vox.shape != (3,) or not (np.isfinite(vox).all() and (vox > 0).all()):
            raise ValueError(f"voxel_um: expected 3 positive voxel sizes, got {voxel_um!r}")
        self.voxel_um = vox
        self.beam: BeamParams = instance("beam", beam, BeamParams, label="ilcrot.sim.BeamParams", default=BeamParams())
        tl: ToolParams = instance("tool", tool, ToolParams, label="ilcrot.sim.ToolParams", default=ToolParams())
        if radius_um is not None:
            r = float(radius_um)
            if not (math.isfinite(r) and r > 0):
                raise ValueError(f"radius_um: expected a positive radius, got {radius_um!r}")
            tl = dataclasses.replace(tl, tip_radius_um=r)
        self.tool: ToolParams = tl
        self.artefacts: ArtefactParams = instance("artefacts", artefacts, ArtefactParams, label="ilcrot.sim.ArtefactParams", default=ArtefactParams())
        clearance = float(retina_clearance_um)
        if not (math.isfinite(clearance) and clearance >= 0):
            raise ValueError(f"retina_clearance_um: expected a finite depth >= 0, got {retina_clearance_um!r}")
        self.retina_clearance_um = clearance

    @property
    def radius_um(self) -> float:
        """Radius of the tool's tip (µm): what the extraction should find."""
        return float(self.tool.tip_radius_um)

    def _with(self, beam: BeamParams, tool: ToolParams, artefacts: ArtefactParams) -> OctScanner:
        return OctScanner(shape=self.shape, voxel_um=self.voxel_um, beam=beam, tool=tool, artefacts=artefacts,
                          retina_clearance_um=self.retina_clearance_um)

    def ideal(self) -> OctScanner:
        """The same scanner with every error source off: a pencil beam in air, a square-cut
        tip, no artefacts."""
        return self._with(self.beam.ideal(), self.tool.ideal(), self.artefacts.ideal())

    def without(self, *sources: str) -> OctScanner:
        """The same scanner with the named error sources off."""
        return self._with(self.beam.without(*sources), self.tool.without(*sources), self.artefacts.without(*sources))

    def only(self, *sources: str) -> OctScanner:
        """The same scanner with every error source off but the named ones."""
        return self._with(self.beam.only(*sources), self.tool.only(*sources), self.artefacts.only(*sources))

    @staticmethod
    def source_names() -> tuple[str, ...]:
        """The names of the scanner's error sources."""
        return BeamParams.source_names() + ToolParams.source_names() + ArtefactParams.source_names()

    def field_um(self, voxel_um: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        """Geometric extent of the scan field (µm) along x, y, z at ``voxel_um`` (default: full
        resolution); depth is the optical one divided by the medium's index."""
        vox = np.array(self.voxel_um if voxel_um is None else voxel_um, dtype=np.float64)
        vox[2] /= self.beam.medium_index
        return np.asarray(vox * (np.asarray(self.shape) - 1), dtype=np.float64)

    def bevel_roll_deg(self, rotation: NDArray[np.float64]) -> float:
        """Where the bevel's point sits about the tool's axis, seen from the objective (degrees;
        0: on top), for the tool frame ``rotation`` in the OCT frame."""
        rot = np.asarray(rotation, dtype=np.float64)
        a = rot[:, 2] / np.linalg.norm(rot[:, 2])
        phi = math.radians(self.tool.bevel_orientation_deg)
        point = rot @ np.array([math.cos(phi), math.sin(phi), 0.0])
        toward = np.array([0.0, 0.0, -1.0])
        up = toward - a * float(a @ toward)
        if np.linalg.norm(up) < 1e-9:
            up = np.array([1.0, 0.0, 0.0]) - a * a[0]
        up /= np.linalg.norm(up)
        side = np.cross(a, up)
        return math.degrees(math.atan2(float(point @ side), float(point @ up)))

    def render(self, rotation: NDArray[np.float64], tip_um: NDArray[np.float64], origin_um: NDArray[np.float64],
               voxel_um: NDArray[np.float64], seed: int) -> Any:
        """The volume of the tool at its true pose (a :class:`ilcrot.oct.SimulatedScan`; its
        ``tip_um`` in field coordinates, geometric µm). Arguments as :meth:`scan`."""
        axis = np.asarray(rotation, dtype=np.float64)[:, 2]
        b, t, a = self.beam, self.tool, self.artefacts
        tip = np.asarray(tip_um, dtype=np.float64) - origin_um
        return self._oct.simulate_volume(
            tip_um=tip, tissue_surface_um=float(tip[2]) + self.retina_clearance_um,
            axis=axis / np.linalg.norm(axis),
            radius_um=t.tip_radius_um, shape=self.shape, voxel_um=tuple(float(v) for v in voxel_um), seed=seed,
            bevel_deg=90.0 - t.bevel_tilt_deg, bevel_roll_deg=self.bevel_roll_deg(rotation),
            tool_db=t.tip_db, tool_diffuse_fraction=t.tip_diffuse_fraction, shaft_db=t.shaft_db,
            shaft_radius_um=t.shaft_radius_um, free_length_um=t.free_length_um,
            lateral_fwhm_um=b.lateral_fwhm_um, axial_fwhm_um=b.axial_fwhm_um, refractive_index=b.medium_index,
            retina_index=b.retina_index, fan_per_mm=b.fan_per_mm,
            zero_delay_um=a.zero_delay_um, full_scale_db=a.full_scale_db, dc_db=a.dc_db,
            dc_delay_um=a.dc_delay_um, saturated_um=a.saturated_um, mirror_fraction=a.mirror_fraction,
            streak_db=a.streak_db, falloff_db_per_mm=a.falloff_db_per_mm, jitter_um=a.jitter_um,
            lateral_jitter_um=a.lateral_jitter_um, jitter_correlation=a.jitter_correlation,
            output="uint8" if a.log8bit else "float32", window_low_db=a.window_low_db,
        )  # fmt: skip

    def extract(self, volume: Any, voxel_um: NDArray[np.float64]) -> Any:
        """The tip of the tool in one of this scanner's volumes (field coordinates, geometric µm).

        The cannula's catalogue radius is held in the cylinder fit: a 22 µm spot does not
        resolve a 50 µm radius (the blur flattens the visible arc, and a free fit comes out
        40-80 % too large), so the tip is placed that radius beneath the visible surface.
        """
        return self._oct.extract_tip(
            volume, voxel_um, radius_prior_um=(self.radius_um, 0.0), refractive_index=self.beam.medium_index
        )

    def scan(self, rotation: NDArray[np.float64], tip_um: NDArray[np.float64], origin_um: NDArray[np.float64],
             voxel_um: NDArray[np.float64], seed: int) -> Any:
        """Render the tool and extract its tip.

        Parameters
        ----------
        rotation : (3, 3) array
            The tool frame in the OCT frame; its third column is the needle axis (shaft to
            tip); the bevel's orientation follows its first two.
        tip_um : (3,) array
            The true tip in the OCT frame (geometric µm).
        origin_um : (3,) array
            The scan field's first voxel in the OCT frame (geometric µm).
        voxel_um : (3,) array
            Voxel size of this scan as the scanner states it (µm; depth optical).
        seed : int
            Seeds the scan's speckle, noise and motion.

        Returns
        -------
        TipResult
            In field coordinates (geometric µm from ``origin_um``).

        Raises
        ------
        ilcrot.oct.ToolNotFound
            The extraction found no tool in the volume, or refused what it found.
        """
        sim = self.render(rotation, tip_um, origin_um, voxel_um, seed)
        return self.extract(sim.volume, sim.voxel_um)

    def tip_error_um(self, rotation: NDArray[np.float64], tip_um: NDArray[np.float64], seed: int) -> NDArray[np.float64]:
        """Extracted minus true tip (geometric µm) of one scan of a field centred on the true
        tip: what this scanner's imaging alone adds to a measurement. Raises
        :class:`ilcrot.oct.ToolNotFound` as :meth:`scan` does."""
        tip = np.asarray(tip_um, dtype=np.float64)
        origin = tip - 0.5 * self.field_um()
        found = self.scan(rotation, tip, origin, self.voxel_um, seed)
        return np.asarray(found.tip_um, dtype=np.float64) + origin - tip

    def __repr__(self) -> str:
        return (
            f"OctScanner(shape={self.shape}, voxel_um={self.voxel_um.tolist()}, tip_radius_um={self.radius_um}, "
            f"lateral_fwhm_um={self.beam.lateral_fwhm_um}, artefacts={'8-bit' if self.artefacts.log8bit else 'float'})"
        )
