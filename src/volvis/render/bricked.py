"""Frames of a volume larger than memory, read in bricks from its pyramid (docs/out-of-core.md).

About this technique: a frame picks the pyramid level it reads
(``pyramid_view.frame_pyramid_level``: the coarsest whose voxels are no larger than a pixel, or
the level the pyramid's policy names). That level is cut by the k-d tree of
``volvis.render.distributed`` into parts of whole bricks small enough that several fit the
pyramid's memory budget with what the renderer derives from them (block ranges; gradients are
worked out at each sample, ``sampling.LIVE_GRADIENT``); the cut depends on the level and the
ghost width only, so the parts a frame reads are the ones the last frame read. Parts are
visited front to back in the view's visibility order. A part is skipped unread when its box is
outside the image, the crop box or a clipping plane, or when every pixel it covers is already
opaque; otherwise its voxels and a ghost border come from the :class:`PartCache` (sub-volumes
under the budget, read from the store on a miss) and it is cast over the pixels it covers, each
ray stopping where the whole frame's ray stops: at opacity ``(t − α)/(1 − α)`` behind an
opacity α in front (the exact early termination of docs/distributed.md). The partial images
are merged as the technique's ``ModeEntry.merge`` says. A frame at level 0 equals the frame of
the volume held whole.

A level is sampled at the frame's step in its own voxels, and the transfer functions'
opacities are for the finest level's voxels at every level (``arguments.opacity_steps``), so a
coarser level looks as thick, only blurrier. Caps are laid from the level held in memory.
"""

from __future__ import annotations

import math
import threading
import weakref
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass

import numba
import numpy as np

from volvis.model.gradient import GRADIENT_BYTES_PER_VOXEL
from volvis.model.pyramid import Pyramid
from volvis.model.settings import RenderSettings
from volvis.model.volume import Volume
from volvis.render.arguments import background_rgb
from volvis.render.derived import kernel_dtype
from volvis.render.distributed import (
    Part,
    Split,
    cast_on_worker,
    ghost_voxels,
    merge,
    parts_of,
    store_part_volume,
    visibility_order,
)
from volvis.render.engine import RenderCancelled, lay_halves
from volvis.render.kernels.layers import lay_over
from volvis.render.pyramid_view import (
    DERIVED_SLACK_BYTES,
    PART_SHARE,
    box_voxels,
    covered_windows,
    lay_held_caps,
    level_rays,
    part_bytes_per_voxel,
)
from volvis.render.rays import part_rays
from volvis.render.registry import MODES, Merge

#: A part holds at most this many voxels (finer parts skip more of a zoomed view).
MAX_PART_VOXELS = 1 << 24


@dataclass
class BrickFrame:
    """What a frame read from a pyramid did (``RenderResult.bricks``): the level and its shape
    (x, y, z), the parts cast and skipped, the bytes read from the store for it, and the bytes
    the cache holds after it."""

    level: int
    levels: int
    shape_xyz: tuple[int, int, int]
    parts_cast: int = 0
    parts_skipped: int = 0
    bytes_read: int = 0
    cache_bytes: int = 0

    def label(self) -> str:
        """E.g. ``"level 0 of 5: 2048×2048×3840 voxels, in bricks"``, for a status line."""
        return level_text(self.level, self.levels, self.shape_xyz, "in bricks")


def level_text(level: int, levels: int, shape_xyz: tuple[int, ...], where: str) -> str:
    """A pyramid level for a status line: ``"level 3 of 5: 256×256×480 voxels, in memory"``."""
    x, y, z = shape_xyz
    return f"level {level} of {levels}: {x}×{y}×{z} voxels, {where}"


