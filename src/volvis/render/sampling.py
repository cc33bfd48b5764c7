"""Shared Numba helpers: ray setup and box clipping, trilinear interpolation, block walking.

About this technique: a ray ``p(t) = o + t·d`` (t in world units along the unit direction) is
clipped to the box of voxel centres by the slab test in index space; samples sit at
``t_in + k·step``. Values between voxel centres are found by trilinear interpolation of the
eight neighbours (specification §2.1.1). Empty-space skipping walks a ray block by block
(blocks of ``2**shift`` cells, a 3-D DDA in the manner of Amanatides & Woo): a block that cannot
change the ray's result is passed over whole, the samples of the others are taken in a tight
loop (positions stepped incrementally); where a whole cube of skippable blocks lies ahead of the
ray (the leap map of its octant of directions says how large), the ray leaps to the cube's far
side in one step. The blocks' value ranges include the rim voxels their cells touch, so a sample
on a block face is covered either way. Marches that read gradients prefetch the cells a few
samples ahead (``prefetch_cell``).

Compile cost. One kernel per technique reads every voxel type: the voxels travel as their bytes
and a type index (:class:`Grid`), and each read branches on the type (a branch that goes the
same way all frame; the projections choose the type once per segment of samples). Numba's own
inlining (``inline="always"``) copies a helper's IR into every caller and types it again; so
only what runs once per sample or per block of a march is inlined, and what runs once per ray
or per row (ray set-up, sample counts, the start of a walk) is an ordinary compiled function
shared by its callers. A cold ``volvis warmup`` went from 385 s (four voxel types) to 76 s
(every type) on 2 cores, with frames as fast as before within a few per cent
(benchmarks/NOTES.md).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic, overload

EPSILON = 1e-9

#: LLVM fast-math flags for every kernel: reassociation and contraction, but infinities and NaNs
#: keep their meaning (the slab test relies on them).
FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}


@numba.njit(cache=True, fastmath=FASTMATH)
def parallel_rays(rays):  # pragma: no cover - compiled
    """Whether every ray of ``rays`` (a ``volvis.render.rays.Rays``) has the same direction
    (orthographic: no change per row or column)."""
    per_column, per_row = rays.direction_per_column, rays.direction_per_row
    return (
        per_column.x == 0.0
        and per_column.y == 0.0
        and per_column.z == 0.0
        and per_row.x == 0.0
        and per_row.y == 0.0
        and per_row.z == 0.0
    )


@numba.njit(cache=True, fastmath=FASTMATH)
def ray_direction(row, col, rays):  # pragma: no cover - compiled
    """Unit world direction (dx, dy, dz), index-space direction (ix, iy, iz) of the pixel's ray
    and the slab test's reciprocals of the latter (0 where an axis is parallel)."""
    base, per_column, per_row = rays.direction, rays.direction_per_column, rays.direction_per_row
    dx = base.x + col * per_column.x + row * per_row.x
    dy = base.y + col * per_column.y + row * per_row.y
    dz = base.z + col * per_column.z + row * per_row.z
    inv_norm = 1.0 / math.sqrt(dx * dx + dy * dy + dz * dz)
    dx *= inv_norm
    dy *= inv_norm
    dz *= inv_norm
    scale = rays.inverse_spacing
    ix = dx * scale.x
    iy = dy * scale.y
    iz = dz * scale.z
    return dx, dy, dz, ix, iy, iz, _slab_inverse(ix), _slab_inverse(iy), _slab_inverse(iz)


@numba.njit(inline="always", cache=True)
def pixel_jitter(row, col):  # pragma: no cover - compiled
    """A fixed pseudo-random fraction in [0, 1) for pixel (row, column): an integer hash (the
    same in compiled code, NumPy and Python; rows and columns below 2**16)."""
    h = ((row * 73856093) ^ (col * 19349663)) & 0xFFFFFFFF
    h = ((h ^ (h >> 13)) * 1274126177) & 0xFFFFFFFF
    h ^= h >> 16
    return (h & 0xFFFFFF) / 16777216.0


