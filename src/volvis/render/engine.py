"""``render(volume, settings)``: the pure entry point of the renderer."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numba
import numpy as np

from volvis.model.settings import RenderSettings
from volvis.model.volume import Volume
from volvis.render.arguments import START_SHIFT, background_rgb
from volvis.render.bands import FrameTooCostly, frame_bands
from volvis.render.derived import kernel_data
from volvis.render.kernels.cast import Frame
from volvis.render.kernels.rgba8 import fill_rgba8
from volvis.render.ray_starts import NO_STARTS, ray_starts
from volvis.render.rays import ray_parameters
from volvis.render.registry import MODES
from volvis.render.sampling import grid_of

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
    """

    image: np.ndarray
    settings: RenderSettings
    elapsed_s: float
    samples: int
    interactive_factor: int

    def rgba8(self) -> np.ndarray:
        """The image as uint8 ``(H, W, 4)`` RGBA: each channel clipped to [0, 1], times 255 in
        float32, rounded half to even (as ``np.rint``); alpha 255."""
        height, width, _ = self.image.shape
        out = np.empty((height, width, 4), dtype=np.uint8)
        fill_rgba8(self.image, out)
        return out


def kernel_ready(volume: Volume, settings: RenderSettings) -> bool:
    """Whether the kernel of ``settings.mode`` is loaded in this process (one kernel reads every
    voxel type); if not, the next such frame first loads it from Numba's cache or compiles it
    (a compile takes seconds), so a front end can say so."""
    return bool(MODES[settings.mode].kernel.signatures)


def kernel_cached(volume: Volume, settings: RenderSettings) -> bool:
    """Whether the kernel of ``settings.mode`` is loaded or in the on-disk cache (loading it
    takes a fraction of a second; else it must be compiled)."""
    kernel = MODES[settings.mode].kernel
    return kernel_ready(volume, settings) or bool(kernel._cache._cache_file._load_index())


def render(
    volume: Volume,
    settings: RenderSettings,
    *,
    progress: Callable[[float], None] | None = None,
    cancel: Callable[[], bool] | None = None,
    interactive: bool = False,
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
    """
    start = time.perf_counter()
    entry = MODES[settings.mode]
    k = settings.sampling.interactive_factor if interactive else 1
    width, height = settings.image.width, settings.image.height
    data = kernel_data(volume)
    grid = grid_of(data)
    rays = ray_parameters(volume, data.shape, settings.camera, width, height, settings.clip)
    bands = frame_bands(volume, settings, rays, k)
    params = entry.arguments(volume, settings, entry.gradient_of(volume, settings))
    starts = NO_STARTS
    if entry.start_blocks is not None:
        blocks = entry.start_blocks(volume, settings)
        starts = ray_starts(blocks, START_SHIFT, data.shape, rays, k, width, height)
    image = np.empty((height, width, 3), dtype=np.float32)
    block_rows = -(-height // k)
    counts = np.zeros(block_rows, dtype=np.int64)
    threads = numba.get_num_threads()
    background = background_rgb(settings)
    for row_start, row_stop in bands:
        if cancel is not None and cancel():
            raise RenderCancelled("render cancelled")
        frame = Frame(row_start, row_stop, threads, k, rays, starts, background)
        entry.kernel(image, counts, frame, grid, params)
        if progress is not None:
            progress(row_stop / block_rows)
    return RenderResult(
        image=image,
        settings=settings,
        elapsed_s=time.perf_counter() - start,
        samples=int(counts.sum()),
        interactive_factor=k,
    )
