"""Gradient volume by central differences (docs/rendering.md, specification §2.2).

About this technique: for every voxel the gradient of the scalar field is estimated per axis as
``0.5 * (f(i+1) - f(i-1))`` in voxel units, one-sided (``f(i+1) - f(i)`` / ``f(i) - f(i-1)``) at the
borders, and its magnitude is stored beside it. The result is one float32 array of shape
``(nz, ny, nx, 4)`` holding ``(gx, gy, gz, |g|)`` per voxel (16 bytes a voxel, the bound the
renderer's memory budget allows), laid out so that one cache line serves a sample's four values.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable

import numba
import numpy as np

#: Number of z slabs computed per kernel call, so progress can be reported in between.
_SLABS = 16


@numba.njit(parallel=True, nogil=True, cache=True)
def _gradient_slab(data, out, z_start, z_stop):  # pragma: no cover - compiled
    nz, ny, nx = data.shape
    for z in numba.prange(z_start, z_stop):
        z0 = z - 1 if z > 0 else z
        z1 = z + 1 if z < nz - 1 else z
        wz = 0.5 if (z1 - z0) == 2 else 1.0
        for y in range(ny):
            y0 = y - 1 if y > 0 else y
            y1 = y + 1 if y < ny - 1 else y
            wy = 0.5 if (y1 - y0) == 2 else 1.0
            for x in range(nx):
                x0 = x - 1 if x > 0 else x
                x1 = x + 1 if x < nx - 1 else x
                wx = 0.5 if (x1 - x0) == 2 else 1.0
                if x1 == x0:
                    wx = 0.0
                if y1 == y0:
                    wy = 0.0
                if z1 == z0:
                    wz = 0.0
                gx = wx * (np.float64(data[z, y, x1]) - np.float64(data[z, y, x0]))
                gy = wy * (np.float64(data[z, y1, x]) - np.float64(data[z, y0, x]))
                gz = wz * (np.float64(data[z1, y, x]) - np.float64(data[z0, y, x]))
                out[z, y, x, 0] = gx
                out[z, y, x, 1] = gy
                out[z, y, x, 2] = gz
                out[z, y, x, 3] = np.sqrt(gx * gx + gy * gy + gz * gz)


def compute_gradient(
    data: np.ndarray, progress: Callable[[float], None] | None = None
) -> np.ndarray:
    """Return the gradient volume of ``data[z, y, x]``.

    Parameters
    ----------
    data
        Scalar volume, any real dtype, indexed ``[z, y, x]``.
    progress
        Called with the fraction done (0..1) after each slab of slices.

    Returns
    -------
    numpy.ndarray
        float32 array ``(nz, ny, nx, 4)``: ``gx, gy, gz`` in value units per voxel and ``|g|``.
    """
    out = np.empty((*data.shape, 4), dtype=np.float32)
    nz = data.shape[0]
    bounds = np.linspace(0, nz, min(_SLABS, nz) + 1).astype(int)
    for start, stop in itertools.pairwise(bounds):
        _gradient_slab(data, out, int(start), int(stop))
        if progress is not None:
            progress(stop / nz)
    return out
