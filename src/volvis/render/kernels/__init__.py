"""Numba kernels, one module per technique; kernels take arrays and scalars only.

Each technique has a per-ray *march* function,
``march(data, ox, oy, oz, ix, iy, iz, t_in, t_out, dx, dy, dz, params) -> (r, g, b, samples)``
(index-space ray origin and direction, its interval inside the box, unit world direction, and a
tuple of the arrays and scalars the technique needs), and a parallel kernel
``kernel(image, counts, row_start, row_stop, k, rays, data, params)`` that casts block rows
``row_start .. row_stop - 1`` of the float32 ``image (H, W, 3)`` with it (block size ``k``;
``k = 1`` is a full frame) and writes the samples taken per block row into ``counts``.
"""
