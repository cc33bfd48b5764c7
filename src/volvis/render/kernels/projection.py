"""Projections along the ray: maximum (MIP), minimum (MinIP) and mean (X-ray-like average).

About this technique (specification §2.1.3): every ray keeps the largest (smallest, or the mean)
of its trilinear samples inside the volume; the pixel is grey ``(v − low) / (high − low)`` for the
value window, or the background where the ray misses the volume. MIP rays jump over blocks
whose largest value cannot beat the ray's maximum so far (MinIP: whose smallest cannot go below
its minimum), which leaves the result unchanged.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from volvis.render.kernels.cast import cast_row, cast_slot, frame_slots
from volvis.render.kernels.common import grey
from volvis.render.sampling import (
    FASTMATH,
    first_sample,
    inner_cell,
    leap,
    octant,
    reciprocals,
    sample_count,
    samples_before,
    trilinear_cell,
    trilinear_in,
    walk_block,
    walk_next,
    walk_start,
)


class ProjectionParams(NamedTuple):
    """What a MIP or MinIP march reads besides the voxels (built by ``arguments``); MinIP
    maximises ``−value``, so its bounds and thresholds are negated."""

    step: float
    """Distance between samples, world units."""
    window_low: float
    window_scale: float
    """1 / (window high − window low)."""
    bounds: np.ndarray
    """Per block, the largest ``sign · value`` of its cells."""
    leaps: np.ndarray
    """Leap maps ``[octant, level, bz, by, bx]``: per value threshold (level), the leap
    distances of the blocks whose bound is at most the threshold."""
    level_low: float
    """The lowest threshold (value units)."""
    level_scale: float
    """Thresholds per value unit."""
    shift: int
    """Blocks are ``2**shift`` cells a side."""
    guess_margin: float
    """A ray guesses its result as the previous ray's less this (value units)."""


class MeanParams(NamedTuple):
    """What an average march reads besides the voxels."""

    step: float
    window_low: float
    window_scale: float
    partial: bool = False
    """Return the unclipped ``(mean − low) / (high − low)`` and the sample count (as red and
    green) of the ray's samples, for a part of a frame whose parts' means are merged."""


