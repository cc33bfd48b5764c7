"""Settings → the named tuple of arrays and scalars each march function takes (the only place
that reads the model for the kernels).

Each builder is ``(volume, settings, gradient) -> params``; ``gradient`` is the flat gradient
volume when the registry entry says the frame reads it, else a small stand-in.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from volvis.model.settings import ClipPlane, RenderSettings
from volvis.model.volume import Volume
from volvis.render.blocks import (
    PROJECTION_LEVELS,
    PROJECTION_SHIFT,
    SURFACE_SHIFT,
    block_ranges,
    coarser,
    empty_blocks_1d,
    empty_blocks_2d,
    leap_distances,
    projection_leaps,
)
from volvis.render.derived import derived, kernel_data, kernel_magnitudes
from volvis.render.kernels.common import shade_of
from volvis.render.kernels.composite import CompositeParams
from volvis.render.kernels.isosurface import IsosurfaceParams
from volvis.render.kernels.projection import MeanParams, ProjectionParams
from volvis.render.kernels.slicer import PLANE, SliceParams
from volvis.render.lut import (
    W_G_MAX,
    W_G_MIN,
    W_OPACITY,
    Table1D,
    bake_1d,
    bake_integrals,
    widget_rows,
)
from volvis.render.rays import clip_rows, crop_corners, record


def step_world(volume: Volume, settings: RenderSettings) -> float:
    """Distance between samples in world units: step_voxels × the smallest spacing."""
    return settings.sampling.step_voxels * min(volume.spacing)


def opacity_steps(volume: Volume, settings: RenderSettings) -> float:
    """The step in the lengths the transfer functions' opacities are for (the exponent of the
    step correction): voxels of the volume, or of its pyramid's finest level where it is one
    level of a pyramid (every level then looks as thick)."""
    if volume.pyramid is None:
        return settings.sampling.step_voxels
    return step_world(volume, settings) / min(volume.pyramid.levels[0].spacing)


def jitter_world(volume: Volume, settings: RenderSettings) -> float:
    """World distance of a whole ray-start jitter: the step with ``sampling.jitter``, else 0."""
    return step_world(volume, settings) if settings.sampling.jitter else 0.0


def value_blocks(volume: Volume, shift: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-block (min, max) of the voxel values, blocks of ``2**shift`` cells, cached per
    volume."""
    return derived(volume, f"value_blocks{shift}", lambda: block_ranges(kernel_data(volume), shift))


