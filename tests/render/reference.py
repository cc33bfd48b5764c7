"""Float64 reference renderer: every mode, written straight from docs/rendering.md.

About this module: a slow, plain NumPy re-implementation of the ray caster that the tests hold
the fast Numba engine to (within 1/255 per channel). It is vectorised over pixels: every ray is
set up at once, then the loop runs over the sample index ``k`` with all rays advancing together.
Everything is float64; the gradient volume is computed here too, independently of the model's.
Clarity comes before speed: one small function per step of the pipeline.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from volvis.model import (
    Projection,
    RenderMode,
    RenderSettings,
    Shading,
    TransferFunction1D,
    Volume,
)
from volvis.model.settings import Clip, ClipPlane

#: Relative slack on the last sample of a ray (``t <= t_out + 1e-6 * step``), docs/rendering.md.
_LAST_SAMPLE_SLACK = 1e-6


@dataclass(frozen=True)
class Rays:
    """A bundle of rays in world space, clipped to the volume box.

    Attributes
    ----------
    origin, direction
        ``(P, 3)`` world start points and unit directions.
    t_in, t_out
        ``(P,)`` entry and exit parameters (world units along ``direction``).
    hit
        ``(P,)`` whether the ray meets the box at all.
    perspective
        Whether samples before the eye (``t < 0``) are skipped.
    jitter
        ``(P,)`` how far past ``t_in`` the first sample lies (``sampling.jitter``: the pixel's
        hash fraction of a step; else 0).
    """

    origin: np.ndarray
    direction: np.ndarray
    t_in: np.ndarray
    t_out: np.ndarray
    hit: np.ndarray
    perspective: bool
    jitter: np.ndarray


# --------------------------------------------------------------------------------------------
# Derived data
# --------------------------------------------------------------------------------------------


def _axis_derivative(data: np.ndarray, axis: int) -> np.ndarray:
    """Central difference ``0.5·(f(i+1) − f(i−1))`` along ``axis``, one-sided at the borders."""
    n = data.shape[axis]
    out = np.zeros_like(data)
    if n < 2:
        return out
    f = np.moveaxis(data, axis, 0)
    d = np.moveaxis(out, axis, 0)
    d[1:-1] = 0.5 * (f[2:] - f[:-2])
    d[0] = f[1] - f[0]
    d[-1] = f[-1] - f[-2]
    return out


def reference_gradient(data: np.ndarray) -> np.ndarray:
    """Gradient volume ``(nz, ny, nx, 4)`` float64: ``gx, gy, gz`` per voxel and ``|g|``."""
    f = np.asarray(data, dtype=np.float64)
    gx, gy, gz = (_axis_derivative(f, axis) for axis in (2, 1, 0))
    return np.stack([gx, gy, gz, np.sqrt(gx * gx + gy * gy + gz * gz)], axis=-1)


def _box_size(volume: Volume) -> np.ndarray:
    """Number of voxels along (x, y, z) as float64."""
    return np.asarray(volume.shape_xyz, dtype=np.float64)


def world_to_index(volume: Volume, points: np.ndarray) -> np.ndarray:
    """Index-space (x, y, z) positions of world points ``(..., 3)``."""
    spacing = np.asarray(volume.spacing, dtype=np.float64)
    return points / spacing + (_box_size(volume) - 1.0) / 2.0


def trilinear(array: np.ndarray, index_xyz: np.ndarray) -> np.ndarray:
    """Trilinear interpolation of ``array[z, y, x, ...]`` at index positions ``(P, 3)``.

    Positions are clamped into ``[0, n − 1]`` per axis first, so border samples are exact.
    """
    values = np.asarray(array, dtype=np.float64)
    shape_xyz = values.shape[2::-1]
    lows, highs, fracs = [], [], []
    for axis in range(3):
        n = shape_xyz[axis]
        x = np.clip(index_xyz[:, axis], 0.0, n - 1.0)
        i0 = np.minimum(np.floor(x), max(n - 2, 0)).astype(np.intp)
        lows.append(i0)
        highs.append(np.minimum(i0 + 1, n - 1))
        fracs.append(x - i0)
    result = 0.0
    for cz in (0, 1):
        for cy in (0, 1):
            for cx in (0, 1):
                weight = (
                    (fracs[0] if cx else 1.0 - fracs[0])
                    * (fracs[1] if cy else 1.0 - fracs[1])
                    * (fracs[2] if cz else 1.0 - fracs[2])
                )
                corner = values[
                    (highs[2] if cz else lows[2]),
                    (highs[1] if cy else lows[1]),
                    (highs[0] if cx else lows[0]),
                ]
                if corner.ndim > 1:
                    weight = weight[:, None]
                result = result + weight * corner
    return result


# --------------------------------------------------------------------------------------------
# Rays
# --------------------------------------------------------------------------------------------


def cast_pixels(settings: RenderSettings, interactive: bool) -> tuple[np.ndarray, np.ndarray]:
    """Rows and columns of the pixels that are cast (all of them, or every k-th block centre)."""
    height, width = settings.image.height, settings.image.width
    if not interactive:
        return np.arange(height), np.arange(width)
    k = settings.sampling.interactive_factor
    rows = np.minimum(np.arange(0, height, k) + k // 2, height - 1)
    cols = np.minimum(np.arange(0, width, k) + k // 2, width - 1)
    return rows, cols


def _pixel_offsets(settings: RenderSettings, rows: np.ndarray, cols: np.ndarray):
    """``u' = j + 0.5 − W/2`` and ``v' = H/2 − i − 0.5`` per cast pixel, flattened row-major."""
    height, width = settings.image.height, settings.image.width
    v, u = np.meshgrid(height / 2.0 - rows - 0.5, cols + 0.5 - width / 2.0, indexing="ij")
    return u.ravel(), v.ravel()


def _ray_starts(volume: Volume, settings: RenderSettings, rows: np.ndarray, cols: np.ndarray):
    """World origins and unit directions ``(P, 3)`` of the rays through the given pixels."""
    camera = settings.camera
    right, up, view = camera.basis()
    pan = camera.pan[0] * right + camera.pan[1] * up
    s = min(settings.image.width, settings.image.height)
    u, v = _pixel_offsets(settings, rows, cols)
    diagonal = volume.diagonal
    if camera.projection == Projection.ORTHOGRAPHIC:
        pixel = diagonal / (camera.zoom * s)
        origin = pan + (u * pixel)[:, None] * right + (v * pixel)[:, None] * up
        direction = np.broadcast_to(view, origin.shape).copy()
        return origin, direction
    half_fov = np.radians(camera.fov_deg) / 2.0
    tan_h = np.tan(half_fov) / camera.zoom
    dist = diagonal / (2.0 * np.tan(half_fov))
    eye = pan - dist * view
    direction = view + (tan_h * 2.0 * u / s)[:, None] * right + (tan_h * 2.0 * v / s)[:, None] * up
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    return np.broadcast_to(eye, direction.shape).copy(), direction


def box_bounds(volume: Volume, settings: RenderSettings) -> tuple[np.ndarray, np.ndarray]:
    """Index-space corners of the box rays are clipped to: ``clip.box`` cut to ``[0, n − 1]``
    (wholly beyond it: empty), else ``[0, n − 1]`` per axis."""
    upper = _box_size(volume) - 1.0
    box = settings.clip.box
    if box is None:
        return np.zeros(3), upper
    return np.asarray(box[0], float), np.minimum(np.asarray(box[1], float), upper)


def _plane_values(volume: Volume, plane, index: np.ndarray) -> np.ndarray:
    """``normal · (x − point)`` at voxel indices ``(N, 3)``, ``x = index × spacing + origin``
    (physical coordinates): kept where ≤ 0."""
    physical = index * np.asarray(volume.spacing) + np.asarray(volume.origin)
    return (physical - np.asarray(plane.point_xyz)) @ np.asarray(plane.normal_xyz, float)


def clip_to_box(
    volume: Volume, settings: RenderSettings, origin: np.ndarray, direction: np.ndarray
):
    """Slab test in index space, then each clipping plane: ``(t_in, t_out, hit)`` per ray."""
    spacing = np.asarray(volume.spacing, dtype=np.float64)
    o = world_to_index(volume, origin)
    d = direction / spacing
    lower, upper = box_bounds(volume, settings)
    count = len(origin)
    t_in = np.full(count, -np.inf)
    t_out = np.full(count, np.inf)
    inside = np.ones(count, dtype=bool)
    for axis in range(3):
        moving = d[:, axis] != 0.0
        with np.errstate(divide="ignore", invalid="ignore"):
            t0 = (lower[axis] - o[:, axis]) / d[:, axis]
            t1 = (upper[axis] - o[:, axis]) / d[:, axis]
        t_in = np.where(moving, np.maximum(t_in, np.minimum(t0, t1)), t_in)
        t_out = np.where(moving, np.minimum(t_out, np.maximum(t0, t1)), t_out)
        still = (o[:, axis] >= lower[axis]) & (o[:, axis] <= upper[axis])
        inside &= moving | still
    for plane in settings.clip.planes:
        start = _plane_values(volume, plane, o)
        slope = _plane_values(volume, plane, o + d) - start
        with np.errstate(divide="ignore", invalid="ignore"):
            crossing = -start / slope
        t_out = np.where(slope > 0.0, np.minimum(t_out, crossing), t_out)
        t_in = np.where(slope < 0.0, np.maximum(t_in, crossing), t_in)
        inside &= (slope != 0.0) | (start <= 0.0)
    return t_in, t_out, inside & (t_in <= t_out)


def make_rays(volume: Volume, settings: RenderSettings, rows, cols) -> Rays:
    """Rays through the given pixels, clipped to the volume box (or the crop box) and the
    clipping planes."""
    origin, direction = _ray_starts(volume, settings, rows, cols)
    t_in, t_out, hit = clip_to_box(volume, settings, origin, direction)
    perspective = settings.camera.projection == Projection.PERSPECTIVE
    jitter = np.zeros(len(origin))
    if settings.sampling.jitter:
        row, col = np.meshgrid(rows, cols, indexing="ij")
        jitter = _pixel_hash(row.ravel(), col.ravel()) * step_world(volume, settings)
    return Rays(origin, direction, t_in, t_out, hit, perspective, jitter)


def _pixel_hash(rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """A fraction in [0, 1) per pixel: the integer hash the engine's jittered rays use."""
    h = ((rows * 73856093) ^ (cols * 19349663)) & 0xFFFFFFFF
    h = ((h ^ (h >> 13)) * 1274126177) & 0xFFFFFFFF
    h ^= h >> 16
    return (h & 0xFFFFFF) / 16777216.0


