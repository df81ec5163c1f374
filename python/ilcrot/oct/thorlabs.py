"""Thorlabs ``.oct`` archives (ThorImage), read with bounded memory; and their writer.

The layout, and every variant read, is documented in ``docs/OCT_FORMAT.md``. In short: a zip
holding ``Header.xml`` (root ``Ocity``; ``DataFiles/DataFile`` elements whose text names a
member such as ``data\\Intensity.data``, with attributes ``Type``, ``SizeZ``, ``SizeX``,
``SizeY``, ``SizeT``, ``RangeZ``, ``RangeX``, ``RangeY`` in mm and ``BytesPerPixel``) and the
member itself: little-endian float32 dB (``Type="Real"``) or float32 (re, im) pairs
(``Type="Complex"``, read as ``20·log10|c|`` dB), Z fastest, then X, then Y, then frames.

Files come from scanners, shared drives and e-mail, so the reader trusts nothing in them:

- the zip's central directory is bounded (:data:`DIRECTORY_MAX_BYTES`,
  :data:`DIRECTORY_MAX_ENTRIES`) from its end record before zipfile parses it;
- ``Header.xml`` is at most :data:`HEADER_MAX_BYTES`, by its declared size and while it is
  read; a DOCTYPE or ENTITY declaration (never in a real ThorImage header: the way to an
  entity-expansion bomb or an external entity) is refused before the XML is parsed, and an
  expat pass that stops at any DOCTYPE backs that up for other encodings;
- sizes are plain positive integers, ranges finite mm, voxels finite; the data member must
  declare a whole number of frames of ``SizeX*SizeY*SizeZ*BytesPerPixel`` bytes, and what is
  read must be at most ``max_bytes``, *before* anything is allocated; the reader then takes the
  frames it keeps from the member stream in 1 MiB pieces, straight into the volume's buffer,
  and streams later frames through the CRC check without keeping them (zipfile stops at the
  declared size), so memory is the volume plus a few MiB, whatever the member expands to;
- only stored and deflate members are read: zipfile decompresses bzip2 and LZMA reads without
  an output limit, so one read of a bzip2 bomb could expand a millionfold.

Every refusal is a :class:`VolumeFileError` (a ``ValueError``) naming the file, what was
wrong and what was expected; a file that cannot be opened is an ``OSError``.

The header's side (finding, decoding and interpreting ``Header.xml``) is in
:mod:`ilcrot.oct._header`; this module reads the archive and the samples.
"""

from __future__ import annotations

import errno
import os
import struct
import xml.etree.ElementTree as ET
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Literal

import numpy as np
from numpy.typing import NDArray

from ilcrot.oct._header import (
    HEADER_MAX_BYTES,
    Layout,
    VolumeFileError,
    bad,
    layout,
    read_header,
)

__all__ = [
    "CORRUPT",
    "DEFAULT_MAX_BYTES",
    "DIRECTORY_MAX_BYTES",
    "DIRECTORY_MAX_ENTRIES",
    "HEADER_MAX_BYTES",
    "METHODS",
    "OctVolume",
    "VolumeFileError",
    "bad",
    "check_directory",
    "read_oct",
    "write_oct",
]

#: Default cap on the bytes a read may allocate (``load_volume(..., max_bytes=...)``): 4 GiB,
#: 1024^3 float32 voxels.
DEFAULT_MAX_BYTES = 4 << 30
#: Largest zip central directory parsed. A real ``.oct`` lists tens of members (a few thousand
#: with raw spectra stored per B-scan, ~70 bytes each); zipfile keeps a ~0.5 KiB object per entry.
DIRECTORY_MAX_BYTES = 4 << 20
#: Most members a zip may declare in its end record.
DIRECTORY_MAX_ENTRIES = 65535
#: Piece size of the data member's read.
_CHUNK = 1 << 20
#: Member compressions read (the others decompress without an output bound).
METHODS = {zipfile.ZIP_STORED: "stored", zipfile.ZIP_DEFLATED: "deflate"}
#: What zipfile raises for a corrupt archive, besides BadZipFile (a ValueError subclass
#: such as UnicodeDecodeError for a member name, struct.error, EOFError, NotImplementedError
#: for an unknown method, RuntimeError for an encrypted member, OverflowError for a size).
CORRUPT = (zipfile.BadZipFile, zipfile.LargeZipFile, EOFError, zlib.error, struct.error, NotImplementedError, RuntimeError, OverflowError, ValueError)