@numba.njit(cache=True, fastmath=FASTMATH)
def setup_ray(row, col, rays, parallel, direction):  # pragma: no cover - compiled
    """Index-space origin and direction of the pixel's ray and its [t_in, t_out] inside the box
    (``rays.box_lower`` .. ``rays.box_upper``: the crop box, else the box of voxel centres) and
    on the kept side of every clipping plane (``rays.planes``).

    When the rays are ``parallel`` (see ``parallel_rays``), ``direction`` is every ray's
    ``ray_direction``, worked out once by the caller. With ``rays.jitter``, t_in moves on by
    the pixel's :func:`pixel_jitter` fraction of it.
    """
    if parallel:
        dx, dy, dz, ix, iy, iz, jx, jy, jz = direction
    else:
        dx, dy, dz, ix, iy, iz, jx, jy, jz = ray_direction(row, col, rays)
    base, per_column, per_row = rays.origin, rays.origin_per_column, rays.origin_per_row
    scale, centre = rays.inverse_spacing, rays.centre_index
    lower, upper = rays.box_lower, rays.box_upper
    ox = (base.x + col * per_column.x + row * per_row.x) * scale.x + centre.x
    oy = (base.y + col * per_column.y + row * per_row.y) * scale.y + centre.y
    oz = (base.z + col * per_column.z + row * per_row.z) * scale.z + centre.z
    t_in = rays.t_min
    t_out = math.inf
    t_in, t_out = _slab(ox, ix, jx, lower.x, upper.x, t_in, t_out)
    t_in, t_out = _slab(oy, iy, jy, lower.y, upper.y, t_in, t_out)
    t_in, t_out = _slab(oz, iz, jz, lower.z, upper.z, t_in, t_out)
    for plane in range(rays.plane_count):
        t_in, t_out = _half_space(ox, oy, oz, ix, iy, iz, rays.planes, plane, t_in, t_out)
    if rays.jitter != 0.0:
        t_in += pixel_jitter(row, col) * rays.jitter
    return ox, oy, oz, ix, iy, iz, t_in, t_out, dx, dy, dz


