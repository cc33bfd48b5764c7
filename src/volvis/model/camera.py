"""Camera: orientation as a unit quaternion, zoom, pan and projection (docs/rendering.md)."""

from __future__ import annotations

import math
import sys
from enum import StrEnum
from typing import Annotated

import numpy as np
from pydantic import Field, field_validator

from volvis.model.base import Frozen

Quaternion = tuple[float, float, float, float]


class Projection(StrEnum):
    """How rays leave the image plane."""

    ORTHOGRAPHIC = "orthographic"
    """Parallel rays, as in VolVis (the default)."""
    PERSPECTIVE = "perspective"
    """Rays from an eye point with the field of view ``fov_deg``."""


def quaternion_multiply(a: Quaternion, b: Quaternion) -> Quaternion:
    """Hamilton product ``a * b`` of quaternions given as (w, x, y, z)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def quaternion_from_axis_angle(axis: tuple[float, float, float], angle_deg: float) -> Quaternion:
    """Unit quaternion rotating by ``angle_deg`` about ``axis`` (right-handed)."""
    norm = math.sqrt(sum(a * a for a in axis))
    if norm == 0.0:
        return (1.0, 0.0, 0.0, 0.0)
    half = math.radians(angle_deg) / 2.0
    s = math.sin(half) / norm
    return (math.cos(half), axis[0] * s, axis[1] * s, axis[2] * s)


def quaternion_to_matrix(q: Quaternion) -> np.ndarray:
    """3×3 rotation matrix of the unit quaternion ``q`` (w, x, y, z)."""
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


#: The default view: the volume as its slices are stored and shown by image viewers — x to the
#: right, the first image row (y = 0) at the top — looking along +z from the first slice. It is
#: the identity turned 180° about x.
SCAN_VIEW: Quaternion = (0.0, 1.0, 0.0, 0.0)


#: A quaternion this close to unit length counts as normalised (dividing by its norm again
#: could change its last bits).
_UNIT_NORM_TOLERANCE = 8 * sys.float_info.epsilon


#: Zoom bounds: beyond them the rays' arithmetic leaves float64's range (and no view needs them).
MIN_ZOOM = 1e-3
MAX_ZOOM = 1000.0


class Camera(Frozen):
    """Where the volume is seen from.

    The camera frame has x to the right, y up and looks along −z. ``rotation`` turns that frame
    into world coordinates: the identity looks down the world −z axis with world +y up; the
    default, :data:`SCAN_VIEW`, shows the slices as stored. The volume's centre sits at the
    world origin; the image plane passes through it.
    """

    rotation: Quaternion = Field(
        default=SCAN_VIEW,
        description="camera-to-world rotation, unit quaternion (w, x, y, z)",
    )
    zoom: Annotated[float, Field(ge=MIN_ZOOM, le=MAX_ZOOM)] = Field(
        default=1.0, description="1 = the image's shorter side spans the volume diagonal"
    )
    pan: tuple[float, float] = Field(
        default=(0.0, 0.0),
        description="shift of the view centre along the camera's right/up axes, world units",
    )
    projection: Projection = Projection.ORTHOGRAPHIC
    fov_deg: Annotated[float, Field(gt=1.0, lt=170.0)] = Field(
        default=30.0, description="vertical field of view of the perspective projection, degrees"
    )

    @field_validator("rotation")
    @classmethod
    def _normalise(cls, q: Quaternion) -> Quaternion:
        norm = math.sqrt(sum(c * c for c in q))
        if not math.isfinite(norm) or norm < 1e-9:
            raise ValueError("rotation must be a non-zero quaternion (w, x, y, z)")
        if abs(norm - 1.0) <= _UNIT_NORM_TOLERANCE:
            return q  # kept bit for bit, so that a camera read back equals the one written
        return (q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm)

    def basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World-space unit vectors ``(right, up, view_direction)`` of this camera."""
        m = quaternion_to_matrix(self.rotation)
        return m[:, 0].copy(), m[:, 1].copy(), -m[:, 2]

    def rotated(self, axis_world: tuple[float, float, float], angle_deg: float) -> Camera:
        """This camera turned about a world axis through the volume centre."""
        q = quaternion_multiply(quaternion_from_axis_angle(axis_world, angle_deg), self.rotation)
        return self.model_copy(update={"rotation": self._normalise(q)})

    @classmethod
    def from_angles(
        cls,
        azimuth_deg: float = 0.0,
        elevation_deg: float = 0.0,
        roll_deg: float = 0.0,
        *,
        start: Quaternion = SCAN_VIEW,
        **fields,
    ) -> Camera:
        """The ``start`` view (default: the scan view) turned by azimuth (about the screen's
        vertical axis), then elevation (about its horizontal axis), then roll (about the view
        direction), all in degrees."""
        q: Quaternion = start
        q = quaternion_multiply(q, quaternion_from_axis_angle((0.0, 1.0, 0.0), azimuth_deg))
        q = quaternion_multiply(q, quaternion_from_axis_angle((1.0, 0.0, 0.0), -elevation_deg))
        q = quaternion_multiply(q, quaternion_from_axis_angle((0.0, 0.0, 1.0), roll_deg))
        return cls(rotation=q, **fields)
