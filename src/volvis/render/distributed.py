"""Frames cast on a Dask cluster: sort-last compositing of sub-volumes (docs/distributed.md).

About this technique: the volume is cut by a k-d tree of axis-aligned planes on brick
boundaries (:data:`BRICK_VOXELS`) into one part per worker; each part's voxels, with a border of
ghost voxels wide enough for the samples, crossings and gradients a march reads next to the
part's faces, are sent to its worker once and stay there for the frames that follow (data
locality: the same worker casts the same part every frame). Each worker casts its part of the
frame: the whole frame's rays and sample lattice, of which it takes the samples inside its
half-open box (``rays.part_rays``), into a partial image; the client merges the partial images
as the technique's ``ModeEntry.merge`` says: premultiplied colour and opacity laid front to
back in the view's visibility order (the k-d tree's: at each plane, the side of the eye or the
side the rays come from first), the greatest or least grey level, or the windowed means
weighted by their sample counts. Frames with a cutting plane merge each half and lay one over
the other; caps, the slicer and interactive frames are cast on the client, which holds the
volume (one sample a pixel, or a few rays).

Early ray termination happens per part: a ray that reaches the threshold inside a part stops
there and the merge takes nothing behind it; a ray that reaches it only with the parts in front
of it is cast again by its part, stopping where the whole frame's ray stops (:func:`over`,
docs/distributed.md).
"""

from __future__ import annotations

import itertools
import math
import threading
import time
import weakref
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np

from volvis.model.gradient import GRADIENT_BYTES_PER_VOXEL
from volvis.model.pyramid import Pyramid
from volvis.model.settings import ClusterError, RenderSettings
from volvis.model.volume import Volume
from volvis.render.arguments import background_rgb, jitter_world, step_world
from volvis.render.bands import frame_bands
from volvis.render.derived import kernel_data
from volvis.render.engine import (
    RenderCancelled,
    RenderResult,
    cast_part,
    lay_frame_caps,
    lay_halves,
    render,
)
from volvis.render.kernels.layers import lay_over
from volvis.render.pyramid_view import (
    PART_SHARE,
    box_voxels,
    covered_windows,
    frame_pyramid_level,
    lay_held_caps,
    level_rays,
    part_bytes_per_voxel,
)
from volvis.render.rays import part_rays, ray_parameters
from volvis.render.registry import MODES, Merge, reads_gradient

#: Parts are cut on multiples of this many voxels (the bricks of a chunked store).
BRICK_VOXELS = 64
#: Ghost voxels beyond a step's reach: the trilinear cell and the central differences of its
#: corners' gradients.
GHOST_MARGIN_VOXELS = 3
#: Seconds a frame waits for its parts before it fails with :class:`ClusterError`.
FRAME_TIMEOUT_S = 300.0
#: Seconds between two looks at whether a frame's parts are done.
_POLL_S = 0.002


@dataclass(frozen=True)
class Part:
    """One sub-volume of a split.

    Attributes
    ----------
    lower_xyz, upper_xyz
        The half-open index-space box whose samples the part takes (±inf on the volume's
        faces).
    start_zyx, stop_zyx
        The voxels sent to the worker: the box and its ghost border, cut to the volume.
    """

    lower_xyz: tuple[float, float, float]
    upper_xyz: tuple[float, float, float]
    start_zyx: tuple[int, int, int]
    stop_zyx: tuple[int, int, int]

    @property
    def voxels(self) -> tuple[slice, slice, slice]:
        """The slices of the whole volume's ``data`` sent to the part's worker."""
        return tuple(slice(a, b) for a, b in zip(self.start_zyx, self.stop_zyx, strict=True))

    @property
    def offset_xyz(self) -> tuple[int, int, int]:
        """The whole volume's index of the sub-volume's voxel 0."""
        return self.start_zyx[::-1]


@dataclass(frozen=True)
class Split:
    """A k-d tree node: the plane ``index[axis] = coordinate`` (x, y, z: 0, 1, 2) with the
    parts below and above it, or a leaf (``axis`` −1) holding part ``leaf``."""

    axis: int = -1
    coordinate: int = 0
    below: Split | None = None
    above: Split | None = None
    leaf: int = 0