@numba.njit(cache=True, fastmath=FASTMATH)
def own_part(ox, oy, oz, ix, iy, iz, t_in, t_out, t_first, rays):  # pragma: no cover - compiled
    """For the rays of a part of a frame (``rays.part_rays``): the ray set up by
    :func:`setup_ray` (whole-volume index space) moved into the part's sub-volume, and the
    ``t_out`` and ``t_first`` that make a march take exactly the part's samples of the whole
    ray's lattice (no sample, ``t_out = −inf``, where it has none).

    The samples are those from the first at or past the ray's entry into the part's half-open
    box to the last before its exit; neighbouring parts work out their shared face's ray
    parameter with the same operations, so each sample falls to one part. A march may still
    read the sample before its first (a crossing, a segment): it lies in the ghost border.
    """
    step = rays.part_step
    n = sample_count(t_in, t_out, step)
    lower, upper = rays.part_lower, rays.part_upper
    p_in, p_out = _part_slab(ox, ix, lower.x, upper.x, t_in, t_out)
    p_in, p_out = _part_slab(oy, iy, lower.y, upper.y, p_in, p_out)
    p_in, p_out = _part_slab(oz, iz, lower.z, upper.z, p_in, p_out)
    offset = rays.part_offset
    ox, oy, oz = ox - offset.x, oy - offset.y, oz - offset.z
    begin = _samples_before(p_in, t_in, t_out, step, n)
    end = _samples_before(p_out, t_in, t_out, step, n)
    if not p_out >= p_in or end <= begin:
        return ox, oy, oz, -math.inf, t_first
    if begin > 0:
        t_first = max(t_first, t_in + (begin + 0.5) * step)  # first_sample gives ``begin``
    return ox, oy, oz, t_in + (end - 1) * step, t_first


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def _part_slab(origin, direction, lower, upper, t_in, t_out):  # pragma: no cover - compiled
    """``[t_in, t_out]`` cut to the slab ``lower ≤ x < upper`` of one axis (a ray along the
    slab's faces belongs to the slab it starts in)."""
    if abs(direction) < EPSILON:
        return (t_in, t_out) if lower <= origin < upper else (math.inf, -math.inf)
    t0 = (lower - origin) / direction
    t1 = (upper - origin) / direction
    if t0 > t1:
        t0, t1 = t1, t0
    return max(t_in, t0), min(t_out, t1)


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def _samples_before(t, t_in, t_out, step, n):  # pragma: no cover - compiled
    """How many of the ray's ``n`` samples ``t_in + k·step`` come before ray parameter ``t``
    (all from the ray's end on)."""
    if t <= t_in:
        return 0
    if t >= t_out:
        return n
    return min(int(math.ceil((t - t_in) / step)), n)


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def _half_space(ox, oy, oz, ix, iy, iz, planes, plane, t_in, t_out):  # pragma: no cover
    """``[t_in, t_out]`` cut to where the ray keeps ``a·x + b·y + c·z + d ≥ 0`` (row ``plane``
    of ``planes``, index space)."""
    a, b, c, d = planes[plane, 0], planes[plane, 1], planes[plane, 2], planes[plane, 3]
    start = a * ox + b * oy + c * oz + d
    slope = a * ix + b * iy + c * iz
    if abs(slope) < EPSILON:
        return (t_in, t_out) if start >= 0.0 else (math.inf, -math.inf)
    crossing = -start / slope
    if slope > 0.0:
        return max(t_in, crossing), t_out
    return t_in, min(t_out, crossing)


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def _slab_inverse(direction):  # pragma: no cover - compiled
    return 1.0 / direction if abs(direction) >= EPSILON else 0.0


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def _slab(origin, direction, inverse, lower, upper, t_in, t_out):  # pragma: no cover - compiled
    if abs(direction) < EPSILON:
        if origin < lower - EPSILON or origin > upper + EPSILON:
            return math.inf, -math.inf
        return t_in, t_out
    t0 = (lower - origin) * inverse
    t1 = (upper - origin) * inverse
    if t0 > t1:
        t0, t1 = t1, t0
    return max(t_in, t0), min(t_out, t1)


@numba.njit(cache=True, fastmath=FASTMATH)
def octant(ix, iy, iz):  # pragma: no cover - compiled
    """Octant of a direction: bit 0, 1, 2 set where x, y, z decrease (``blocks.octant_signs``)."""
    return (1 if ix < 0.0 else 0) + (2 if iy < 0.0 else 0) + (4 if iz < 0.0 else 0)


@numba.njit(cache=True, fastmath=FASTMATH)
def reciprocals(ix, iy, iz):  # pragma: no cover - compiled
    """1 / direction per axis, 0 for an axis the ray (nearly) runs parallel to."""
    return _reciprocal(ix), _reciprocal(iy), _reciprocal(iz)


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def _reciprocal(direction):  # pragma: no cover - compiled
    return 1.0 / direction if abs(direction) > EPSILON else 0.0


@numba.njit(cache=True, fastmath=FASTMATH)
def sample_count(t_in, t_out, step):  # pragma: no cover - compiled
    """Number of samples ``t_in + k·step`` with ``t <= t_out`` (0 if the ray misses)."""
    if not t_out >= t_in:
        return 0
    return int(math.floor((t_out - t_in) / step + 1e-6)) + 1


@numba.njit(cache=True, fastmath=FASTMATH)
def first_sample(t_first, t_in, inv_step):  # pragma: no cover - compiled
    """Index of a sample at or before ray parameter ``t_first`` (finite or −inf), one sample of
    margin against rounding; 0 when ``t_first`` lies before the ray's first sample."""
    if not t_first > t_in:
        return 0
    return max(int(math.ceil((t_first - t_in) * inv_step)) - 1, 0)


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def cell(position, n):  # pragma: no cover - compiled
    """Lower corner index and weight of the cell holding ``position``, clamped into [0, n − 1].

    Needs ``n >= 2`` (the engine widens single-voxel axes).
    """
    clamped = min(max(position, 0.0), n - 1.0)
    i = min(int(clamped), n - 2)
    return i, clamped - i


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def inner_cell(position, n):  # pragma: no cover - compiled
    """``cell`` for a sample inside the box (so within rounding of [0, n − 1]): the position is
    not clamped, truncation takes a rounding error below 0 to cell 0."""
    i = min(int(position), n - 2)
    return i, position - i


