"""Min/max block structure for empty-space skipping.

About this technique: the cells of the volume are grouped into blocks of ``2**shift`` cells a
side (compositing and isosurfaces use small blocks, which fit a surface closely; projections
larger ones, whose rays cross many blocks); for each block the smallest and largest voxel value
(and gradient magnitude) over all the voxels its cells touch — its own plus the one-voxel rim
that trilinear interpolation reads — is stored. Against a transfer function a block is *empty*
when no value in its range can be visible; rays jump over empty blocks, and MIP rays over blocks
that cannot raise their maximum. A leap-distance map says, per skippable block and per octant of
ray directions, the side of the largest cube of skippable blocks that starts at the block and
extends the way those rays go, so rays cross large empty regions in one step.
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


@numba.njit(nogil=True, cache=True)
def _forward_cubes(skippable, sx, sy, sz, out):  # pragma: no cover - compiled
    """``out[b]``: 0 where block b must be sampled, else the side d (≤ MAX_LEAP) of the largest
    cube of skippable blocks ``b + (i·sx, j·sy, k·sz)``, 0 ≤ i, j, k < d (blocks beyond the grid
    count as skippable). Swept against the direction, so the 7 neighbours ahead are known."""
    nz, ny, nx = skippable.shape
    for zi in range(nz):
        z = nz - 1 - zi if sz > 0 else zi
        for yi in range(ny):
            y = ny - 1 - yi if sy > 0 else yi
            for xi in range(nx):
                x = nx - 1 - xi if sx > 0 else xi
                if not skippable[z, y, x]:
                    out[z, y, x] = 0
                    continue
                side = MAX_LEAP
                for corner in range(1, 8):
                    zz = z + sz * ((corner >> 2) & 1)
                    yy = y + sy * ((corner >> 1) & 1)
                    xx = x + sx * (corner & 1)
                    if 0 <= zz < nz and 0 <= yy < ny and 0 <= xx < nx:
                        side = min(side, out[zz, yy, xx] + 1)
                out[z, y, x] = side


def octant_signs(octant: int) -> tuple[int, int, int]:
    """Direction signs (x, y, z) of an octant: bit 0, 1, 2 set where x, y, z decrease (see
    ``sampling.octant``)."""
    return tuple(-1 if octant >> axis & 1 else 1 for axis in range(3))  # type: ignore[return-value]


def leap_distances(skippable: np.ndarray) -> np.ndarray:
    """uint8 ``(8, *grid)``: per octant of ray directions (``octant_signs``), 0 where a block must
    be sampled, else the side d of the largest skippable cube from it onwards (``_forward_cubes``,
    capped at ``MAX_LEAP``)."""
    skippable = np.ascontiguousarray(skippable, dtype=bool)
    distances = np.empty((8, *skippable.shape), dtype=np.uint8)
    for octant in range(8):
        _forward_cubes(skippable, *octant_signs(octant), distances[octant])
    return distances


def coarser(leaps: np.ndarray) -> np.ndarray:
    """uint8 map of blocks twice the size: 0 where one of the 2×2×2 blocks it holds must be
    sampled (0 in ``leaps``, per octant as from ``leap_distances``), else 1."""
    must = leaps[0] == 0
    padded = np.pad(must, [(0, n % 2) for n in must.shape])
    nz, ny, nx = padded.shape
    grouped = padded.reshape(nz // 2, 2, ny // 2, 2, nx // 2, 2)
    return (~grouped.any(axis=(1, 3, 5))).astype(np.uint8)


def projection_leaps(block_values: np.ndarray, low: float, high: float) -> np.ndarray:
    """uint8 ``(8, PROJECTION_LEVELS, *grid)``: per octant, the leap distances of blocks whose
    value is at most the threshold ``low + level · (high − low) / PROJECTION_LEVELS`` (for MIP;
    MinIP negates)."""
    thresholds = low + np.arange(PROJECTION_LEVELS) * ((high - low) / PROJECTION_LEVELS)
    return np.stack([leap_distances(block_values <= t) for t in thresholds], axis=1)