def split_volume(
    shape_zyx: Sequence[int], count: int, brick: int = BRICK_VOXELS
) -> tuple[Split, list[tuple[list[int], list[int]]]]:
    """A k-d tree of at most ``count`` parts of a volume of ``shape_zyx`` voxels: each node
    cuts its box's longest axis (in bricks of ``brick`` voxels) in proportion to the parts on
    either side; a box one brick long on every axis is not cut. Returns the tree and each
    leaf's voxel box ``([x0, y0, z0], [x1, y1, z1])`` (half-open)."""
    boxes: list[tuple[list[int], list[int]]] = []

    def build(low: list[int], high: list[int], parts: int) -> Split:
        bricks = [-(-(high[a] - low[a]) // brick) for a in range(3)]
        axis = int(np.argmax(bricks))
        if parts <= 1 or bricks[axis] < 2:
            boxes.append((low, high))
            return Split(leaf=len(boxes) - 1)
        below_parts = parts // 2
        cut_bricks = max(1, min(bricks[axis] - 1, round(bricks[axis] * below_parts / parts)))
        coordinate = low[axis] + cut_bricks * brick
        high_below, low_above = list(high), list(low)
        high_below[axis] = low_above[axis] = coordinate
        below = build(low, high_below, below_parts)
        return Split(axis, coordinate, below, build(low_above, high, parts - below_parts))

    return build([0, 0, 0], [int(n) for n in shape_zyx[::-1]], max(1, count)), boxes


def visibility_order(tree: Split, rays: np.ndarray) -> list[int]:
    """The leaves of ``tree`` front to back for the frame's ``rays`` (``RAYS``): at each plane,
    perspective, the side of the eye first; orthographic, the side the rays come from."""
    ray = rays[0]
    scale = np.array(ray["inverse_spacing"].tolist())
    perspective = math.isfinite(float(ray["t_min"]))
    eye = np.array(ray["origin"].tolist()) * scale + np.array(ray["centre_index"].tolist())
    direction = np.array(ray["direction"].tolist()) * scale
    order: list[int] = []

    def visit(node: Split) -> None:
        if node.axis < 0:
            order.append(node.leaf)
            return
        if perspective:
            below_first = eye[node.axis] < node.coordinate
        else:
            below_first = direction[node.axis] >= 0.0
        first, second = (node.below, node.above) if below_first else (node.above, node.below)
        visit(first)
        visit(second)

    visit(tree)
    return order


def ghost_voxels(settings: RenderSettings) -> int:
    """Ghost voxels a part needs beyond its box: a step (a march reads the sample before its
    first) and :data:`GHOST_MARGIN_VOXELS`."""
    return math.ceil(settings.sampling.step_voxels) + GHOST_MARGIN_VOXELS


def parts_of(
    shape_zyx: Sequence[int], count: int, ghost: int, brick: int = BRICK_VOXELS
) -> tuple[Split, list[Part]]:
    """The split of :func:`split_volume` as parts: each box's faces on the volume's own
    faces at ±inf, and its voxels with ``ghost`` voxels around it, cut to the volume."""
    tree, boxes = split_volume(shape_zyx, count, brick)
    extent = [int(n) for n in shape_zyx[::-1]]
    parts = []
    for low, high in boxes:
        lower = tuple(-math.inf if v == 0 else float(v) for v in low)
        upper = tuple(math.inf if v == n else float(v) for v, n in zip(high, extent, strict=True))
        start = [max(0, v - ghost) for v in low]
        stop = [min(n, v + ghost + 1) for v, n in zip(high, extent, strict=True)]
        parts.append(Part(lower, upper, tuple(start[::-1]), tuple(stop[::-1])))
    return tree, parts


# --- on the worker -----------------------------------------------------------------------------


class _PartVolume(Volume):
    """A sub-volume that reports the whole volume's value range, so the tables, windows and
    thresholds built from it are the whole frame's."""

    @property
    def value_range(self) -> tuple[float, float]:
        return self.metadata["whole_value_range"]


def part_volume(
    voxels: np.ndarray, spacing: tuple[float, float, float], value_range: tuple[float, float]
) -> Volume:
    """A worker's task: the sub-volume of ``voxels`` with the whole volume's value range.
    Its result stays on the worker, with what the renderer derives from it (gradient, block
    ranges), for as long as the client holds its future."""
    return _PartVolume(voxels, spacing, metadata={"whole_value_range": value_range})


def cast_on_worker(
    volume: Volume,
    settings: RenderSettings,
    rays: np.ndarray,
    threads: int,
    crossing: Crossing | None = None,
) -> tuple[tuple[int, int, int, int], np.ndarray, int, float]:
    """A worker's task: cast its part of a frame (``rays``) over its sub-volume on ``threads``
    threads. Returns the bounding rows and columns ``(top, bottom, left, right)`` of the pixels
    the part touches, their partial image, the samples taken and the seconds the cast took.

    With a ``crossing`` (:func:`over`), only its pixels are cast, each stopping at its opacity,
    and the partial image is that of the crossing's box.
    """
    start = time.perf_counter()
    numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))
    if crossing is None:
        image, samples = cast_part(volume, settings, rays)
        box = _touched(image[..., 3])
    else:
        box, where, stop = crossing
        shape = (settings.image.height, settings.image.width)
        only, stops = np.zeros(shape, bool), np.full(shape, np.inf, np.float32)
        top, bottom, left, right = box
        only[top:bottom, left:right], stops[top:bottom, left:right] = where, stop
        image, samples = cast_part(volume, settings, rays, only, stops, (top, bottom))
    top, bottom, left, right = box
    partial = np.ascontiguousarray(image[top:bottom, left:right])
    return box, partial, samples, time.perf_counter() - start


