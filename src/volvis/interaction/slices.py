"""The linked slice views' geometry: which volume axis each of the three views cuts, how its
slice lies on screen, and the mappings between the screen, voxel indices and physical positions.

A volume that records the patient's axes (``Volume.patient_axes``) gets the axial, coronal and
sagittal views, each cutting the volume axis nearest the patient's S, P or L direction and shown
in the radiological convention: axial seen from the feet (the patient's right on the screen's
left, anterior up), coronal from the front (right on the left, superior up), sagittal from the
patient's left (anterior on the left, superior up). Any other volume gets views along z, y and
x, each with the first remaining axis to the right and the second up, but for the z view, which
shows y down as the 3-D scan view does.

Voxel indices (x, y, z) have integers at voxel centres; physical positions are ``index ×
spacing + origin``. A view's slice is an image of ``columns × rows`` voxels (row 0 at the top,
integers at pixel centres), drawn in a rectangle of widget pixels (x to the right, y down) whose
sides keep the voxels' physical proportions (:class:`SliceScreen`).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from volvis.interaction.orientation import PATIENT_LABELS, VOLUME_LABELS
from volvis.model.settings import ClipPlane
from volvis.model.volume import Volume

#: The patient views: name, then the patient axis (0, 1, 2: L, P, S) and sign that point to
#: the screen's right, then those that point up.
PATIENT_VIEWS = (
    ("axial", (0, 1), (1, -1)),  # L to the right, A (−P) up: seen from the feet
    ("coronal", (0, 1), (2, 1)),  # L to the right, S up: seen from the front
    ("sagittal", (1, 1), (2, 1)),  # P to the right, S up: seen from the patient's left
)
#: The volume axis each view cuts without patient axes, in the views' order.
VOLUME_VIEW_AXES = (2, 1, 0)
#: A plane whose unit normal has less than this in a slice's plane is parallel to the slice.
PARALLEL = 1e-9
#: A drag this many widget pixels long changes the grey window's width (or level) by the
#: volume's whole value range.
WINDOW_DRAG_PX = 500.0
#: The narrowest grey window a drag leaves, a fraction of the value range.
MIN_WINDOW_FRACTION = 1e-3


@dataclass(frozen=True)
class SliceOrientation:
    """One slice view: the volume axis it cuts and how its slice lies on screen.

    Attributes
    ----------
    name
        "axial", "coronal", "sagittal", or "z", "y", "x".
    title
        What the view is called ("Axial", "z (x–y)").
    axis
        The volume axis the view cuts (0, 1, 2: x, y, z): its slices are the indices along it.
    right_axis, up_axis
        The volume axes across and up the screen.
    right_sign, up_sign
        +1 where the index along that axis grows to the right (upwards), −1 where it shrinks.
    labels
        The labels of the slice's left, right, top and bottom edges (patient letters or axis
        names; "" for none).
    marker_axis
        The orientation marker's axis the view is normal to (0, 1, 2: L, P, S, or x, y, z),
        whose colour tells the view.
    """

    name: str
    title: str
    axis: int
    right_axis: int
    up_axis: int
    right_sign: int
    up_sign: int
    labels: tuple[str, str, str, str]
    marker_axis: int


def patient_axis_map(patient_axes: np.ndarray) -> tuple[tuple[int, int, int], np.ndarray]:
    """The volume axis nearest each of the patient's L, P and S directions (one axis each,
    the assignment that follows the directions closest) and the sign (±1) of the direction
    the index along it grows in the patient."""
    axes = np.asarray(patient_axes, dtype=np.float64)
    volume_axes = max(
        itertools.permutations(range(3)),
        key=lambda order: sum(abs(axes[order[p], p]) for p in range(3)),
    )
    signs = np.sign([axes[volume_axes[p], p] for p in range(3)])
    return volume_axes, np.where(signs == 0, 1.0, signs)


def _patient_orientation(
    name: str, right: tuple[int, int], up: tuple[int, int], patient_axes: np.ndarray
) -> SliceOrientation:
    """The patient view ``name`` with the patient axes and signs ``right`` and ``up`` on screen."""
    volume_axes, signs = patient_axis_map(patient_axes)
    (right_patient, right_sign), (up_patient, up_sign) = right, up
    normal_patient = 3 - right_patient - up_patient
    low_right, high_right = PATIENT_LABELS[right_patient][::right_sign]
    low_up, high_up = PATIENT_LABELS[up_patient][::up_sign]
    return SliceOrientation(
        name=name,
        title=name.capitalize(),
        axis=volume_axes[normal_patient],
        right_axis=volume_axes[right_patient],
        up_axis=volume_axes[up_patient],
        right_sign=int(right_sign * signs[right_patient]),
        up_sign=int(up_sign * signs[up_patient]),
        labels=(low_right, high_right, high_up, low_up),
        marker_axis=normal_patient,
    )


def _volume_orientation(axis: int) -> SliceOrientation:
    """The view along volume axis ``axis``: the first other axis to the right, the second up,
    but for the z view, which shows y down as the 3-D scan view (and an image viewer) does."""
    right, up = (other for other in range(3) if other != axis)
    up_sign = -1 if axis == 2 else 1
    names = "xyz"
    low, high = VOLUME_LABELS[up]
    top, bottom = (high, low) if up_sign > 0 else (low, high)
    return SliceOrientation(
        name=names[axis],
        title=f"{names[axis]} ({names[right]}–{names[up]})",
        axis=axis,
        right_axis=right,
        up_axis=up,
        right_sign=1,
        up_sign=up_sign,
        labels=(VOLUME_LABELS[right][0], VOLUME_LABELS[right][1], top, bottom),
        marker_axis=axis,
    )


def slice_orientations(volume: Volume) -> tuple[SliceOrientation, ...]:
    """The volume's three views: axial, coronal and sagittal where it records the patient's
    axes, else along z, y and x."""
    if volume.patient_axes is None:
        return tuple(_volume_orientation(axis) for axis in VOLUME_VIEW_AXES)
    return tuple(
        _patient_orientation(name, right, up, volume.patient_axes)
        for name, right, up in PATIENT_VIEWS
    )


def physical_position(volume: Volume, index_xyz: np.ndarray) -> np.ndarray:
    """Physical positions of voxel indices ``(…, 3)`` (x, y, z)."""
    return np.asarray(index_xyz, dtype=np.float64) * volume.spacing + volume.origin


def voxel_index(volume: Volume, point_xyz: np.ndarray) -> np.ndarray:
    """Voxel indices (fractional) of physical positions ``(…, 3)`` (x, y, z)."""
    return (np.asarray(point_xyz, dtype=np.float64) - volume.origin) / np.asarray(volume.spacing)


def nearest_voxel(volume: Volume, index_xyz: np.ndarray) -> np.ndarray:
    """The voxel (integer indices x, y, z) nearest to ``index_xyz``, inside the volume."""
    top = np.asarray(volume.shape_xyz) - 1
    return np.clip(np.rint(np.asarray(index_xyz, dtype=np.float64)), 0, top).astype(np.int64)


def slice_count(volume: Volume, orientation: SliceOrientation) -> int:
    """How many slices the view has: the voxels along its axis."""
    return volume.shape_xyz[orientation.axis]


def slice_index(volume: Volume, orientation: SliceOrientation, point_xyz: np.ndarray) -> int:
    """The view's slice nearest the physical point ``point_xyz`` (within the volume)."""
    return int(nearest_voxel(volume, voxel_index(volume, point_xyz))[orientation.axis])


