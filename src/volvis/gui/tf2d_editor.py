"""The 2-D transfer-function editor: triangle widgets over the value × gradient-magnitude histogram.

Each widget (Levoy's triangle with the specification's g_base / g_min / g_max extension, §2.2.1)
has handles: drag the apex (or the body) sideways for the intensity, a top corner for the
radius, and the three dots on the rail beside the triangle for g_base, g_min and g_max. The
order g_base ≤ g_min ≤ g_max is kept by pushing the neighbouring value along.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from PySide6.QtCore import QPointF, QRectF, QSignalBlocker, QSize, Qt
from PySide6.QtGui import (
    QBrush,
    QColor,
    QImage,
    QMouseEvent,
    QPainter,
    QPaintEvent,
    QPen,
    QPolygonF,
)
from PySide6.QtWidgets import (
    QComboBox,
    QFormLayout,
    QHBoxLayout,
    QPushButton,
    QVBoxLayout,
    QWidget,
)

from volvis.analysis.auto_tf import auto_tf2d
from volvis.document import Document
from volvis.gui.plot import Axis, format_value, plot_area, value_range_with
from volvis.gui.stats import VolumeStats
from volvis.gui.tf_canvas import HIT_RADIUS_PX, TFCanvas, TFEditor
from volvis.gui.widgets import ColourButton, float_spin, to_qcolor
from volvis.model.transfer import TransferFunction2D, TriangleWidget
from volvis.model.volume import Volume

#: Horizontal distance of the gradient rail from the triangle's top corner, pixels.
RAIL_OFFSET_PX = 16.0
#: Coalesce keys: one undo step per drag and per run of edits of one field.
DRAG_KEY = "tf2d.drag"
FIELD_KEY = "tf2d.field"


class Handle(StrEnum):
    """The parts of a triangle widget that can be dragged."""

    G_MIN = "g_min"
    G_MAX = "g_max"
    G_BASE = "g_base"
    LEFT = "left"
    RIGHT = "right"
    APEX = "apex"
    BODY = "body"


#: Hit-test order within one widget: g_min first, so it wins where it sits on g_base or g_max.
HANDLE_ORDER = (Handle.G_MIN, Handle.G_MAX, Handle.G_BASE, Handle.LEFT, Handle.RIGHT, Handle.APEX)


def adjusted(
    widget: TriangleWidget, field: str, value: object, min_step: float = 1e-6
) -> TriangleWidget:
    """``widget`` with ``field`` set to ``value``, the others pushed to keep it valid.

    ``g_base ≤ g_min ≤ g_max`` and ``g_base < g_max`` hold afterwards; ``min_step`` is the
    smallest gap kept between g_base and g_max and the smallest radius.
    """
    fields = dict(widget)
    if field in ("g_base", "g_min", "g_max", "radius"):
        value = float(value)  # type: ignore[arg-type]
    if field == "g_base":
        fields["g_base"] = min(max(value, 0.0), max(fields["g_max"] - min_step, 0.0))
        fields["g_min"] = max(fields["g_min"], fields["g_base"])
    elif field == "g_min":
        fields["g_min"] = min(max(value, 0.0), fields["g_max"])
        fields["g_base"] = min(fields["g_base"], fields["g_min"])
    elif field == "g_max":
        fields["g_max"] = max(value, fields["g_min"], fields["g_base"] + min_step)
    elif field == "radius":
        fields["radius"] = max(value, min_step)
    else:
        fields[field] = value
    return TriangleWidget.model_validate(fields)


def replaced(
    function: TransferFunction2D, index: int, widget: TriangleWidget
) -> TransferFunction2D:
    """``function`` with widget ``index`` replaced."""
    widgets = list(function.widgets)
    widgets[index] = widget
    return TransferFunction2D(widgets=tuple(widgets))


@dataclass(frozen=True)
class Drag:
    """A handle drag under way: which widget and handle, and where it started."""

    index: int
    handle: Handle
    start: TriangleWidget
    start_value: float


#: Brightness curve of the histogram image (below 1 lifts the sparse arches out of the dark).
HISTOGRAM_GAMMA = 0.6


def histogram_image(counts: np.ndarray) -> np.ndarray:
    """Grey uint8 ``(rows, cols)`` image of log-scaled counts, the highest gradient row on top."""
    logs = np.log1p(np.asarray(counts, dtype=np.float64))
    peak = logs.max() if logs.size and logs.max() > 0 else 1.0
    grey = 255.0 * (logs / peak) ** HISTOGRAM_GAMMA
    return np.ascontiguousarray(np.rint(grey).astype(np.uint8)[::-1])


class TF2DCanvas(TFCanvas):
    """The histogram with the triangle widgets; edits go straight to the document."""

    SECTION = "tf2d"
    ITEMS = "widgets"
    ALWAYS_SELECTED = True
    MINIMUM_SIZE = QSize(240, 180)
    SIZE_HINT = QSize(360, 260)

    def __init__(self, document: Document, parent: QWidget | None = None) -> None:
        super().__init__(document, parent)
        self._stats: VolumeStats | None = None
        self._image: QImage | None = None
        self._image_pixels: np.ndarray | None = None
        self._gradient_max = 1.0
        self._drag: Drag | None = None
        self._follow_document()

    # -- state ------------------------------------------------------------------------------

    def set_stats(self, stats: VolumeStats | None) -> None:
        """Draw this volume's 2-D histogram."""
        self._stats = stats
        if stats is None:
            self._image, self._image_pixels = None, None
        else:
            self._gradient_max = max(stats.gradient_max, 1e-6)
            pixels = histogram_image(stats.joint.counts)
            rows, cols = pixels.shape
            self._image_pixels = pixels  # QImage does not copy: keep its buffer alive
            self._image = QImage(pixels.data, cols, rows, cols, QImage.Format.Format_Grayscale8)
        self.update()

    def _on_volume(self, volume: Volume) -> None:
        self._volume_range = volume.value_range
        self._gradient_max = max(volume.max_gradient, 1e-6) if volume.has_gradient else 1.0
        self.set_stats(None)

    # -- geometry ---------------------------------------------------------------------------

    def axes(self) -> tuple[Axis, Axis]:
        """The value axis (x) and the gradient-magnitude axis (y) in widget pixels."""
        rect = plot_area(self.width(), self.height())
        low, high = value_range_with(
            *self._volume_range, [w.intensity for w in self._function.widgets]
        )
        g_top = max([self._gradient_max, *(w.g_max for w in self._function.widgets)])
        return Axis(low, high, rect.left(), rect.right()), Axis(
            0.0, g_top, rect.bottom(), rect.top()
        )

    def handle_positions(self, widget: TriangleWidget) -> dict[Handle, QPointF]:
        """Widget positions of the handles of ``widget`` (the body has none)."""
        x_axis, y_axis = self.axes()
        left_x = x_axis.to_px(widget.intensity - widget.radius)
        right_x = x_axis.to_px(widget.intensity + widget.radius)
        rail_x = right_x + RAIL_OFFSET_PX
        if rail_x > plot_area(self.width(), self.height()).right() - 4.0:
            rail_x = left_x - RAIL_OFFSET_PX
        top_y = y_axis.to_px(widget.g_max)
        return {
            Handle.G_MIN: QPointF(rail_x, y_axis.to_px(widget.g_min)),
            Handle.G_MAX: QPointF(rail_x, top_y),
            Handle.G_BASE: QPointF(rail_x, y_axis.to_px(widget.g_base)),
            Handle.LEFT: QPointF(left_x, top_y),
            Handle.RIGHT: QPointF(right_x, top_y),
            Handle.APEX: QPointF(x_axis.to_px(widget.intensity), y_axis.to_px(widget.g_base)),
        }

    def triangle(self, widget: TriangleWidget) -> QPolygonF:
        """The full triangle (apex, top right, top left) in widget pixels."""
        positions = self.handle_positions(widget)
        return QPolygonF([positions[Handle.APEX], positions[Handle.RIGHT], positions[Handle.LEFT]])

    def band(self, widget: TriangleWidget) -> QPolygonF:
        """The part of the triangle between g_min and g_max, where the widget has opacity."""
        x_axis, y_axis = self.axes()
        t = (widget.g_min - widget.g_base) / (widget.g_max - widget.g_base)
        half = widget.radius * t
        bottom, top = y_axis.to_px(widget.g_min), y_axis.to_px(widget.g_max)
        fv, r = widget.intensity, widget.radius
        return QPolygonF(
            [
                QPointF(x_axis.to_px(fv - half), bottom),
                QPointF(x_axis.to_px(fv + half), bottom),
                QPointF(x_axis.to_px(fv + r), top),
                QPointF(x_axis.to_px(fv - r), top),
            ]
        )

    def hit(self, position: QPointF) -> tuple[int, Handle] | None:
        """The widget and handle under ``position``: the selected widget's handles first."""
        count = len(self._function.widgets)
        order = ([self._selected] if self._selected >= 0 else []) + [
            i for i in reversed(range(count)) if i != self._selected
        ]
        for index in order:
            positions = self.handle_positions(self._function.widgets[index])
            for handle in HANDLE_ORDER:
                delta = positions[handle] - position
                if np.hypot(delta.x(), delta.y()) <= HIT_RADIUS_PX:
                    return index, handle
        for index in order:
            if self.triangle(self._function.widgets[index]).containsPoint(
                position, Qt.FillRule.OddEvenFill
            ):
                return index, Handle.BODY
        return None

    # -- editing ----------------------------------------------------------------------------

    def dragged(self, drag: Drag, value: float, gradient: float) -> TriangleWidget:
        """The widget after dragging ``drag``'s handle to (value, gradient magnitude)."""
        widget = self._function.widgets[drag.index]
        x_axis, y_axis = self.axes()
        value_step = 2e-3 * (x_axis.high - x_axis.low)
        gradient_step = 1e-3 * y_axis.high
        if drag.handle is Handle.APEX:
            return adjusted(widget, "intensity", value)
        if drag.handle is Handle.BODY:
            return adjusted(widget, "intensity", drag.start.intensity + value - drag.start_value)
        if drag.handle in (Handle.LEFT, Handle.RIGHT):
            return adjusted(widget, "radius", abs(value - widget.intensity), value_step)
        return adjusted(widget, str(drag.handle), gradient, gradient_step)

    def remove_selected(self) -> None:
        """Remove the selected widget."""
        index = self._selected
        if 0 <= index < len(self._function.widgets):
            widgets = self._function.widgets[:index] + self._function.widgets[index + 1 :]
            self._selected = -1
            self._commit(TransferFunction2D(widgets=widgets), None)
            self.select(min(index, len(widgets) - 1))

    def mousePressEvent(self, event: QMouseEvent) -> None:
        if event.button() != Qt.MouseButton.LeftButton:
            return
        found = self.hit(event.position())
        if found is None:
            return
        index, handle = found
        self.select(index)
        x_axis, _ = self.axes()
        start_value = x_axis.to_value(event.position().x(), clamp=False)
        self._drag = Drag(index, handle, self._function.widgets[index], start_value)

    def mouseMoveEvent(self, event: QMouseEvent) -> None:
        if self._drag is None:
            return
        x_axis, y_axis = self.axes()
        position = event.position()
        widget = self.dragged(
            self._drag, x_axis.to_value(position.x()), y_axis.to_value(position.y())
        )
        if widget != self._function.widgets[self._drag.index]:
            self._commit(replaced(self._function, self._drag.index, widget), DRAG_KEY)

    # -- painting ---------------------------------------------------------------------------

    def paintEvent(self, _event: QPaintEvent) -> None:
        painter = QPainter(self)
        rect = plot_area(self.width(), self.height())
        painter.fillRect(rect, QColor(0, 0, 0))
        x_axis, y_axis = self.axes()
        if self._image is not None and self._stats is not None:
            edges = self._stats.joint
            target = QRectF(
                QPointF(x_axis.to_px(edges.value_edges[0]), y_axis.to_px(edges.gradient_edges[-1])),
                QPointF(x_axis.to_px(edges.value_edges[-1]), y_axis.to_px(0.0)),
            )
            painter.drawImage(target, self._image)
        painter.setRenderHint(QPainter.RenderHint.Antialiasing)
        painter.setClipRect(rect.adjusted(-8, -8, 8, 8))
        for index, widget in enumerate(self._function.widgets):
            if index != self._selected:
                self._paint_widget(painter, widget, selected=False)
        if self._selected >= 0:
            self._paint_widget(painter, self._function.widgets[self._selected], selected=True)
        painter.setClipping(False)
        self._paint_axes(painter, rect, x_axis, y_axis)
        painter.end()

    def _paint_axes(self, painter: QPainter, rect: QRectF, x_axis: Axis, y_axis: Axis) -> None:
        self._paint_frame(painter, rect, x_axis, "value →   (|∇f| ↑, log counts)")
        painter.drawText(
            QRectF(rect.left() + 4, rect.top() + 2, rect.width(), 16),
            Qt.AlignmentFlag.AlignLeft,
            f"|∇f| {format_value(y_axis.high)}",
        )

    def _paint_widget(self, painter: QPainter, widget: TriangleWidget, selected: bool) -> None:
        colour = to_qcolor(widget.color)
        fill = QColor(colour)
        fill.setAlphaF(0.2 + 0.5 * widget.opacity)
        outline = QColor(255, 255, 255) if selected else QColor(170, 170, 170)
        painter.setPen(Qt.PenStyle.NoPen)
        painter.setBrush(fill)
        painter.drawPolygon(self.band(widget))
        painter.setBrush(Qt.BrushStyle.NoBrush)
        painter.setPen(QPen(outline, 1.8 if selected else 1.0, Qt.PenStyle.DashLine))
        painter.drawPolygon(self.triangle(widget))
        painter.setPen(QPen(outline, 1.8 if selected else 1.0))
        painter.drawPolygon(self.band(widget))
        positions = self.handle_positions(widget)
        rail_top, rail_bottom = positions[Handle.G_MAX], positions[Handle.G_BASE]
        painter.setPen(QPen(outline, 1.0, Qt.PenStyle.DotLine))
        painter.drawLine(rail_top, rail_bottom)
        painter.setPen(QPen(QColor(20, 20, 20), 1.2))
        radius = 5.5 if selected else 4.0
        for handle in (Handle.APEX, Handle.LEFT, Handle.RIGHT):
            painter.setBrush(QBrush(colour if handle is not Handle.APEX else outline))
            painter.drawEllipse(positions[handle], radius, radius)
        painter.setBrush(QBrush(QColor(255, 210, 60)))
        labels: dict[float, list[str]] = {}
        for handle, label in (
            (Handle.G_BASE, "base"),
            (Handle.G_MIN, "min"),
            (Handle.G_MAX, "max"),
        ):
            centre = positions[handle]
            painter.setPen(QPen(QColor(20, 20, 20), 1.2))
            side = radius * 1.6
            painter.drawRect(QRectF(centre.x() - side / 2, centre.y() - side / 2, side, side))
            labels.setdefault(round(centre.y()), []).append(label)
        if selected:
            painter.setPen(QColor(255, 230, 150))
            x = positions[Handle.G_MAX].x() + 8
            area = plot_area(self.width(), self.height())
            for y, names in labels.items():
                baseline = min(max(y + 4, area.top() + 12), area.bottom() - 3)
                painter.drawText(QPointF(x, baseline), " = ".join(names))


