"""Tip extraction, cylinder fit, PCA and registration: thin checked wrappers of ``oct_geom``
(see :mod:`ilcrot.oct` for the pipeline)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ilcrot import _core
from ilcrot._internal import validate
from ilcrot.oct.checks import _F32_MAX, _volume

TipResult = _core.TipResult
DegenerateFit = _core.DegenerateFit
Cylinder = _core.Cylinder
Rigid = _core.Rigid


def extract_tip(
    volume: ArrayLike,
    voxel_um: ArrayLike,
    threshold: float | None = None,
    *,
    radius_prior_um: tuple[float, float] | None = None,
    refractive_index: float = 1.0,
) -> TipResult:
    """Find the needle tip in an OCT volume, as the scanner wrote it.

    No crop and no per-dataset setting: rows that carry a pattern across the whole field (the
    DC/reference line, saturated rows at zero delay) and A-scans lifted by a saturation streak
    are told apart from the tool, and the tool is the compact, elongated bright body whose
    shaft leaves the field (see :mod:`ilcrot.oct`). The result checks itself: a tip outside
    the field, a radius beyond it, a thin arc, a large residual, a radius off the prior, few
    inliers or a body that does not leave the field raise :class:`ToolNotFound` with the
    reason.

    Parameters
    ----------
    volume : array_like, shape (nx, ny, nz)
        Log intensities (dB, or 8/16-bit log-compressed; any monotone scale works), indexed
        (x, y, z), z the depth. float32, uint8 and uint16 are read as they are; other real
        dtypes are cast to float32. ``-inf`` samples mean "no signal".
    voxel_um : array_like, shape (3,)
        Voxel size (dx, dy, dz) in µm, dz as the scanner states it (optical, in air).
    threshold : float, optional
        Strong-echo level in the volume's units; by default two noise spreads above the noise
        floor's mode (see the module documentation).
    radius_prior_um : (mean, sigma), optional
        The tool's known radius and its uncertainty (µm): a prior of the cylinder fit, for
        scans that see only a narrow arc (sigma 0 holds the radius at the mean); a fit more
        than 3 sigma from it is refused, and the tip is placed ``mean`` beneath the visible
        surface. (A real beam's blur flattens the
        visible arc: a free radius comes out too large, by ~10-30 % for a 100 µm radius seen
        with a 22 µm spot, and the centre line too deep by as much.)
    refractive_index : float, default 1.0
        Group index of the medium the tool is in (1.336 for vitreous or BSS): depths are
        divided by it, so the tip and radius come back in geometric µm.

    Returns
    -------
    TipResult
        ``tip_um`` (3,), ``axis`` (3,) unit from shaft to tip, ``radius_um``, ``n_points``,
        ``residual_um`` and quality figures (``inlier_fraction``, ``threshold``,
        ``noise_floor``, ``noise_spread``, ``arc_deg``, ``length_um``, ``n_components``,
        ``component_fraction``, ``shaft_at_boundary``, ``shadow_fraction``) so a caller can
        gate harder.

    Raises
    ------
    ToolNotFound
        No tool-like body is visible, or what was found is implausible (a ``ValueError``).
    ValueError
        NaN or +inf samples, an empty or non-3-D volume, a bad voxel size or index.
    """
    vol = _volume(volume)
    vox = validate.vec3("voxel_um", voxel_um, positive=True)
    n = validate.real("refractive_index", refractive_index, finite=False)
    if not (math.isfinite(n) and 1.0 <= n <= 3.0):
        raise ValueError(f"refractive_index: expected a group index in [1, 3], got {refractive_index!r}")
    thr = None
    if threshold is not None:
        thr = validate.real("threshold", threshold, finite=False)
        if not (math.isfinite(thr) and abs(thr) <= _F32_MAX):
            raise ValueError(f"threshold: expected a finite level within float32's range, got {threshold!r}")
    geometric = (vox[0], vox[1], vox[2] / n)
    return _core.oct_extract_tip(vol, geometric, thr, validate.prior("radius_prior_um", radius_prior_um))


def fit_cylinder(
    points: ArrayLike,
    *,
    radius_prior: tuple[float, float] | None = None,
    axis_hint: ArrayLike | None = None,
) -> Cylinder:
    """Robust least-squares cylinder through points, built for partial arcs.

    Minimises the geometric distance ``|(p - c) x a| - R`` by Gauss-Newton with Tukey's
    biweight (MAD scale), started from each principal axis with a least-median circle.
    Degenerate points are refused with :class:`DegenerateFit` (a ``ValueError``) rather than
    fitted: collinear or coincident points, points a plane fits about as well as the cylinder
    (unless ``radius_prior`` pins the radius), or an arc so flat that the radius exceeds 20
    times the points' extent across the axis.

    Parameters
    ----------
    points : array_like, shape (N, 3)
        At least 6 points, any consistent unit (µm in practice).
    radius_prior : (mean, sigma), optional
        Prior on the radius, in the points' unit; sigma 0 holds the radius at the mean.
    axis_hint : array_like, shape (3,), optional
        An approximate axis to start from as well.

    Returns
    -------
    Cylinder
        ``point`` (on the axis, nearest the inliers' centroid), ``axis`` (unit, largest
        component positive), ``radius``, ``rms`` (inliers' RMS residual), ``scale``,
        ``arc_deg`` and ``inliers``: a boolean mask of shape (N,), True within 3 robust
        scales of the surface.
    """
    pts = validate.points("points", points)
    if pts.shape[0] < 6:
        raise ValueError(f"points: expected at least 6 points of shape (N, 3), got {pts.shape}")
    hint = None if axis_hint is None else validate.vec3("axis_hint", axis_hint)
    return _core.oct_fit_cylinder(pts, validate.prior("radius_prior", radius_prior), hint)


def pca(points: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Principal component analysis of a point cloud.

    Returns ``(mean (3,), axes (3, 3), variances (3,))``: the rows of ``axes`` are unit
    principal directions by falling variance, a right-handed frame (the first two have their
    largest-magnitude component positive, the third is their cross product), and
    ``cov = axes.T @ diag(variances) @ axes`` with the unbiased covariance (as ``np.cov``).
    """
    pts = validate.points("points", points)
    if pts.shape[0] < 2:
        raise ValueError(f"points: expected at least 2 points of shape (N, 3), got {pts.shape}")
    mean, axes, variances = _core.oct_pca(pts)
    if not (np.isfinite(axes).all() and np.isfinite(variances).all()):  # pragma: no cover - |x| <= 1e150
        raise ValueError(f"points: the covariance of these {pts.shape[0]} points overflows float64")
    return mean, axes, variances


def register(src: ArrayLike, dst: ArrayLike) -> Rigid:
    """Rigid registration of corresponding points: ``dst ~ src @ R.T + t``.

    Kabsch / Umeyama with the reflection guard: ``rotation`` is always proper (det +1), even
    for mirrored data (which then shows as a large ``rms``). Needs at least 3 non-collinear
    point pairs.
    """
    s, d = validate.points("src", src), validate.points("dst", dst)
    if s.shape != d.shape:
        raise ValueError(f"dst: expected the shape of src {s.shape}, got {d.shape}")
    return _core.oct_register(s, d)


def register_oct_to_robot(points_um: ArrayLike, points_mm: ArrayLike) -> Rigid:
    """The OCT-to-robot registration, the one place where µm meets mm.

    From tip positions measured by the OCT (``points_um``, µm, scan frame) and the same tips
    in the robot frame (``points_mm``, mm), returns the transform with
    ``p_mm ~ 1e-3 * p_um @ R.T + t_mm``; ``.apply(points_um)`` maps OCT points to robot mm,
    ``.rms`` is in mm and ``.scale`` is 1e-3.
    """
    s, d = validate.points("points_um", points_um), validate.points("points_mm", points_mm)
    if s.shape != d.shape:
        raise ValueError(f"points_mm: expected the shape of points_um {s.shape}, got {d.shape}")
    return _core.oct_register_oct_to_robot(s, d)


# --- forward model --------------------------------------------------------------------------