def slice_pixels(volume: Volume, orientation: SliceOrientation, index: int) -> np.ndarray:
    """Slice ``index`` of the view as it lies on screen: ``(rows, columns)``, row 0 at the top
    (a view of the volume's data, no copy)."""
    plane = np.take(volume.data, index, axis=2 - orientation.axis)
    remaining = tuple(axis for axis in (2, 1, 0) if axis != orientation.axis)  # plane's axes
    if remaining != (orientation.up_axis, orientation.right_axis):
        plane = plane.T
    return plane[:: -orientation.up_sign, :: orientation.right_sign]


def slice_text(volume: Volume, orientation: SliceOrientation, index: int) -> str:
    """The slice in words: ``"slice 57/133 · z 12.5 mm"`` (counted from 1, and the physical
    coordinate of its voxel centres along the view's axis)."""
    axis = orientation.axis
    position_mm = index * volume.spacing[axis] + volume.origin[axis]
    count = slice_count(volume, orientation)
    return f"slice {index + 1}/{count} · {'xyz'[axis]} {position_mm:.1f} {volume.length_unit}"


def grey_levels(values: np.ndarray, window: tuple[float, float]) -> np.ndarray:
    """``values`` as uint8 grey levels through the window ``(low, high)``: low and below
    black, high and above white, linear between (the slicer's grey)."""
    low, high = window
    scaled = (np.asarray(values, dtype=np.float32) - np.float32(low)) / np.float32(high - low)
    return np.rint(np.clip(scaled, 0.0, 1.0) * 255.0).astype(np.uint8)


