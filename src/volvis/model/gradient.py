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

The passes are compiled with Numba. Until they are compiled for a voxel type (a front end's
first volume of that type compiles them in another process), :func:`uncompiled` makes them run
in NumPy instead, a few times slower, with the same float64 differences, sum order and float32
rounding, so the values are the same to the bit.
"""

from __future__ import annotations

import contextlib
import contextvars
import itertools
from collections.abc import Callable, Iterator

import numba
import numpy as np

#: Bytes a voxel of the gradient volume takes: ``(gx, gy, gz, |g|)`` in float32.
GRADIENT_BYTES_PER_VOXEL = 16
#: Number of z slabs computed per kernel call, so progress can be reported in between.
_SLABS = 16
#: Voxels the NumPy passes take at a time (bounds their float64 temporaries to about 0.3 GB).
_NUMPY_VOXELS = 1 << 22
#: Whether the passes run in NumPy in this context (:func:`uncompiled`).
_IN_NUMPY: contextvars.ContextVar[bool] = contextvars.ContextVar("in_numpy", default=False)


@contextlib.contextmanager
def uncompiled() -> Iterator[None]:
    """Within the block (in this thread or context), the passes run in NumPy, not compiled."""
    token = _IN_NUMPY.set(True)
    try:
        yield
    finally:
        _IN_NUMPY.reset(token)


def _numpy_differences(data: np.ndarray, indices: tuple[np.ndarray, ...]) -> tuple:
    """``(gx, gy, gz)`` float64 at the voxels ``indices`` (z, y, x index arrays, an open grid),
    as :func:`_voxel_gradient` finds them."""
    parts = []
    for axis in (2, 1, 0):
        index, n = indices[axis], data.shape[axis]
        low, high = np.maximum(index - 1, 0), np.minimum(index + 1, n - 1)
        weight = np.where(high == low, 0.0, np.where(high - low == 2, 0.5, 1.0))
        ends = [list(indices), list(indices)]
        ends[0][axis], ends[1][axis] = high, low
        shape = [1, 1, 1]
        shape[axis] = len(index)
        upper = data[np.ix_(*ends[0])].astype(np.float64)
        lower = data[np.ix_(*ends[1])].astype(np.float64)
        parts.append(weight.reshape(shape) * (upper - lower))
    return tuple(parts)


def _numpy_chunks(shape: tuple[int, ...], stride: int = 1) -> Iterator[tuple[np.ndarray, ...]]:
    """Open-grid index arrays (z, y, x) of every ``stride``-th voxel, a run of z at a time."""
    ys, xs = np.arange(0, shape[1], stride), np.arange(0, shape[2], stride)
    zs = np.arange(0, shape[0], stride)
    per_chunk = max(1, _NUMPY_VOXELS // max(1, len(ys) * len(xs)))
    for start in range(0, len(zs), per_chunk):
        yield zs[start : start + per_chunk], ys, xs


def _magnitude(gx, gy, gz) -> np.ndarray:
    return np.sqrt(gx * gx + gy * gy + gz * gz)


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
    if not _IN_NUMPY.get():
        _strided_magnitudes(data, stride, out)
        return out
    done = 0
    for indices in _numpy_chunks(data.shape, stride):
        out[done : done + len(indices[0])] = _magnitude(*_numpy_differences(data, indices))
        done += len(indices[0])
    return out


def max_gradient_magnitude(data: np.ndarray) -> float:
    """The largest ``|g|`` of :func:`compute_gradient`'s volume (the same float32 value),
    found without storing the gradient volume."""
    if not data.size:
        return 0.0
    if _IN_NUMPY.get():
        return max(
            float(_magnitude(*_numpy_differences(data, indices)).astype(np.float32).max())
            for indices in _numpy_chunks(data.shape)
        )
    largest = np.zeros(data.shape[0], dtype=np.float32)
    _largest_magnitudes(data, largest)
    return float(largest.max())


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
    if _IN_NUMPY.get():
        for zs, ys, xs in _numpy_chunks(data.shape):
            gx, gy, gz = _numpy_differences(data, (zs, ys, xs))
            slab = out[zs[0] : zs[-1] + 1]
            slab[..., 0], slab[..., 1], slab[..., 2] = gx, gy, gz
            slab[..., 3] = _magnitude(gx, gy, gz)
            if progress is not None:
                progress((zs[-1] + 1) / nz)
        return out
    bounds = np.linspace(0, nz, min(_SLABS, nz) + 1).astype(int)
    for start, stop in itertools.pairwise(bounds):
        _gradient_slab(data, out, int(start), int(stop))
        if progress is not None:
            progress(stop / nz)
    return out
