"""What the 1-D and 2-D transfer-function editors share: document binding and selection.

A canvas shows one settings section (``tf1d`` or ``tf2d``) of the document, keeps a selection
of one of its items (control points or triangle widgets) and writes each edit straight back to
the document; an editor puts fields for the selected item beside it.
"""

from __future__ import annotations

from typing import Any, ClassVar

from PySide6.QtCore import QPointF, QRectF, QSize, Qt, Signal
from PySide6.QtGui import QColor, QKeyEvent, QMouseEvent, QPainter
from PySide6.QtWidgets import QSizePolicy, QWidget

from volvis.document import Document
from volvis.gui.plot import TICK_PX, Axis, format_value, value_unit
from volvis.model.volume import Volume

#: Pixels within which a click hits a control point or handle.
HIT_RADIUS_PX = 7.0
#: Colour of the mark of the render view's probed sample on the histograms.
PROBE_COLOUR = QColor(255, 190, 40)
#: Least distance between two ticks of the value axis and of the vertical axis, pixels.
X_TICK_SPACING_PX = 64.0
Y_TICK_SPACING_PX = 90.0


class TFCanvas(QWidget):
    """A plot of one transfer function whose items can be selected, dragged and removed.

    Subclasses set :attr:`SECTION`, :attr:`ITEMS`, :attr:`MINIMUM_SIZE` and :attr:`SIZE_HINT`,
    give :meth:`remove_selected`, :meth:`_on_volume` and :meth:`captions`, and call
    :meth:`_follow_document` at the end of their ``__init__``.
    """

    selection_changed = Signal(int)
    """The selected item's index (−1: none)."""

    #: The settings section shown: ``"tf1d"`` or ``"tf2d"``.
    SECTION: ClassVar[str]
    #: The function's field holding its selectable items: ``"points"`` or ``"widgets"``.
    ITEMS: ClassVar[str]
    #: Whether an item is selected whenever there is one (else the selection may be empty).
    ALWAYS_SELECTED: ClassVar[bool] = False
    MINIMUM_SIZE: ClassVar[QSize]
    SIZE_HINT: ClassVar[QSize]

    def __init__(self, document: Document, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self._document = document
        self._function: Any = getattr(document.settings, self.SECTION)
        self._volume_range = (0.0, 255.0)
        self._value_unit = ""
        self._selected = 0 if self.ALWAYS_SELECTED and self.items() else -1
        self._drag: object | None = None
        self.setMinimumSize(self.MINIMUM_SIZE)
        self.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Expanding)
        self.setFocusPolicy(Qt.FocusPolicy.ClickFocus)

    def _follow_document(self) -> None:
        """Follow the document's function and volume (the subclass's state is set up)."""
        getattr(self._document, f"{self.SECTION}_changed").connect(self.set_function)
        self._document.volume_changed.connect(self._set_volume)
        if self._document.volume is not None:
            self._set_volume(self._document.volume)

    def sizeHint(self) -> QSize:
        return self.SIZE_HINT

    # -- state ------------------------------------------------------------------------------

    @property
    def function(self) -> Any:
        """The transfer function shown."""
        return self._function

    @property
    def selected(self) -> int:
        """Index of the selected item (−1: none)."""
        return self._selected

    def items(self) -> tuple:
        """The function's selectable items (control points or widgets)."""
        return getattr(self._function, self.ITEMS)

    def select(self, index: int) -> None:
        """Select item ``index`` (−1: none)."""
        index = index if 0 <= index < len(self.items()) else -1
        if index != self._selected:
            self._selected = index
            self.selection_changed.emit(index)
            self.update()

    def set_function(self, function: Any) -> None:
        """Show ``function`` (from the document); the selection is kept where possible."""
        self._function = function
        count = len(self.items())
        if self._selected >= count or (self.ALWAYS_SELECTED and self._selected < 0 and count):
            self.select(count - 1)
        self.update()

    def _set_volume(self, volume: Volume) -> None:
        self._volume_range = volume.value_range
        self._value_unit = value_unit(volume)
        self._on_volume(volume)

    def _on_volume(self, volume: Volume) -> None:
        raise NotImplementedError

    def captions(self) -> tuple[str, str]:
        """The captions of the value axis and of the vertical axis, with their units."""
        raise NotImplementedError

    # -- editing ----------------------------------------------------------------------------

    def _commit(self, function: Any, coalesce: str | None) -> None:
        """Show ``function`` and write it to the document (``coalesce``: the undo-step key)."""
        self._function = function
        self._document.update(**{self.SECTION: function}, coalesce=coalesce)
        self.update()

    def remove_selected(self) -> None:
        """Remove the selected item where it may be removed."""
        raise NotImplementedError

    def _end_drag(self) -> None:
        """End a drag under way: its edits become one undo step."""
        if self._drag is not None:
            self._drag = None
            self._document.end_gesture()

    def mouseReleaseEvent(self, _event: QMouseEvent) -> None:
        self._end_drag()

    def keyPressEvent(self, event: QKeyEvent) -> None:
        if event.key() in (Qt.Key.Key_Delete, Qt.Key.Key_Backspace):
            self.remove_selected()
        else:
            super().keyPressEvent(event)

    # -- painting ---------------------------------------------------------------------------

    def _paint_frame(self, painter: QPainter, rect: QRectF, x_axis: Axis, y_axis: Axis) -> None:
        """The plot area's outline and both axes: ticks, their values and the captions."""
        painter.setPen(QColor(150, 150, 150))
        painter.setBrush(Qt.BrushStyle.NoBrush)
        painter.drawRect(rect)
        line = float(painter.fontMetrics().height())
        x_caption, y_caption = self.captions()
        for value in x_axis.ticks(X_TICK_SPACING_PX):
            x = x_axis.to_px(value)
            painter.drawLine(QPointF(x, rect.bottom()), QPointF(x, rect.bottom() + TICK_PX))
            text = format_value(value)
            width = float(painter.fontMetrics().horizontalAdvance(text)) + 2.0
            left = min(max(x - width / 2, 0.0), self.width() - width)
            label = QRectF(left, rect.bottom() + TICK_PX, width, line)
            painter.drawText(label, Qt.AlignmentFlag.AlignCenter, text)
        below = QRectF(rect.left(), rect.bottom() + TICK_PX + line, rect.width(), line)
        painter.drawText(below, Qt.AlignmentFlag.AlignCenter, x_caption)
        for value in y_axis.ticks(Y_TICK_SPACING_PX):
            y = y_axis.to_px(value)
            painter.drawLine(QPointF(rect.left() - TICK_PX, y), QPointF(rect.left(), y))
            top = min(max(y - line / 2, 0.0), self.height() - line)
            label = QRectF(line, top, rect.left() - line - TICK_PX - 2.0, line)
            painter.drawText(
                label,
                Qt.AlignmentFlag.AlignRight | Qt.AlignmentFlag.AlignVCenter,
                format_value(value),
            )
        painter.save()
        painter.translate(0.0, rect.center().y())
        painter.rotate(-90.0)
        beside = QRectF(-rect.height() / 2, 0.0, rect.height(), line)
        painter.drawText(beside, Qt.AlignmentFlag.AlignCenter, y_caption)
        painter.restore()


