"""A picture in a fraction of a second while a kernel compiles: the frame's technique in NumPy.

About this technique: a coarse image (at most ``PREVIEW_PIXELS`` on its longer side) is cast in
NumPy with the frame's own rays (``rays.ray_parameters``: the camera, perspective, pan, zoom,
crop box and clipping planes), on every n-th voxel of a large volume (at most
``MAX_VOXELS_PER_AXIS`` along an axis), one nearest-voxel sample per such voxel along each ray.
Compositing uses the 1-D transfer function (opacity corrected for that step, no shading); MIP,
MinIP and the average show their grey through the value window as the kernels do; the other
techniques (2-D transfer function, isosurface, slicer) are previewed as the MIP. Each coarse
pixel is repeated to the frame's size. A front end shows it, labelled, only until the real frame
arrives.
"""

from __future__ import annotations

import math

import numpy as np

from volvis.model.settings import RenderMode, RenderSettings
from volvis.model.volume import Volume
from volvis.render.lut import bake_1d
from volvis.render.rays import RAYS, VEC3, ray_parameters
from volvis.render.registry import MODES

#: Pixels of the coarse image along its longer side.
PREVIEW_PIXELS = 160
#: Voxels along each axis beyond which the preview reads every n-th (bounded cost).
MAX_VOXELS_PER_AXIS = 128
#: Samples along a ray at most (a coarser step for a very anisotropic volume).
_MAX_SAMPLES = 512
#: Rays cast at once (bounds the temporary arrays to a few MB).
_RAYS_PER_CHUNK = 4096
#: The vector fields of a ray record.
VEC3_FIELDS = [(name, kind) for name, (kind, _offset) in RAYS.fields.items() if kind == VEC3]
#: The techniques the preview casts as themselves; the others are previewed as the MIP.
_OWN = (RenderMode.COMPOSITE, RenderMode.MIP, RenderMode.MINIP, RenderMode.AVERAGE)


def preview_mode(settings: RenderSettings) -> RenderMode:
    """The technique the preview of ``settings`` shows."""
    return settings.mode if settings.mode in _OWN else RenderMode.MIP


