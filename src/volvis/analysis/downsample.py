"""Halving a volume's resolution: one voxel per block of 2 × 2 × 2.

The coarser levels of detail the renderer reads while the user drags (``volvis.render.levels``)
and the pyramid levels ``volvis convert`` writes are made by the same halving: the mean of each
block (integers rounded half up), or its maximum or minimum. An axis of odd length has its last
voxel repeated to a whole block, so a coarse voxel always sits at its block's centre.
"""

from __future__ import annotations

import enum

import numpy as np


class Reduction(enum.Enum):
    """How a coarse voxel summarises its block."""

    MEAN = "mean"
    MAX = "max"
    MIN = "min"


def halve(data: np.ndarray, reduction: Reduction = Reduction.MEAN) -> np.ndarray:
    """``data`` (z, y, x) at half the resolution along every axis, in its dtype."""
    odd = [(0, n % 2) for n in data.shape]
    if any(pad for _, pad in odd):
        data = np.pad(data, odd, mode="edge")
    views = [data[z::2, y::2, x::2] for z in (0, 1) for y in (0, 1) for x in (0, 1)]
    if reduction is Reduction.MAX:
        return np.maximum.reduce(views)
    if reduction is Reduction.MIN:
        return np.minimum.reduce(views)
    return _mean(views, data.dtype)


def _mean(views: list[np.ndarray], dtype: np.dtype) -> np.ndarray:
    """The mean of eight equally shaped arrays in ``dtype`` (integers rounded half up)."""
    integer = np.issubdtype(dtype, np.integer)
    total = np.zeros(views[0].shape, dtype=np.int64 if integer else np.float64)
    for view in views:
        total += view
    return ((total + 4) // 8 if integer else total / 8.0).astype(dtype)
