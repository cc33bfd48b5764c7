"""Jittered ray starts (``sampling.jitter``): a fixed hash per pixel moves each ray's first
sample on by a fraction of a step, which trades the rings of a coarse step for fine noise.
The exact positions are checked against the float64 reference in ``test_reference_agreement``.
"""

from __future__ import annotations

import numpy as np
from tests.render.helpers import (
    blob_volume,
    glass_tf,
    turned_composite,
)
from tests.render.test_probe import COLUMN, ROW, SHAPE, X, Y, probed_constant

from volvis.model import Sampling
from volvis.render.sampling import pixel_jitter


def _hash_grid(size: int = 256) -> np.ndarray:
    rows, cols = np.meshgrid(np.arange(size), np.arange(size), indexing="ij")
    return pixel_jitter.py_func(rows, cols)


def test_the_pixel_hash_is_the_same_compiled_and_in_numpy():
    grid = _hash_grid(64)
    compiled = np.array([[pixel_jitter(r, c) for c in range(64)] for r in range(64)])
    np.testing.assert_array_equal(compiled, grid)


def test_the_pixel_hash_spreads_evenly_over_a_step_and_across_neighbours():
    grid = _hash_grid()
    assert grid.min() >= 0.0 and grid.max() < 1.0
    counts, _ = np.histogram(grid, bins=16, range=(0.0, 1.0))
    assert counts.min() > 0.8 * grid.size / 16 and counts.max() < 1.2 * grid.size / 16
    assert abs(np.corrcoef(grid[:, :-1].ravel(), grid[:, 1:].ravel())[0, 1]) < 0.05
    assert abs(np.corrcoef(grid[:-1].ravel(), grid[1:].ravel())[0, 1]) < 0.05


def _glass_frame(volume, step_voxels: float, jitter: bool = False) -> np.ndarray:
    sampling = Sampling(step_voxels=step_voxels, jitter=jitter, early_termination=1.0)
    return turned_composite(volume, 96, glass_tf(volume), sampling)


def test_jitter_turns_the_rings_of_a_coarse_step_into_fine_noise():
    volume = blob_volume(shape_zyx=(40, 44, 48))
    converged = _glass_frame(volume, 0.125)
    banded = _glass_frame(volume, 3.0) - converged
    noisy = _glass_frame(volume, 3.0, jitter=True) - converged
    assert np.abs(noisy).mean() > 0.0 and not np.array_equal(banded, noisy)
    assert _seen_from_afar(noisy) < 0.6 * _seen_from_afar(banded)


def _seen_from_afar(error: np.ndarray) -> float:
    """RMS of the error averaged over blocks of 8 × 8 pixels (what the eye sees at a distance:
    fine noise averages out, rings do not)."""
    blocks = error.reshape(12, 8, 12, 8, 3).mean(axis=(1, 3))
    return float(np.sqrt(np.mean(blocks**2)))


def test_the_probe_shows_the_jittered_sample():
    result = probed_constant(Sampling(jitter=True))
    z = SHAPE[0] - 1 - 3 - pixel_jitter.py_func(ROW, COLUMN)  # the fourth sample, moved on
    assert 0.1 < pixel_jitter.py_func(ROW, COLUMN) < 0.9  # a case that tells them apart
    np.testing.assert_allclose(result.index_xyz, (X, Y, z), atol=1e-9)
