"""The 2-D transfer-function editor: triangle widgets over the value × gradient-magnitude histogram.

Each widget (Levoy's triangle with the specification's g_base / g_min / g_max extension, §2.2.1)
has handles: drag the apex (or the body) sideways for the intensity, a top corner for the
radius, and the three dots on the rail beside the triangle for g_base, g_min and g_max. The
order g_base ≤ g_min ≤ g_max is kept by pushing the neighbouring value along. Ctrl+wheel over
the plot (or the field under it) zooms the |∇f| axis; what lies above its top is cut off, and its
handles wait on the top edge.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from PySide6.QtCore import QPointF, QRectF, QSignalBlocker, QSize, Qt, Signal
from PySide6.QtGui import (
    QBrush,
    QColor,
    QFontMetricsF,
    QImage,
    QMouseEvent,
    QPainter,
    QPaintEvent,
    QPen,
    QPolygonF,
    QWheelEvent,
)
from PySide6.QtWidgets import (
    QComboBox,
    QFormLayout,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QVBoxLayout,
    QWidget,
)

from volvis.analysis.auto_tf import auto_tf2d
from volvis.document import Document
from volvis.gui.plot import Axis, plot_area, spread, value_caption, value_range_with
from volvis.gui.preset_box import PresetBox
from volvis.gui.stats import VolumeStats
from volvis.gui.tf_canvas import HIT_RADIUS_PX, PROBE_COLOUR, TFCanvas, TFEditor
from volvis.gui.widgets import ColourButton, float_spin, to_qcolor
from volvis.model.transfer import MAX_WIDGETS, TransferFunction2D, TriangleWidget
from volvis.model.volume import Volume

#: Horizontal distance of the gradient rail from the triangle's top corner, pixels.
RAIL_OFFSET_PX = 16.0
#: Least distance of the rail from the plot's sides (its square handles fit inside), pixels.
RAIL_INSET_PX = 6.0
#: Gap between the rail and its handles' labels, pixels.
LABEL_GAP_PX = 8.0
#: Factor by which one wheel notch (with Ctrl) zooms the |∇f| axis; the most it zooms in.
ZOOM_PER_NOTCH = 1.25
MAX_ZOOM = 64.0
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


def shown_fraction(widget: TriangleWidget, g_top: float) -> float:
    """The part of the widget's half width shown below a |∇f| axis that ends at ``g_top``."""
    return min(max((g_top - widget.g_base) / (widget.g_max - widget.g_base), 0.0), 1.0)


