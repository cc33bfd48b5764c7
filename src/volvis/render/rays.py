"""Camera → ray parameters in the volume's index space (docs/rendering.md, "Camera and rays")."""

from __future__ import annotations

import math

import numpy as np

from volvis.model.camera import Camera, Projection
from volvis.model.settings import MAX_CLIP_PLANES, Clip, ClipPlane
from volvis.model.volume import Volume

#: Three float64 components along x, y, z (a NumPy record: compiled code reads ``v.x``).
VEC3 = np.dtype([("x", "f8"), ("y", "f8"), ("z", "f8")])

#: Every ray of an image, as the kernels read it (world units unless said otherwise): the ray
#: of pixel (row, column) starts at ``origin + column·origin_per_column + row·origin_per_row``
#: and runs along ``direction + column·direction_per_column + row·direction_per_row`` (not
#: normalised). Orthographic rays share one direction (the per-column and per-row direction
#: steps are zero) and start on the image plane; perspective rays start at the eye.
#: ``inverse_spacing`` is 1 / voxel spacing (world → index-space scale), ``centre_index`` the
#: index-space position of the world origin, ``(n − 1) / 2``; ``t_min`` the smallest ray
#: parameter sampled (−inf orthographic, 0 perspective: at the eye); ``box_lower`` and
#: ``box_upper`` the index-space corners of the box rays are clipped to (the crop box, else
#: the box of voxel centres, 0 .. n − 1); ``planes`` the first ``plane_count`` rows
#: ``(a, b, c, d)`` of the clipping planes in index space (``clip_rows``); ``jitter`` the world
#: distance a ray's first sample moves by its pixel's ``sampling.pixel_jitter`` fraction (the
#: step with ``Sampling.jitter``, else 0). The ``part_`` fields make the rays a part of a frame
#: cast over a sub-volume (:func:`part_rays`; ``part_step`` 0 for a whole frame). A NumPy record,
#: not a named tuple: Numba's parallel loops take arrays and flat tuples only.
RAYS = np.dtype(
    [
        ("origin", VEC3),
        ("origin_per_column", VEC3),
        ("origin_per_row", VEC3),
        ("direction", VEC3),
        ("direction_per_column", VEC3),
        ("direction_per_row", VEC3),
        ("inverse_spacing", VEC3),
        ("centre_index", VEC3),
        ("t_min", "f8"),
        ("view_direction", VEC3),
        ("box_lower", VEC3),
        ("box_upper", VEC3),
        ("planes", "f8", (MAX_CLIP_PLANES, 4)),
        ("plane_count", "i8"),
        ("jitter", "f8"),
        ("part_lower", VEC3),
        ("part_upper", VEC3),
        ("part_offset", VEC3),
        ("part_step", "f8"),
    ]
)


def clip_rows(planes: tuple[ClipPlane, ...], volume: Volume) -> np.ndarray:
    """The clipping planes as index-space rows ``(a, b, c, d)``, ``(MAX_CLIP_PLANES, 4)``
    (rows past ``len(planes)`` zero): a point at voxel index ``i`` is kept where
    ``(a, b, c) · i + d ≥ 0``.

    A plane keeps ``n · (x − p) ≤ 0`` (the side its normal points away from) with
    ``x = i × spacing + origin`` (physical coordinates), so ``(a, b, c) = −n × spacing`` and
    ``d = −n · (origin − p)``, scaled to unit ``(a, b, c)``.
    """
    rows = np.zeros((MAX_CLIP_PLANES, 4))
    spacing, origin = np.asarray(volume.spacing), np.asarray(volume.origin)
    for row, plane in zip(rows, planes, strict=False):
        inward = -np.asarray(plane.normal_xyz, dtype=np.float64)
        row[:3] = inward * spacing
        row[3] = inward @ (origin - np.asarray(plane.point_xyz, dtype=np.float64))
        row /= np.linalg.norm(row[:3])
    return rows


def crop_corners(
    box: tuple[float, ...] | None, grid_shape_zyx: tuple[int, ...]
) -> tuple[np.ndarray, np.ndarray]:
    """Index-space lower and upper corners (x, y, z) of ``box`` (``Clip.box``) cut to the grid
    of ``grid_shape_zyx`` (a box wholly beyond it keeps nothing); the whole grid when ``box``
    is None."""
    upper_grid = np.asarray(grid_shape_zyx[::-1], dtype=np.float64) - 1.0
    if box is None:
        return np.zeros(3), upper_grid
    lower = np.asarray(box[0], dtype=np.float64)  # beyond the grid: nothing is drawn
    upper = np.minimum(np.asarray(box[1], dtype=np.float64), upper_grid)
    return lower, upper


def record(dtype: np.dtype, **fields) -> np.ndarray:
    """A read-only one-element array of the record ``dtype`` with ``fields`` set (vectors as
    three numbers); compiled code reads ``array[0].field``."""
    out = np.zeros(1, dtype=dtype)
    for name, value in fields.items():
        out[0][name] = tuple(value) if np.ndim(value) == 1 else value
    out.flags.writeable = False
    return out


