"""The TU Wien "Visualisierung 1" ``.dat`` format: three uint16 LE dims, then uint16 LE voxels.

The format has no magic; a file is accepted only when its size is exactly
``6 + x*y*z*2`` bytes. Spacing is not stored (1 unless the ``spacing`` option is given).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from volvis.io.common import (
    Decoded,
    Progress,
    check_memory,
    file_size,
    format_dims,
    read_into,
    spacing_option,
)
from volvis.io.errors import VolumeReadError
from volvis.io.registry import Format

HEADER_BYTES = 6
VOXEL_TYPE = np.dtype("<u2")


def read_tuwien(path: Path, progress: Progress = None, *, spacing: Any = None) -> Decoded:
    """Read a TU Wien ``.dat`` volume."""
    size = file_size(path)
    if size == 0:
        raise VolumeReadError(path, "the file is empty")
    with open(path, "rb") as stream:
        header = stream.read(HEADER_BYTES)
        if len(header) < HEADER_BYTES:
            raise VolumeReadError(path, f"truncated: the {HEADER_BYTES}-byte header is incomplete")
        sizes = [int(v) for v in np.frombuffer(header, dtype="<u2")]
        if min(sizes) == 0:
            raise VolumeReadError(path, f"not a TU Wien .dat file: dims {format_dims(sizes)}")
        grid = (sizes[2], sizes[1], sizes[0])
        needed = math.prod(sizes) * VOXEL_TYPE.itemsize
        if size - HEADER_BYTES != needed:  # the format's only check
            raise VolumeReadError(
                path,
                f"the dims in the first 6 bytes ({format_dims(sizes)}) need {needed:,} bytes of "
                f"uint16 voxels, but {size - HEADER_BYTES:,} follow: the file is truncated or "
                "not a TU Wien .dat volume",
            )
        check_memory(path, grid, VOXEL_TYPE)
        data = read_into(path, stream, VOXEL_TYPE, grid, progress)
    return Decoded(data=data, spacing=spacing_option(path, spacing))


FORMAT = Format(
    key="tuwien",
    name="TU Wien dat",
    suffixes=(".dat",),
    description="TU Wien .dat: three uint16 dims, then uint16 voxels (option spacing)",
    read=read_tuwien,
    options=("spacing",),
)
