"""The value probe: what one pixel of a frame shows, as a position and a value.

About this module: one pixel's ray is set up as the kernels set it up (``rays.ray_parameters``,
clipped to the box of voxel centres, samples ``step`` apart from the entry; docs/rendering.md)
and marched in NumPy, float64, so a probe costs well under a millisecond and needs no kernel.
Which sample a technique's pixel is "about":

- compositing (1-D and 2-D TF): the sample at which the accumulated opacity first reaches
  :data:`VISIBLE_OPACITY` (or the early-termination threshold, where that is lower) — the depth
  the eye reads as the surface; a ray that never gets there gives the sample that adds the
  most to the pixel (weight ``(1 − A)·a``). Samples are classified as the engine does: the
  baked 1-D table or the triangle widgets, with the step's opacity correction, or with
  pre-integration each sample by the segment that ends there (the first by none).
- isosurface: the refined hit (``t_prev + step·(iso − v_prev)/(v − v_prev)``).
- MIP / MinIP: the (first) sample with the largest / smallest value.
- average: the mean of the ray's samples (no single position).
- slicer: the plane's sample.

None where the pixel shows only the background: the ray misses the box, or no sample is
visible.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from volvis.model.settings import RenderMode, RenderSettings
from volvis.model.transfer import opacity_for_step
from volvis.model.volume import Volume
from volvis.render.arguments import jitter_world, opacity_steps, step_world
from volvis.render.cut import front_first, halves
from volvis.render.derived import kernel_data, kernel_gradient
from volvis.render.lut import bake_1d, bake_integrals, segment_rgba
from volvis.render.rays import clip_rows, crop_corners, ray_parameters
from volvis.render.sampling import pixel_jitter

#: Accumulated opacity at which a compositing ray's sample counts as what the pixel shows.
VISIBLE_OPACITY = 0.5
#: The kernels' tolerances: a ray direction below this is parallel to an axis (``sampling``),
#: and the slicer's point may lie this far outside the box.
_PARALLEL = 1e-9
_INSIDE = 1e-6


@dataclass(frozen=True)
class Probe:
    """What one pixel shows.

    Attributes
    ----------
    what
        Which sample it is: "first visible", "surface", "maximum", "minimum", "mean", "slice".
    value
        The (trilinear) value there; for the average, the mean along the ray.
    index_xyz
        The sample's index-space position (x, y, z voxels); None for the average.
    position
        The same in physical units (``volume.origin + index · spacing``); None for the average.
    gradient_magnitude
        |∇f| there (value units per voxel); None for the average or before the volume's
        gradient is computed.
    """

    what: str
    value: float
    index_xyz: tuple[float, float, float] | None
    position: tuple[float, float, float] | None
    gradient_magnitude: float | None


@dataclass(frozen=True)
class _Ray:
    """One pixel's ray in index space: ``origin + t·direction`` (t in world units)."""

    origin: np.ndarray
    direction: np.ndarray
    world_origin: np.ndarray
    world_direction: np.ndarray
    t_min: float
    jitter: float
    """How far the first sample moves past where the ray enters (``sampling.setup_ray``)."""


def _ray(volume: Volume, settings: RenderSettings, row: int, column: int) -> _Ray:
    """The ray of pixel (row, column), as ``setup_ray`` in ``sampling`` builds it."""
    image = settings.image
    rays = ray_parameters(
        volume,
        kernel_data(volume).shape,
        settings.camera,
        image.width,
        image.height,
        settings.clip,
    )[0]

    def vector(name: str) -> np.ndarray:
        return np.array([rays[name][axis] for axis in "xyz"], dtype=np.float64)

    origin = (
        vector("origin") + column * vector("origin_per_column") + row * vector("origin_per_row")
    )
    direction = (
        vector("direction")
        + column * vector("direction_per_column")
        + row * vector("direction_per_row")
    )
    direction /= np.linalg.norm(direction)
    scale, centre = vector("inverse_spacing"), vector("centre_index")
    jitter = pixel_jitter.py_func(row, column) * jitter_world(volume, settings)
    index_origin, index_direction = origin * scale + centre, direction * scale
    return _Ray(index_origin, index_direction, origin, direction, float(rays["t_min"]), jitter)


