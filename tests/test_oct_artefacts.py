"""Tip extraction on volumes as scanners write them: artefacts one by one, a scanner the
extraction is not tuned to, integer and -inf input, and results refused rather than returned."""

from __future__ import annotations

import numpy as np
import pytest
from _oct_scenes import BASE_TIP_UM, consistency, hexapod_offsets, swept_source_scan

import ilcrot.oct as oct_

SHAPE = (96, 96, 160)
VOX = (10.0, 10.0, 9.2)
TIP = np.array([470.0, 480.0, 500.0])
AXIS = np.array([-np.cos(np.radians(30)), 0.1, np.sin(np.radians(30))])
#: A real beam and the paper's cannula, no artefacts: the base the artefacts are added to.
BEAM = dict(
    radius_um=50.0, lateral_fwhm_um=22.0, axial_fwhm_um=8.0, refractive_index=1.336, retina_index=1.38,
    tool_db=55.0, tool_diffuse_fraction=0.5, tissue_surface_um=750.0, full_scale_db=55.0,
)  # fmt: skip
#: Each artefact where it meets the tool: the DC line crosses the cannula, the shaft of the
#: mirror case rises above the zero delay, the streak case's tool lies flatter and brighter so
#: its ridge saturates the detector.
ARTEFACTS = {
    "dc line": dict(dc_db=30.0, dc_delay_um=470.0),
    "saturated zero delay": dict(saturated_um=20.0),
    "mirror": dict(mirror_fraction=0.5, zero_delay_um=-5.0, axis=(-np.cos(np.radians(45)), 0.1, np.sin(np.radians(45)))),
    "streaks": dict(streak_db=20.0, tool_db=75.0, axis=(-np.cos(np.radians(12)), 0.1, np.sin(np.radians(12)))),
    "fall-off": dict(falloff_db_per_mm=3.0),
    "motion": dict(jitter_um=3.0, lateral_jitter_um=3.0, jitter_correlation=0.9),
    "8-bit": dict(output="uint8"),
}


def _tip_error(seed: int, axis: object = AXIS, **kw: object) -> np.ndarray:
    scan = oct_.simulate_volume(TIP, axis, shape=SHAPE, voxel_um=VOX, seed=seed, **{**BEAM, **kw})  # type: ignore[arg-type]
    found = oct_.extract_tip(scan.volume, scan.voxel_um, radius_prior_um=(50.0, 0.0), refractive_index=1.336)
    return np.asarray(found.tip_um - scan.tip_um)


@pytest.mark.parametrize("artefact", sorted(ARTEFACTS))
def test_each_artefact_alone_leaves_the_tip_in_place(artefact: str) -> None:
    kw = dict(ARTEFACTS[artefact])
    axis = kw.pop("axis", AXIS)
    bright = {k: kw.pop(k) for k in ("tool_db",) if k in kw}
    base = np.array([_tip_error(s, axis, **bright) for s in range(3)])
    with_it = np.array([_tip_error(s, axis, **bright, **kw) for s in range(3)])
    # achieved: within 12.6 µm of the truth and 2.7 µm of the artefact-free tip; a tool
    # saturating the detector (the streak case) is found 20-31 µm beyond its tip: its edge
    # fades from the clipped level, not its own, and the streak leaves that in place.
    limit = 40.0 if bright else 20.0
    assert np.abs(with_it).max() < limit, with_it
    assert np.abs(with_it.mean(0) - base.mean(0)).max() < (20.0 if bright else 8.0), (with_it, base)


def test_every_artefact_at_once_still_gives_the_tip() -> None:
    everything = {k: v for d in ARTEFACTS.values() for k, v in d.items() if k not in ("axis", "tool_db")}
    errs = np.array([_tip_error(s, **everything) for s in range(4)])
    assert np.abs(errs).max() < 20.0, errs  # achieved: 10.3 µm


def test_tips_from_an_untuned_swept_source_scanner_follow_the_hexapod() -> None:
    # 64 x 64 x 512 8-bit volumes, 47 µm lateral voxels, a 30 G needle in air, every artefact
    # on with its own settings: the tips must follow the known hexapod steps.
    offsets = hexapod_offsets(45)
    found = []
    for k, off in enumerate(offsets):
        scan = swept_source_scan(off, seed=k)
        try:
            found.append(oct_.extract_tip(scan.volume, scan.voxel_um).tip_um)
        except oct_.ToolNotFound:
            found.append(np.full(3, np.nan))
    share, rms = consistency(np.array(found), BASE_TIP_UM + offsets)
    # achieved: 100 % of the volumes, inliers within [4.9, 3.3, 3.1] µm RMS per axis
    assert share >= 0.95 and (rms <= 25.0).all(), (share, rms)


