"""The clipping planes' geometry: presets, offsets, the outline where a plane cuts the box, and
moving or turning a plane by dragging in the view.

A plane (``ClipPlane``) is in physical coordinates, ``index × spacing + origin``
(:func:`volvis.gui.crop_box.physical_position`); the renderer's world differs from them only by
a shift, so a physical direction is a world direction. The box a plane is drawn in is in voxel
indices (:mod:`volvis.gui.crop_box`).

The app numbers the clipping planes, then the cutting plane (``clip.cut``) if there is one, as
one list (:func:`all_planes`): the panel lists them, the view draws and drags them by number,
and :func:`with_plane` puts an edited plane back where it came from.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from volvis.gui.crop_box import (
    BOX_EDGES,
    FACE_MIN_ANGLE_DEG,
    FlatBox,
    ViewProjection,
    box_corners,
    top_index,
)
from volvis.interaction.orientation import PATIENT_LABELS, patient_directions
from volvis.interaction.trackball import Viewport, drag_rotation
from volvis.model.camera import Camera, quaternion_from_axis_angle, quaternion_to_matrix
from volvis.model.settings import Clip, ClipPlane, CutPlane
from volvis.model.volume import Volume

#: A normal this near (1 − cosine) a preset's direction is that preset's (else "oblique").
PRESET_TOLERANCE = 1e-9
#: A box corner nearer a plane than this fraction of the box's diagonal lies on the plane.
ON_PLANE_FRACTION = 1e-9
#: Step along the normal (fraction of the volume's diagonal) over which its on-screen direction
#: is measured.
PROBE_FRACTION = 1e-3


@dataclass(frozen=True)
class Preset:
    """A standard plane: its name and the direction of its normal.

    Attributes
    ----------
    name
        "axial", "coronal", "sagittal" (patient axes) or "x", "y", "z".
    normal
        Unit normal, physical coordinates (x, y, z).
    ends
        The labels of the normal axis's negative and positive ends (``("I", "S")``, ``("−x",
        "+x")``).
    title
        What the Add menu calls it ("Axial (normal I–S)", "Normal along x").
    """

    name: str
    normal: tuple[float, float, float]
    ends: tuple[str, str]
    title: str


def presets(volume: Volume) -> tuple[Preset, ...]:
    """The volume's standard planes: axial (normal to S), coronal (to P) and sagittal (to L)
    where it records the patient's axes (``Volume.patient_axes``), else normals to x, y, z."""
    if volume.patient_axes is None:
        return tuple(
            Preset(name, _axis(axis), (f"−{name}", f"+{name}"), f"Normal along {name}")
            for axis, name in enumerate("xyz")
        )
    directions = patient_directions(volume.patient_axes)
    return tuple(
        Preset(
            name,
            tuple(float(c) for c in directions[axis]),
            PATIENT_LABELS[axis],
            f"{name.capitalize()} (normal {'–'.join(PATIENT_LABELS[axis])})",
        )
        for name, axis in (("axial", 2), ("coronal", 1), ("sagittal", 0))
    )


def replaced_plane(
    planes: tuple[ClipPlane, ...], number: int, plane: ClipPlane
) -> tuple[ClipPlane, ...]:
    """``planes`` with plane ``number`` replaced by ``plane``."""
    return (*planes[:number], plane, *planes[number + 1 :])


def all_planes(clip: Clip) -> tuple[ClipPlane, ...]:
    """The clipping planes, then the cutting plane if there is one (numbered as one list)."""
    return clip.planes if clip.cut is None else (*clip.planes, clip.cut)


def is_cut(clip: Clip, number: int) -> bool:
    """Whether plane ``number`` of :func:`all_planes` is the cutting plane."""
    return clip.cut is not None and number == len(clip.planes)


def with_plane(clip: Clip, number: int, plane: ClipPlane) -> Clip:
    """``clip`` with plane ``number`` of :func:`all_planes` replaced by ``plane`` (the cutting
    plane keeps its front half unless ``plane`` is a ``CutPlane``)."""
    if not is_cut(clip, number):
        return Clip(box=clip.box, planes=replaced_plane(clip.planes, number, plane), cut=clip.cut)
    cut = (
        plane
        if isinstance(plane, CutPlane)
        else CutPlane(point_xyz=plane.point_xyz, normal_xyz=plane.normal_xyz, front=clip.cut.front)
    )
    return Clip(box=clip.box, planes=clip.planes, cut=cut)


def without_plane(clip: Clip, number: int) -> Clip:
    """``clip`` without plane ``number`` of :func:`all_planes`."""
    if is_cut(clip, number):
        return Clip(box=clip.box, planes=clip.planes)
    planes = clip.planes[:number] + clip.planes[number + 1 :]
    return Clip(box=clip.box, planes=planes, cut=clip.cut)


