"""Where a frame of a pyramid looks: the level it reads, its rays in that level's index space,
and the pixels each box of the level covers (for ``volvis.render.bricked`` and the cluster's
``volvis.render.distributed``)."""

from __future__ import annotations

import math
from collections.abc import Sequence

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
    """:func:`covered_windows` of one index-space ``box`` (lower and upper corners)."""
    return covered_windows(rays, [box], shape_zyx, image_hw)[0]


def covered_windows(
    rays: np.ndarray,
    boxes: Sequence[tuple[tuple[float, ...], tuple[float, ...]]],
    shape_zyx: tuple[int, ...],
    image_hw: tuple[int, int],
) -> list[tuple[int, int, int, int] | None]:
    """For each index-space box (lower and upper corners, ±inf on the faces of a grid of
    ``shape_zyx``), the rows and columns ``(top, bottom, left, right)`` of the pixels whose rays
    (a ``RAYS`` array) can take a sample in it: the screen box of its samples, a pixel wider
    each way; None where there are none (the box is outside the image, the crop box or a
    clipping plane). All boxes at once: a level has a thousand parts."""
    ray = rays[0]
    bounds = np.asarray(boxes, dtype=np.float64)  # (N, 2, 3)
    lower = np.maximum(_finite(bounds[:, 0], -1.0), np.array(ray["box_lower"].tolist()))
    grid_upper = np.asarray(shape_zyx[::-1], float)
    upper = np.minimum(_finite(bounds[:, 1], grid_upper), np.array(ray["box_upper"].tolist()))
    empty = np.any(lower > upper, axis=1)
    pick = np.array(np.meshgrid(*([[0, 1]] * 3), indexing="ij")).reshape(3, -1).T  # (8, 3)
    corners = np.where(pick[None], (upper + 1.0)[:, None], (lower - 1.0)[:, None])  # (N, 8, 3)
    planes = ray["planes"][: int(ray["plane_count"])]
    if len(planes):
        side = corners @ planes[:, :3].T + planes[:, 3]  # (N, 8, P)
        empty |= np.any(np.all(side < 0.0, axis=1), axis=1)
    columns, rows, behind = _on_screen(ray, corners)
    height, width = image_hw
    left = np.maximum(0, np.floor(columns.min(axis=1)) - 1)
    right = np.minimum(width, np.ceil(columns.max(axis=1)) + 2)
    top = np.maximum(0, np.floor(rows.min(axis=1)) - 1)
    bottom = np.minimum(height, np.ceil(rows.max(axis=1)) + 2)
    windows: list[tuple[int, int, int, int] | None] = []
    for n in range(len(bounds)):
        if empty[n]:
            windows.append(None)
        elif behind[n]:
            windows.append((0, height, 0, width))
        elif left[n] < right[n] and top[n] < bottom[n]:
            windows.append((int(top[n]), int(bottom[n]), int(left[n]), int(right[n])))
        else:
            windows.append(None)
    return windows


def _finite(bound: np.ndarray, instead) -> np.ndarray:
    """Box sides with their infinite faces (the volume's faces) at ``instead``."""
    return np.where(np.isfinite(bound), bound, instead)


def _on_screen(ray, corners: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The column and row each index-space corner (``(N, 8, 3)``) projects to, and per box
    whether a corner is at or behind a perspective eye (the whole image may see it)."""
    world = (corners - np.array(ray["centre_index"].tolist())) / np.array(
        ray["inverse_spacing"].tolist()
    )
    offset = world - np.array(ray["origin"].tolist())
    per_column = np.array(ray["origin_per_column"].tolist())
    per_row = np.array(ray["origin_per_row"].tolist())
    behind = np.zeros(len(corners), bool)
    if math.isfinite(float(ray["t_min"])):
        depth = offset @ np.array(ray["view_direction"].tolist())
        near = 1e-9 * (1.0 + np.abs(offset).max(axis=(1, 2)))
        behind = np.any(depth <= near[:, None], axis=1)
        depth = np.where(depth <= near[:, None], 1.0, depth)  # those boxes see the whole image
        offset = offset / depth[..., None] - np.array(ray["direction"].tolist())
        per_column = np.array(ray["direction_per_column"].tolist())
        per_row = np.array(ray["direction_per_row"].tolist())
    columns = offset @ per_column / (per_column @ per_column)
    rows = offset @ per_row / (per_row @ per_row)
    return columns, rows, behind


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
