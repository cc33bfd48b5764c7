"""Projections along the ray: maximum (MIP), minimum (MinIP) and mean (X-ray-like average).

About this technique (specification §2.1.3): every ray keeps the largest (smallest, or the sum
and count) of its trilinear samples inside the volume; the pixel is grey
``(v − low) / (high − low)`` for the value window, or the background where the ray misses the
volume. MIP rays jump over blocks whose largest value cannot beat the ray's maximum so far
(MinIP: whose smallest cannot go below its minimum).
"""

from __future__ import annotations

import numba

from volvis.render.kernels.common import block_pixel, fill_block
from volvis.render.sampling import (
    cell,
    next_sample_after_block,
    sample_count,
    setup_ray,
    trilinear_cell,
)

MAXIMUM, MINIMUM, MEAN = 0, 1, 2


@numba.njit(parallel=True, nogil=True, cache=True)
def projection_kernel(
    image,
    counts,
    row_start,
    row_stop,
    k,
    rays,
    data,
    step,
    operator,
    window_low,
    window_scale,
    background,
    block_min,
    block_max,
    shift,
):  # pragma: no cover - compiled
    nz, ny, nx = data.shape
    height, width, _ = image.shape
    block_cols = (width + k - 1) // k
    for block_row in numba.prange(row_start, row_stop):
        taken = 0
        for block_col in range(block_cols):
            row, col = block_pixel(block_row, block_col, k, height, width)
            ox, oy, oz, ix, iy, iz, t_in, t_out, dx, dy, dz = setup_ray(row, col, rays, nx, ny, nz)
            n = sample_count(t_in, t_out, step)
            if n == 0:
                fill_block(
                    image, block_row, block_col, k, background[0], background[1], background[2]
                )
                continue
            best = 0.0
            total = 0.0
            s = 0
            while s < n:
                t = t_in + s * step
                x = ox + t * ix
                y = oy + t * iy
                z = oz + t * iz
                x0, wx = cell(x, nx)
                y0, wy = cell(y, ny)
                z0, wz = cell(z, nz)
                if s > 0 and operator != MEAN:
                    bx = x0 >> shift
                    by = y0 >> shift
                    bz = z0 >> shift
                    if (operator == MAXIMUM and block_max[bz, by, bx] <= best) or (
                        operator == MINIMUM and block_min[bz, by, bx] >= best
                    ):
                        s = next_sample_after_block(
                            bx, by, bz, shift, ox, oy, oz, ix, iy, iz, t_in, step, s
                        )
                        continue
                taken += 1
                value = trilinear_cell(data, x0, y0, z0, wx, wy, wz)
                if s == 0:
                    best = value
                elif operator == MAXIMUM:
                    best = max(best, value)
                elif operator == MINIMUM:
                    best = min(best, value)
                total += value
                s += 1
            if operator == MEAN:
                best = total / n
            grey = min(max((best - window_low) * window_scale, 0.0), 1.0)
            fill_block(image, block_row, block_col, k, grey, grey, grey)
        counts[block_row] = taken
