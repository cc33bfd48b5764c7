"""Automatic transfer functions from a volume's histograms (no GUI, no rendering).

About this technique: the value histogram of a scan has one peak per material (air, tissue,
bone, metal …). Peaks are found on the smoothed log-histogram by their prominence; the valleys
between them bound each material. The 1-D TF gets one tent per material (the densest one a
plateau up to the volume maximum, so small very dense parts stay visible), transparent for the
background, more opaque the denser the material. In the 2-D histogram of value × gradient
magnitude, the boundary between two materials A and B draws an arch from A to B whose top sits
at the value of the boundary's middle (Kindlmann & Durkin 1998). Each triangle widget is placed
on the top of such an arch: intensity at the arch's top, ``g_max`` at its height, radius a
fraction of the distance between the two peaks, ``g_min`` cutting off homogeneous regions.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from volvis.model import (
    ControlPoint,
    TransferFunction1D,
    TransferFunction2D,
    TriangleWidget,
    Volume,
)

#: Material colours from low to high density; the densest material found takes the last one.
PALETTE: tuple[tuple[float, float, float], ...] = (
    (0.35, 0.75, 0.7),
    (0.9, 0.6, 0.4),
    (0.85, 0.3, 0.25),
    (0.95, 0.85, 0.45),
    (0.55, 0.7, 1.0),
    (1.0, 1.0, 1.0),
)
#: Most voxels used for the 2-D histogram; larger volumes are subsampled with a regular stride.
MAX_HISTOGRAM_VOXELS = 1 << 22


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


def split_background(
    materials: list[Material], counts: np.ndarray
) -> tuple[Material | None, list[Material]]:
    """Separate the background (the lowest peak, if it holds the histogram's largest bin).

    Air around a scan is the lowest value and, in nearly every scan, the most common one.
    """
    if len(materials) > 1 and materials[0].voxels >= max(m.voxels for m in materials):
        return materials[0], materials[1:]
    return None, materials


def _palette(n: int) -> list[tuple[float, float, float]]:
    """``n`` colours ordered by density, the densest last (white)."""
    if n <= len(PALETTE):
        return list(PALETTE[len(PALETTE) - n :])
    return [PALETTE[min(i, len(PALETTE) - 1)] for i in range(n)]


def _opacities(n: int, lowest: float = 0.04, highest: float = 0.5) -> np.ndarray:
    """Opacities rising geometrically with density, so outer materials let inner ones show."""
    return np.geomspace(lowest, highest, n) if n > 1 else np.array([highest])


def tf1d_from_materials(
    materials: list[Material], value_max: float, bin_width: float
) -> TransferFunction1D:
    """One tent per material (the densest a plateau up to ``value_max``); zero elsewhere."""
    points: list[ControlPoint] = []
    colours, opacities = _palette(len(materials)), _opacities(len(materials))
    for k, material in enumerate(materials):
        (r, g, b), alpha = colours[k], float(opacities[k])
        left = material.value - max(0.6 * (material.value - material.low), 0.5 * bin_width)
        points.append(ControlPoint(value=left, r=r, g=g, b=b, a=0.0))
        points.append(ControlPoint(value=material.value, r=r, g=g, b=b, a=alpha))
        if k == len(materials) - 1:
            end = max(value_max, material.value + 0.5 * bin_width)
            points.append(ControlPoint(value=end, r=r, g=g, b=b, a=alpha))
        else:
            right = material.value + max(0.6 * (material.high - material.value), 0.5 * bin_width)
            points.append(ControlPoint(value=right, r=r, g=g, b=b, a=0.0))
    return TransferFunction1D(points=tuple(points))


def auto_tf1d(volume: Volume, joint: JointHistogram | None = None) -> TransferFunction1D:
    """A 1-D transfer function with one coloured tent per material of :func:`volume_materials`."""
    joint = joint if joint is not None else joint_histogram(volume)
    counts = material_histogram(joint)
    background, materials = split_background(volume_materials(volume, joint), counts)
    low, high = volume.value_range
    if not materials or high <= low:
        start = background.high if background is not None else low
        return TransferFunction1D.ramp(start, max(high, start + 1e-6))
    edges = joint.value_edges
    return tf1d_from_materials(materials, high, float(edges[1] - edges[0]))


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
    """Counts over value × gradient magnitude; computes the gradient volume if needed.

    The gradient axis spans 0 up to the ``gradient_quantile`` of the magnitudes, so a few
    outliers do not squash the arches into the bottom rows; larger values land in the top row.
    """
    stride = _subsample_stride(volume.data.shape, MAX_HISTOGRAM_VOXELS)
    values = volume.data[::stride, ::stride, ::stride].ravel()
    magnitudes = volume.gradient()[::stride, ::stride, ::stride, 3].ravel()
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


def arch_top(joint: JointHistogram, low: float, high: float) -> tuple[float, float]:
    """Value and height of the highest arch between values ``low`` and ``high``.

    The value is the one whose voxels have the largest mean gradient magnitude (ignoring the
    outer fifth of the interval at each end, where the materials themselves sit); the height
    is the 95th percentile of the gradient magnitudes there.
    """
    span = high - low
    first = joint.value_bin(low + 0.2 * span)
    last = max(first, joint.value_bin(high - 0.2 * span))
    columns = joint.counts[:, first : last + 1].astype(np.float64)
    totals = columns.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        means = (columns * joint.gradient_centres[:, None]).sum(axis=0) / totals
    means = np.where(totals >= max(3.0, 1e-3 * totals.sum()), means, -np.inf)
    if not np.isfinite(means).any():
        return 0.5 * (low + high), float(joint.gradient_edges[-1])
    best = first + int(np.argmax(means))
    near = joint.counts[:, max(0, best - 1) : best + 2].sum(axis=1)
    cumulative = np.cumsum(near)
    top_bin = int(np.searchsorted(cumulative, 0.95 * cumulative[-1]))
    return float(joint.value_centres[best]), float(
        joint.gradient_edges[min(top_bin + 1, len(near))]
    )


def boundaries(classes: list[Material]) -> list[tuple[int, int]]:
    """Index pairs of the classes whose boundaries the 2-D TF shows, the surface first.

    The surface is the boundary between the lowest class (usually the background) and the
    class with the most voxels (the object's main material); then come the boundaries between
    neighbouring classes from the main material up (denser parts inside or on the object).
    """
    main = 1 + max(range(len(classes) - 1), key=lambda k: classes[k + 1].voxels)
    return [(0, main), *((k, k + 1) for k in range(main, len(classes) - 1))]


def tf2d_from_materials(
    classes: list[Material], joint: JointHistogram, max_widgets: int = 3
) -> TransferFunction2D:
    """A triangle widget on top of the arch of each of the :func:`boundaries` of ``classes``.

    The surface is always kept, a little transparent; of the inner boundaries the
    ``max_widgets - 1`` highest arches are kept, more opaque. The radius is 0.9 of the distance
    between the two peaks: wide enough that the boundary is a shell about a voxel thick (its
    half-thickness is radius / g_max voxels), narrow enough not to reach the next material at
    low gradients. Each widget takes the colour of its denser class, as in the 1-D TF.
    """
    colours = _palette(len(classes))
    candidates = []
    for a, b in boundaries(classes):
        value, height = arch_top(joint, classes[a].value, classes[b].value)
        candidates.append((b, value, height, classes[b].value - classes[a].value))
    surface, inner = candidates[:1], sorted(candidates[1:], key=lambda c: c[2], reverse=True)
    widgets = []
    for number, (b, value, height, distance) in enumerate(
        surface + inner[: max(0, max_widgets - 1)]
    ):
        widgets.append(
            TriangleWidget(
                intensity=value,
                radius=max(0.9 * distance, 1e-6),
                opacity=0.6 if number == 0 else 0.8,
                color=colours[b],
                g_base=0.0,
                g_min=0.05 * height,
                g_max=max(height, 1e-6),
            )
        )
    return TransferFunction2D(widgets=tuple(widgets))


def auto_tf2d(volume: Volume, joint: JointHistogram | None = None) -> TransferFunction2D:
    """Triangle widgets on the arches between the materials of :func:`volume_materials`.

    Falls back to the VolVis template widget when the volume shows a single class.
    """
    joint = joint if joint is not None else joint_histogram(volume)
    classes = volume_materials(volume, joint)
    if len(classes) < 2:
        return TransferFunction2D(
            widgets=(TriangleWidget.template(volume.value_range[1], volume.max_gradient),)
        )
    return tf2d_from_materials(classes, joint)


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
