"""The joint histogram: voxel counts over value × gradient magnitude (Levoy's 2-D TF plot)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from volvis.model import Volume
from volvis.model.gradient import strided_magnitudes

#: Most voxels used for the 2-D histogram; larger volumes are subsampled with a regular stride.
MAX_HISTOGRAM_VOXELS = 1 << 22


@dataclass(frozen=True)
class JointHistogram:
    """Voxel counts over value × gradient magnitude (Levoy's and the VolVis 2-D TF plot).

    Attributes
    ----------
    counts
        int64 array ``(gradient_bins, value_bins)``; row 0 is the lowest gradient magnitude.
    value_edges, gradient_edges
        Bin edges (``value_bins + 1`` and ``gradient_bins + 1`` entries).
    """

    counts: np.ndarray
    value_edges: np.ndarray
    gradient_edges: np.ndarray

    @property
    def value_centres(self) -> np.ndarray:
        """Centre value of each value bin."""
        return 0.5 * (self.value_edges[:-1] + self.value_edges[1:])

    @property
    def gradient_centres(self) -> np.ndarray:
        """Centre gradient magnitude of each gradient bin."""
        return 0.5 * (self.gradient_edges[:-1] + self.gradient_edges[1:])

    def value_bin(self, value: float) -> int:
        """Index of the value bin holding ``value`` (clamped)."""
        index = np.searchsorted(self.value_edges, value, side="right") - 1
        return int(np.clip(index, 0, self.counts.shape[1] - 1))


def _subsample_stride(shape: tuple[int, ...], max_voxels: int) -> int:
    """Smallest regular stride that keeps at most ``max_voxels`` voxels."""
    stride = 1
    while int(np.prod([-(-n // stride) for n in shape])) > max_voxels:
        stride += 1
    return stride


def _bin_indices(values: np.ndarray, low: float, high: float, bins: int) -> np.ndarray:
    """Bin index of each value over ``bins`` equal bins spanning [low, high] (clamped)."""
    scale = bins / (high - low) if high > low else 0.0
    indices = ((values.astype(np.float64) - low) * scale).astype(np.int64)
    return np.clip(indices, 0, bins - 1)


def joint_histogram(
    volume: Volume,
    value_bins: int = 256,
    gradient_bins: int = 128,
    gradient_quantile: float = 0.999,
) -> JointHistogram:
    """Counts over value × gradient magnitude (of every n-th voxel of large volumes, computed
    on the way: the gradient volume is not needed).

    The gradient axis spans 0 up to the ``gradient_quantile`` of the magnitudes, so a few
    outliers do not squash the arches into the bottom rows; larger values land in the top row.
    """
    stride = _subsample_stride(volume.data.shape, MAX_HISTOGRAM_VOXELS)
    values = volume.data[::stride, ::stride, ::stride].ravel()
    magnitudes = strided_magnitudes(volume.data, stride).ravel()
    low, high = volume.value_range
    if high <= low:
        high = low + 1.0
    g_high = float(np.quantile(magnitudes, gradient_quantile)) if magnitudes.size else 1.0
    g_high = max(g_high, 1e-6)
    flat = _bin_indices(magnitudes, 0.0, g_high, gradient_bins) * value_bins + _bin_indices(
        values, low, high, value_bins
    )
    counts = np.bincount(flat, minlength=value_bins * gradient_bins).reshape(
        gradient_bins, value_bins
    )
    return JointHistogram(
        counts=counts.astype(np.int64),
        value_edges=np.linspace(low, high, value_bins + 1),
        gradient_edges=np.linspace(0.0, g_high, gradient_bins + 1),
    )
