"""A picture in milliseconds while a kernel compiles: a NumPy maximum projection along one axis.

About this technique: the volume's maximum along the voxel axis closest to the viewing direction
(one NumPy reduction, no compiled code) is looked up, nearest voxel, at each pixel's position
on the image plane through the volume's centre, with the camera's pan, zoom and turn about that
axis; values are shown grey from the projection's 1st to its 99.5th percentile. It is exact for
an orthographic view along an axis and a sketch for any other; a front end shows it, labelled,
only until the real frame arrives.
"""

from __future__ import annotations

import numpy as np

from volvis.model.settings import RenderSettings
from volvis.model.volume import Volume

#: Percentiles of the projected values shown as black and white.
_LOW_PERCENT, _HIGH_PERCENT = 1.0, 99.5
#: Voxels along each axis beyond which the projection reads every n-th (bounded cost).
_MAX_VOXELS_PER_AXIS = 512


def preview_axis(settings: RenderSettings) -> int:
    """The volume axis (0 = x, 1 = y, 2 = z) most nearly along the viewing direction."""
    _right, _up, view = settings.camera.basis()
    return int(np.argmax(np.abs(view)))


def _projection(volume: Volume, axis: int) -> tuple[np.ndarray, int]:
    """The maximum along ``axis`` (x, y, z) of the voxels (every n-th voxel of a large volume),
    as float32 indexed [y or z, x or y] like ``data``, and that n."""
    stride = max(1, -(-max(volume.data.shape) // _MAX_VOXELS_PER_AXIS))
    data = volume.data[::stride, ::stride, ::stride]
    return data.max(axis=2 - axis).astype(np.float32), stride


def _grey(values: np.ndarray) -> np.ndarray:
    """``values`` mapped to [0, 1] between their low and high percentiles."""
    low, high = np.percentile(values, [_LOW_PERCENT, _HIGH_PERCENT])
    return np.clip((values - low) / max(float(high - low), 1e-12), 0.0, 1.0)


def _pixel_positions(volume: Volume, settings: RenderSettings) -> np.ndarray:
    """World position ``(H, W, 3)`` of each pixel on the image plane through the volume's
    centre, as an orthographic frame of ``settings`` places it (see ``rays.ray_parameters``)."""
    width, height = settings.image.width, settings.image.height
    camera = settings.camera
    right, up, _view = camera.basis()
    pixel = volume.diagonal / (camera.zoom * min(width, height))
    u = np.arange(width) + 0.5 - width / 2.0
    v = height / 2.0 - np.arange(height) - 0.5
    centre = camera.pan[0] * right + camera.pan[1] * up
    return centre + pixel * (u[None, :, None] * right + v[:, None, None] * up)


def preview_image(volume: Volume, settings: RenderSettings) -> np.ndarray:
    """float32 ``(H, W, 3)`` RGB: the maximum projection along :func:`preview_axis`, placed as
    an orthographic frame of ``settings`` would place the volume, on its background."""
    axis = preview_axis(settings)
    projection, stride = _projection(volume, axis)
    shown = _grey(projection)
    rows, columns = shown.shape
    world = _pixel_positions(volume, settings)
    spacing = np.asarray(volume.spacing) * stride
    column_axis, row_axis = (a for a in range(3) if a != axis)
    column = np.rint(world[..., column_axis] / spacing[column_axis] + (columns - 1) / 2.0)
    row = np.rint(world[..., row_axis] / spacing[row_axis] + (rows - 1) / 2.0)
    inside = (column >= 0) & (column < columns) & (row >= 0) & (row < rows)
    grey = shown[
        np.clip(row, 0, rows - 1).astype(np.intp), np.clip(column, 0, columns - 1).astype(np.intp)
    ]
    background = np.asarray(settings.image.background, dtype=np.float32)
    image = np.where(inside[..., None], grey[..., None], background[None, None, :])
    return image.astype(np.float32)
