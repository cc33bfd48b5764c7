"""The reference's float64 gradient volume: central differences, and the model's float32 one."""

from __future__ import annotations

import numpy as np
import pytest
from tests.render.helpers import blob_volume
from tests.render.reference import reference_gradient, trilinear

from volvis.model import Volume


def test_central_differences_inside_and_one_sided_at_the_borders():
    x = np.arange(5, dtype=np.float64)
    data = np.broadcast_to(x**2, (3, 2, 5))  # f = x²: varies along x only
    gradient = reference_gradient(data)
    np.testing.assert_allclose(gradient[0, 0, :, 0], [1.0, 2.0, 4.0, 6.0, 7.0])
    np.testing.assert_allclose(gradient[..., 1:3], 0.0)
    np.testing.assert_allclose(gradient[..., 3], np.abs(gradient[..., 0]))


def test_axis_of_one_voxel_has_zero_derivative():
    data = np.arange(6, dtype=np.float64).reshape(1, 2, 3)
    gradient = reference_gradient(data)
    np.testing.assert_allclose(gradient[..., 2], 0.0)
    np.testing.assert_allclose(gradient[..., 1], 3.0)
    np.testing.assert_allclose(gradient[..., 0], 1.0)


@pytest.mark.parametrize("dtype", ["uint8", "int16", "float32"])
def test_model_gradient_matches_the_float64_reference(dtype):
    volume = blob_volume(dtype)
    expected = reference_gradient(volume.data)
    actual = volume.gradient()
    assert actual.dtype == np.float32
    assert actual.shape == (*volume.data.shape, 4)
    scale = np.abs(expected).max()
    np.testing.assert_allclose(actual, expected, rtol=1e-6, atol=1e-6 * scale)


def test_trilinear_interpolates_linear_functions_exactly_and_clamps():
    z, y, x = np.meshgrid(np.arange(3), np.arange(4), np.arange(5), indexing="ij")
    volume = Volume((2.0 * x + 3.0 * y - z).astype(np.float64))
    points = np.array([[0.25, 1.5, 0.75], [4.0, 3.0, 2.0], [-1.0, 5.0, 0.5]])
    values = trilinear(volume.data, points)
    np.testing.assert_allclose(values, [0.5 + 4.5 - 0.75, 8.0 + 9.0 - 2.0, 0.0 + 9.0 - 0.5])