def _touched(alpha: np.ndarray) -> tuple[int, int, int, int]:
    """The bounding ``(top, bottom, left, right)`` of the pixels whose ``alpha`` is not 0
    (``(0, 0, 0, 0)`` where there is none)."""
    touched = alpha != 0.0
    rows, cols = np.flatnonzero(touched.any(axis=1)), np.flatnonzero(touched.any(axis=0))
    if rows.size == 0:
        return (0, 0, 0, 0)
    return (int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1)


# --- on the client -----------------------------------------------------------------------------


@dataclass(frozen=True)
class Layout:
    """How a frame cut on a cluster is laid out.

    Attributes
    ----------
    parts
        Number of sub-volumes (at most; shared in turn among the workers); 0: one a worker.
    brick_voxels
        Parts are cut on multiples of this many voxels.
    """

    parts: int = 0
    brick_voxels: int = BRICK_VOXELS


@dataclass
class _Placement:
    """A volume's parts on a cluster's workers: each part's worker, its threads and the future
    of its sub-volume there (``part_volume``)."""

    tree: Split
    parts: list[Part]
    workers: list[str]
    threads: list[int]
    volumes: list[Any] | dict[int, Any]
    """By part: the futures of the sub-volumes (parts read from a store: those read so far,
    least recently used first)."""
    bytes_per_voxel: int = 0
    limit: float = math.inf
    """Parts read from a store: a voxel's bytes, and the smallest worker memory limit."""


@dataclass
class ClusterFrame:
    """How a frame cast on a cluster went (``RenderResult.cluster``, for a status bar): the
    scheduler's address, the workers, the seconds spent waiting for them and in the slowest
    part's cast (summed over rounds and a cut's halves), the partial images' bytes received and
    the pixels cast again where rays reached early termination across parts (:func:`over`),
    and whether one worker cast it whole."""

    address: str
    workers: int
    cluster_s: float = 0.0
    worker_s: float = 0.0
    bytes_received: int = 0
    recast_pixels: int = 0
    whole: bool = False
    """The frame was cast whole by one worker (a movie's frames in parallel, :func:`frames`)."""


#: Where each volume's parts are, per client (by ``id``), workers and ghost width.
_placements: weakref.WeakKeyDictionary[Volume, dict[tuple, _Placement]] = (
    weakref.WeakKeyDictionary()
)
_placement_lock = threading.Lock()


def _workers(client: Any) -> dict[str, int]:
    """The cluster's workers (address → threads), sorted by address."""
    info = client.scheduler_info(n_workers=-1)["workers"]
    return {address: int(info[address].get("nthreads", 1)) for address in sorted(info)}


def _placed(client: Any, volume: Volume, workers: dict[str, int], key: tuple) -> _Placement | None:
    """The volume's placement of ``key`` on the client's cluster, if there is one; else None,
    and the client's other placements of the volume are dropped (with their sub-volumes)."""
    if not workers:
        raise ClusterError(f"the Dask cluster at {client.scheduler.address} has no workers")
    with _placement_lock:
        placed = _placements.setdefault(volume, {})
        if key in placed:
            return placed[key]
        for stale in [other for other in placed if other[0] == id(client)]:
            del placed[stale]
    return None


