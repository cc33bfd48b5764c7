"""Histogram plots as self-contained SVG; the 2-D histogram's density is an embedded PNG.

Only NumPy and Pillow are used; every shape is clipped here, so any SVG viewer shows the same.
"""

from __future__ import annotations

import base64
import io
from collections.abc import Sequence
from html import escape

import numpy as np
from PIL import Image

from volvis.analysis.histograms import JointHistogram
from volvis.analysis.materials import Material
from volvis.model import TransferFunction1D, TransferFunction2D, TriangleWidget

#: Plot margins in pixels: left, right, top, bottom.
_MARGIN = (56, 48, 12, 40)
#: Colour stops (position, R, G, B) of the 2-D histogram's density map: black, blue, orange, white.
_DENSITY_STOPS = np.array(
    [(0.0, 0, 0, 0), (0.35, 30, 60, 160), (0.7, 240, 150, 40), (1.0, 255, 255, 255)],
    dtype=np.float64,
)

Point = tuple[float, float]


def element(name: str, text: str | None = None, **attributes: object) -> str:
    """One SVG element; keyword ``a_b`` is attribute ``a-b``, ``xlink_href`` is ``xlink:href``."""
    parts = []
    for key, value in attributes.items():
        attribute = "xlink:href" if key == "xlink_href" else key.rstrip("_").replace("_", "-")
        shown = f"{round(value, 2):g}" if isinstance(value, float) else str(value)
        parts.append(f'{attribute}="{escape(shown)}"')
    opening = f"<{name} {' '.join(parts)}" if parts else f"<{name}"
    return f"{opening}/>" if text is None else f"{opening}>{escape(text)}</{name}>"


def nice_ticks(low: float, high: float, count: int = 6) -> list[float]:
    """About ``count`` round tick values (steps of 1, 2, 2.5, 5 × 10^k) within [low, high]."""
    if high <= low:
        return [low]
    raw = (high - low) / max(1, count - 1)
    magnitude = 10 ** np.floor(np.log10(raw))
    step = min((m * magnitude for m in (1, 2, 2.5, 5, 10)), key=lambda c: abs(np.log(c / raw)))
    first = np.ceil(low / step) * step
    ticks = np.arange(first, high + 0.5 * step, step)
    return [float(v) for v in ticks if low - 1e-9 * step <= v <= high + 1e-9 * step]


def _label(value: float) -> str:
    return f"{value:.4g}"


def clip_polygon(points: Sequence[Point], box: tuple[float, float, float, float]) -> list[Point]:
    """Clip a polygon to the rectangle ``(left, top, right, bottom)`` (Sutherland–Hodgman)."""
    left, top, right, bottom = box
    edges = [(0, left, True), (0, right, False), (1, top, True), (1, bottom, False)]
    result = list(points)
    for axis, limit, keep_above in edges:
        if not result:
            break

        def inside(
            p: Point, axis: int = axis, limit: float = limit, keep_above: bool = keep_above
        ) -> bool:
            return p[axis] >= limit if keep_above else p[axis] <= limit

        clipped: list[Point] = []
        for current, previous in zip(result, result[-1:] + result[:-1], strict=True):
            if inside(current) != inside(previous):
                t = (limit - previous[axis]) / (current[axis] - previous[axis])
                clipped.append(
                    tuple(a + t * (b - a) for a, b in zip(previous, current, strict=True))
                )
            if inside(current):
                clipped.append(current)
        result = clipped
    return result


