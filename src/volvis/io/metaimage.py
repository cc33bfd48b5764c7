"""MetaImage (ITK MetaIO): ``.mhd`` header with a separate data file, or ``.mha`` with LOCAL data.

The ``Key = Value`` header is parsed here; ``ElementDataFile`` is its last line. Supported:
HeaderSize (-1 = data at the end of the file), ElementByteOrderMSB, ElementType MET_*,
ElementSpacing, Offset, CompressedData (zlib, inflated with a hard cap at one channel's size,
see :mod:`volvis.io.inflate`) with CompressedDataSize. A header that claims several channels for
a file that only holds one (Teddybear.mhd) is read as one channel, with a warning.
"""

from __future__ import annotations

import math
import re
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from volvis.io.common import (
    HEADER_LIMIT_BYTES,
    Decoded,
    Progress,
    check_memory,
    data_file,
    file_size,
    finite_numbers,
    grid_shape,
    pick_per_axis,
    read_block,
    read_start,
    shape_zyx,
)
from volvis.io.errors import VolumeReadError, VolumeReadWarning
from volvis.io.inflate import InflateOverflowError, inflate
from volvis.io.registry import Format

_TYPES = {
    "MET_CHAR": "i1",
    "MET_UCHAR": "u1",
    "MET_SHORT": "i2",
    "MET_USHORT": "u2",
    "MET_INT": "i4",
    "MET_UINT": "u4",
    "MET_LONG": "i4",
    "MET_ULONG": "u4",
    "MET_LONG_LONG": "i8",
    "MET_ULONG_LONG": "u8",
    "MET_FLOAT": "f4",
    "MET_DOUBLE": "f8",
}
_FIRST_KEY = re.compile(
    rb"\s*(ObjectType|ObjectSubType|NDims|Comment|TransformType|DimSize|ElementType)\s*=",
    re.IGNORECASE,
)


def read_metaimage(path: Path, progress: Progress = None) -> Decoded:
    """Read a ``.mhd`` (separate data file) or ``.mha`` (LOCAL data) MetaImage."""
    fields, local_offset = _header(path)
    ndims = _int(path, fields, "NDims")
    dims = _ints(path, fields, "DimSize", ndims)
    dtype = _dtype(path, fields)
    axes = grid_shape(path, dims)
    shape = shape_zyx(dims, axes)
    compressed = _bool(path, fields, "CompressedData", default=False)
    check_memory(path, shape, dtype, mappable=not compressed and dtype.isnative)
    source, base = _source(path, fields, local_offset)
    if compressed:
        voxel_bytes = math.prod(dims) * dtype.itemsize
        data = _inflate(path, fields, source, base, voxel_bytes, progress).view(dtype)
    else:
        data = _read_binary(path, fields, source, base, dtype, shape, progress)
    spacing = _floats(path, fields, ("ElementSpacing", "ElementSize"), ndims, 1.0)
    origin = _floats(path, fields, ("Offset", "Origin", "Position"), ndims, 0.0)
    metadata: dict[str, Any] = {"element_type": fields["ELEMENTTYPE"][1]}
    return Decoded(
        data=data.reshape(shape),
        spacing=pick_per_axis(spacing, axes, 1.0),
        origin=pick_per_axis(origin, axes, 0.0),
        metadata=metadata,
    )


def _header(path: Path) -> tuple[dict[str, tuple[str, str]], int]:
    """``KEY -> (Key, value)`` up to ElementDataFile, and the byte offset just after it."""
    head = read_start(path, HEADER_LIMIT_BYTES)
    fields: dict[str, tuple[str, str]] = {}
    offset = 0
    while offset < len(head):
        end = head.find(b"\n", offset)
        end = len(head) if end < 0 else end + 1
        line = head[offset:end].decode("latin-1").strip()
        offset = end
        if not line:
            continue
        key, equals, value = line.partition("=")
        if not equals or not key.strip():
            what = "not a MetaImage header" if not fields else "a header line is not Key = Value"
            raise VolumeReadError(path, f"{what}: {line[:60]!r}")
        fields[key.strip().upper()] = (key.strip(), value.strip())
        if key.strip().upper() == "ELEMENTDATAFILE":
            return fields, offset
    raise VolumeReadError(path, "the MetaImage header has no ElementDataFile line")


def _get(path: Path, fields: dict[str, tuple[str, str]], key: str) -> str:
    if key.upper() not in fields:
        raise VolumeReadError(path, f"the MetaImage header has no {key}")
    return fields[key.upper()][1]


def _int(path: Path, fields: dict[str, tuple[str, str]], key: str) -> int:
    value = _get(path, fields, key)
    try:
        return int(value)
    except ValueError:
        raise VolumeReadError(path, f"{key} = {value[:40]!r} is not a whole number") from None


def _ints(path: Path, fields: dict[str, tuple[str, str]], key: str, count: int) -> list[int]:
    value = _get(path, fields, key)
    try:
        numbers = [int(v) for v in value.split()]
    except ValueError:
        raise VolumeReadError(path, f"{key} = {value[:60]!r} is not whole numbers") from None
    if len(numbers) != count:
        raise VolumeReadError(path, f"{key} = {value[:60]!r} needs {count} numbers (NDims)")
    return numbers


def _floats(
    path: Path,
    fields: dict[str, tuple[str, str]],
    keys: tuple[str, ...],
    count: int,
    default: float,
) -> list[float]:
    """The first of ``keys`` present, as ``count`` finite numbers; ``default`` when none is."""
    for key in keys:
        if key.upper() in fields:
            value = fields[key.upper()][1]
            return finite_numbers(path, f"{key} = {value[:60]!r}", value, count)
    return [default] * count


