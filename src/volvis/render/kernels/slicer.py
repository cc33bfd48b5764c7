"""Slicer: one view-aligned plane through the volume centre, shifted by an offset.

About this technique (specification §2.1.2): each pixel's ray meets the plane perpendicular to
the view direction at distance ``offset`` from the centre; the trilinear sample there is drawn
grey ``(v − low) / (high − low)``, or coloured through the 1-D transfer function and laid over
the background with its opacity. Pixels whose point lies outside the volume show the background.
"""

from __future__ import annotations

import numba

from volvis.render.kernels.cast import cast_row, cast_slot, frame_slots
from volvis.render.kernels.common import grey
from volvis.render.kernels.composite import classify_1d
from volvis.render.sampling import FASTMATH, trilinear

_INSIDE = 1e-6


@numba.njit(cache=True, fastmath=FASTMATH)
def march_slice(
    grid, ox, oy, oz, ix, iy, iz, t_in, t_out, t_first, dx, dy, dz, params, hint
):  # pragma: no cover
    """params: offset, use TF, table, table low, table scale, window low, window scale,
    background, plane (view direction, index of the world origin, spacing: 9 floats), t_min."""
    offset, use_tf, table, table_low, table_scale, low, scale, background, plane, t_min = params
    nx, ny, nz = grid[1], grid[2], grid[3]
    # World position of the ray origin along the view direction, then the plane crossing.
    along = (
        (ox - plane[3]) * plane[6] * plane[0]
        + (oy - plane[4]) * plane[7] * plane[1]
        + (oz - plane[5]) * plane[8] * plane[2]
    )
    t = (offset - along) / (dx * plane[0] + dy * plane[1] + dz * plane[2])
    x = ox + t * ix
    y = oy + t * iy
    z = oz + t * iz
    inside = (
        t >= t_min
        and -_INSIDE <= x <= nx - 1 + _INSIDE
        and -_INSIDE <= y <= ny - 1 + _INSIDE
        and -_INSIDE <= z <= nz - 1 + _INSIDE
    )
    if not inside:
        return background[0], background[1], background[2], 0, hint
    value = trilinear(grid, x, y, z)
    if use_tf:
        r, g, b, a = classify_1d(value, table, table_low, table_scale)
        rest = 1.0 - a
        return r + rest * background[0], g + rest * background[1], b + rest * background[2], 1, hint
    level = grey(value, low, scale)
    return level, level, level, 1, hint


@numba.njit(cache=True, fastmath=FASTMATH)
def slice_row(image, block_row, view, data, params):  # pragma: no cover - compiled
    """Slicer: casts one block row (see ``cast_row``)."""
    return cast_row(image, block_row, view, data, march_slice, params)


@numba.njit(parallel=True, nogil=True, cache=True, fastmath=FASTMATH)
def slice_kernel(image, counts, frame, data, params):  # pragma: no cover
    """Slicer kernel: casts the block rows of ``frame`` (see ``cast_slot``)."""
    for slot in numba.prange(frame_slots(frame)):
        cast_slot(image, counts, frame, slot, data, slice_row, params)
