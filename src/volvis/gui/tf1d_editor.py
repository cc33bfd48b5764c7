"""The 1-D transfer-function editor: opacity curve over the value histogram, colours, presets.

Mouse: a click on empty space adds a control point (with the colour the function has there)
and drags it; a drag moves a point (the end points only up and down); a right click or Delete
removes a point (the end points stay); a double click picks a point's colour. The preset box
offers the automatic TF and the presets that fit the volume (:mod:`volvis.io.presets`: built-in
and saved); "Save as preset…" saves the current function and shading under a name.
"""

from __future__ import annotations

import bisect

import numpy as np
from PySide6.QtCore import QPointF, QRectF, QSignalBlocker, QSize, Qt
from PySide6.QtGui import QColor, QMouseEvent, QPainter, QPainterPath, QPaintEvent, QPen
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QFormLayout,
    QHBoxLayout,
    QInputDialog,
    QLabel,
    QMessageBox,
    QPushButton,
    QToolTip,
    QVBoxLayout,
    QWidget,
)

from volvis.analysis.auto_tf import auto_tf1d
from volvis.analysis.presets import is_hounsfield
from volvis.document import Document
from volvis.gui.plot import (
    Axis,
    ColourBar,
    format_value,
    plot_area,
    value_caption,
    value_range_with,
)
from volvis.gui.preset_box import PresetBox
from volvis.gui.tf_canvas import HIT_RADIUS_PX, PROBE_COLOUR, TFCanvas, TFEditor
from volvis.gui.widgets import ColourButton, ask_colour, float_spin, to_qcolor
from volvis.io.presets import PresetError, check_name, save_preset, saved_presets
from volvis.model.preset import Preset, PresetUnits
from volvis.model.transfer import MAX_CONTROL_POINTS, ControlPoint, TransferFunction1D
from volvis.model.volume import Volume

#: Coalesce keys: one undo step per drag and per run of edits of one field.
DRAG_KEY = "tf1d.drag"
FIELD_KEY = "tf1d.field"
#: The preset box's prompt, and its first entry: the automatic TF (not a preset: it is placed
#: on each volume's histogram).
PRESETS_PROMPT = "choose…"
AUTOMATIC = "Automatic (from the histogram)"
#: Pixels a dragged point may lag the pointer before the editor says why it stopped.
LIMIT_SLACK_PX = 3.0


def histogram_note(volume: Volume) -> str:
    """Where the histogram comes from when it is not the finest voxels: ``"of level 3
    (256×256×480)"`` for a volume held as a coarse level of its pyramid, else ""."""
    if volume.pyramid is None or volume.pyramid_level == 0:
        return ""
    x, y, z = volume.shape_xyz
    return f"of level {volume.pyramid_level} ({x}×{y}×{z})"


def histogram_heights(counts: np.ndarray, log_scale: bool) -> np.ndarray:
    """Bar heights in [0, 1]; the linear scale lets one dominant bin (air) run off the top."""
    counts = np.asarray(counts, dtype=np.float64)
    if counts.size == 0 or counts.max() <= 0:
        return np.zeros_like(counts)
    if log_scale:
        return np.log1p(counts) / np.log1p(counts.max())
    reference = np.partition(counts, -2)[-2] if counts.size > 1 else counts.max()
    return np.clip(counts / max(reference, 1.0), 0.0, 1.0)


def with_point(function: TransferFunction1D, index: int, **fields: float) -> TransferFunction1D:
    """``function`` with control point ``index`` changed (fields of :class:`ControlPoint`)."""
    points = list(function.points)
    points[index] = ControlPoint.model_validate({**dict(points[index]), **fields})
    return TransferFunction1D(points=tuple(points))


def moved_value(function: TransferFunction1D, index: int, value: float, ends_fixed: bool) -> float:
    """Where point ``index`` may go when asked to ``value``: between its neighbours."""
    points = function.points
    if ends_fixed and index in (0, len(points) - 1):
        return points[index].value
    low = points[index - 1].value if index > 0 else -np.inf
    high = points[index + 1].value if index < len(points) - 1 else np.inf
    return float(min(max(value, low), high))