class _Frame:
    """Maps data coordinates to SVG pixels inside the margins and draws the axes."""

    def __init__(self, width: int, height: int, x_range: Point, y_range: Point):
        self.width, self.height = width, height
        left, right, top, bottom = _MARGIN
        self.left, self.right, self.top, self.bottom = left, width - right, top, height - bottom
        self.x_range = x_range if x_range[1] > x_range[0] else (x_range[0], x_range[0] + 1.0)
        self.y_range = y_range if y_range[1] > y_range[0] else (y_range[0], y_range[0] + 1.0)

    @property
    def box(self) -> tuple[float, float, float, float]:
        """The plot area as (left, top, right, bottom) pixels."""
        return (self.left, self.top, self.right, self.bottom)

    def x(self, value: float) -> float:
        low, high = self.x_range
        return self.left + (value - low) / (high - low) * (self.right - self.left)

    def y(self, value: float) -> float:
        low, high = self.y_range
        return self.bottom - (value - low) / (high - low) * (self.bottom - self.top)

    def area(self, name: str, **attributes: object) -> str:
        """An SVG element ``name`` covering the plot area."""
        return element(
            name,
            x=self.left,
            y=self.top,
            width=self.right - self.left,
            height=self.bottom - self.top,
            **attributes,
        )

    def side_title(self, text: str, x: float, angle_deg: int) -> str:
        """An axis title at ``x`` halfway down the plot, turned by ``angle_deg`` (±90)."""
        middle_y = (self.top + self.bottom) / 2
        return element(
            "text",
            text,
            x=x,
            y=middle_y,
            text_anchor="middle",
            transform=f"rotate({angle_deg} {x} {middle_y:.1f})",
        )

    def points(self, data: Sequence[Point]) -> str:
        """An SVG ``points`` list of data coordinates, clipped to the plot area."""
        pixels = clip_polygon([(self.x(v), self.y(g)) for v, g in data], self.box)
        return " ".join(f"{x:.1f},{y:.1f}" for x, y in pixels)

    def axes(self, x_title: str, y_title: str, y_ticks: Sequence[float] | None = None) -> list[str]:
        """SVG elements of the frame, the ticks and the axis titles."""
        parts = [self.area("rect", fill="none", stroke="#888")]
        for tick in nice_ticks(*self.x_range):
            x = self.x(tick)
            parts.append(
                element("line", x1=x, y1=self.bottom, x2=x, y2=self.bottom + 4, stroke="#888")
            )
            parts.append(
                element("text", _label(tick), x=x, y=self.bottom + 16, text_anchor="middle")
            )
        for tick in nice_ticks(*self.y_range, count=4) if y_ticks is None else y_ticks:
            y = self.y(tick)
            parts.append(element("line", x1=self.left - 4, y1=y, x2=self.left, y2=y, stroke="#888"))
            parts.append(element("text", _label(tick), x=self.left - 6, y=y + 4, text_anchor="end"))
        middle_x = (self.left + self.right) / 2
        parts.append(element("text", x_title, x=middle_x, y=self.height - 6, text_anchor="middle"))
        parts.append(self.side_title(y_title, 12, -90))
        return parts

    def svg(self, parts: list[str], title: str) -> str:
        """The finished SVG document."""
        return (
            f'<svg xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink" '
            f'width="{self.width}" height="{self.height}" viewBox="0 0 {self.width} {self.height}" '
            f'font-family="sans-serif" font-size="11" role="img">'
            + element("title", title)
            + "".join(parts)
            + "</svg>"
        )


def _rgb(colour: Sequence[float]) -> str:
    r, g, b = (int(round(255 * c)) for c in colour)
    return f"rgb({r},{g},{b})"


def histogram_svg(
    counts: np.ndarray,
    edges: np.ndarray,
    *,
    flat: tuple[np.ndarray, np.ndarray] | None = None,
    tf1d: TransferFunction1D | None = None,
    materials: Sequence[Material] = (),
    width: int = 720,
    height: int = 240,
) -> str:
    """The value histogram (log counts), the 1-D TF's opacity (right axis) and the peaks found.

    ``flat`` (counts, edges) is drawn darker on top: the histogram of the flat voxels, whose
    peaks are the materials.
    """
    heights = np.log10(1.0 + np.asarray(counts, dtype=np.float64))
    top = max(1.0, float(np.ceil(heights.max())))
    frame = _Frame(width, height, (float(edges[0]), float(edges[-1])), (0.0, top))
    parts = [_bars(frame, counts, edges, fill="#9ab", stroke="#578")]
    if flat is not None:
        parts.append(_bars(frame, *flat, fill="#468", stroke="#246"))
    for material in materials:
        x = frame.x(material.value)
        parts.append(
            element(
                "line",
                x1=x,
                y1=frame.top,
                x2=x,
                y2=frame.bottom,
                stroke="#c33",
                stroke_dasharray="3 3",
            )
        )
        parts.append(
            element("text", _label(material.value), x=x + 3, y=frame.top + 12, fill="#c33")
        )
    if tf1d is not None:
        parts += _tf1d_curve(frame, tf1d, top)
    parts += frame.axes(
        "value", "log10(1 + voxels)", y_ticks=[float(t) for t in range(int(top) + 1)]
    )
    return frame.svg(parts, "value histogram")