def test_a_line_across_the_field_is_not_a_tool() -> None:
    # The garbage the issue reported: a DC line and saturated rows, no tool in view. It must be
    # refused with the reason, not fitted as a plane.
    scan = oct_.simulate_volume([-9e3, -9e3, 300.0], AXIS, shape=SHAPE, voxel_um=VOX, seed=2,
                                **{**BEAM, **ARTEFACTS["dc line"], **ARTEFACTS["saturated zero delay"]})  # fmt: skip
    with pytest.raises(oct_.ToolNotFound, match="span the whole field|spanning the field|no A-scan"):
        oct_.extract_tip(scan.volume, scan.voxel_um)


def test_integer_volumes_and_minus_infinity_are_valid_input() -> None:
    scan = oct_.simulate_volume(TIP, AXIS, shape=SHAPE, voxel_um=VOX, seed=3, **{**BEAM, "output": "uint8"})
    assert scan.volume.dtype == np.uint8
    known = (50.0, 0.0)
    ref = oct_.extract_tip(scan.volume, scan.voxel_um, radius_prior_um=known).tip_um
    as16 = oct_.extract_tip(scan.volume.astype(np.uint16) * 257, scan.voxel_um, radius_prior_um=known).tip_um
    np.testing.assert_allclose(as16, ref, atol=1.0)  # the same volume on another scale
    db = oct_.simulate_volume(TIP, AXIS, shape=SHAPE, voxel_um=VOX, seed=3, **BEAM).volume
    with_inf = np.where(db < -15.0, -np.inf, db).astype(np.float32)  # 3 % of the noise: the log of zero
    plain = oct_.extract_tip(db, VOX, radius_prior_um=known).tip_um
    # achieved: within 5.2 µm (the tip's end may move by one lattice step along the axis)
    np.testing.assert_allclose(oct_.extract_tip(with_inf, VOX, radius_prior_um=known).tip_um, plain, atol=12.0)
    with pytest.raises(ValueError, match="NaN"):
        oct_.extract_tip(np.where(db > 40, np.nan, db), VOX)


def test_the_index_converts_optical_depth_back_to_geometric() -> None:
    scan = oct_.simulate_volume(TIP, AXIS, shape=SHAPE, voxel_um=VOX, seed=4, **BEAM)
    assert scan.refractive_index == 1.336
    geometric = oct_.extract_tip(scan.volume, scan.voxel_um, radius_prior_um=(50.0, 0.0), refractive_index=1.336)
    optical = oct_.extract_tip(scan.volume, scan.voxel_um, radius_prior_um=(50.0, 0.0))
    assert abs(geometric.tip_um[2] - TIP[2]) < 10.0  # achieved: 2 µm
    assert abs(optical.tip_um[2] - 1.336 * TIP[2]) < 30.0  # depth as the scanner states it; achieved 18 µm


def test_the_tip_found_never_lies_outside_the_field() -> None:
    rng = np.random.default_rng(5)
    field = np.array([(n - 1) * v for n, v in zip(SHAPE, (10.0, 10.0, 9.2 / 1.336))])
    for k in range(12):
        # tips inside, near and outside the field, pointing anywhere downwards
        tip = rng.uniform([-300, -300, 100], [1250, 1250, 900])
        e, a = np.radians(rng.uniform(10, 45)), rng.uniform(0, 2 * np.pi)
        axis = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
        skip = ("tool_db", "axis")
        everything = {k2: v for d in ARTEFACTS.values() for k2, v in d.items() if k2 not in skip}
        scan = oct_.simulate_volume(tip, axis, shape=SHAPE, voxel_um=VOX, seed=k, **{**BEAM, **everything})
        try:
            found = oct_.extract_tip(scan.volume, scan.voxel_um, refractive_index=1.336)
        except oct_.ToolNotFound:
            continue
        assert ((found.tip_um >= 0) & (found.tip_um <= field + 1e-6)).all(), (tip, found)
        assert 0 < found.radius_um <= 0.5 * field.max()


def test_degenerate_points_raise_degenerate_fit() -> None:
    line = np.outer(np.arange(50.0), [1.0, 2.0, 3.0]) + 1e-9 * np.sin(np.arange(50.0))[:, None]
    plane = np.column_stack([np.repeat(np.arange(20.0), 20) * 10, np.tile(np.arange(20.0), 20) * 10, np.full(400, 5.0)])
    noisy_plane = plane + np.random.default_rng(6).normal(0, 1.0, plane.shape) * [0, 0, 1]
    for pts in (line, plane, noisy_plane):
        with pytest.raises(oct_.DegenerateFit):
            oct_.fit_cylinder(pts)
    assert issubclass(oct_.DegenerateFit, ValueError)
    # a narrow arc pinned by a known radius is no longer degenerate
    phi = np.linspace(-0.3, 0.3, 200)
    arc = np.column_stack([100 * np.sin(phi), 100 * np.cos(phi), np.linspace(0, 500, 200)])
    assert abs(oct_.fit_cylinder(arc, radius_prior=(100.0, 0.0)).radius - 100.0) < 1e-9
