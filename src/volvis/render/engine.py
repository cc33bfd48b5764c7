"""``render(volume, settings)``: the pure entry point of the renderer."""

from __future__ import annotations

import time
import weakref
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numba
import numpy as np

from volvis.model.scene import Scene, VolumeReference, png_with_scene
from volvis.model.settings import CapStyle, ClipPlane, RenderSettings
from volvis.model.volume import Volume
from volvis.render.arguments import START_SHIFT, background_rgb, cap_arguments, jitter_world
from volvis.render.bands import FrameTooCostly, frame_bands
from volvis.render.build import current_build
from volvis.render.caps import capped_planes
from volvis.render.cut import frame_parts, front_first, halves
from volvis.render.derived import kernel_data
from volvis.render.kernels.cast import NO_STOPS, Frame
from volvis.render.kernels.layers import lay_over
from volvis.render.kernels.rgba8 import fill_rgba8
from volvis.render.kernels.slicer import slice_kernel
from volvis.render.levels import MAX_LEVEL, at_level, interactive_level, level_volume
from volvis.render.ray_starts import NO_STARTS, ray_starts
from volvis.render.rays import local_rays, ray_parameters
from volvis.render.registry import MODES, Merge
from volvis.render.sampling import Grid, grid_of

if TYPE_CHECKING:
    from volvis.render.bricked import BrickFrame
    from volvis.render.distributed import ClusterFrame

__all__ = ["FrameTooCostly", "RenderCancelled", "RenderResult", "kernel_ready", "render"]


class RenderCancelled(Exception):
    """Raised by :func:`render` when its ``cancel`` callback asked it to stop."""


@dataclass(frozen=True, eq=False)
class RenderResult:
    """One rendered frame.

    Attributes
    ----------
    image
        float32 ``(H, W, 3)`` RGB in [0, 1].
    settings
        The settings it was rendered with.
    elapsed_s
        Wall-clock seconds spent in :func:`render`.
    samples
        Number of ray samples taken (skipped empty space not counted).
    interactive_factor
        Block size k of the frame (1 for a full-resolution frame).
    level
        Level of detail read: 0 the full resolution, L a volume of blocks of ``2**L`` voxels
        (``volvis.render.levels``; interactive frames only).
    reference
        The volume the frame shows as a scene names it, where whoever rendered it knows better
        than :meth:`VolumeReference.of` the rendered volume (see :meth:`scene`).
    volume
        A weak reference to the rendered volume (the result does not keep it alive).
    cluster
        How the Dask cluster that cast the frame did (``distributed.ClusterFrame``: where,
        on how many workers, how long); None for a frame cast in this process.
    bricks
        The pyramid level the frame read in bricks and what it read
        (``bricked.BrickFrame``); None for a frame of the voxels held in memory.
    """

    image: np.ndarray
    settings: RenderSettings
    elapsed_s: float
    samples: int
    interactive_factor: int
    level: int = 0
    reference: VolumeReference | None = field(default=None, repr=False)
    volume: Callable[[], Volume | None] = field(default=lambda: None, repr=False)
    cluster: ClusterFrame | None = None
    bricks: BrickFrame | None = None

    def rgba8(self) -> np.ndarray:
        """The image as uint8 ``(H, W, 4)`` RGBA: each channel clipped to [0, 1], times 255 in
        float32, rounded half to even (as ``np.rint``); alpha 255."""
        height, width, _ = self.image.shape
        out = np.empty((height, width, 4), dtype=np.uint8)
        fill_rgba8(self.image, out)
        return out

    def scene(self) -> Scene | None:
        """The frame's scene (its volume's reference, settings and this build): the reference
        given, else that of the volume read from a file (its digest computed now, if the volume
        is still alive); None for a volume built in memory."""
        volume = self.volume()
        reference = self.reference
        if reference is None and volume is not None:
            reference = VolumeReference.of(volume)
        if reference is None:
            return None
        return Scene(volume=reference, settings=self.settings, build=current_build())

    def _repr_png_(self) -> bytes | None:
        """PNG bytes of the frame carrying its scene where the volume's reference is known, for
        IPython's rich display (a notebook shows the picture); None, so the text is shown,
        before ``volvis.io`` (the PNG writer) was imported."""
        return png_with_scene(self.rgba8(), self.scene())


