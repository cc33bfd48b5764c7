"""Settings → the arrays and scalars each kernel takes (the only place that reads the model)."""

from __future__ import annotations

import numpy as np

from volvis.model.settings import RenderSettings
from volvis.model.volume import Volume
from volvis.render.blocks import BLOCK_SHIFT, block_ranges, empty_blocks_1d, empty_blocks_2d
from volvis.render.derived import derived
from volvis.render.kernels.common import shade_vector
from volvis.render.kernels.projection import MAXIMUM, MEAN, MINIMUM
from volvis.render.lut import bake_1d, widget_rows

#: Stand-in gradient for kernels that do not read it this frame.
_NO_GRADIENT = np.zeros((1, 1, 1, 4), dtype=np.float32)
_NO_GRADIENT.flags.writeable = False  # the same Numba type as a volume's read-only gradient


def step_world(volume: Volume, settings: RenderSettings) -> float:
    """Distance between samples in world units: step_voxels × the smallest spacing."""
    return settings.sampling.step_voxels * min(volume.spacing)


def value_blocks(volume: Volume) -> tuple[np.ndarray, np.ndarray]:
    """Per-block (min, max) of the voxel values, cached per volume."""
    return derived(volume, "value_blocks", lambda: block_ranges(volume.data))


def magnitude_blocks(volume: Volume) -> tuple[np.ndarray, np.ndarray]:
    """Per-block (min, max) of the gradient magnitude, cached per volume."""
    return derived(
        volume,
        "magnitude_blocks",
        lambda: block_ranges(np.ascontiguousarray(volume.gradient()[..., 3])),
    )


def _window(volume: Volume, settings: RenderSettings) -> tuple[float, float]:
    low, high = settings.window.resolve(volume.value_range)
    return low, 1.0 / (high - low)


def _background(settings: RenderSettings) -> np.ndarray:
    return np.asarray(settings.image.background, dtype=np.float64)


def _projection(operator: int):
    def arguments(volume: Volume, settings: RenderSettings) -> tuple:
        low, high = value_blocks(volume)
        return (
            step_world(volume, settings), operator, *_window(volume, settings),
            _background(settings), low, high, BLOCK_SHIFT,
        )  # fmt: skip

    return arguments


mip_arguments = _projection(MAXIMUM)
minip_arguments = _projection(MINIMUM)
average_arguments = _projection(MEAN)


def slicer_arguments(volume: Volume, settings: RenderSettings) -> tuple:
    """Arguments of the slicer kernel."""
    table = bake_1d(settings.tf1d, volume, 1.0)
    return (
        settings.slicer.offset, settings.slicer.use_tf, table.rgba, table.low, table.scale,
        *_window(volume, settings), _background(settings),
    )  # fmt: skip


def _composite(use_2d: bool):
    def arguments(volume: Volume, settings: RenderSettings) -> tuple:
        step_voxels = settings.sampling.step_voxels
        table = bake_1d(settings.tf1d, volume, step_voxels)
        widgets = widget_rows(settings.tf2d)
        low, high = value_blocks(volume)
        if use_2d:
            empty = empty_blocks_2d(low, high, *magnitude_blocks(volume), widgets)
        else:
            empty = empty_blocks_1d(low, high, table)
        needs_gradient = use_2d or settings.shading.enabled
        termination = settings.sampling.early_termination
        return (
            volume.gradient() if needs_gradient else _NO_GRADIENT,
            step_world(volume, settings), step_voxels, use_2d, table.rgba, table.low, table.scale,
            widgets, settings.shading.enabled, shade_vector(settings.shading, volume.value_range),
            termination if termination < 1.0 else np.inf, _background(settings), empty, BLOCK_SHIFT,
        )  # fmt: skip

    return arguments


composite_arguments = _composite(use_2d=False)
tf2d_arguments = _composite(use_2d=True)


def isosurface_arguments(volume: Volume, settings: RenderSettings) -> tuple:
    """Arguments of the isosurface kernel."""
    _low, high = value_blocks(volume)
    return (
        volume.gradient(), step_world(volume, settings), settings.isosurface.value,
        np.asarray(settings.isosurface.color, dtype=np.float64),
        shade_vector(settings.shading, volume.value_range), _background(settings),
        high, BLOCK_SHIFT,
    )  # fmt: skip