def _place(client: Any, volume: Volume, ghost: int, layout: Layout) -> _Placement:
    """The volume's parts on the client's workers (in turn), sent there on first use and kept
    while the volume lives and the workers, the ghost width and the layout stay the same (a
    placement that no longer fits is dropped, and its sub-volumes with it)."""
    workers = _workers(client)
    key = (id(client), tuple(workers), ghost, layout)
    found = _placed(client, volume, workers, key)
    if found is not None:
        return found
    tree, parts = parts_of(kernel_data(volume).shape, layout.parts or len(workers), ghost,
                           layout.brick_voxels)  # fmt: skip
    addresses = [list(workers)[index % len(workers)] for index in range(len(parts))]
    volumes = [
        client.submit(
            part_volume, client.scatter(np.ascontiguousarray(volume.data[part.voxels]),
                                        workers=[address]),
            volume.spacing, volume.value_range, workers=[address], allow_other_workers=False,
            pure=False,
        )
        for part, address in zip(parts, addresses, strict=True)
    ]  # fmt: skip
    placement = _Placement(tree, parts, addresses, [workers[a] for a in addresses], volumes)
    with _placement_lock:
        _placements.setdefault(volume, {})[key] = placement
    return placement


def forget(client: Any, volume: Volume) -> None:
    """Drop the volume's parts from the client's cluster (the next frame sends them again)."""
    with _placement_lock:
        placed = _placements.get(volume, {})
        for key in [key for key in placed if key[0] == id(client)]:
            del placed[key]


def render_on_cluster(
    client: Any,
    volume: Volume,
    settings: RenderSettings,
    *,
    interactive: bool = False,
    cancel: Callable[[], bool] | None = None,
    layout: Layout = Layout(),
) -> RenderResult:
    """Render ``volume`` with ``settings`` on the Dask cluster of ``client``
    (``distributed.Client``), sort-last (see the module's docstring); the same frame as
    :func:`volvis.render.render` within 1/255. The result's ``cluster`` says how the cluster
    did.

    Interactive frames, the slicer and the caps of clipping planes are cast on this machine.
    ``cancel`` is polled while the workers cast (see :func:`volvis.render.render`).

    Raises
    ------
    ClusterError
        The cluster failed the frame twice (a worker lost with its part is sent its part again
        once), has no workers, or took longer than :data:`FRAME_TIMEOUT_S`.
    FrameTooCostly, RenderCancelled
        As :func:`volvis.render.render`.
    """
    if interactive or MODES[settings.mode].merge is None:
        return render(volume, settings, interactive=interactive, cancel=cancel)
    start = time.perf_counter()
    for attempt in range(2):
        job = _Job(client, ClusterFrame(client.scheduler.address, 0), cancel, layout)
        try:
            image, samples = _frame(job, volume, settings)
            break
        except (ClusterError, RenderCancelled):
            raise
        except Exception as error:  # a lost worker, a cancelled future
            forget(client, volume)
            if attempt == 1:
                message = f"the Dask cluster could not render the frame: {error}"
                raise ClusterError(message) from error
    return RenderResult(
        image=image,
        settings=settings,
        elapsed_s=time.perf_counter() - start,
        samples=samples,
        interactive_factor=1,
        volume=weakref.ref(volume),
        cluster=job.frame,
    )


#: A movie's frames go to the workers whole when the volume (with its gradient, where the
#: frames read it) takes at most this share of a worker's memory limit.
WHOLE_FRAME_SHARE = 0.5
#: Frames in flight per worker while a movie's frames are cast whole.
FRAMES_IN_FLIGHT = 2


def frames(
    client: Any,
    volume: Volume,
    settings_of_frames: Sequence[RenderSettings],
    *,
    cancel: Callable[[], bool] | None = None,
) -> Iterator[RenderResult]:
    """The frames of ``settings_of_frames`` (a movie's) rendered on the cluster of ``client``,
    in order: cast whole by the workers in parallel (frame-parallel, :data:`FRAMES_IN_FLIGHT`
    a worker) where the volume fits a worker (:func:`fits_a_worker`), else one after the
    other, each sort-last (:func:`render_on_cluster`). ``cancel`` is polled between frames.
    """
    if not settings_of_frames:
        return
    if not fits_a_worker(client, volume, settings_of_frames[0]):
        for settings in settings_of_frames:
            if cancel is not None and cancel():
                raise RenderCancelled("render cancelled")
            yield render_on_cluster(client, volume, settings, cancel=cancel)
        return
    yield from _whole_frames(client, volume, settings_of_frames, cancel)


def fits_a_worker(client: Any, volume: Volume, settings: RenderSettings) -> bool:
    """Whether the volume, and its gradient where ``settings`` read it, take at most
    :data:`WHOLE_FRAME_SHARE` of the smallest memory limit of the cluster's workers (a worker
    without a limit has room); never where the frames read a finer level of the volume's
    pyramid than the one held here (its parts are read by the workers, sort-last)."""
    if volume.pyramid is not None and frame_pyramid_level(volume, settings) < volume.pyramid_level:
        return False
    info = client.scheduler_info(n_workers=-1)["workers"].values()
    limits = [int(worker.get("memory_limit") or 0) for worker in info]
    if not limits:
        raise ClusterError(f"the Dask cluster at {client.scheduler.address} has no workers")
    needed = volume.nbytes + (GRADIENT_BYTES_PER_VOXEL * volume.data.size
                              if reads_gradient(settings) else 0)  # fmt: skip
    smallest = min(limit for limit in limits) if all(limits) else math.inf
    return needed <= WHOLE_FRAME_SHARE * smallest