@numba.njit(cache=True, fastmath=FASTMATH)
def _extreme(
    grid, ox, oy, oz, ix, iy, iz, t_in, t_out, t_first, params, sign, hint
):  # pragma: no cover - compiled
    """Largest of ``sign * value`` along the ray from the sample ``first_sample`` picks for
    ``t_first``, its sample count and the samples taken.

    ``hint`` (the previous ray's result) gives a guess of the result, lowered by a margin; a
    first pass samples only the blocks whose bound exceeds the guess. If the largest value it
    finds reaches the guess, no block passed over could have beaten it, so it is the result;
    else a second pass, starting from what the first found, takes every block that can beat it.
    """
    n = sample_count(t_in, t_out, params.step)
    if n == 0:
        return -math.inf, n, 0
    first = first_sample(t_first, t_in, 1.0 / params.step)
    guess = sign * hint - params.guess_margin
    rx, ry, rz = reciprocals(ix, iy, iz)
    ray = (ox, oy, oz, ix, iy, iz, rx, ry, rz, t_in, n, first)
    leaps = params.leaps[octant(ix, iy, iz)]
    best, taken = _extreme_pass(grid, ray, params, leaps, sign, -math.inf, guess)
    if best < guess:
        best, more = _extreme_pass(grid, ray, params, leaps, sign, best, -math.inf)
        taken += more
    return sign * best, n, taken


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def _extreme_pass(grid, ray, params, leaps, sign, best, floor):  # pragma: no cover - compiled
    """Raise ``best`` to the largest ``sign * value`` in the blocks whose bound exceeds
    ``max(best, floor)``, passing over the others (leaping where the leap map of the highest
    threshold below that, ``leaps`` of the ray's octant, says a whole cube of blocks can be passed
    over); returns it and the samples taken."""
    step, blocks, shift = params.step, params.bounds, params.shift
    level_low, level_scale = params.level_low, params.level_scale
    ox, oy, oz, ix, iy, iz, rx, ry, rz, t_in, n, s = ray
    nx, ny, nz = grid.nx, grid.ny, grid.nz
    inv_step = 1.0 / step
    levels = leaps.shape[0]
    taken = 0
    t_start = t_in + s * step
    walk = walk_start(ox, oy, oz, ix, iy, iz, rx, ry, rz, t_start, nx, ny, nz, shift)
    bound = max(best, floor)
    level = min(int((bound - level_low) * level_scale), levels - 1)
    while s < n:
        bz, by, bx, t_exit = walk_block(walk, blocks.shape)
        if blocks[bz, by, bx] <= bound:
            if level >= 0 and leaps[level, bz, by, bx] > 1:
                distance = leaps[level, bz, by, bx]
                s_leap = leap(
                    bx, by, bz, distance, ox, oy, oz, rx, ry, rz, t_in, inv_step, n, shift
                )
                if s_leap > s:
                    s = s_leap
                    t = t_in + s * step
                    walk = walk_start(ox, oy, oz, ix, iy, iz, rx, ry, rz, t, nx, ny, nz, shift)
                    continue
            s = max(s, samples_before(t_exit, t_in, inv_step, n))
            walk = walk_next(walk)
            continue
        s_end = samples_before(t_exit, t_in, inv_step, n)
        walk = walk_next(walk)
        if s_end > s:
            taken += s_end - s
            best = _segment_extreme(grid, ray, step, s, s_end, sign, best)
            s = s_end
            bound = max(best, floor)
            level = min(int((bound - level_low) * level_scale), levels - 1)
    return best, taken


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def _segment_extreme(grid, ray, step, s, s_end, sign, best):  # pragma: no cover - compiled
    """``best`` raised to the largest ``sign * value`` of samples ``s .. s_end − 1`` (the voxel
    type chosen once per segment: this loop is the whole cost of a projection)."""
    kind, raw = grid.kind, grid.raw
    if kind == 0:
        return _segment_extreme_in((raw, np.uint8(0)), grid, ray, step, s, s_end, sign, best)
    if kind == 1:
        return _segment_extreme_in((raw, np.int16(0)), grid, ray, step, s, s_end, sign, best)
    if kind == 2:
        return _segment_extreme_in((raw, np.uint16(0)), grid, ray, step, s, s_end, sign, best)
    if kind == 3:
        return _segment_extreme_in((raw, np.float32(0)), grid, ray, step, s, s_end, sign, best)
    return _segment_extreme_in((raw, np.float64(0)), grid, ray, step, s, s_end, sign, best)


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def _segment_extreme_in(voxels, grid, ray, step, s, s_end, sign, best):  # pragma: no cover
    """``_segment_extreme`` reading ``voxels`` (see ``trilinear_in``)."""
    ox, oy, oz, ix, iy, iz, _rx, _ry, _rz, t_in, _n, _first = ray
    nx, ny, nz = grid.nx, grid.ny, grid.nz
    t = t_in + s * step
    x, y, z = ox + t * ix, oy + t * iy, oz + t * iz
    ex, ey, ez = ix * step, iy * step, iz * step
    for _ in range(s, s_end):
        x0, a = inner_cell(x, nx)
        y0, b = inner_cell(y, ny)
        z0, c = inner_cell(z, nz)
        best = max(best, sign * trilinear_in(voxels, grid, x0, y0, z0, a, b, c))
        x += ex
        y += ey
        z += ez
    return best


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def march_maximum(
    grid, ox, oy, oz, ix, iy, iz, t_in, t_out, t_first, stop, dx, dy, dz, params, hint
):  # pragma: no cover
    """MIP of one ray; ``params`` is a :class:`ProjectionParams`."""
    value, n, taken = _extreme(
        grid, ox, oy, oz, ix, iy, iz, t_in, t_out, t_first, params, 1.0, hint
    )
    return _grey_or_clear(value, n, taken, params, hint)


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def march_minimum(
    grid, ox, oy, oz, ix, iy, iz, t_in, t_out, t_first, stop, dx, dy, dz, params, hint
):  # pragma: no cover
    """MinIP of one ray; ``params`` is a :class:`ProjectionParams` of negated values."""
    value, n, taken = _extreme(
        grid, ox, oy, oz, ix, iy, iz, t_in, t_out, t_first, params, -1.0, hint
    )
    return _grey_or_clear(value, n, taken, params, hint)


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def _grey_or_clear(value, n, taken, params, hint):  # pragma: no cover - compiled
    """The grey pixel of a projection (clear on a miss) and the hint for the next ray (``value``;
    kept on a miss)."""
    if n == 0:
        return 0.0, 0.0, 0.0, 0.0, 0, hint
    level = grey(value, params.window_low, params.window_scale)
    return level, level, level, 1.0, taken, value


