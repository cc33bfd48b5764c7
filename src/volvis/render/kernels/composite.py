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

from volvis.render.kernels.common import block_pixel, fill_block, phong
from volvis.render.sampling import (
    cell,
    next_sample_after_block,
    sample_count,
    setup_ray,
    trilinear_cell,
    trilinear_gradient,
)


@numba.njit(inline="always", cache=True)
def classify_1d(value, table, table_low, table_scale):  # pragma: no cover - compiled
    """Premultiplied (r, g, b, a) of ``value`` from the baked table, linearly interpolated."""
    position = (value - table_low) * table_scale
    last = table.shape[0] - 1
    if position <= 0.0:
        i, w = 0, 0.0
    elif position >= last:
        i, w = last - 1, 1.0
    else:
        i = int(position)
        w = position - i
    return (
        (1.0 - w) * table[i, 0] + w * table[i + 1, 0],
        (1.0 - w) * table[i, 1] + w * table[i + 1, 1],
        (1.0 - w) * table[i, 2] + w * table[i + 1, 2],
        (1.0 - w) * table[i, 3] + w * table[i + 1, 3],
    )


@numba.njit(inline="always", cache=True)
def classify_2d(value, magnitude, widgets, step_voxels):  # pragma: no cover - compiled
    """Premultiplied, step-corrected (r, g, b, a) of a (value, |∇f|) pair from triangle widgets."""
    transparency = 1.0
    total = 0.0
    r = 0.0
    g = 0.0
    b = 0.0
    for w in range(widgets.shape[0]):
        g_rel = magnitude - widgets[w, 6]
        if magnitude < widgets[w, 7] or magnitude > widgets[w, 8]:
            continue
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


@numba.njit(parallel=True, nogil=True, cache=True)
def composite_kernel(
    image,
    counts,
    row_start,
    row_stop,
    k,
    rays,
    data,
    grad,
    step,
    step_voxels,
    use_2d,
    table,
    table_low,
    table_scale,
    widgets,
    use_shading,
    shade,
    termination,
    background,
    empty,
    shift,
):  # pragma: no cover - compiled
    nz, ny, nx = data.shape
    height, width, _ = image.shape
    block_cols = (width + k - 1) // k
    for block_row in numba.prange(row_start, row_stop):
        taken = 0
        for block_col in range(block_cols):
            row, col = block_pixel(block_row, block_col, k, height, width)
            ox, oy, oz, ix, iy, iz, t_in, t_out, dx, dy, dz = setup_ray(row, col, rays, nx, ny, nz)
            n = sample_count(t_in, t_out, step)
            acc_r = 0.0
            acc_g = 0.0
            acc_b = 0.0
            acc_a = 0.0
            s = 0
            while s < n:
                t = t_in + s * step
                x = ox + t * ix
                y = oy + t * iy
                z = oz + t * iz
                x0, wx = cell(x, nx)
                y0, wy = cell(y, ny)
                z0, wz = cell(z, nz)
                bx = x0 >> shift
                by = y0 >> shift
                bz = z0 >> shift
                if empty[bz, by, bx]:
                    s = next_sample_after_block(
                        bx, by, bz, shift, ox, oy, oz, ix, iy, iz, t_in, step, s
                    )
                    continue
                taken += 1
                value = trilinear_cell(data, x0, y0, z0, wx, wy, wz)
                gx = gy = gz = gm = 0.0
                if use_2d:
                    gx, gy, gz, gm = trilinear_gradient(grad, x, y, z)
                    r, g, b, a = classify_2d(value, gm, widgets, step_voxels)
                else:
                    r, g, b, a = classify_1d(value, table, table_low, table_scale)
                if a > 0.0:
                    if use_shading:
                        if not use_2d:
                            gx, gy, gz, gm = trilinear_gradient(grad, x, y, z)
                        intensity = phong(gx, gy, gz, dx, dy, dz, rays, shade)
                        r = min(intensity * r, a)
                        g = min(intensity * g, a)
                        b = min(intensity * b, a)
                    weight = 1.0 - acc_a
                    acc_r += weight * r
                    acc_g += weight * g
                    acc_b += weight * b
                    acc_a += weight * a
                    if acc_a >= termination:
                        break
                s += 1
            rest = 1.0 - acc_a
            fill_block(
                image,
                block_row,
                block_col,
                k,
                acc_r + rest * background[0],
                acc_g + rest * background[1],
                acc_b + rest * background[2],
            )
        counts[block_row] = taken
