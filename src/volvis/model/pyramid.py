"""A multiresolution volume kept in a chunked store: its levels' geometry and a reader of regions.

A :class:`Pyramid` describes every level of a store (finest first) and reads any box of voxels of
a level on demand; the store's format lives with the reader (``volvis.io``), the bricks a frame
needs and their cache with the renderer (``volvis.render.bricked``). A :class:`~volvis.model.Volume`
read from such a store holds one level in memory (``Volume.pyramid_level``) and the pyramid
beside it, so frames can read finer levels than memory holds.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

#: Reads the voxels ``[z, y, x]`` of ``level`` in the half-open box ``start_zyx`` … ``stop_zyx``.
RegionReader = Callable[[int, tuple[int, int, int], tuple[int, int, int]], np.ndarray]


@dataclass(frozen=True)
class PyramidLevel:
    """One level's grid: its voxels along (z, y, x), the physical spacing and origin along
    (x, y, z) and the store's chunk (bricks read together) along (z, y, x)."""

    shape_zyx: tuple[int, int, int]
    spacing: tuple[float, float, float]
    origin: tuple[float, float, float]
    chunk_zyx: tuple[int, int, int]

    @property
    def voxels(self) -> int:
        """Number of voxels."""
        return math.prod(self.shape_zyx)

    @property
    def diagonal(self) -> float:
        """Length of the diagonal of the box of the voxel centres, world units (as
        ``Volume.diagonal``)."""
        extent = [
            max(n - 1, 1) * s for n, s in zip(self.shape_zyx[::-1], self.spacing, strict=True)
        ]
        return float(np.linalg.norm(extent))


@dataclass(frozen=True, eq=False)
class Pyramid:
    """The levels of a store, finest first, and how to read them.

    Parameters
    ----------
    levels
        Each level's grid, finest first.
    dtype
        The voxel type every level holds.
    value_range
        The smallest and largest value of the finest level (as the store records it, else of
        the level read into memory): the value range of every frame, whatever level it reads.
    read
        The reader of regions (:data:`RegionReader`); picklable, so a worker process can read
        its own bricks.
    source
        Where the store is (for messages).
    level_policy
        The level frames read: a level number, or None to pick one per frame from the size of a
        voxel on screen (``volvis.render.bricked.frame_pyramid_level``).
    budget_bytes
        Memory the bricks a frame reads may take, with what the renderer derives from them.
    """

    levels: tuple[PyramidLevel, ...]
    dtype: np.dtype
    value_range: tuple[float, float]
    read: RegionReader
    source: str
    level_policy: int | None
    budget_bytes: int

    def __post_init__(self) -> None:
        if not self.levels:
            raise ValueError("a pyramid needs at least one level")
        if self.level_policy is not None and not 0 <= self.level_policy < len(self.levels):
            raise ValueError(
                f"level {self.level_policy}: the pyramid has levels 0 to {len(self.levels) - 1}"
            )
        if self.budget_bytes <= 0:
            raise ValueError(f"the brick budget must be positive, not {self.budget_bytes}")
        object.__setattr__(self, "dtype", np.dtype(self.dtype))

    def region(
        self, level: int, start_zyx: tuple[int, int, int], stop_zyx: tuple[int, int, int]
    ) -> np.ndarray:
        """The voxels ``[z, y, x]`` of ``level`` in the half-open box, checked for shape."""
        data = np.asarray(self.read(level, start_zyx, stop_zyx))
        expected = tuple(b - a for a, b in zip(start_zyx, stop_zyx, strict=True))
        if data.shape != expected:
            raise ValueError(
                f"{self.source}: level {level} gave {data.shape} voxels for a box of {expected}"
            )
        return data
