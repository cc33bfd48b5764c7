"""Min/max block structure for empty-space skipping.

About this technique: the cells of the volume are grouped into blocks of ``2**shift`` cells a
side (compositing and isosurfaces use small blocks, which fit a surface closely; projections
larger ones, whose rays cross many blocks); for each block the smallest and largest voxel value
(and gradient magnitude) over all the voxels its cells touch — its own plus the one-voxel rim
that trilinear interpolation reads — is stored. Against a transfer function a block is *empty*
when no value in its range can be visible; rays jump over empty blocks, and MIP rays over blocks
that cannot raise their maximum. A leap-distance map says, per skippable block, how far the
skippable region around it reaches (Chebyshev distance on the block grid), so rays cross large
empty regions in one step.
"""

from __future__ import annotations

import numba
import numpy as np

from volvis.render.lut import Table1D

#: Blocks of 4 cells for compositing and isosurfaces, 8 for MIP and MinIP (log2 of the size).
SURFACE_SHIFT = 2
PROJECTION_SHIFT = 3


def block_grid_shape(n_zyx: tuple[int, ...], shift: int) -> tuple[int, int, int]:
    """Number of blocks of ``2**shift`` cells along (z, y, x) for a volume of that shape."""
    size = 1 << shift
    return tuple(max(1, -(-max(n - 1, 1) // size)) for n in n_zyx)  # type: ignore[return-value]


@numba.njit(parallel=True, nogil=True, cache=True)
def _block_ranges(data, out_min, out_max, shift):  # pragma: no cover - compiled
    nz, ny, nx = data.shape
    nbz, nby, nbx = out_min.shape
    size = 1 << shift
    for bz in numba.prange(nbz):
        for by in range(nby):
            for bx in range(nbx):
                low = np.inf
                high = -np.inf
                for z in range(bz * size, min(bz * size + size, nz - 1) + 1):
                    for y in range(by * size, min(by * size + size, ny - 1) + 1):
                        for x in range(bx * size, min(bx * size + size, nx - 1) + 1):
                            v = np.float64(data[z, y, x])
                            low = min(low, v)
                            high = max(high, v)
                out_min[bz, by, bx] = low
                out_max[bz, by, bx] = high


def block_ranges(data: np.ndarray, shift: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-block (min, max) float64 arrays of a ``[z, y, x]`` array (its rim voxels included),
    blocks of ``2**shift`` cells."""
    shape = block_grid_shape(data.shape, shift)
    low, high = np.empty(shape), np.empty(shape)
    _block_ranges(data, low, high, shift)
    return low, high


def empty_blocks_1d(low: np.ndarray, high: np.ndarray, table: Table1D) -> np.ndarray:
    """uint8 mask of blocks whose whole value range maps to zero opacity in ``table``."""
    visible = np.concatenate([[0], np.cumsum(table.rgba[:, 3] > 0)])
    first = np.floor(table.index_of(low)).astype(np.int64)
    last = np.ceil(table.index_of(high)).astype(np.int64)
    return (visible[last + 1] - visible[first] == 0).astype(np.uint8)


def empty_blocks_2d(
    low: np.ndarray, high: np.ndarray, g_low: np.ndarray, g_high: np.ndarray, widgets: np.ndarray
) -> np.ndarray:
    """uint8 mask of blocks that no triangle widget (rows of ``lut.widget_rows``) can reach.

    A widget reaches values within ``r · (g − g_base)`` of its intensity at gradient magnitude
    g, so over a block it reaches at most as far as at the block's largest accepted magnitude.
    """
    reachable = np.zeros(low.shape, dtype=bool)
    for fv, r, opacity, _r, _g, _b, g_base, g_min, g_max in widgets:
        if opacity <= 0:
            continue
        half_width = r * (np.minimum(g_high, g_max) - g_base)
        reachable |= (
            (high >= fv - half_width)
            & (low <= fv + half_width)
            & (g_high >= g_min)
            & (g_low <= g_max)
        )
    return (~reachable).astype(np.uint8)


#: Largest leap distance stored (blocks); leaps are capped there.
MAX_LEAP = 31
#: Number of value thresholds of the MIP leap maps.
PROJECTION_LEVELS = 16


def _dilate(reached: np.ndarray) -> np.ndarray:
    """``reached`` grown by one block in every direction (a 3×3×3 cube)."""
    grown = reached.copy()
    for axis in range(3):
        step = grown.copy()
        head = [slice(None)] * 3
        tail = [slice(None)] * 3
        head[axis], tail[axis] = slice(1, None), slice(None, -1)
        step[tuple(head)] |= grown[tuple(tail)]
        step[tuple(tail)] |= grown[tuple(head)]
        grown = step
    return grown


def leap_distances(skippable: np.ndarray) -> np.ndarray:
    """uint8 map: 0 where a block must be sampled, else d ≥ 1 such that every block within
    Chebyshev distance d − 1 of it is skippable too (capped at ``MAX_LEAP``)."""
    distance = np.zeros(skippable.shape, dtype=np.uint8)
    reached = ~skippable
    if not reached.any():
        distance[...] = MAX_LEAP
        return distance
    for d in range(1, MAX_LEAP + 1):
        distance[~reached] = d
        if reached.all():
            break
        reached = _dilate(reached)
    return distance


def coarser(leaps: np.ndarray) -> np.ndarray:
    """uint8 map of blocks twice the size: 0 where one of the 2×2×2 blocks of ``leaps`` it holds
    must be sampled (0), else 1."""
    padded = np.pad(leaps == 0, [(0, n % 2) for n in leaps.shape])
    nz, ny, nx = padded.shape
    grouped = padded.reshape(nz // 2, 2, ny // 2, 2, nx // 2, 2)
    return (~grouped.any(axis=(1, 3, 5))).astype(np.uint8)


def projection_leaps(block_values: np.ndarray, low: float, high: float) -> np.ndarray:
    """uint8 ``(PROJECTION_LEVELS, *grid)``: leap distances of blocks whose value is at most the
    threshold ``low + level · (high − low) / PROJECTION_LEVELS`` (for MIP; MinIP negates)."""
    thresholds = low + np.arange(PROJECTION_LEVELS) * ((high - low) / PROJECTION_LEVELS)
    return np.stack([leap_distances(block_values <= t) for t in thresholds])
