"""Numba kernels, one module per technique; each takes arrays and scalars only.

Every kernel has the signature ``kernel(image, counts, row_start, row_stop, k, rays, data, ...)``:
it casts the pixels of block rows ``row_start .. row_stop - 1`` (block size ``k``; ``k = 1`` is a
full frame), fills each ``k × k`` block of the float32 ``image (H, W, 3)`` with its centre pixel's
colour, and writes the number of samples taken per block row into ``counts``.
"""