class TFEditor(QWidget):
    """A canvas with fields for its selected item; subclasses lay them out.

    Parameters
    ----------
    document
        The document edited.
    canvas
        The canvas (made by the subclass), whose section the fields edit.
    """

    def __init__(self, document: Document, canvas: TFCanvas, parent: QWidget | None = None):
        super().__init__(parent)
        self._document = document
        self.canvas = canvas
        canvas.setParent(self)

    def _follow_document(self) -> None:
        """Show the selection and follow the document's function (the widgets are made)."""
        section = self.canvas.SECTION
        self.canvas.selection_changed.connect(self._show_selection)
        getattr(self._document, f"{section}_changed").connect(self._on_function)
        self._on_function(getattr(self._document.settings, section))

    def _current(self) -> Any:
        """The document's function of the canvas's section."""
        return getattr(self._document.settings, self.canvas.SECTION)

    def _selection(self) -> tuple[int, Any] | None:
        """The selected item's index and the document's function, or None without a selection."""
        index = self.canvas.selected
        function = self._current()
        count = len(getattr(function, self.canvas.ITEMS))
        return (index, function) if 0 <= index < count else None

    def _update(self, function: Any, coalesce: str | None = None) -> None:
        """Write ``function`` to the document (``coalesce``: the undo-step key)."""
        self._document.update(**{self.canvas.SECTION: function}, coalesce=coalesce)

    def _on_function(self, function: Any) -> None:
        raise NotImplementedError

    def _show_selection(self, index: int) -> None:
        raise NotImplementedError