class PartCache:
    """Sub-volumes of a pyramid's parts, their bytes (voxels, and what has been derived from
    them) within ``budget_bytes``; counts the bytes read.

    Room is made by dropping the least recently used sub-volumes that the current frame
    (:meth:`begin_frame`) has not used; where the frame alone needs more than the budget, the
    one it used last goes (a frame visits its parts in the same order as the last, so least
    recently used would drop each part just before it is needed again, and every part would be
    read again every frame).
    """

    def __init__(self, budget_bytes: int) -> None:
        self.budget_bytes = budget_bytes
        self.bytes_read = 0
        self._entries: OrderedDict[tuple, tuple[Volume, int]] = OrderedDict()
        self._frame = 0
        self._lock = threading.Lock()

    @property
    def held_bytes(self) -> int:
        """Bytes the cached sub-volumes take now."""
        return sum(footprint(volume) for volume, _frame in self._entries.values())

    def begin_frame(self) -> None:
        """A new frame begins: the sub-volumes used so far become the ones to drop first."""
        with self._lock:
            self._frame += 1

    def get(self, key: tuple, voxels: int, itemsize: int, load: Callable[[], Volume]) -> Volume:
        """The sub-volume of ``key``, loaded by ``load`` on a miss; room is made first for its
        ``voxels``."""
        with self._lock:
            volume = self._entries.pop(key, (None, 0))[0]
            need = voxels * (itemsize + DERIVED_SLACK_BYTES)
            if volume is not None:
                need = max(need, footprint(volume))
            self._evict(self.budget_bytes - need)
            if volume is None:
                volume = load()
                self.bytes_read += volume.nbytes
            self._entries[key] = (volume, self._frame)
            return volume

    def _evict(self, room: int) -> None:
        """Drop sub-volumes (see the class notes) until the rest take at most ``room``."""
        held = self.held_bytes
        while self._entries and held > room:
            stale = next((k for k, (_v, frame) in self._entries.items() if frame < self._frame),
                         None)  # fmt: skip
            volume, _frame = (
                self._entries.pop(stale) if stale is not None else self._entries.popitem()[1]
            )
            held -= footprint(volume)


def footprint(volume: Volume) -> int:
    """Bytes of a sub-volume: its voxels, their kernel copy where the kernels widen them, the
    derived slack and a gradient volume where one was computed."""
    voxels = volume.data.size
    total = volume.nbytes + voxels * DERIVED_SLACK_BYTES
    if kernel_dtype(volume.data.dtype) != volume.data.dtype:
        total += voxels * kernel_dtype(volume.data.dtype).itemsize
    if volume.has_gradient:
        total += voxels * GRADIENT_BYTES_PER_VOXEL
    return total


_caches: weakref.WeakKeyDictionary[Pyramid, PartCache] = weakref.WeakKeyDictionary()
_caches_lock = threading.Lock()


def part_cache(pyramid: Pyramid) -> PartCache:
    """The cache of a pyramid's parts (one per pyramid, under its ``budget_bytes``)."""
    with _caches_lock:
        cache = _caches.get(pyramid)
        if cache is None:
            cache = _caches[pyramid] = PartCache(pyramid.budget_bytes)
        return cache


@dataclass(frozen=True)
class _Layout:
    """A level cut into parts: the k-d tree and its leaves."""

    tree: Split
    parts: list[Part]


def part_layout(pyramid: Pyramid, level: int, ghost: int, bytes_per_voxel: int) -> _Layout:
    """The parts of ``level``: as many as keep each within :data:`PART_SHARE` of the budget (at
    ``bytes_per_voxel``) and :data:`MAX_PART_VOXELS`, cut on the store's chunks."""
    grid = pyramid.levels[level]
    share = int(pyramid.budget_bytes * PART_SHARE) // bytes_per_voxel
    part_voxels = max(1, min(MAX_PART_VOXELS, share))
    brick = max(grid.chunk_zyx)
    tree, parts = parts_of(grid.shape_zyx, math.ceil(grid.voxels / part_voxels), ghost, brick)
    return _Layout(tree, parts)


