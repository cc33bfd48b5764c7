"""The 1-D transfer function as an opacity curve over the histogram: drawing and point edits.

Toolkit-free: :func:`draw_curve` paints the editor's picture with Pillow and the edit functions
return new :class:`~volvis.model.TransferFunction1D` values; the notebook's editor widget
(``volvis.notebook.tf_editor``) turns pointer events into these edits. Values run along x over the
volume's value range, opacity up along y; the histogram's counts are drawn on a log scale behind
the curve, each control point as a dot in its colour.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from PIL import Image, ImageDraw

from volvis.model.transfer import MAX_CONTROL_POINTS, ControlPoint, TransferFunction1D

#: Empty space around the plot, pixels.
MARGIN_PX = 8
#: A press this near a control point (pixels) grabs it.
GRAB_PX = 8.0
#: Radius of a control point's dot, pixels.
DOT_PX = 4
#: The editor's colours (RGB 0..255).
BACKGROUND = (32, 32, 36)
HISTOGRAM = (78, 78, 86)
CURVE = (235, 235, 235)
SELECTED = (255, 200, 40)


@dataclass(frozen=True)
class CurveAxes:
    """The mapping between (value, opacity) and editor pixels (y down).

    Attributes
    ----------
    low, high
        The value range along x.
    width_px, height_px
        The editor's size.
    """

    low: float
    high: float
    width_px: float
    height_px: float

    @property
    def span(self) -> float:
        """The value range's width (1 for a constant volume)."""
        return self.high - self.low if self.high > self.low else 1.0

    def to_pixels(self, value: float, opacity: float) -> tuple[float, float]:
        """Editor pixel ``(x, y)`` of ``(value, opacity)``."""
        inner_w = self.width_px - 2 * MARGIN_PX
        inner_h = self.height_px - 2 * MARGIN_PX
        x = MARGIN_PX + (value - self.low) / self.span * inner_w
        y = MARGIN_PX + (1.0 - opacity) * inner_h
        return x, y

    def from_pixels(self, x: float, y: float) -> tuple[float, float]:
        """``(value, opacity)`` at editor pixel ``(x, y)``, clamped to the ranges."""
        inner_w = max(self.width_px - 2 * MARGIN_PX, 1.0)
        inner_h = max(self.height_px - 2 * MARGIN_PX, 1.0)
        fraction = min(max((x - MARGIN_PX) / inner_w, 0.0), 1.0)
        opacity = min(max(1.0 - (y - MARGIN_PX) / inner_h, 0.0), 1.0)
        return self.low + fraction * self.span, opacity


def point_at(
    function: TransferFunction1D, axes: CurveAxes, x: float, y: float, grab_px: float = GRAB_PX
) -> int | None:
    """Index of the control point nearest pixel ``(x, y)`` within ``grab_px``, else None."""
    distances = [
        math.dist((x, y), axes.to_pixels(point.value, point.a)) for point in function.points
    ]
    nearest = int(np.argmin(distances))
    return nearest if distances[nearest] <= grab_px else None


def moved(
    function: TransferFunction1D, index: int, value: float, opacity: float
) -> TransferFunction1D:
    """``function`` with point ``index`` at ``(value, opacity)``; its value is kept between its
    neighbours', so the points keep their order (and the dragged point its index)."""
    points = list(function.points)
    low = points[index - 1].value if index > 0 else -math.inf
    high = points[index + 1].value if index + 1 < len(points) else math.inf
    points[index] = points[index].model_copy(
        update={"value": min(max(value, low), high), "a": min(max(opacity, 0.0), 1.0)}
    )
    return TransferFunction1D(points=tuple(points))


def added(function: TransferFunction1D, value: float, opacity: float) -> TransferFunction1D:
    """``function`` with a new point at ``(value, opacity)`` in the curve's colour there
    (unchanged when it already has :data:`~volvis.model.transfer.MAX_CONTROL_POINTS`)."""
    if len(function.points) >= MAX_CONTROL_POINTS:
        return function
    r, g, b, _ = (float(c) for c in function.evaluate(np.array([value]))[0])
    point = ControlPoint(value=value, r=r, g=g, b=b, a=opacity)
    return TransferFunction1D(points=(*function.points, point))


def removed(function: TransferFunction1D, index: int) -> TransferFunction1D:
    """``function`` without point ``index`` (unchanged when it is the only point)."""
    if len(function.points) <= 1:
        return function
    return TransferFunction1D(points=function.points[:index] + function.points[index + 1 :])


def draw_curve(
    function: TransferFunction1D,
    counts: np.ndarray,
    axes: CurveAxes,
    selected: int | None = None,
) -> np.ndarray:
    """The editor's picture, uint8 ``(H, W, 3)``: the histogram ``counts`` (equal bins over the
    axes' value range, log scale), the opacity curve and its control points."""
    width, height = max(int(axes.width_px), 1), max(int(axes.height_px), 1)
    image = Image.new("RGB", (width, height), BACKGROUND)
    draw = ImageDraw.Draw(image)
    _draw_histogram(draw, counts, axes)
    outline = [axes.to_pixels(point.value, point.a) for point in function.points]
    left, right = axes.to_pixels(axes.low, 0.0)[0], axes.to_pixels(axes.high, 0.0)[0]
    ends = [(left, outline[0][1]), *outline, (right, outline[-1][1])]
    draw.line(ends, fill=CURVE, width=2)
    for index, (point, (x, y)) in enumerate(zip(function.points, outline, strict=True)):
        colour = tuple(round(255 * c) for c in (point.r, point.g, point.b))
        ring = SELECTED if index == selected else CURVE
        box = (x - DOT_PX, y - DOT_PX, x + DOT_PX, y + DOT_PX)
        draw.ellipse(box, fill=colour, outline=ring, width=2)
    return np.asarray(image)


def _draw_histogram(draw: ImageDraw.ImageDraw, counts: np.ndarray, axes: CurveAxes) -> None:
    """Bars of ``log(1 + counts)``, scaled to the plot's height."""
    heights = np.log1p(np.asarray(counts, dtype=np.float64))
    if heights.size == 0 or heights.max() <= 0:
        return
    heights /= heights.max()
    for index, fraction in enumerate(heights):
        value_left = axes.low + index / heights.size * axes.span
        value_right = axes.low + (index + 1) / heights.size * axes.span
        x0, y0 = axes.to_pixels(value_left, float(fraction))
        x1, y1 = axes.to_pixels(value_right, 0.0)
        draw.rectangle((x0, y0, max(x1 - 1, x0), y1), fill=HISTOGRAM)
