"""Where each ray can first meet a block it must sample: a per-frame depth pre-pass.

About this technique: instead of walking every ray from the volume's face through the empty
blocks in front of the visible ones (the block walk of ``sampling``), the blocks that must be
sampled are projected onto the image once per frame, and every ray slot (the centre pixel of a
k×k block, k = 1 for a full frame) keeps the smallest ``t_near`` of the blocks whose projected
bounding rectangle covers it. ``t_near`` is a lower bound of the ray parameter at which any ray
meets the block (orthographic: the smallest depth of its eight corners; perspective: the distance
from the eye to the box), so the samples before it lie in skippable blocks and a ray may start
there; a slot that no block covers sees only skippable blocks and shows the background. This is
the bounding-geometry pass of GPU ray casters done on the CPU.

A block is left out when every neighbour a ray could enter it from (towards the viewer, through
a face, edge or corner) must be sampled too: the first block a ray meets always has an empty (or
outside) neighbour on its way in, and any block it passes before covers its pixel with a smaller
``t_near``. The result is conservative, never exact: rays still walk from their start.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from volvis.render.sampling import parallel_rays

#: Columns of a footprint row: first and last slot column, first and last slot row, t_near.
_FIRST_COL, _LAST_COL, _FIRST_ROW, _LAST_ROW, _T_NEAR = range(5)
_FOOTPRINT_COLUMNS = 5
#: Pixels a projected rectangle is widened by, against rounding.
_MARGIN_PX = 0.01
#: Start map of techniques without a pre-pass (one entry: every ray starts at its box entry).
NO_STARTS = np.full((1, 1), -math.inf, dtype=np.float32)
NO_STARTS.flags.writeable = False


@numba.njit(cache=True)
def _world(x, y, z, rays):  # pragma: no cover - compiled
    """World position of an index-space position."""
    centre, scale = rays.centre_index, rays.inverse_spacing
    return (x - centre.x) / scale.x, (y - centre.y) / scale.y, (z - centre.z) / scale.z


@numba.njit(cache=True)
def _entry_side(low, high, eye, direction, parallel):  # pragma: no cover - compiled
    """From which side rays enter the slab [low, high] of one axis: −1 (its low face), +1 (its
    high face) or 0 (none enters through its faces). Parallel rays go along ``direction``;
    otherwise they leave the ``eye`` (a ray from inside the slab never enters it)."""
    if parallel:
        return -1 if direction > 0.0 else (1 if direction < 0.0 else 0)
    return -1 if eye < low else (1 if eye > high else 0)


@numba.njit(cache=True)
def _hidden(leaps, bz, by, bx, sides):  # pragma: no cover - compiled
    """Whether every block a ray could come from into block (bz, by, bx) must be sampled."""
    nbz, nby, nbx = leaps.shape
    sz, sy, sx = sides
    if sx == 0 and sy == 0 and sz == 0:
        return False
    for cz in range(2 if sz != 0 else 1):
        for cy in range(2 if sy != 0 else 1):
            for cx in range(2 if sx != 0 else 1):
                if cx + cy + cz == 0:
                    continue
                z, y, x = bz + cz * sz, by + cy * sy, bx + cx * sx
                if not (0 <= z < nbz and 0 <= y < nby and 0 <= x < nbx):
                    return False
                if leaps[z, y, x] != 0:
                    return False
    return True


@numba.njit(cache=True)
def _slot_range(low_px, high_px, k, pixels, slots):  # pragma: no cover - compiled
    """Slots whose ray pixel ``min(slot·k + k // 2, pixels − 1)`` lies in [low_px, high_px];
    (first, last), empty when first > last."""
    first = max(0, int(math.ceil((low_px - _MARGIN_PX - k // 2) / k)))
    last = min(slots - 1, int(math.floor((high_px + _MARGIN_PX - k // 2) / k)))
    if low_px - _MARGIN_PX <= pixels - 1 <= high_px + _MARGIN_PX:
        last = slots - 1
    return first, last


@numba.njit(cache=True)
def _project(wx, wy, wz, rays):  # pragma: no cover - compiled
    """Pixel (column, row) of a world point seen from the eye of perspective rays, and whether
    the point lies in front of the eye."""
    eye, view, first = rays.origin, rays.view_direction, rays.direction  # first: pixel (0, 0)'s ray
    rx, ry, rz = wx - eye.x, wy - eye.y, wz - eye.z
    depth = rx * view.x + ry * view.y + rz * view.z
    if depth <= 1e-9:
        return 0.0, 0.0, False
    scale = (first.x * view.x + first.y * view.y + first.z * view.z) / depth
    px, py, pz = rx * scale - first.x, ry * scale - first.y, rz * scale - first.z
    return (
        _along(px, py, pz, rays.direction_per_column),
        _along(px, py, pz, rays.direction_per_row),
        True,
    )


@numba.njit(cache=True)
def _along(x, y, z, unit):  # pragma: no cover - compiled
    """Coordinate of (x, y, z) in units of the vector ``unit`` (a pixel step)."""
    vx, vy, vz = unit.x, unit.y, unit.z
    return (x * vx + y * vy + z * vz) / (vx * vx + vy * vy + vz * vz)


@numba.njit(cache=True)
def _linear_range(base, extents, vx, vy, vz):  # pragma: no cover - compiled
    """Smallest and largest of ``base + e · v`` over the box ``e ∈ [0, extents]``."""
    low = base + min(0.0, extents[0] * vx) + min(0.0, extents[1] * vy) + min(0.0, extents[2] * vz)
    high = base + max(0.0, extents[0] * vx) + max(0.0, extents[1] * vy) + max(0.0, extents[2] * vz)
    return low, high


@numba.njit(cache=True)
def _pixel_range(rx, ry, rz, extents, unit):  # pragma: no cover - compiled
    """Orthographic: smallest and largest coordinate in units of the pixel step ``unit`` over
    the box ``(rx, ry, rz) + [0, extents]`` (relative to pixel 0)."""
    vx, vy, vz = unit.x, unit.y, unit.z
    scale = 1.0 / (vx * vx + vy * vy + vz * vz)
    return _linear_range(_along(rx, ry, rz, unit), extents, vx * scale, vy * scale, vz * scale)


@numba.njit(cache=True)
def _footprint(wlo, whi, rays, parallel):  # pragma: no cover - compiled
    """Column range, row range (pixels) and t_near of the world box [wlo, whi]; the ranges are
    infinite when part of the box lies behind the eye."""
    if parallel:
        # Orthographic: column, row and depth are linear in the position.
        origin, view = rays.origin, rays.view_direction
        rx, ry, rz = wlo[0] - origin.x, wlo[1] - origin.y, wlo[2] - origin.z
        extents = (whi[0] - wlo[0], whi[1] - wlo[1], whi[2] - wlo[2])
        col_lo, col_hi = _pixel_range(rx, ry, rz, extents, rays.origin_per_column)
        row_lo, row_hi = _pixel_range(rx, ry, rz, extents, rays.origin_per_row)
        depth = rx * view.x + ry * view.y + rz * view.z
        t_near = _linear_range(depth, extents, view.x, view.y, view.z)[0]
        return col_lo, col_hi, row_lo, row_hi, t_near
    col_lo, col_hi, row_lo, row_hi = math.inf, -math.inf, math.inf, -math.inf
    for corner in range(8):
        col, row, in_front = _project(
            whi[0] if corner & 1 else wlo[0],
            whi[1] if corner & 2 else wlo[1],
            whi[2] if corner & 4 else wlo[2],
            rays,
        )
        if not in_front:
            col_lo, col_hi, row_lo, row_hi = -math.inf, math.inf, -math.inf, math.inf
            break
        col_lo, col_hi = min(col_lo, col), max(col_hi, col)
        row_lo, row_hi = min(row_lo, row), max(row_hi, row)
    eye = rays.origin
    t_near = math.sqrt(
        _box_distance(wlo[0], whi[0], eye.x) ** 2
        + _box_distance(wlo[1], whi[1], eye.y) ** 2
        + _box_distance(wlo[2], whi[2], eye.z) ** 2
    )
    return col_lo, col_hi, row_lo, row_hi, t_near


@numba.njit(cache=True)
def _box_distance(low, high, eye):  # pragma: no cover - compiled
    """Distance along one axis from ``eye`` to the interval [low, high]."""
    return max(low - eye, 0.0, eye - high)


@numba.njit(cache=True)
def _block_low(b, size, box_lower):  # pragma: no cover - compiled
    """Lowest index-space coordinate of block ``b`` along an axis; the first block reaches down
    to the rays' box where that starts before the grid (a coarser level of detail's does:
    ``levels.at_level``)."""
    return float(b * size) if b > 0 else min(0.0, box_lower)


@numba.njit(cache=True)
def _block_high(b, size, n, box_upper):  # pragma: no cover - compiled
    """Highest index-space coordinate of block ``b`` along an axis of ``n`` voxels; the last
    block reaches up to the rays' box where that ends beyond the grid."""
    high = (b + 1) * size
    return float(high) if high < n - 1 else max(float(n - 1), box_upper)