def render_bricked(
    volume: Volume,
    settings: RenderSettings,
    level: int,
    progress: Callable[[float], None] | None,
    cancel: Callable[[], bool] | None,
) -> tuple[np.ndarray, int, BrickFrame]:
    """The RGB image, the samples taken and the record of a frame of ``settings`` read from
    ``volume``'s pyramid at ``level`` (see the module notes)."""
    pyramid = volume.pyramid
    grid = pyramid.levels[level]
    frame = BrickFrame(level, len(pyramid.levels), grid.shape_zyx[::-1])
    cache = part_cache(pyramid)
    cache.begin_frame()
    read_before = cache.bytes_read
    if settings.clip.cut is None:
        image = np.empty((settings.image.height, settings.image.width, 3), np.float32)
        image[...] = background_rgb(settings)
        rgba, samples = _layer(volume, settings, level, frame, progress, cancel)
        lay_over(rgba, image, 1.0)
    else:

        def cast_half(half: RenderSettings, index: int, count: int) -> tuple[np.ndarray, int]:
            share = None if progress is None else (lambda f: progress((index + f) / count))
            return _layer(volume, half, level, frame, share, cancel)

        image, samples = lay_halves(volume, settings, cast_half)
    samples += lay_held_caps(volume, settings, image)
    frame.bytes_read = cache.bytes_read - read_before
    frame.cache_bytes = cache.held_bytes
    return image, samples, frame


def _layer(
    volume: Volume,
    settings: RenderSettings,
    level: int,
    frame: BrickFrame,
    progress: Callable[[float], None] | None,
    cancel: Callable[[], bool] | None,
) -> tuple[np.ndarray, int]:
    """One cast of ``settings`` from the pyramid's ``level`` as a premultiplied RGBA layer and
    its samples: the parts front to back, each over the pixels it covers that are not yet
    opaque, stopping where the whole frame's rays stop."""
    pyramid = volume.pyramid
    entry = MODES[settings.mode]
    how = entry.merge
    if how is None:
        raise ValueError(f"{settings.mode.value} frames are not read in bricks")
    rays = level_rays(volume, settings, level)
    itemsize = kernel_dtype(pyramid.dtype).itemsize
    per_voxel = part_bytes_per_voxel(pyramid)
    ghost = ghost_voxels(settings)
    layout = part_layout(pyramid, level, ghost, per_voxel)
    grid = pyramid.levels[level]
    step = settings.sampling.step_voxels * min(grid.spacing)
    shape = (settings.image.height, settings.image.width)
    termination = settings.sampling.early_termination if how is Merge.OVER else 1.0
    threshold = termination if termination < 1.0 else math.inf
    out = np.zeros((*shape, 4), np.float32)
    partials, samples = [], 0
    order = visibility_order(layout.tree, rays)
    boxes = [(part.lower_xyz, part.upper_xyz) for part in layout.parts]
    windows = covered_windows(rays, boxes, grid.shape_zyx, shape)
    for done, index in enumerate(order):
        if cancel is not None and cancel():
            raise RenderCancelled("render cancelled")
        part, window = layout.parts[index], windows[index]
        if window is not None:
            top, bottom, left, right = window
            front = out[top:bottom, left:right, 3].astype(np.float64)
            alive = front < threshold
            window = window if alive.any() else None
        if window is None:
            frame.parts_skipped += 1
            continue
        left_over = np.where(alive, 1.0 - front, 1.0)
        stop = np.where(alive, (threshold - front) / left_over, 0.0).astype(np.float32)
        key = (level, ghost, part.start_zyx, part.stop_zyx)
        sub = part_cache(pyramid).get(
            key, box_voxels(part.start_zyx, part.stop_zyx), itemsize,
            lambda part=part: store_part_volume(pyramid, level, part),
        )  # fmt: skip
        placed = part_rays(rays, part.lower_xyz, part.upper_xyz, part.offset_xyz, step)
        threads = numba.get_num_threads()
        box, partial, taken, _seconds = cast_on_worker(
            sub, settings, placed, threads, (window, alive, stop)
        )
        samples += taken
        frame.parts_cast += 1
        if how is Merge.OVER:
            area = out[top:bottom, left:right]
            area += np.where(alive, 1.0 - front, 0.0)[..., None].astype(np.float32) * partial
        else:
            partials.append((box, partial))
        if progress is not None:
            progress((done + 1) / len(order))
    if how is not Merge.OVER:
        out = merge(partials, how, shape, termination)
    return out, samples
