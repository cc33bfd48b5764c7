"""Small widgets and the binding of form fields to settings sections."""

from __future__ import annotations

from collections.abc import Callable
from enum import Enum
from typing import Any, TypeVar

from pydantic import ValidationError
from PySide6.QtCore import QEvent, QObject, QSignalBlocker, Qt, QTimer, Signal
from PySide6.QtGui import QColor
from PySide6.QtWidgets import (
    QAbstractSlider,
    QAbstractSpinBox,
    QColorDialog,
    QComboBox,
    QDoubleSpinBox,
    QPushButton,
    QScrollBar,
    QSpinBox,
    QWidget,
)

from volvis.document import Document

Colour = tuple[float, float, float]
SpinBox = TypeVar("SpinBox", QDoubleSpinBox, QSpinBox)
#: The controls a wheel turn would change: they take it only once clicked (focused). Scroll
#: bars are not among them: the wheel is how a panel scrolls.
WHEEL_CONTROLS = (QAbstractSpinBox, QComboBox, QAbstractSlider)
#: The settings sections as the user reads them: Edit ▸ Undo ("Undo Camera"), the panels' groups.
SECTION_NAMES = {
    "mode": "Mode",
    "camera": "Camera",
    "image": "Image",
    "sampling": "Sampling",
    "window": "Grey window",
    "tf1d": "Transfer function",
    "tf2d": "2-D transfer function",
    "shading": "Shading",
    "slicer": "Slicer",
    "isosurface": "Isosurface",
    "clip": "Clipping",
}


def to_qcolor(colour: Colour, alpha: float = 1.0) -> QColor:
    """A QColor of an RGB tuple in [0, 1]."""
    return QColor.fromRgbF(
        *(min(max(float(c), 0.0), 1.0) for c in colour), min(max(alpha, 0.0), 1.0)
    )


def from_qcolor(colour: QColor) -> Colour:
    """The RGB tuple in [0, 1] of a QColor."""
    return (colour.redF(), colour.greenF(), colour.blueF())


def ask_colour(parent: QWidget | None, colour: Colour, title: str) -> Colour | None:
    """Let the user pick a colour (QColorDialog); None when cancelled."""
    chosen = QColorDialog.getColor(to_qcolor(colour), parent, title)
    return from_qcolor(chosen) if chosen.isValid() else None


