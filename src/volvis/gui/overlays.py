"""What the render view draws over the frame: the crop box, the orientation marker, the legend.

The crop box (while cropping, ``settings.clip.box``) is drawn as its 12 edges in thin light
lines, projected with the renderer's camera, with a small handle at each face's centre that can
be dragged (:mod:`volvis.gui.crop_box`). Each clipping plane (``settings.clip.planes``) is drawn
as the outline where it cuts the crop box (or the volume's box); the selected one stands out,
with a tick along its normal towards the half it keeps (:mod:`volvis.gui.clip_planes`).

The marker (bottom left) shows the patient's R–L, A–P and I–S axes when the volume records
them (``Volume.patient_axes``), else its x, y and z axes, turning with the camera. The legend
(top right) says what the colours mean: the 1-D transfer function's colour bar under its
opacity curve (compositing, and the slicer through the TF), the 2-D transfer function's most
opaque colour per value, the iso value's colour, or the grey window (slicer, MIP, MinIP,
average); value ticks carry the unit where it is known (HU).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from PySide6.QtCore import QPointF, QRectF, Qt
from PySide6.QtGui import QColor, QFont, QImage, QPainter, QPainterPath, QPen

from volvis.gui.clip_planes import all_planes, normal_tick, outline_px, plane_polygon
from volvis.gui.crop_box import ViewProjection, box_edges_px, drawn_box, face_handles, whole_box
from volvis.gui.plot import format_value, nice_ticks, value_range_with, value_unit
from volvis.interaction.orientation import marker_ends
from volvis.model.camera import Camera
from volvis.model.settings import ClipPlane, CutPlane, RenderMode, RenderSettings
from volvis.model.volume import Volume


class Overlay(StrEnum):
    """The drawings over the frame, each shown or hidden from the View menu."""

    ORIENTATION = "orientation"
    LEGEND = "legend"
    CROP_BOX = "crop_box"
    CLIP_PLANES = "clip_planes"


#: The View menu's entry of each overlay.
OVERLAY_TEXTS = {
    Overlay.ORIENTATION: "&Orientation marker",
    Overlay.LEGEND: "Colour &legend",
    Overlay.CROP_BOX: "&Crop box outline",
    Overlay.CLIP_PLANES: "Clipping &plane outlines",
}
#: Distance of the overlays from the frame's corners, pixels.
MARGIN_PX = 8.0
#: Length of the marker's axes, pixels.
MARKER_RADIUS_PX = 34.0
#: Colours of the marker's axes (x or L, y or P, z or S).
AXIS_COLOURS = (QColor(235, 90, 80), QColor(100, 210, 100), QColor(95, 150, 255))
#: The legend's panel, its colour bar and opacity plot, pixels.
LEGEND_SIZE_PX = (220.0, 84.0)
BAR_HEIGHT_PX = 12.0
CURVE_HEIGHT_PX = 26.0
#: Values sampled across the legend's bar.
LEGEND_SAMPLES = 256
#: Least distance between two value ticks of the legend, pixels.
TICK_SPACING_PX = 56.0
#: The crop box's lines and face handles: width and half the handles' side, pixels.
BOX_LINE_PX = 1.0
HANDLE_HALF_PX = 2.5
BOX_COLOUR = QColor(235, 235, 235, 190)
#: The clipping planes' outlines: the others', and the selected one's (wider, with a normal tick
#: this fraction of the volume's diagonal long).
PLANE_LINE_PX, SELECTED_LINE_PX = 1.0, 2.0
PLANE_COLOUR = QColor(120, 200, 255, 200)
#: Outline of the cutting plane (front and back techniques), dashed.
CUT_COLOUR = QColor(235, 130, 255, 220)
SELECTED_COLOUR = QColor(255, 190, 40, 235)
TICK_FRACTION = 0.08
_PANEL = QColor(0, 0, 0, 150)
_TEXT = QColor(225, 225, 225)


# -- what the legend shows ---------------------------------------------------------------------


@dataclass(frozen=True)
class Legend:
    """The legend of one frame.

    Attributes
    ----------
    title
        What it shows, with the value unit ("Transfer function (HU)").
    low, high
        The values its bar spans.
    rgba
        ``(LEGEND_SAMPLES, 4)`` colour and opacity at evenly spaced values from low to high.
    opacity
        Whether the opacity means something (else the bar is drawn opaque, without a curve).
    """

    title: str
    low: float
    high: float
    rgba: np.ndarray
    opacity: bool


def _titled(title: str, volume: Volume) -> str:
    unit = value_unit(volume)
    return f"{title} ({unit})" if unit else title


def _strongest_2d(settings: RenderSettings, values: np.ndarray) -> np.ndarray:
    """Per value, the 2-D TF's colour and opacity at the |∇f| where it is most opaque (each
    widget is most opaque along its top edge, g_max)."""
    widgets = settings.tf2d.widgets
    if not widgets:
        return np.zeros((len(values), 4))
    candidates = np.stack([settings.tf2d.evaluate(values, w.g_max) for w in widgets])
    best = np.argmax(candidates[..., 3], axis=0)
    return candidates[best, np.arange(len(values))]


def legend_for(volume: Volume, settings: RenderSettings) -> Legend:
    """The legend of a frame of ``volume`` rendered with ``settings``."""
    mode = settings.mode
    low, high = volume.value_range
    if mode is RenderMode.TF2D:
        low, high = value_range_with(low, high, [w.intensity for w in settings.tf2d.widgets])
        values = np.linspace(low, high, LEGEND_SAMPLES)
        return Legend(
            _titled("2-D TF, most opaque per value", volume),
            low,
            high,
            _strongest_2d(settings, values),
            True,
        )
    if mode is RenderMode.ISOSURFACE:
        iso = settings.isosurface.value
        low, high = value_range_with(low, high, [iso])
        values = np.linspace(low, high, LEGEND_SAMPLES)
        rgba = np.zeros((LEGEND_SAMPLES, 4))
        rgba[values >= iso] = (*settings.isosurface.color, 1.0)
        title = _titled(f"Isosurface at {format_value(iso)}", volume)
        return Legend(title, low, high, rgba, True)
    if mode is RenderMode.COMPOSITE or (mode is RenderMode.SLICER and settings.slicer.use_tf):
        low, high = value_range_with(low, high, [p.value for p in settings.tf1d.points])
        values = np.linspace(low, high, LEGEND_SAMPLES)
        rgba = settings.tf1d.evaluate(values)
        return Legend(_titled("Transfer function", volume), low, high, rgba, True)
    low, high = settings.window.resolve(volume.value_range)
    grey = np.linspace(0.0, 1.0, LEGEND_SAMPLES)
    rgba = np.column_stack([grey, grey, grey, np.ones(LEGEND_SAMPLES)])
    return Legend(_titled("Grey window", volume), low, high, rgba, False)


# -- drawing -----------------------------------------------------------------------------------


def paint_overlays(
    painter: QPainter,
    frame: QRectF,
    volume: Volume,
    settings: RenderSettings,
    shown: set[Overlay],
    selected_plane: int | None = None,
) -> None:
    """Draw the ``shown`` overlays over the frame drawn in ``frame`` (widget pixels);
    ``selected_plane`` is the number in ``all_planes(settings.clip)`` of the plane to highlight."""
    painter.save()
    painter.setRenderHint(QPainter.RenderHint.Antialiasing)
    font = QFont(painter.font())
    font.setPointSizeF(8.0)
    painter.setFont(font)
    if Overlay.CROP_BOX in shown and settings.clip.box is not None:
        paint_crop_box(painter, frame, volume, settings)
    if Overlay.CLIP_PLANES in shown and all_planes(settings.clip):
        paint_clip_planes(painter, frame, volume, settings, selected_plane)
    if Overlay.LEGEND in shown:
        paint_legend(painter, frame, legend_for(volume, settings))
    if Overlay.ORIENTATION in shown:
        paint_orientation(painter, frame, settings.camera, volume.patient_axes)
    painter.restore()


def widget_point(frame: QRectF, width: int, height: int, pixel: np.ndarray) -> QPointF:
    """Where image pixel position ``(row, column)`` of a ``width × height`` image drawn in
    ``frame`` lies in widget pixels (integer positions are pixel centres)."""
    row, column = pixel
    return QPointF(
        frame.left() + (column + 0.5) * frame.width() / width,
        frame.top() + (row + 0.5) * frame.height() / height,
    )


def paint_crop_box(
    painter: QPainter, frame: QRectF, volume: Volume, settings: RenderSettings
) -> None:
    """The crop box, cut to the volume, as the camera sees it: its edges and its face handles
    (nothing without a box)."""
    box = drawn_box(settings.clip.box, volume)
    if box is None:
        return
    width, height = settings.image.width, settings.image.height
    projection = ViewProjection.of(volume, settings.camera, width, height)
    painter.save()
    painter.setClipRect(frame)
    painter.setPen(QPen(BOX_COLOUR, BOX_LINE_PX))
    painter.setBrush(Qt.BrushStyle.NoBrush)
    draw_segments(painter, frame, width, height, box_edges_px(box, projection))
    painter.setBrush(BOX_COLOUR)
    for handle in face_handles(box, projection):
        centre = widget_point(frame, width, height, handle.pixel)
        painter.drawRect(
            QRectF(
                centre.x() - HANDLE_HALF_PX, centre.y() - HANDLE_HALF_PX, *[2 * HANDLE_HALF_PX] * 2
            )
        )
    painter.restore()


def plane_outlines(volume: Volume, settings: RenderSettings) -> list[tuple[int, np.ndarray]]:
    """Each plane of ``all_planes`` that cuts the crop box (or the volume's box): its number
    and its outline's corners in voxel indices (``plane_polygon``)."""
    box = whole_box(volume) if settings.clip.box is None else drawn_box(settings.clip.box, volume)
    if box is None:  # a crop box beyond the volume: nothing is drawn, nothing to cut
        return []
    outlines = []
    for number, plane in enumerate(all_planes(settings.clip)):
        polygon = plane_polygon(plane, box, volume)
        if len(polygon):
            outlines.append((number, polygon))
    return outlines


def paint_clip_planes(
    painter: QPainter,
    frame: QRectF,
    volume: Volume,
    settings: RenderSettings,
    selected_plane: int | None,
) -> None:
    """Each clipping plane's outline in the crop box (or the volume's box), the selected one
    last, wider, and with its normal's tick."""
    width, height = settings.image.width, settings.image.height
    projection = ViewProjection.of(volume, settings.camera, width, height)
    planes = all_planes(settings.clip)
    outlines = plane_outlines(volume, settings)
    outlines.sort(key=lambda numbered: numbered[0] == selected_plane)
    painter.save()
    painter.setClipRect(frame)
    for number, polygon in outlines:
        segments = outline_px(polygon, projection)
        if number == selected_plane:
            tick = normal_tick(polygon, planes[number], volume, TICK_FRACTION)
            tick_px = projection.segment(*tick)
            segments += [] if tick_px is None else [tick_px]
        painter.setPen(plane_pen(planes[number], number == selected_plane))
        draw_segments(painter, frame, width, height, segments)
    painter.restore()


def plane_pen(plane: ClipPlane, selected: bool) -> QPen:
    """The pen of a plane's outline: the selected plane's, else a clipping plane's or the
    cutting plane's (dashed)."""
    if selected:
        return QPen(SELECTED_COLOUR, SELECTED_LINE_PX)
    if isinstance(plane, CutPlane):
        return QPen(CUT_COLOUR, PLANE_LINE_PX, Qt.PenStyle.DashLine)
    return QPen(PLANE_COLOUR, PLANE_LINE_PX)


def draw_segments(
    painter: QPainter, frame: QRectF, width: int, height: int, segments: list[np.ndarray]
) -> None:
    """Draw image-pixel segments ``(2, 2)`` (row, column) of a ``width × height`` image drawn
    in ``frame`` with the painter's pen."""
    for start, end in segments:
        painter.drawLine(
            widget_point(frame, width, height, start), widget_point(frame, width, height, end)
        )


def paint_orientation(
    painter: QPainter, frame: QRectF, camera: Camera, patient_axes: np.ndarray | None
) -> None:
    """The marker in the frame's bottom left corner: axes from its centre, labelled at the
    ends, the far ends faint and the negative halves dashed."""
    reach = MARKER_RADIUS_PX + 12.0
    centre = QPointF(frame.left() + MARGIN_PX + reach, frame.bottom() - MARGIN_PX - reach)
    painter.setPen(Qt.PenStyle.NoPen)
    painter.setBrush(_PANEL)
    painter.drawEllipse(centre, reach, reach)
    bold = QFont(painter.font())
    bold.setBold(True)
    painter.setFont(bold)
    for end in marker_ends(camera, patient_axes):
        colour = QColor(AXIS_COLOURS[end.axis])
        colour.setAlphaF(0.45 if end.depth > 0.2 else 1.0)
        tip = QPointF(end.right, -end.up)
        style = Qt.PenStyle.SolidLine if end.positive else Qt.PenStyle.DashLine
        painter.setPen(QPen(colour, 2.0, style))
        painter.drawLine(centre, centre + tip * MARKER_RADIUS_PX)
        label = QRectF(-8.0, -8.0, 16.0, 16.0).translated(centre + tip * (MARKER_RADIUS_PX + 8.0))
        painter.setPen(colour)
        painter.drawText(label, Qt.AlignmentFlag.AlignCenter, end.label)


def paint_legend(painter: QPainter, frame: QRectF, legend: Legend) -> None:
    """The legend's panel in the frame's top right corner."""
    width, height = LEGEND_SIZE_PX
    panel = QRectF(frame.right() - MARGIN_PX - width, frame.top() + MARGIN_PX, width, height)
    painter.setPen(Qt.PenStyle.NoPen)
    painter.setBrush(_PANEL)
    painter.drawRoundedRect(panel, 4.0, 4.0)
    inner = panel.adjusted(8.0, 4.0, -8.0, -4.0)
    painter.setPen(_TEXT)
    painter.drawText(QRectF(inner.left(), inner.top(), inner.width(), 14.0), legend.title)
    curve = QRectF(inner.left(), inner.top() + 16.0, inner.width(), CURVE_HEIGHT_PX)
    bar = QRectF(inner.left(), curve.bottom() + 2.0, inner.width(), BAR_HEIGHT_PX)
    if legend.opacity:
        _paint_curve(painter, curve, legend.rgba[:, 3])
    _paint_bar(painter, bar, legend.rgba)
    _paint_ticks(painter, bar, legend.low, legend.high)


def _paint_curve(painter: QPainter, rect: QRectF, opacity: np.ndarray) -> None:
    """The opacity (0 at the bottom of ``rect``, 1 at its top) across the bar."""
    xs = np.linspace(rect.left(), rect.right(), len(opacity))
    ys = rect.bottom() - np.clip(opacity, 0.0, 1.0) * rect.height()
    path = QPainterPath(QPointF(xs[0], rect.bottom()))
    for x, y in zip(xs, ys, strict=True):
        path.lineTo(x, y)
    path.lineTo(xs[-1], rect.bottom())
    painter.fillPath(path, QColor(255, 255, 255, 60))
    painter.setPen(QPen(QColor(255, 255, 255), 1.2))
    painter.setBrush(Qt.BrushStyle.NoBrush)
    painter.drawPath(path)


def _paint_bar(painter: QPainter, rect: QRectF, rgba: np.ndarray) -> None:
    """The colours (drawn opaque: the curve above says how opaque)."""
    pixels = np.rint(np.clip(rgba, 0.0, 1.0) * 255).astype(np.uint8)
    pixels[:, 3] = 255
    pixels = np.ascontiguousarray(pixels[None])
    image = QImage(
        pixels.data, pixels.shape[1], 1, pixels.shape[1] * 4, QImage.Format.Format_RGBA8888
    )
    painter.drawImage(rect, image)
    painter.setPen(QColor(130, 130, 130))
    painter.setBrush(Qt.BrushStyle.NoBrush)
    painter.drawRect(rect)


def _paint_ticks(painter: QPainter, bar: QRectF, low: float, high: float) -> None:
    """Round values under the bar, with short tick lines."""
    span = high - low if high > low else 1.0
    step = span * TICK_SPACING_PX / max(bar.width(), 1.0)
    painter.setPen(_TEXT)
    for value in nice_ticks(low, high, step):
        x = bar.left() + (value - low) / span * bar.width()
        painter.drawLine(QPointF(x, bar.bottom()), QPointF(x, bar.bottom() + 3.0))
        left = min(
            max(x - TICK_SPACING_PX / 2, bar.left() - 6.0), bar.right() + 6.0 - TICK_SPACING_PX
        )
        label = QRectF(left, bar.bottom() + 3.0, TICK_SPACING_PX, 14.0)
        painter.drawText(label, Qt.AlignmentFlag.AlignHCenter, format_value(value))
