"""NumPy arrays: ``.npy`` (memory-mapped) and ``.npz`` archives holding one array.

The array is indexed ``[z, y, x]`` (C order, x fastest). Files are never unpickled: arrays of
Python objects are refused. The header is read first, so sizes are checked before any data:
a ``.npy`` file must hold what its header declares; an ``.npz`` member's header must agree with
the member's size in the zip directory, which deflate's largest expansion must allow for the
compressed bytes, before the member is inflated, chunk by chunk, into an array of the declared
size and never beyond it. Only stored and deflated members are read (what ``numpy.savez`` and
``numpy.savez_compressed`` write): zipfile inflates bzip2 and LZMA without a cap per read.
"""

from __future__ import annotations

import io
import math
import tokenize
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from volvis.io.common import (
    Decoded,
    Progress,
    check_data_size,
    check_memory,
    file_size,
    format_dims,
    grid_shape,
    read_into,
    read_start,
    report,
    shape_zyx,
    spacing_option,
)
from volvis.io.errors import VolumeReadError
from volvis.io.inflate import check_expansion
from volvis.io.registry import Format

NPY_MAGIC = b"\x93NUMPY"
ZIP_MAGIC = b"PK\x03\x04"
#: A ``.npy`` header (magic, version, length and the dictionary) must end within this many bytes.
NPY_HEADER_LIMIT_BYTES = 64 * 2**10
#: At most this many members in an ``.npz`` archive's directory (each costs memory to list) ...
NPZ_MEMBER_LIMIT = 1000
#: ... and at most this many bytes of directory.
NPZ_DIRECTORY_LIMIT_BYTES = 16 * 2**20
#: How an ``.npz`` member may be compressed.
_READABLE_COMPRESSIONS = {zipfile.ZIP_STORED: "stored", zipfile.ZIP_DEFLATED: "deflated"}
_ARCHIVE_ERRORS = (
    zipfile.BadZipFile,
    zipfile.LargeZipFile,
    NotImplementedError,  # an unknown compression method
    RuntimeError,  # an encrypted member
    ValueError,
    OSError,
    EOFError,
    zlib.error,  # damaged deflate data in a member
)


@dataclass(frozen=True)
class _NpyHeader:
    """What a ``.npy`` header declares; ``offset`` is the header's length in bytes."""

    shape: tuple[int, ...]
    dtype: np.dtype
    fortran_order: bool
    offset: int

    @property
    def data_bytes(self) -> int:
        return math.prod(self.shape) * self.dtype.itemsize

    @property
    def described(self) -> str:
        return f"{format_dims(self.shape)} {self.dtype}"


def read_numpy(
    path: Path, progress: Progress = None, *, spacing: Any = None, array: str | None = None
) -> Decoded:
    """Read a ``.npy`` file or one array (``array=NAME`` when there are several) of a ``.npz``."""
    head = read_start(path, len(NPY_MAGIC), empty_ok=True)
    if head.startswith(NPY_MAGIC):
        data, name = _read_npy(path), None
    elif head.startswith(ZIP_MAGIC):
        data, name = _read_npz(path, array, progress)
    else:
        raise VolumeReadError(
            path, f"not a NumPy file: .npy starts with {NPY_MAGIC!r}, .npz is a zip; found {head!r}"
        )
    sizes_xyz = list(reversed(data.shape))
    shape = shape_zyx(sizes_xyz, grid_shape(path, sizes_xyz, "the array"))
    report(progress, 1.0)
    metadata: dict[str, Any] = {"numpy_dtype": str(data.dtype)}
    if name is not None:
        metadata["array"] = name
    return Decoded(
        data=data.reshape(shape),
        spacing=spacing_option(path, spacing),
        metadata=metadata,
    )


def _header(path: Path, head: bytes) -> _NpyHeader:
    """The header at the start of ``head``; refuses object arrays and shapes beyond memory."""
    fmt = np.lib.format
    stream = io.BytesIO(head)
    try:
        version = fmt.read_magic(stream)
        read = fmt.read_array_header_1_0 if version == (1, 0) else fmt.read_array_header_2_0
        shape, fortran_order, dtype = read(stream)
    except (ValueError, SyntaxError, EOFError, TypeError, IndexError, tokenize.TokenError) as exc:
        raise VolumeReadError(path, f"bad .npy header: {exc}") from exc
    if dtype.hasobject:
        raise VolumeReadError(path, "the array holds Python objects; it is not unpickled")
    if any(int(s) < 0 for s in shape):
        raise VolumeReadError(path, f"bad .npy header: negative shape {shape}")
    check_memory(path, shape, dtype, mappable=dtype.isnative)
    return _NpyHeader(tuple(int(s) for s in shape), dtype, bool(fortran_order), stream.tell())