class ColourButton(QPushButton):
    """A button that shows a colour and opens the colour dialog when clicked."""

    colour_chosen = Signal(object)
    """The user picked a colour: an RGB tuple in [0, 1]."""

    def __init__(self, title: str = "Choose a colour", parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self._title = title
        self._colour: Colour = (1.0, 1.0, 1.0)
        self.setMinimumWidth(48)
        self.clicked.connect(self._choose)
        self.set_colour(self._colour)

    @property
    def colour(self) -> Colour:
        """The colour shown."""
        return self._colour

    def set_colour(self, colour: Colour) -> None:
        """Show ``colour`` (does not emit ``colour_chosen``)."""
        self._colour = tuple(float(c) for c in colour)  # type: ignore[assignment]
        self.setStyleSheet(f"background-color: {to_qcolor(colour).name()}; min-height: 18px;")
        self.setToolTip("RGB " + ", ".join(f"{c:.3f}" for c in self._colour))

    def _choose(self) -> None:
        chosen = ask_colour(self, self._colour, self._title)
        if chosen is not None:
            self.set_colour(chosen)
            self.colour_chosen.emit(chosen)


def is_wheel_control(widget: QWidget) -> bool:
    """Whether a wheel turn over ``widget`` would change a value (a scroll bar's does not)."""
    return isinstance(widget, WHEEL_CONTROLS) and not isinstance(widget, QScrollBar)


class _WheelGuard(QObject):
    """Watches every widget under its root: passes a wheel event over an unfocused control on
    to the control's parents, and guards the widgets added later too."""

    _EVENTS = (QEvent.Type.ChildAdded, QEvent.Type.ChildPolished)

    def __init__(self, root: QWidget) -> None:
        super().__init__(root)
        self._root = root
        self._rescan = QTimer(self)
        self._rescan.setSingleShot(True)
        self._rescan.setInterval(0)
        self._rescan.timeout.connect(self.guard_all)
        self.guard_all()

    def guard_all(self) -> None:
        """Watch the root and every widget under it; controls take focus only from a click."""
        for widget in (self._root, *self._root.findChildren(QWidget)):
            widget.installEventFilter(self)  # installing twice keeps one filter
            if is_wheel_control(widget):
                widget.setFocusPolicy(Qt.FocusPolicy.StrongFocus)

    def eventFilter(self, watched: QObject, event: QEvent) -> bool:
        kind = event.type()
        if kind in self._EVENTS:
            self._rescan.start()  # the child is whole only once its constructor is done
        elif kind == QEvent.Type.Wheel and is_wheel_control(watched) and not watched.hasFocus():
            event.ignore()
            return True
        return False


def guard_wheels(root: QWidget) -> None:
    """Make every spin box, combo box and slider under ``root``, now or added later, ignore the
    wheel until clicked.

    Such a control then takes focus only from a click or Tab, and a wheel turn over it while
    it has no focus scrolls the panel around it instead of changing its value.
    """
    _WheelGuard(root)


def float_spin(
    minimum: float,
    maximum: float,
    step: float,
    decimals: int = 3,
    suffix: str = "",
    parent: QWidget | None = None,
) -> QDoubleSpinBox:
    """A double spin box with the given range, step and decimals, tracking keyboard input."""
    spin = _set_up(QDoubleSpinBox(parent), minimum, maximum, step, suffix)
    spin.setDecimals(decimals)
    return spin


def int_spin(
    minimum: int, maximum: int, step: int = 1, suffix: str = "", parent: QWidget | None = None
) -> QSpinBox:
    """An integer spin box with the given range and step, tracking keyboard input."""
    return _set_up(QSpinBox(parent), minimum, maximum, step, suffix)


def _set_up(spin: SpinBox, minimum: float, maximum: float, step: float, suffix: str) -> SpinBox:
    """``spin`` with its range, step and suffix set; it reports values only when editing ends."""
    spin.setRange(minimum, maximum)
    spin.setSingleStep(step)
    spin.setKeyboardTracking(False)
    spin.setSuffix(suffix)
    return spin


def section_with(section_value: Any, **fields: Any) -> Any:
    """A validated copy of a settings section (or part of one) with ``fields`` replaced.

    Raises
    ------
    pydantic.ValidationError
        A value is not valid for its field.
    """
    return type(section_value).model_validate({**dict(section_value), **fields})


class FieldBinding:
    """Two-way binding of one widget to one field of a settings section.

    A user edit writes a validated copy of the section to the document (continuous edits are
    coalesced into one undo step per field); a document change sets the widget with its
    signals blocked, so the two never feed back into each other. An edit the section rejects
    (e.g. a window low above its high) puts the widget back.

    Parameters
    ----------
    document
        The document to edit.
    section
        Name of the settings section (``"shading"``); for a plain field like ``"mode"`` leave
        ``field`` None.
    field
        Name of the field inside the section.
    widget
        The widget.
    read, write
        ``read()`` gives the widget's value, ``write(value)`` shows a value in it.
    changed
        The widget's signal that the user changed it.
    continuous
        Whether an edit is part of a gesture (interactive frames, coalesced undo).
    """

    def __init__(
        self,
        document: Document,
        section: str,
        field: str | None,
        widget: QWidget,
        read: Callable[[], Any],
        write: Callable[[Any], None],
        changed: Any,
        continuous: bool = False,
    ) -> None:
        self._document = document
        self._section = section
        self._field = field
        self._widget = widget
        self._read = read
        self._write = write
        self._continuous = continuous
        changed.connect(self._on_widget)
        document.section_signal(section).connect(self._on_section)
        self._on_section(getattr(document.settings, section))

    def _value_of(self, section_value: Any) -> Any:
        return section_value if self._field is None else getattr(section_value, self._field)

    def _on_section(self, section_value: Any) -> None:
        with QSignalBlocker(self._widget):
            self._write(self._value_of(section_value))

    def _on_widget(self, *_args: Any) -> None:
        value = self._read()
        current = getattr(self._document.settings, self._section)
        try:
            field = self._field
            new = value if field is None else section_with(current, **{field: value})
            key = f"{self._section}.{self._field}" if self._continuous else None
            self._document.update(coalesce=key, **{self._section: new})
        except ValidationError:
            self._on_section(getattr(self._document.settings, self._section))


def bind_spin(
    document: Document, section: str, field: str, spin: QDoubleSpinBox | QSpinBox
) -> FieldBinding:
    """Bind a spin box (a continuous edit)."""
    return FieldBinding(
        document, section, field, spin, spin.value, spin.setValue, spin.valueChanged, True
    )


def bind_check(document: Document, section: str, field: str, box: Any) -> FieldBinding:
    """Bind a check box (a discrete edit)."""
    return FieldBinding(document, section, field, box, box.isChecked, box.setChecked, box.toggled)


def bind_colour(document: Document, section: str, field: str, button: ColourButton) -> FieldBinding:
    """Bind a colour button (a discrete edit)."""
    return FieldBinding(
        document,
        section,
        field,
        button,
        lambda: button.colour,
        button.set_colour,
        button.colour_chosen,
    )


def bind_combo(document: Document, section: str, field: str | None, combo: Any) -> FieldBinding:
    """Bind a combo box whose items carry the field's values as their data (a discrete edit)."""

    def write(value: Any) -> None:
        data = value.value if isinstance(value, Enum) else value
        combo.setCurrentIndex(max(combo.findData(data), 0))

    return FieldBinding(
        document, section, field, combo, combo.currentData, write, combo.currentIndexChanged
    )