_EOCD = struct.Struct("<4s4H2LH")
_EOCD64_LOCATOR = struct.Struct("<4sLQL")
_EOCD64 = struct.Struct("<4sQ2H2L4Q")


@dataclass(frozen=True)
class OctVolume:
    """What :func:`read_oct` read: frames, voxel and how the header was interpreted."""

    frames: NDArray[np.float32]
    """float32 (n_read, nx, ny, nz), each frame indexed (x, y, z), Z fastest in memory."""
    voxel_um: tuple[float, float, float] | None
    """(dx, dy, dz) µm from the header, or None where it carries none."""
    n_frames: int
    """Frames the member holds (``frames`` has all of them or the first)."""
    member: str
    """The archive member read, e.g. ``data\\Intensity.data``."""
    note: str
    """How the header was read: data type, 2-D or repeated B-scans, frames, spacing source."""


def check_directory(path: Path, fh: IO[bytes]) -> None:
    """Refuse a zip whose end record declares a central directory over
    :data:`DIRECTORY_MAX_BYTES` or more than :data:`DIRECTORY_MAX_ENTRIES` members, before
    zipfile reads and parses it (it keeps an object per entry). Finds the end record as
    zipfile does (the last signature in the final 64 KiB + 22 bytes); a file without one is left
    for zipfile to refuse. Leaves ``fh`` at offset 0."""
    size = fh.seek(0, os.SEEK_END)
    tail_len = min(size, _EOCD.size + 0xFFFF)
    fh.seek(size - tail_len)
    tail = fh.read(tail_len)
    fh.seek(0)
    at = tail.rfind(b"PK\x05\x06")
    if at < 0 or len(tail) - at < _EOCD.size:
        return
    _, _, _, _, entries, cd_size, cd_offset, _ = _EOCD.unpack_from(tail, at)
    count, length = entries, cd_size
    if (entries == 0xFFFF or cd_size == 0xFFFFFFFF or cd_offset == 0xFFFFFFFF) and at >= _EOCD64_LOCATOR.size:
        sig, _, offset64, _ = _EOCD64_LOCATOR.unpack_from(tail, at - _EOCD64_LOCATOR.size)
        if sig == b"PK\x06\x07" and offset64 + _EOCD64.size <= size:
            fh.seek(offset64)
            record = fh.read(_EOCD64.size)
            fh.seek(0)
            if len(record) == _EOCD64.size and record[:4] == b"PK\x06\x06":
                fields = _EOCD64.unpack(record)
                count, length = fields[7], fields[8]
    if length > DIRECTORY_MAX_BYTES or count > DIRECTORY_MAX_ENTRIES:
        raise bad(path, f"the zip's central directory declares {count} members in {length} bytes; expected at most "
                        f"{DIRECTORY_MAX_ENTRIES} members in {DIRECTORY_MAX_BYTES} bytes (refused before parsing it)")


def _read_member(path: Path, zf: zipfile.ZipFile, info: zipfile.ZipInfo, need: int, verify: bool) -> NDArray[np.uint8]:
    """The first ``need`` bytes of the member into a fresh buffer. With ``verify``, the rest of
    the member (later frames) is streamed through zipfile's CRC check in 1 MiB pieces and
    discarded, and more than the declared size is refused; without, it is not read."""
    buf = np.empty(need, dtype=np.uint8)
    got = 0
    with zf.open(info) as fh:
        while got < need:
            piece = fh.read(min(_CHUNK, need - got))
            if not piece:
                break
            buf[got : got + len(piece)] = np.frombuffer(piece, dtype=np.uint8)
            got += len(piece)
        rest = 0
        while verify and got == need and rest <= info.file_size - need:
            piece = fh.read(_CHUNK)
            if not piece:
                break
            rest += len(piece)
    if got < need:
        raise bad(path, f"{info.filename!r} ends after {got} bytes, expected {need}: truncated?")
    if rest > info.file_size - need:
        raise bad(path, f"{info.filename!r} holds more than the {info.file_size} bytes it declares")
    return buf


def _frames_of(lay: Layout, raw: NDArray[np.uint8], n_read: int) -> NDArray[np.float32]:
    """(n_read, nx, ny, nz) float32 frames from the member's bytes, Z fastest in memory."""
    values: NDArray[np.float32]
    if lay.kind == "Complex":
        pairs = raw.view("<c8")
        with np.errstate(divide="ignore"):  # |c| = 0 is -inf dB: "no signal"
            values = (20.0 * np.log10(np.abs(pairs))).astype(np.float32)
    else:
        values = raw.view(np.float32).astype("<f4", copy=False)
    # (z, x, y, t) in Fortran order -> (t, x, y, z) as a view: Z stays fastest in memory.
    return values.reshape((lay.nz, lay.nx, lay.ny, n_read), order="F").transpose(3, 1, 2, 0)