#: The voxel types the kernels read, in the order of :class:`Grid`'s arrays.
GRID_DTYPES = tuple(np.dtype(t) for t in ("uint8", "int16", "uint16", "float32", "float64"))


def _readonly(array: np.ndarray) -> np.ndarray:
    """A read-only view of ``array`` (one array type for Numba, whoever made the array)."""
    view = array.view()
    view.flags.writeable = False
    return view


class Grid(NamedTuple):
    """The voxels as the march functions read them (``grid_of``).

    The voxels' bytes and the index of their type in :data:`GRID_DTYPES`: one compiled kernel
    reads every voxel type, through a branch per read that goes the same way all frame, where
    one kernel per type took seconds to compile each.
    """

    raw: np.ndarray
    """The ``data[z, y, x]`` array's bytes, flat in C order."""
    kind: int
    """Index of the voxel type in :data:`GRID_DTYPES`."""
    itemsize: int
    nx: int
    ny: int
    nz: int


def grid_of(data: np.ndarray) -> Grid:
    """The :class:`Grid` of a C-contiguous ``data[z, y, x]`` array of a type of GRID_DTYPES."""
    nz, ny, nx = data.shape
    raw = _readonly(np.ascontiguousarray(data).reshape(-1).view(np.uint8))
    return Grid(raw, GRID_DTYPES.index(data.dtype), data.itemsize, nx, ny, nz)


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def _corner(grid, x0, y0, z0, channels):  # pragma: no cover - compiled
    """Flat index of voxel (x0, y0, z0) × channels and the index steps along y and z.

    Unsigned, so that Numba does not check the indices for wrap-around.
    """
    nx, ny = grid.nx, grid.ny
    index = np.uint64(((z0 * ny + y0) * nx + x0) * channels)
    return index, np.uint64(nx * channels), np.uint64(nx * ny * channels)


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def trilinear(grid, x, y, z):  # pragma: no cover - compiled
    """Trilinearly interpolated value of the grid (see ``grid_of``) at index position (x, y, z)."""
    x0, a = cell(x, grid.nx)
    y0, b = cell(y, grid.ny)
    z0, c = cell(z, grid.nz)
    return trilinear_cell(grid, x0, y0, z0, a, b, c)


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def trilinear_cell(grid, x0, y0, z0, a, b, c):  # pragma: no cover - compiled
    """Trilinear value in the cell with lower corner (x0, y0, z0) at weights (a, b, c)."""
    kind, raw = grid.kind, grid.raw
    if kind == 0:
        return trilinear_in((raw, np.uint8(0)), grid, x0, y0, z0, a, b, c)
    if kind == 1:
        return trilinear_in((raw, np.int16(0)), grid, x0, y0, z0, a, b, c)
    if kind == 2:
        return trilinear_in((raw, np.uint16(0)), grid, x0, y0, z0, a, b, c)
    if kind == 3:
        return trilinear_in((raw, np.float32(0)), grid, x0, y0, z0, a, b, c)
    return trilinear_in((raw, np.float64(0)), grid, x0, y0, z0, a, b, c)


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def trilinear_in(voxels, grid, x0, y0, z0, a, b, c):  # pragma: no cover - compiled
    """``trilinear_cell`` reading ``voxels``, the grid's bytes and a value of its voxel type
    (for a loop that chose the type once, outside it)."""
    index, sy, sz = _corner(grid, x0, y0, z0, 1)
    return _interpolate(voxels, index, np.uint64(1), sy, sz, a, b, c)


#: float64 value of each byte: for 8-bit voxels a table look-up is cheaper than a conversion
#: (the uint8 → float64 conversion took a sixth of a MIP frame).
_BYTE_VALUES = np.arange(256, dtype=np.float64)


