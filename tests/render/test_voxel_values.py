"""The voxel read of trilinear interpolation gives every voxel type's exact value."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from volvis.model.volume import SUPPORTED_DTYPES
from volvis.render.sampling import voxel


@numba.njit
def _read_all(flat):
    out = np.empty(flat.size)
    for i in range(flat.size):
        out[i] = voxel(flat, i)
    return out


def _samples(dtype: np.dtype) -> np.ndarray:
    """Every bit pattern of an 8-bit type; the extremes and a spread of values otherwise."""
    if dtype.itemsize == 1:
        return np.arange(256, dtype=np.uint8).view(dtype)
    if np.issubdtype(dtype, np.integer):
        info = np.iinfo(dtype)
        return np.array([info.min, -1 if info.min < 0 else 0, 0, 1, 1234, info.max], dtype=dtype)
    info = np.finfo(dtype)
    return np.array([info.min, -0.25, 0.0, info.tiny, 1.5, info.max], dtype=dtype)


@pytest.mark.parametrize("dtype", SUPPORTED_DTYPES, ids=str)
def test_compiled_voxel_reads_the_exact_value(dtype):
    flat = _samples(dtype)
    expected = flat.astype(np.float64)
    np.testing.assert_array_equal(_read_all(flat), expected)
    np.testing.assert_array_equal([voxel(flat, i) for i in range(flat.size)], expected)
