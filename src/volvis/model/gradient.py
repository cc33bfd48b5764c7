"""Gradient volume by central differences (docs/rendering.md, specification §2.2).

About this technique: for every voxel the gradient of the scalar field is estimated per axis as
``0.5 * (f(i+1) - f(i-1))`` in voxel units, one-sided (``f(i+1) - f(i)`` / ``f(i) - f(i-1)``) at the
borders, and its magnitude is stored beside it. The result is one float32 array of shape
``(nz, ny, nx, 4)`` holding ``(gx, gy, gz, |g|)`` per voxel (16 bytes a voxel, the bound the
renderer's memory budget allows), laid out so that one cache line serves a sample's four values.
The largest magnitude alone (the default 2-D widget's height) and the magnitudes of every n-th
voxel (the joint histogram's) are found in passes that store no more than they return
(:func:`max_gradient_magnitude`, :func:`strided_magnitudes`), so the first settings of a volume
do not allocate the gradient volume: only frames that read it do.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable

import numba
import numpy as np

#: Number of z slabs computed per kernel call, so progress can be reported in between.
_SLABS = 16


@numba.njit(inline="always", cache=True)
def _neighbours(i, n):  # pragma: no cover - compiled
    """The neighbours ``(i0, i1)`` of index ``i`` on an axis of ``n`` voxels and the weight of
    their difference: central inside, one-sided at a border, 0 on a single-voxel axis."""
    i0 = max(i - 1, 0)
    i1 = min(i + 1, n - 1)
    weight = 0.0 if i1 == i0 else (0.5 if i1 - i0 == 2 else 1.0)
    return i0, i1, weight


@numba.njit(inline="always", cache=True)
def _voxel_gradient(data, z, y, x):  # pragma: no cover - compiled
    """``(gx, gy, gz)`` at voxel ``(z, y, x)`` by central differences, float64."""
    nz, ny, nx = data.shape
    x0, x1, wx = _neighbours(x, nx)
    y0, y1, wy = _neighbours(y, ny)
    z0, z1, wz = _neighbours(z, nz)
    gx = wx * (np.float64(data[z, y, x1]) - np.float64(data[z, y, x0]))
    gy = wy * (np.float64(data[z, y1, x]) - np.float64(data[z, y0, x]))
    gz = wz * (np.float64(data[z1, y, x]) - np.float64(data[z0, y, x]))
    return gx, gy, gz


@numba.njit(parallel=True, nogil=True, cache=True)
def _gradient_slab(data, out, z_start, z_stop):  # pragma: no cover - compiled
    _nz, ny, nx = data.shape
    for z in numba.prange(z_start, z_stop):
        for y in range(ny):
            for x in range(nx):
                gx, gy, gz = _voxel_gradient(data, z, y, x)
                out[z, y, x, 0] = gx
                out[z, y, x, 1] = gy
                out[z, y, x, 2] = gz
                out[z, y, x, 3] = np.sqrt(gx * gx + gy * gy + gz * gz)


@numba.njit(parallel=True, nogil=True, cache=True)
def _largest_magnitudes(data, largest):  # pragma: no cover - compiled
    """``largest[z]``: the largest float32 gradient magnitude of slice ``z``."""
    nz, ny, nx = data.shape
    for z in numba.prange(nz):
        best = np.float32(0.0)
        for y in range(ny):
            for x in range(nx):
                gx, gy, gz = _voxel_gradient(data, z, y, x)
                best = max(best, np.float32(np.sqrt(gx * gx + gy * gy + gz * gz)))
        largest[z] = best


@numba.njit(parallel=True, nogil=True, cache=True)
def _strided_magnitudes(data, stride, out):  # pragma: no cover - compiled
    """``out[k, j, i]``: the float32 gradient magnitude of voxel ``stride × (k, j, i)``."""
    nz, ny, nx = out.shape
    for k in numba.prange(nz):
        for j in range(ny):
            for i in range(nx):
                gx, gy, gz = _voxel_gradient(data, k * stride, j * stride, i * stride)
                out[k, j, i] = np.sqrt(gx * gx + gy * gy + gz * gz)


def strided_magnitudes(data: np.ndarray, stride: int) -> np.ndarray:
    """The ``|g|`` of :func:`compute_gradient`'s volume at the voxels
    ``data[::stride, ::stride, ::stride]`` (the same float32 values), without storing the
    gradient volume."""
    out = np.empty(tuple(-(-n // stride) for n in data.shape), dtype=np.float32)
    _strided_magnitudes(data, stride, out)
    return out


def max_gradient_magnitude(data: np.ndarray) -> float:
    """The largest ``|g|`` of :func:`compute_gradient`'s volume (the same float32 value),
    found without storing the gradient volume."""
    largest = np.zeros(data.shape[0], dtype=np.float32)
    _largest_magnitudes(data, largest)
    return float(largest.max()) if len(largest) else 0.0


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