@intrinsic
def _load(typingctx, raw, index, like):  # pragma: no cover - typing function
    """Element ``index`` of the bytes ``raw`` read as an array of ``like``'s type."""

    def codegen(context, builder, signature, args):
        array = context.make_array(signature.args[0])(context, builder, args[0])
        typed = builder.bitcast(array.data, context.get_value_type(like).as_pointer())
        return builder.load(builder.gep(typed, [args[1]]))

    return like(raw, index, like), codegen


def voxel(flat, i):
    """``flat[i]`` as float64, ``flat`` an array or (bytes, a value of the voxel type) (compiled
    code uses the overload below)."""
    if isinstance(flat, tuple):
        return np.float64(flat[0].view(type(flat[1]))[i])
    return np.float64(flat[i])


@overload(voxel, inline="always", jit_options={"cache": True})
def _voxel(flat, i):  # pragma: no cover - typing function
    if isinstance(flat, types.BaseTuple):
        if flat.types[1] == types.uint8:
            return lambda flat, i: _BYTE_VALUES[flat[0][i]]
        return lambda flat, i: np.float64(_load(flat[0], i, flat[1]))
    return lambda flat, i: np.float64(flat[i])


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def _interpolate(flat, i, sx, sy, sz, a, b, c):  # pragma: no cover - compiled
    """Trilinear interpolation of the 8 values ``flat[i + {0, sx} + {0, sy} + {0, sz}]``."""
    v000 = voxel(flat, i)
    v010 = voxel(flat, i + sy)
    v001 = voxel(flat, i + sz)
    v011 = voxel(flat, i + sy + sz)
    c00 = v000 + a * (voxel(flat, i + sx) - v000)
    c10 = v010 + a * (voxel(flat, i + sy + sx) - v010)
    c01 = v001 + a * (voxel(flat, i + sz + sx) - v001)
    c11 = v011 + a * (voxel(flat, i + sz + sy + sx) - v011)
    c0 = c00 + b * (c10 - c00)
    c1 = c01 + b * (c11 - c01)
    return c0 + c * (c1 - c0)


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def trilinear_gradient(grad, grid, x, y, z):  # pragma: no cover - compiled
    """Interpolated ``(gx, gy, gz, |g|)`` of the flat gradient volume (``[z, y, x, 4]`` in C
    order) of the grid's shape, at index position (x, y, z); of the voxels' central differences
    worked out here where ``grad`` is empty (:data:`LIVE_GRADIENT`)."""
    x0, a = cell(x, grid.nx)
    y0, b = cell(y, grid.ny)
    z0, c = cell(z, grid.nz)
    if grad.size == 0:
        return live_gradient(grid, x0, y0, z0, a, b, c)
    gx, gy, gz = gradient_cell(grad, grid, x0, y0, z0, a, b, c)
    return gx, gy, gz, channel_cell(grad, 3, grid, x0, y0, z0, a, b, c)


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def gradient_cell(grad, grid, x0, y0, z0, a, b, c):  # pragma: no cover - compiled
    """Interpolated ``(gx, gy, gz)`` in the cell with lower corner (x0, y0, z0) at (a, b, c)
    (worked out here where ``grad`` is empty)."""
    if grad.size == 0:
        gx, gy, gz, _magnitude = live_gradient(grid, x0, y0, z0, a, b, c)
        return gx, gy, gz
    return (
        channel_cell(grad, 0, grid, x0, y0, z0, a, b, c),
        channel_cell(grad, 1, grid, x0, y0, z0, a, b, c),
        channel_cell(grad, 2, grid, x0, y0, z0, a, b, c),
    )


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def channel_cell(grad, ch, grid, x0, y0, z0, a, b, c):  # pragma: no cover - compiled
    """Trilinear value of channel ``ch`` of the flat gradient volume in one cell (worked out
    here where ``grad`` is empty)."""
    if grad.size == 0:
        return live_gradient(grid, x0, y0, z0, a, b, c)[ch]
    index, sy, sz = _corner(grid, x0, y0, z0, 4)
    return _interpolate(grad, index + np.uint64(ch), np.uint64(4), sy, sz, a, b, c)