def _bars(frame: _Frame, counts: np.ndarray, edges: np.ndarray, **style: object) -> str:
    """A histogram of log10(1 + counts) as one outlined polygon."""
    heights = np.log10(1.0 + np.asarray(counts, dtype=np.float64))
    outline = [(float(edges[0]), 0.0)]
    for left, right, h in zip(edges[:-1], edges[1:], heights, strict=True):
        outline += [(float(left), float(h)), (float(right), float(h))]
    outline.append((float(edges[-1]), 0.0))
    return element("polygon", points=frame.points(outline), stroke_width=0.5, **style)


def _tf1d_curve(frame: _Frame, tf1d: TransferFunction1D, top: float) -> list[str]:
    """The TF's opacity on the right-hand axis, its control points in their colours."""
    low, high = frame.x_range
    values, rgba = tf1d.as_arrays()
    curve = [(low, rgba[0, 3] * top)]
    curve += [
        (float(v), float(a) * top) for v, a in zip(values.clip(low, high), rgba[:, 3], strict=True)
    ]
    curve.append((high, rgba[-1, 3] * top))
    pixels = " ".join(f"{frame.x(v):.1f},{frame.y(a):.1f}" for v, a in curve)
    parts = [element("polyline", points=pixels, fill="none", stroke="#222", stroke_width=1.5)]
    for value, colour in zip(values, rgba, strict=True):
        if low <= value <= high:
            parts.append(
                element(
                    "circle",
                    cx=frame.x(value),
                    cy=frame.y(colour[3] * top),
                    r=3.5,
                    fill=_rgb(colour[:3]),
                    stroke="#222",
                )
            )
    for opacity in (0.0, 0.5, 1.0):
        y = frame.y(opacity * top)
        parts.append(element("line", x1=frame.right, y1=y, x2=frame.right + 4, y2=y, stroke="#222"))
        parts.append(element("text", _label(opacity), x=frame.right + 6, y=y + 4))
    parts.append(frame.side_title("TF opacity", frame.width - 8, 90))
    return parts


def density_image(counts: np.ndarray) -> np.ndarray:
    """uint8 RGB image of log counts, the first row of ``counts`` at the bottom."""
    logs = np.log1p(np.asarray(counts, dtype=np.float64))
    scaled = logs / logs.max() if logs.max() > 0 else logs
    rgb = np.stack(
        [np.interp(scaled, _DENSITY_STOPS[:, 0], _DENSITY_STOPS[:, c]) for c in (1, 2, 3)], axis=-1
    )
    return np.ascontiguousarray(rgb[::-1].round().astype(np.uint8))


def png_data_uri(rgb: np.ndarray) -> str:
    """A ``data:image/png;base64,...`` URI of a uint8 image."""
    buffer = io.BytesIO()
    Image.fromarray(rgb).save(buffer, format="PNG")
    return "data:image/png;base64," + base64.b64encode(buffer.getvalue()).decode("ascii")


def widget_outline(widget: TriangleWidget) -> list[Point]:
    """Corners (value, |∇f|) of a widget: its triangle up to ``g_max``, cut at ``g_min``."""
    slope = widget.radius / (widget.g_max - widget.g_base)
    half_at_min = slope * (widget.g_min - widget.g_base)
    return [
        (widget.intensity - half_at_min, widget.g_min),
        (widget.intensity - widget.radius, widget.g_max),
        (widget.intensity + widget.radius, widget.g_max),
        (widget.intensity + half_at_min, widget.g_min),
    ]


def joint_histogram_svg(
    joint: JointHistogram,
    *,
    tf2d: TransferFunction2D | None = None,
    width: int = 720,
    height: int = 360,
) -> str:
    """The value × gradient-magnitude histogram with the triangle widgets drawn on it."""
    value_range = (float(joint.value_edges[0]), float(joint.value_edges[-1]))
    frame = _Frame(width, height, value_range, (0.0, float(joint.gradient_edges[-1])))
    uri = png_data_uri(density_image(joint.counts))
    parts = [
        frame.area(
            "image",
            preserveAspectRatio="none",
            style="image-rendering:pixelated",
            href=uri,
            xlink_href=uri,
        )
    ]
    for widget in tf2d.widgets if tf2d is not None else ():
        colour = _rgb(widget.color)
        parts.append(
            element(
                "polygon",
                points=frame.points(widget_outline(widget)),
                fill=colour,
                fill_opacity=0.25,
                stroke=colour,
                stroke_width=1.5,
            )
        )
    parts += frame.axes("value", "gradient magnitude |∇f|")
    return frame.svg(parts, "2-D histogram of value and gradient magnitude")