def as_cut(clip: Clip, number: int) -> Clip:
    """``clip`` with clipping plane ``number`` made the cutting plane (its kept half the back
    half, the front half hidden until the user picks its technique; the cutting plane before,
    if any, becomes a clipping plane again)."""
    plane = clip.planes[number]
    planes = clip.planes[:number] + clip.planes[number + 1 :]
    if clip.cut is not None:
        planes = (*planes, ClipPlane(point_xyz=clip.cut.point_xyz, normal_xyz=clip.cut.normal_xyz))
    cut = CutPlane(point_xyz=plane.point_xyz, normal_xyz=plane.normal_xyz)
    return Clip(box=clip.box, planes=planes, cut=cut)


def as_clipping_plane(clip: Clip) -> Clip:
    """``clip`` with its cutting plane made the last clipping plane (its front half cut away)."""
    plane = ClipPlane(point_xyz=clip.cut.point_xyz, normal_xyz=clip.cut.normal_xyz)
    return Clip(box=clip.box, planes=(*clip.planes, plane))


def _axis(axis: int) -> tuple[float, float, float]:
    """The unit vector along axis 0, 1 or 2 (x, y, z)."""
    return tuple(float(axis == other) for other in range(3))  # type: ignore[return-value]


def unit_normal(plane: ClipPlane) -> np.ndarray:
    """The plane's normal scaled to unit length."""
    normal = np.asarray(plane.normal_xyz, dtype=np.float64)
    return normal / np.linalg.norm(normal)


def physical_centre(volume: Volume) -> np.ndarray:
    """The centre of the volume's box (the grid the renderer samples), physical coordinates."""
    return physical_points(volume, top_index(volume) / 2.0)


def physical_points(volume: Volume, points_index: np.ndarray) -> np.ndarray:
    """Physical positions of voxel indices ``(…, 3)`` (x, y, z)."""
    return np.asarray(points_index, dtype=np.float64) * volume.spacing + volume.origin


def index_points(volume: Volume, points: np.ndarray) -> np.ndarray:
    """Voxel indices of physical positions ``(…, 3)`` (x, y, z)."""
    return (np.asarray(points, dtype=np.float64) - volume.origin) / np.asarray(volume.spacing)


def preset_plane(volume: Volume, preset: Preset) -> ClipPlane:
    """The plane of ``preset`` through the volume's centre."""
    return ClipPlane(point_xyz=tuple(physical_centre(volume)), normal_xyz=preset.normal)


def plane_offset(plane: ClipPlane, volume: Volume) -> float:
    """How far the plane lies from the volume's centre along its unit normal, spacing units."""
    return float(unit_normal(plane) @ (np.asarray(plane.point_xyz) - physical_centre(volume)))


def offset_reach(plane: ClipPlane, volume: Volume) -> float:
    """Half the volume's depth along the plane's normal: beyond this offset it misses the box."""
    return volume.depth_along(unit_normal(plane)) / 2.0


def moved_plane(plane: ClipPlane, distance: float) -> ClipPlane:
    """The plane moved ``distance`` (spacing units) along its unit normal."""
    point = np.asarray(plane.point_xyz) + distance * unit_normal(plane)
    return plane.model_copy(update={"point_xyz": tuple(float(c) for c in point)})


def plane_at_offset(plane: ClipPlane, volume: Volume, offset: float) -> ClipPlane:
    """The plane moved along its normal to ``offset`` (:func:`plane_offset`)."""
    return moved_plane(plane, offset - plane_offset(plane, volume))


def flipped(plane: ClipPlane) -> ClipPlane:
    """The same plane keeping the other half: its normal negated."""
    return plane.model_copy(update={"normal_xyz": tuple(-c for c in plane.normal_xyz)})


def plane_kind(plane: ClipPlane, volume: Volume) -> str:
    """The preset the plane's normal follows and the half it keeps (``"axial (keeps S)"``; a
    cutting plane: its front half, ``"axial (front I)"``), or ``"oblique, normal (…)"``."""
    normal = unit_normal(plane)
    for preset in presets(volume):
        alignment = float(-normal @ preset.normal)  # the kept half: away from the normal
        if abs(alignment) >= 1.0 - PRESET_TOLERANCE:
            if isinstance(plane, CutPlane):
                return f"{preset.name} (front {preset.ends[alignment < 0]})"
            return f"{preset.name} (keeps {preset.ends[alignment > 0]})"
    return "oblique, normal (" + ", ".join(f"{c:.3g}" for c in normal) + ")"


def plane_text(number: int, plane: ClipPlane, volume: Volume) -> str:
    """The plane in words: ``"Plane 1: axial (keeps S), through (12, 0, 3.5) mm"``, or for the
    cutting plane ``"Cut: axial (front I), through (…) mm"``."""
    point = ", ".join(f"{c:.4g}" for c in plane.point_xyz)
    name = "Cut" if isinstance(plane, CutPlane) else f"Plane {number}"
    return f"{name}: {plane_kind(plane, volume)}, through ({point}) {volume.length_unit}"


