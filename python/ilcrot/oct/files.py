"""Volume files: Thorlabs ``.oct`` (see :mod:`ilcrot.oct.thorlabs` and ``docs/OCT_FORMAT.md``),
``.npy``, ``.npz`` and TIFF stacks, read into (x, y, z) float32 volumes with their voxel size and
a record of how they were read (where the voxel size came from, the stored axis order)."""

from __future__ import annotations

import math
import os
import tokenize
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ilcrot.oct import thorlabs as oct_file
from ilcrot._internal import validate
from ilcrot.oct.checks import _volume

VolumeFileError = oct_file.VolumeFileError
_bad = oct_file.bad

#: How a TIFF stack's axes are stored by default: one page per B-scan (y), each page depth (z)
#: rows by x columns (ThorImage's and most labs' B-scan export).
DEFAULT_TIFF_AXES = "yzx"
#: Length units of ImageJ TIFF metadata, in µm.
_UNITS_UM = {"um": 1.0, "µm": 1.0, "\u03bcm": 1.0, "micron": 1.0, "microns": 1.0, "mm": 1000.0, "nm": 1e-3, "cm": 1e4}

VoxelSource = Literal["file", "argument", "assumed"]


class _ArgumentError(ValueError):
    """A bad argument found while the file is open (kept apart from the file's own errors)."""


@dataclass(frozen=True)
class Scan:
    """A volume read from a file, and how it was read."""

    volume: NDArray[np.float32]
    """float32, shape (nx, ny, nz), indexed (x, y, z), z the depth (the first frame)."""
    voxel_um: NDArray[np.float64]
    """Voxel size (dx, dy, dz), µm."""
    path: str
    """The file it came from."""
    voxel_source: VoxelSource = "file"
    """``"file"`` (the file carries it), ``"argument"`` (``voxel_um=`` given) or ``"assumed"``
    (1 µm: the file carries none and none was given; pass ``voxel_um``)."""
    axes: str = "xyz"
    """The stored array's axes, outermost (slowest) first, as x/y/z: ``"yzx"`` for a TIFF of
    B-scan pages, ``"yxz"`` for a ``.oct`` (Z fastest), ``"xyz"`` for an ``.npy``."""
    frames: NDArray[np.float32] | None = None
    """All frames read, (n, nx, ny, nz) (``volume`` is ``frames[0]``); a ``.oct`` read with
    ``frames="all"``, else a view of ``volume`` alone."""
    n_frames: int = 1
    """Frames the file holds (repeated B-scans, ``SizeT``), whether read or not."""
    member: str = ""
    """The archive member or array read (``data\\Intensity.data``, an ``.npz`` key)."""
    note: str = field(default="")
    """How the file was read, in words (data type, 2-D or repeated B-scans, spacing source)."""


def _max_bytes(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"max_bytes: expected an int (a byte count), got {type(value).__name__}")
    if int(value) < 1:
        raise ValueError(f"max_bytes: expected a positive byte count, got {value!r}")
    return int(value)


def _npy_header(p: Path, fh: Any, what: str) -> tuple[tuple[int, ...], np.dtype[Any]]:
    try:
        version = np.lib.format.read_magic(fh)
        read = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
        shape, _, dtype = read(fh)
    except (ValueError, EOFError, OverflowError, SyntaxError, TypeError, KeyError, RecursionError, tokenize.TokenError) as exc:
        # numpy parses the header dict with ast/tokenize, which raise their own errors.
        raise _bad(p, f"{what} is not a readable NumPy array: {type(exc).__name__}: {exc}") from exc
    return tuple(shape), dtype


def _npy_fits(p: Path, fh: Any, avail: int, max_bytes: int, what: str) -> tuple[int, ...]:
    """Refuse a .npy stream whose header promises more than ``max_bytes`` or than it holds,
    before numpy allocates the array the header describes; its shape."""
    start = fh.tell()
    shape, dtype = _npy_header(p, fh, what)
    nbytes = math.prod(shape) * dtype.itemsize
    avail -= fh.tell() - start
    if nbytes > max_bytes:
        raise _bad(p, f"{what} holds a {shape} {dtype} array of {nbytes} bytes, more than max_bytes={max_bytes}")
    if nbytes > avail:
        raise _bad(p, f"{what} declares {nbytes} bytes of {dtype} data for shape {shape} but holds {avail}: truncated?")
    return shape