class TF2DEditor(TFEditor):
    """The canvas, the widget list with add/remove, and fields for the selected widget."""

    FIELDS = ("intensity", "radius", "opacity", "g_base", "g_min", "g_max")

    canvas: TF2DCanvas

    def __init__(self, document: Document, parent: QWidget | None = None) -> None:
        super().__init__(document, TF2DCanvas(document), parent)
        self.widget_box = QComboBox()
        self.add_button = QPushButton("Add")
        self.remove_button = QPushButton("Remove")
        self.auto_button = QPushButton("Automatic")
        self.reset_button = QPushButton("Reset")
        self.colour_button = ColourButton("Colour of the triangle widget")
        self.fields = {
            "intensity": float_spin(-1e12, 1e12, 1.0, 3),
            "radius": float_spin(1e-6, 1e12, 1.0, 3),
            "opacity": float_spin(0.0, 1.0, 0.02, 3),
            "g_base": float_spin(0.0, 1e12, 0.5, 3),
            "g_min": float_spin(0.0, 1e12, 0.5, 3),
            "g_max": float_spin(1e-6, 1e12, 0.5, 3),
        }
        self._layout()
        self.widget_box.activated.connect(self.canvas.select)
        self.add_button.clicked.connect(self.add_widget)
        self.remove_button.clicked.connect(self.canvas.remove_selected)
        self.auto_button.clicked.connect(self.automatic)
        self.reset_button.clicked.connect(self.reset)
        self.colour_button.colour_chosen.connect(lambda colour: self._edit("color", colour))
        for name, spin in self.fields.items():
            spin.valueChanged.connect(lambda value, name=name: self._edit(name, value))
        self._follow_document()

    def _layout(self) -> None:
        self.auto_button.setToolTip("Triangle widgets on the boundaries found in the histograms")
        self.reset_button.setToolTip("One template widget, as in VolVis")
        chooser = QHBoxLayout()
        chooser.addWidget(self.widget_box, 1)
        chooser.addWidget(self.add_button)
        chooser.addWidget(self.remove_button)
        form = QFormLayout()
        labels = {
            "intensity": "Intensity f_v",
            "radius": "Radius r",
            "opacity": "Opacity α_v",
            "g_base": "|∇f| base",
            "g_min": "|∇f| min",
            "g_max": "|∇f| max",
        }
        for name in self.FIELDS:
            form.addRow(labels[name], self.fields[name])
        form.addRow("Colour", self.colour_button)
        tools = QHBoxLayout()
        tools.addStretch(1)
        tools.addWidget(self.auto_button)
        tools.addWidget(self.reset_button)
        layout = QVBoxLayout(self)
        layout.addWidget(self.canvas, 1)
        layout.addLayout(chooser)
        layout.addLayout(form)
        layout.addLayout(tools)

    def set_stats(self, stats: VolumeStats | None) -> None:
        """Draw this volume's 2-D histogram."""
        self.canvas.set_stats(stats)

    def _template(self) -> TriangleWidget | None:
        volume = self._document.volume
        if volume is None:
            return None
        return TriangleWidget.template(volume.value_range[1], volume.max_gradient)

    def add_widget(self) -> None:
        """Add a template widget and select it."""
        template = self._template()
        if template is not None:
            widgets = (*self._current().widgets, template)
            self._update(TransferFunction2D(widgets=widgets))
            self.canvas.select(len(widgets) - 1)

    def reset(self) -> None:
        """Back to the single template widget."""
        template = self._template()
        if template is not None:
            self._update(TransferFunction2D(widgets=(template,)))

    def automatic(self) -> None:
        """Widgets on the material boundaries the histograms show."""
        volume = self._document.volume
        if volume is not None:
            self._update(auto_tf2d(volume))

    def _on_function(self, function: TransferFunction2D) -> None:
        with QSignalBlocker(self.widget_box):
            self.widget_box.clear()
            for index, widget in enumerate(function.widgets):
                self.widget_box.addItem(
                    f"Widget {index + 1}: f_v {widget.intensity:.4g}, r {widget.radius:.4g}"
                )
        self._show_selection(self.canvas.selected)

    def _show_selection(self, index: int) -> None:
        widgets = self._document.settings.tf2d.widgets
        has_widget = 0 <= index < len(widgets)
        for widget in (*self.fields.values(), self.colour_button, self.remove_button):
            widget.setEnabled(has_widget)
        with QSignalBlocker(self.widget_box):
            self.widget_box.setCurrentIndex(index if has_widget else -1)
        if not has_widget:
            return
        selected = widgets[index]
        for name, spin in self.fields.items():
            with QSignalBlocker(spin):
                spin.setValue(getattr(selected, name))
        self.colour_button.set_colour(selected.color)

    def _edit(self, field: str, value) -> None:
        selection = self._selection()
        if selection is None:
            return
        index, function = selection
        widget = adjusted(function.widgets[index], field, value)
        self._update(replaced(function, index, widget), None if field == "color" else FIELD_KEY)
        self._show_selection(index)