def plane_polygon(plane: ClipPlane, box: FlatBox, volume: Volume) -> np.ndarray:
    """Where the plane cuts ``box`` (voxel indices): the corners ``(N, 3)`` of that polygon in
    voxel indices, in order around the normal; ``(0, 3)`` where the plane misses the box or
    only touches it (N < 3)."""
    corners = box_corners(box)
    physical = physical_points(volume, corners)
    distances = (physical - plane.point_xyz) @ unit_normal(plane)
    tolerance = ON_PLANE_FRACTION * float(np.linalg.norm(physical[7] - physical[0]))
    side = np.where(np.abs(distances) <= tolerance, 0, np.sign(distances))
    points = [corners[k] for k in range(8) if side[k] == 0]
    for a, b in BOX_EDGES:
        if side[a] * side[b] < 0:
            fraction = distances[a] / (distances[a] - distances[b])
            points.append(corners[a] + fraction * (corners[b] - corners[a]))
    if len(points) < 3:
        return np.zeros((0, 3))
    return _around(np.array(points), unit_normal(plane), volume)


def _around(points_index: np.ndarray, normal: np.ndarray, volume: Volume) -> np.ndarray:
    """The points of a convex polygon (voxel indices) ordered counter-clockwise about
    ``normal`` (physical)."""
    points = physical_points(volume, points_index)
    centre = points.mean(axis=0)
    across = np.eye(3)[int(np.argmin(np.abs(normal)))]
    u = np.cross(normal, across)
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    angles = np.arctan2((points - centre) @ v, (points - centre) @ u)
    return points_index[np.argsort(angles)]


def outline_px(points_index: np.ndarray, projection: ViewProjection) -> list[np.ndarray]:
    """The visible sides of the closed polygon ``points_index`` (voxel indices), each as pixel
    ends ``(2, 2)`` (row, column)."""
    ends = zip(points_index, np.roll(points_index, -1, axis=0), strict=True)
    segments = (projection.segment(start, end) for start, end in ends)
    return [segment for segment in segments if segment is not None]


def normal_tick(
    points_index: np.ndarray, plane: ClipPlane, volume: Volume, length_fraction: float
) -> np.ndarray:
    """Voxel index ends ``(2, 3)`` of a tick from the polygon's centre against the plane's
    normal (towards the half kept), ``length_fraction`` of the volume's diagonal long."""
    centre = points_index.mean(axis=0)
    step = -unit_normal(plane) * length_fraction * volume.diagonal / np.asarray(volume.spacing)
    return np.array([centre, centre + step])


def drag_distance(
    plane: ClipPlane, volume: Volume, projection: ViewProjection, moved_px: np.ndarray
) -> float:
    """How far (spacing units) along its unit normal a drag by ``moved_px`` (image rows,
    columns) moves the plane: the drag's share along the normal's direction on screen at the
    plane's point; with the normal within :data:`~volvis.gui.crop_box.FACE_MIN_ANGLE_DEG` of
    the view direction, the drag upwards, towards the viewer."""
    normal = unit_normal(plane)
    anchor = index_points(volume, plane.point_xyz)
    if projection.depths(anchor[None])[0] < projection.near:
        anchor = projection.centre_index  # the point is behind the eye: measure at the centre
    along_view = float(normal @ projection.view)
    if abs(along_view) > math.cos(math.radians(FACE_MIN_ANGLE_DEG)):
        depth = projection.depths(anchor[None])[0] if projection.perspective else 1.0
        upwards = -float(moved_px[0]) * projection.pixel_size * depth  # spacing units
        return upwards / -along_view  # that far towards the viewer
    probe = PROBE_FRACTION * volume.diagonal
    ends = np.array([anchor, anchor + probe * normal / np.asarray(volume.spacing)])
    start, end = projection.pixels(ends)
    per_unit_px = (end - start) / probe
    return float(np.dot(moved_px, per_unit_px) / np.dot(per_unit_px, per_unit_px))


def turned_normal(
    plane: ClipPlane,
    camera: Camera,
    viewport: Viewport,
    start: tuple[float, float],
    end: tuple[float, float],
) -> tuple[float, float, float]:
    """The plane's unit normal after a trackball drag from ``start`` to ``end`` (pointer pixels
    in ``viewport``), turned as the camera's trackball turns the volume
    (:func:`volvis.interaction.trackball.orbit`)."""
    axis_world, angle_deg = drag_rotation(camera, start, end, viewport)
    turn = quaternion_to_matrix(quaternion_from_axis_angle(axis_world, angle_deg))
    normal = turn @ unit_normal(plane)
    return tuple(float(c) for c in normal / np.linalg.norm(normal))