def cast_whole(volume: Volume, settings: RenderSettings) -> tuple[np.ndarray, int, float]:
    """A worker's task: one whole frame on its threads (the image, samples and seconds)."""
    from distributed import get_worker

    numba.set_num_threads(max(1, min(get_worker().state.nthreads, numba.config.NUMBA_NUM_THREADS)))
    result = render(volume, settings)
    return result.image, result.samples, result.elapsed_s


def _whole_frames(
    client: Any,
    volume: Volume,
    settings_of_frames: Sequence[RenderSettings],
    cancel: Callable[[], bool] | None,
) -> Iterator[RenderResult]:
    """Each frame cast whole by a worker that holds the whole volume (sent to every worker
    once), :data:`FRAMES_IN_FLIGHT` frames a worker at a time, yielded in order."""
    workers = len(_workers(client))
    [whole] = client.scatter([volume], broadcast=True)
    address = client.scheduler.address
    pending: deque[tuple[RenderSettings, Any, float]] = deque()
    queued = iter(settings_of_frames)
    for settings in itertools.islice(queued, FRAMES_IN_FLIGHT * workers):
        pending.append((settings, client.submit(cast_whole, whole, settings, pure=False),
                        time.perf_counter()))  # fmt: skip
    while pending:
        settings, future, sent = pending.popleft()
        _wait([future], cancel, sent + FRAME_TIMEOUT_S)
        try:
            image, samples, seconds = future.result()
        except Exception as error:
            raise ClusterError(f"the Dask cluster could not render the frame: {error}") from error
        for following in itertools.islice(queued, 1):
            pending.append((following, client.submit(cast_whole, whole, following, pure=False),
                            time.perf_counter()))  # fmt: skip
        frame = ClusterFrame(address, 1, time.perf_counter() - sent, seconds, image.nbytes,
                             whole=True)  # fmt: skip
        yield RenderResult(image=image, settings=settings, elapsed_s=time.perf_counter() - sent,
                           samples=samples, interactive_factor=1, volume=weakref.ref(volume),
                           cluster=frame)  # fmt: skip


@dataclass
class _Job:
    """A frame on its way through the cluster: the client, the record of how it goes, the
    cancel callback and the parts' layout."""

    client: Any
    frame: ClusterFrame
    cancel: Callable[[], bool] | None
    layout: Layout


def _frame(job: _Job, volume: Volume, settings: RenderSettings) -> tuple[np.ndarray, int]:
    """The RGB image and samples of a frame of ``settings`` (its halves laid over each other,
    with a cutting plane: ``engine.lay_halves``)."""
    if settings.clip.cut is not None:
        return lay_halves(volume, settings, lambda half, _index, _count: _layer(job, volume, half))
    rgba, samples = _layer(job, volume, settings)
    image = np.empty((*rgba.shape[:2], 3), dtype=np.float32)
    image[...] = background_rgb(settings)
    lay_over(rgba, image, 1.0)
    return image, samples


def _layer(job: _Job, volume: Volume, settings: RenderSettings) -> tuple[np.ndarray, int]:
    """One cast of ``settings`` on the cluster as a premultiplied RGBA layer, its caps laid on
    it here."""
    if volume.pyramid is not None:
        return _store_layer(job, volume, settings)
    height, width = settings.image.height, settings.image.width
    rays = ray_parameters(
        volume, kernel_data(volume).shape, settings.camera, width, height, settings.clip,
        jitter_world(volume, settings),
    )  # fmt: skip
    frame_bands(volume, settings, rays, 1)  # FrameTooCostly before anything is sent
    placement = _place(job.client, volume, ghost_voxels(settings), job.layout)
    job.frame.workers = len(set(placement.workers))

    def cast(rays_of: list[np.ndarray], crossings: dict[int, Crossing | None]) -> dict:
        return _cast_parts(job, placement, settings, rays_of, crossings)

    rgba, samples = sort_last(volume, settings, rays, placement.tree, placement.parts, cast)
    return rgba, samples + lay_frame_caps(volume, settings, rgba, rays, 1)


