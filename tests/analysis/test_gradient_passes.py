"""The passes that find gradient magnitudes without storing the gradient volume agree with it
exactly, and a volume's first settings and an unshaded frame leave the gradient uncomputed."""

from __future__ import annotations

import numpy as np
import pytest

from volvis.document import first_settings
from volvis.model import RenderMode, Shading, Volume
from volvis.model.gradient import compute_gradient, max_gradient_magnitude, strided_magnitudes
from volvis.render import render

SHAPES = [(1, 5, 7), (3, 1, 4), (9, 8, 7), (2, 2, 2), (6, 11, 1)]


def _data(shape, dtype: str) -> np.ndarray:
    values = np.random.default_rng(sum(shape)).random(shape) * 200.0
    return (values - 60.0 if dtype.startswith(("int", "float")) else values).astype(dtype)


@pytest.mark.parametrize("dtype", ["uint8", "int16", "uint16", "float32", "float64"])
@pytest.mark.parametrize("shape", SHAPES, ids=str)
def test_the_largest_magnitude_is_the_gradient_volume_s(shape, dtype):
    data = _data(shape, dtype)
    assert max_gradient_magnitude(data) == float(compute_gradient(data)[..., 3].max())


@pytest.mark.parametrize("stride", [1, 2, 3])
@pytest.mark.parametrize("shape", SHAPES, ids=str)
def test_strided_magnitudes_are_the_gradient_volume_s(shape, stride):
    data = _data(shape, "int16")
    expected = compute_gradient(data)[::stride, ::stride, ::stride, 3]
    np.testing.assert_array_equal(strided_magnitudes(data, stride), expected)


def test_first_settings_and_unshaded_frames_do_not_compute_the_gradient_volume():
    data = np.zeros((12, 14, 16), dtype=np.uint8)
    data[3:9, 4:10, 5:11] = 200
    volume = Volume(data)
    settings = first_settings(volume)
    assert volume.max_gradient == float(compute_gradient(data)[..., 3].max()) > 0.0
    for mode in (RenderMode.MIP, RenderMode.COMPOSITE, RenderMode.SLICER):
        render(volume, settings.model_copy(update={"mode": mode, "shading": Shading()}))
    assert not volume.has_gradient
    render(volume, settings.model_copy(update={"mode": RenderMode.ISOSURFACE}))
    assert volume.has_gradient