@numba.njit(cache=True, fastmath=FASTMATH)
def march_mean(
    grid, ox, oy, oz, ix, iy, iz, t_in, t_out, t_first, stop, dx, dy, dz, params, hint
):  # pragma: no cover
    """Average of one ray from the sample ``first_sample`` picks for ``t_first``; ``params``
    is a :class:`MeanParams`."""
    step, low, scale, partial = params
    nx, ny, nz = grid.nx, grid.ny, grid.nz
    n = sample_count(t_in, t_out, step)
    first = first_sample(t_first, t_in, 1.0 / step)
    if n <= first:
        return 0.0, 0.0, 0.0, 0.0, 0, hint
    total = 0.0
    t = t_in + first * step
    x, y, z = ox + t * ix, oy + t * iy, oz + t * iz
    for _ in range(first, n):
        x0, a = inner_cell(x, nx)
        y0, b = inner_cell(y, ny)
        z0, c = inner_cell(z, nz)
        total += trilinear_cell(grid, x0, y0, z0, a, b, c)
        x += ix * step
        y += iy * step
        z += iz * step
    count = n - first
    if partial:
        return (total / count - low) * scale, float(count), 0.0, 1.0, count, hint
    level = grey(total / count, low, scale)
    return level, level, level, 1.0, count, hint


@numba.njit(cache=True, fastmath=FASTMATH)
def maximum_row(image, block_row, view, grid, params):  # pragma: no cover - compiled
    """MIP: casts one block row (see ``cast_row``)."""
    return cast_row(image, block_row, view, grid, march_maximum, params)


@numba.njit(parallel=True, nogil=True, cache=True, fastmath=FASTMATH)
def maximum_kernel(image, counts, frame, grid, params):  # pragma: no cover
    """MIP kernel: casts the block rows of ``frame`` (see ``cast_slot``)."""
    for slot in numba.prange(frame_slots(frame)):
        cast_slot(image, counts, frame, slot, grid, maximum_row, params)


@numba.njit(cache=True, fastmath=FASTMATH)
def minimum_row(image, block_row, view, grid, params):  # pragma: no cover - compiled
    """MinIP: casts one block row (see ``cast_row``)."""
    return cast_row(image, block_row, view, grid, march_minimum, params)


@numba.njit(parallel=True, nogil=True, cache=True, fastmath=FASTMATH)
def minimum_kernel(image, counts, frame, grid, params):  # pragma: no cover
    """MinIP kernel: casts the block rows of ``frame`` (see ``cast_slot``)."""
    for slot in numba.prange(frame_slots(frame)):
        cast_slot(image, counts, frame, slot, grid, minimum_row, params)


@numba.njit(cache=True, fastmath=FASTMATH)
def mean_row(image, block_row, view, grid, params):  # pragma: no cover - compiled
    """Average: casts one block row (see ``cast_row``)."""
    return cast_row(image, block_row, view, grid, march_mean, params)


@numba.njit(parallel=True, nogil=True, cache=True, fastmath=FASTMATH)
def mean_kernel(image, counts, frame, grid, params):  # pragma: no cover
    """Average kernel: casts the block rows of ``frame`` (see ``cast_slot``)."""
    for slot in numba.prange(frame_slots(frame)):
        cast_slot(image, counts, frame, slot, grid, mean_row, params)
