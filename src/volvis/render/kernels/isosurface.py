"""Isosurface: the first crossing of an iso value along each ray, refined and Phong-shaded.

About this technique: samples are taken front to back until one reaches the iso value; the hit
is moved back to where the straight line between that sample and the one before crosses the
value, the gradient there gives the normal, and the pixel is the iso colour shaded by Phong's
model (specification §2.2.2), drawn opaque. Blocks whose largest value is below the iso value
are jumped over. Rays without a crossing show the background.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from volvis.render.kernels.cast import cast_row, cast_slot, frame_slots
from volvis.render.kernels.common import phong
from volvis.render.sampling import (
    FASTMATH,
    first_sample,
    inner_cell,
    next_segment,
    octant,
    reciprocals,
    sample_count,
    trilinear,
    trilinear_cell,
    trilinear_gradient,
    walk_start,
)


class IsosurfaceParams(NamedTuple):
    """What an isosurface march reads besides the voxels (built by ``arguments``)."""

    gradient: np.ndarray
    """Flat float32 gradient volume ``[z, y, x, (gx, gy, gz, |g|)]``."""
    step: float
    """Distance between samples, world units."""
    iso_value: float
    colour: np.ndarray
    """float64 (r, g, b) of the surface before shading."""
    shade: np.ndarray
    """Phong's constants (a one-element ``common.SHADE`` array)."""
    leaps: np.ndarray
    """Leap maps per octant of the blocks whose largest value is below the iso value."""
    shift: int
    """Blocks of the leap maps are ``2**shift`` cells a side."""


@numba.njit(cache=True, fastmath=FASTMATH)
def march_isosurface(
    grid, ox, oy, oz, ix, iy, iz, t_in, t_out, t_first, stop, dx, dy, dz, params, hint
):  # pragma: no cover
    """The first iso crossing of one ray; ``params`` is an :class:`IsosurfaceParams`."""
    grad, step, iso_value, colour = params.gradient, params.step, params.iso_value, params.colour
    shift = params.shift
    nx, ny, nz = grid.nx, grid.ny, grid.nz
    n = sample_count(t_in, t_out, step)
    taken = 0
    if n == 0:
        return 0.0, 0.0, 0.0, 0.0, taken, hint
    inv_step = 1.0 / step
    rx, ry, rz = reciprocals(ix, iy, iz)
    s = first_sample(t_first, t_in, inv_step)
    t_start = t_in + s * step
    walk = walk_start(ox, oy, oz, ix, iy, iz, rx, ry, rz, t_start, nx, ny, nz, shift)
    ray = (ox, oy, oz, ix, iy, iz, rx, ry, rz, t_in)
    ahead = params.leaps[octant(ix, iy, iz)]
    while s < n:
        s, s_end, walk = next_segment(walk, ahead, s, n, ray, step, inv_step, (nx, ny, nz), shift)
        t = t_in + s * step
        x, y, z = ox + t * ix, oy + t * iy, oz + t * iz
        for k in range(s, s_end):
            taken += 1
            x0, wx = inner_cell(x, nx)
            y0, wy = inner_cell(y, ny)
            z0, wz = inner_cell(z, nz)
            x += ix * step
            y += iy * step
            z += iz * step
            value = trilinear_cell(grid, x0, y0, z0, wx, wy, wz)
            if value >= iso_value:
                t = t_in + k * step
                if k > 0:
                    t_prev = t - step
                    previous = trilinear(grid, ox + t_prev * ix, oy + t_prev * iy, oz + t_prev * iz)
                    t = t_prev + step * (iso_value - previous) / (value - previous)
                gx, gy, gz, _ = trilinear_gradient(
                    grad, grid, ox + t * ix, oy + t * iy, oz + t * iz
                )
                intensity = phong(gx, gy, gz, dx, dy, dz, params.shade[0])
                return (
                    min(max(intensity * colour[0], 0.0), 1.0),
                    min(max(intensity * colour[1], 0.0), 1.0),
                    min(max(intensity * colour[2], 0.0), 1.0),
                    1.0,
                    taken,
                    hint,
                )
        s = s_end
    return 0.0, 0.0, 0.0, 0.0, taken, hint


@numba.njit(cache=True, fastmath=FASTMATH)
def isosurface_row(image, block_row, view, grid, params):  # pragma: no cover - compiled
    """Isosurface: casts one block row (see ``cast_row``)."""
    return cast_row(image, block_row, view, grid, march_isosurface, params)


@numba.njit(parallel=True, nogil=True, cache=True, fastmath=FASTMATH)
def isosurface_kernel(image, counts, frame, grid, params):  # pragma: no cover
    """Isosurface kernel: casts the block rows of ``frame`` (see ``cast_slot``)."""
    for slot in numba.prange(frame_slots(frame)):
        cast_slot(image, counts, frame, slot, grid, isosurface_row, params)
