"""Front-to-back compositing through the 1-D transfer function or Levoy's 2-D triangle widgets.

About this technique (specification §2.1.4, §2.2; DESIGN.md §3): along each ray, from the eye
away, every sample is classified to a colour c and opacity a — by the baked 1-D table
(value → premultiplied, step-corrected RGBA) or by the triangle widgets in (value, |∇f|) space,
``α = αv·(1 − |fv − f| / (r·(|∇f| − g_base)))`` inside ``[g_min, g_max]``, combined as
``1 − Π(1 − α_i)`` with α-weighted colours and corrected for the step. Optionally Phong-shaded,
it is laid under what is in front with the over operator ``C += (1 − A)·a·c; A += (1 − A)·a``;
the ray stops once A reaches the early-termination threshold and jumps over blocks the transfer
function makes fully transparent. The background shows through ``1 − A``.
"""

from __future__ import annotations

import math

import numba

from volvis.render.kernels.cast import cast_row, cast_slot, frame_slots
from volvis.render.kernels.common import phong
from volvis.render.sampling import (
    FASTMATH,
    channel_cell,
    first_sample,
    gradient_cell,
    inner_cell,
    next_segment,
    octant,
    prefetch_cell,
    reciprocals,
    sample_count,
    trilinear_cell,
    walk_start,
)

#: Samples beyond the next one whose voxels and gradients a shading or 2-D march prefetches.
_PREFETCH_SAMPLES = 4


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def classify_1d(value, table, table_low, table_scale):  # pragma: no cover - compiled
    """Premultiplied (r, g, b, a) of ``value`` from the baked table, linearly interpolated."""
    last = table.shape[0] - 1
    position = min(max((value - table_low) * table_scale, 0.0), float(last))
    i = min(int(position), last - 1)
    w = position - i
    return (
        table[i, 0] + w * (table[i + 1, 0] - table[i, 0]),
        table[i, 1] + w * (table[i + 1, 1] - table[i, 1]),
        table[i, 2] + w * (table[i + 1, 2] - table[i, 2]),
        table[i, 3] + w * (table[i + 1, 3] - table[i, 3]),
    )


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def classify_2d(value, magnitude, widgets, step_voxels):  # pragma: no cover - compiled
    """Premultiplied, step-corrected (r, g, b, a) of a (value, |∇f|) pair from triangle widgets."""
    transparency = 1.0
    total = 0.0
    r = 0.0
    g = 0.0
    b = 0.0
    for w in range(widgets.shape[0]):
        if magnitude < widgets[w, 7] or magnitude > widgets[w, 8]:
            continue
        g_rel = magnitude - widgets[w, 6]
        distance = abs(widgets[w, 0] - value)
        if g_rel > 0.0:
            reach = widgets[w, 1] * g_rel
            if distance > reach:
                continue
            alpha = widgets[w, 2] * (1.0 - distance / reach)
        elif g_rel == 0.0 and distance == 0.0:
            alpha = widgets[w, 2]
        else:
            continue
        transparency *= 1.0 - alpha
        total += alpha
        r += alpha * widgets[w, 3]
        g += alpha * widgets[w, 4]
        b += alpha * widgets[w, 5]
    if total <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    alpha = 1.0 - transparency
    if step_voxels != 1.0:
        alpha = 1.0 - math.exp(step_voxels * math.log1p(-alpha)) if alpha < 1.0 else 1.0
    scale = alpha / total
    return r * scale, g * scale, b * scale, alpha