def _clip(
    ray: _Ray, settings: RenderSettings, volume: Volume, grid_shape_zyx
) -> tuple[float, float]:
    """``(t_in, t_out)`` of the ray inside the index-space box (the crop box or the box of
    voxel centres) and on the kept side of the clipping planes (``t_in > t_out``: missed)."""
    lower, upper = crop_corners(settings.clip.box, grid_shape_zyx)
    t_in, t_out = ray.t_min, np.inf
    for origin, direction, low, high in zip(ray.origin, ray.direction, lower, upper, strict=True):
        if abs(direction) < _PARALLEL:
            if origin < low - _PARALLEL or origin > high + _PARALLEL:
                return np.inf, -np.inf
            continue
        t0, t1 = sorted(((low - origin) / direction, (high - origin) / direction))
        t_in, t_out = max(t_in, t0), min(t_out, t1)
    for row in clip_rows(settings.clip.planes, volume)[: len(settings.clip.planes)]:
        start, slope = row[:3] @ ray.origin + row[3], row[:3] @ ray.direction
        if abs(slope) < _PARALLEL:
            if start < 0.0:
                return np.inf, -np.inf
        elif slope > 0.0:
            t_in = max(t_in, -start / slope)
        else:
            t_out = min(t_out, -start / slope)
    return t_in + ray.jitter, t_out


def trilinear(array: np.ndarray, index_xyz: np.ndarray) -> np.ndarray:
    """Trilinear values of ``array[z, y, x]`` at index positions ``(P, 3)``, clamped into the
    grid (as ``sampling.cell``: needs at least two voxels per axis)."""
    shape_xyz = array.shape[2::-1]
    corners, weights = [], []
    for axis, n in enumerate(shape_xyz):
        position = np.clip(index_xyz[:, axis], 0.0, n - 1.0)
        low = np.minimum(position.astype(np.intp), n - 2)
        corners.append(low)
        weights.append(position - low)
    (x0, y0, z0), (a, b, c) = corners, weights
    total = np.zeros(len(index_xyz))
    for dz, wz in ((0, 1.0 - c), (1, c)):
        for dy, wy in ((0, 1.0 - b), (1, b)):
            for dx, wx in ((0, 1.0 - a), (1, a)):
                total += wx * wy * wz * array[z0 + dz, y0 + dy, x0 + dx]
    return total


def probe(volume: Volume, settings: RenderSettings, row: int, column: int) -> Probe | None:
    """What pixel (row, column) of the frame ``settings`` describe shows (module docstring);
    with a cutting plane, what the half the ray meets first shows, else the other half."""
    if settings.clip.cut is not None:
        front, back = halves(settings)
        order = (front, back) if front_first(volume, settings) else (back, front)
        found = (probe(volume, half, row, column) for half in order if half is not None)
        return next((result for result in found if result is not None), None)
    ray = _ray(volume, settings, row, column)
    grid = kernel_data(volume)
    if settings.mode is RenderMode.SLICER:
        return _slice(volume, settings, ray, grid)
    t_in, t_out = _clip(ray, settings, volume, grid.shape)
    if not t_out >= t_in:
        return None
    step = step_world(volume, settings)
    t = t_in + step * np.arange(int(np.floor((t_out - t_in) / step + 1e-6)) + 1)
    positions = ray.origin + t[:, None] * ray.direction
    values = trilinear(grid, positions)
    if settings.mode is RenderMode.AVERAGE:
        return Probe("mean", float(values.mean()), None, None, None)
    if settings.mode is RenderMode.ISOSURFACE:
        return _surface(volume, settings, ray, grid, t, values)
    if settings.mode in (RenderMode.MIP, RenderMode.MINIP):
        maximum = settings.mode is RenderMode.MIP
        k = int(np.argmax(values) if maximum else np.argmin(values))
        return _at(volume, "maximum" if maximum else "minimum", positions[k], values[k])
    return _visible(volume, settings, positions, values)


