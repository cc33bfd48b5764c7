"""Shared drawing for the editors: the plot area's value mapping, axis ticks, the colour bar."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from PySide6.QtCore import QRectF, QSize, Qt
from PySide6.QtGui import QColor, QImage, QPainter, QPaintEvent
from PySide6.QtWidgets import QSizePolicy, QWidget

from volvis.analysis.presets import is_hounsfield
from volvis.model.preset import PresetUnits
from volvis.model.transfer import TransferFunction1D
from volvis.model.volume import Volume

#: Pixels between the widget's border and the plot area (left, top, right, bottom): on the left
#: the vertical axis's caption and tick labels, below the value axis's; on the top and right
#: room for the half of a handle that sits on the plot's edge.
MARGINS = (54.0, 8.0, 10.0, 36.0)
#: Length of an axis tick, pixels.
TICK_PX = 4.0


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

    def ticks(self, spacing_px: float) -> list[float]:
        """Round values along the axis, at least ``spacing_px`` apart."""
        length_px = abs(self.end_px - self.start_px)
        return nice_ticks(self.low, self.high, (self.high - self.low) * spacing_px / length_px)


def nice_ticks(low: float, high: float, min_step: float) -> list[float]:
    """The multiples within [low, high] of the smallest step ≥ ``min_step`` that is 1, 2 or 5
    times a power of ten."""
    if not (high > low and min_step > 0):
        return [low]
    magnitude = 10.0 ** math.floor(math.log10(min_step))
    step = next(m * magnitude for m in (1.0, 2.0, 5.0, 10.0) if m * magnitude >= min_step)
    first, last = math.ceil(low / step - 1e-9), math.floor(high / step + 1e-9)
    return [k * step + 0.0 for k in range(first, last + 1)]


def value_unit(volume: Volume) -> str:
    """The unit of the volume's values: "HU" for CT data, else "" (the data's own values)."""
    return PresetUnits.HOUNSFIELD.value if is_hounsfield(volume) else ""


def value_caption(unit: str) -> str:
    """The value axis's caption: ``"value (HU)"``, or ``"value"`` without a unit."""
    return f"value ({unit})" if unit else "value"


def spread(positions: list[float], gap: float, low: float, high: float) -> list[float]:
    """``positions`` (ascending) moved as little as needed to lie ``gap`` apart in [low, high]."""
    placed: list[float] = []
    for position in positions:
        placed.append(max(position, low, placed[-1] + gap if placed else low))
    ceiling = high
    for index in reversed(range(len(placed))):
        placed[index] = min(placed[index], ceiling)
        ceiling = placed[index] - gap
    return placed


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
    """The 1-D transfer function across its value range: its colour on the top half, its colour
    with its opacity over a checkerboard on the bottom half."""

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self._function = TransferFunction1D()
        self._range = (0.0, 1.0)
        self.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Fixed)
        self.setFixedHeight(24)
        self.setToolTip("Top: the colour; bottom: the colour with its opacity")

    def sizeHint(self) -> QSize:
        return QSize(300, 24)

    def set_function(self, function: TransferFunction1D, value_range: tuple[float, float]) -> None:
        """Show ``function`` over ``value_range``."""
        self._function = function
        self._range = value_range
        self.update()

    def strip(self, width: int) -> np.ndarray:
        """The bar's pixels: uint8 ``(2, width, 4)`` RGBA across the range, the colour opaque in
        row 0 and with its opacity in row 1."""
        values = np.linspace(self._range[0], self._range[1], max(width, 1))
        rgba = np.clip(self._function.evaluate(values), 0, 1)
        rows = np.stack([rgba, rgba])
        rows[0, :, 3] = 1.0
        return np.ascontiguousarray(np.rint(rows * 255).astype(np.uint8))

    def bar_rect(self) -> QRectF:
        """Where the bar is drawn: under the plot area of the editor's canvas."""
        left, _, right, _ = MARGINS
        return QRectF(left, 2.0, max(self.width() - left - right, 1.0), self.height() - 4.0)

    def paintEvent(self, _event: QPaintEvent) -> None:
        rect = self.bar_rect()
        strip = self.strip(int(rect.width()))
        image = QImage(
            strip.data, strip.shape[1], 2, strip.shape[1] * 4, QImage.Format.Format_RGBA8888
        )
        painter = QPainter(self)
        checkerboard(painter, rect.adjusted(0, rect.height() / 2, 0, 0))
        painter.drawImage(rect, image)
        painter.setPen(Qt.GlobalColor.darkGray)
        painter.drawRect(rect)
        painter.end()
