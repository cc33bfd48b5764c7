"""Headerless raw voxels, described by options or by a ``NAME_103x94x161_uint8.raw`` file name.

Options: ``shape=(x, y, z)``, ``dtype="uint16"``, ``spacing=(x, y, z)``, ``offset=`` (bytes
before the data), ``byte_order="little" | "big"`` (default: the dtype's own order where it names
one, ``>u2``, else little). The file must hold exactly ``offset + x*y*z*itemsize`` bytes.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np

from volvis.io.common import (
    Decoded,
    Progress,
    check_memory,
    read_block,
    spacing_option,
)
from volvis.io.errors import VolumeReadError
from volvis.io.registry import Format

#: ``anything_<x>x<y>x<z>_<dtype>.raw``, as in the open SciVis data sets.
_NAME = re.compile(r"_(\d+)x(\d+)x(\d+)_([a-z]+[0-9]+)\.raw$", re.IGNORECASE)
_BYTE_ORDERS = {"little": "<", "<": "<", "big": ">", ">": ">", "native": "=", "=": "="}


def read_raw(
    path: Path,
    progress: Progress = None,
    *,
    shape: Any = None,
    dtype: Any = None,
    spacing: Any = None,
    offset: int = 0,
    byte_order: str | None = None,
) -> Decoded:
    """Read headerless voxels (x fastest) described by options or the file name."""
    named_shape, named_dtype = _from_name(path)
    if shape is None or dtype is None:
        if named_shape is None:
            raise VolumeReadError(
                path,
                "a raw file needs the options shape=(x, y, z) and dtype=... "
                "(or a name like NAME_256x256x128_uint8.raw)",
            )
        shape = named_shape if shape is None else shape
        dtype = named_dtype if dtype is None else dtype
    sizes = _sizes(path, shape)
    voxel_type = _dtype(path, dtype, byte_order)
    start = _offset(path, offset)
    grid = (sizes[2], sizes[1], sizes[0])
    check_memory(path, grid, voxel_type, mappable=voxel_type.isnative)
    data = read_block(path, start, voxel_type, grid, progress)
    return Decoded(
        data=data,
        spacing=spacing_option(path, spacing),
        metadata={"raw_dtype": voxel_type.str, "offset": start},
    )


def _from_name(path: Path) -> tuple[tuple[int, int, int] | None, str | None]:
    match = _NAME.search(path.name)
    if match is None:
        return None, None
    return (int(match[1]), int(match[2]), int(match[3])), match[4].lower()


def _sizes(path: Path, shape: Any) -> tuple[int, int, int]:
    if isinstance(shape, str):
        shape = re.split(r"[x×,\s]+", shape.strip())
    try:
        sizes = tuple(int(s) for s in shape)
    except (TypeError, ValueError):
        raise VolumeReadError(
            path, f"shape={shape!r} is not three whole numbers (x, y, z)"
        ) from None
    if len(sizes) != 3 or min(sizes) < 1:
        raise VolumeReadError(path, f"shape={shape!r} must be three positive numbers (x, y, z)")
    return sizes  # type: ignore[return-value]


def _dtype(path: Path, dtype: Any, byte_order: str | None) -> np.dtype:
    """The voxel type in its stored byte order: ``byte_order``, else the type's own where it
    names one (``>u2``), else little-endian."""
    try:
        voxel_type = np.dtype(dtype)
    except TypeError:
        raise VolumeReadError(path, f"dtype={dtype!r} is not a NumPy type name") from None
    if voxel_type.kind not in "iuf":
        raise VolumeReadError(path, f"dtype={dtype!r} is not an integer or float type")
    if byte_order is None:
        byte_order = "big" if voxel_type.byteorder == ">" else "little"
    order = _BYTE_ORDERS.get(str(byte_order).lower())
    if order is None:
        raise VolumeReadError(path, f"byte_order={byte_order!r} must be 'little' or 'big'")
    return voxel_type.newbyteorder(order) if voxel_type.itemsize > 1 else voxel_type


def _offset(path: Path, offset: Any) -> int:
    try:
        start = int(offset)
    except (TypeError, ValueError):
        raise VolumeReadError(path, f"offset={offset!r} is not a whole number of bytes") from None
    if start < 0:
        raise VolumeReadError(path, f"offset={start} must not be negative")
    return start


FORMAT = Format(
    key="raw",
    name="raw",
    suffixes=(".raw",),
    description="headerless raw voxels (options shape, dtype, spacing, offset, byte_order)",
    read=read_raw,
    options=("shape", "dtype", "spacing", "offset", "byte_order"),
)