def _store_layer(job: _Job, volume: Volume, settings: RenderSettings) -> tuple[np.ndarray, int]:
    """:func:`_layer` of a volume with a pyramid: the frame's level (no coarser than the level
    held here) is cut into parts that the workers read from the store themselves, only those
    the view covers, and keep for the frames that follow (:func:`_store_placement`)."""
    pyramid = volume.pyramid
    level = min(frame_pyramid_level(volume, settings), volume.pyramid_level)
    grid = pyramid.levels[level]
    rays = level_rays(volume, settings, level)
    placement = _store_placement(job.client, volume, level, ghost_voxels(settings), job.layout)
    job.frame.workers = len(set(placement.workers))
    shape = (settings.image.height, settings.image.width)

    boxes = [(part.lower_xyz, part.upper_xyz) for part in placement.parts]
    windows = covered_windows(rays, boxes, grid.shape_zyx, shape)

    def cast(rays_of: list[np.ndarray], crossings: dict[int, Crossing | None]) -> dict:
        seen = {index: crossing for index, crossing in crossings.items() if windows[index]}
        for index in seen:
            _read_on_worker(job.client, placement, pyramid, level, index)
        results = _cast_parts(job, placement, settings, rays_of, seen) if seen else {}
        return {index: results.get(index, _NOTHING) for index in crossings}

    rgba, samples = sort_last(grid, settings, rays, placement.tree, placement.parts, cast)
    return rgba, samples + lay_held_caps(volume, settings, rgba)


#: The result of a part no ray of the frame meets (as ``cast_on_worker`` gives it).
_NOTHING = ((0, 0, 0, 0), np.zeros((0, 0, 4), np.float32), 0, 0.0)


def _store_placement(
    client: Any, volume: Volume, level: int, ghost: int, layout: Layout
) -> _Placement:
    """The parts of pyramid level ``level`` on the client's workers (in turn), none read yet
    (:func:`_read_on_worker`): at least one a worker, and as many as keep each within
    ``bricked.PART_SHARE`` of the smallest worker memory limit."""
    workers = _workers(client)
    key = (id(client), tuple(workers), ghost, layout, "store", level)
    found = _placed(client, volume, workers, key)
    if found is not None:
        return found
    grid = volume.pyramid.levels[level]
    per_voxel = part_bytes_per_voxel(volume.pyramid)
    limit = _smallest_memory_limit(client)
    count = max(layout.parts or len(workers), math.ceil(grid.voxels * per_voxel /
                                                        (PART_SHARE * limit)))  # fmt: skip
    brick = max(grid.chunk_zyx) if layout == Layout() else layout.brick_voxels
    tree, parts = parts_of(grid.shape_zyx, count, ghost, brick)
    addresses = [list(workers)[index % len(workers)] for index in range(len(parts))]
    placement = _Placement(tree, parts, addresses, [workers[a] for a in addresses], {},
                           per_voxel, limit)  # fmt: skip
    with _placement_lock:
        _placements.setdefault(volume, {})[key] = placement
    return placement


def _smallest_memory_limit(client: Any) -> float:
    """The smallest memory limit of the cluster's workers, bytes (inf where there is none)."""
    info = client.scheduler_info(n_workers=-1)["workers"].values()
    limits = [int(worker.get("memory_limit") or 0) for worker in info]
    return min(limits) if limits and all(limits) else math.inf


def _read_on_worker(client: Any, placement: _Placement, pyramid: Pyramid, level: int, index: int):
    """Have part ``index``'s worker read it from the store (once; it keeps it while the client
    holds the future), dropping that worker's least recently used parts beyond
    :data:`WHOLE_FRAME_SHARE` of its memory limit."""
    volumes, address = placement.volumes, placement.workers[index]
    if index in volumes:
        volumes[index] = volumes.pop(index)  # most recently used last
        return
    part = placement.parts[index]
    volumes[index] = client.submit(
        store_part_volume, pyramid, level, part, workers=[address], allow_other_workers=False,
        pure=False,
    )  # fmt: skip
    held = [other for other in volumes if placement.workers[other] == address]
    room = WHOLE_FRAME_SHARE * placement.limit
    while (
        len(held) > 1
        and sum(
            box_voxels(placement.parts[other].start_zyx, placement.parts[other].stop_zyx)
            * placement.bytes_per_voxel
            for other in held
        )
        > room
    ):
        del volumes[held.pop(0)]