def _read_npz(p: Path, max_bytes: int, key: str | None, need_voxel: bool) -> tuple[Any, tuple[float, float, float] | None, str]:
    # Our own handle: np.load(path) leaks its file when the zip is corrupt (a ResourceWarning).
    with open(p, "rb") as fid:
        oct_file.check_directory(p, fid)
        try:
            loaded: Any = np.load(fid, allow_pickle=False)
        except (ValueError, EOFError, *oct_file.CORRUPT) as exc:
            raise _bad(p, f"not a readable NumPy .npz archive: {type(exc).__name__}: {exc}") from exc
        if not isinstance(loaded, np.lib.npyio.NpzFile):
            raise _bad(p, f"expected an .npz archive, found a single {type(loaded).__name__} (name it .npy)")
        with loaded:
            try:
                return _npz_arrays(p, loaded, max_bytes, key, need_voxel)
            except (oct_file.VolumeFileError, _ArgumentError):
                raise
            except (ValueError, TypeError, EOFError, *oct_file.CORRUPT) as exc:
                raise _bad(p, f"corrupt array in the archive: {type(exc).__name__}: {exc}") from exc


def _npz_member(p: Path, loaded: Any, name: str, max_bytes: int) -> tuple[int, ...]:
    """The shape of array ``name``, checked against ``max_bytes`` from its header alone."""
    member = name if name in loaded.zip.namelist() else name + ".npy"
    info = loaded.zip.getinfo(member)
    if info.compress_type not in oct_file.METHODS:
        raise _bad(p, f"{member!r} uses zip compression method {info.compress_type}; expected stored or deflate")
    with loaded.zip.open(info) as fh:
        return _npy_fits(p, fh, info.file_size, max_bytes, repr(member))


def _npz_arrays(p: Path, loaded: Any, max_bytes: int, key: str | None, need_voxel: bool) -> tuple[Any, tuple[float, float, float] | None, str]:
    """The volume array of an .npz (named by ``key``, called ``volume``, or its only 3-D
    array) and its ``voxel_um`` if it has one."""
    keys = list(loaded.keys())
    if need_voxel and "voxel_um" not in keys:
        raise _bad(p, f"the archive carries no voxel size (no array 'voxel_um' among {keys}); pass voxel_um (dx, dy, dz) in µm")
    if key is not None:
        if key not in keys:
            raise _ArgumentError(f"npz_key: {p} holds no array named {key!r}; it holds {keys}")
    elif "volume" in keys or len(keys) == 1:
        key = "volume" if "volume" in keys else keys[0]
    else:
        shapes = {}
        for name in keys:
            try:
                shapes[name] = _npz_member(p, loaded, name, max_bytes)
            except oct_file.VolumeFileError:
                continue  # not an array this reader could take: not a candidate
        three_d = [n for n, s in shapes.items() if len(s) == 3]
        if len(three_d) != 1:
            found = ", ".join(f"{n} {shapes.get(n, '?')}" for n in keys)
            raise _bad(p, f"expected one 3-D array (or one named 'volume'), found {len(three_d)} among: {found}; pass npz_key to choose")
        key = three_d[0]
    _npz_member(p, loaded, key, max_bytes)
    arr = loaded[key]
    file_voxel = None
    if "voxel_um" in keys and key != "voxel_um":
        _npz_member(p, loaded, "voxel_um", max_bytes)
        file_voxel = validate.vec3("voxel_um", loaded["voxel_um"], positive=True)
    return arr, file_voxel, key


def _tiff_voxel(tf: Any, axes: str, pages: int) -> tuple[float, float, float] | None:
    """Voxel size from ImageJ metadata (``unit``, ``spacing``) and the resolution tags, or None."""
    meta = tf.imagej_metadata or {}
    scale = _UNITS_UM.get(str(meta.get("unit", "")).strip().lower().replace("\\u00b5", "µ"))
    tags = tf.pages[0].tags
    try:
        cols, rows = (tags[n].value for n in ("XResolution", "YResolution"))
        column_um, row_um = (scale * r[1] / r[0] for r in (cols, rows)) if scale else (math.nan, math.nan)
        page_um = scale * float(meta["spacing"]) if "spacing" in meta and scale else (column_um if pages == 1 else math.nan)
    except (KeyError, TypeError, ValueError, ZeroDivisionError):
        return None
    stored = (page_um, row_um, column_um)
    voxel = tuple(stored[axes.index(a)] for a in "xyz")
    if not all(math.isfinite(v) and v > 0 for v in voxel):
        return None
    return (voxel[0], voxel[1], voxel[2])


