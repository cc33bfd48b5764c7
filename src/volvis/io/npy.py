"""NumPy arrays: ``.npy`` (memory-mapped) and ``.npz`` archives holding one array.

The array is indexed ``[z, y, x]`` (C order, x fastest). Files are never unpickled: arrays of
Python objects are refused. The header is read first, so sizes are checked before any data.
"""

from __future__ import annotations

import math
import zipfile
from pathlib import Path
from typing import IO, Any

import numpy as np

from volvis.io.common import (
    Decoded,
    Progress,
    check_data_size,
    check_memory,
    file_size,
    format_dims,
    grid_shape,
    report,
    shape_zyx,
    spacing_option,
)
from volvis.io.errors import VolumeReadError
from volvis.io.registry import Format

NPY_MAGIC = b"\x93NUMPY"
ZIP_MAGIC = b"PK\x03\x04"


def read_numpy(
    path: Path, progress: Progress = None, *, spacing: Any = None, array: str | None = None
) -> Decoded:
    """Read a ``.npy`` file or one array (``array=NAME`` when there are several) of a ``.npz``."""
    with open(path, "rb") as stream:
        head = stream.read(len(NPY_MAGIC))
    if head.startswith(NPY_MAGIC):
        data, name = _read_npy(path), None
    elif head.startswith(ZIP_MAGIC):
        data, name = _read_npz(path, array)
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


def _header(path: Path, stream: IO[bytes]) -> tuple[tuple[int, ...], np.dtype]:
    """Shape and dtype from a ``.npy`` header; refuses object arrays and oversized shapes."""
    fmt = np.lib.format
    try:
        version = fmt.read_magic(stream)
        read = fmt.read_array_header_1_0 if version == (1, 0) else fmt.read_array_header_2_0
        shape, _, dtype = read(stream)
    except (ValueError, SyntaxError, EOFError, TypeError) as exc:
        raise VolumeReadError(path, f"bad .npy header: {exc}") from exc
    if dtype.hasobject:
        raise VolumeReadError(path, "the array holds Python objects; it is not unpickled")
    check_memory(path, shape, dtype)
    return tuple(int(s) for s in shape), dtype


def _read_npy(path: Path) -> np.ndarray:
    with open(path, "rb") as stream:
        shape, dtype = _header(path, stream)
        offset = stream.tell()
    needed = math.prod(shape) * dtype.itemsize
    check_data_size(path, file_size(path) - offset, needed, f"{format_dims(shape)} {dtype}")
    try:
        return np.load(path, mmap_mode="r", allow_pickle=False)
    except (ValueError, OSError) as exc:
        raise VolumeReadError(path, f"cannot read the .npy data: {exc}") from exc


def _read_npz(path: Path, wanted: str | None) -> tuple[np.ndarray, str]:
    try:
        with zipfile.ZipFile(path) as archive:
            members = [m for m in archive.namelist() if m.endswith(".npy")]
            member = _pick_member(path, members, wanted)
            with archive.open(member) as stream:
                _header(path, stream)
            with archive.open(member) as stream:
                data = np.lib.format.read_array(stream, allow_pickle=False)
    except VolumeReadError:
        raise
    except (zipfile.BadZipFile, zipfile.LargeZipFile, ValueError, OSError, EOFError) as exc:
        raise VolumeReadError(path, f"cannot read the .npz archive: {exc}") from exc
    return data, member.removesuffix(".npy")


def _pick_member(path: Path, members: list[str], wanted: str | None) -> str:
    names = [m.removesuffix(".npy") for m in members]
    if wanted is not None:
        if wanted not in names:
            raise VolumeReadError(path, f"no array {wanted!r} in the archive (it has: {names})")
        return wanted + ".npy"
    if len(members) != 1:
        listed = ", ".join(names) or "none"
        raise VolumeReadError(
            path, f"the archive holds {len(members)} arrays ({listed}); pick one with array=NAME"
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
