"""Slicer: one view-aligned plane through the volume centre, shifted by an offset.

About this technique (specification §2.1.2): each pixel's ray meets the plane perpendicular to
the view direction at distance ``offset`` from the centre; the trilinear sample there is drawn
grey ``(v − low) / (high − low)``, or coloured through the 1-D transfer function and laid over
the background with its opacity. Pixels whose point lies outside the volume show the background.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from volvis.model.settings import MAX_CLIP_PLANES
from volvis.render.kernels.cast import cast_row, cast_slot, frame_slots
from volvis.render.kernels.common import grey
from volvis.render.kernels.composite import classify_1d
from volvis.render.rays import VEC3
from volvis.render.sampling import FASTMATH, trilinear

_INSIDE = 1e-6

#: The slicer's plane: its normal (the unit view direction, world), the index-space position of
#: the world origin (the volume centre) and the voxel spacing (a NumPy record, ``rays.record``).
#: The slicer's plane (through ``centre_index``, facing ``normal``) and where it is shown: in
#: the index-space box (the crop box, else the box of voxel centres), on the kept side of the
#: clipping planes (the first ``plane_count`` rows of ``planes``, as ``rays.RAYS`` holds them).
PLANE = np.dtype(
    [
        ("normal", VEC3),
        ("centre_index", VEC3),
        ("spacing", VEC3),
        ("box_lower", VEC3),
        ("box_upper", VEC3),
        ("planes", "f8", (MAX_CLIP_PLANES, 4)),
        ("plane_count", "i8"),
    ]
)


class SliceParams(NamedTuple):
    """What the slicer reads besides the voxels (built by ``arguments``)."""

    offset: float
    """The plane's distance from the volume centre along the view direction, world units."""
    use_tf: bool
    """Colour through the 1-D table (else grey through the window)."""
    table: np.ndarray
    """Baked 1-D table (``lut.Table1D``), for samples one voxel apart."""
    table_low: float
    table_scale: float
    window_low: float
    window_scale: float
    """1 / (window high − window low)."""
    plane: np.ndarray
    """The plane's geometry (a one-element ``PLANE`` array)."""
    t_min: float
    """Smallest ray parameter: −inf (orthographic) or 0 (perspective: not behind the eye)."""


@numba.njit(cache=True, fastmath=FASTMATH)
def march_slice(
    grid, ox, oy, oz, ix, iy, iz, t_in, t_out, t_first, stop, dx, dy, dz, params, hint
):  # pragma: no cover
    """The plane's sample on one ray; ``params`` is a :class:`SliceParams`."""
    plane = params.plane[0]
    normal, centre, spacing = plane.normal, plane.centre_index, plane.spacing
    lower, upper = plane.box_lower, plane.box_upper
    # World position of the ray origin along the view direction, then the plane crossing.
    along = (
        (ox - centre.x) * spacing.x * normal.x
        + (oy - centre.y) * spacing.y * normal.y
        + (oz - centre.z) * spacing.z * normal.z
    )
    t = (params.offset - along) / (dx * normal.x + dy * normal.y + dz * normal.z)
    x = ox + t * ix
    y = oy + t * iy
    z = oz + t * iz
    inside = (
        t >= params.t_min
        and lower.x - _INSIDE <= x <= upper.x + _INSIDE
        and lower.y - _INSIDE <= y <= upper.y + _INSIDE
        and lower.z - _INSIDE <= z <= upper.z + _INSIDE
    )
    for row in range(plane.plane_count):
        a, b, c, d = (
            plane.planes[row, 0],
            plane.planes[row, 1],
            plane.planes[row, 2],
            plane.planes[row, 3],
        )
        inside = inside and a * x + b * y + c * z + d >= -_INSIDE
    if not inside:
        return 0.0, 0.0, 0.0, 0.0, 0, hint
    value = trilinear(grid, x, y, z)
    if params.use_tf:
        r, g, b, a = classify_1d(value, params.table, params.table_low, params.table_scale)
        return r, g, b, a, 1, hint
    level = grey(value, params.window_low, params.window_scale)
    return level, level, level, 1.0, 1, hint


@numba.njit(cache=True, fastmath=FASTMATH)
def slice_row(image, block_row, view, grid, params):  # pragma: no cover - compiled
    """Slicer: casts one block row (see ``cast_row``)."""
    return cast_row(image, block_row, view, grid, march_slice, params)


@numba.njit(parallel=True, nogil=True, cache=True, fastmath=FASTMATH)
def slice_kernel(image, counts, frame, grid, params):  # pragma: no cover
    """Slicer kernel: casts the block rows of ``frame`` (see ``cast_slot``)."""
    for slot in numba.prange(frame_slots(frame)):
        cast_slot(image, counts, frame, slot, grid, slice_row, params)