def _read_tiff(p: Path, axes: str, max_bytes: int, need_voxel: bool) -> tuple[NDArray[Any], tuple[float, float, float] | None]:
    import tifffile

    try:
        with tifffile.TiffFile(p) as tf:
            series = tf.series[0]
            shape, dtype = tuple(series.shape), np.dtype(series.dtype)
            if len(shape) == 2:  # one page: a single B-scan
                shape = (1, *shape)
            nbytes = math.prod(shape) * dtype.itemsize
            if nbytes > max_bytes:
                raise _bad(p, f"the TIFF holds a {shape} {dtype} stack of {nbytes} bytes, more than max_bytes={max_bytes}")
            if len(shape) != 3:
                raise _bad(p, f"expected a 3-D TIFF stack (pages, rows, columns), got shape {series.shape} ({series.axes})")
            voxel = _tiff_voxel(tf, axes, shape[0])
            if need_voxel and voxel is None:
                raise _bad(p, "the TIFF carries no voxel size (no ImageJ unit, spacing and resolution); pass voxel_um (dx, dy, dz) in µm")
            arr = series.asarray().reshape(shape)
    except (ValueError, EOFError, IndexError, tifffile.TiffFileError) as exc:
        if isinstance(exc, oct_file.VolumeFileError):
            raise
        raise _bad(p, f"not a readable TIFF: {exc}") from exc
    return arr.transpose([axes.index(a) for a in "xyz"]), voxel


def save_oct(path: str | os.PathLike[str], volume: ArrayLike, voxel_um: ArrayLike, *, separator: str = "\\") -> None:
    """Write a volume as a Thorlabs-style ``.oct`` archive (``Header.xml`` + ``Intensity.data``).

    ``separator`` is the member-name separator written into the archive and header
    (``"\\\\"`` as ThorImage on Windows, or ``"/"``); :func:`load_volume` reads both. The
    samples are written one B-scan at a time, so no second copy of the volume is made.
    """
    vol = _volume(volume)
    vox = validate.vec3("voxel_um", voxel_um, positive=True)
    if not isinstance(separator, str) or separator not in ("\\", "/"):
        raise ValueError(f"separator: expected '\\\\' or '/', got {separator!r}")
    oct_file.write_oct(path, vol, vox, separator)


def _check_args(tiff_axes: Any, frames: Any, npz_key: Any) -> None:
    if not isinstance(tiff_axes, str) or sorted(tiff_axes) != ["x", "y", "z"]:
        raise ValueError(f"tiff_axes: expected a permutation of 'xyz' (the stored pages, rows, columns), got {tiff_axes!r}")
    if frames not in ("first", "all"):
        raise ValueError(f"frames: expected 'first' or 'all', got {frames!r}")
    if npz_key is not None and not isinstance(npz_key, str):
        raise TypeError(f"npz_key: expected a str (an array name) or None, got {type(npz_key).__name__}")


def _read_any(p: Path, suffix: str, cap: int, tiff_axes: str, frames: Literal["first", "all"], npz_key: str | None, need_voxel: bool) -> dict[str, Any]:
    """The fields of a Scan as the file gives them (volume, frames, voxel, axes, ...); with
    ``need_voxel``, a file without a voxel size is refused before its samples are read."""
    if suffix == ".oct":
        got = oct_file.read_oct(p, max_bytes=cap, frames=frames, require_voxel=need_voxel)
        return {"frames": got.frames, "voxel": got.voxel_um, "axes": "yxz", "n_frames": got.n_frames, "member": got.member, "note": got.note}
    if suffix == ".npy":
        with open(p, "rb") as fh:
            _npy_fits(p, fh, os.fstat(fh.fileno()).st_size, cap, "the file")
        try:
            volume = np.asarray(np.load(p, allow_pickle=False))
        except (ValueError, EOFError) as exc:
            raise _bad(p, f"not a readable NumPy file: {exc}") from exc
        return {"volume": volume, "voxel": None, "axes": "xyz", "note": "NumPy array (x, y, z)"}
    if suffix == ".npz":
        arr, voxel, key = _read_npz(p, cap, npz_key, need_voxel)
        return {"volume": np.asarray(arr), "voxel": voxel, "axes": "xyz", "member": key, "note": f"NumPy archive, array {key!r} (x, y, z)"}
    if suffix in (".tif", ".tiff"):
        volume, voxel = _read_tiff(p, tiff_axes, cap, need_voxel)
        stored = dict(zip(tiff_axes, ("pages", "rows", "columns")))
        return {"volume": volume, "voxel": voxel, "axes": tiff_axes, "note": f"TIFF stack: x = {stored['x']}, y = {stored['y']}, z = {stored['z']}"}
    raise ValueError(f"{p}: unknown volume format {suffix!r}; expected .oct, .npy, .npz, .tif or .tiff")