def ray_parameters(
    volume: Volume,
    grid_shape_zyx: tuple[int, ...],
    camera: Camera,
    width: int,
    height: int,
    clip: Clip | None = None,
    jitter_world: float = 0.0,
) -> np.ndarray:
    """The rays (a one-element ``RAYS`` array) of a ``width × height`` image seen by ``camera``.

    ``grid_shape_zyx`` is the shape of the array the kernels sample (see ``kernel_data``);
    ``clip`` the crop box and clipping planes (None: the whole volume); ``jitter_world`` the
    world distance of a whole jitter (the step when rays start jittered, else 0).
    """
    clip = clip or Clip()
    lower, upper = crop_corners(clip.box, grid_shape_zyx)
    right, up, view = camera.basis()
    diagonal = volume.diagonal
    shorter = min(width, height)
    centre = camera.pan[0] * right + camera.pan[1] * up
    # Pixel (row i, column j) has image-plane coordinates u' = j + 0.5 - W/2, v' = H/2 - i - 0.5.
    u0, v0 = 0.5 - width / 2.0, height / 2.0 - 0.5
    common = {
        "inverse_spacing": 1.0 / np.asarray(volume.spacing),
        "centre_index": (np.asarray(grid_shape_zyx[::-1], dtype=np.float64) - 1) / 2.0,
        "view_direction": view,
        "box_lower": lower,
        "box_upper": upper,
        "planes": clip_rows(clip.planes, volume),
        "plane_count": len(clip.planes),
        "jitter": jitter_world,
    }
    if camera.projection is Projection.ORTHOGRAPHIC:
        pixel = diagonal / (camera.zoom * shorter)
        return record(
            RAYS,
            origin=centre + pixel * (u0 * right + v0 * up),
            origin_per_column=pixel * right,
            origin_per_row=-pixel * up,
            direction=view,
            t_min=-math.inf,
            **common,
        )
    half_fov = math.radians(camera.fov_deg) / 2.0
    distance = diagonal / (2.0 * math.tan(half_fov))
    scale = (math.tan(half_fov) / camera.zoom) * 2.0 / shorter
    return record(
        RAYS,
        origin=centre - distance * view,
        direction=view + scale * (u0 * right + v0 * up),
        direction_per_column=scale * right,
        direction_per_row=-scale * up,
        t_min=0.0,
        **common,
    )


def from_normal_side(volume: Volume, rays: np.ndarray, plane: ClipPlane) -> bool:
    """Whether the rays (a ``RAYS`` array) that cross ``plane`` all run from the side its normal
    points to into the other: perspective, the eye is on that side; orthographic, the view
    direction runs against the normal (the rays of a frame cross a plane in one direction)."""
    row = clip_rows((plane,), volume)[0]
    ray = rays[0]
    scale = np.array(ray["inverse_spacing"].tolist())
    if np.isfinite(ray["t_min"]):  # perspective: the eye is where the row is negative
        eye = np.array(ray["origin"].tolist()) * scale + np.array(ray["centre_index"].tolist())
        return float(row[:3] @ eye + row[3]) < 0.0
    return float(row[:3] @ (np.array(ray["direction"].tolist()) * scale)) > 0.0


def part_rays(
    rays: np.ndarray,
    lower_xyz: np.ndarray,
    upper_xyz: np.ndarray,
    offset_xyz: tuple[int, int, int],
    step_world: float,
) -> np.ndarray:
    """``rays`` (a whole frame's, in the whole volume's index space) cast as one part of the
    frame, over a sub-volume (docs/distributed.md, "Sort-last").

    The part takes the samples of the whole frame's lattice (``step_world`` apart from each
    ray's entry into the whole volume) that lie in the half-open index-space box
    ``[lower_xyz, upper_xyz)`` (±inf on the whole volume's faces), so parts that tile the volume
    take every sample once. Its voxels are the sub-volume whose voxel 0 is the whole volume's
    voxel ``offset_xyz`` (the box with a border of ghost voxels).
    """
    out = rays.copy()
    out[0]["part_lower"] = tuple(float(v) for v in lower_xyz)
    out[0]["part_upper"] = tuple(float(v) for v in upper_xyz)
    out[0]["part_offset"] = tuple(float(v) for v in offset_xyz)
    out[0]["part_step"] = step_world
    out.flags.writeable = False
    return out


def local_rays(rays: np.ndarray) -> np.ndarray:
    """Rays of a part (:func:`part_rays`) in its sub-volume's index space (its box, the world
    origin's index), for the passes that place the sub-volume's blocks (``ray_starts``)."""
    out = rays.copy()
    ray = out[0]
    offset = np.array(ray["part_offset"].tolist())
    for name in ("centre_index", "box_lower", "box_upper"):
        ray[name] = tuple(np.array(ray[name].tolist()) - offset)
    out.flags.writeable = False
    return out
