"""Transfer functions baked for the kernels: a 1-D RGBA lookup table and a 2-D widget table.

About this technique: the piecewise-linear 1-D transfer function is sampled into a table with one
entry per integer value for integer data (so nothing is lost) and 4096 entries for float data,
each holding the step-corrected opacity ``a' = 1 − (1 − a)^step_voxels`` and the colour
premultiplied by it; kernels interpolate linearly between entries. Levoy's triangle widgets are
passed as rows of numbers and evaluated exactly per sample.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from volvis.model.transfer import TransferFunction1D, TransferFunction2D, opacity_for_step
from volvis.model.volume import Volume

#: Entries of the table for float data, and the most for integer data.
FLOAT_TABLE_SIZE = 4096
MAX_TABLE_SIZE = 65536

#: Columns of a widget row (``widget_rows``), as the kernels index them: the apex value fv, the
#: reach per unit of |∇f| above g_base (radius / (g_max − g_base)), the opacity αv, the colour,
#: g_base (the apex's gradient magnitude) and the accepted range [g_min, g_max].
W_INTENSITY, W_REACH, W_OPACITY, W_RED, W_GREEN, W_BLUE, W_G_BASE, W_G_MIN, W_G_MAX = range(9)
WIDGET_COLUMNS = 9


@dataclass(frozen=True)
class Table1D:
    """Baked 1-D transfer function: ``rgba[i]`` at value ``low + i / scale``, premultiplied."""

    rgba: np.ndarray
    low: float
    scale: float

    def index_of(self, values: np.ndarray) -> np.ndarray:
        """Fractional table index of ``values`` (clipped into the table)."""
        return np.clip(
            (np.asarray(values, dtype=np.float64) - self.low) * self.scale, 0, len(self.rgba) - 1
        )


def table_size(volume: Volume) -> int:
    """Entries needed so that every integer value of the volume has its own entry."""
    low, high = volume.value_range
    if np.issubdtype(volume.data.dtype, np.integer):
        return int(min(max(high - low + 1, 2), MAX_TABLE_SIZE))
    return FLOAT_TABLE_SIZE


def bake_1d(tf: TransferFunction1D, volume: Volume, step_voxels: float) -> Table1D:
    """Bake ``tf`` over the volume's value range for samples ``step_voxels`` apart."""
    low, high = volume.value_range
    size = table_size(volume)
    span = high - low if high > low else 1.0
    values = low + np.arange(size) * (span / (size - 1))
    rgba = tf.evaluate(values)
    alpha = opacity_for_step(rgba[:, 3], step_voxels)
    baked = np.empty((size, 4), dtype=np.float64)
    baked[:, :3] = rgba[:, :3] * alpha[:, None]
    baked[:, 3] = alpha
    return Table1D(rgba=baked, low=low, scale=(size - 1) / span)


def widget_rows(tf: TransferFunction2D) -> np.ndarray:
    """The widgets of ``tf`` as a float64 ``(n, WIDGET_COLUMNS)`` array (columns ``W_*``)."""
    rows = np.zeros((len(tf.widgets), WIDGET_COLUMNS))
    for row, w in zip(rows, tf.widgets, strict=True):
        row[W_INTENSITY] = w.intensity
        row[W_REACH] = w.radius / (w.g_max - w.g_base)
        row[W_OPACITY] = w.opacity
        row[[W_RED, W_GREEN, W_BLUE]] = w.color
        row[W_G_BASE] = w.g_base
        row[W_G_MIN] = w.g_min
        row[W_G_MAX] = w.g_max
    return rows
