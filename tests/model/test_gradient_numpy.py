"""The gradient passes in NumPy (``gradient.uncompiled``, before the compiled ones are cached)
give the compiled passes' values to the bit."""

from __future__ import annotations

import numpy as np
import pytest

from volvis.model import gradient

SHAPES = [(1, 5, 7), (2, 3, 4), (9, 10, 11), (13, 1, 6)]
DTYPES = ["uint8", "int16", "uint16", "float32"]


def _data(shape, dtype) -> np.ndarray:
    rng = np.random.default_rng(sum(shape))
    if dtype == "float32":
        return (rng.standard_normal(shape) * 300.0).astype(np.float32)
    info = np.iinfo(dtype)
    return rng.integers(info.min, info.max, size=shape, endpoint=True).astype(dtype)


@pytest.fixture(params=[None, 17], ids=["one chunk", "many chunks"])
def chunk_voxels(request, monkeypatch):
    if request.param is not None:
        monkeypatch.setattr(gradient, "_NUMPY_VOXELS", request.param)


@pytest.mark.usefixtures("chunk_voxels")
@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("shape", SHAPES)
def test_numpy_passes_equal_the_compiled_ones_to_the_bit(shape, dtype):
    data = _data(shape, dtype)
    compiled = gradient.compute_gradient(data)
    largest = gradient.max_gradient_magnitude(data)
    strided = {n: gradient.strided_magnitudes(data, n) for n in (1, 2, 3)}
    fractions: list[float] = []
    with gradient.uncompiled():
        np.testing.assert_array_equal(gradient.compute_gradient(data, fractions.append), compiled)
        assert gradient.max_gradient_magnitude(data) == largest
        for n, expected in strided.items():
            np.testing.assert_array_equal(gradient.strided_magnitudes(data, n), expected)
    assert fractions[-1] == 1.0 and fractions == sorted(fractions)


def test_uncompiled_holds_only_within_its_block():
    data = _data((4, 4, 4), "uint8")
    with gradient.uncompiled():
        assert gradient._IN_NUMPY.get()
    assert not gradient._IN_NUMPY.get()
    assert gradient.max_gradient_magnitude(np.zeros((0, 3, 3), np.uint8)) == 0.0
    with gradient.uncompiled():
        assert gradient.max_gradient_magnitude(np.zeros((0, 3, 3), np.uint8)) == 0.0
        assert gradient.max_gradient_magnitude(data) > 0.0