def store_part_volume(pyramid: Pyramid, level: int, part: Part) -> Volume:
    """A worker's task: a part's voxels (with their ghost border) read from the store, one level
    of the pyramid (its value range and opacity length with it). Its result stays on the worker
    for as long as the client holds its future."""
    voxels = pyramid.region(level, part.start_zyx, part.stop_zyx)
    return Volume(voxels, pyramid.levels[level].spacing, pyramid=pyramid, pyramid_level=level)


def sort_last(
    volume: Volume,
    settings: RenderSettings,
    rays: np.ndarray,
    tree: Split,
    parts: list[Part],
    cast: Callable[[list[np.ndarray], dict[int, Crossing | None]], dict[int, tuple]],
) -> tuple[np.ndarray, int]:
    """The premultiplied RGBA layer and samples of a frame's ``rays`` merged from its
    ``parts`` (split by ``tree``); ``cast(rays_of, crossings)`` gives, by part index, the
    ``cast_on_worker`` result of each part ``crossings`` names, with its rays ``rays_of[i]``
    (and its crossing, or None). Where rays reach the early-termination threshold only across
    parts, those parts cast those pixels again, stopping where a whole frame's ray stops
    (:func:`over`)."""
    step = step_world(volume, settings)
    rays_of = [
        part_rays(rays, part.lower_xyz, part.upper_xyz, part.offset_xyz, step) for part in parts
    ]
    results = cast(rays_of, dict.fromkeys(range(len(parts))))
    order = visibility_order(tree, rays)
    shape = (settings.image.height, settings.image.width)
    how, termination = MODES[settings.mode].merge, settings.sampling.early_termination
    partials = [results[index][:2] for index in order]
    if how is not Merge.OVER:
        return merge(partials, how, shape, termination), sum(r[2] for r in results.values())
    rgba, crossings = over(partials, shape, termination)
    again = {order[n]: crossing for n, crossing in enumerate(crossings) if crossing}
    if again:
        for index, (_box, partial, taken, seconds) in cast(rays_of, again).items():
            box, first, samples, _seconds = results[index]
            patched = np.where(again[index][1][..., None], partial, first)
            results[index] = (box, patched, samples + taken, seconds)
        rgba = over([results[index][:2] for index in order], shape, termination)[0]
    return rgba, sum(result[2] for result in results.values())


def _cast_parts(
    job: _Job,
    placement: _Placement,
    settings: RenderSettings,
    rays_of: list[np.ndarray],
    crossings: dict[int, Crossing | None],
) -> dict[int, tuple]:
    """The results of ``cast_on_worker`` for the parts ``crossings`` names (with the crossing
    each casts again, or None), by part; the frame's record learns the time and bytes."""
    client, frame = job.client, job.frame
    futures = {
        index: client.submit(
            cast_on_worker, placement.volumes[index], settings, rays_of[index],
            placement.threads[index], crossing, workers=[placement.workers[index]],
            allow_other_workers=False, pure=False,
        )
        for index, crossing in crossings.items()
    }  # fmt: skip
    sent = time.perf_counter()
    _wait(list(futures.values()), job.cancel, sent + FRAME_TIMEOUT_S)
    results = dict(zip(futures, client.gather(list(futures.values())), strict=True))
    frame.cluster_s += time.perf_counter() - sent
    frame.bytes_received += sum(result[1].nbytes for result in results.values())
    frame.worker_s += max(result[3] for result in results.values())
    frame.recast_pixels += sum(int(c[1].sum()) for c in crossings.values() if c is not None)
    return results


def _wait(futures: list[Any], cancel: Callable[[], bool] | None, deadline: float) -> None:
    """Wait for ``futures`` to finish, polling ``cancel`` (the futures are cancelled and
    :class:`RenderCancelled` raised when it says so) until ``deadline`` (``perf_counter``)."""
    while not all(future.done() for future in futures):
        if cancel is not None and cancel():
            for future in futures:
                future.cancel()
            raise RenderCancelled("render cancelled")
        if time.perf_counter() > deadline:
            raise ClusterError(f"the Dask cluster took longer than {FRAME_TIMEOUT_S:g} s")
        time.sleep(_POLL_S)


#: A part's pixels whose rays stop sooner than the technique's threshold (see :func:`over`):
#: the part's box ``(top, bottom, left, right)``, which of its pixels (bool) and the opacity at
#: which each stops (float32).
Crossing = tuple[tuple[int, int, int, int], np.ndarray, np.ndarray]