def kernel_ready(volume: Volume, settings: RenderSettings) -> bool:
    """Whether the kernels of the frame (``settings.mode``'s, the front half's with a cutting
    plane, the slicer's for caps) are loaded in this process (one kernel reads every voxel
    type); if not, the next such frame first loads them from Numba's cache or compiles them (a
    compile takes seconds), so a front end can say so."""
    return all(kernel.signatures for kernel in frame_kernels(volume, settings))


def kernel_cached(volume: Volume, settings: RenderSettings) -> bool:
    """Whether the kernels of the frame are loaded or in the on-disk cache (loading takes a
    fraction of a second; else they must be compiled)."""
    return all(
        kernel.signatures or kernel._cache._cache_file._load_index()
        for kernel in frame_kernels(volume, settings)
    )


def frame_kernels(volume: Volume, settings: RenderSettings) -> list[Callable[..., None]]:
    """The kernels a frame of ``settings`` calls: its techniques', the slicer's for caps, and
    the layering of a cut's halves and of caps."""
    parts = frame_parts(settings)
    kernels = [MODES[part.mode].kernel for part in parts]
    rays = ray_parameters(volume, kernel_data(volume).shape, settings.camera, 1, 1)
    capped = any(capped_planes(volume, part, rays) for part in parts)
    if capped:
        kernels.append(slice_kernel)
    if capped or settings.clip.cut is not None:
        kernels.append(lay_over)
    return kernels


def render(
    volume: Volume,
    settings: RenderSettings,
    *,
    progress: Callable[[float], None] | None = None,
    cancel: Callable[[], bool] | None = None,
    interactive: bool = False,
    level: int | None = None,
    cluster: Any = None,
) -> RenderResult:
    """Render ``volume`` with ``settings``.

    Parameters
    ----------
    volume
        The volume to show.
    settings
        Mode, camera, image, sampling, transfer functions, shading.
    progress
        Called with the fraction of rows done after each band of rows.
    cancel
        Polled before each band; when it returns True, :class:`RenderCancelled` is raised.
        Bands are sized to the frame's estimated cost, so that a costly frame (a fine step, a
        large image) polls it every 100 ms or so (``volvis.render.bands``).
    interactive
        Cast only every k-th pixel (k = ``settings.sampling.interactive_factor``) and fill its
        k×k block, for fast frames while the user drags.
    level
        The level of detail to read (``volvis.render.levels``): 0 the full resolution; None
        (the default) the coarsest whose voxels are no wider on screen than the frame's blocks
        (:func:`frame_level`: 0 for a full frame).
    cluster
        A ``distributed.Client``: cast the frame on its Dask cluster, sort-last
        (``volvis.render.distributed``; ``progress`` hears of the whole frame only, ``level``
        does not apply).

    Returns
    -------
    RenderResult
        The image and how it was made.

    Raises
    ------
    FrameTooCostly
        The frame is estimated at more samples than ``bands.MAX_FRAME_SAMPLES`` (nothing is
        cast; the message names the settings to change).
    RenderCancelled
        ``cancel`` returned True.
    ValueError
        ``level`` is not one the frame can read.
    """
    if cluster is not None:
        from volvis.render.distributed import render_on_cluster  # it builds on this module

        frame = render_on_cluster(cluster, volume, settings, interactive=interactive, cancel=cancel)
        if progress is not None:
            progress(1.0)
        return frame
    start = time.perf_counter()
    if not interactive and volume.pyramid is not None and MODES[settings.mode].merge is not None:
        from volvis.render.bricked import render_bricked  # it builds on this module
        from volvis.render.pyramid_view import frame_pyramid_level

        pyramid_level = frame_pyramid_level(volume, settings)
        if pyramid_level < volume.pyramid_level:
            image, samples, bricks = render_bricked(
                volume, settings, pyramid_level, progress, cancel
            )
            return RenderResult(
                image=image, settings=settings, elapsed_s=time.perf_counter() - start,
                samples=samples, interactive_factor=1, volume=weakref.ref(volume),
                bricks=bricks,
            )  # fmt: skip
    k = settings.sampling.interactive_factor if interactive else 1
    shape = (settings.image.height, settings.image.width)
    level = frame_level(volume, settings, k) if level is None else _checked_level(settings, level)
    if settings.clip.cut is None:
        image = np.empty((*shape, 3), dtype=np.float32)
        samples = _cast(volume, settings, k, image, progress, cancel, level)
    else:
        image, samples = _cast_halves(volume, settings, k, progress, cancel)
    return RenderResult(
        image=image,
        settings=settings,
        elapsed_s=time.perf_counter() - start,
        samples=samples,
        interactive_factor=k,
        level=level,
        volume=weakref.ref(volume),
    )