def preview_factor(settings: RenderSettings) -> int:
    """Frame pixels per preview pixel along each axis."""
    return max(1, -(-max(settings.image.width, settings.image.height) // PREVIEW_PIXELS))


def _stride(volume: Volume) -> int:
    return max(1, -(-max(volume.data.shape) // MAX_VOXELS_PER_AXIS))


def _ray_bundle(
    volume: Volume, settings: RenderSettings, factor: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict]:
    """Index-space start and direction ``(N, 3)`` of each coarse pixel's ray (rows first), the
    world length ``(N,)`` of each direction, and the record's box and planes."""
    width, height = settings.image.width, settings.image.height
    camera, clip = settings.camera, settings.clip
    rays = ray_parameters(volume, volume.data.shape, camera, width, height, clip)[0]
    vec = {name: np.array(tuple(rays[name])) for name, _ in VEC3_FIELDS}
    columns = np.arange(0, width, factor) + (factor - 1) / 2.0
    rows = np.arange(0, height, factor) + (factor - 1) / 2.0
    row, column = (a.reshape(-1, 1) for a in np.meshgrid(rows, columns, indexing="ij"))
    origin = vec["origin"] + column * vec["origin_per_column"] + row * vec["origin_per_row"]
    direction = (
        vec["direction"] + column * vec["direction_per_column"] + row * vec["direction_per_row"]
    )
    scale = vec["inverse_spacing"]
    geometry = {
        "t_min": float(rays["t_min"]),
        "lower": vec["box_lower"],
        "upper": vec["box_upper"],
        "planes": np.asarray(rays["planes"])[: int(rays["plane_count"])],
    }
    start = origin * scale + vec["centre_index"]
    return start, direction * scale, np.linalg.norm(direction, axis=1), geometry


def _entry_exit(start: np.ndarray, direction: np.ndarray, geometry: dict):
    """Ray parameters where each ray enters and leaves the box (0 and −1 where it misses)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        inverse = 1.0 / direction
        near = (geometry["lower"] - start) * inverse
        far = (geometry["upper"] - start) * inverse
    near = np.where(np.isnan(near), -np.inf, near)
    far = np.where(np.isnan(far), np.inf, far)
    enter = np.maximum(np.minimum(near, far).max(axis=1), geometry["t_min"])
    leave = np.maximum(near, far).min(axis=1)
    missed = ~(enter <= leave)
    enter[missed], leave[missed] = 0.0, -1.0
    return enter, leave


def _step(volume: Volume, stride: int) -> tuple[float, int]:
    """World distance between the preview's samples (``stride`` × the smallest spacing, or
    more for a very anisotropic volume) and the most samples a ray takes."""
    step = stride * min(volume.spacing)
    extent = np.asarray(volume.shape_xyz) * np.asarray(volume.spacing)
    count = math.ceil(float(np.linalg.norm(extent)) / step) + 2
    if count > _MAX_SAMPLES:
        step, count = step * count / _MAX_SAMPLES, _MAX_SAMPLES
    return step, count


def _samples(data: np.ndarray, stride: int, step: tuple[float, int], bundle, geometry):
    """Values ``(N, n)`` of the nearest voxels of ``data`` (every ``stride``-th voxel) along
    each ray of ``bundle`` (start, direction, world length of the direction), ``step`` (world
    distance, count) apart, and the mask of those inside the box and kept by the planes."""
    start, direction, length = bundle
    enter, leave = _entry_exit(start, direction, geometry)
    distance, count = step
    dt = distance / np.maximum(length, 1e-300)
    t = enter[:, None] + (np.arange(count) + 0.5) * dt[:, None]
    inside = t <= leave[:, None]
    points = start[:, None, :] + t[..., None] * direction[:, None, :]
    for a, b, c, d in geometry["planes"]:
        inside &= points @ np.array([a, b, c]) + d >= 0.0
    index = np.rint(points / stride).astype(np.intp)
    for axis, n in enumerate(data.shape[::-1]):
        np.clip(index[..., axis], 0, n - 1, out=index[..., axis])
    return data[index[..., 2], index[..., 1], index[..., 0]], inside


def _composite(values, inside, table, background) -> np.ndarray:
    """Front-to-back "over" of the baked (premultiplied) table's entries, on the background."""
    rgba = table.rgba[np.rint(table.index_of(values)).astype(np.intp)]
    rgba[~inside] = 0.0
    transmitted = np.cumprod(1.0 - rgba[..., 3], axis=1)
    before = np.concatenate([np.ones_like(transmitted[:, :1]), transmitted[:, :-1]], axis=1)
    colour = np.einsum("ns,nsc->nc", before, rgba[..., :3])
    return colour + transmitted[:, -1:] * background


def _grey(mode: RenderMode, values, inside, window, background) -> np.ndarray:
    """The projection's grey through the window ``(low, high)``; the background where a ray
    misses."""
    values = values.astype(np.float64)
    if mode is RenderMode.AVERAGE:
        value = np.where(inside, values, 0.0).sum(axis=1) / np.maximum(inside.sum(axis=1), 1)
    elif mode is RenderMode.MINIP:
        value = np.where(inside, values, np.inf).min(axis=1)
    else:
        value = np.where(inside, values, -np.inf).max(axis=1)
    low, high = window
    grey = np.clip((value - low) / (high - low), 0.0, 1.0)[:, None]
    return np.where(inside.any(axis=1)[:, None], grey, background)


def _opacity_unit(volume: Volume) -> float:
    """The length the opacities are for (``arguments.opacity_steps``)."""
    pyramid = volume.pyramid
    return min((pyramid.levels[0] if pyramid is not None else volume).spacing)


def preview_image(volume: Volume, settings: RenderSettings) -> np.ndarray:
    """float32 ``(H, W, 3)`` RGB: :func:`preview_mode` of ``settings`` cast coarse in NumPy."""
    factor, stride = preview_factor(settings), _stride(volume)
    data = volume.data[::stride, ::stride, ::stride]
    *rays, geometry = _ray_bundle(volume, settings, factor)
    background = np.asarray(settings.image.background, dtype=np.float64)
    mode = preview_mode(settings)
    step = _step(volume, stride)
    composite = mode is RenderMode.COMPOSITE
    table = bake_1d(settings.tf1d, volume, step[0] / _opacity_unit(volume)) if composite else None
    window = settings.window.resolve(volume.value_range)
    colours = []
    for first in range(0, len(rays[0]), _RAYS_PER_CHUNK):
        bundle = [a[first : first + _RAYS_PER_CHUNK] for a in rays]
        values, inside = _samples(data, stride, step, bundle, geometry)
        if table is not None:
            colours.append(_composite(values, inside, table, background))
        else:
            colours.append(_grey(mode, values, inside, window, background))
    width, height = settings.image.width, settings.image.height
    coarse = np.concatenate(colours).reshape(math.ceil(height / factor), -1, 3)
    image = np.repeat(np.repeat(coarse, factor, axis=0), factor, axis=1)[:height, :width]
    return np.ascontiguousarray(image, dtype=np.float32)


def preview_label(settings: RenderSettings) -> str:
    """What the preview of ``settings`` shows, for a status line."""
    mode = preview_mode(settings)
    shown = f"{MODES[mode].label}, unshaded" if mode is RenderMode.COMPOSITE else MODES[mode].label
    if mode is not settings.mode:
        shown += f" in place of {MODES[settings.mode].label}"
    return f"Preview in NumPy at 1/{preview_factor(settings)} resolution: {shown}"
