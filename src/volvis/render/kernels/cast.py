"""The ray-casting loop every technique's kernel inlines.

About this technique: an image is cast block row by block row in parallel (Numba ``prange`` in
each technique's kernel, GIL released); each pixel's ray is set up from the packed camera
parameters and clipped to the volume's box, and the technique's march function turns it into a
premultiplied colour and an opacity, laid over the background here (or kept with its opacity,
for an RGBA image). For interactive frames only the centre pixel of each ``k × k`` block is
cast and its colour fills the block (specification §2.1.5), so a frame costs about ``1/k²`` of
a full one.

Each technique has a *row function*, ``x_row(image, block_row, view, grid, params) =
cast_row(image, block_row, view, grid, march_x, params)``, and a kernel written out as ``for slot
in prange(frame_slots(frame)): cast_slot(image, counts, frame, slot, grid, x_row, params)``,
where ``frame`` is a :class:`Frame` and ``view`` its :class:`View` (the arrays written stay
arguments of their own, as Numba's parallel loops did not write back to an array held in a
tuple). The march function is inlined into the
row function, which is compiled once; the parallel loop only calls it: when the march code sat
in the loop body, Numba's parfor passes compiled it twice and took 42 s instead of 18 s for
MIP. A cached kernel may call jitted functions, but must not take one as an argument, because
Numba's cache index cannot store dispatcher-typed signatures across processes.

Each ray also gets ``t_first`` from the frame's start map (``ray_starts``; a 1×1 map of −inf for
techniques without one): no sample before it can be visible, and ``inf`` means none is, so the
pixel is the background (RGB) at once, without setting up the ray or calling the march function
(on pig8 that is 70 % of the composite rays, and the call alone cost a fifth of the frame).

The rays of a part of a frame (``rays.part_rays``: a sub-volume's share of a frame cast on a
cluster) take only their part's samples of each ray (``sampling.own_part``); a march starts at
``t_first`` and ends at ``t_out`` as it is handed them.

Rays of a row are cast left to right, and each march function is handed a ``hint`` (a float)
that the march of the ray before returned (−inf for a row's first ray): neighbouring rays see
nearly the same values, so a technique may use it to guess where to start (MIP does); the
result must not depend on it.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from volvis.render.sampling import FASTMATH, own_part, parallel_rays, ray_direction, setup_ray


class View(NamedTuple):
    """What every row of a frame shares."""

    k: int
    """Block size: each k×k block of pixels shows its centre pixel's ray (1: a full frame)."""
    rays: np.ndarray
    """The rays (a one-element ``rays.RAYS`` array)."""
    starts: np.ndarray
    """float32 start map (``ray_starts``): per ray slot, the ray parameter before which nothing
    is visible (inf: the background; a 1×1 map of −inf for techniques without one)."""
    stops: np.ndarray
    """float32 stop map: per ray slot, an opacity at which the ray stops if its technique's
    own threshold has not stopped it before (a sort-last part's share of early termination,
    ``distributed``; :data:`NO_STOPS`: none)."""
    background: np.ndarray
    """float64 (r, g, b) behind the volume."""


#: Stop map of a frame whose rays stop only at their technique's own threshold.
NO_STOPS = np.full((1, 1), np.inf, dtype=np.float32)
NO_STOPS.flags.writeable = False


class Frame(NamedTuple):
    """One kernel call: block rows ``row_start .. row_stop − 1`` of a frame, on ``threads``
    threads (Numba's thread count: a kernel asking Numba for it cannot be cached), and the
    fields of its :class:`View` (flat: Numba's parallel loops take no tuple holding a tuple
    of arrays)."""

    row_start: int
    row_stop: int
    threads: int
    k: int
    rays: np.ndarray
    starts: np.ndarray
    stops: np.ndarray
    background: np.ndarray


@numba.njit(inline="always", cache=True)
def frame_slots(frame):  # pragma: no cover - compiled
    """Number of ``prange`` slots for the frame's block rows ``row_start .. row_stop - 1`` (see
    spread_row)."""
    return -(-(frame.row_stop - frame.row_start) // frame.threads) * frame.threads


@numba.njit(inline="always", cache=True)
def spread_row(slot, row_start, row_stop, threads):  # pragma: no cover - compiled
    """The block row cast in ``prange`` slot ``slot`` (``row_stop`` or beyond: none).

    ``prange`` hands each of its ``threads`` threads one contiguous run of slots; slot runs are
    mapped to every n-th row, so the threads share the costly and the cheap rows of a band
    evenly.
    """
    per_thread = -(-(row_stop - row_start) // threads)
    return row_start + (slot % per_thread) * threads + slot // per_thread


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def cast_slot(image, counts, frame, slot, grid, row, params):  # pragma: no cover - compiled
    """Cast the block row of ``prange`` slot ``slot`` (see ``spread_row``), if it has one, with
    the technique's row function ``row`` and store its samples taken in ``counts``."""
    block_row = spread_row(slot, frame.row_start, frame.row_stop, frame.threads)
    if block_row < frame.row_stop:
        view = View(frame.k, frame.rays, frame.starts, frame.stops, frame.background)
        counts[block_row] = row(image, block_row, view, grid, params)


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def cast_row(image, block_row, view, grid, march, params):  # pragma: no cover
    """Cast one row of k×k blocks of ``image`` with ``march``; returns the samples taken.

    ``march`` returns the ray's premultiplied colour and opacity; an RGB ``image`` gets it laid
    over the background, an RGBA one (four channels) gets it as it is.
    """
    k, starts, stops, background = view.k, view.starts, view.stops, view.background
    rays = view.rays[0]
    height, width, channels = image.shape
    row = min(block_row * k + k // 2, height - 1)
    parallel = parallel_rays(rays)
    direction = ray_direction(0, 0, rays)
    taken = 0
    hint = -math.inf
    start_row = min(block_row, starts.shape[0] - 1)
    last_start_col = starts.shape[1] - 1
    stop_row = min(block_row, stops.shape[0] - 1)
    last_stop_col = stops.shape[1] - 1
    for block_col in range((width + k - 1) // k):
        col = min(block_col * k + k // 2, width - 1)
        t_first = starts[start_row, min(block_col, last_start_col)]
        r, g, b, a = 0.0, 0.0, 0.0, 0.0
        if t_first != math.inf:
            ox, oy, oz, ix, iy, iz, t_in, t_out, dx, dy, dz = setup_ray(
                row, col, rays, parallel, direction
            )
            if rays.part_step != 0.0:
                ox, oy, oz, t_out, t_first = own_part(
                    ox, oy, oz, ix, iy, iz, t_in, t_out, t_first, rays
                )
            stop = stops[stop_row, min(block_col, last_stop_col)]
            r, g, b, a, samples, hint = march(
                grid, ox, oy, oz, ix, iy, iz, t_in, t_out, t_first, stop, dx, dy, dz, params, hint
            )
            taken += samples
        if channels == 3:
            rest = 1.0 - a
            r, g, b, a = (
                r + rest * background[0],
                g + rest * background[1],
                b + rest * background[2],
                1.0,
            )
        for fill_row in range(block_row * k, min(block_row * k + k, height)):
            for fill_col in range(block_col * k, min(block_col * k + k, width)):
                image[fill_row, fill_col, 0] = r
                image[fill_row, fill_col, 1] = g
                image[fill_row, fill_col, 2] = b
                if channels == 4:
                    image[fill_row, fill_col, 3] = a
    return taken