def _bool(path: Path, fields: dict[str, tuple[str, str]], key: str, default: bool) -> bool:
    if key.upper() not in fields:
        return default
    value = fields[key.upper()][1].lower()
    if value in ("true", "1"):
        return True
    if value in ("false", "0"):
        return False
    raise VolumeReadError(path, f"{key} = {value[:20]!r} is not True or False")


def _dtype(path: Path, fields: dict[str, tuple[str, str]]) -> np.dtype:
    name = _get(path, fields, "ElementType").upper().removesuffix("_ARRAY")
    code = _TYPES.get(name)
    if code is None:
        raise VolumeReadError(
            path, f"unknown ElementType {name[:30]!r} (expected one of {', '.join(_TYPES)})"
        )
    msb = _bool(path, fields, "ElementByteOrderMSB", default=False) or _bool(
        path, fields, "BinaryDataByteOrderMSB", default=False
    )
    return np.dtype((">" if msb else "<") + code)


def _source(path: Path, fields: dict[str, tuple[str, str]], local_offset: int) -> tuple[Path, int]:
    """The file holding the data and where, in it, the data region begins."""
    if not _bool(path, fields, "BinaryData", default=True):
        raise VolumeReadError(path, "BinaryData = False (ASCII voxels) is not supported")
    name = _get(path, fields, "ElementDataFile")
    if name.upper() == "LOCAL":
        return path, local_offset
    if name.upper().startswith("LIST") or "%" in name:
        raise VolumeReadError(
            path, f"ElementDataFile = {name[:40]!r}: lists of slice files are not supported"
        )
    return data_file(path, name, "ElementDataFile"), 0


def _int_or(path: Path, fields: dict[str, tuple[str, str]], key: str, default: int) -> int:
    return _int(path, fields, key) if key.upper() in fields else default


def _channels(
    path: Path, fields: dict[str, tuple[str, str]], available: int, voxel_bytes: int
) -> None:
    """Accept one channel; a multi-channel claim only when the data fits exactly one channel."""
    channels = _int_or(path, fields, "ElementNumberOfChannels", 1)
    if channels == 1:
        return
    if available == voxel_bytes:
        warnings.warn(
            f"{path}: the header says ElementNumberOfChannels = {channels}, but the data holds "
            f"exactly one channel ({voxel_bytes:,} bytes); reading it as one channel",
            VolumeReadWarning,
            stacklevel=5,
        )
        return
    raise VolumeReadError(
        path, f"ElementNumberOfChannels = {channels}: only scalar (1-channel) volumes can be shown"
    )


def _header_size(path: Path, fields: dict[str, tuple[str, str]]) -> int:
    """HeaderSize: bytes before the data in its file; -1: the data is at the end of the file."""
    header_size = _int_or(path, fields, "HeaderSize", 0)
    if header_size < -1:
        raise VolumeReadError(path, f"HeaderSize = {header_size} is out of range")
    return header_size


def _read_binary(
    path: Path,
    fields: dict[str, tuple[str, str]],
    source: Path,
    base: int,
    dtype: np.dtype,
    shape: tuple[int, int, int],
    progress: Progress,
) -> np.ndarray:
    header_size = _header_size(path, fields)
    region = file_size(source) - base
    needed = math.prod(shape) * dtype.itemsize
    _channels(path, fields, region - max(header_size, 0), needed)
    # HeaderSize = -1: the data is the last `needed` bytes of the file.
    skip = max(region - needed, 0) if header_size == -1 else header_size
    return read_block(source, base + skip, dtype, shape, progress, exact=header_size != -1)


def _compressed_region(
    path: Path, fields: dict[str, tuple[str, str]], source: Path, base: int
) -> tuple[int, int]:
    """Where the compressed data starts in ``source`` and its size in bytes: CompressedDataSize
    when the header gives it (it must fit the file), else the rest of the file."""
    header_size = _header_size(path, fields)
    region = file_size(source) - base - max(header_size, 0)
    declared = _int_or(path, fields, "CompressedDataSize", 0)
    if declared < 0 or declared > region:
        raise VolumeReadError(
            path,
            f"CompressedDataSize = {declared:,}, but the data file holds {max(region, 0):,} "
            "bytes of compressed data",
        )
    packed = declared or region  # 0: not given
    if header_size == -1:  # the data is the last `packed` bytes of the file
        return base + region - packed, packed
    return base + header_size, packed


def _inflate(
    path: Path,
    fields: dict[str, tuple[str, str]],
    source: Path,
    base: int,
    voxel_bytes: int,
    progress: Progress,
) -> np.ndarray:
    """Inflate zlib (or gzip) data into exactly one channel of ``voxel_bytes`` bytes."""
    start, packed = _compressed_region(path, fields, source, base)
    with open(source, "rb") as stream:
        stream.seek(start)
        try:
            raw = inflate(
                source, stream, "zlib", voxel_bytes, packed_bytes=packed, progress=progress
            )
        except InflateOverflowError:
            _channels(path, fields, voxel_bytes + 1, voxel_bytes)  # refuses several channels
            raise
    _channels(path, fields, voxel_bytes, voxel_bytes)
    return raw


def _is_metaimage(head: bytes) -> bool:
    return _FIRST_KEY.match(head) is not None


FORMAT = Format(
    key="metaimage",
    name="MetaImage",
    suffixes=(".mhd", ".mha"),
    description="ITK MetaImage, .mhd with a data file or .mha with the data inside",
    read=read_metaimage,
    magic=_is_metaimage,
)
