"""A toolkit-free virtual trackball: pointer positions in pixels and a camera in, a new camera out.

About this technique: a press point and the current pointer position are lifted onto a virtual
sphere in front of the image (Bell's trackball: a sphere near the centre that blends into a
hyperbolic sheet further out, so points outside the ball still rotate smoothly). The rotation
carrying the first onto the second is applied to the object, i.e. the camera turns the opposite
way about the volume centre. Each drag is measured from its press point, so dragging back to where
the press started restores the camera exactly, and a drag from A to B followed by one from B to A
returns it too.

Panning shifts the view centre by the world distance one pixel of the displayed image covers
(``D / (zoom * s)``, docs/rendering.md), so the volume follows the pointer; zooming multiplies
``Camera.zoom``. Neither touches the other camera fields.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from volvis.model.camera import SCAN_VIEW, Camera, Quaternion

#: Zoom factor per wheel notch (one notch = 120 eighths of a degree in most toolkits).
ZOOM_PER_STEP = 1.1
#: Limits of ``Camera.zoom`` the wheel keeps to.
ZOOM_RANGE = (0.02, 1000.0)
#: Rotation angle per unit of sphere angle: 1.5 turns a centre-to-rim drag into about 95 degrees.
ROTATION_GAIN = 1.5


class DragMode(StrEnum):
    """What a pointer drag does to the camera."""

    ROTATE = "rotate"
    """Turn the volume about its centre (left button)."""
    PAN = "pan"
    """Shift the view centre (right or middle button)."""


@dataclass(frozen=True)
class Viewport:
    """The rectangle, in pointer pixels, where the rendered image is shown.

    ``left``/``top`` is its upper-left corner; pointer coordinates grow right and down.
    """

    left: float
    top: float
    width: float
    height: float

    @property
    def centre(self) -> tuple[float, float]:
        """Pointer coordinates of the rectangle's centre."""
        return (self.left + self.width / 2.0, self.top + self.height / 2.0)

    @property
    def shorter_side(self) -> float:
        """Length in pixels of the shorter side (at least one pixel)."""
        return max(min(self.width, self.height), 1.0)


def sphere_point(x: float, y: float, viewport: Viewport) -> np.ndarray:
    """Lift the pointer position onto the trackball surface, in camera coordinates.

    The ball's radius is half the viewport's shorter side; camera x points right, y up and z
    towards the viewer. Returns a unit vector.
    """
    cx, cy = viewport.centre
    radius = viewport.shorter_side / 2.0
    px = (x - cx) / radius
    py = -(y - cy) / radius
    d2 = px * px + py * py
    pz = math.sqrt(1.0 - d2) if d2 <= 0.5 else 0.5 / math.sqrt(d2)
    vector = np.array([px, py, pz])
    return vector / np.linalg.norm(vector)


def rotation_between(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, float]:
    """Axis (unit, or zero when there is no turn) and angle in degrees turning ``a`` onto ``b``."""
    axis = np.cross(a, b)
    sine = float(np.linalg.norm(axis))
    angle_deg = math.degrees(math.atan2(sine, float(np.dot(a, b))))
    if sine < 1e-12:
        return np.zeros(3), 0.0
    return axis / sine, angle_deg


def orbit(
    camera: Camera, start: tuple[float, float], end: tuple[float, float], viewport: Viewport
) -> Camera:
    """The camera after the volume was dragged from ``start`` to ``end`` (pointer pixels)."""
    axis_world, angle_deg = drag_rotation(camera, start, end, viewport)
    if angle_deg == 0.0:
        return camera
    return camera.rotated(axis_world, -angle_deg)


def drag_rotation(
    camera: Camera, start: tuple[float, float], end: tuple[float, float], viewport: Viewport
) -> tuple[tuple[float, float, float], float]:
    """The world axis and angle (degrees, :data:`ROTATION_GAIN` applied) by which a trackball
    drag from ``start`` to ``end`` (pointer pixels) turns what is under it."""
    axis_camera, angle_deg = rotation_between(
        sphere_point(*start, viewport), sphere_point(*end, viewport)
    )
    right, up, view = camera.basis()
    axis_world = axis_camera[0] * right + axis_camera[1] * up - axis_camera[2] * view
    return tuple(float(c) for c in axis_world), ROTATION_GAIN * angle_deg


def world_per_pixel(camera: Camera, viewport: Viewport, diagonal: float) -> float:
    """World units one displayed pixel spans on the plane through the volume centre."""
    return diagonal / (camera.zoom * viewport.shorter_side)


def panned(
    camera: Camera, dx_px: float, dy_px: float, viewport: Viewport, diagonal: float
) -> Camera:
    """The camera after the image was dragged by ``(dx_px, dy_px)`` pointer pixels (y down)."""
    scale = world_per_pixel(camera, viewport, diagonal)
    pan_x, pan_y = camera.pan
    return camera.model_copy(update={"pan": (pan_x - dx_px * scale, pan_y + dy_px * scale)})


def zoomed(camera: Camera, steps: float) -> Camera:
    """The camera after ``steps`` wheel notches (positive = closer), within ``ZOOM_RANGE``."""
    low, high = ZOOM_RANGE
    log_zoom = math.log(camera.zoom) + steps * math.log(ZOOM_PER_STEP)
    zoom = min(max(math.exp(min(log_zoom, 700.0)), low), high)
    return camera.model_copy(update={"zoom": zoom})


def reset(camera: Camera, rotation: Quaternion = SCAN_VIEW) -> Camera:
    """The default view (``rotation``, e.g. the volume's first view; zoom 1, centred), keeping
    the projection and field of view."""
    return Camera(rotation=rotation, projection=camera.projection, fov_deg=camera.fov_deg)


class Trackball:
    """One pointer gesture at a time: ``press``, any number of ``drag``, ``release``.

    Parameters
    ----------
    diagonal
        The volume's diagonal in world units, which sets how far a pan pixel moves.
    """

    def __init__(self, diagonal: float = 1.0) -> None:
        self.diagonal = diagonal
        self._start: tuple[float, float] | None = None
        self._camera: Camera | None = None
        self._viewport: Viewport | None = None
        self._mode = DragMode.ROTATE

    @property
    def active(self) -> bool:
        """Whether a gesture is under way."""
        return self._start is not None

    @property
    def mode(self) -> DragMode:
        """What the current (or last) gesture does."""
        return self._mode

    def press(
        self,
        x: float,
        y: float,
        camera: Camera,
        viewport: Viewport,
        mode: DragMode = DragMode.ROTATE,
    ) -> None:
        """Start a gesture at pointer ``(x, y)`` from ``camera``."""
        self._start = (x, y)
        self._camera = camera
        self._viewport = viewport
        self._mode = DragMode(mode)

    def drag(self, x: float, y: float) -> Camera:
        """The camera for the pointer now at ``(x, y)``, measured from the press."""
        if self._start is None or self._camera is None or self._viewport is None:
            raise RuntimeError("Trackball.drag called without a press")
        if self._mode is DragMode.PAN:
            dx, dy = x - self._start[0], y - self._start[1]
            return panned(self._camera, dx, dy, self._viewport, self.diagonal)
        return orbit(self._camera, self._start, (x, y), self._viewport)

    def release(self) -> None:
        """End the gesture."""
        self._start = None
        self._camera = None
        self._viewport = None
