"""Transfer functions baked for the kernels: a 1-D RGBA lookup table and a 2-D widget table.

About this technique: the piecewise-linear 1-D transfer function is sampled into a table with one
entry per integer value for integer data (so nothing is lost) and 4096 entries for float data,
each holding the step-corrected opacity ``a' = 1 − (1 − a)^step_voxels`` and the colour
premultiplied by it; kernels interpolate linearly between entries. Levoy's triangle widgets are
passed as rows of numbers and evaluated exactly per sample.

Pre-integrated classification (Engel, Kraus and Ertl 2001) classifies the segment between two
samples instead of each sample, with the value taken to vary linearly along it. Its table holds,
on the same entries, the extinction per voxel ``τ = −ln(1 − a)`` and the colour weighted by it
``c·τ`` (both linear between entries, as the 1-D table's opacity and premultiplied colour are
for small steps), and their running integrals over the table index x, ``T(x) = ∫ τ`` and
``K(x) = ∫ c·τ`` (exact: quadratic within an entry's cell). A segment of ``d`` voxels from
value index x_f to x_b then has the opacity ``1 − exp(−d·(T(x_b) − T(x_f)) / (x_b − x_f))``
(exact for that model) and the τ-weighted mean colour ``(K(x_b) − K(x_f)) / (T(x_b) − T(x_f))``
(self-attenuation inside the segment neglected for the colour only). Within one cell the means
are τ and c·τ at the midpoint ``(x_f + x_b) / 2``, so a segment of one value is the 1-D table's
sample, and as the step shrinks the classification tends to the 1-D table's.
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
    """Baked 1-D transfer function: ``rgba[i]`` at value ``low + i / scale`` (premultiplied
    RGBA, or the pre-integration table's eight columns)."""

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


#: Largest extinction per voxel in the pre-integration table: an opacity of 1 becomes
#: ``1 − exp(−1000·d)``, opaque for any step the settings allow (``MIN_STEP_VOXELS`` = 1/64).
MAX_EXTINCTION = 1000.0


def bake_integrals(tf: TransferFunction1D, volume: Volume) -> Table1D:
    """The pre-integration table of ``tf``: columns ``T, K_r, K_g, K_b, τ, (c·τ)_r, (c·τ)_g,
    (c·τ)_b`` (see the module).

    It does not depend on the step, and it has the entries of ``bake_1d``'s table.
    """
    low, high = volume.value_range
    size = table_size(volume)
    span = high - low if high > low else 1.0
    rgba = tf.evaluate(low + np.arange(size) * (span / (size - 1)))
    with np.errstate(divide="ignore"):
        extinction = np.minimum(-np.log1p(-rgba[:, 3]), MAX_EXTINCTION)
    table = np.zeros((size, 8), dtype=np.float64)
    table[:, 4] = extinction
    table[:, 5:] = rgba[:, :3] * extinction[:, None]
    np.cumsum(0.5 * (table[1:, 4:] + table[:-1, 4:]), axis=0, out=table[1:, :4])
    return Table1D(rgba=table, low=low, scale=(size - 1) / span)


def segment_rgba(
    integrals: Table1D, front: np.ndarray, back: np.ndarray, step_voxels: float
) -> np.ndarray:
    """Premultiplied RGBA ``(..., 4)`` of segments ``step_voxels`` long whose value runs from
    ``front`` to ``back``, as the kernels classify them (``bake_integrals``' table; NumPy, with
    an exact ``exp``)."""
    table = integrals.rgba
    x_f, x_b = integrals.index_of(front), integrals.index_of(back)
    i_f, i_b = (np.minimum(x.astype(np.int64), len(table) - 2) for x in (x_f, x_b))
    w_f, w_b = (x_f - i_f)[..., None], (x_b - i_b)[..., None]
    slope = table[i_b + 1, 4:] - table[i_b, 4:]
    mean = table[i_b, 4:] + 0.5 * (w_f + w_b) * slope
    across = i_f != i_b
    if across.any():
        at_f = table[i_f, :4] + w_f * (
            table[i_f, 4:] + 0.5 * w_f * (table[i_f + 1, 4:] - table[i_f, 4:])
        )
        at_b = table[i_b, :4] + w_b * (table[i_b, 4:] + 0.5 * w_b * slope)
        with np.errstate(divide="ignore", invalid="ignore"):
            mean = np.where(across[..., None], (at_b - at_f) / (x_b - x_f)[..., None], mean)
    tau = mean[..., 0]
    alpha = np.where(tau > 0.0, -np.expm1(-step_voxels * np.maximum(tau, 0.0)), 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.where(tau > 0.0, alpha / tau, 0.0)
    return np.concatenate([mean[..., 1:] * scale[..., None], alpha[..., None]], axis=-1)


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
