"""Slicer: one view-aligned plane through the volume centre, shifted by an offset.

About this technique (specification §2.1.2): each pixel's ray meets the plane perpendicular to
the view direction at distance ``offset`` from the centre; the trilinear sample there is drawn
grey ``(v − low) / (high − low)``, or coloured through the 1-D transfer function and laid over
the background with its opacity. Pixels whose point lies outside the volume show the background.
"""

from __future__ import annotations

import numba

from volvis.render.kernels.common import block_pixel, fill_block
from volvis.render.kernels.composite import classify_1d
from volvis.render.sampling import setup_ray, trilinear

_INSIDE = 1e-6


@numba.njit(parallel=True, nogil=True, cache=True)
def slicer_kernel(
    image,
    counts,
    row_start,
    row_stop,
    k,
    rays,
    data,
    offset,
    use_tf,
    table,
    table_low,
    table_scale,
    window_low,
    window_scale,
    background,
):  # pragma: no cover - compiled
    nz, ny, nx = data.shape
    height, width, _ = image.shape
    block_cols = (width + k - 1) // k
    for block_row in numba.prange(row_start, row_stop):
        taken = 0
        for block_col in range(block_cols):
            row, col = block_pixel(block_row, block_col, k, height, width)
            ox, oy, oz, ix, iy, iz, t_in, t_out, dx, dy, dz = setup_ray(row, col, rays, nx, ny, nz)
            # World position of the ray origin along the view direction, then the plane crossing.
            along = (
                (ox - rays[21]) / rays[18] * rays[25]
                + (oy - rays[22]) / rays[19] * rays[26]
                + (oz - rays[23]) / rays[20] * rays[27]
            )
            facing = dx * rays[25] + dy * rays[26] + dz * rays[27]
            t = (offset - along) / facing
            x = ox + t * ix
            y = oy + t * iy
            z = oz + t * iz
            r = background[0]
            g = background[1]
            b = background[2]
            inside = (
                t >= rays[24]
                and -_INSIDE <= x <= nx - 1 + _INSIDE
                and -_INSIDE <= y <= ny - 1 + _INSIDE
                and -_INSIDE <= z <= nz - 1 + _INSIDE
            )
            if inside:
                taken += 1
                value = trilinear(data, x, y, z)
                if use_tf:
                    pr, pg, pb, a = classify_1d(value, table, table_low, table_scale)
                    r = pr + (1.0 - a) * r
                    g = pg + (1.0 - a) * g
                    b = pb + (1.0 - a) * b
                else:
                    r = g = b = min(max((value - window_low) * window_scale, 0.0), 1.0)
            fill_block(image, block_row, block_col, k, r, g, b)
        counts[block_row] = taken
