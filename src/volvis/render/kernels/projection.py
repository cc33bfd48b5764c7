"""Projections along the ray: maximum (MIP), minimum (MinIP) and mean (X-ray-like average).

About this technique (specification §2.1.3): every ray keeps the largest (smallest, or the mean)
of its trilinear samples inside the volume; the pixel is grey ``(v − low) / (high − low)`` for the
value window, or the background where the ray misses the volume. MIP rays jump over blocks
whose largest value cannot beat the ray's maximum so far (MinIP: whose smallest cannot go below
its minimum), which leaves the result unchanged.
"""

from __future__ import annotations

import math

import numba

from volvis.render.kernels.cast import cast_row
from volvis.render.kernels.common import grey
from volvis.render.sampling import (
    FASTMATH,
    cell,
    leap,
    sample_count,
    samples_before,
    trilinear_cell,
    walk_block,
    walk_next,
    walk_start,
)


@numba.njit(cache=True, fastmath=FASTMATH)
def _extreme(data, ox, oy, oz, ix, iy, iz, t_in, t_out, params, sign):  # pragma: no cover
    """Largest of ``sign * value`` along the ray, passing over blocks whose bound cannot beat it.

    Where a block can be passed over, the leap map of the highest threshold below the ray's best
    value so far says how far around it every block can be passed over too.
    """
    step, low, scale, background, blocks, leaps, level_low, level_scale, shift = params
    nz, ny, nx = data.shape
    n = sample_count(t_in, t_out, step)
    best = -math.inf
    taken = 0
    if n == 0:
        return best, n, taken
    levels = leaps.shape[0]
    walk = walk_start(ox, oy, oz, ix, iy, iz, t_in, nx, ny, nz, shift)
    s = 0
    while s < n:
        bz, by, bx, t_exit = walk_block(walk, blocks.shape)
        if blocks[bz, by, bx] <= best:
            level = min(int((best - level_low) * level_scale), levels - 1)
            if level >= 0 and leaps[level, bz, by, bx] > 1:
                s_leap = leap(
                    bx,
                    by,
                    bz,
                    leaps[level, bz, by, bx],
                    ox,
                    oy,
                    oz,
                    ix,
                    iy,
                    iz,
                    t_in,
                    step,
                    n,
                    shift,
                )
                if s_leap > s:
                    s = s_leap
                    walk = walk_start(ox, oy, oz, ix, iy, iz, t_in + s * step, nx, ny, nz, shift)
                    continue
            s = max(s, samples_before(t_exit, t_in, step, n))
            walk = walk_next(walk)
            continue
        s_end = samples_before(t_exit, t_in, step, n)
        walk = walk_next(walk)
        if s_end > s:
            taken += s_end - s
            for k in range(s, s_end):
                t = t_in + k * step
                x0, a = cell(ox + t * ix, nx)
                y0, b = cell(oy + t * iy, ny)
                z0, c = cell(oz + t * iz, nz)
                best = max(best, sign * trilinear_cell(data, x0, y0, z0, a, b, c))
            s = s_end
    return sign * best, n, taken


@numba.njit(cache=True, fastmath=FASTMATH)
def march_maximum(
    data, ox, oy, oz, ix, iy, iz, t_in, t_out, dx, dy, dz, params
):  # pragma: no cover
    """MIP. params: step, window low, window scale, background, block maxima, leap maps per
    threshold, lowest threshold, thresholds per value unit, block shift."""
    value, n, taken = _extreme(data, ox, oy, oz, ix, iy, iz, t_in, t_out, params, 1.0)
    return _grey_or_background(value, n, taken, params)


@numba.njit(cache=True, fastmath=FASTMATH)
def march_minimum(
    data, ox, oy, oz, ix, iy, iz, t_in, t_out, dx, dy, dz, params
):  # pragma: no cover
    """MinIP. params as for MIP with negated block minima and thresholds (−value is maximised)."""
    value, n, taken = _extreme(data, ox, oy, oz, ix, iy, iz, t_in, t_out, params, -1.0)
    return _grey_or_background(value, n, taken, params)


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def _grey_or_background(value, n, taken, params):  # pragma: no cover - compiled
    background = params[3]
    if n == 0:
        return background[0], background[1], background[2], 0
    level = grey(value, params[1], params[2])
    return level, level, level, taken


@numba.njit(cache=True, fastmath=FASTMATH)
def march_mean(data, ox, oy, oz, ix, iy, iz, t_in, t_out, dx, dy, dz, params):  # pragma: no cover
    """Average. params: step, window low, window scale, background."""
    step, low, scale, background = params
    nz, ny, nx = data.shape
    n = sample_count(t_in, t_out, step)
    if n == 0:
        return background[0], background[1], background[2], 0
    total = 0.0
    for s in range(n):
        t = t_in + s * step
        x0, a = cell(ox + t * ix, nx)
        y0, b = cell(oy + t * iy, ny)
        z0, c = cell(oz + t * iz, nz)
        total += trilinear_cell(data, x0, y0, z0, a, b, c)
    level = grey(total / n, low, scale)
    return level, level, level, n


@numba.njit(parallel=True, nogil=True, cache=True, fastmath=FASTMATH)
def maximum_kernel(image, counts, row_start, row_stop, k, rays, data, params):  # pragma: no cover
    """MIP kernel: casts block rows ``row_start .. row_stop - 1`` (see ``cast_row``)."""
    for block_row in numba.prange(row_start, row_stop):
        counts[block_row] = cast_row(image, block_row, k, rays, data, march_maximum, params)


@numba.njit(parallel=True, nogil=True, cache=True, fastmath=FASTMATH)
def minimum_kernel(image, counts, row_start, row_stop, k, rays, data, params):  # pragma: no cover
    """MinIP kernel: casts block rows ``row_start .. row_stop - 1`` (see ``cast_row``)."""
    for block_row in numba.prange(row_start, row_stop):
        counts[block_row] = cast_row(image, block_row, k, rays, data, march_minimum, params)


@numba.njit(parallel=True, nogil=True, cache=True, fastmath=FASTMATH)
def mean_kernel(image, counts, row_start, row_stop, k, rays, data, params):  # pragma: no cover
    """Average kernel: casts block rows ``row_start .. row_stop - 1`` (see ``cast_row``)."""
    for block_row in numba.prange(row_start, row_stop):
        counts[block_row] = cast_row(image, block_row, k, rays, data, march_mean, params)
