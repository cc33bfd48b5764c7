"""How a frame is cut into bands of block rows, and which frames are too costly to cast.

:func:`volvis.render.render` casts one band per kernel call and polls ``cancel()`` (and reports
progress) in between; Ctrl-C too only arrives between kernel calls. Costs are counted in samples
of unshaded compositing: a sample that reads the gradient costs :data:`SHADED_SAMPLE_COST` of
them, and each widget of a 2-D transfer function adds :data:`WIDGET_SAMPLE_COST`.

An *ordinary* frame, whose bands cost at most :data:`ORDINARY_BAND_COST` by a closed-form
estimate (the volume's box over a pixel's footprint at the volume's centre and the step), is cast
in :data:`FULL_BANDS` bands (:data:`INTERACTIVE_BANDS` for an interactive one), as even as
integers allow: a 512² frame of a 400-voxel volume at step 0.5 is ordinary (full or at k = 3,
shaded, with a 2-D transfer function of one widget, in either projection), so such frames are
cast as they always were. A costlier frame (a fine step, a large image, many widgets) is cut
into bands that cost about :data:`BAND_COST` by the rays' chords through the volume's box,
estimated row by row from a grid of rays: a frame that takes every sample (nothing transparent
skipped, no early termination) then still polls ``cancel()`` every 100 ms or less. A frame
estimated at more than :data:`MAX_FRAME_SAMPLES` samples is refused before anything is cast.

The estimates count every sample; a frame that skips transparent space or stops its rays early
takes fewer, so an ordinary frame that skips nothing may take up to ``ORDINARY_BAND_COST`` a
band (about 0.3 s on the benchmark machine).
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from volvis.model.settings import FrameTooCostly, RenderMode, RenderSettings
from volvis.model.volume import Volume
from volvis.render.arguments import step_world
from volvis.render.registry import MODES

#: Bands of an ordinary full frame.
FULL_BANDS = 12
#: Bands of an ordinary interactive frame: one, since it is fast (a few ms at 512²; the GUI
#: replaces it by the next request anyway), and on the benchmark machine four bands made it
#: 20 % slower.
INTERACTIVE_BANDS = 1
#: Most a band of an ordinary frame may cost by the closed-form estimate (pig8, 403 voxels
#: across, at 512² and step 0.5: 3.1e6 samples a band of a full frame, 4.2e6 for the single band
#: of a k = 3 frame, 8.9e6 that one shaded with one widget).
ORDINARY_BAND_COST = 2**24
#: Cost of a band of a costlier frame, every sample taken: 40–70 ms on the 2-core benchmark
#: machine under load (10–25 ms for MIP and the average, which cost less than a sample).
BAND_COST = 2**21
#: Cost of a sample that reads the gradient (shaded, or classified by a 2-D transfer function).
SHADED_SAMPLE_COST = 2.0
#: Cost each widget of a 2-D transfer function adds to a sample (measured: 4.6 ns a widget, on
#: 35 ns for an unshaded sample and 75 ns shaded).
WIDGET_SAMPLE_COST = 0.125
#: Most samples a frame may take, every sample taken (about 20 minutes of unshaded compositing
#: on the benchmark machine); a frame estimated above it is refused.
MAX_FRAME_SAMPLES = 2**36
#: Rays per image axis whose chords estimate a costly frame's samples.
CHORD_GRID = 256


def even_bands(rows: int, count: int) -> list[tuple[int, int]]:
    """``min(count, rows)`` runs ``(start, stop)`` of ``rows`` rows, as even as integers
    allow."""
    count = min(count, rows)
    bounds = [rows * band // count for band in range(count + 1)]
    return list(itertools.pairwise(bounds))


def frame_bands(
    volume: Volume, settings: RenderSettings, rays: np.ndarray, k: int
) -> list[tuple[int, int]]:
    """The bands ``(start, stop)`` of block rows to cast a frame in (see the module).

    ``rays`` are the frame's rays (``volvis.render.rays.ray_parameters``), ``k`` its block size.

    Raises
    ------
    FrameTooCostly
        The frame is estimated at more than :data:`MAX_FRAME_SAMPLES` samples.
    """
    columns, rows = _block_counts(settings, k)
    ordinary = even_bands(rows, FULL_BANDS if k == 1 else INTERACTIVE_BANDS)
    cost = sample_cost(settings)
    if frame_samples(volume, settings, k) * cost <= ORDINARY_BAND_COST * len(ordinary):
        return ordinary
    samples = row_samples(volume, settings, rays, k)
    total = float(samples.sum())
    if total > MAX_FRAME_SAMPLES:
        raise FrameTooCostly(
            f"the frame would take about {total:.3g} ray samples ({columns}×{rows} rays at "
            f"sampling.step_voxels {settings.sampling.step_voxels:g}), more than the "
            f"{MAX_FRAME_SAMPLES:.3g} a frame may take: raise sampling.step_voxels or lower "
            "image.width and image.height"
        )
    return costly_bands(samples * cost, len(ordinary))


def frame_samples(volume: Volume, settings: RenderSettings, k: int) -> float:
    """Samples of a frame that takes every sample, in closed form: the volume's box over the
    footprint of a ray (k pixels wide) on the plane through the volume's centre and over the
    step, but at most ``rays × (diagonal / step + 1)``."""
    columns, rows = _block_counts(settings, k)
    if not _samples_along_rays(settings):
        return float(columns * rows)
    step, diagonal, image = step_world(volume, settings), volume.diagonal, settings.image
    footprint = k * diagonal / (settings.camera.zoom * min(image.width, image.height))
    box = math.prod(volume.extent_xyz)
    return min(box / (footprint**2 * step), columns * rows * (diagonal / step + 1.0))


def sample_cost(settings: RenderSettings) -> float:
    """What one sample of a frame costs, in samples of unshaded compositing."""
    cost = SHADED_SAMPLE_COST if MODES[settings.mode].reads_gradient(settings) else 1.0
    if settings.mode is RenderMode.TF2D:
        cost += WIDGET_SAMPLE_COST * len(settings.tf2d.widgets)
    return cost


def costly_bands(costs: np.ndarray, least: int) -> list[tuple[int, int]]:
    """Runs ``(start, stop)`` of rows that cost at most :data:`BAND_COST` each by ``costs`` (the
    estimate of each row), but for their last row, and at least about ``least`` runs."""
    rows = len(costs)
    budget = min(BAND_COST, float(costs.sum()) / least)
    if not budget > 0.0:
        return even_bands(rows, least)
    before = np.cumsum(costs) - costs
    band_of_row = np.floor(before / budget)
    starts = np.flatnonzero(np.diff(band_of_row, prepend=-1.0)).tolist()
    return list(itertools.pairwise([*starts, rows]))


def row_samples(volume: Volume, settings: RenderSettings, rays: np.ndarray, k: int) -> np.ndarray:
    """Estimated samples of each block row, float64, every sample taken: the chord of each ray
    through the volume's box over the step, from a grid of at most :data:`CHORD_GRID`² rays
    (one sample a ray for a technique that does not sample along rays)."""
    columns, rows = _block_counts(settings, k)
    if not _samples_along_rays(settings):
        return np.full(rows, float(columns))
    sampled_rows = _spread(rows)
    sampled_columns = _spread(columns)
    image = settings.image
    chords = chord_lengths(
        rays,
        np.minimum(sampled_rows * k + k // 2, image.height - 1),
        np.minimum(sampled_columns * k + k // 2, image.width - 1),
        np.asarray(volume.extent_xyz) / 2.0,
    )
    per_ray = chords / step_world(volume, settings) + (chords > 0.0)
    return np.interp(np.arange(rows), sampled_rows, per_ray.mean(axis=1) * columns)


def chord_lengths(
    rays: np.ndarray, pixel_rows: np.ndarray, pixel_columns: np.ndarray, half_extent: np.ndarray
) -> np.ndarray:
    """World length of the rays of pixels ``(pixel_rows[i], pixel_columns[j])`` inside the box
    ``|x| <= half_extent`` (centred on the world origin, as the volume is), shape
    ``(rows, columns)``; ``rays`` as ``ray_parameters`` returns them."""
    ray = rays[0]
    i = pixel_rows.astype(np.float64)[:, None, None]
    j = pixel_columns.astype(np.float64)[None, :, None]
    origin = _vector(ray, "origin") + j * _vector(ray, "origin_per_column")
    origin = origin + i * _vector(ray, "origin_per_row")
    direction = _vector(ray, "direction") + j * _vector(ray, "direction_per_column")
    direction = direction + i * _vector(ray, "direction_per_row")
    with np.errstate(divide="ignore", invalid="ignore"):
        low = (-half_extent - origin) / direction
        high = (half_extent - origin) / direction
    near = np.fmax(np.fmax.reduce(np.fmin(low, high), axis=-1), float(ray["t_min"]))
    far = np.fmin.reduce(np.fmax(low, high), axis=-1)
    return np.where(far > near, (far - near) * np.linalg.norm(direction, axis=-1), 0.0)


def _vector(ray: np.void, name: str) -> np.ndarray:
    """The (x, y, z) field ``name`` of a ``RAYS`` record as a float64 array."""
    return np.array(ray[name].tolist(), dtype=np.float64)


def _spread(count: int) -> np.ndarray:
    """At most :data:`CHORD_GRID` indices spread evenly over ``0 .. count - 1``, first and last
    included."""
    return np.unique(np.linspace(0, count - 1, min(count, CHORD_GRID)).round().astype(np.int64))


def _block_counts(settings: RenderSettings, k: int) -> tuple[int, int]:
    """Block columns and block rows of a frame of block size ``k`` (one ray each)."""
    image = settings.image
    return -(-image.width // k), -(-image.height // k)


def _samples_along_rays(settings: RenderSettings) -> bool:
    """Whether the technique samples along rays at the step (the slicer samples once)."""
    return "sampling" in MODES[settings.mode].sections