def _read(path: Path, zf: zipfile.ZipFile, max_bytes: int, frames: Literal["first", "all"], require_voxel: bool) -> OctVolume:
    root = read_header(path, zf, METHODS)
    lay = layout(path, root, zf, METHODS)
    if require_voxel and lay.voxel_um is None:
        raise bad(path, f"Header.xml carries no voxel size ({lay.note}); pass voxel_um (dx, dy, dz) in µm")
    n_read = lay.n_frames if frames == "all" else 1
    frame = lay.nz * lay.nx * lay.ny * lay.bytes_per_voxel
    need = frame * n_read
    what = f"{n_read} frames of {lay.shape}" if n_read > 1 else lay.shape
    if need > max_bytes:
        raise bad(path, f"the header implies {what}, more than max_bytes={max_bytes}; pass a larger max_bytes to load_volume for a scan this big")
    if lay.problem is not None:
        raise bad(path, lay.problem)
    # Later frames are streamed through the CRC check unless the member is beyond max_bytes.
    raw = _read_member(path, zf, lay.info, need, verify=lay.info.file_size <= max_bytes)
    note = lay.note if n_read == lay.n_frames or lay.info.file_size <= max_bytes else lay.note + "; later frames not read (member over max_bytes)"
    return OctVolume(_frames_of(lay, raw, n_read), lay.voxel_um, lay.n_frames, lay.info.filename, note)


def read_oct(
    path: str | os.PathLike[str], *, max_bytes: int = DEFAULT_MAX_BYTES, frames: Literal["first", "all"] = "first", require_voxel: bool = False
) -> OctVolume:
    """Read a ``.oct`` file: its frames (all, or the first), voxel (µm) and how it was read;
    with ``require_voxel``, a header without a voxel size is refused before the samples are read.

    Raises :class:`VolumeFileError` for a malformed file (see the module's documentation),
    ``OSError`` (naming the file) for one that cannot be opened or read.
    """
    p = Path(path)
    with open(p, "rb") as fh:
        try:
            check_directory(p, fh)
            with zipfile.ZipFile(fh) as zf:
                return _read(p, zf, max_bytes, frames, require_voxel)
        except VolumeFileError:
            raise
        except zipfile.BadZipFile as exc:
            raise bad(p, f"not a valid .oct (zip) archive: {exc}") from exc
        except CORRUPT as exc:
            raise bad(p, f"the archive is corrupt: {type(exc).__name__}: {exc}") from exc
        except OSError as exc:
            if exc.errno in (None, errno.EINVAL):  # a seek to a negative or absurd offset
                raise bad(p, f"the archive is corrupt: {exc}") from exc
            raise type(exc)(exc.errno, f"{p}: cannot read the archive: {exc.strerror}") from exc


def write_oct(path: str | os.PathLike[str], volume: NDArray[np.float32] | NDArray[np.uint8] | NDArray[np.uint16], voxel_um: tuple[float, float, float], separator: str) -> None:
    """Write an (x, y, z) volume (float32, or 8/16-bit samples written as float32) as ``Header.xml`` + ``data<sep>Intensity.data``."""
    nx, ny, nz = volume.shape
    member = f"data{separator}Intensity.data"
    root = ET.Element("Ocity")
    files = ET.SubElement(root, "DataFiles")
    entry = ET.SubElement(files, "DataFile", {
        "Type": "Real", "SizeZ": str(nz), "SizeX": str(nx), "SizeY": str(ny),
        "RangeZ": repr(nz * voxel_um[2] / 1000.0), "RangeX": repr(nx * voxel_um[0] / 1000.0),
        "RangeY": repr(ny * voxel_um[1] / 1000.0), "BytesPerPixel": "4",
    })  # fmt: skip
    entry.text = member
    # (x, y, z) -> (z, x, y) in Fortran order = the x-y-z array in C order's z-fastest walk.
    data = np.asarray(volume.transpose(2, 0, 1), dtype="<f4")
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_STORED) as zf:
        zf.writestr("Header.xml", ET.tostring(root, encoding="utf-8", xml_declaration=True))
        with zf.open(zipfile.ZipInfo(member), "w", force_zip64=data.nbytes >= 1 << 31) as out:
            for k in range(ny):  # one (z, x) slab at a time: no second copy of the volume
                out.write(np.asfortranarray(data[:, :, k]).tobytes(order="F"))