def _at(volume: Volume, what: str, index_xyz: np.ndarray, value: float) -> Probe:
    """A probe of the sample at ``index_xyz``, its position and |∇f| added."""
    index = tuple(float(i) for i in index_xyz)
    position = tuple(
        float(o + i * s) for o, i, s in zip(volume.origin, index, volume.spacing, strict=True)
    )
    magnitude = None
    if volume.has_gradient:
        magnitude = float(trilinear(kernel_gradient(volume)[..., 3], index_xyz[None])[0])
    return Probe(what, float(value), index, position, magnitude)


def _opacities(
    volume: Volume, settings: RenderSettings, positions: np.ndarray, values: np.ndarray
) -> np.ndarray | None:
    """Step-corrected opacity of each sample as the engine classifies it (None: the 2-D TF
    before the gradient volume is computed)."""
    step_voxels = opacity_steps(volume, settings)
    if settings.mode is RenderMode.TF2D:
        if not volume.has_gradient:
            return None
        magnitudes = trilinear(kernel_gradient(volume)[..., 3], positions)
        return opacity_for_step(settings.tf2d.evaluate(values, magnitudes)[:, 3], step_voxels)
    if settings.sampling.pre_integrated:
        integrals = bake_integrals(settings.tf1d, volume)
        segments = segment_rgba(integrals, values[:-1], values[1:], step_voxels)
        return np.concatenate([[0.0], segments[:, 3]])
    table = bake_1d(settings.tf1d, volume, step_voxels)
    return np.interp(table.index_of(values), np.arange(len(table.rgba)), table.rgba[:, 3])


def _visible(
    volume: Volume, settings: RenderSettings, positions: np.ndarray, values: np.ndarray
) -> Probe | None:
    """Compositing: the sample where the accumulated opacity reaches the visible threshold."""
    alpha = _opacities(volume, settings, positions, values)
    if alpha is None:
        return None
    transparency = np.cumprod(1.0 - alpha)
    threshold = min(VISIBLE_OPACITY, settings.sampling.early_termination)
    reached = np.flatnonzero(1.0 - transparency >= threshold)
    if len(reached):
        k = int(reached[0])
    else:
        weights = np.concatenate([[1.0], transparency[:-1]]) * alpha
        if weights.max() <= 0.0:
            return None
        k = int(np.argmax(weights))
    return _at(volume, "first visible", positions[k], values[k])


def _surface(
    volume: Volume,
    settings: RenderSettings,
    ray: _Ray,
    grid: np.ndarray,
    t: np.ndarray,
    values: np.ndarray,
) -> Probe | None:
    """Isosurface: the first sample at or above the iso value, moved back to the crossing."""
    iso = settings.isosurface.value
    above = np.flatnonzero(values >= iso)
    if not len(above):
        return None
    k = int(above[0])
    hit = t[k]
    if k > 0:
        hit = t[k - 1] + (t[k] - t[k - 1]) * (iso - values[k - 1]) / (values[k] - values[k - 1])
    position = ray.origin + hit * ray.direction
    return _at(volume, "surface", position, trilinear(grid, position[None])[0])


def _slice(volume: Volume, settings: RenderSettings, ray: _Ray, grid: np.ndarray) -> Probe | None:
    """Slicer: where the ray crosses the plane ``offset`` from the centre along the view."""
    _right, _up, view = settings.camera.basis()
    along = float(ray.world_origin @ view)
    t = (settings.slicer.offset - along) / float(ray.world_direction @ view)
    position = ray.origin + t * ray.direction
    lower, upper = crop_corners(settings.clip.box, grid.shape)
    if t < ray.t_min or np.any(position < lower - _INSIDE) or np.any(position > upper + _INSIDE):
        return None
    rows = clip_rows(settings.clip.planes, volume)[: len(settings.clip.planes)]
    if np.any(rows[:, :3] @ position + rows[:, 3] < -_INSIDE):
        return None
    return _at(volume, "slice", position, trilinear(grid, position[None])[0])
