"""Volume files: Thorlabs .oct round trips, .npy/.npz/TIFF, corrupt files, `ilcrot tip`."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest
import tifffile

import ilcrot.oct as oct_
from ilcrot import cli


@pytest.fixture(scope="module")
def scan() -> oct_.SimulatedScan:
    e, a = np.radians(25), np.radians(40)
    axis = [np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)]
    return oct_.simulate_volume([400.0, 380.0, 520.0], axis, radius_um=110, shape=(96, 96, 256), seed=11)


@pytest.mark.parametrize("separator", ["\\", "/"])
def test_oct_round_trip_keeps_samples_layout_and_voxel(tmp_path: Path, scan, separator: str) -> None:
    path = tmp_path / "scan.oct"
    oct_.save_oct(path, scan.volume, scan.voxel_um, separator=separator)
    with zipfile.ZipFile(path) as zf:
        assert f"data{separator}Intensity.data" in zf.namelist()
    loaded = oct_.load_volume(path)
    assert loaded.volume.shape == scan.volume.shape and loaded.volume.dtype == np.float32
    assert np.array_equal(loaded.volume, scan.volume)
    np.testing.assert_allclose(loaded.voxel_um, scan.voxel_um, rtol=1e-12)
    assert loaded.volume.strides[2] == 4, "Z stays fastest in memory"
    tip = oct_.extract_tip(loaded.volume, loaded.voxel_um)
    assert np.linalg.norm(tip.tip_um - scan.tip_um) < 10


def test_oct_reader_follows_the_thorlabs_layout(tmp_path: Path) -> None:
    """A file written by hand as ThorImage does: Z fastest, (SizeZ, SizeX, SizeY) order F."""
    nz, nx, ny = 5, 3, 4
    zxy = np.arange(nz * nx * ny, dtype="<f4").reshape((nz, nx, ny), order="F")
    header = (
        '<?xml version="1.0"?><Ocity><DataFiles><DataFile Type="Real" SizeZ="5" SizeX="3" '
        'SizeY="4" RangeZ="0.02" RangeX="0.03" RangeY="0.08" BytesPerPixel="4">data\\Intensity.data'
        "</DataFile></DataFiles></Ocity>"
    )
    path = tmp_path / "hand.oct"
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("Header.xml", header)
        zf.writestr("data/Intensity.data", zxy.tobytes(order="F"))  # the other spelling
    loaded = oct_.load_volume(path)
    assert np.array_equal(loaded.volume, zxy.transpose(1, 2, 0))
    np.testing.assert_allclose(loaded.voxel_um, [10.0, 20.0, 4.0])


def test_corrupt_and_truncated_files_name_the_file(tmp_path: Path, scan) -> None:
    good = tmp_path / "good.oct"
    oct_.save_oct(good, scan.volume[:8, :8, :16], scan.voxel_um)
    truncated = tmp_path / "truncated.oct"
    truncated.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises((ValueError, OSError), match="truncated.oct"):
        oct_.load_volume(truncated)
    short = tmp_path / "short.oct"
    with zipfile.ZipFile(good) as src, zipfile.ZipFile(short, "w") as dst:
        dst.writestr("Header.xml", src.read("Header.xml"))
        dst.writestr("data\\Intensity.data", src.read("data\\Intensity.data")[:-4])
    with pytest.raises(ValueError, match="short.oct.*truncated"):
        oct_.load_volume(short)
    garbage = tmp_path / "garbage.oct"
    garbage.write_bytes(b"not a zip at all" * 10)
    with pytest.raises(ValueError, match="garbage.oct"):
        oct_.load_volume(garbage)
    noheader = tmp_path / "noheader.oct"
    with zipfile.ZipFile(noheader, "w") as zf:
        zf.writestr("data/Intensity.data", b"\0" * 16)
    with pytest.raises(ValueError, match="noheader.oct.*Header.xml"):
        oct_.load_volume(noheader)
    badxml = tmp_path / "badxml.oct"
    with zipfile.ZipFile(badxml, "w") as zf:
        zf.writestr("Header.xml", "<Ocity><DataFiles>")
    with pytest.raises(ValueError, match="badxml.oct"):
        oct_.load_volume(badxml)
    with pytest.raises(OSError):
        oct_.load_volume(tmp_path / "missing.oct")
    npy = tmp_path / "bad.npy"
    npy.write_bytes(b"\x93NUMPY\x01\x00garbage")
    with pytest.raises(ValueError, match="bad.npy"):
        oct_.load_volume(npy)
    with pytest.raises(ValueError, match="unknown volume format"):
        oct_.load_volume(tmp_path / "x.png")


def test_npy_npz_and_tiff_stacks_load_as_xyz(tmp_path: Path, scan) -> None:
    vol = scan.volume[:20, :16, :32]
    np.save(tmp_path / "v.npy", vol)
    a = oct_.load_volume(tmp_path / "v.npy", voxel_um=(8, 8, 4))
    assert np.array_equal(a.volume, vol) and list(a.voxel_um) == [8, 8, 4]
    assert list(oct_.load_volume(tmp_path / "v.npy").voxel_um) == [1, 1, 1]
    np.savez(tmp_path / "v.npz", volume=vol, voxel_um=np.array([8.0, 8.0, 4.0]))
    b = oct_.load_volume(tmp_path / "v.npz")
    assert np.array_equal(b.volume, vol) and list(b.voxel_um) == [8, 8, 4]
    # TIFF: one page per B-scan (y), each page depth (z) rows by x columns.
    tifffile.imwrite(tmp_path / "v.tif", np.ascontiguousarray(vol.transpose(1, 2, 0)))
    c = oct_.load_volume(tmp_path / "v.tif", voxel_um=(8, 8, 4))
    assert np.array_equal(c.volume, vol)
    tifffile.imwrite(tmp_path / "e.tif", np.ascontiguousarray(vol.transpose(2, 1, 0)))
    assert np.array_equal(oct_.load_volume(tmp_path / "e.tif", tiff_axes="zyx").volume, vol)
    with pytest.raises(ValueError, match="tiff_axes"):
        oct_.load_volume(tmp_path / "e.tif", tiff_axes="xxz")


def test_command_line_prints_the_tip_as_json_and_text(tmp_path: Path, scan, capsys) -> None:
    path = tmp_path / "scan.oct"
    oct_.save_oct(path, scan.volume, scan.voxel_um)
    assert cli.main(["tip", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert np.linalg.norm(np.array(out["tip_um"]) - scan.tip_um) < 10
    assert out["n_points"] > 50 and 0 < out["inlier_fraction"] <= 1
    assert cli.main(["tip", str(path)]) == 0
    assert "tip_um" in capsys.readouterr().out
    (tmp_path / "noise.npy").write_bytes(b"")
    assert cli.main(["tip", str(tmp_path / "noise.npy")]) == 2
    assert "noise.npy" in capsys.readouterr().err
