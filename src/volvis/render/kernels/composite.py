"""Front-to-back compositing through the 1-D transfer function or Levoy's 2-D triangle widgets.

About this technique (specification §2.1.4, §2.2; docs/rendering.md): along each ray, from the eye
away, every sample is classified to a colour c and opacity a — by the baked 1-D table
(value → premultiplied, step-corrected RGBA), pre-integrated over the segment from the sample
before (``lut.bake_integrals``: opacity ``1 − exp(−d·ΔT/Δx)``, colour ``ΔK/ΔT``; none for a
ray's first sample) or by the triangle widgets in (value, |∇f|) space,
``α = αv·(1 − |fv − f| / (r·(|∇f| − g_base)))`` inside ``[g_min, g_max]``, combined as
``1 − Π(1 − α_i)`` with α-weighted colours and corrected for the step. Optionally Phong-shaded,
it is laid under what is in front with the over operator ``C += (1 − A)·a·c; A += (1 − A)·a``;
the ray stops once A reaches the early-termination threshold and jumps over blocks the transfer
function makes fully transparent. The ray's colour C and opacity A go to ``cast_row``, where the
background shows through ``1 − A``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from volvis.render.kernels.cast import cast_row, cast_slot, frame_slots
from volvis.render.kernels.common import phong
from volvis.render.lut import (
    W_BLUE,
    W_G_BASE,
    W_G_MAX,
    W_G_MIN,
    W_GREEN,
    W_INTENSITY,
    W_OPACITY,
    W_REACH,
    W_RED,
)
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
    trilinear,
    trilinear_cell,
    trilinear_gradient,
    walk_start,
)

#: Samples beyond the next one whose voxels and gradients a shading or 2-D march prefetches.
_PREFETCH_SAMPLES = 4

#: ``1 − exp(−y)`` on ``y = i / _DEPTH_SCALE`` for a segment's optical depth y, linearly
#: interpolated (error below 2e-6, and cheaper than libm's ``expm1`` per sample); beyond the last
#: entry a segment is opaque to 1e-7.
_DEPTH_SCALE = 256.0
_OPACITY_OF_DEPTH = -np.expm1(-np.arange(16 * 256 + 1) / _DEPTH_SCALE)


class CompositeParams(NamedTuple):
    """What a compositing march reads besides the voxels (built by ``arguments``)."""

    gradient: np.ndarray
    """Flat float32 gradient volume ``[z, y, x, (gx, gy, gz, |g|)]`` (a stand-in if unread)."""
    step: float
    """Distance between samples, world units."""
    step_voxels: float
    """The same in units of the smallest spacing (the opacity correction's exponent)."""
    use_2d: bool
    """Classify by the triangle widgets (else by the 1-D table)."""
    table: np.ndarray
    """Baked 1-D table: premultiplied, step-corrected RGBA (``lut.Table1D``)."""
    table_low: float
    table_scale: float
    pre_integrated: bool
    """Classify the segments between samples through ``integrals`` (else each sample)."""
    integrals: np.ndarray
    """Pre-integration table on the 1-D table's entries: ``T, K`` and ``τ, c·τ`` per entry
    (``lut.bake_integrals``; the 1-D table again where unread)."""
    widgets: np.ndarray
    """Triangle widgets, one row each (columns ``lut.W_*``)."""
    g_low: float
    """Smallest |∇f| some visible widget accepts."""
    g_high: float
    """Largest |∇f| some visible widget accepts."""
    use_shading: bool
    shade: np.ndarray
    """Phong's constants (a one-element ``common.SHADE`` array)."""
    termination: float
    """Opacity at which a ray stops (inf: never)."""
    leaps: np.ndarray
    """Leap maps per octant of ray directions of the blocks the TF makes transparent."""
    shift: int
    """Blocks of the leap maps are ``2**shift`` cells a side."""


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
def integrals_at(value, integrals, table_low, table_scale):  # pragma: no cover - compiled
    """``(i, w, T, K_r, K_g, K_b, τ)``: the table entry at or below ``value``, the fraction of
    its cell, the integrals there (quadratic within the cell: τ and c·τ are linear) and τ."""
    last = integrals.shape[0] - 1
    position = min(max((value - table_low) * table_scale, 0.0), float(last))
    i = min(int(position), last - 1)
    w = position - i
    half = 0.5 * w
    return (
        i,
        w,
        integrals[i, 0] + w * (integrals[i, 4] + half * (integrals[i + 1, 4] - integrals[i, 4])),
        integrals[i, 1] + w * (integrals[i, 5] + half * (integrals[i + 1, 5] - integrals[i, 5])),
        integrals[i, 2] + w * (integrals[i, 6] + half * (integrals[i + 1, 6] - integrals[i, 6])),
        integrals[i, 3] + w * (integrals[i, 7] + half * (integrals[i + 1, 7] - integrals[i, 7])),
        integrals[i, 4] + w * (integrals[i + 1, 4] - integrals[i, 4]),
    )


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def opacity_of_depth(depth):  # pragma: no cover - compiled
    """``1 − exp(−depth)`` from ``_OPACITY_OF_DEPTH`` (1 past its end)."""
    position = depth * _DEPTH_SCALE
    last = _OPACITY_OF_DEPTH.shape[0] - 1
    if not position < last:
        return 1.0
    i = int(position)
    w = position - i
    return _OPACITY_OF_DEPTH[i] + w * (_OPACITY_OF_DEPTH[i + 1] - _OPACITY_OF_DEPTH[i])


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def classify_segment(front, back, integrals, step_voxels):  # pragma: no cover - compiled
    """Premultiplied (r, g, b, a) of a segment ``step_voxels`` long between two samples
    (``integrals_at`` of each): the means of τ and c·τ over the values between them, at the
    midpoint within one entry's cell, else from the differences of T and K."""
    i_f, w_f, t_f, r_f, g_f, b_f, _tau_f = front
    i_b, w_b, t_b, r_b, g_b, b_b, _tau_b = back
    if i_f == i_b:
        mid = 0.5 * (w_f + w_b)
        tau = integrals[i_b, 4] + mid * (integrals[i_b + 1, 4] - integrals[i_b, 4])
        r = integrals[i_b, 5] + mid * (integrals[i_b + 1, 5] - integrals[i_b, 5])
        g = integrals[i_b, 6] + mid * (integrals[i_b + 1, 6] - integrals[i_b, 6])
        b = integrals[i_b, 7] + mid * (integrals[i_b + 1, 7] - integrals[i_b, 7])
    else:
        inverse = 1.0 / ((i_b + w_b) - (i_f + w_f))
        tau = (t_b - t_f) * inverse
        r = (r_b - r_f) * inverse
        g = (g_b - g_f) * inverse
        b = (b_b - b_f) * inverse
    if not tau > 0.0:
        return 0.0, 0.0, 0.0, 0.0
    alpha = opacity_of_depth(step_voxels * tau)
    scale = alpha / tau
    return r * scale, g * scale, b * scale, alpha


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def segment_intensity(front, lit_front, back, lit_back):  # pragma: no cover - compiled
    """Phong intensity of a segment: its ends' intensities weighted by their extinction τ (the
    last of ``integrals_at``), where its opacity comes from; the mean where both are clear."""
    tau_f, tau_b = front[6], back[6]
    total = tau_f + tau_b
    if total > 0.0:
        return (tau_f * lit_front + tau_b * lit_back) / total
    return 0.5 * (lit_front + lit_back)


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def classify_2d(value, magnitude, widgets, step_voxels):  # pragma: no cover - compiled
    """Premultiplied, step-corrected (r, g, b, a) of a (value, |∇f|) pair from triangle widgets."""
    transparency = 1.0
    total = 0.0
    r = 0.0
    g = 0.0
    b = 0.0
    for w in range(widgets.shape[0]):
        if magnitude < widgets[w, W_G_MIN] or magnitude > widgets[w, W_G_MAX]:
            continue
        g_rel = magnitude - widgets[w, W_G_BASE]
        distance = abs(widgets[w, W_INTENSITY] - value)
        if g_rel > 0.0:
            reach = widgets[w, W_REACH] * g_rel
            if distance > reach:
                continue
            alpha = widgets[w, W_OPACITY] * (1.0 - distance / reach)
        elif g_rel == 0.0 and distance == 0.0:
            alpha = widgets[w, W_OPACITY]
        else:
            continue
        transparency *= 1.0 - alpha
        total += alpha
        r += alpha * widgets[w, W_RED]
        g += alpha * widgets[w, W_GREEN]
        b += alpha * widgets[w, W_BLUE]
    if total <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    alpha = 1.0 - transparency
    if step_voxels != 1.0:
        alpha = 1.0 - math.exp(step_voxels * math.log1p(-alpha)) if alpha < 1.0 else 1.0
    scale = alpha / total
    return r * scale, g * scale, b * scale, alpha


@numba.njit(cache=True, fastmath=FASTMATH)
def march_composite(
    grid, ox, oy, oz, ix, iy, iz, t_in, t_out, t_first, stop, dx, dy, dz, params, hint
):  # pragma: no cover
    """Composite one ray; ``params`` is a :class:`CompositeParams`."""
    grad, step, shift = params.gradient, params.step, params.shift
    nx, ny, nz = grid.nx, grid.ny, grid.nz
    n = sample_count(t_in, t_out, step)
    acc_r = 0.0
    acc_g = 0.0
    acc_b = 0.0
    acc_a = 0.0
    taken = 0
    if n == 0:
        return 0.0, 0.0, 0.0, 0.0, taken, hint
    inv_step = 1.0 / step
    rx, ry, rz = reciprocals(ix, iy, iz)
    s = first_sample(t_first, t_in, inv_step)
    ex, ey, ez = ix * step, iy * step, iz * step
    lead_x, lead_y, lead_z = _PREFETCH_SAMPLES * ex, _PREFETCH_SAMPLES * ey, _PREFETCH_SAMPLES * ez
    t_start = t_in + s * step
    walk = walk_start(ox, oy, oz, ix, iy, iz, rx, ry, rz, t_start, nx, ny, nz, shift)
    ray = (ox, oy, oz, ix, iy, iz, rx, ry, rz, t_in)
    ahead = params.leaps[octant(ix, iy, iz)]
    use_2d, use_shading, shade = params.use_2d, params.use_shading, params.shade[0]
    reads_gradient = use_2d or use_shading
    termination = min(params.termination, stop)
    pre_integrated, integrals = params.pre_integrated, params.integrals
    table_low, table_scale = params.table_low, params.table_scale
    front = integrals_at(0.0, integrals, table_low, table_scale)
    front_k = -2
    lit_front = lit_back = intensity = 1.0
    while s < n and acc_a < termination:
        s, s_end, walk = next_segment(walk, ahead, s, n, ray, step, inv_step, (nx, ny, nz), shift)
        stop = s_end
        if pre_integrated:
            # Segments reach one sample past the block (into a skipped one) and none twice.
            stop = min(s_end + 1, n) if s_end > s else s_end
            s = max(s, front_k + 1)
        taken += stop - s
        t = t_in + s * step
        x, y, z = ox + t * ix, oy + t * iy, oz + t * iz
        for k in range(s, stop):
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
                if magnitude < params.g_low or magnitude > params.g_high:
                    continue
                value = trilinear_cell(grid, x0, y0, z0, wx, wy, wz)
                r, g, b, a = classify_2d(value, magnitude, params.widgets, params.step_voxels)
            elif pre_integrated:
                back = integrals_at(
                    trilinear_cell(grid, x0, y0, z0, wx, wy, wz), integrals, table_low, table_scale
                )
                if use_shading:
                    gx, gy, gz = gradient_cell(grad, grid, x0, y0, z0, wx, wy, wz)
                    lit_back = phong(gx, gy, gz, dx, dy, dz, shade)
                if front_k != k - 1 and k > 0:
                    t_front = t_in + (k - 1) * step
                    fx, fy, fz = ox + t_front * ix, oy + t_front * iy, oz + t_front * iz
                    front = integrals_at(
                        trilinear(grid, fx, fy, fz), integrals, table_low, table_scale
                    )
                    if use_shading:
                        hx, hy, hz, _magnitude = trilinear_gradient(grad, grid, fx, fy, fz)
                        lit_front = phong(hx, hy, hz, dx, dy, dz, shade)
                r, g, b, a = classify_segment(front, back, integrals, params.step_voxels)
                if k == 0:
                    a = 0.0  # no segment ends at a ray's first sample
                intensity = segment_intensity(front, lit_front, back, lit_back)
                front = back
                front_k = k
                lit_front = lit_back
            else:
                value = trilinear_cell(grid, x0, y0, z0, wx, wy, wz)
                r, g, b, a = classify_1d(value, params.table, table_low, table_scale)
            if a <= 0.0:
                continue
            if use_shading:
                if not pre_integrated:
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
                taken -= stop - 1 - k
                break
        s = s_end
    return acc_r, acc_g, acc_b, acc_a, taken, hint


@numba.njit(cache=True, fastmath=FASTMATH)
def composite_row(image, block_row, view, grid, params):  # pragma: no cover - compiled
    """Compositing: casts one block row (see ``cast_row``)."""
    return cast_row(image, block_row, view, grid, march_composite, params)


@numba.njit(parallel=True, nogil=True, cache=True, fastmath=FASTMATH)
def composite_kernel(image, counts, frame, grid, params):  # pragma: no cover
    """Compositing kernel: casts the block rows of ``frame`` (see ``cast_slot``)."""
    for slot in numba.prange(frame_slots(frame)):
        cast_slot(image, counts, frame, slot, grid, composite_row, params)