@numba.njit(parallel=True, nogil=True, cache=True)
def _footprints(leaps, shift, grid_xyz, rays, k, width, height, out, counts):  # pragma: no cover
    """Rows ``0 .. counts[bz] − 1`` of ``out[bz]``: the slot footprints of the blocks of block
    slab ``bz`` that must be sampled and are neither hidden (see the module notes) nor off the
    image; ``rays`` is the one-element ``RAYS`` array."""
    for bz in numba.prange(leaps.shape[0]):
        counts[bz] = _slab_footprints(leaps, bz, shift, grid_xyz, rays, k, width, height, out[bz])


@numba.njit(nogil=True, cache=True)
def _slab_footprints(
    leaps, bz, shift, grid_xyz, ray_array, k, width, height, out
):  # pragma: no cover - compiled
    """Block slab ``bz`` of ``_footprints``: fills rows of ``out``, returns how many.

    (A function of its own: a record read in a parallel loop's body would be hoisted out of
    it, and Numba's parallel loops take no records.)"""
    rays = ray_array[0]
    _nbz, nby, nbx = leaps.shape
    nx, ny, nz = grid_xyz
    parallel = parallel_rays(rays)
    slot_cols, slot_rows = -(-width // k), -(-height // k)
    size = 1 << shift
    count = 0
    for by in range(nby):
        for bx in range(nbx):
            if leaps[bz, by, bx] != 0:
                continue
            wlo = _world(
                _block_low(bx, size, rays.box_lower.x),
                _block_low(by, size, rays.box_lower.y),
                _block_low(bz, size, rays.box_lower.z),
                rays,
            )
            whi = _world(
                _block_high(bx, size, nx, rays.box_upper.x),
                _block_high(by, size, ny, rays.box_upper.y),
                _block_high(bz, size, nz, rays.box_upper.z),
                rays,
            )
            eye, direction = rays.origin, rays.direction
            sides = (
                _entry_side(wlo[2], whi[2], eye.z, direction.z, parallel),
                _entry_side(wlo[1], whi[1], eye.y, direction.y, parallel),
                _entry_side(wlo[0], whi[0], eye.x, direction.x, parallel),
            )
            if _hidden(leaps, bz, by, bx, sides):
                continue
            col_lo, col_hi, row_lo, row_hi, t_near = _footprint(wlo, whi, rays, parallel)
            first_col, last_col = _slot_range(col_lo, col_hi, k, width, slot_cols)
            first_row, last_row = _slot_range(row_lo, row_hi, k, height, slot_rows)
            if first_row > last_row or first_col > last_col:
                continue
            out[count, _FIRST_COL] = first_col
            out[count, _LAST_COL] = last_col
            out[count, _FIRST_ROW] = first_row
            out[count, _LAST_ROW] = last_row
            out[count, _T_NEAR] = t_near
            count += 1
    return count


@numba.njit(parallel=True, nogil=True, cache=True)
def _raster(footprints, counts, starts, bands):  # pragma: no cover - compiled
    """Lower ``starts`` to each footprint's t_near over its slots, ``bands`` row bands at once."""
    rows = starts.shape[0]
    for band in numba.prange(bands):
        band_lo = band * rows // bands
        band_hi = (band + 1) * rows // bands
        for slab in range(footprints.shape[0]):
            for f in range(counts[slab]):
                footprint = footprints[slab, f]
                first_row = max(band_lo, int(footprint[_FIRST_ROW]))
                last_row = min(band_hi - 1, int(footprint[_LAST_ROW]))
                first_col, last_col = int(footprint[_FIRST_COL]), int(footprint[_LAST_COL])
                # float32 halves the map's memory; lowered by far more than its rounding error.
                exact = footprint[_T_NEAR]
                t_near = np.float32(exact - 1e-5 * (abs(exact) + 1.0))
                for row in range(first_row, last_row + 1):
                    for col in range(first_col, last_col + 1):
                        starts[row, col] = min(starts[row, col], t_near)


def ray_starts(
    leaps: np.ndarray,
    shift: int,
    grid_shape_zyx: tuple[int, ...],
    rays: np.ndarray,
    k: int,
    width: int,
    height: int,
) -> np.ndarray:
    """float32 ``(ceil(height / k), ceil(width / k))``: per ray slot of ``rays`` (a ``RAYS``
    array, see ``ray_parameters``), a ray parameter before which it meets only skippable blocks
    of the leap map ``leaps`` (0 = must sample); ``inf`` where it meets none."""
    nz, ny, nx = grid_shape_zyx
    slabs = leaps.shape[0]
    footprints = np.empty((slabs, leaps[0].size, _FOOTPRINT_COLUMNS))
    counts = np.empty(slabs, dtype=np.int64)
    _footprints(leaps, shift, (nx, ny, nz), rays, k, width, height, footprints, counts)
    starts = np.full((-(-height // k), -(-width // k)), math.inf, dtype=np.float32)
    _raster(footprints, counts, starts, numba.get_num_threads())
    return starts
