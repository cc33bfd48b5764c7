"""Standard views: the camera rotations that look at the volume along a world axis, and the
view a volume is first shown in."""

from __future__ import annotations

import math

import numpy as np

from volvis.analysis.histograms import JointHistogram
from volvis.analysis.upright import stands_on_first_row
from volvis.interaction.orientation import patient_directions
from volvis.model.camera import SCAN_VIEW, Camera, Quaternion
from volvis.model.volume import Volume

#: The scan view turned 180° about the screen's horizontal axis: y = 0 at the bottom, looking
#: along −z from the last slice (the identity rotation).
SCAN_VIEW_UPRIGHT: Quaternion = (1.0, 0.0, 0.0, 0.0)

#: For each standard view, the side the camera sits on: (view direction, up vector) in world
#: space. As in the default scan view, world −y (the first image row) is up where it can be;
#: "-z" is the default view itself.
STANDARD_VIEWS: dict[str, tuple[tuple[float, float, float], tuple[float, float, float]]] = {
    "+x": ((-1.0, 0.0, 0.0), (0.0, -1.0, 0.0)),
    "-x": ((1.0, 0.0, 0.0), (0.0, -1.0, 0.0)),
    "+y": ((0.0, -1.0, 0.0), (0.0, 0.0, -1.0)),
    "-y": ((0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
    "+z": ((0.0, 0.0, -1.0), (0.0, -1.0, 0.0)),
    "-z": ((0.0, 0.0, 1.0), (0.0, -1.0, 0.0)),
}


def quaternion_from_matrix(matrix: np.ndarray) -> Quaternion:
    """Unit quaternion (w, x, y, z) of a 3×3 rotation matrix (the largest-component method)."""
    m = np.asarray(matrix, dtype=np.float64)
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0.0:
        s = 2.0 * math.sqrt(1.0 + trace)
        q = (0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s)
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = ((m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s)
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = ((m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = ((m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s)
    return tuple(float(c) for c in q)  # type: ignore[return-value]


def looking(view: tuple[float, float, float], up: tuple[float, float, float]) -> Quaternion:
    """Camera rotation looking along ``view`` with ``up`` (orthogonal to it) as the up vector."""
    view_v = np.asarray(view, dtype=np.float64)
    up_v = np.asarray(up, dtype=np.float64)
    right = np.cross(view_v, up_v)
    return quaternion_from_matrix(np.column_stack([right, up_v, -view_v]))


def standard_view(camera: Camera, side: str) -> Camera:
    """``camera`` looking at the volume from ``side`` (``"+x"``, ``"-x"``, … ``"-z"``), centred.

    The zoom, projection and field of view are kept; the pan is reset.
    """
    if side not in STANDARD_VIEWS:
        raise ValueError(
            f"unknown standard view {side!r}; choose one of {', '.join(STANDARD_VIEWS)}"
        )
    rotation = looking(*STANDARD_VIEWS[side])
    return camera.model_copy(update={"rotation": rotation, "pan": (0.0, 0.0)})


def anterior_view(patient_axes: np.ndarray) -> Quaternion:
    """Camera rotation facing the patient (looking from anterior to posterior) with the head up.

    ``patient_axes``: the LPS directions of the volume's x, y and z axes as rows
    (``Volume.patient_axes``). The patient's left is on the right of the screen, as when facing
    a person; the up vector is the superior direction made orthogonal to the view.
    """
    _, posterior, superior = patient_directions(patient_axes)
    up = superior - (superior @ posterior) * posterior
    return looking(tuple(posterior), tuple(up / np.linalg.norm(up)))


def first_view(volume: Volume, joint: JointHistogram | None = None) -> Quaternion:
    """The camera rotation ``volume`` is first shown with.

    Facing the patient, head up (:func:`anterior_view`), when the volume records the patient's
    axes; else the scan view, turned upright (:data:`SCAN_VIEW_UPRIGHT`) when the object rests
    on its y = 0 end (:func:`~volvis.analysis.upright.stands_on_first_row`).
    """
    if volume.patient_axes is not None:
        return anterior_view(volume.patient_axes)
    return SCAN_VIEW_UPRIGHT if stands_on_first_row(volume, joint) else SCAN_VIEW
