"""Cache of data derived from a volume (block ranges), kept as long as the volume lives."""

from __future__ import annotations

import threading
import weakref
from collections.abc import Callable
from typing import Any

import numpy as np

from volvis.model.gradient import GRADIENT_BYTES_PER_VOXEL, strided_magnitudes
from volvis.model.memory import SizeError, memory_budget_bytes
from volvis.model.volume import Volume
from volvis.render.sampling import GRID_DTYPES

_cache: weakref.WeakKeyDictionary[Volume, dict[str, Any]] = weakref.WeakKeyDictionary()
_lock = threading.RLock()  # derived values may be built from other derived values


def derived(volume: Volume, key: str, compute: Callable[[], Any]) -> Any:
    """Return ``compute()`` for ``volume`` under ``key``, computing it once per volume."""
    with _lock:
        entries = _cache.setdefault(volume, {})
        if key not in entries:
            entries[key] = compute()
        return entries[key]


def _widen(array: np.ndarray) -> np.ndarray:
    """``array`` with every single-voxel axis of its first three repeated to two voxels."""
    for axis in range(3):
        if array.shape[axis] == 1:
            array = np.repeat(array, 2, axis=axis)
    if array.flags.writeable:
        array.flags.writeable = False
    return array


#: The voxel types the kernels read (``sampling.GRID_DTYPES``).
KERNEL_DTYPES = GRID_DTYPES

#: The rarer voxel types, read as a wider type that holds every value exactly (fewer branches
#: in the kernels' voxel reads, fewer block-range kernels).
_WIDER = {
    np.dtype(narrow): np.dtype(wide)
    for narrow, wide in (("int8", "int16"), ("int32", "float64"), ("uint32", "float64"))
}


def kernel_dtype(dtype: np.dtype) -> np.dtype:
    """The voxel type the kernels read for volumes of ``dtype`` (one of :data:`KERNEL_DTYPES`)."""
    return _WIDER.get(np.dtype(dtype), np.dtype(dtype))


def kernel_data(volume: Volume) -> np.ndarray:
    """The voxels as the kernels read them: every axis at least two voxels long, in
    :func:`kernel_dtype` of the volume's type.

    A single-voxel axis (a 2-D image read as a volume) becomes two identical voxels one spacing
    apart, so trilinear interpolation never needs a special case. A widened copy (a rare voxel
    type or a flat axis) is kept as long as the volume lives.
    """
    dtype = kernel_dtype(volume.data.dtype)
    if min(volume.data.shape) >= 2 and dtype == volume.data.dtype:
        return volume.data
    return derived(volume, "kernel_data", lambda: _widen(volume.data.astype(dtype)))


def kernel_gradient(volume: Volume) -> np.ndarray:
    """The gradient volume widened like :func:`kernel_data`."""
    if min(volume.data.shape) >= 2:
        return volume.gradient()
    return derived(volume, "kernel_gradient", lambda: _widen(volume.gradient()))


def live_gradients(volume: Volume) -> bool:
    """Whether frames of ``volume`` work its gradient out at each sample
    (``sampling.LIVE_GRADIENT``: the same values, no memory, about twice the time of a shaded
    sample) instead of reading a gradient volume of 16 bytes a voxel: for the levels of a
    pyramid, held or read in bricks, whose memory is the budget's, and for a volume whose
    gradient volume, not yet computed, would not fit the memory budget beside it."""
    if volume.pyramid is not None:
        return True
    if volume.has_gradient:
        return False
    try:
        budget = memory_budget_bytes()
    except SizeError:
        budget = None
    return budget is not None and volume.data.size * GRADIENT_BYTES_PER_VOXEL > (
        budget - volume.nbytes
    )


def kernel_magnitudes(volume: Volume) -> np.ndarray:
    """The gradient magnitudes ``[z, y, x]`` (float32) of the voxels as the kernels read them:
    the gradient volume's channel where it is kept, else worked out (4 bytes a voxel, not
    kept)."""
    if not live_gradients(volume):
        return np.ascontiguousarray(kernel_gradient(volume)[..., 3])
    return strided_magnitudes(kernel_data(volume), 1)