def limit_text(function: TransferFunction1D, index: int, value: float) -> str:
    """Why point ``index``, asked to ``value``, stays where :func:`moved_value` puts it."""
    points = function.points
    if index in (0, len(points) - 1):
        return "An end point moves only up and down"
    neighbour = points[index - 1] if value < points[index].value else points[index + 1]
    return f"Stopped at its neighbour at {format_value(neighbour.value)}: points keep their order"


def inserted(
    function: TransferFunction1D, value: float, opacity: float
) -> tuple[TransferFunction1D, int]:
    """``function`` with a point at ``value`` (its colour there, ``opacity``) and its index."""
    r, g, b, _ = function.evaluate(np.array([value]))[0]
    point = ControlPoint(value=value, r=float(r), g=float(g), b=float(b), a=opacity)
    index = bisect.bisect_right([p.value for p in function.points], value)
    points = (*function.points[:index], point, *function.points[index:])
    return TransferFunction1D(points=points), index


def removed(function: TransferFunction1D, index: int) -> TransferFunction1D:
    """``function`` without interior point ``index`` (end points are kept)."""
    if index <= 0 or index >= len(function.points) - 1:
        return function
    return TransferFunction1D(points=function.points[:index] + function.points[index + 1 :])


# -- the canvas ------------------------------------------------------------------------------