def magnitude_blocks(volume: Volume, shift: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-block (min, max) of the gradient magnitude, cached per volume."""
    return derived(
        volume,
        f"magnitude_blocks{shift}",
        lambda: block_ranges(kernel_magnitudes(volume), shift),
    )


def _window(volume: Volume, settings: RenderSettings) -> tuple[float, float]:
    low, high = settings.window.resolve(volume.value_range)
    return low, 1.0 / (high - low)


def background_rgb(settings: RenderSettings) -> np.ndarray:
    """The background colour as the kernels read it: float64 (r, g, b)."""
    return np.asarray(settings.image.background, dtype=np.float64)


def _shade(volume: Volume, settings: RenderSettings) -> np.ndarray:
    return shade_of(settings.shading, volume.value_range, volume.spacing)


#: A MIP ray guesses its maximum as the previous ray's less this fraction of the value range.
GUESS_MARGIN = 0.02


def _projection_arguments(
    volume: Volume, settings: RenderSettings, sign: float
) -> ProjectionParams:
    """MIP (sign 1) or MinIP (sign −1, on negated values)."""
    low, high = value_blocks(volume, PROJECTION_SHIFT)
    bounds = high if sign > 0 else -low
    vmin, vmax = sorted(sign * np.asarray(volume.value_range))
    leaps = derived(
        volume, f"projection_leaps{sign:+.0f}", lambda: projection_leaps(bounds, vmin, vmax)
    )
    level_scale = PROJECTION_LEVELS / (vmax - vmin) if vmax > vmin else 0.0
    return ProjectionParams(
        step_world(volume, settings), *_window(volume, settings), bounds, leaps, vmin,
        level_scale, PROJECTION_SHIFT, GUESS_MARGIN * (vmax - vmin),
    )  # fmt: skip


def maximum_arguments(volume: Volume, settings: RenderSettings, _gradient) -> ProjectionParams:
    """MIP: see ``_projection_arguments``."""
    return _projection_arguments(volume, settings, 1.0)


def minimum_arguments(volume: Volume, settings: RenderSettings, _gradient) -> ProjectionParams:
    """MinIP: see ``_projection_arguments``."""
    return _projection_arguments(volume, settings, -1.0)


def mean_arguments(volume: Volume, settings: RenderSettings, _gradient) -> MeanParams:
    """Average."""
    return MeanParams(step_world(volume, settings), *_window(volume, settings))


def slice_arguments(volume: Volume, settings: RenderSettings, _gradient) -> SliceParams:
    """Slicer."""
    _right, _up, view = settings.camera.basis()
    return _plane_slice(volume, settings, view, settings.slicer.offset, settings.slicer.use_tf)


def cap_arguments(
    volume: Volume, settings: RenderSettings, plane: ClipPlane, use_tf: bool
) -> SliceParams:
    """The slicer's parameters for the slice through clipping plane ``plane`` (a cap)."""
    normal = np.asarray(plane.normal_xyz, dtype=np.float64)
    normal /= np.linalg.norm(normal)
    centre = _centre_index(kernel_data(volume).shape)
    point_world = np.subtract(plane.point_xyz, volume.origin) - centre * volume.spacing
    return _plane_slice(volume, settings, normal, float(normal @ point_world), use_tf)


def _centre_index(shape_zyx: tuple[int, ...]) -> np.ndarray:
    """Index-space (x, y, z) of the world origin: the middle of the grid, ``(n − 1) / 2``."""
    return (np.asarray(shape_zyx[::-1], dtype=np.float64) - 1) / 2.0


def _plane_slice(
    volume: Volume, settings: RenderSettings, normal: np.ndarray, offset: float, use_tf: bool
) -> SliceParams:
    """The slicer's parameters for the plane ``normal · x = offset`` (world coordinates, unit
    ``normal``), shown inside the crop box and on the kept side of the clipping planes."""
    table = bake_1d(settings.tf1d, volume, 1.0)
    shape_zyx = kernel_data(volume).shape
    t_min = -np.inf if settings.camera.projection == "orthographic" else 0.0
    lower, upper = crop_corners(settings.clip.box, shape_zyx)
    plane = record(
        PLANE,
        normal=normal,
        centre_index=_centre_index(shape_zyx),
        spacing=volume.spacing,
        box_lower=lower,
        box_upper=upper,
        planes=clip_rows(settings.clip.planes, volume),
        plane_count=len(settings.clip.planes),
    )
    return SliceParams(
        offset, use_tf, table.rgba, table.low, table.scale, *_window(volume, settings), plane,
        t_min,
    )  # fmt: skip


def _magnitude_reach(widgets: np.ndarray) -> tuple[float, float]:
    """Smallest g_min and largest g_max of the visible widgets: outside, every sample is clear."""
    visible = widgets[widgets[:, W_OPACITY] > 0]
    if len(visible) == 0:
        return np.inf, -np.inf
    return float(visible[:, W_G_MIN].min()), float(visible[:, W_G_MAX].max())


def _latest(volume: Volume, name: str, key: object, compute: Callable[[], Any]) -> Any:
    """``compute()`` for ``volume``, remembered for the latest ``key`` only (frames that change
    only the camera, as while dragging, reuse it)."""
    slot = derived(volume, name, dict)
    entry = slot.get("entry")
    if entry is None or entry[0] != key:
        entry = (key, compute())
        slot["entry"] = entry
    return entry[1]


def _surface_leaps(empty: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Leap maps of the skippable blocks and the start map of blocks twice their size (see
    ``composite_start_blocks``)."""
    leaps = leap_distances(empty)
    return leaps, coarser(leaps)


def _pre_integrates(settings: RenderSettings, use_2d: bool) -> bool:
    """Whether a compositing frame classifies segments (pre-integration: the 1-D TF only)."""
    return settings.sampling.pre_integrated and not use_2d


def _classification(volume: Volume, settings: RenderSettings, use_2d: bool) -> tuple:
    """Baked 1-D table, widget rows, their gradient-magnitude reach, and the leap and start maps
    of the blocks the transfer function makes transparent (the same with pre-integration: τ is
    zero exactly where the opacity is)."""
    table = bake_1d(settings.tf1d, volume, opacity_steps(volume, settings))
    widgets = widget_rows(settings.tf2d)
    low, high = value_blocks(volume, SURFACE_SHIFT)
    if use_2d:
        empty = empty_blocks_2d(low, high, *magnitude_blocks(volume, SURFACE_SHIFT), widgets)
    else:
        empty = empty_blocks_1d(low, high, table)
    return table, widgets, _magnitude_reach(widgets), *_surface_leaps(empty)


def _composite_classification(volume: Volume, settings: RenderSettings, use_2d: bool) -> tuple:
    key = (settings.tf1d, settings.tf2d, settings.sampling.step_voxels)
    return _latest(
        volume,
        f"classification_{use_2d}",
        key,
        lambda: _classification(volume, settings, use_2d),
    )


def _integrals(volume: Volume, settings: RenderSettings, use_2d: bool, table: Table1D) -> Table1D:
    """The pre-integration table of the frame's 1-D TF (it does not depend on the step), or
    ``table`` again where the frame does not pre-integrate."""
    if not _pre_integrates(settings, use_2d):
        return table
    tf = settings.tf1d
    return _latest(volume, "integrals", tf, lambda: bake_integrals(tf, volume))


def _composite(use_2d: bool):
    def arguments(volume: Volume, settings: RenderSettings, gradient) -> CompositeParams:
        step_voxels = opacity_steps(volume, settings)
        table, widgets, (g_low, g_high), leaps, _starts = _composite_classification(
            volume, settings, use_2d
        )
        integrals = _integrals(volume, settings, use_2d, table)
        termination = settings.sampling.early_termination
        return CompositeParams(
            gradient, step_world(volume, settings), step_voxels, use_2d, table.rgba, table.low,
            table.scale, _pre_integrates(settings, use_2d), integrals.rgba, widgets, g_low, g_high,
            settings.shading.enabled, _shade(volume, settings),
            termination if termination < 1.0 else np.inf, leaps, SURFACE_SHIFT,
        )  # fmt: skip

    return arguments


composite_arguments = _composite(use_2d=False)
tf2d_arguments = _composite(use_2d=True)

#: Block shift of the start maps: blocks twice the size of the leap maps' (fewer to project).
START_SHIFT = SURFACE_SHIFT + 1


def _composite_starts(use_2d: bool):
    def start_blocks(volume: Volume, settings: RenderSettings) -> np.ndarray:
        return _composite_classification(volume, settings, use_2d)[-1]

    return start_blocks


#: The start maps (``ray_starts``: 0 = a block to sample, blocks of ``2**START_SHIFT`` cells).
composite_start_blocks = _composite_starts(use_2d=False)
tf2d_start_blocks = _composite_starts(use_2d=True)


def isosurface_arguments(volume: Volume, settings: RenderSettings, gradient) -> IsosurfaceParams:
    """Isosurface."""
    iso_value = settings.isosurface.value
    leaps, _starts = _isosurface_leaps(volume, iso_value)
    colour = np.asarray(settings.isosurface.color, dtype=np.float64)
    return IsosurfaceParams(
        gradient, step_world(volume, settings), iso_value, colour, _shade(volume, settings),
        leaps, SURFACE_SHIFT,
    )  # fmt: skip


def _isosurface_leaps(volume: Volume, iso_value: float) -> tuple[np.ndarray, np.ndarray]:
    """Leap and start maps of the blocks whose largest value is below ``iso_value``."""
    _low, high = value_blocks(volume, SURFACE_SHIFT)
    return _latest(volume, "isosurface_leaps", iso_value, lambda: _surface_leaps(high < iso_value))


def isosurface_start_blocks(volume: Volume, settings: RenderSettings) -> np.ndarray:
    """Isosurface: the start map (see ``composite_start_blocks``)."""
    return _isosurface_leaps(volume, settings.isosurface.value)[1]
