"""A volume from a ``dask.array``: any lazily computed or chunked array (a simulation's output,
an image stack in another store, ``ome-zarr``'s own arrays), of any size.

The array is level 0 of a pyramid whose coarser levels are computed lazily, each the one before
halved block by block (``analysis.downsample.halve`` on even-sized blocks, so they equal the
whole level halved), until the largest axis fits :data:`TOP_VOXELS`; or the caller gives the
levels. Like an OME-Zarr store (``volvis.io.omezarr``) the volume holds one level in memory:
level 0 when it fits the memory budget, else the finest level within a quarter of it and
``omezarr.OVERVIEW_BYTES``; frames read finer levels in bricks, computing the blocks they cover.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from volvis.analysis.downsample import halve
from volvis.io.omezarr import MIN_BRICK_BUDGET_BYTES, OVERVIEW_BYTES, OVERVIEW_SHARE
from volvis.model.memory import memory_budget_bytes
from volvis.model.pyramid import Pyramid, PyramidLevel
from volvis.model.volume import SUPPORTED_DTYPES, Volume

#: Coarser levels are made until the largest axis has at most this many voxels.
TOP_VOXELS = 64
#: The blocks of a level that is halved lazily (an even edge: blocks halve independently).
BLOCK_VOXELS = 128


class DaskRegions:
    """Reads boxes of the levels of a pyramid of dask arrays (``Pyramid.read``)."""

    def __init__(self, levels: Sequence[Any]) -> None:
        self.levels = list(levels)

    def __call__(
        self, level: int, start_zyx: tuple[int, int, int], stop_zyx: tuple[int, int, int]
    ) -> np.ndarray:
        box = tuple(slice(a, b) for a, b in zip(start_zyx, stop_zyx, strict=True))
        return np.ascontiguousarray(self.levels[level][box].compute())


def halved_levels(array: Any) -> list[Any]:
    """``array`` and its coarser levels, each the one before halved, lazily."""
    levels = [array]
    while max(levels[-1].shape) > TOP_VOXELS and min(levels[-1].shape) > 1:
        finer = levels[-1].rechunk(tuple(min(BLOCK_VOXELS, n) for n in levels[-1].shape))
        chunks = tuple(tuple(-(-c // 2) for c in axis) for axis in finer.chunks)
        levels.append(finer.map_blocks(halve, chunks=chunks, dtype=finer.dtype))
    return levels


def volume_from_dask(
    array: Any,
    spacing: Sequence[float] = (1.0, 1.0, 1.0),
    origin: Sequence[float] = (0.0, 0.0, 0.0),
    *,
    name: str = "dask array",
    levels: Sequence[Any] | None = None,
    level_policy: int | None = None,
    value_range: tuple[float, float] | None = None,
) -> Volume:
    """A :class:`~volvis.model.Volume` of the 3-D dask array ``array`` (``[z, y, x]``).

    Parameters
    ----------
    array
        Level 0, a ``dask.array.Array`` of a supported voxel type.
    spacing, origin
        Level 0's voxel size and the position of its voxel 0, along (x, y, z).
    name
        Shown in titles and scenes.
    levels
        The coarser levels, finest first, each half the one before (default: made lazily,
        :func:`halved_levels`).
    level_policy
        The level frames read (None: chosen per frame by the size of a voxel on screen).
    value_range
        The smallest and largest value of level 0 (default: computed in one pass).

    Raises
    ------
    ValueError
        The array is not 3-D or of an unsupported type, or the levels do not halve.
    """
    if array.ndim != 3 or np.dtype(array.dtype) not in SUPPORTED_DTYPES:
        raise ValueError(f"a volume needs a 3-D array of a supported type, got {array.dtype}"
                         f" {array.shape}")  # fmt: skip
    pyramid_levels = [array, *levels] if levels is not None else halved_levels(array)
    grids = _grids(pyramid_levels, spacing, origin)
    budget = memory_budget_bytes() or sum(grid.voxels for grid in grids) * array.dtype.itemsize
    itemsize = np.dtype(array.dtype).itemsize
    sizes = [grid.voxels * itemsize for grid in grids]
    if sizes[0] <= budget:
        held = 0
    else:
        limit = min(budget * OVERVIEW_SHARE, OVERVIEW_BYTES)
        held = next((n for n, size in enumerate(sizes) if size <= limit), len(grids) - 1)
    data = np.asarray(pyramid_levels[held].compute())
    if value_range is None:
        import dask

        low, high = dask.compute(array.min(), array.max())
        value_range = (float(low), float(high))
    pyramid = Pyramid(
        levels=tuple(grids), dtype=array.dtype, value_range=value_range,
        read=DaskRegions(pyramid_levels), source=name, level_policy=level_policy,
        budget_bytes=max(MIN_BRICK_BUDGET_BYTES, budget - data.nbytes),
    )  # fmt: skip
    spacing_held, origin_held = grids[held].spacing, grids[held].origin
    return Volume(data, spacing_held, origin_held, name=name, pyramid=pyramid, pyramid_level=held)


def _grids(
    levels: Sequence[Any], spacing: Sequence[float], origin: Sequence[float]
) -> list[PyramidLevel]:
    """Each level's grid: a level ``f`` times coarser than level 0 has ``f`` times its spacing
    and its voxel 0 at the centre of level 0's first ``f`` voxels."""
    grids = []
    for number, level in enumerate(levels):
        if level.ndim != 3:
            raise ValueError(f"level {number} is not 3-D: {level.shape}")
        expected = [math.ceil(n / 2**number) for n in levels[0].shape]
        if list(level.shape) != expected:
            raise ValueError(f"level {number} has shape {level.shape}, not {tuple(expected)}")
        factor = float(2**number)
        chunk = tuple(int(axis[0]) for axis in level.chunks)
        grids.append(
            PyramidLevel(
                tuple(int(n) for n in level.shape),
                tuple(float(s) * factor for s in spacing),
                tuple(float(o) + (factor - 1) / 2 * float(s) for o, s in zip(origin, spacing,
                                                                            strict=True)),
                chunk,
            )
        )  # fmt: skip
    return grids