def _read_npy(path: Path) -> np.ndarray:
    header = _header(path, read_start(path, NPY_HEADER_LIMIT_BYTES))
    check_data_size(path, file_size(path) - header.offset, header.data_bytes, header.described)
    try:
        return np.load(path, mmap_mode="r", allow_pickle=False)
    except (ValueError, OSError) as exc:
        raise VolumeReadError(path, f"cannot read the .npy data: {exc}") from exc


def _read_npz(path: Path, wanted: str | None, progress: Progress) -> tuple[np.ndarray, str]:
    _check_directory(path)
    try:
        with zipfile.ZipFile(path) as archive:
            members = [m for m in archive.namelist() if m.endswith(".npy")]
            info = archive.getinfo(_pick_member(path, members, wanted))
            data = _read_member(path, archive, info, progress)
    except VolumeReadError:
        raise
    except _ARCHIVE_ERRORS as exc:
        raise VolumeReadError(path, f"cannot read the .npz archive: {exc}") from exc
    return data, info.filename.removesuffix(".npy")


def _check_directory(path: Path) -> None:
    """Refuse, before zipfile lists it, a directory of too many members or too many bytes."""
    with open(path, "rb") as stream:
        # zipfile's own reader of the end record (private, but unchanged since Python 2).
        end = zipfile._EndRecData(stream)  # type: ignore[attr-defined]
    if end is None:
        return  # not a zip: zipfile says so
    members, size = end[zipfile._ECD_ENTRIES_TOTAL], end[zipfile._ECD_SIZE]  # type: ignore[attr-defined]
    if members > NPZ_MEMBER_LIMIT or size > NPZ_DIRECTORY_LIMIT_BYTES:
        raise VolumeReadError(
            path,
            f"the archive's directory lists {members:,} members in {size:,} bytes; an .npz is "
            f"read with at most {NPZ_MEMBER_LIMIT:,} members and {NPZ_DIRECTORY_LIMIT_BYTES:,} "
            "bytes of directory",
        )


def _read_member(
    path: Path, archive: zipfile.ZipFile, info: zipfile.ZipInfo, progress: Progress
) -> np.ndarray:
    """One member's array, its sizes checked before it is inflated (up to its declared size)."""
    _check_packing(path, info)
    with archive.open(info) as stream:
        header = _header(path, stream.read(NPY_HEADER_LIMIT_BYTES))
    what = f"the array {info.filename!r} ({header.described})"
    check_data_size(path, info.file_size - header.offset, header.data_bytes, what)
    with archive.open(info) as stream:
        stream.seek(header.offset)  # past the header, read and dropped
        flat = read_into(path, stream, header.dtype, (math.prod(header.shape),), progress)
    if header.fortran_order:
        return flat.reshape(header.shape[::-1]).T
    return flat.reshape(header.shape)


def _check_packing(path: Path, info: zipfile.ZipInfo) -> None:
    """A stored or deflated member whose size its compressed bytes can hold."""
    method = _READABLE_COMPRESSIONS.get(info.compress_type)
    if method is None:
        raise VolumeReadError(
            path,
            f"the array {info.filename!r} is compressed with method {info.compress_type}; "
            "an .npz member must be stored or deflated (as numpy writes them)",
        )
    if info.compress_type == zipfile.ZIP_DEFLATED:
        check_expansion(path, "zlib", info.compress_size, info.file_size)
    elif info.file_size != info.compress_size:
        raise VolumeReadError(
            path,
            f"the stored array {info.filename!r} declares {info.file_size:,} bytes "
            f"but stores {info.compress_size:,}",
        )


def _pick_member(path: Path, members: list[str], wanted: str | None) -> str:
    names = [m.removesuffix(".npy") for m in members]
    if wanted is not None:
        if wanted not in names:
            raise VolumeReadError(path, f"no array {wanted!r} in the archive (it has: {names})")
        return wanted + ".npy"
    if len(members) != 1:
        listed = ", ".join(names) or "none"
        raise VolumeReadError(
            path,
            f"the archive holds {len(members)} arrays ({listed}); "
            "pick one with array=NAME (--array NAME)",
        )
    return members[0]


def _is_numpy(head: bytes) -> bool:
    return head.startswith((NPY_MAGIC, ZIP_MAGIC))


FORMAT = Format(
    key="numpy",
    name="NumPy",
    suffixes=(".npy", ".npz"),
    description="NumPy array [z, y, x]: .npy, or .npz holding one array",
    read=read_numpy,
    options=("spacing", "array"),
    magic=_is_numpy,
)