#: The flat gradient that asks the kernels to work the gradient out from the voxels at each
#: sample (``registry.ModeEntry.gradient_of``): the central differences of the cell's eight
#: corners, rounded to float32 as the gradient volume stores them, interpolated the same way.
LIVE_GRADIENT = np.zeros(0, dtype=np.float32)
LIVE_GRADIENT.flags.writeable = False


@numba.njit(cache=True, fastmath=FASTMATH)
def live_gradient(grid, x0, y0, z0, a, b, c):  # pragma: no cover - compiled
    """``(gx, gy, gz, |g|)`` interpolated in the cell with lower corner (x0, y0, z0) at
    (a, b, c) from its corners' central differences (see :data:`LIVE_GRADIENT`)."""
    kind, raw = grid.kind, grid.raw
    if kind == 0:
        return _live_cell((raw, np.uint8(0)), grid, x0, y0, z0, a, b, c)
    if kind == 1:
        return _live_cell((raw, np.int16(0)), grid, x0, y0, z0, a, b, c)
    if kind == 2:
        return _live_cell((raw, np.uint16(0)), grid, x0, y0, z0, a, b, c)
    if kind == 3:
        return _live_cell((raw, np.float32(0)), grid, x0, y0, z0, a, b, c)
    return _live_cell((raw, np.float64(0)), grid, x0, y0, z0, a, b, c)


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def _live_cell(voxels, grid, x0, y0, z0, a, b, c):  # pragma: no cover - compiled
    g000 = _live_corner(voxels, grid, x0, y0, z0)
    g100 = _live_corner(voxels, grid, x0 + 1, y0, z0)
    g010 = _live_corner(voxels, grid, x0, y0 + 1, z0)
    g110 = _live_corner(voxels, grid, x0 + 1, y0 + 1, z0)
    g001 = _live_corner(voxels, grid, x0, y0, z0 + 1)
    g101 = _live_corner(voxels, grid, x0 + 1, y0, z0 + 1)
    g011 = _live_corner(voxels, grid, x0, y0 + 1, z0 + 1)
    g111 = _live_corner(voxels, grid, x0 + 1, y0 + 1, z0 + 1)
    return (
        _lerp8(g000[0], g100[0], g010[0], g110[0], g001[0], g101[0], g011[0], g111[0], a, b, c),
        _lerp8(g000[1], g100[1], g010[1], g110[1], g001[1], g101[1], g011[1], g111[1], a, b, c),
        _lerp8(g000[2], g100[2], g010[2], g110[2], g001[2], g101[2], g011[2], g111[2], a, b, c),
        _lerp8(g000[3], g100[3], g010[3], g110[3], g001[3], g101[3], g011[3], g111[3], a, b, c),
    )


@numba.njit(inline="always", cache=True)
def _live_corner(voxels, grid, x, y, z):  # pragma: no cover - compiled
    """``(gx, gy, gz, |g|)`` of voxel (x, y, z) as ``model.gradient`` stores it: central
    differences (one-sided at a face), float64 rounded to float32."""
    nx, ny, nz = grid.nx, grid.ny, grid.nz
    row = (z * ny + y) * nx
    x_lo, x_hi = max(x - 1, 0), min(x + 1, nx - 1)
    y_lo, y_hi = max(y - 1, 0), min(y + 1, ny - 1)
    z_lo, z_hi = max(z - 1, 0), min(z + 1, nz - 1)
    gx = _difference(voxels, row + x_lo, row + x_hi, x_hi - x_lo)
    gy = _difference(voxels, (z * ny + y_lo) * nx + x, (z * ny + y_hi) * nx + x, y_hi - y_lo)
    gz = _difference(voxels, (z_lo * ny + y) * nx + x, (z_hi * ny + y) * nx + x, z_hi - z_lo)
    magnitude = np.sqrt(gx * gx + gy * gy + gz * gz)
    return np.float32(gx), np.float32(gy), np.float32(gz), np.float32(magnitude)