def step_world(volume: Volume, settings: RenderSettings) -> float:
    """Distance between samples in world units: ``step_voxels · min(spacing)``."""
    return settings.sampling.step_voxels * min(volume.spacing)


def march(rays: Rays, step: float):
    """Yield ``(k, t, active)`` for sample index k = 0, 1, … while any ray still has a sample.

    ``active`` marks rays whose k-th sample ``t = t_in + k·step`` lies on the ray inside the box
    (``t <= t_out + 1e-6·step``) and, in perspective, not behind the eye.
    """
    t_in = np.where(rays.hit, rays.t_in + rays.jitter, 0.0)
    k = 0
    while True:
        t = t_in + k * step
        within = rays.hit & (t <= rays.t_out + _LAST_SAMPLE_SLACK * step)
        if not within.any():
            return
        active = within & (t >= 0.0) if rays.perspective else within
        yield k, t, active
        k += 1


def sample_points(volume: Volume, rays: Rays, t: np.ndarray) -> np.ndarray:
    """Index-space positions ``(P, 3)`` of the samples at parameters ``t``."""
    return world_to_index(volume, rays.origin + t[:, None] * rays.direction)


# --------------------------------------------------------------------------------------------
# Colour
# --------------------------------------------------------------------------------------------


def grey_of(volume: Volume, settings: RenderSettings, values: np.ndarray) -> np.ndarray:
    """Grey level ``clip((v − low) / (high − low), 0, 1)`` of values under the grey window."""
    low, high = settings.window.resolve(volume.value_range)
    return np.clip((values - low) / (high - low), 0.0, 1.0)


