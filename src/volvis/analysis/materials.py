"""Materials: the peaks of a volume's value histogram and the valleys that bound them.

About this technique: the value histogram of a scan has one peak per material (air, tissue,
bone, metal …). Peaks are found on the smoothed log-histogram by their prominence; the valleys
between them bound each material. Only the flat voxels count (those of low gradient magnitude):
boundary voxels take every value between two materials and would add spurious peaks.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from volvis.analysis.histograms import JointHistogram, joint_histogram
from volvis.model import Volume


@dataclass(frozen=True)
class Material:
    """A peak of the value histogram and the valleys that bound it.

    Attributes
    ----------
    value
        Value at the top of the peak.
    low, high
        Values of the valleys below and above (the histogram's ends for the outer peaks).
    voxels
        Number of voxels with values in ``[low, high)``.
    prominence
        Height of the peak above the higher of its two bases, in log(1 + count) units.
    """

    value: float
    low: float
    high: float
    voxels: int
    prominence: float


def smooth_log_histogram(counts: np.ndarray, sigma_bins: float) -> np.ndarray:
    """``log(1 + counts)`` smoothed with a Gaussian of ``sigma_bins`` (edges reflected)."""
    heights = np.log1p(np.asarray(counts, dtype=np.float64))
    if sigma_bins <= 0 or heights.size < 3:
        return heights
    radius = max(1, int(np.ceil(3 * sigma_bins)))
    offsets = np.arange(-radius, radius + 1)
    kernel = np.exp(-0.5 * (offsets / sigma_bins) ** 2)
    padded = np.pad(heights, radius, mode="reflect" if heights.size > radius else "edge")
    return np.convolve(padded, kernel / kernel.sum(), mode="valid")


def _prominence(heights: np.ndarray, index: int) -> float:
    """Height of the peak at ``index`` above the higher of its bases (the edges count as bases)."""
    top = heights[index]
    left = heights[:index][::-1]
    right = heights[index + 1 :]
    bases = []
    for side in (left, right):
        higher = np.nonzero(side > top)[0]
        span = side[: higher[0]] if higher.size else side
        bases.append(span.min() if span.size else -np.inf)
    base = max(bases)
    return float(top - base) if np.isfinite(base) else float(top - min(heights.min(), top))


def _local_maxima(heights: np.ndarray) -> np.ndarray:
    """Indices of bins higher than their left neighbour and not lower than their right one."""
    padded = np.concatenate([[-np.inf], heights, [-np.inf]])
    middle = padded[1:-1]
    return np.nonzero((middle > padded[:-2]) & (middle >= padded[2:]))[0]


def _valley(heights: np.ndarray) -> int:
    """Index of the lowest point; the middle of it where the bottom is flat (an empty gap)."""
    lowest = np.flatnonzero(heights <= heights.min() + 1e-9)
    return int((lowest[0] + lowest[-1]) // 2)


def find_materials(
    counts: np.ndarray,
    edges: np.ndarray,
    *,
    max_materials: int = 6,
    min_prominence: float = 0.15,
    min_fraction: float = 1e-5,
    sigma_bins: float | None = None,
) -> list[Material]:
    """The most prominent peaks of a value histogram, in increasing value.

    Parameters
    ----------
    counts, edges
        Histogram counts and bin edges (as from :meth:`volvis.model.Volume.histogram`).
    max_materials
        Keep at most this many peaks (the most prominent).
    min_prominence
        Drop peaks less than this far above their bases (log(1 + count) units).
    min_fraction
        Drop peaks holding fewer voxels than this fraction of all (at least 27, a 3³ block);
        the next most prominent peaks take their place.
    sigma_bins
        Smoothing width; by default one bin per 128 bins (at least one).
    """
    counts = np.asarray(counts, dtype=np.int64)
    edges = np.asarray(edges, dtype=np.float64)
    sigma = sigma_bins if sigma_bins is not None else max(1.0, counts.size / 128)
    heights = smooth_log_histogram(counts, sigma)
    candidates = sorted(
        (
            (i, p)
            for i in _local_maxima(heights)
            if (p := _prominence(heights, i)) >= min_prominence
        ),
        key=lambda c: c[1],
        reverse=True,
    )
    min_voxels = max(27, min_fraction * counts.sum())
    while True:
        kept = sorted(candidates[:max_materials]) or [(int(np.argmax(heights)), 0.0)]
        materials = _materials(counts, edges, heights, kept)
        small = {k for k, m in zip(kept, materials, strict=True) if m.voxels < min_voxels}
        if not small or len(materials) == 1:
            return materials
        candidates = [c for c in candidates if c not in small]


def _materials(
    counts: np.ndarray, edges: np.ndarray, heights: np.ndarray, kept: list[tuple[int, float]]
) -> list[Material]:
    """The materials of the peaks ``kept`` (bin, prominence), bounded by the valleys between."""
    centres = 0.5 * (edges[:-1] + edges[1:])
    valleys = [a + _valley(heights[a : b + 1]) for (a, _), (b, _) in itertools.pairwise(kept)]
    bounds = [0, *valleys, counts.size]
    materials = []
    for k, (index, prominence) in enumerate(kept):
        lo_bin, hi_bin = bounds[k], bounds[k + 1]
        materials.append(
            Material(
                value=float(centres[index]),
                low=float(edges[lo_bin] if k == 0 else centres[lo_bin]),
                high=float(edges[-1] if k == len(kept) - 1 else centres[hi_bin]),
                voxels=int(counts[lo_bin:hi_bin].sum()),
                prominence=prominence,
            )
        )
    return materials


def border_value(volume: Volume) -> float:
    """The median value on the six faces of the volume's box: what surrounds the scanned object."""
    data = volume.data
    faces = (data[0], data[-1], data[:, 0], data[:, -1], data[:, :, 0], data[:, :, -1])
    return float(np.median(np.concatenate([face.ravel() for face in faces])))


def split_background(
    materials: list[Material], counts: np.ndarray, surroundings: float | None = None
) -> tuple[Material | None, list[Material]]:
    """Separate the background: the material with the most voxels, if it is the lowest one or
    holds ``surroundings`` (the value around the object, :func:`border_value`).

    Air around a scan is the lowest value and, in nearly every scan, the most common one; an
    object embedded in a medium (a tooth in resin) is surrounded by the most common value.
    """
    if len(materials) < 2:
        return None, materials
    largest = max(range(len(materials)), key=lambda k: materials[k].voxels)
    if materials[0].voxels >= materials[largest].voxels:
        largest = 0
    chosen = materials[largest]
    if largest == 0 or (surroundings is not None and chosen.low <= surroundings < chosen.high):
        return chosen, materials[:largest] + materials[largest + 1 :]
    return None, materials


def material_histogram(joint: JointHistogram, flat_fraction: float = 0.1) -> np.ndarray:
    """Value counts of the flat voxels: those with ``|∇f|`` in the lowest ``flat_fraction`` of the
    gradient axis.

    Boundary voxels (high gradient) take every value between two materials and would add
    spurious peaks; the insides of objects are flat, so their values make the material peaks.
    """
    rows = max(1, int(round(flat_fraction * joint.counts.shape[0])))
    return joint.counts[:rows].sum(axis=0)


def volume_materials(volume: Volume, joint: JointHistogram | None = None) -> list[Material]:
    """The materials of a volume: the peaks of its flat voxels' value histogram, by value."""
    joint = joint if joint is not None else joint_histogram(volume)
    return find_materials(material_histogram(joint), joint.value_edges)