def frame_level(volume: Volume, settings: RenderSettings, k: int) -> int:
    """The level of detail a frame of k × k blocks reads (``levels.interactive_level``): 0
    for a full frame, for techniques without coarser levels (``ModeEntry.detail``) and for
    frames with clipping planes or a cut (their faces and caps are placed in full-resolution
    voxels)."""
    return interactive_level(volume, settings, k) if _has_levels(settings) else 0


def _has_levels(settings: RenderSettings) -> bool:
    clip = settings.clip
    return MODES[settings.mode].detail is not None and not clip.planes and clip.cut is None


def _checked_level(settings: RenderSettings, level: int) -> int:
    """``level``, if a frame of ``settings`` can read it (see :func:`frame_level`)."""
    coarsest = MAX_LEVEL if _has_levels(settings) else 0
    if 0 <= level <= coarsest:
        return level
    raise ValueError(
        f"this {settings.mode.value} frame reads levels of detail 0 … {coarsest}, not {level}"
    )


def _cast_halves(
    volume: Volume,
    settings: RenderSettings,
    k: int,
    progress: Callable[[float], None] | None,
    cancel: Callable[[], bool] | None,
) -> tuple[np.ndarray, int]:
    """The RGB image and samples of a frame with a cutting plane (see :func:`lay_halves`)."""
    height, width = settings.image.height, settings.image.width

    def cast_half(half: RenderSettings, index: int, count: int) -> tuple[np.ndarray, int]:
        rgba = np.empty((height, width, 4), dtype=np.float32)  # every pixel is cast
        shared = None if progress is None else _share(progress, index, count)
        return rgba, _cast(volume, half, k, rgba, shared, cancel)

    return lay_halves(volume, settings, cast_half)


def lay_halves(
    volume: Volume,
    settings: RenderSettings,
    cast_half: Callable[[RenderSettings, int, int], tuple[np.ndarray, int]],
) -> tuple[np.ndarray, int]:
    """The RGB image and samples of a frame with a cutting plane (``volvis.render.cut``): each
    half cast by ``cast_half(half, index, count)`` into a premultiplied RGBA layer (with its
    samples) and laid over what is behind it, the far half first (a hidden front half costs
    nothing)."""
    height, width = settings.image.height, settings.image.width
    image = np.empty((height, width, 3), dtype=np.float32)
    image[...] = background_rgb(settings)
    front, back = halves(settings)
    far_first = [(back, 1.0), (front, settings.clip.cut.front.opacity)]
    if not front_first(volume, settings):
        far_first.reverse()
    samples = 0
    for index, (half, opacity) in enumerate(far_first):
        if half is None:
            continue
        rgba, taken = cast_half(half, index, len(far_first))
        samples += taken
        lay_over(rgba, image, opacity)
    return image, samples


def _share(progress: Callable[[float], None], part: int, parts: int) -> Callable[[float], None]:
    """``progress`` for part ``part`` of ``parts`` equal parts of a frame."""
    return lambda fraction: progress((part + fraction) / parts)


def _cast(
    volume: Volume,
    settings: RenderSettings,
    k: int,
    image: np.ndarray,
    progress: Callable[[float], None] | None,
    cancel: Callable[[], bool] | None,
    level: int = 0,
) -> int:
    """Cast the frame of ``settings`` at block size ``k`` and level of detail ``level`` into
    ``image`` (RGB over the background, or premultiplied RGBA) and lay its caps; returns the
    samples taken."""
    height, width = image.shape[:2]
    data = kernel_data(volume)
    jitter = jitter_world(volume, settings)
    rays = ray_parameters(volume, data.shape, settings.camera, width, height, settings.clip, jitter)
    if level:
        volume = level_volume(volume, level, MODES[settings.mode].detail)
        rays = at_level(rays, level)
    bands = frame_bands(volume, settings, rays, k)
    samples = _cast_rays(volume, settings, k, image, rays, bands, progress, cancel)
    return samples + lay_frame_caps(volume, settings, image, rays, k)