def dragged_window(
    window: tuple[float, float], moved_px: tuple[float, float], value_range: tuple[float, float]
) -> tuple[float, float]:
    """The grey window ``(low, high)`` after a drag by ``moved_px`` (widget pixels, right and
    down) from ``window``: to the right widens it, upwards raises its level (its centre), each
    by the value range per :data:`WINDOW_DRAG_PX`; the width stays at least
    :data:`MIN_WINDOW_FRACTION` of the range."""
    span = value_range[1] - value_range[0]
    if span <= 0.0:
        span = window[1] - window[0]
    per_px = span / WINDOW_DRAG_PX
    width = max(window[1] - window[0] + moved_px[0] * per_px, MIN_WINDOW_FRACTION * span)
    level = (window[0] + window[1]) / 2.0 - moved_px[1] * per_px
    return (level - width / 2.0, level + width / 2.0)


@dataclass(frozen=True)
class SliceScreen:
    """Where a view's slice is drawn in a widget, and how widget pixels map to voxels.

    Attributes
    ----------
    orientation
        The view.
    columns, rows
        The slice's voxels across and down.
    left_px, top_px, width_px, height_px
        The rectangle of the slice's voxels (their outer edges), widget pixels.
    """

    orientation: SliceOrientation
    columns: int
    rows: int
    left_px: float
    top_px: float
    width_px: float
    height_px: float

    @classmethod
    def fit(
        cls,
        volume: Volume,
        orientation: SliceOrientation,
        area_px: tuple[float, float, float, float],
    ) -> SliceScreen:
        """The largest rectangle of the slice's physical proportions centred in ``area_px``
        (left, top, width, height)."""
        left, top = area_px[:2]
        width, height = max(area_px[2], 1.0), max(area_px[3], 1.0)
        shape = volume.shape_xyz
        columns, rows = shape[orientation.right_axis], shape[orientation.up_axis]
        width_mm = columns * volume.spacing[orientation.right_axis]
        height_mm = rows * volume.spacing[orientation.up_axis]
        scale = min(width / width_mm, height / height_mm)
        drawn_width, drawn_height = width_mm * scale, height_mm * scale
        return cls(
            orientation,
            columns,
            rows,
            left + (width - drawn_width) / 2.0,
            top + (height - drawn_height) / 2.0,
            drawn_width,
            drawn_height,
        )

    def image_position(self, index_xyz: np.ndarray) -> np.ndarray:
        """The slice image's ``(…, 2)`` column and row of voxel indices ``(…, 3)``."""
        index = np.asarray(index_xyz, dtype=np.float64)
        o = self.orientation
        across, up = index[..., o.right_axis], index[..., o.up_axis]
        column = across if o.right_sign > 0 else self.columns - 1 - across
        row = self.rows - 1 - up if o.up_sign > 0 else up
        return np.stack([column, row], axis=-1)

    def index_of_image(self, position: np.ndarray, slice_index: float) -> np.ndarray:
        """Voxel indices ``(…, 3)`` of slice image positions ``(…, 2)`` (column, row) in slice
        ``slice_index``."""
        column, row = np.moveaxis(np.asarray(position, dtype=np.float64), -1, 0)
        o = self.orientation
        index = np.empty((*column.shape, 3))
        index[..., o.right_axis] = column if o.right_sign > 0 else self.columns - 1 - column
        index[..., o.up_axis] = self.rows - 1 - row if o.up_sign > 0 else row
        index[..., o.axis] = slice_index
        return index

    def screen_point(self, index_xyz: np.ndarray) -> np.ndarray:
        """Widget pixels ``(…, 2)`` (x, y) of voxel indices ``(…, 3)`` (the index along the
        view's axis is ignored)."""
        return self._screen_of_image(self.image_position(index_xyz))

    def index_at(self, point_px: np.ndarray, slice_index: float) -> np.ndarray:
        """Voxel indices ``(…, 3)`` (fractional) under widget pixels ``(…, 2)`` (x, y) in slice
        ``slice_index``."""
        point = np.asarray(point_px, dtype=np.float64)
        column = (point[..., 0] - self.left_px) / self.width_px * self.columns - 0.5
        row = (point[..., 1] - self.top_px) / self.height_px * self.rows - 0.5
        return self.index_of_image(np.stack([column, row], axis=-1), slice_index)

    def _screen_of_image(self, position: np.ndarray) -> np.ndarray:
        """Widget pixels ``(…, 2)`` of slice image positions ``(…, 2)`` (column, row)."""
        x = self.left_px + (position[..., 0] + 0.5) * self.width_px / self.columns
        y = self.top_px + (position[..., 1] + 0.5) * self.height_px / self.rows
        return np.stack([x, y], axis=-1)

    def plane_segment(
        self, volume: Volume, plane: ClipPlane, slice_index: float
    ) -> np.ndarray | None:
        """Where ``plane`` cuts slice ``slice_index``: the ends ``(2, 2)`` (x, y widget pixels)
        of that line within the slice's rectangle; None where the plane is parallel to the
        slice or misses the rectangle."""
        if _in_slice_share(self.orientation, plane) < PARALLEL:
            return None
        corner = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
        points = physical_position(volume, self.index_of_image(corner, slice_index))
        normal = _unit_normal(plane)
        offset, *along = (points - plane.point_xyz) @ normal  # signed distances at the corners
        gradient = np.array(along) - offset  # their change per column and per row
        foot = -offset * gradient / (gradient @ gradient)  # the line's point nearest (0, 0)
        ends = _clipped_line(foot, np.array([-gradient[1], gradient[0]]), self.columns, self.rows)
        return None if ends is None else self._screen_of_image(ends)

    def dragged_plane_point(
        self, volume: Volume, plane: ClipPlane, moved_px: np.ndarray
    ) -> tuple[float, float, float] | None:
        """The ``point_xyz`` of ``plane`` dragged by ``moved_px`` (widget pixels, right and
        down): moved along the plane's unit normal by the drag's physical displacement's share
        along it, so that its line in the slice follows the pointer; None where the plane is
        parallel to the slice (it has no line there)."""
        if _in_slice_share(self.orientation, plane) < PARALLEL:
            return None
        o = self.orientation
        mm_per_px = (
            self.columns * volume.spacing[o.right_axis] / self.width_px,
            self.rows * volume.spacing[o.up_axis] / self.height_px,
        )
        moved_mm = np.zeros(3)
        moved_mm[o.right_axis] = moved_px[0] * mm_per_px[0] * o.right_sign
        moved_mm[o.up_axis] = -moved_px[1] * mm_per_px[1] * o.up_sign
        normal = _unit_normal(plane)
        point = np.asarray(plane.point_xyz) + float(moved_mm @ normal) * normal
        return tuple(float(c) for c in point)  # type: ignore[return-value]