@numba.njit(inline="always", cache=True)
def _difference(voxels, low, high, span):  # pragma: no cover - compiled
    """``(v[high] − v[low]) / span`` (0 where the axis has one voxel), float64."""
    if span == 0:
        return 0.0
    weight = 0.5 if span == 2 else 1.0
    return weight * (voxel(voxels, np.uint64(high)) - voxel(voxels, np.uint64(low)))


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def _lerp8(v000, v100, v010, v110, v001, v101, v011, v111, a, b, c):  # pragma: no cover
    """Trilinear interpolation of eight corner values, in ``_interpolate``'s order."""
    c00 = np.float64(v000) + a * (np.float64(v100) - np.float64(v000))
    c10 = np.float64(v010) + a * (np.float64(v110) - np.float64(v010))
    c01 = np.float64(v001) + a * (np.float64(v101) - np.float64(v001))
    c11 = np.float64(v011) + a * (np.float64(v111) - np.float64(v011))
    c0 = c00 + b * (c10 - c00)
    c1 = c01 + b * (c11 - c01)
    return c0 + c * (c1 - c0)


@intrinsic
def _prefetch(typingctx, flat, index):  # pragma: no cover - typing function
    """Ask the CPU to start loading the cache line of ``flat[index]`` (LLVM's ``llvm.prefetch``:
    a read, kept in every cache level); a hint only, it changes no value."""

    def codegen(context, builder, signature, args):
        array = context.make_array(signature.args[0])(context, builder, args[0])
        address = builder.bitcast(builder.gep(array.data, [args[1]]), ir.IntType(8).as_pointer())
        i32 = ir.IntType(32)
        function = builder.module.declare_intrinsic(
            "llvm.prefetch",
            [address.type],
            ir.FunctionType(ir.VoidType(), [address.type, i32, i32, i32]),
        )
        read, keep_everywhere, data = (ir.Constant(i32, n) for n in (0, 3, 1))
        builder.call(function, [address, read, keep_everywhere, data])
        return context.get_dummy_value()

    return types.void(flat, index), codegen


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def prefetch_cell(grid, grad, x, y, z):  # pragma: no cover - compiled
    """Start loading the voxels and gradients of the cell around index position (x, y, z),
    clamped into the grid, so that they are in the cache when a later sample reads them.

    The gradient volume (16 bytes a voxel) is far larger than the CPU's private caches, and the
    rays of an interactive frame, k pixels apart, no longer find their cells in the cache lines
    their neighbours loaded: a shaded sample waited for its gradients. On pig8 (512², two
    threads) prefetching four samples ahead made a k = 3 shaded frame 7 % faster, a full one 3 %.
    """
    nx, ny, nz = grid.nx, grid.ny, grid.nz
    x0 = min(max(int(x), 0), nx - 2)
    y0 = min(max(int(y), 0), ny - 2)
    z0 = min(max(int(z), 0), nz - 2)
    index, sy, sz = _corner(grid, x0, y0, z0, 1)
    size = np.uint64(grid.itemsize)
    _prefetch_rows(grid.raw, (index * size, sy * size, sz * size))
    if grad.size != 0:
        _prefetch_rows(grad, _corner(grid, x0, y0, z0, 4))


