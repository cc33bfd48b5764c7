"""Shared drawing for the editors: the plot area's value mapping and the colour bar."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from PySide6.QtCore import QRectF, QSize, Qt
from PySide6.QtGui import QColor, QImage, QPainter, QPaintEvent
from PySide6.QtWidgets import QSizePolicy, QWidget

from volvis.model.transfer import TransferFunction1D

#: Pixels between the widget's border and the plot area (left, top, right, bottom).
MARGINS = (10.0, 10.0, 10.0, 22.0)


def plot_area(width: float, height: float) -> QRectF:
    """The plot rectangle inside a widget of this size."""
    left, top, right, bottom = MARGINS
    return QRectF(left, top, max(width - left - right, 1.0), max(height - top - bottom, 1.0))


@dataclass(frozen=True)
class Axis:
    """A linear map between data values and pixels along one side of the plot."""

    low: float
    high: float
    start_px: float
    end_px: float

    def to_px(self, value: float) -> float:
        """Pixel position of ``value``."""
        span = self.high - self.low if self.high > self.low else 1.0
        return self.start_px + (value - self.low) / span * (self.end_px - self.start_px)

    def to_value(self, px: float, clamp: bool = True) -> float:
        """Data value at pixel ``px`` (clamped to the axis unless told otherwise)."""
        length = self.end_px - self.start_px if self.end_px != self.start_px else 1.0
        value = self.low + (px - self.start_px) / length * (self.high - self.low)
        if clamp:
            value = min(max(value, min(self.low, self.high)), max(self.low, self.high))
        return value


def value_range_with(low: float, high: float, values: list[float]) -> tuple[float, float]:
    """``(low, high)`` widened to hold ``values``, never empty."""
    low = min([low, *values])
    high = max([high, *values])
    return (low, high) if high > low else (low - 0.5, high + 0.5)


def format_value(value: float) -> str:
    """A short label for an axis end."""
    return f"{value:.4g}"


def checkerboard(painter: QPainter, rect: QRectF, cell_px: int = 6) -> None:
    """Paint a grey checkerboard, the usual backdrop of something semi-transparent."""
    painter.fillRect(rect, QColor(200, 200, 200))
    dark = QColor(150, 150, 150)
    y = rect.top()
    row = 0
    while y < rect.bottom():
        x = rect.left() + (cell_px if row % 2 else 0)
        while x < rect.right():
            painter.fillRect(QRectF(x, y, cell_px, cell_px).intersected(rect), dark)
            x += 2 * cell_px
        y += cell_px
        row += 1


class ColourBar(QWidget):
    """The 1-D transfer function's colour over its value range, laid over a checkerboard."""

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self._function = TransferFunction1D()
        self._range = (0.0, 1.0)
        self.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Fixed)
        self.setFixedHeight(20)

    def sizeHint(self) -> QSize:
        return QSize(300, 20)

    def set_function(self, function: TransferFunction1D, value_range: tuple[float, float]) -> None:
        """Show ``function`` over ``value_range``."""
        self._function = function
        self._range = value_range
        self.update()

    def strip(self, width: int) -> np.ndarray:
        """The bar's pixels: uint8 ``(1, width, 4)`` RGBA of the function across the range."""
        values = np.linspace(self._range[0], self._range[1], max(width, 1))
        rgba = self._function.evaluate(values)
        return np.ascontiguousarray(np.rint(np.clip(rgba, 0, 1) * 255).astype(np.uint8)[None])

    def paintEvent(self, _event: QPaintEvent) -> None:
        left, _, right, _ = MARGINS
        rect = QRectF(left, 2.0, max(self.width() - left - right, 1.0), self.height() - 4.0)
        strip = self.strip(int(rect.width()))
        image = QImage(
            strip.data, strip.shape[1], 1, strip.shape[1] * 4, QImage.Format.Format_RGBA8888
        )
        painter = QPainter(self)
        checkerboard(painter, rect)
        painter.drawImage(rect, image)
        painter.setPen(Qt.GlobalColor.darkGray)
        painter.drawRect(rect)
        painter.end()
