"""Automatic transfer functions placed on the materials of a volume's histograms.

About this technique: the 1-D TF gets one tent per material (:mod:`volvis.analysis.materials`;
the densest one a plateau up to the volume maximum, so small very dense parts stay visible),
transparent for the background, more opaque the denser the material. In the 2-D histogram of
value × gradient magnitude, the boundary between two materials A and B draws an arch from A to B
whose top sits at the value of the boundary's middle (Kindlmann & Durkin 1998). Each triangle
widget is placed on the top of such an arch: intensity at the arch's top, ``g_max`` at its
height, radius a fraction of the distance between the two peaks, ``g_min`` cutting off
homogeneous regions.
"""

from __future__ import annotations

import numpy as np

from volvis.analysis.histograms import JointHistogram, joint_histogram
from volvis.analysis.materials import (
    Material,
    border_value,
    material_histogram,
    split_background,
    volume_materials,
)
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


def _palette(n: int) -> list[tuple[float, float, float]]:
    """``n`` colours ordered by density, the densest last (white)."""
    if n <= len(PALETTE):
        return list(PALETTE[len(PALETTE) - n :])
    return [PALETTE[min(i, len(PALETTE) - 1)] for i in range(n)]


#: Least opacity of the object's main material (the one with the most voxels): it is usually
#: the object's body or shell, a surface the eye must read (the demo's shell was a dim glow at
#: the 0.075 its rank gave it).
SURFACE_OPACITY = 0.2

#: Colour of the main material when a denser one is inside it (ivory: the palette's rank colour
#: painted the demo's shell a dim red).
SURFACE_COLOUR = (0.93, 0.86, 0.74)


def _main_material(materials: list[Material]) -> int:
    """Index of the material with the most voxels."""
    return max(range(len(materials)), key=lambda k: materials[k].voxels)


def _opacities(materials: list[Material], lowest: float = 0.04, highest: float = 0.5) -> np.ndarray:
    """Opacities rising geometrically with density, so outer materials let inner ones show:
    from ``lowest`` up to :data:`SURFACE_OPACITY` at the main material (most voxels), then on
    up to ``highest`` at the densest."""
    main = _main_material(materials)
    if main == len(materials) - 1:  # the densest is the main material
        return np.geomspace(lowest, highest, main + 1) if main else np.array([highest])
    below = np.geomspace(lowest, SURFACE_OPACITY, main + 1)[:-1]
    return np.concatenate([below, np.geomspace(SURFACE_OPACITY, highest, len(materials) - main)])


def tf1d_from_materials(
    materials: list[Material], value_max: float, bin_width: float
) -> TransferFunction1D:
    """One tent per material (the densest a plateau up to ``value_max``); zero elsewhere. The
    main material (most voxels) is drawn as a surface: ivory and at least
    :data:`SURFACE_OPACITY` opaque."""
    points: list[ControlPoint] = []
    colours, opacities = _palette(len(materials)), _opacities(materials)
    main = _main_material(materials)
    if main < len(materials) - 1:
        colours[main] = SURFACE_COLOUR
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
    background, materials = split_background(
        volume_materials(volume, joint), counts, border_value(volume)
    )
    low, high = volume.value_range
    if not materials or high <= low:
        start = background.high if background is not None else low
        return TransferFunction1D.ramp(start, max(high, start + 1e-6))
    edges = joint.value_edges
    return tf1d_from_materials(materials, high, float(edges[1] - edges[0]))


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