@numba.njit(inline="always", cache=True)
def _prefetch_rows(flat, corner):  # pragma: no cover - compiled
    """Prefetch the four rows (along x) of a cell of ``flat``; ``corner`` is ``_corner``'s."""
    index, sy, sz = corner
    _prefetch(flat, index)
    _prefetch(flat, index + sy)
    _prefetch(flat, index + sz)
    _prefetch(flat, index + sy + sz)


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def _axis_walk(origin, reciprocal, position, n, shift):  # pragma: no cover - compiled
    """Block index, t of the next block face, t per block and index step along one axis."""
    block = cell(position, n)[0] >> shift
    size = float(1 << shift)
    if reciprocal > 0.0:
        return block, ((block + 1) * size - origin) * reciprocal, size * reciprocal, 1
    if reciprocal < 0.0:
        return block, (block * size - origin) * reciprocal, -size * reciprocal, -1
    return block, math.inf, math.inf, 0


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def walk_start(ox, oy, oz, ix, iy, iz, rx, ry, rz, t, nx, ny, nz, shift):  # pragma: no cover
    """Start a block walk (3-D DDA over blocks of ``2**shift`` cells) at ray parameter t.

    (ix, iy, iz) is the index-space direction, (rx, ry, rz) its ``reciprocals``.
    """
    bx, tx, dtx, sx = _axis_walk(ox, rx, ox + t * ix, nx, shift)
    by, ty, dty, sy = _axis_walk(oy, ry, oy + t * iy, ny, shift)
    bz, tz, dtz, sz = _axis_walk(oz, rz, oz + t * iz, nz, shift)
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
    bx, by, bz, tx, ty, tz, _dtx, _dty, _dtz, _sx, _sy, _sz = walk
    nbz, nby, nbx = blocks_shape
    return (
        min(max(bz, 0), nbz - 1),
        min(max(by, 0), nby - 1),
        min(max(bx, 0), nbx - 1),
        min(tx, ty, tz),
    )


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def samples_before(t_exit, t_in, inv_step, n):  # pragma: no cover - compiled
    """Number of samples ``t_in + k·step`` before ``t_exit`` (a sample on it belongs beyond);
    ``inv_step`` is 1 / step."""
    return min(int(math.ceil((t_exit - t_in) * inv_step - 1e-9)), n)


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def _cube_exit(origin, reciprocal, block, distance, size):  # pragma: no cover - compiled
    if reciprocal > 0.0:
        return ((block + distance) * size - origin) * reciprocal
    if reciprocal < 0.0:
        return ((block - distance + 1) * size - origin) * reciprocal
    return math.inf


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def leap(
    bx, by, bz, distance, ox, oy, oz, rx, ry, rz, t_in, inv_step, n, shift
):  # pragma: no cover
    """First sample beyond the cube of ``distance`` blocks a side that starts at block
    (bx, by, bz) and extends the way the ray goes (along an axis the ray does not cross, the
    cube holds the ray's own block row).

    The caller knows every block of that cube can be skipped (see ``blocks.leap_distances``);
    (rx, ry, rz) are the ``reciprocals`` of the direction, ``inv_step`` is 1 / step.
    """
    size = float(1 << shift)
    t_exit = min(
        _cube_exit(ox, rx, bx, distance, size),
        _cube_exit(oy, ry, by, distance, size),
        _cube_exit(oz, rz, bz, distance, size),
    )
    return samples_before(t_exit, t_in, inv_step, n)


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def next_segment(walk, leaps, s, n, ray, step, inv_step, grid_xyz, shift):  # pragma: no cover
    """Walk on from sample ``s`` past the skippable blocks (leap map ``leaps``: 0 = sample it);
    return ``(s, s_end, walk)``: samples ``s .. s_end − 1`` lie in the next block to sample
    (``s >= n``: the ray is done). ``ray`` is (ox, oy, oz, ix, iy, iz, rx, ry, rz, t_in)."""
    ox, oy, oz, ix, iy, iz, rx, ry, rz, t_in = ray
    nx, ny, nz = grid_xyz
    while s < n:
        bz, by, bx, t_exit = walk_block(walk, leaps.shape)
        distance = leaps[bz, by, bx]
        if distance > 1:
            s_leap = leap(bx, by, bz, distance, ox, oy, oz, rx, ry, rz, t_in, inv_step, n, shift)
            if s_leap > s:
                s = s_leap
                t = t_in + s * step
                walk = walk_start(ox, oy, oz, ix, iy, iz, rx, ry, rz, t, nx, ny, nz, shift)
                continue
        s_end = samples_before(t_exit, t_in, inv_step, n)
        walk = walk_next(walk)
        if s_end > s and distance == 0:
            return s, s_end, walk
        s = max(s, s_end)
    return s, s, walk
