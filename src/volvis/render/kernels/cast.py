"""The ray-casting loop every technique's kernel inlines.

About this technique: an image is cast block row by block row in parallel (Numba ``prange`` in
each technique's kernel, GIL released); each pixel's ray is set up from the packed camera
parameters and clipped to the volume's box, and the technique's march function turns it into a
colour. For interactive frames only the centre pixel of each ``k × k`` block is cast and its
colour fills the block (specification §2.1.5), so a frame costs about ``1/k²`` of a full one.

Each kernel is written out as ``for block_row in prange(...): counts[block_row] =
cast_row(..., march_x, params)``: a cached kernel may call jitted functions, but must not take
one as an argument, because Numba's cache index cannot store dispatcher-typed signatures
across processes.
"""

from __future__ import annotations

import numba

from volvis.render.sampling import FASTMATH, setup_ray


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def cast_row(image, block_row, k, rays, data, march, params):  # pragma: no cover - compiled
    """Cast one row of k×k blocks of ``image`` with ``march``; returns the samples taken."""
    nz, ny, nx = data.shape
    height, width, _ = image.shape
    row = min(block_row * k + k // 2, height - 1)
    taken = 0
    for block_col in range((width + k - 1) // k):
        col = min(block_col * k + k // 2, width - 1)
        ox, oy, oz, ix, iy, iz, t_in, t_out, dx, dy, dz = setup_ray(row, col, rays, nx, ny, nz)
        r, g, b, samples = march(data, ox, oy, oz, ix, iy, iz, t_in, t_out, dx, dy, dz, params)
        taken += samples
        for fill_row in range(block_row * k, min(block_row * k + k, height)):
            for fill_col in range(block_col * k, min(block_col * k + k, width)):
                image[fill_row, fill_col, 0] = r
                image[fill_row, fill_col, 1] = g
                image[fill_row, fill_col, 2] = b
    return taken