def shade(
    colour: np.ndarray,
    gradient: np.ndarray,
    light: np.ndarray,
    shading: Shading,
    volume: Volume,
) -> np.ndarray:
    """Phong-shaded colours ``(P, 3)``; samples with a (near) zero gradient keep their colour.

    Parameters
    ----------
    colour
        ``(P, 3)`` unshaded colours.
    gradient
        ``(P, ≥3)`` interpolated gradient channels ``gx, gy, gz`` in value units per voxel.
    light
        ``(P, 3)`` unit vectors towards the light (= the eye): ``L = H = V``.
    """
    return np.clip(intensity(gradient, light, shading, volume)[:, None] * colour, 0.0, 1.0)


def intensity(gradient, light, shading: Shading, volume: Volume) -> np.ndarray:
    """Phong's intensity ``(P,)`` at samples with these gradients (see ``shade``); 1 where the
    gradient is (near) zero."""
    g = gradient[:, :3] / np.asarray(volume.spacing, dtype=np.float64)
    magnitude = np.linalg.norm(g, axis=1)
    vmin, vmax = volume.value_range
    lit = magnitude >= 1e-6 * (vmax - vmin + 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        normal = -g / magnitude[:, None]
    n_dot_l = np.sum(normal * light, axis=1)
    d = np.abs(n_dot_l) if shading.two_sided else np.maximum(0.0, n_dot_l)
    d = np.where(lit, d, 0.0)
    phong = shading.ambient + shading.light_intensity * shading.diffuse * d
    phong = phong + shading.specular * d**shading.shininess
    return np.where(lit, phong, 1.0)


def _light(rays: Rays) -> np.ndarray:
    """Unit vectors from the samples towards the eye: ``−view`` (or ``−ray direction``)."""
    return -rays.direction


def _background(settings: RenderSettings, count: int) -> np.ndarray:
    """The background colour repeated ``count`` times, ``(count, 3)``."""
    return np.tile(np.asarray(settings.image.background, dtype=np.float64), (count, 1))


# --------------------------------------------------------------------------------------------
# Modes
# --------------------------------------------------------------------------------------------


def _grey_projection(volume: Volume, settings: RenderSettings, rays: Rays) -> np.ndarray:
    """MIP, MinIP or average of the in-box samples, drawn as grey; no sample: background."""
    mode = settings.mode
    count = len(rays.hit)
    accumulated = np.full(count, -np.inf if mode == RenderMode.MIP else np.inf)
    if mode == RenderMode.AVERAGE:
        accumulated = np.zeros(count)
    taken = np.zeros(count)
    for _k, t, active in march(rays, step_world(volume, settings)):
        value = trilinear(volume.data, sample_points(volume, rays, t))
        if mode == RenderMode.MIP:
            accumulated = np.where(active, np.maximum(accumulated, value), accumulated)
        elif mode == RenderMode.MINIP:
            accumulated = np.where(active, np.minimum(accumulated, value), accumulated)
        else:
            accumulated = np.where(active, accumulated + value, accumulated)
        taken += active
    if mode == RenderMode.AVERAGE:
        accumulated = accumulated / np.maximum(taken, 1.0)
    grey = grey_of(volume, settings, np.where(taken > 0, accumulated, 0.0))
    return np.where((taken > 0)[:, None], grey[:, None], _background(settings, count))


def _slicer_parameters(volume: Volume, settings: RenderSettings, rays: Rays) -> np.ndarray:
    """Ray parameter where each ray meets the slicing plane (NaN where it never does ahead)."""
    offset = settings.slicer.offset
    view = settings.camera.basis()[2]
    if not rays.perspective:
        return np.full(len(rays.hit), offset)
    along = rays.direction @ view
    t = (offset - rays.origin @ view) / along
    return np.where(t >= 0.0, t, np.nan)


def _slicer(volume: Volume, settings: RenderSettings, rays: Rays) -> np.ndarray:
    """One sample on the view-aligned plane: grey, or the TF colour over the background."""
    t = _slicer_parameters(volume, settings, rays)
    index = sample_points(volume, rays, np.nan_to_num(t))
    lower, upper = box_bounds(volume, settings)
    inside = ~np.isnan(t) & np.all((index >= lower) & (index <= upper), axis=1)
    for plane in settings.clip.planes:
        inside &= _plane_values(volume, plane, index) <= 0.0
    value = trilinear(volume.data, index)
    background = _background(settings, len(t))
    if settings.slicer.use_tf:
        rgba = settings.tf1d.evaluate(value)
        colour = rgba[:, 3:] * rgba[:, :3] + (1.0 - rgba[:, 3:]) * background
    else:
        colour = np.repeat(grey_of(volume, settings, value)[:, None], 3, axis=1)
    return np.where(inside[:, None], colour, background)


#: Pre-integration: an opacity of 1 has this extinction per voxel (docs/rendering.md).
_MAX_EXTINCTION = 1000.0
#: Midpoint-rule nodes over the values of one segment between two samples.
_SEGMENT_NODES = 1024


def _tf_entries(volume: Volume) -> np.ndarray:
    """Values at which the 1-D TF is tabulated (docs/rendering.md): every integer value of
    integer data (at most 65536 entries), else 4096 entries, over the volume's range."""
    low, high = volume.value_range
    if np.issubdtype(volume.data.dtype, np.integer):
        size = int(min(max(high - low + 1, 2), 65536))
    else:
        size = 4096
    return np.linspace(low, high if high > low else low + 1.0, size)


@functools.lru_cache(maxsize=4)
def _extinction_table(volume: Volume, tf1d: TransferFunction1D):
    """The TF's entries, their RGBA and their extinction ``τ = −ln(1 − a)`` (at most
    ``_MAX_EXTINCTION``); made once per volume and TF, not at every step of the march."""
    entries = _tf_entries(volume)
    rgba = tf1d.evaluate(entries)
    with np.errstate(divide="ignore"):
        return entries, rgba, np.minimum(-np.log(1.0 - rgba[:, 3]), _MAX_EXTINCTION)


def _segment_rgba(volume: Volume, settings: RenderSettings, front, back) -> np.ndarray:
    """Pre-integrated RGBA ``(P, 4)`` of segments whose value runs linearly from ``front`` to
    ``back``: the extinction ``τ = −ln(1 − a)`` (at most ``_MAX_EXTINCTION``) and ``c·τ`` are
    tabulated and linear between entries; their means over the segment (midpoint rule) give
    the opacity ``1 − exp(−d·τ̄)`` and the colour ``(c·τ)‾ / τ̄`` (step-corrected already)."""
    entries, rgba, tau = _extinction_table(volume, settings.tf1d)
    nodes = (np.arange(_SEGMENT_NODES) + 0.5) / _SEGMENT_NODES
    values = front[:, None] + nodes[None, :] * (back - front)[:, None]
    mean_tau = np.interp(values, entries, tau).mean(axis=1)
    out = np.zeros((len(front), 4))
    for c in range(3):
        mean_c_tau = np.interp(values, entries, rgba[:, c] * tau).mean(axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            out[:, c] = np.where(mean_tau > 0.0, mean_c_tau / mean_tau, 0.0)
    out[:, 3] = 1.0 - np.exp(-settings.sampling.step_voxels * mean_tau)
    return out


def _sample_rgba(volume, settings, index, gradient_volume, light) -> np.ndarray:
    """RGBA ``(P, 4)`` of samples through the mode's TF, shaded if enabled (not step-corrected)."""
    value = trilinear(volume.data, index)
    gradient = None
    if settings.mode == RenderMode.TF2D or settings.shading.enabled:
        gradient = trilinear(gradient_volume, index)
    if settings.mode == RenderMode.TF2D:
        rgba = settings.tf2d.evaluate(value, gradient[:, 3])
    else:
        rgba = settings.tf1d.evaluate(value)
    if settings.shading.enabled:
        rgba[:, :3] = shade(rgba[:, :3], gradient, light, settings.shading, volume)
    return rgba


@dataclass
class _SegmentEnds:
    """What pre-integration keeps of each ray's sample before: its value, whether it was on
    the ray, its extinction τ and its Phong intensity."""

    value: np.ndarray
    taken: np.ndarray
    tau: np.ndarray
    lit: np.ndarray


def _segment_step(volume, settings, index, gradient_volume, light, ends: _SegmentEnds):
    """RGBA ``(P, 4)`` (step-corrected) of the segments from the samples before to these, and
    the ends for the next step: colours shaded by the τ-weighted mean of the two ends'
    intensities (their mean where both are clear)."""
    value = trilinear(volume.data, index)
    rgba = _segment_rgba(volume, settings, ends.value, value)
    entries, _rgba, tau_entries = _extinction_table(volume, settings.tf1d)
    tau = np.interp(value, entries, tau_entries)
    lit = np.ones(len(value))
    if settings.shading.enabled:
        gradient = trilinear(gradient_volume, index)
        lit = intensity(gradient, light, settings.shading, volume)
        total = ends.tau + tau
        with np.errstate(divide="ignore", invalid="ignore"):
            weighted = np.where(
                total > 0.0, (ends.tau * ends.lit + tau * lit) / total, 0.5 * (ends.lit + lit)
            )
        rgba[:, :3] = np.clip(weighted[:, None] * rgba[:, :3], 0.0, 1.0)
    return rgba, _SegmentEnds(value, ends.taken, tau, lit)


def _composite(volume: Volume, settings: RenderSettings, rays: Rays) -> np.ndarray:
    """Front-to-back over operator with opacity correction and early ray termination; with
    pre-integration (1-D TF), each sample after a ray's first adds the segment from the sample
    before it."""
    count = len(rays.hit)
    colour = np.zeros((count, 3))
    opacity = np.zeros(count)
    running = np.ones(count, dtype=bool)
    step_voxels = settings.sampling.step_voxels
    threshold = settings.sampling.early_termination
    gradient_volume = reference_gradient(volume.data)
    segments = settings.sampling.pre_integrated and settings.mode == RenderMode.COMPOSITE
    zeros = np.zeros(count)
    ends = _SegmentEnds(zeros, np.zeros(count, dtype=bool), zeros, np.ones(count))
    for _k, t, active in march(rays, step_world(volume, settings)):
        index = sample_points(volume, rays, t)
        if segments:
            rgba, ends = _segment_step(volume, settings, index, gradient_volume, _light(rays), ends)
            alpha = np.where(active & running & ends.taken, rgba[:, 3], 0.0)
            ends.taken = active
        else:
            rgba = _sample_rgba(volume, settings, index, gradient_volume, _light(rays))
            alpha = np.where(active & running, 1.0 - (1.0 - rgba[:, 3]) ** step_voxels, 0.0)
        colour += ((1.0 - opacity) * alpha)[:, None] * rgba[:, :3]
        opacity += (1.0 - opacity) * alpha
        if threshold < 1.0:
            running &= ~(active & (opacity >= threshold))
    return colour + (1.0 - opacity)[:, None] * _background(settings, count)


def _isosurface(volume: Volume, settings: RenderSettings, rays: Rays) -> np.ndarray:
    """First crossing of the iso value, refined linearly between samples, shaded, opaque."""
    count = len(rays.hit)
    iso = settings.isosurface.value
    step = step_world(volume, settings)
    found = np.zeros(count, dtype=bool)
    t_hit = np.zeros(count)
    t_prev = np.zeros(count)
    v_prev = np.zeros(count)
    has_prev = np.zeros(count, dtype=bool)
    for _k, t, active in march(rays, step):
        searching = active & ~found
        value = trilinear(volume.data, sample_points(volume, rays, t))
        crossing = searching & (value >= iso)
        with np.errstate(divide="ignore", invalid="ignore"):
            refined = t_prev + step * (iso - v_prev) / (value - v_prev)
        t_hit = np.where(crossing, np.where(has_prev, refined, t), t_hit)
        found |= crossing
        t_prev = np.where(searching, t, t_prev)
        v_prev = np.where(searching, value, v_prev)
        has_prev |= searching
    gradient = trilinear(reference_gradient(volume.data), sample_points(volume, rays, t_hit))
    base = np.tile(np.asarray(settings.isosurface.color, dtype=np.float64), (count, 1))
    colour = shade(base, gradient, _light(rays), settings.shading, volume)
    return np.where(found[:, None], colour, _background(settings, count))


_MODES = {
    RenderMode.SLICER: _slicer,
    RenderMode.MIP: _grey_projection,
    RenderMode.MINIP: _grey_projection,
    RenderMode.AVERAGE: _grey_projection,
    RenderMode.COMPOSITE: _composite,
    RenderMode.TF2D: _composite,
    RenderMode.ISOSURFACE: _isosurface,
}


def _capped(volume: Volume, settings: RenderSettings, rays: Rays, rgb: np.ndarray) -> np.ndarray:
    """Caps: where a ray enters what is kept through a clipping plane (the plane's crossing is
    the ray's entry and the ray runs into the kept side), the sample there, grey through the
    window or coloured and weighted by the 1-D TF, laid over the ray's colour (not for the
    slicer)."""
    cap = settings.clip.cap
    if cap == "none" or settings.mode == RenderMode.SLICER:
        return rgb
    o = world_to_index(volume, rays.origin)
    d = rays.direction / np.asarray(volume.spacing, dtype=np.float64)
    for plane in settings.clip.planes:
        start = _plane_values(volume, plane, o)
        slope = _plane_values(volume, plane, o + d) - start
        with np.errstate(divide="ignore", invalid="ignore"):
            crossing = -start / slope
        entered = rays.hit & (slope < 0.0) & (crossing == rays.t_in)
        if rays.perspective:
            entered &= crossing >= 0.0
        value = trilinear(volume.data, sample_points(volume, rays, np.nan_to_num(crossing)))
        if cap == "grey":
            colour, alpha = np.repeat(grey_of(volume, settings, value)[:, None], 3, axis=1), 1.0
        else:
            rgba = settings.tf1d.evaluate(value)
            colour, alpha = rgba[:, 3:] * rgba[:, :3], rgba[:, 3:]
        rgb = np.where(entered[:, None], colour + (1.0 - alpha) * rgb, rgb)
    return rgb


def _draw(volume: Volume, settings: RenderSettings, rays: Rays) -> np.ndarray:
    """The ``(P, 3)`` colours of the rays in the settings' mode, capped."""
    return _capped(volume, settings, rays, _MODES[settings.mode](volume, settings, rays))


def _fill_blocks(cast: np.ndarray, settings: RenderSettings) -> np.ndarray:
    """Expand the block-centre image ``(hb, wb, 3)`` to full size, each k×k block constant."""
    k = settings.sampling.interactive_factor
    height, width = settings.image.height, settings.image.width
    full = np.repeat(np.repeat(cast, k, axis=0), k, axis=1)
    return full[:height, :width]


def as_slab(volume: Volume) -> Volume:
    """The volume with every single-voxel axis doubled: a slab one spacing thick (docs)."""
    data = volume.data
    for axis in range(3):
        if data.shape[axis] == 1:
            data = np.repeat(data, 2, axis=axis)
    if data is volume.data:
        return volume
    return Volume(data, spacing=volume.spacing, origin=volume.origin, name=volume.name)


def reference_render(
    volume: Volume, settings: RenderSettings, interactive: bool = False
) -> np.ndarray:
    """Render ``volume`` with ``settings`` in float64.

    Parameters
    ----------
    volume
        The volume to render.
    settings
        Every setting of the image (mode, camera, TFs, shading, sampling, size, background).
    interactive
        Cast only every k-th pixel (``sampling.interactive_factor``) and fill its k×k block.

    Returns
    -------
    numpy.ndarray
        float64 ``(H, W, 3)`` RGB in [0, 1], row 0 at the top.
    """
    volume = as_slab(volume)
    rows, cols = cast_pixels(settings, interactive)
    rays = make_rays(volume, settings, rows, cols)
    if settings.clip.cut is None:
        rgb = _draw(volume, settings, rays)
    else:
        rgb = _front_and_back(volume, settings, rays, rows, cols)
    rgb = rgb.reshape(len(rows), len(cols), 3)
    return _fill_blocks(rgb, settings) if interactive else rgb


# --------------------------------------------------------------------------------------------
# Front and back
# --------------------------------------------------------------------------------------------


def _half(settings: RenderSettings, normal_xyz, **sides) -> RenderSettings:
    """``settings`` without the cut, keeping the side of it ``normal_xyz`` points away from."""
    cut, clip = settings.clip.cut, settings.clip
    plane = ClipPlane(point_xyz=cut.point_xyz, normal_xyz=normal_xyz)
    kept = Clip(box=clip.box, planes=(*clip.planes, plane), cap=clip.cap)
    return settings.model_copy(update={"clip": kept, **sides})


def _premultiplied(volume: Volume, settings: RenderSettings, rows, cols) -> np.ndarray:
    """``(P, 4)`` premultiplied colour and opacity of a frame: every mode lays its colour over
    the background linearly, so the frames over black and over white give both."""
    layers = []
    for background in ((0.0, 0.0, 0.0), (1.0, 1.0, 1.0)):
        image = settings.image.model_copy(update={"background": background})
        over = settings.model_copy(update={"image": image})
        layers.append(_draw(volume, over, make_rays(volume, over, rows, cols)))
    over_black, over_white = layers
    alpha = 1.0 - (over_white - over_black).mean(axis=1)
    return np.concatenate([over_black, alpha[:, None]], axis=1)


def _front_and_back(volume: Volume, settings: RenderSettings, rays: Rays, rows, cols):
    """The front half (the side the cut's normal points to, drawn with ``cut.front``) and the
    back half (drawn with the settings), the one each ray enters first laid over the other."""
    cut = settings.clip.cut
    front = cut.front
    back_rgba = _premultiplied(volume, _half(settings, cut.normal_xyz), rows, cols)
    front_rgba = np.zeros_like(back_rgba)
    if front.mode is not None:
        sides = {"mode": front.mode}
        for name in ("tf1d", "tf2d", "isosurface"):
            if getattr(front, name) is not None:
                sides[name] = getattr(front, name)
        inverse = tuple(-c for c in cut.normal_xyz)
        front_rgba = front.opacity * _premultiplied(
            volume, _half(settings, inverse, **sides), rows, cols
        )
    # A ray whose direction runs against the normal goes from the front half to the back half.
    front_first = (rays.direction @ np.asarray(cut.normal_xyz, dtype=np.float64) < 0.0)[:, None]
    near = np.where(front_first, front_rgba, back_rgba)
    far = np.where(front_first, back_rgba, front_rgba)
    behind = far[:, :3] + (1.0 - far[:, 3:]) * _background(settings, len(near))
    return near[:, :3] + (1.0 - near[:, 3:]) * behind
