"""Where a frame of a pyramid looks: the level it reads, its rays in that level's index space,
and the pixels each box of the level covers (for ``volvis.render.bricked`` and the cluster's
``volvis.render.distributed``)."""

from __future__ import annotations

import math

import numpy as np

from volvis.model.pyramid import Pyramid, PyramidLevel
from volvis.model.settings import RenderSettings
from volvis.model.volume import Volume
from volvis.render.arguments import jitter_world
from volvis.render.derived import kernel_dtype
from volvis.render.engine import lay_frame_caps
from volvis.render.levels import on_grid
from volvis.render.rays import ray_parameters

#: A part of a level, with what the renderer derives from it, takes at most this share of the
#: memory it may use (the pyramid's budget here, a worker's memory limit on a cluster).
PART_SHARE = 0.25
#: Bytes per voxel of what the renderer derives besides the voxels and the gradient (block
#: ranges, start maps), counted generously.
DERIVED_SLACK_BYTES = 1


def frame_pyramid_level(volume: Volume, settings: RenderSettings) -> int:
    """The pyramid level a frame of ``settings`` reads: the pyramid's ``level_policy`` if it
    names one, else the coarsest level whose voxels (median spacing) are no wider than a pixel
    of the image at the volume's centre (``camera.zoom`` times the whole volume across the
    image's shorter side)."""
    pyramid = volume.pyramid
    if pyramid is None:
        return 0
    if pyramid.level_policy is not None:
        return pyramid.level_policy
    image = settings.image
    pixel = pyramid.levels[0].diagonal / (settings.camera.zoom * min(image.width, image.height))
    fine_enough = [
        number
        for number, level in enumerate(pyramid.levels)
        if float(np.median(level.spacing)) <= pixel * (1.0 + 1e-9)
    ]
    return max(fine_enough, default=0)


def level_rays(volume: Volume, settings: RenderSettings, level: int) -> np.ndarray:
    """The rays of a frame of ``settings`` in the index space of pyramid level ``level``: cast
    as for the finest level (its box, diagonal and spacing; the crop box moved there from the
    level held in memory), then moved to ``level``'s grid."""
    pyramid = volume.pyramid
    finest, grid = pyramid.levels[0], pyramid.levels[level]
    clip = settings.clip
    if clip.box is not None:
        held = pyramid.levels[volume.pyramid_level]
        box = tuple(tuple(_moved(corner, held, finest)) for corner in clip.box)
        clip = clip.model_copy(update={"box": box})
    image = settings.image
    jitter = jitter_world(grid, settings)  # a step of the level's voxels
    rays = ray_parameters(
        finest, finest.shape_zyx, settings.camera, image.width, image.height, clip, jitter
    )
    factor = np.asarray(grid.spacing) / np.asarray(finest.spacing)
    shift = (np.asarray(grid.origin) - np.asarray(finest.origin)) / np.asarray(finest.spacing)
    return on_grid(rays, tuple(factor), tuple(shift))


def _moved(index_xyz, source: PyramidLevel, target: PyramidLevel) -> np.ndarray:
    """An index-space point of ``source``'s grid in ``target``'s."""
    world = np.asarray(index_xyz) * np.asarray(source.spacing) + np.asarray(source.origin)
    return (world - np.asarray(target.origin)) / np.asarray(target.spacing)


def covered(
    rays: np.ndarray,
    box: tuple[tuple[float, ...], tuple[float, ...]],
    shape_zyx: tuple[int, ...],
    image_hw: tuple[int, int],
) -> tuple[int, int, int, int] | None:
    """The rows and columns ``(top, bottom, left, right)`` of the pixels whose rays (a
    ``RAYS`` array) can take a sample in the index-space ``box`` (lower and upper corners,
    ±inf on the faces of a grid of ``shape_zyx``): the screen box of its samples, a pixel wider
    each way; None where there are none (the box is outside the image, the crop box or a
    clipping plane)."""
    ray = rays[0]
    lower = np.maximum(_finite(box[0], -1.0), np.array(ray["box_lower"].tolist()))
    upper = np.minimum(
        _finite(box[1], np.asarray(shape_zyx[::-1], float)), np.array(ray["box_upper"].tolist())
    )
    if np.any(lower > upper):
        return None
    sides = zip(lower - 1.0, upper + 1.0, strict=True)
    corners = np.array(np.meshgrid(*sides, indexing="ij")).reshape(3, -1).T
    for a, b, c, d in ray["planes"][: int(ray["plane_count"])]:
        if np.all(corners @ np.array([a, b, c]) + d < 0.0):
            return None
    columns_rows = _on_screen(ray, corners)
    height, width = image_hw
    if columns_rows is None:
        return (0, height, 0, width)
    columns, rows = columns_rows
    left, right = max(0, math.floor(columns.min()) - 1), min(width, math.ceil(columns.max()) + 2)
    top, bottom = max(0, math.floor(rows.min()) - 1), min(height, math.ceil(rows.max()) + 2)
    return (top, bottom, left, right) if left < right and top < bottom else None


def _finite(bound: tuple[float, ...], instead) -> np.ndarray:
    """A part's box side with its infinite faces (the volume's faces) at ``instead``."""
    values = np.asarray(bound, dtype=np.float64)
    return np.where(np.isfinite(values), values, instead)


def _on_screen(ray, corners: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """The column and row each index-space corner projects to (None: a corner is at or behind
    a perspective eye, so the whole image may see the box)."""
    world = (corners - np.array(ray["centre_index"].tolist())) / np.array(
        ray["inverse_spacing"].tolist()
    )
    origin = np.array(ray["origin"].tolist())
    per_column = np.array(ray["origin_per_column"].tolist())
    per_row = np.array(ray["origin_per_row"].tolist())
    offset = world - origin
    if math.isfinite(float(ray["t_min"])):
        view = np.array(ray["view_direction"].tolist())
        depth = offset @ view
        if np.any(depth <= 1e-9 * (1.0 + np.abs(offset).max())):
            return None
        offset = offset / depth[:, None] - np.array(ray["direction"].tolist())
        per_column = np.array(ray["direction_per_column"].tolist())
        per_row = np.array(ray["direction_per_row"].tolist())
    columns = offset @ per_column / (per_column @ per_column)
    rows = offset @ per_row / (per_row @ per_row)
    return columns, rows


def part_bytes_per_voxel(pyramid: Pyramid) -> int:
    """Bytes a voxel of a part takes: as the kernels read it and the derived slack (a pyramid's
    gradients are worked out at each sample: ``derived.live_gradients``)."""
    return kernel_dtype(pyramid.dtype).itemsize + DERIVED_SLACK_BYTES


def box_voxels(start_zyx: tuple[int, ...], stop_zyx: tuple[int, ...]) -> int:
    """Voxels of the half-open box ``start_zyx`` … ``stop_zyx``."""
    return math.prod(b - a for a, b in zip(start_zyx, stop_zyx, strict=True))


def lay_held_caps(volume: Volume, settings: RenderSettings, image: np.ndarray) -> int:
    """Lay the caps of the frame's clipping planes over ``image`` from the level held in
    memory (cast with its own rays); returns the samples taken."""
    if not settings.clip.planes:
        return 0
    image_settings = settings.image
    rays = ray_parameters(
        volume, volume.data.shape, settings.camera, image_settings.width,
        image_settings.height, settings.clip, jitter_world(volume, settings),
    )  # fmt: skip
    return lay_frame_caps(volume, settings, image, rays, 1)
