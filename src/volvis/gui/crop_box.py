"""The crop box's geometry: its bounds in the volume, its faces, and its projection into the view.

Index space is the renderer's (docs/rendering.md, "Camera and rays"): the world position of
voxel index ``i`` is ``(i - top / 2) * spacing``, where ``top`` is the last index along each
axis of the grid the kernels sample (``n - 1``, or 1 along a single-voxel axis, which the
kernels widen to two voxels). Pixel positions are ``(row, column)`` with integers at pixel
centres, so a point on the ray of pixel ``(r, c)`` projects to ``(r, c)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from volvis.model.camera import Camera, Projection
from volvis.model.settings import CropBox
from volvis.model.volume import Volume
from volvis.render.derived import kernel_data
from volvis.render.rays import ray_parameters

#: A crop box as the app edits it: ``(x0, y0, z0, x1, y1, z1)`` (``Clip.box`` nests the two
#: corners: :func:`flat_box`, :func:`nested_box`).
FlatBox = tuple[float, float, float, float, float, float]


#: Least size of the box along an axis, voxels (the fields' resolution).
MIN_SIZE_VOXELS = 0.1
#: Decimals of a box index set by dragging a face (as the fields show them).
INDEX_DECIMALS = 1
#: A face can be dragged only while its axis is at least this far from the view direction
#: (nearer, the face moves mostly in depth and a small drag would move it far).
FACE_MIN_ANGLE_DEG = 10.0
#: Perspective: parts of the box nearer the eye than this fraction of the eye's distance from
#: the centre are cut off before projecting (behind the eye nothing has a pixel).
NEAR_FRACTION = 1e-3
#: The box's 12 edges as pairs of corner numbers; corner ``k`` takes the upper index along
#: axis ``a`` where bit ``a`` of ``k`` is set.
BOX_EDGES = tuple(
    (corner, corner | 1 << axis)
    for axis in range(3)
    for corner in range(8)
    if not corner >> axis & 1
)


def flat_box(box: CropBox) -> FlatBox:
    """``Clip.box``'s two corners as one six-tuple."""
    return (*(float(c) for c in box[0]), *(float(c) for c in box[1]))  # type: ignore[return-value]


def nested_box(box: FlatBox) -> CropBox:
    """A six-tuple box as ``Clip.box`` holds it: its lower corner, then its upper one."""
    return (tuple(box[:3]), tuple(box[3:]))  # type: ignore[return-value]


def top_index(volume: Volume) -> np.ndarray:
    """The last voxel index along x, y and z of the grid the renderer samples."""
    return np.maximum(np.asarray(volume.shape_xyz, dtype=np.float64) - 1.0, 1.0)


def whole_box(volume: Volume) -> FlatBox:
    """The box of the whole volume, ``(0, 0, 0, top_x, top_y, top_z)``."""
    return (0.0, 0.0, 0.0, *(float(t) for t in top_index(volume)))


def cut_box(box: FlatBox, top: np.ndarray) -> FlatBox:
    """``box`` cut to the grid ``0 .. top``, at least :data:`MIN_SIZE_VOXELS` along each axis."""
    lower, upper = [], []
    for low, high, last in zip(box[:3], box[3:], top, strict=True):
        low = min(max(low, 0.0), last - MIN_SIZE_VOXELS)
        lower.append(float(low))
        upper.append(float(min(max(high, low + MIN_SIZE_VOXELS), last)))
    return (*lower, *upper)


def drawn_box(box: CropBox | None, volume: Volume) -> FlatBox | None:
    """The part of ``box`` (``Clip.box``) the renderer draws, cut to ``volume``; None: none
    (no box, or one wholly beyond the volume, which keeps nothing)."""
    top = top_index(volume)
    if box is None or any(low > last for low, last in zip(box[0], top, strict=True)):
        return None
    return cut_box(flat_box(box), top)


