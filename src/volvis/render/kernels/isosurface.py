"""Isosurface: the first crossing of an iso value along each ray, refined and Phong-shaded.

About this technique: samples are taken front to back until one reaches the iso value; the hit
is moved back to where the straight line between that sample and the one before crosses the
value, the gradient there gives the normal, and the pixel is the iso colour shaded by Phong's
model (specification §2.2.2), drawn opaque. Blocks whose largest value is below the iso value
are jumped over. Rays without a crossing show the background.
"""

from __future__ import annotations

import numba

from volvis.render.kernels.common import block_pixel, fill_block, phong
from volvis.render.sampling import (
    cell,
    next_sample_after_block,
    sample_count,
    setup_ray,
    trilinear,
    trilinear_cell,
    trilinear_gradient,
)


@numba.njit(parallel=True, nogil=True, cache=True)
def isosurface_kernel(
    image,
    counts,
    row_start,
    row_stop,
    k,
    rays,
    data,
    grad,
    step,
    iso_value,
    colour,
    shade,
    background,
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
            r = background[0]
            g = background[1]
            b = background[2]
            s = 0
            while s < n:
                t = t_in + s * step
                x0, wx = cell(ox + t * ix, nx)
                y0, wy = cell(oy + t * iy, ny)
                z0, wz = cell(oz + t * iz, nz)
                bx = x0 >> shift
                by = y0 >> shift
                bz = z0 >> shift
                if block_max[bz, by, bx] < iso_value:
                    s = next_sample_after_block(
                        bx, by, bz, shift, ox, oy, oz, ix, iy, iz, t_in, step, s
                    )
                    continue
                taken += 1
                value = trilinear_cell(data, x0, y0, z0, wx, wy, wz)
                if value >= iso_value:
                    if s > 0:
                        t_prev = t - step
                        previous = trilinear(
                            data, ox + t_prev * ix, oy + t_prev * iy, oz + t_prev * iz
                        )
                        t = t_prev + step * (iso_value - previous) / (value - previous)
                    gx, gy, gz, gm = trilinear_gradient(grad, ox + t * ix, oy + t * iy, oz + t * iz)
                    intensity = phong(gx, gy, gz, dx, dy, dz, rays, shade)
                    r = min(max(intensity * colour[0], 0.0), 1.0)
                    g = min(max(intensity * colour[1], 0.0), 1.0)
                    b = min(max(intensity * colour[2], 0.0), 1.0)
                    break
                s += 1
            fill_block(image, block_row, block_col, k, r, g, b)
        counts[block_row] = taken
