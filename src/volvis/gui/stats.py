"""What the editors draw behind the transfer functions: the volume's 1-D and 2-D histograms."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from volvis.analysis.histograms import JointHistogram, joint_histogram
from volvis.model.volume import Volume
from volvis.render.derived import live_gradients

#: Bins of the value histogram behind the 1-D TF editor.
VALUE_BINS = 256
#: Bins along the gradient-magnitude axis of the 2-D histogram.
GRADIENT_BINS = 160


@dataclass(frozen=True, eq=False)
class VolumeStats:
    """Histograms of one volume.

    Attributes
    ----------
    counts, edges
        Value histogram: ``counts`` per bin and the ``len(counts) + 1`` bin edges.
    joint
        Counts over value × gradient magnitude, gradient axis from 0 to the largest magnitude.
    gradient_max
        The volume's largest gradient magnitude (value units per voxel).
    """

    counts: np.ndarray
    edges: np.ndarray
    joint: JointHistogram
    gradient_max: float


def compute_stats(volume: Volume, progress: Callable[[float], None] | None = None) -> VolumeStats:
    """Both histograms of ``volume``; computes its gradient volume first (with ``progress``)
    unless frames work it out at each sample (``render.derived.live_gradients``)."""
    if not live_gradients(volume):
        volume.gradient(progress)
    counts, edges = volume.histogram(VALUE_BINS)
    joint = joint_histogram(volume, VALUE_BINS, GRADIENT_BINS, gradient_quantile=1.0)
    return VolumeStats(counts=counts, edges=edges, joint=joint, gradient_max=volume.max_gradient)