def lay_frame_caps(
    volume: Volume, settings: RenderSettings, image: np.ndarray, rays: np.ndarray, k: int
) -> int:
    """Lay the caps a frame of ``settings`` with ``rays`` (block size ``k``) draws
    (``capped_planes``) over ``image`` (RGB, or premultiplied RGBA); returns the samples
    taken."""
    caps = capped_planes(volume, settings, rays)
    if not caps:
        return 0
    block_rows = -(-image.shape[0] // k)
    background = background_rgb(settings)
    frame = Frame(0, block_rows, numba.get_num_threads(), k, rays, NO_STARTS, NO_STOPS, background)
    return _lay_caps(volume, settings, caps, frame, grid_of(kernel_data(volume)), image)


def cast_part(
    volume: Volume,
    settings: RenderSettings,
    rays: np.ndarray,
    only: np.ndarray | None = None,
    stops: np.ndarray = NO_STOPS,
    rows: tuple[int, int] | None = None,
) -> tuple[np.ndarray, int]:
    """One part of a frame cast over a sub-volume (``rays.part_rays``), as a cluster's worker
    casts it: the float32 ``(H, W, 4)`` partial image that the technique's ``ModeEntry.merge``
    combines with the other parts' (premultiplied RGBA; for the average, the unclipped windowed
    mean and the sample count) and the samples taken. ``volume`` is the sub-volume, with the
    whole volume's value range (``volvis.render.distributed``); no caps are laid.

    ``only`` (bool ``(H, W)``) casts those pixels only (the others are clear); ``stops``
    (float32 ``(H, W)``, ``cast.View.stops``) stops each pixel's ray at that opacity too;
    ``rows`` (``(top, bottom)``) casts those rows only (the others are left undefined).
    """
    height, width = settings.image.height, settings.image.width
    image = np.empty((height, width, 4), dtype=np.float32)
    bands = [rows or (0, height)]
    samples = _cast_rays(volume, settings, 1, image, rays, bands, None, None, only, stops)
    return image, samples


def _cast_rays(
    volume: Volume,
    settings: RenderSettings,
    k: int,
    image: np.ndarray,
    rays: np.ndarray,
    bands: list[tuple[int, int]],
    progress: Callable[[float], None] | None,
    cancel: Callable[[], bool] | None,
    only: np.ndarray | None = None,
    stops: np.ndarray = NO_STOPS,
) -> int:
    """Cast ``rays`` over ``volume`` into ``image``, band of block rows by band (the ray slots
    of ``only`` alone, if given, each stopping at its ``stops`` opacity too); returns the
    samples taken."""
    entry = MODES[settings.mode]
    height, width = image.shape[:2]
    data = kernel_data(volume)
    grid = grid_of(data)
    params = entry.arguments(volume, settings, entry.gradient_of(volume, settings))
    is_part = rays[0]["part_step"] != 0.0
    if is_part and entry.merge is Merge.MEAN:
        params = params._replace(partial=True)
    starts = NO_STARTS
    if entry.start_blocks is not None:
        blocks = entry.start_blocks(volume, settings)
        placed = local_rays(rays) if is_part else rays
        starts = ray_starts(blocks, START_SHIFT, data.shape, placed, k, width, height)
    if only is not None:
        starts = np.where(only, np.broadcast_to(starts, only.shape), np.float32(np.inf))
    block_rows = -(-height // k)
    counts = np.zeros(block_rows, dtype=np.int64)
    threads = numba.get_num_threads()
    background = background_rgb(settings)
    for row_start, row_stop in bands:
        if cancel is not None and cancel():
            raise RenderCancelled("render cancelled")
        frame = Frame(row_start, row_stop, threads, k, rays, starts, stops, background)
        entry.kernel(image, counts, frame, grid, params)
        if progress is not None:
            progress(row_stop / block_rows)
    return int(counts.sum())


def _lay_caps(
    volume: Volume,
    settings: RenderSettings,
    caps: tuple[ClipPlane, ...],
    frame: Frame,
    grid: Grid,
    image: np.ndarray,
) -> int:
    """Lay the caps of the clipping planes ``caps`` over ``image`` (``volvis.render.caps``),
    cast as ``frame`` (every block row) from the voxels ``grid``; returns the samples taken."""
    counts = np.zeros(frame.row_stop, dtype=np.int64)
    cap = np.empty((*image.shape[:2], 4), dtype=np.float32)
    samples = 0
    for plane in caps:
        params = cap_arguments(volume, settings, plane, settings.clip.cap is CapStyle.TF)
        slice_kernel(cap, counts, frame, grid, params)
        samples += int(counts.sum())
        lay_over(cap, image, 1.0)
    return samples