class TF1DCanvas(TFCanvas):
    """The opacity curve over the histogram; edits go straight to the document."""

    SECTION = "tf1d"
    ITEMS = "points"
    MINIMUM_SIZE = QSize(240, 150)
    SIZE_HINT = QSize(360, 220)

    def __init__(self, document: Document, parent: QWidget | None = None) -> None:
        super().__init__(document, parent)
        self._counts: np.ndarray | None = None
        self._log_scale = True
        self._drag: int | None = None
        self._probe: float | None = None
        self._follow_document()

    # -- state ------------------------------------------------------------------------------

    @property
    def log_scale(self) -> bool:
        """Whether the histogram is drawn on a log scale."""
        return self._log_scale

    def set_histogram(self, counts: np.ndarray | None) -> None:
        """Draw these value-histogram counts (bins spanning the volume's value range)."""
        self._counts = None if counts is None else np.asarray(counts)
        self.update()

    def set_probe(self, value: float | None) -> None:
        """Mark the render view's probed value with a vertical line (None: no mark)."""
        self._probe = value
        self.update()

    def set_log_scale(self, log_scale: bool) -> None:
        """Draw the histogram on a log (True) or linear scale."""
        self._log_scale = bool(log_scale)
        self.update()

    def value_range(self) -> tuple[float, float]:
        """The values the horizontal axis spans: the volume's range and every control point."""
        return value_range_with(*self._volume_range, [p.value for p in self._function.points])

    def _on_volume(self, _volume: Volume) -> None:
        self._counts = None
        self.select(-1)
        self.update()

    def captions(self) -> tuple[str, str]:
        """The captions of the value axis and the opacity axis."""
        return value_caption(self._value_unit), "opacity"

    # -- geometry ---------------------------------------------------------------------------

    def axes(self) -> tuple[Axis, Axis]:
        """The value axis (x) and the opacity axis (y) in widget pixels."""
        rect = plot_area(self.width(), self.height())
        low, high = self.value_range()
        return Axis(low, high, rect.left(), rect.right()), Axis(0.0, 1.0, rect.bottom(), rect.top())

    def point_position(self, index: int) -> QPointF:
        """Widget position of control point ``index``."""
        x_axis, y_axis = self.axes()
        point = self._function.points[index]
        return QPointF(x_axis.to_px(point.value), y_axis.to_px(point.a))

    def point_at(self, position: QPointF) -> int:
        """Index of the control point under ``position`` (the nearest within reach), or −1."""
        best, best_distance = -1, HIT_RADIUS_PX
        for index in range(len(self._function.points)):
            delta = self.point_position(index) - position
            distance = float(np.hypot(delta.x(), delta.y()))
            if distance <= best_distance:
                best, best_distance = index, distance
        return best

    # -- editing ----------------------------------------------------------------------------

    def remove_selected(self) -> None:
        """Remove the selected point unless it is an end point."""
        index = self._selected
        if 0 < index < len(self._function.points) - 1:
            self._selected = -1
            self._commit(removed(self._function, index), None)
            self.selection_changed.emit(-1)

    def choose_colour(self, index: int) -> None:
        """Let the user pick the colour of point ``index``."""
        point = self._function.points[index]
        colour = ask_colour(self, (point.r, point.g, point.b), "Colour of the control point")
        if colour is not None:
            r, g, b = colour
            self._commit(with_point(self._function, index, r=r, g=g, b=b), None)

    def mousePressEvent(self, event: QMouseEvent) -> None:
        position = event.position()
        index = self.point_at(position)
        if event.button() == Qt.MouseButton.RightButton:
            if index >= 0:
                self.select(index)
                self.remove_selected()
            return
        if event.button() != Qt.MouseButton.LeftButton:
            return
        if index < 0:
            if not plot_area(self.width(), self.height()).adjusted(-3, -3, 3, 3).contains(position):
                return
            if len(self._function.points) >= MAX_CONTROL_POINTS:
                QToolTip.showText(
                    self.mapToGlobal(position.toPoint()),
                    f"At most {MAX_CONTROL_POINTS} points: remove one first",
                    self,
                )
                return
            x_axis, y_axis = self.axes()
            function, index = inserted(
                self._function, x_axis.to_value(position.x()), y_axis.to_value(position.y())
            )
            self._selected = index
            self._commit(function, DRAG_KEY)
            self.selection_changed.emit(index)
        else:
            self.select(index)
        self._drag = index

    def mouseMoveEvent(self, event: QMouseEvent) -> None:
        if self._drag is None:
            return
        x_axis, y_axis = self.axes()
        position = event.position()
        asked = x_axis.to_value(position.x())
        value = moved_value(self._function, self._drag, asked, True)
        limited = abs(x_axis.to_px(value) - x_axis.to_px(asked)) > LIMIT_SLACK_PX
        self._show_limit(limit_text(self._function, self._drag, asked) if limited else "", position)
        opacity = y_axis.to_value(position.y())
        function = with_point(self._function, self._drag, value=value, a=opacity)
        if function != self._function:
            self._commit(function, DRAG_KEY)

    def mouseReleaseEvent(self, event: QMouseEvent) -> None:
        self._show_limit("", event.position())
        super().mouseReleaseEvent(event)

    def _show_limit(self, text: str, position: QPointF) -> None:
        """Say why the dragged point stops (a forbidden cursor and a tooltip); "": it does not."""
        if text:
            self.setCursor(Qt.CursorShape.ForbiddenCursor)
            QToolTip.showText(self.mapToGlobal(position.toPoint()), text, self)
        elif self.testAttribute(Qt.WidgetAttribute.WA_SetCursor):
            self.unsetCursor()
            QToolTip.hideText()

    def mouseDoubleClickEvent(self, event: QMouseEvent) -> None:
        index = self.point_at(event.position())
        if index >= 0 and event.button() == Qt.MouseButton.LeftButton:
            self._end_drag()
            self.select(index)
            self.choose_colour(index)

    # -- painting ---------------------------------------------------------------------------

    def paintEvent(self, _event: QPaintEvent) -> None:
        painter = QPainter(self)
        painter.setRenderHint(QPainter.RenderHint.Antialiasing)
        rect = plot_area(self.width(), self.height())
        painter.fillRect(rect, QColor(34, 34, 38))
        self._paint_histogram(painter, rect)
        self._paint_curve(painter)
        self._paint_probe(painter, rect)
        self._paint_frame(painter, rect, *self.axes())
        painter.end()

    def _paint_probe(self, painter: QPainter, rect: QRectF) -> None:
        if self._probe is None:
            return
        x = self.axes()[0].to_px(self._probe)
        if rect.left() <= x <= rect.right():
            painter.setPen(QPen(PROBE_COLOUR, 1.5, Qt.PenStyle.DashLine))
            painter.drawLine(QPointF(x, rect.top()), QPointF(x, rect.bottom()))

    def _paint_histogram(self, painter: QPainter, rect: QRectF) -> None:
        if self._counts is None or self._counts.size == 0:
            return
        heights = histogram_heights(self._counts, self._log_scale)
        x_axis, _ = self.axes()
        low, high = self._volume_range
        if high <= low:
            low, high = low - 0.5, high + 0.5
        edges = np.linspace(low, high, heights.size + 1)
        outline = QPainterPath(QPointF(x_axis.to_px(edges[0]), rect.bottom()))
        for height, left, right in zip(heights, edges[:-1], edges[1:], strict=True):
            top = rect.bottom() - height * rect.height()
            outline.lineTo(x_axis.to_px(left), top)
            outline.lineTo(x_axis.to_px(right), top)
        outline.lineTo(x_axis.to_px(edges[-1]), rect.bottom())
        outline.closeSubpath()
        painter.fillPath(outline, QColor(95, 95, 112))

    def _paint_curve(self, painter: QPainter) -> None:
        positions = [self.point_position(i) for i in range(len(self._function.points))]
        path = QPainterPath(positions[0])
        for position in positions[1:]:
            path.lineTo(position)
        painter.setPen(QPen(QColor(240, 240, 240), 1.6))
        painter.drawPath(path)
        for index, (point, position) in enumerate(
            zip(self._function.points, positions, strict=True)
        ):
            selected = index == self._selected
            painter.setPen(
                QPen(
                    QColor(255, 200, 0) if selected else QColor(20, 20, 20),
                    2.5 if selected else 1.2,
                )
            )
            painter.setBrush(to_qcolor((point.r, point.g, point.b)))
            radius = 6.0 if selected else 4.5
            painter.drawEllipse(position, radius, radius)