def _unit_normal(plane: ClipPlane) -> np.ndarray:
    """The plane's normal scaled to unit length."""
    normal = np.asarray(plane.normal_xyz, dtype=np.float64)
    return normal / np.linalg.norm(normal)


def _in_slice_share(orientation: SliceOrientation, plane: ClipPlane) -> float:
    """The length of the part of the plane's unit normal that lies in the view's slices."""
    normal = _unit_normal(plane)
    return float(np.hypot(normal[orientation.right_axis], normal[orientation.up_axis]))


def _clipped_line(
    point: np.ndarray, direction: np.ndarray, columns: int, rows: int
) -> np.ndarray | None:
    """The part ``(2, 2)`` of the line ``point + t·direction`` (slice image positions) inside
    the slice's rectangle (``−0.5 .. columns − 0.5``, ``−0.5 .. rows − 0.5``), or None
    (Liang–Barsky)."""
    t_low, t_high = -np.inf, np.inf
    for axis, last in enumerate((columns, rows)):
        low, high = -0.5, last - 0.5
        if abs(direction[axis]) < PARALLEL:
            if not low <= point[axis] <= high:
                return None
            continue
        ends = sorted(
            ((low - point[axis]) / direction[axis], (high - point[axis]) / direction[axis])
        )
        t_low, t_high = max(t_low, ends[0]), min(t_high, ends[1])
    if t_low >= t_high:
        return None
    return np.array([point + t_low * direction, point + t_high * direction])


def distance_to_segment(point: np.ndarray, segment: np.ndarray) -> float:
    """The distance from ``point`` (2,) to the segment between the ends ``segment`` (2, 2)."""
    start, end = np.asarray(segment, dtype=np.float64)
    along = end - start
    share = float(np.clip((point - start) @ along / max(along @ along, PARALLEL), 0.0, 1.0))
    return float(np.linalg.norm(point - (start + share * along)))