class TF2DCanvas(TFCanvas):
    """The histogram with the triangle widgets; edits go straight to the document."""

    gradient_top_changed = Signal(float)
    """The |∇f| value at the top of the plot changed (a zoom, another volume or function)."""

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
        self._zoom_top: float | None = None
        self._shown_top = 0.0
        self._drag: Drag | None = None
        self._probe: tuple[float, float | None] | None = None
        self.setToolTip(
            "Log counts of (value, |∇f|). Drag a triangle's handles; Ctrl+wheel zooms the |∇f| axis"
        )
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
        self._axis_changed()
        self.update()

    def set_probe(self, value: float | None, magnitude: float | None = None) -> None:
        """Mark the render view's probed (value, |∇f|) with a cross; without a magnitude, the
        value with a vertical line (None: no mark)."""
        self._probe = None if value is None else (value, magnitude)
        self.update()

    def _on_volume(self, volume: Volume) -> None:
        self._gradient_max = max(volume.max_gradient, 1e-6) if volume.has_gradient else 1.0
        self._zoom_top = None
        self.set_stats(None)

    def set_function(self, function: TransferFunction2D) -> None:
        super().set_function(function)
        self._axis_changed()

    def captions(self) -> tuple[str, str]:
        """The captions of the value axis and the |∇f| axis (value units per voxel)."""
        return value_caption(self._value_unit), f"|∇f| ({self._value_unit or 'value'}/voxel)"

    # -- the |∇f| axis's zoom ---------------------------------------------------------------

    def full_gradient_top(self) -> float:
        """The top of the unzoomed |∇f| axis: the largest gradient and every widget's g_max."""
        return max([self._gradient_max, *(w.g_max for w in self._function.widgets)])

    def gradient_top(self) -> float:
        """The |∇f| value at the top of the plot."""
        full = self.full_gradient_top()
        top = full if self._zoom_top is None else self._zoom_top
        return min(max(top, full / MAX_ZOOM), full)

    def set_gradient_top(self, top: float | None) -> None:
        """Zoom the |∇f| axis to end at ``top`` (None: the full range)."""
        self._zoom_top = top
        self._axis_changed()
        self.update()

    def _axis_changed(self) -> None:
        top = self.gradient_top()
        if top != self._shown_top:
            self._shown_top = top
            self.gradient_top_changed.emit(top)

    def wheelEvent(self, event: QWheelEvent) -> None:
        if not event.modifiers() & Qt.KeyboardModifier.ControlModifier:
            event.ignore()
            return
        notches = event.angleDelta().y() / 120.0
        self.set_gradient_top(self.gradient_top() / ZOOM_PER_NOTCH**notches)
        event.accept()

    # -- geometry ---------------------------------------------------------------------------

    def axes(self) -> tuple[Axis, Axis]:
        """The value axis (x) and the gradient-magnitude axis (y) in widget pixels.

        The value axis holds the volume's range and every widget's full width.
        """
        rect = plot_area(self.width(), self.height())
        ends = [w.intensity + side * w.radius for w in self._function.widgets for side in (-1, 1)]
        low, high = value_range_with(*self._volume_range, ends)
        return Axis(low, high, rect.left(), rect.right()), Axis(
            0.0, self.gradient_top(), rect.bottom(), rect.top()
        )

    def handle_positions(self, widget: TriangleWidget) -> dict[Handle, QPointF]:
        """Widget positions of the handles of ``widget`` (the body has none), all in the plot.

        Above the |∇f| axis's top a handle sits on the top edge: the rail's there, the top
        corners where the triangle's sides cross it.
        """
        x_axis, y_axis = self.axes()
        rect = plot_area(self.width(), self.height())
        g_top = min(widget.g_max, y_axis.high)
        half = widget.radius * shown_fraction(widget, g_top)
        left_x, right_x = (
            x_axis.to_px(widget.intensity - half),
            x_axis.to_px(widget.intensity + half),
        )
        rail_x = right_x + RAIL_OFFSET_PX
        if rail_x > rect.right() - RAIL_INSET_PX:
            rail_x = max(left_x - RAIL_OFFSET_PX, rect.left() + RAIL_INSET_PX)
        top_y = y_axis.to_px(g_top)
        return {
            Handle.G_MIN: QPointF(rail_x, y_axis.to_px(min(widget.g_min, y_axis.high))),
            Handle.G_MAX: QPointF(rail_x, top_y),
            Handle.G_BASE: QPointF(rail_x, y_axis.to_px(min(widget.g_base, y_axis.high))),
            Handle.LEFT: QPointF(left_x, top_y),
            Handle.RIGHT: QPointF(right_x, top_y),
            Handle.APEX: QPointF(
                x_axis.to_px(widget.intensity), y_axis.to_px(min(widget.g_base, y_axis.high))
            ),
        }

    def label_rects(self, widget: TriangleWidget) -> list[tuple[QRectF, str]]:
        """Where the names of the rail's handles go: beside the rail, inside the plot, apart.

        Handles at one height share a label ("base = min").
        """
        positions = self.handle_positions(widget)
        rows: dict[float, list[str]] = {}
        for handle, name in ((Handle.G_BASE, "base"), (Handle.G_MIN, "min"), (Handle.G_MAX, "max")):
            rows.setdefault(round(positions[handle].y()), []).append(name)
        metrics = QFontMetricsF(self.font())
        line = metrics.height()
        rect = plot_area(self.width(), self.height())
        heights = sorted(rows)
        centres = spread(heights, line, rect.top() + line / 2, rect.bottom() - line / 2)
        rail_x = positions[Handle.G_MAX].x()
        placed = []
        for height, centre in zip(heights, centres, strict=True):
            text = " = ".join(rows[height])
            width = metrics.horizontalAdvance(text) + 2.0
            left = rail_x + LABEL_GAP_PX
            if left + width > rect.right():
                left = rail_x - LABEL_GAP_PX - width
            placed.append((QRectF(left, centre - line / 2, width, line), text))
        return placed

    def triangle(self, widget: TriangleWidget) -> QPolygonF:
        """The full triangle (apex, top right, top left) in widget pixels, even where cut off."""
        x_axis, y_axis = self.axes()
        top_y = y_axis.to_px(widget.g_max)
        return QPolygonF(
            [
                QPointF(x_axis.to_px(widget.intensity), y_axis.to_px(widget.g_base)),
                QPointF(x_axis.to_px(widget.intensity + widget.radius), top_y),
                QPointF(x_axis.to_px(widget.intensity - widget.radius), top_y),
            ]
        )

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
            shown = shown_fraction(widget, min(widget.g_max, y_axis.high))
            if shown <= 0.0:
                return widget
            return adjusted(widget, "radius", abs(value - widget.intensity) / shown, value_step)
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
        painter.setClipRect(rect)  # a zoomed histogram reaches above the plot
        if self._image is not None and self._stats is not None:
            edges = self._stats.joint
            target = QRectF(
                QPointF(x_axis.to_px(edges.value_edges[0]), y_axis.to_px(edges.gradient_edges[-1])),
                QPointF(x_axis.to_px(edges.value_edges[-1]), y_axis.to_px(0.0)),
            )
            painter.drawImage(target, self._image)
        painter.setClipping(False)
        painter.setRenderHint(QPainter.RenderHint.Antialiasing)
        for index, widget in enumerate(self._function.widgets):
            if index != self._selected:
                self._paint_widget(painter, rect, widget, selected=False)
        if self._selected >= 0:
            self._paint_widget(painter, rect, self._function.widgets[self._selected], selected=True)
        self._paint_probe(painter, rect, x_axis, y_axis)
        self._paint_frame(painter, rect, x_axis, y_axis)
        painter.end()

    def _paint_probe(self, painter: QPainter, rect: QRectF, x_axis: Axis, y_axis: Axis) -> None:
        if self._probe is None:
            return
        value, magnitude = self._probe
        x = x_axis.to_px(value)
        painter.setClipRect(rect)
        painter.setPen(QPen(PROBE_COLOUR, 1.5))
        if magnitude is None:
            painter.drawLine(QPointF(x, rect.top()), QPointF(x, rect.bottom()))
        else:
            y = y_axis.to_px(magnitude)
            painter.drawLine(QPointF(x - 7.0, y), QPointF(x + 7.0, y))
            painter.drawLine(QPointF(x, y - 7.0), QPointF(x, y + 7.0))
        painter.setClipping(False)

    def _paint_widget(
        self, painter: QPainter, rect: QRectF, widget: TriangleWidget, selected: bool
    ) -> None:
        """The widget's shape cut off at the plot's edges, then its handles (and labels)."""
        colour = to_qcolor(widget.color)
        fill = QColor(colour)
        fill.setAlphaF(0.2 + 0.5 * widget.opacity)
        outline = QColor(255, 255, 255) if selected else QColor(170, 170, 170)
        painter.setClipRect(rect)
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
        painter.setClipping(False)
        painter.setPen(QPen(QColor(20, 20, 20), 1.2))
        radius = 5.5 if selected else 4.0
        for handle in (Handle.APEX, Handle.LEFT, Handle.RIGHT):
            painter.setBrush(QBrush(colour if handle is not Handle.APEX else outline))
            painter.drawEllipse(positions[handle], radius, radius)
        painter.setBrush(QBrush(QColor(255, 210, 60)))
        side = radius * 1.6
        for handle in (Handle.G_BASE, Handle.G_MIN, Handle.G_MAX):
            centre = positions[handle]
            painter.drawRect(QRectF(centre.x() - side / 2, centre.y() - side / 2, side, side))
        if selected:
            for label, text in self.label_rects(widget):
                painter.fillRect(label, QColor(0, 0, 0, 150))  # legible over the histogram
                painter.setPen(QColor(255, 230, 150))
                painter.drawText(label, Qt.AlignmentFlag.AlignCenter, text)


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
        self.preset_box = PresetBox(document, "tf2d")
        self.colour_button = ColourButton("Colour of the triangle widget")
        self.gradient_top_field = float_spin(1e-6, 1e12, 1.0, 3)
        self.full_range_button = QPushButton("Full range")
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
        self.gradient_top_field.valueChanged.connect(self._zoom_to)
        self.full_range_button.clicked.connect(lambda: self.canvas.set_gradient_top(None))
        self.canvas.gradient_top_changed.connect(self._show_gradient_top)
        self._show_gradient_top(self.canvas.gradient_top())
        for name, spin in self.fields.items():
            spin.valueChanged.connect(lambda value, name=name: self._edit(name, value))
        self._follow_document()

    def _layout(self) -> None:
        self.auto_button.setToolTip("Triangle widgets on the boundaries found in the histograms")
        self.reset_button.setToolTip("One template widget, as in VolVis")
        self.preset_box.setToolTip(
            "Replace the widgets by a 2-D preset (and switch to the 2-D mode); right-click to "
            "remove a saved one"
        )
        self.gradient_top_field.setToolTip(
            "The |∇f| value at the top of the plot (Ctrl+wheel over the plot zooms)"
        )
        self.full_range_button.setToolTip("Show the whole |∇f| range")
        zoom = QHBoxLayout()
        zoom.addWidget(QLabel("|∇f| axis up to"))
        zoom.addWidget(self.gradient_top_field, 1)
        zoom.addWidget(self.full_range_button)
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
        form.addRow("Preset", self.preset_box)
        tools = QHBoxLayout()
        tools.addStretch(1)
        tools.addWidget(self.auto_button)
        tools.addWidget(self.reset_button)
        layout = QVBoxLayout(self)
        layout.addWidget(self.canvas, 1)
        layout.addLayout(zoom)
        layout.addLayout(chooser)
        layout.addLayout(form)
        layout.addLayout(tools)

    def set_stats(self, stats: VolumeStats | None) -> None:
        """Draw this volume's 2-D histogram."""
        self.canvas.set_stats(stats)

    def _zoom_to(self, top: float) -> None:
        self.canvas.set_gradient_top(top)
        self._show_gradient_top(self.canvas.gradient_top())

    def _show_gradient_top(self, top: float) -> None:
        with QSignalBlocker(self.gradient_top_field):
            self.gradient_top_field.setSingleStep(self.canvas.full_gradient_top() / 20.0)
            self.gradient_top_field.setValue(top)

    def _template(self) -> TriangleWidget | None:
        volume = self._document.volume
        if volume is None:
            return None
        return TriangleWidget.template(volume.value_range[1], volume.max_gradient)

    def add_widget(self) -> None:
        """Add a template widget and select it (up to :data:`MAX_WIDGETS`)."""
        template = self._template()
        if template is not None and len(self._current().widgets) < MAX_WIDGETS:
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
        full = len(widgets) >= MAX_WIDGETS
        self.add_button.setEnabled(not full)
        self.add_button.setToolTip(f"At most {MAX_WIDGETS} widgets" if full else "Add a widget")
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