def moved_face(box: FlatBox, axis: int, upper: bool, index: float, top: np.ndarray) -> FlatBox:
    """``box`` (cut to the grid) with its lower or upper face along ``axis`` moved to
    ``index``, kept inside the grid and at least :data:`MIN_SIZE_VOXELS` from the other face."""
    cut = list(cut_box(box, top))
    if upper:
        cut[axis + 3] = float(min(max(index, cut[axis] + MIN_SIZE_VOXELS), top[axis]))
    else:
        cut[axis] = float(max(min(index, cut[axis + 3] - MIN_SIZE_VOXELS), 0.0))
    return tuple(cut)  # type: ignore[return-value]


def physical_position(volume: Volume, axis: int, index: float) -> float:
    """Where voxel index ``index`` along ``axis`` lies in the volume's frame:
    ``index * spacing + origin``, in the spacing's unit."""
    return index * volume.spacing[axis] + volume.origin[axis]


def box_corners(box: FlatBox) -> np.ndarray:
    """The box's 8 corners as ``(8, 3)`` voxel indices (x, y, z), numbered as in
    :data:`BOX_EDGES`."""
    lower, upper = np.asarray(box[:3], dtype=np.float64), np.asarray(box[3:], dtype=np.float64)
    bits = (np.arange(8)[:, None] >> np.arange(3)) & 1
    return np.where(bits == 1, upper, lower)


@dataclass(frozen=True)
class ViewProjection:
    """Voxel indices → image pixels, as the renderer's rays see them.

    Build it with :meth:`of`. ``depth`` is the distance along the view direction from the
    image plane (orthographic) or from the eye (perspective); ``pixel_size`` is the world size
    of a pixel (orthographic) or that size per unit of depth (perspective).
    """

    right: np.ndarray
    up: np.ndarray
    view: np.ndarray
    origin: np.ndarray
    pixel_size: float
    perspective: bool
    near: float
    width: int
    height: int
    spacing: np.ndarray
    centre_index: np.ndarray

    @classmethod
    def of(cls, volume: Volume, camera: Camera, width: int, height: int) -> ViewProjection:
        """The projection of ``camera`` onto a ``width × height`` image of ``volume``, read
        off the renderer's own rays (``volvis.render.rays.ray_parameters``)."""
        rays = ray_parameters(volume, kernel_data(volume).shape, camera, width, height)[0]

        def vector(name: str) -> np.ndarray:
            return np.array([rays[name][axis] for axis in "xyz"], dtype=np.float64)

        right, up, view = camera.basis()
        perspective = camera.projection is Projection.PERSPECTIVE
        if perspective:
            origin = vector("origin")  # the eye
            pixel_size = float(np.linalg.norm(vector("direction_per_column")))
            near = NEAR_FRACTION * float(-origin @ view)
        else:  # the image centre on the image plane, from pixel (0, 0)'s ray
            per_column, per_row = vector("origin_per_column"), vector("origin_per_row")
            origin = vector("origin") + (width / 2.0 - 0.5) * per_column
            origin += (height / 2.0 - 0.5) * per_row
            pixel_size, near = float(np.linalg.norm(per_column)), -math.inf
        return cls(
            right=right,
            up=up,
            view=view,
            origin=origin,
            pixel_size=pixel_size,
            perspective=perspective,
            near=near,
            width=width,
            height=height,
            spacing=1.0 / vector("inverse_spacing"),
            centre_index=vector("centre_index"),
        )

    def world(self, points_index: np.ndarray) -> np.ndarray:
        """World positions ``(N, 3)`` of voxel indices ``(N, 3)`` (x, y, z)."""
        return (np.asarray(points_index, dtype=np.float64) - self.centre_index) * self.spacing

    def depths(self, points_index: np.ndarray) -> np.ndarray:
        """Depth ``(N,)`` of each point along the view direction (see the class)."""
        return (self.world(points_index) - self.origin) @ self.view

    def pixels(self, points_index: np.ndarray) -> np.ndarray:
        """Pixel positions ``(N, 2)`` (row, column) of voxel indices ``(N, 3)``; meaningful
        only for points deeper than :attr:`near`."""
        offset = self.world(points_index) - self.origin
        size = self.pixel_size * (offset @ self.view if self.perspective else 1.0)
        column = offset @ self.right / size + self.width / 2.0 - 0.5
        row = self.height / 2.0 - 0.5 - offset @ self.up / size
        return np.column_stack([row, column])

    def segment(self, start: np.ndarray, end: np.ndarray) -> np.ndarray | None:
        """The pixel ends ``(2, 2)`` of the segment between two voxel indices, cut where it
        passes nearer than :attr:`near`; None when all of it does."""
        ends = np.array([start, end], dtype=np.float64)
        depth = self.depths(ends)
        if (depth < self.near).all():
            return None
        if (depth < self.near).any():
            near_end = int(np.argmin(depth))
            fraction = (self.near - depth[near_end]) / (depth[1 - near_end] - depth[near_end])
            ends[near_end] += fraction * (ends[1 - near_end] - ends[near_end])
        return self.pixels(ends)