# -- the editor ------------------------------------------------------------------------------


class TF1DEditor(TFEditor):
    """The canvas, its colour bar, fields for the selected point, presets and reset."""

    canvas: TF1DCanvas

    def __init__(self, document: Document, parent: QWidget | None = None) -> None:
        super().__init__(document, TF1DCanvas(document), parent)
        self.colour_bar = ColourBar(self)
        self.value_field = float_spin(-1e12, 1e12, 1.0, 3)
        self.opacity_field = float_spin(0.0, 1.0, 0.02, 3)
        self.colour_button = ColourButton("Colour of the control point")
        self.remove_button = QPushButton("Remove point")
        self.log_box = QCheckBox("Log histogram")
        self.log_box.setChecked(True)
        self.level_note = QLabel()
        self.level_note.hide()
        self.preset_box = PresetBox(document, "tf1d", {AUTOMATIC: self.automatic})
        self.save_preset_button = QPushButton("Save as preset…")
        self.reset_button = QPushButton("Reset")
        self.save_preset_button.setEnabled(False)  # until a volume is open
        self._layout()
        self.value_field.valueChanged.connect(lambda v: self._edit_selected(value=v))
        self.opacity_field.valueChanged.connect(lambda a: self._edit_selected(a=a))
        self.colour_button.colour_chosen.connect(self._colour_selected)
        self.remove_button.clicked.connect(self.canvas.remove_selected)
        self.log_box.toggled.connect(self.canvas.set_log_scale)
        self.save_preset_button.clicked.connect(self.save_as_preset)
        self.reset_button.clicked.connect(self.reset)
        document.volume_changed.connect(self._on_volume)
        if document.volume is not None:
            self._on_volume(document.volume)
        self._follow_document()

    def _layout(self) -> None:
        self.preset_box.setToolTip(
            "Replace the transfer function (and shading) by a preset; right-click to remove a "
            "saved one"
        )
        self.save_preset_button.setToolTip(
            "Save the transfer function and shading as a preset of your own"
        )
        self.reset_button.setToolTip("The grey ramp over the volume's value range")
        fields = QFormLayout()
        fields.addRow("Value", self.value_field)
        fields.addRow("Opacity", self.opacity_field)
        colour_row = QHBoxLayout()
        colour_row.addWidget(self.colour_button, 1)
        colour_row.addWidget(self.remove_button)
        fields.addRow("Colour", colour_row)
        self.preset_box.setPlaceholderText(PRESETS_PROMPT)
        self.preset_box.setSizeAdjustPolicy(
            QComboBox.SizeAdjustPolicy.AdjustToMinimumContentsLengthWithIcon
        )
        self.preset_box.setMinimumContentsLength(12)
        preset_row = QHBoxLayout()
        preset_row.addWidget(self.preset_box, 1)
        preset_row.addWidget(self.save_preset_button)
        fields.addRow("Preset", preset_row)
        tools = QHBoxLayout()
        tools.addWidget(self.log_box)
        tools.addWidget(self.level_note)
        tools.addStretch(1)
        tools.addWidget(self.reset_button)
        layout = QVBoxLayout(self)
        layout.addWidget(self.canvas, 1)
        layout.addWidget(self.colour_bar)
        layout.addLayout(fields)
        layout.addLayout(tools)

    def set_histogram(self, counts: np.ndarray | None) -> None:
        """Draw the volume's value histogram behind the curve."""
        self.canvas.set_histogram(counts)

    def reset(self) -> None:
        """Back to the grey ramp over the volume's value range."""
        volume = self._document.volume
        if volume is not None:
            self._update(TransferFunction1D.ramp(*volume.value_range))

    def save_as_preset(self) -> None:
        """Ask for a name and save the function and shading as a preset (errors in a box)."""
        volume = self._document.volume
        if volume is None:
            return
        name, accepted = QInputDialog.getText(self, "Save as preset", "Name of the preset:")
        if not accepted:
            return
        settings = self._document.settings
        units = PresetUnits.HOUNSFIELD if is_hounsfield(volume) else PresetUnits.VALUE
        try:
            preset = Preset(
                name=check_name(name.strip()),
                units=units,
                tf1d=settings.tf1d,
                shading=settings.shading,
                description=f"saved from {volume.name}",
            )
            if any(p.name == preset.name for p in saved_presets()) and (
                QMessageBox.question(self, "Save as preset", f"Replace the preset {preset.name!r}?")
                != QMessageBox.StandardButton.Yes
            ):
                return
            save_preset(preset)
        except (PresetError, OSError) as error:
            QMessageBox.critical(self, "Cannot save the preset", str(error))
            return
        self.preset_box.refresh()

    def automatic(self) -> None:
        """Tents on the materials the histogram shows."""
        volume = self._document.volume
        if volume is not None:
            self._update(auto_tf1d(volume))

    def _on_volume(self, volume: Volume) -> None:
        self.save_preset_button.setEnabled(True)
        self.level_note.setText(histogram_note(volume))
        self.level_note.setVisible(bool(self.level_note.text()))

    def _on_function(self, function: TransferFunction1D) -> None:
        self.colour_bar.set_function(function, self.canvas.value_range())
        self._show_selection(self.canvas.selected)

    def _show_selection(self, index: int) -> None:
        points = self._document.settings.tf1d.points
        has_point = 0 <= index < len(points)
        for widget in (self.value_field, self.opacity_field, self.colour_button):
            widget.setEnabled(has_point)
        self.remove_button.setEnabled(0 < index < len(points) - 1)
        if not has_point:
            self.value_field.lineEdit().clear()
            self.opacity_field.lineEdit().clear()
            self.colour_button.setStyleSheet("")
            return
        point = points[index]
        with QSignalBlocker(self.value_field), QSignalBlocker(self.opacity_field):
            self.value_field.setValue(point.value)
            self.opacity_field.setValue(point.a)
        self.colour_button.set_colour((point.r, point.g, point.b))

    def _edit_selected(self, **fields: float) -> None:
        selection = self._selection()
        if selection is None:
            return
        index, function = selection
        if "value" in fields:
            fields["value"] = moved_value(function, index, fields["value"], ends_fixed=False)
        self._update(with_point(function, index, **fields), FIELD_KEY)
        self._show_selection(index)

    def _colour_selected(self, colour: tuple[float, float, float]) -> None:
        selection = self._selection()
        if selection is not None:
            index, function = selection
            r, g, b = colour
            self._update(with_point(function, index, r=r, g=g, b=b))
