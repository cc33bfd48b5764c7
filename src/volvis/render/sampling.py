"""Shared Numba helpers: ray setup and box clipping, trilinear interpolation, block skipping.

About this technique: a ray ``p(t) = o + t·d`` (t in world units along the unit direction) is
clipped to the box of voxel centres by the slab test in index space; samples sit at
``t_in + k·step``. Values between voxel centres are found by trilinear interpolation of the eight
neighbours (specification §2.1.1). Empty-space skipping jumps over blocks of ``2**shift`` cells
that cannot change the ray's result, straight to the first sample past the block's far face.
"""

from __future__ import annotations

import math

import numba

EPSILON = 1e-9


@numba.njit(inline="always", cache=True)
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


@numba.njit(inline="always", cache=True)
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


@numba.njit(inline="always", cache=True)
def sample_count(t_in, t_out, step):  # pragma: no cover - compiled
    """Number of samples ``t_in + k·step`` with ``t <= t_out`` (0 if the ray misses)."""
    if not t_out >= t_in:
        return 0
    return int(math.floor((t_out - t_in) / step + 1e-6)) + 1


@numba.njit(inline="always", cache=True)
def cell(position, n):  # pragma: no cover - compiled
    """Lower corner index and weight of the cell holding ``position`` (clamped into the box)."""
    if position <= 0.0:
        return 0, 0.0
    if n < 2:
        return 0, 0.0
    i = int(position)
    if i >= n - 1:
        return n - 2, 1.0
    return i, position - i


@numba.njit(inline="always", cache=True)
def trilinear(data, x, y, z):  # pragma: no cover - compiled
    """Trilinearly interpolated value of ``data[z, y, x]`` at index position (x, y, z)."""
    nz, ny, nx = data.shape
    x0, a = cell(x, nx)
    y0, b = cell(y, ny)
    z0, c = cell(z, nz)
    return trilinear_cell(data, x0, y0, z0, a, b, c)


@numba.njit(inline="always", cache=True)
def trilinear_cell(data, x0, y0, z0, a, b, c):  # pragma: no cover - compiled
    """Trilinear value in the cell with lower corner (x0, y0, z0) at weights (a, b, c)."""
    nz, ny, nx = data.shape
    x1 = min(x0 + 1, nx - 1)
    y1 = min(y0 + 1, ny - 1)
    z1 = min(z0 + 1, nz - 1)
    c00 = (1.0 - a) * data[z0, y0, x0] + a * data[z0, y0, x1]
    c10 = (1.0 - a) * data[z0, y1, x0] + a * data[z0, y1, x1]
    c01 = (1.0 - a) * data[z1, y0, x0] + a * data[z1, y0, x1]
    c11 = (1.0 - a) * data[z1, y1, x0] + a * data[z1, y1, x1]
    return (1.0 - c) * ((1.0 - b) * c00 + b * c10) + c * ((1.0 - b) * c01 + b * c11)


@numba.njit(inline="always", cache=True)
def trilinear_gradient(grad, x, y, z):  # pragma: no cover - compiled
    """Interpolated ``(gx, gy, gz, |g|)`` of the gradient volume ``grad[z, y, x, 4]``."""
    nz, ny, nx, _ = grad.shape
    x0, a = cell(x, nx)
    y0, b = cell(y, ny)
    z0, c = cell(z, nz)
    x1 = min(x0 + 1, nx - 1)
    y1 = min(y0 + 1, ny - 1)
    z1 = min(z0 + 1, nz - 1)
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


@numba.njit(inline="always", cache=True)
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


@numba.njit(inline="always", cache=True)
def next_sample_after_block(
    bx, by, bz, shift, ox, oy, oz, ix, iy, iz, t_in, step, k
):  # pragma: no cover - compiled
    """Index of the first sample beyond the far face of block (bx, by, bz), at least ``k + 1``."""
    size = float(1 << shift)
    t_exit = math.inf
    t_exit = min(t_exit, _face_exit(ox, ix, bx * size, size))
    t_exit = min(t_exit, _face_exit(oy, iy, by * size, size))
    t_exit = min(t_exit, _face_exit(oz, iz, bz * size, size))
    # A sample exactly on the far face already belongs to the next block.
    k_next = int(math.ceil((t_exit - t_in) / step - 1e-9))
    return max(k_next, k + 1)


@numba.njit(inline="always", cache=True)
def _face_exit(origin, direction, low, size):  # pragma: no cover - compiled
    if direction > EPSILON:
        return (low + size - origin) / direction
    if direction < -EPSILON:
        return (low - origin) / direction
    return math.inf