def box_edges_px(box: FlatBox, projection: ViewProjection) -> list[np.ndarray]:
    """The box's visible edges, each as pixel ends ``(2, 2)`` (row, column)."""
    corners = box_corners(box)
    segments = (projection.segment(corners[a], corners[b]) for a, b in BOX_EDGES)
    return [segment for segment in segments if segment is not None]


@dataclass(frozen=True)
class FaceHandle:
    """The drag handle of one face of the box.

    Attributes
    ----------
    axis, upper
        The face: the lower or upper one along axis 0, 1 or 2 (x, y, z).
    index
        The face's voxel index along its axis.
    pixel
        The face centre's pixel (row, column).
    pixels_per_voxel
        How far (rows, columns) the centre's pixel moves when the face moves one voxel.
    """

    axis: int
    upper: bool
    index: float
    pixel: np.ndarray
    pixels_per_voxel: np.ndarray

    def index_after(self, moved_px: np.ndarray) -> float:
        """The face's index once its handle was dragged by ``moved_px`` (rows, columns): the
        drag's share along the face's axis on screen."""
        step = self.pixels_per_voxel
        voxels = float(np.dot(moved_px, step) / np.dot(step, step))
        return round(self.index + voxels, INDEX_DECIMALS)


def face_handles(box: FlatBox, projection: ViewProjection) -> list[FaceHandle]:
    """The handles of the faces that can be dragged: in front of the eye, their axis at least
    :data:`FACE_MIN_ANGLE_DEG` from the view direction."""
    lower, upper = np.asarray(box[:3], dtype=np.float64), np.asarray(box[3:], dtype=np.float64)
    middle = (lower + upper) / 2.0
    handles = []
    for axis in range(3):
        axis_world = np.eye(3)[axis]
        if abs(axis_world @ projection.view) > math.cos(math.radians(FACE_MIN_ANGLE_DEG)):
            continue
        for is_upper, index in ((False, lower[axis]), (True, upper[axis])):
            centre = middle.copy()
            centre[axis] = index
            ahead = centre + np.eye(3)[axis]
            points = np.array([centre, ahead])
            if (projection.depths(points) < projection.near).any():
                continue
            start, end = projection.pixels(points)
            handles.append(FaceHandle(axis, is_upper, float(index), start, end - start))
    return handles


def nearest_handle(
    handles: list[FaceHandle], pixel: np.ndarray, radius_px: float
) -> FaceHandle | None:
    """The handle nearest to ``pixel`` (row, column) if it is within ``radius_px``, else None."""
    if not handles:
        return None
    distances = [float(np.hypot(*(handle.pixel - pixel))) for handle in handles]
    nearest = int(np.argmin(distances))
    return handles[nearest] if distances[nearest] <= radius_px else None
