"""OCT volumes: needle-tip extraction, cylinder fit, PCA, registration, files, forward model.

The paper's pipeline (*Kinematic Loop Implementation*): the volume is binarized, cleaned,
turned into a point cloud, the shaft's centre line is found by PCA, a cylinder is fitted with
outliers removed, and the farthest point projected onto the centre line is the tip. Here, on
volumes as scanners write them (DC line, saturated rows, mirror images, streaks, fall-off,
motion, 8-bit output), with no crop and no per-dataset setting:

1. **Threshold** (automatic unless given). Most voxels of a tool scan are noise, so the mode
   of the volume's histogram (or the median, if larger: flat-topped noise has no clear mode)
   is the noise floor whatever the gain, and floor minus 5th percentile is the noise's spread
   whatever the scanner (12.9 dB for unaveraged speckle, 1.64 sigma for averaged,
   Gaussian-in-dB noise). A *strong echo* is at least two spreads above the mode (25.8 dB
   for unaveraged noise, which noise exceeds with probability e^-380). Each depth row's
   threshold is raised to stand clear of the row's own level across the field (its median
   plus two of its own spreads): a DC line or saturated rows, the same in every A-scan, are
   never an echo, while a tool crossing them still stands above them.
2. **Candidate echoes**: per A-scan, the runs of strong voxels that also stand clear of the
   A-scan's own quarter level (a saturation streak lifts a whole A-scan), the brightest
   three, each with whether a *shadow* lies beneath (in the next 100 µm at most 25 % of
   voxels one spread above the A-scan's noise: metal is opaque, tissue fades gradually).
   Depths are sub-voxel (parabola vertex in dB, exact for a Gaussian point spread;
   half-level crossing on a plateau such as a solid or saturated object).
3. **The tool's body**: candidates of neighbouring A-scans joined when close in depth. A body
   spanning the whole lateral field is a layer (DC line, tissue), not a tool; a tool is a
   compact, elongated bright body whose shaft leaves the field. Bodies score by size, shadow
   and whether exactly one end leaves the field (a mirror image of a shaft leaves at both).
4. **Point cloud in µm** (x = i dx, y = j dy, z = the body's top surface) before any PCA, as
   voxels are anisotropic; **PCA** gives the shaft's direction.
5. **Robust cylinder fit** on the visible (at most 180°) arc: Gauss-Newton on the geometric
   distance with Tukey reweighting, started from the PCA axis; optional radius prior.
6. **Tip**: along the axis, where the tool's echo falls 6 dB below its level behind the tip
   (half the amplitude of an edge blurred by the beam's point spread; the volume's dB per
   unit is taken from the noise spread, 12.9 dB for unaveraged speckle); without such a drop
   (a pencil beam), the far end of the inliers (the farthest position with at least 3
   inliers within two lateral pixels behind it). Projected onto the centre line. The axis
   points from the shaft (the end cut by the volume's boundary) to the tip; if both ends
   touch the boundary, the deeper end is the tip.
7. **Plausibility**: a tip outside the field, a radius beyond it, an arc under 20° (10° with
   a radius prior), a residual above max(4 dz, R / 4), a radius more than 3 sigma off the
   prior, under half the points inliers, or a body that does not leave the field raise
   :class:`ToolNotFound` with the reason; the quality figures stay on the result.

Depth is optical: ``refractive_index`` converts it back to geometric µm.

Units: µm on the OCT side. Volumes are (nx, ny, nz) arrays indexed (x, y, z), z the depth
(growing away from the objective); voxel (i, j, k) sits at (i*dx, j*dy, k*dz) µm. Any real
dtype is cast to float32; any memory order is read in place when it is a permutation of a
dense buffer (z-contiguous memory, as C-ordered (x, y, z) arrays and Thorlabs data, is the
fast path, one contiguous A-scan at a time).
"""

from __future__ import annotations

from ilcrot import _core
from ilcrot.oct.extract import (
    Cylinder,
    DegenerateFit,
    Rigid,
    TipResult,
    extract_tip,
    fit_cylinder,
    pca,
    register,
    register_oct_to_robot,
)
from ilcrot.oct.files import Scan, VolumeFileError, load_volume, save_oct
from ilcrot.oct.forward import SimulatedScan, simulate_volume

ToolNotFound = _core.ToolNotFound

__all__ = [
    "Cylinder",
    "DegenerateFit",
    "Rigid",
    "Scan",
    "SimulatedScan",
    "TipResult",
    "ToolNotFound",
    "VolumeFileError",
    "extract_tip",
    "fit_cylinder",
    "load_volume",
    "pca",
    "register",
    "register_oct_to_robot",
    "save_oct",
    "simulate_volume",
]
