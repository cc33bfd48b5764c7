"""Pre-integrated classification (``sampling.pre_integrated``): each segment between two samples
is classified from the integrals of the 1-D TF over the values it runs through. The images are
held to the float64 reference in ``test_reference_agreement``; here the table, its compiled and
NumPy classifications, and what it buys: a coarse step close to the converged image.
"""

from __future__ import annotations

import numpy as np
import pytest
from tests.render.helpers import (
    blob_volume,
    thin_bands,
    turned_composite,
)
from tests.render.reference import _segment_rgba
from tests.render.test_probe import SHAPE, X, Y, probed_constant

from volvis.model import RenderSettings, Sampling
from volvis.render.kernels.composite import classify_segment, integrals_at
from volvis.render.lut import bake_1d, bake_integrals, segment_rgba


def test_a_segment_of_one_value_is_a_sample_of_the_1d_table():
    volume = blob_volume("int16")
    tf = thin_bands(volume)
    entries = np.linspace(*volume.value_range, 4001)  # int16 blob: one entry per integer
    for step_voxels in (0.5, 1.0, 2.5):
        point = bake_1d(tf, volume, step_voxels)
        segment = segment_rgba(bake_integrals(tf, volume), entries, entries, step_voxels)
        np.testing.assert_allclose(segment, point.rgba, atol=1e-12)


def _pairs(volume, count: int = 400) -> tuple[np.ndarray, np.ndarray]:
    """Random (front, back) values over the range, a quarter of them within one entry's cell."""
    rng = np.random.default_rng(5)
    low, high = volume.value_range
    front = rng.uniform(low, high, count)
    back = rng.uniform(low, high, count)
    near = slice(0, count // 4)
    back[near] = np.clip(front[near] + rng.uniform(-0.4, 0.4, count // 4), low, high)
    return front, back


@pytest.mark.parametrize("dtype", ["uint8", "int16", "float32"])
def test_segments_match_the_reference_midpoint_rule(dtype):
    volume = blob_volume(dtype)
    tf = thin_bands(volume)
    front, back = _pairs(volume)
    settings = RenderSettings(tf1d=tf, sampling=Sampling(step_voxels=2.0))
    expected = _segment_rgba(volume, settings, front, back)
    expected[:, :3] *= expected[:, 3:]
    got = segment_rgba(bake_integrals(tf, volume), front, back, 2.0)
    assert expected[:, 3].max() > 0.3, "the pairs must cross the bands"
    # The reference's midpoint rule (1024 nodes) errs by up to 4e-4 across the whole range.
    np.testing.assert_allclose(got, expected, atol=5e-4)


def test_the_kernels_classify_segments_as_numpy_does():
    volume = blob_volume("int16")
    integrals = bake_integrals(thin_bands(volume), volume)
    table = (integrals.rgba, integrals.low, integrals.scale)
    front, back = _pairs(volume)
    compiled = np.array(
        [
            classify_segment(integrals_at(f, *table), integrals_at(b, *table), table[0], 1.5)
            for f, b in zip(front, back, strict=True)
        ]
    )
    # The kernels take the exponential from a table (within 2e-6).
    expected = segment_rgba(integrals, front, back, 1.5)
    np.testing.assert_allclose(compiled, expected, atol=4e-6)


def _bands_frame(volume, step_voxels: float, pre_integrated: bool) -> np.ndarray:
    sampling = Sampling(step_voxels=step_voxels, pre_integrated=pre_integrated)
    return turned_composite(volume, 64, thin_bands(volume), sampling)


def _rms(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a - b) ** 2)))


def test_a_coarse_pre_integrated_step_is_closer_to_the_converged_image():
    volume = blob_volume("uint8", shape_zyx=(40, 44, 48))
    converged = _bands_frame(volume, 1.0 / 32.0, pre_integrated=False)
    point = {step: _rms(_bands_frame(volume, step, False), converged) for step in (0.5, 2.0)}
    pre_2 = _rms(_bands_frame(volume, 2.0, pre_integrated=True), converged)
    assert point[2.0] > 0.05, "the bands must be thin enough for a step of 2 to miss"
    # Measured: 0.034 against 0.118 at step 2 and 0.057 at step 0.5.
    assert pre_2 < 0.5 * point[2.0]
    assert pre_2 < point[0.5]


def test_pre_integration_tends_to_point_sampling_as_the_step_shrinks():
    volume = blob_volume("uint8", shape_zyx=(40, 44, 48))
    converged = _bands_frame(volume, 1.0 / 32.0, pre_integrated=False)
    # Measured: 0.0012 at step 1/8 (point sampling: 0.011).
    assert _rms(_bands_frame(volume, 0.125, pre_integrated=True), converged) < 0.003


def test_the_probe_counts_segments_not_samples():
    # The first sample ends no segment: A = 1 − 0.8^k reaches 0.5 at the fifth sample.
    result = probed_constant(Sampling(pre_integrated=True))
    np.testing.assert_allclose(result.index_xyz, (X, Y, SHAPE[0] - 1 - 4), atol=1e-9)