@numba.njit(cache=True, fastmath=FASTMATH)
def march_composite(
    grid, ox, oy, oz, ix, iy, iz, t_in, t_out, t_first, dx, dy, dz, params, hint
):  # pragma: no cover
    """params: gradient (flat), step, step_voxels, use 2-D TF, table, table low, table scale,
    widgets, the range of gradient magnitudes some widget accepts (low, high), use shading, shading
    vector, termination, background, leap maps (per octant) of empty blocks, block shift."""
    (grad, step, step_voxels, use_2d, table, table_low, table_scale, widgets, g_low, g_high,
     use_shading, shade, termination, background, leaps, shift) = params  # fmt: skip
    nx, ny, nz = grid[1], grid[2], grid[3]
    n = sample_count(t_in, t_out, step)
    acc_r = 0.0
    acc_g = 0.0
    acc_b = 0.0
    acc_a = 0.0
    taken = 0
    if n == 0:
        return background[0], background[1], background[2], taken, hint
    inv_step = 1.0 / step
    rx, ry, rz = reciprocals(ix, iy, iz)
    s = first_sample(t_first, t_in, inv_step)
    ex, ey, ez = ix * step, iy * step, iz * step
    lead_x, lead_y, lead_z = _PREFETCH_SAMPLES * ex, _PREFETCH_SAMPLES * ey, _PREFETCH_SAMPLES * ez
    t_start = t_in + s * step
    walk = walk_start(ox, oy, oz, ix, iy, iz, rx, ry, rz, t_start, nx, ny, nz, shift)
    ray = (ox, oy, oz, ix, iy, iz, rx, ry, rz, t_in)
    ahead = leaps[octant(ix, iy, iz)]
    reads_gradient = use_2d or use_shading
    while s < n and acc_a < termination:
        s, s_end, walk = next_segment(walk, ahead, s, n, ray, step, inv_step, (nx, ny, nz), shift)
        taken += s_end - s
        t = t_in + s * step
        x, y, z = ox + t * ix, oy + t * iy, oz + t * iz
        for k in range(s, s_end):
            x0, wx = inner_cell(x, nx)
            y0, wy = inner_cell(y, ny)
            z0, wz = inner_cell(z, nz)
            x += ex
            y += ey
            z += ez
            if reads_gradient:
                prefetch_cell(grid, grad, x + lead_x, y + lead_y, z + lead_z)
            if use_2d:
                magnitude = channel_cell(grad, 3, grid, x0, y0, z0, wx, wy, wz)
                if magnitude < g_low or magnitude > g_high:
                    continue
                value = trilinear_cell(grid, x0, y0, z0, wx, wy, wz)
                r, g, b, a = classify_2d(value, magnitude, widgets, step_voxels)
            else:
                value = trilinear_cell(grid, x0, y0, z0, wx, wy, wz)
                r, g, b, a = classify_1d(value, table, table_low, table_scale)
            if a <= 0.0:
                continue
            if use_shading:
                gx, gy, gz = gradient_cell(grad, grid, x0, y0, z0, wx, wy, wz)
                intensity = phong(gx, gy, gz, dx, dy, dz, shade)
                r = min(intensity * r, a)
                g = min(intensity * g, a)
                b = min(intensity * b, a)
            weight = 1.0 - acc_a
            acc_r += weight * r
            acc_g += weight * g
            acc_b += weight * b
            acc_a += weight * a
            if acc_a >= termination:
                taken -= s_end - 1 - k
                break
        s = s_end
    rest = 1.0 - acc_a
    return (
        acc_r + rest * background[0],
        acc_g + rest * background[1],
        acc_b + rest * background[2],
        taken,
        hint,
    )


@numba.njit(cache=True, fastmath=FASTMATH)
def composite_row(image, block_row, view, data, params):  # pragma: no cover - compiled
    """Compositing: casts one block row (see ``cast_row``)."""
    return cast_row(image, block_row, view, data, march_composite, params)


@numba.njit(parallel=True, nogil=True, cache=True, fastmath=FASTMATH)
def composite_kernel(image, counts, frame, data, params):  # pragma: no cover
    """Compositing kernel: casts the block rows of ``frame`` (see ``cast_slot``)."""
    for slot in numba.prange(frame_slots(frame)):
        cast_slot(image, counts, frame, slot, data, composite_row, params)