def load_volume(
    path: str | os.PathLike[str],
    *,
    voxel_um: ArrayLike | None = None,
    tiff_axes: str = DEFAULT_TIFF_AXES,
    max_bytes: int = oct_file.DEFAULT_MAX_BYTES,
    frames: Literal["first", "all"] = "first",
    npz_key: str | None = None,
    require_voxel: bool = False,
) -> Scan:
    """Read a volume: Thorlabs ``.oct``, ``.npy``, ``.npz`` or a TIFF stack.

    Parameters
    ----------
    path : str or os.PathLike
        The file; its suffix (any letter case) picks the reader:

        - ``.oct``: the zip of ThorImage, every variant ``docs/OCT_FORMAT.md`` lists (3-D
          volumes, 2-D B-scans as (nx, 1, nz), repeated B-scans and ``SizeT`` frames, Complex
          data as 20·log10|c| dB, spacing from Range, ``Image/SizeReal`` or
          ``Image/PixelSpacing``, member names in any case, Latin-1 headers). Malformed
          archives (bad sizes, a DOCTYPE or entities in the header, a header over 1 MiB, a
          central directory over 4 MiB, zip bombs, bad CRCs) are refused with bounded memory.
        - ``.npy``: a 3-D array (x, y, z); it carries no voxel size.
        - ``.npz``: the array named ``npz_key``, else the one called ``volume``, else the only
          array or the only 3-D array; its voxel size from an array ``voxel_um`` (3,).
        - ``.tif`` / ``.tiff``: a stack read by tifffile, stored as ``tiff_axes``; its voxel size
          from ImageJ metadata (``unit`` µm/mm/nm, ``spacing``) and the resolution tags.
    voxel_um : array_like of 3 floats, optional
        (dx, dy, dz) µm, overriding the file's.
    tiff_axes : str
        The stored axes of a TIFF stack, pages, rows, columns, as a permutation of ``"xyz"``;
        default ``"yzx"``: one page per B-scan (y), each page depth (z) rows by x columns.
    max_bytes : int
        Cap on the samples this read may allocate (default 4 GiB, a 1024^3 float32 volume),
        checked from the file's header before any allocation, for every format.
    frames : {"first", "all"}
        Of a ``.oct`` holding several frames (``SizeT``, repeated B-scans): read the first
        (``volume``) or all (``frames``, (n, nx, ny, nz); ``volume`` is ``frames[0]``).
    npz_key : str, optional
        The array of an ``.npz`` to read.
    require_voxel : bool
        Raise (a ``VolumeFileError`` saying to pass ``voxel_um``) instead of assuming 1 µm
        voxels when the file carries no voxel size and none is given; checked before the
        samples are read where the format allows (``.npy``: before opening it).

    Returns
    -------
    Scan
        ``.volume`` float32 (nx, ny, nz), ``.voxel_um`` µm and ``.voxel_source`` (``"file"``,
        ``"argument"``, or ``"assumed"``: 1 µm voxels for a file without a voxel size), the
        stored ``.axes``, ``.frames``, ``.n_frames``, ``.member`` and a ``.note`` on how it was read.

    Raises
    ------
    OSError
        A missing or unreadable file.
    ValueError
        :class:`ilcrot.oct.thorlabs.VolumeFileError` naming the file for a corrupt, truncated,
        misshapen or oversized one; a ``ValueError`` naming the argument for a bad argument.
    """
    p = Path(path)
    cap = _max_bytes(max_bytes)
    _check_args(tiff_axes, frames, npz_key)
    vox = validate.vec3("voxel_um", voxel_um, positive=True) if voxel_um is not None else None
    suffix = p.suffix.lower()
    if require_voxel and vox is None and suffix == ".npy":
        raise _bad(p, "an .npy file carries no voxel size; pass voxel_um (dx, dy, dz) in µm")
    got = _read_any(p, suffix, cap, tiff_axes, frames, npz_key, require_voxel and vox is None)
    stack = got.get("frames")
    volume = stack[0] if stack is not None else got["volume"]
    if volume.ndim != 3 or volume.size == 0 or volume.dtype.kind not in "biuf":
        raise _bad(p, f"expected a non-empty real 3-D volume, got shape {volume.shape} dtype {volume.dtype}")
    source: VoxelSource = "argument" if vox is not None else ("file" if got["voxel"] is not None else "assumed")
    if source == "assumed" and require_voxel:
        raise _bad(p, f"the file carries no voxel size ({got['note']}); pass voxel_um (dx, dy, dz) in µm")
    volume = volume.astype(np.float32, copy=False)
    return Scan(
        volume=volume,
        voxel_um=np.asarray(vox or got["voxel"] or (1.0, 1.0, 1.0), dtype=np.float64),
        path=os.fspath(p),
        voxel_source=source,
        axes=got["axes"],
        frames=stack if stack is not None else volume[None],
        n_frames=got.get("n_frames", 1),
        member=got.get("member", ""),
        note=got["note"],
    )
