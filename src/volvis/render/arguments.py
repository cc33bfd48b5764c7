"""Settings → the tuple of arrays and scalars each march function takes (the only place that
reads the model for the kernels)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from volvis.model.settings import RenderSettings
from volvis.model.volume import Volume
from volvis.render.blocks import (
    BLOCK_SHIFT,
    PROJECTION_LEVELS,
    block_ranges,
    empty_blocks_1d,
    empty_blocks_2d,
    leap_distances,
    projection_leaps,
)
from volvis.render.derived import derived, kernel_data, kernel_gradient
from volvis.render.kernels.common import shade_vector
from volvis.render.lut import bake_1d, widget_rows

#: Stand-in (flat) gradient for frames that do not read it; read-only like a volume's, so the
#: kernels' compiled type is the same either way. Kernels read gradients flat (C order).
_NO_GRADIENT = np.zeros(2 * 2 * 2 * 4, dtype=np.float32)
_NO_GRADIENT.flags.writeable = False


def step_world(volume: Volume, settings: RenderSettings) -> float:
    """Distance between samples in world units: step_voxels × the smallest spacing."""
    return settings.sampling.step_voxels * min(volume.spacing)


def value_blocks(volume: Volume) -> tuple[np.ndarray, np.ndarray]:
    """Per-block (min, max) of the voxel values, cached per volume."""
    return derived(volume, "value_blocks", lambda: block_ranges(kernel_data(volume)))


def magnitude_blocks(volume: Volume) -> tuple[np.ndarray, np.ndarray]:
    """Per-block (min, max) of the gradient magnitude, cached per volume."""
    return derived(
        volume,
        "magnitude_blocks",
        lambda: block_ranges(np.ascontiguousarray(kernel_gradient(volume)[..., 3])),
    )


def _window(volume: Volume, settings: RenderSettings) -> tuple[float, float]:
    low, high = settings.window.resolve(volume.value_range)
    return low, 1.0 / (high - low)


def _background(settings: RenderSettings) -> np.ndarray:
    return np.asarray(settings.image.background, dtype=np.float64)


def _shade(volume: Volume, settings: RenderSettings) -> np.ndarray:
    return shade_vector(settings.shading, volume.value_range, volume.spacing)


#: A MIP ray guesses its maximum as the previous ray's less this fraction of the value range.
GUESS_MARGIN = 0.02


def _projection_arguments(volume: Volume, settings: RenderSettings, sign: float) -> tuple:
    """MIP (sign 1) or MinIP (sign −1, on negated values): step, window, background, the
    blocks' bound on ``sign · value``, its leap maps, their thresholds, block shift, margin
    of the guess (value units)."""
    low, high = value_blocks(volume)
    bounds = high if sign > 0 else -low
    vmin, vmax = sorted(sign * np.asarray(volume.value_range))
    leaps = derived(
        volume, f"projection_leaps{sign:+.0f}", lambda: projection_leaps(bounds, vmin, vmax)
    )
    level_scale = PROJECTION_LEVELS / (vmax - vmin) if vmax > vmin else 0.0
    return (
        step_world(volume, settings), *_window(volume, settings), _background(settings),
        bounds, leaps, vmin, level_scale, BLOCK_SHIFT, GUESS_MARGIN * (vmax - vmin),
    )  # fmt: skip


def maximum_arguments(volume: Volume, settings: RenderSettings) -> tuple:
    """MIP: see ``_projection_arguments``."""
    return _projection_arguments(volume, settings, 1.0)


def minimum_arguments(volume: Volume, settings: RenderSettings) -> tuple:
    """MinIP: see ``_projection_arguments``."""
    return _projection_arguments(volume, settings, -1.0)


def mean_arguments(volume: Volume, settings: RenderSettings) -> tuple:
    """Average: step, window, background."""
    return (step_world(volume, settings), *_window(volume, settings), _background(settings))


def slice_arguments(volume: Volume, settings: RenderSettings) -> tuple:
    """Slicer: offset, TF table, window, background, plane geometry, smallest ray parameter."""
    table = bake_1d(settings.tf1d, volume, 1.0)
    _right, _up, view = settings.camera.basis()
    centre = (np.asarray(kernel_data(volume).shape[::-1], dtype=np.float64) - 1) / 2.0
    plane = np.concatenate([view, centre, np.asarray(volume.spacing, dtype=np.float64)])
    t_min = -np.inf if settings.camera.projection == "orthographic" else 0.0
    return (
        settings.slicer.offset, settings.slicer.use_tf, table.rgba, table.low, table.scale,
        *_window(volume, settings), _background(settings), plane, t_min,
    )  # fmt: skip


def _magnitude_reach(widgets: np.ndarray) -> tuple[float, float]:
    """Smallest g_min and largest g_max of the visible widgets: outside, every sample is clear."""
    visible = widgets[widgets[:, 2] > 0]
    if len(visible) == 0:
        return np.inf, -np.inf
    return float(visible[:, 7].min()), float(visible[:, 8].max())


def _latest(volume: Volume, name: str, key: object, compute: Callable[[], Any]) -> Any:
    """``compute()`` for ``volume``, remembered for the latest ``key`` only (frames that change
    only the camera, as while dragging, reuse it)."""
    slot = derived(volume, name, dict)
    entry = slot.get("entry")
    if entry is None or entry[0] != key:
        entry = (key, compute())
        slot["entry"] = entry
    return entry[1]


def _classification(volume: Volume, settings: RenderSettings, use_2d: bool) -> tuple:
    """Baked 1-D table, widget rows, their gradient-magnitude reach and the leap map of the
    blocks the transfer function makes transparent."""
    step_voxels = settings.sampling.step_voxels
    table = bake_1d(settings.tf1d, volume, step_voxels)
    widgets = widget_rows(settings.tf2d)
    low, high = value_blocks(volume)
    if use_2d:
        empty = empty_blocks_2d(low, high, *magnitude_blocks(volume), widgets)
    else:
        empty = empty_blocks_1d(low, high, table)
    return table, widgets, _magnitude_reach(widgets), leap_distances(empty.astype(bool))


def _composite(use_2d: bool):
    def arguments(volume: Volume, settings: RenderSettings) -> tuple:
        step_voxels = settings.sampling.step_voxels
        key = (settings.tf1d, settings.tf2d, step_voxels)
        table, widgets, (g_low, g_high), leaps = _latest(
            volume,
            f"classification_{use_2d}",
            key,
            lambda: _classification(volume, settings, use_2d),
        )
        needs_gradient = use_2d or settings.shading.enabled
        termination = settings.sampling.early_termination
        return (
            kernel_gradient(volume).reshape(-1) if needs_gradient else _NO_GRADIENT,
            step_world(volume, settings), step_voxels, use_2d, table.rgba, table.low, table.scale,
            widgets, g_low, g_high, settings.shading.enabled, _shade(volume, settings),
            termination if termination < 1.0 else np.inf, _background(settings), leaps, BLOCK_SHIFT,
        )  # fmt: skip

    return arguments


composite_arguments = _composite(use_2d=False)
tf2d_arguments = _composite(use_2d=True)


def isosurface_arguments(volume: Volume, settings: RenderSettings) -> tuple:
    """Isosurface: gradient, step, iso value and colour, shading, background, leap map."""
    _low, high = value_blocks(volume)
    iso_value = settings.isosurface.value
    leaps = _latest(volume, "isosurface_leaps", iso_value, lambda: leap_distances(high < iso_value))
    colour = np.asarray(settings.isosurface.color, dtype=np.float64)
    return (
        kernel_gradient(volume).reshape(-1), step_world(volume, settings), iso_value, colour,
        _shade(volume, settings), _background(settings), leaps, BLOCK_SHIFT,
    )  # fmt: skip
