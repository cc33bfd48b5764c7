"""Camera paths for movies: a turntable about a world axis, a tour through a list of cameras."""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Sequence

import numpy as np

from volvis.model.camera import Camera, Quaternion
from volvis.model.settings import RenderSettings

#: The world axes a turntable turns about.
AXES: dict[str, tuple[float, float, float]] = {
    "x": (1.0, 0.0, 0.0),
    "y": (0.0, 1.0, 0.0),
    "z": (0.0, 0.0, 1.0),
}


def turntable(settings: RenderSettings, axis: str, frames: int) -> list[RenderSettings]:
    """Each frame's settings: the camera turned by ``i * 360 / frames`` degrees about ``axis``.

    The last frame stops one step short of the first, so the movie loops.
    """
    return [
        settings.model_copy(
            update={"camera": settings.camera.rotated(AXES[axis], index * 360.0 / frames)}
        )
        for index in range(frames)
    ]


def distinct_cameras(snapshots: Iterable[RenderSettings]) -> list[Camera]:
    """The cameras of ``snapshots`` in order, each run of equal ones kept once."""
    cameras: list[Camera] = []
    for snapshot in snapshots:
        if not cameras or snapshot.camera != cameras[-1]:
            cameras.append(snapshot.camera)
    return cameras


def _slerp(a: Quaternion, b: Quaternion, t: float) -> Quaternion:
    """The unit rotation ``t`` of the way from ``a`` to ``b`` along the shorter arc."""
    qa, qb = np.asarray(a), np.asarray(b)
    dot = float(qa @ qb)
    if dot < 0.0:
        qb, dot = -qb, -dot
    angle = math.acos(min(dot, 1.0))
    if angle < 1e-6:
        q = qa + t * (qb - qa)
    else:
        q = (math.sin((1.0 - t) * angle) * qa + math.sin(t * angle) * qb) / math.sin(angle)
    return tuple(float(c) for c in q / np.linalg.norm(q))  # type: ignore[return-value]


def interpolate_camera(a: Camera, b: Camera, t: float) -> Camera:
    """The camera ``t`` (0..1) of the way from ``a`` to ``b``.

    The rotation turns along the shorter arc at constant speed, the zoom changes by a constant
    factor per step, pan and field of view linearly; the projection switches half-way.
    """
    return Camera.model_validate(
        {
            **dict(a),
            "rotation": _slerp(a.rotation, b.rotation, t),
            "zoom": a.zoom ** (1.0 - t) * b.zoom**t,
            "pan": tuple(x + t * (y - x) for x, y in zip(a.pan, b.pan, strict=True)),
            "projection": a.projection if t < 0.5 else b.projection,
            "fov_deg": a.fov_deg + t * (b.fov_deg - a.fov_deg),
        }
    )


def camera_tour(
    settings: RenderSettings, cameras: Sequence[Camera], frames_per_move: int
) -> list[RenderSettings]:
    """``settings`` seen from each of ``cameras`` in turn, ``frames_per_move`` frames per move.

    One frame per move steps from camera to camera; more interpolate between them. The tour
    starts at the first camera and ends at the last: ``(len(cameras) - 1) * frames_per_move + 1``
    frames.
    """
    steps = [
        interpolate_camera(a, b, index / frames_per_move)
        for a, b in itertools.pairwise(cameras)
        for index in range(frames_per_move)
    ]
    return [settings.model_copy(update={"camera": camera}) for camera in [*steps, *cameras[-1:]]]
