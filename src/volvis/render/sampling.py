"""Shared Numba helpers: ray setup and box clipping, trilinear interpolation, block walking.

About this technique: a ray ``p(t) = o + t·d`` (t in world units along the unit direction) is
clipped to the box of voxel centres by the slab test in index space; samples sit at
``t_in + k·step``. Values between voxel centres are found by trilinear interpolation of the
eight neighbours (specification §2.1.1). Empty-space skipping walks a ray block by block
(blocks of ``2**shift`` cells, a 3-D DDA in the manner of Amanatides & Woo): a block that cannot
change the ray's result is passed over whole, the samples of the others are taken in a tight
loop; where a whole cube of blocks around the ray can be skipped (a Chebyshev distance map on
the block grid says how large), the ray leaps to the cube's far side in one step. The blocks'
value ranges include the rim voxels their cells touch, so a sample on a block face is covered
either way.
"""

from __future__ import annotations

import math

import numba
import numpy as np

EPSILON = 1e-9

#: LLVM fast-math flags for every kernel: reassociation and contraction, but infinities and NaNs
#: keep their meaning (the slab test relies on them).
FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def setup_ray(row, col, rp, nx, ny, nz):  # pragma: no cover - compiled
    """Index-space origin and direction of the pixel's ray and its [t_in, t_out] inside the box."""
    dx = rp[9] + col * rp[12] + row * rp[15]
    dy = rp[10] + col * rp[13] + row * rp[16]
    dz = rp[11] + col * rp[14] + row * rp[17]
    norm = math.sqrt(dx * dx + dy * dy + dz * dz)
    dx /= norm
    dy /= norm
    dz /= norm
    ox = (rp[0] + col * rp[3] + row * rp[6]) * rp[18] + rp[21]
    oy = (rp[1] + col * rp[4] + row * rp[7]) * rp[19] + rp[22]
    oz = (rp[2] + col * rp[5] + row * rp[8]) * rp[20] + rp[23]
    ix = dx * rp[18]
    iy = dy * rp[19]
    iz = dz * rp[20]
    t_in = rp[24]
    t_out = math.inf
    t_in, t_out = _slab(ox, ix, nx - 1.0, t_in, t_out)
    t_in, t_out = _slab(oy, iy, ny - 1.0, t_in, t_out)
    t_in, t_out = _slab(oz, iz, nz - 1.0, t_in, t_out)
    return ox, oy, oz, ix, iy, iz, t_in, t_out, dx, dy, dz


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def _slab(origin, direction, upper, t_in, t_out):  # pragma: no cover - compiled
    if abs(direction) < EPSILON:
        if origin < -EPSILON or origin > upper + EPSILON:
            return math.inf, -math.inf
        return t_in, t_out
    t0 = (0.0 - origin) / direction
    t1 = (upper - origin) / direction
    if t0 > t1:
        t0, t1 = t1, t0
    return max(t_in, t0), min(t_out, t1)


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def sample_count(t_in, t_out, step):  # pragma: no cover - compiled
    """Number of samples ``t_in + k·step`` with ``t <= t_out`` (0 if the ray misses)."""
    if not t_out >= t_in:
        return 0
    return int(math.floor((t_out - t_in) / step + 1e-6)) + 1


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def cell(position, n):  # pragma: no cover - compiled
    """Lower corner index and weight of the cell holding ``position``, clamped into [0, n − 1].

    Needs ``n >= 2`` (the engine widens single-voxel axes).
    """
    clamped = min(max(position, 0.0), n - 1.0)
    i = min(int(clamped), n - 2)
    return i, clamped - i


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def trilinear(data, x, y, z):  # pragma: no cover - compiled
    """Trilinearly interpolated value of ``data[z, y, x]`` at index position (x, y, z)."""
    nz, ny, nx = data.shape
    x0, a = cell(x, nx)
    y0, b = cell(y, ny)
    z0, c = cell(z, nz)
    return trilinear_cell(data, x0, y0, z0, a, b, c)


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def trilinear_cell(data, x0, y0, z0, a, b, c):  # pragma: no cover - compiled
    """Trilinear value in the cell with lower corner (x0, y0, z0) at weights (a, b, c)."""
    v000 = np.float64(data[z0, y0, x0])
    v010 = np.float64(data[z0, y0 + 1, x0])
    v001 = np.float64(data[z0 + 1, y0, x0])
    v011 = np.float64(data[z0 + 1, y0 + 1, x0])
    c00 = v000 + a * (data[z0, y0, x0 + 1] - v000)
    c10 = v010 + a * (data[z0, y0 + 1, x0 + 1] - v010)
    c01 = v001 + a * (data[z0 + 1, y0, x0 + 1] - v001)
    c11 = v011 + a * (data[z0 + 1, y0 + 1, x0 + 1] - v011)
    c0 = c00 + b * (c10 - c00)
    c1 = c01 + b * (c11 - c01)
    return c0 + c * (c1 - c0)


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def trilinear_gradient(grad, x, y, z):  # pragma: no cover - compiled
    """Interpolated ``(gx, gy, gz, |g|)`` of the gradient volume ``grad[z, y, x, 4]``."""
    nz, ny, nx, _ = grad.shape
    x0, a = cell(x, nx)
    y0, b = cell(y, ny)
    z0, c = cell(z, nz)
    x1 = x0 + 1
    y1 = y0 + 1
    z1 = z0 + 1
    w000 = (1.0 - a) * (1.0 - b) * (1.0 - c)
    w100 = a * (1.0 - b) * (1.0 - c)
    w010 = (1.0 - a) * b * (1.0 - c)
    w110 = a * b * (1.0 - c)
    w001 = (1.0 - a) * (1.0 - b) * c
    w101 = a * (1.0 - b) * c
    w011 = (1.0 - a) * b * c
    w111 = a * b * c
    gx = _weighted(grad, 0, x0, x1, y0, y1, z0, z1, w000, w100, w010, w110, w001, w101, w011, w111)
    gy = _weighted(grad, 1, x0, x1, y0, y1, z0, z1, w000, w100, w010, w110, w001, w101, w011, w111)
    gz = _weighted(grad, 2, x0, x1, y0, y1, z0, z1, w000, w100, w010, w110, w001, w101, w011, w111)
    gm = _weighted(grad, 3, x0, x1, y0, y1, z0, z1, w000, w100, w010, w110, w001, w101, w011, w111)
    return gx, gy, gz, gm


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def _weighted(
    grad, ch, x0, x1, y0, y1, z0, z1, w000, w100, w010, w110, w001, w101, w011, w111
):  # pragma: no cover - compiled
    return (
        w000 * grad[z0, y0, x0, ch]
        + w100 * grad[z0, y0, x1, ch]
        + w010 * grad[z0, y1, x0, ch]
        + w110 * grad[z0, y1, x1, ch]
        + w001 * grad[z1, y0, x0, ch]
        + w101 * grad[z1, y0, x1, ch]
        + w011 * grad[z1, y1, x0, ch]
        + w111 * grad[z1, y1, x1, ch]
    )


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def _axis_walk(origin, direction, position, n, shift):  # pragma: no cover - compiled
    """Block index, t of the next block face, t per block and index step along one axis."""
    block = cell(position, n)[0] >> shift
    size = float(1 << shift)
    if direction > EPSILON:
        return block, ((block + 1) * size - origin) / direction, size / direction, 1
    if direction < -EPSILON:
        return block, (block * size - origin) / direction, -size / direction, -1
    return block, math.inf, math.inf, 0


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def walk_start(ox, oy, oz, ix, iy, iz, t, nx, ny, nz, shift):  # pragma: no cover - compiled
    """Start a block walk (3-D DDA over blocks of ``2**shift`` cells) at ray parameter t."""
    bx, tx, dtx, sx = _axis_walk(ox, ix, ox + t * ix, nx, shift)
    by, ty, dty, sy = _axis_walk(oy, iy, oy + t * iy, ny, shift)
    bz, tz, dtz, sz = _axis_walk(oz, iz, oz + t * iz, nz, shift)
    return bx, by, bz, tx, ty, tz, dtx, dty, dtz, sx, sy, sz


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def walk_next(walk):  # pragma: no cover - compiled
    """The walk moved into the next block along the ray."""
    bx, by, bz, tx, ty, tz, dtx, dty, dtz, sx, sy, sz = walk
    if tx <= ty and tx <= tz:
        return bx + sx, by, bz, tx + dtx, ty, tz, dtx, dty, dtz, sx, sy, sz
    if ty <= tz:
        return bx, by + sy, bz, tx, ty + dty, tz, dtx, dty, dtz, sx, sy, sz
    return bx, by, bz + sz, tx, ty, tz + dtz, dtx, dty, dtz, sx, sy, sz


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def walk_block(walk, blocks_shape):  # pragma: no cover - compiled
    """(bz, by, bx) of the walk's block, clamped into the block grid, and its last sample + 1.

    Returns the block and ``t_exit``: the ray leaves the block at ``t_exit``.
    """
    bx, by, bz, tx, ty, tz = walk[0], walk[1], walk[2], walk[3], walk[4], walk[5]
    nbz, nby, nbx = blocks_shape
    return (
        min(max(bz, 0), nbz - 1),
        min(max(by, 0), nby - 1),
        min(max(bx, 0), nbx - 1),
        min(tx, ty, tz),
    )


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def samples_before(t_exit, t_in, step, n):  # pragma: no cover - compiled
    """Number of samples ``t_in + k·step`` before ``t_exit`` (a sample on it belongs beyond)."""
    return min(int(math.ceil((t_exit - t_in) / step - 1e-9)), n)


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def _cube_exit(origin, direction, block, distance, size):  # pragma: no cover - compiled
    if direction > EPSILON:
        return ((block + distance) * size - origin) / direction
    if direction < -EPSILON:
        return ((block - distance + 1) * size - origin) / direction
    return math.inf


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def leap(bx, by, bz, distance, ox, oy, oz, ix, iy, iz, t_in, step, n, shift):  # pragma: no cover
    """First sample beyond the cube of blocks within ``distance − 1`` of block (bx, by, bz).

    The caller knows every block of that cube can be skipped (see ``blocks.leap_distances``).
    """
    size = float(1 << shift)
    t_exit = min(
        _cube_exit(ox, ix, bx, distance, size),
        _cube_exit(oy, iy, by, distance, size),
        _cube_exit(oz, iz, bz, distance, size),
    )
    return samples_before(t_exit, t_in, step, n)