def merge(
    partials: Sequence[tuple[tuple[int, int, int, int], np.ndarray]],
    how: Merge,
    shape: tuple[int, int],
    early_termination: float,
) -> np.ndarray:
    """The premultiplied float32 RGBA layer ``(H, W, 4)`` of a frame from its parts' partial
    images (each with its ``(top, bottom, left, right)`` box), front to back, merged as ``how``
    says (:class:`Merge`; :data:`Merge.OVER`: :func:`over`)."""
    if how is Merge.OVER:
        return over(partials, shape, early_termination)[0]
    return _grey(partials, how, shape)


def over(
    partials: Sequence[tuple[tuple[int, int, int, int], np.ndarray]],
    shape: tuple[int, int],
    early_termination: float,
) -> tuple[np.ndarray, list[Crossing | None]]:
    """The parts' premultiplied colour and opacity laid front to back, a pixel taking nothing
    behind the part in which it reached ``early_termination`` (1: never), and per part its
    :data:`Crossing`: the pixels where the opacity α in front of it is above 0 and below the
    threshold t and reaches t only with the part. There the part took samples past the one at
    which a whole frame's ray stops; cast again stopping at the opacity ``(t − α) / (1 − α)``,
    it gives the whole frame's pixel (None: no such pixel)."""
    out = np.zeros((*shape, 4), np.float32)
    threshold = early_termination if early_termination < 1.0 else math.inf
    crossings: list[Crossing | None] = []
    for box, partial in partials:
        top, bottom, left, right = box
        window = out[top:bottom, left:right]
        front = window[..., 3].astype(np.float64)
        alive = front < threshold
        reached = alive & (front > 0.0) & (front + (1.0 - front) * partial[..., 3] >= threshold)
        stop = ((threshold - front) / (1.0 - np.where(reached, front, 0.0))).astype(np.float32)
        crossings.append((box, reached, stop) if reached.any() else None)
        window += np.where(alive, 1.0 - front, 0.0)[..., None].astype(np.float32) * partial
    return out, crossings


def _grey(
    partials: Sequence[tuple[tuple[int, int, int, int], np.ndarray]],
    how: Merge,
    shape: tuple[int, int],
) -> np.ndarray:
    """Grey levels merged as :data:`Merge.MAX`, :data:`Merge.MIN` or :data:`Merge.MEAN` say,
    opaque where a part's ray met its sub-volume, clear elsewhere."""
    level = np.full(shape, {Merge.MAX: -math.inf, Merge.MIN: math.inf}.get(how, 0.0))
    weight = np.zeros(shape, np.float64)
    hit = np.zeros(shape, bool)
    for (top, bottom, left, right), partial in partials:
        met = partial[..., 3] > 0.0
        window = (slice(top, bottom), slice(left, right))
        values = partial[..., 0].astype(np.float64)
        if how is Merge.MAX:
            level[window] = np.where(met, np.maximum(level[window], values), level[window])
        elif how is Merge.MIN:
            level[window] = np.where(met, np.minimum(level[window], values), level[window])
        else:
            counts = np.where(met, partial[..., 1].astype(np.float64), 0.0)
            level[window] += values * counts
            weight[window] += counts
        hit[window] |= met
    if how is Merge.MEAN:
        level = np.clip(np.divide(level, weight, out=np.zeros_like(level), where=weight > 0), 0, 1)
    out = np.zeros((*shape, 4), np.float32)
    out[..., :3] = np.where(hit, level, 0.0)[..., None]
    out[..., 3] = hit
    return out


def connect(address: str | None, workers: int | None, timeout_s: float = 5.0) -> Any:
    """A ``distributed.Client`` of the scheduler at ``address`` (``tcp://HOST:PORT``), or of
    a new local cluster of ``workers`` single-threaded worker processes.

    Raises
    ------
    ClusterError
        Dask is not installed, or the scheduler did not answer within ``timeout_s``.
    """
    try:
        from distributed import Client, LocalCluster
    except ImportError as error:
        raise ClusterError(
            "rendering on a Dask cluster needs dask.distributed: pip install 'volvis[cluster]'"
        ) from error
    if address is not None:
        try:
            return Client(address, timeout=f"{timeout_s}s")
        except (OSError, TimeoutError, ValueError) as error:
            raise ClusterError(f"cannot reach the Dask scheduler at {address}: {error}") from error
    cluster = LocalCluster(
        n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0"
    )
    return Client(cluster)


__all__: list[str] = [
    "ClusterError",
    "ClusterFrame",
    "Layout",
    "Part",
    "Split",
    "cast_on_worker",
    "connect",
    "fits_a_worker",
    "forget",
    "frames",
    "merge",
    "over",
    "part_volume",
    "parts_of",
    "render_on_cluster",
    "sort_last",
    "split_volume",
    "visibility_order",
]
