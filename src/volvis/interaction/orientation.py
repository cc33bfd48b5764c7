"""The orientation marker's geometry: where the volume's or the patient's axes point on screen.

The marker shows three axes turning with the camera: the patient's L, P and S directions (each
axis labelled at both ends, R–L, A–P, I–S) when the volume records them
(``Volume.patient_axes``), else the volume's x, y and z axes (labelled at their positive ends).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from volvis.model.camera import Camera

#: End labels (negative, positive) of the patient's L, P and S axes.
PATIENT_LABELS = (("R", "L"), ("A", "P"), ("I", "S"))
#: End labels (negative, positive) of the volume's x, y and z axes.
VOLUME_LABELS = (("", "x"), ("", "y"), ("", "z"))


@dataclass(frozen=True)
class MarkerEnd:
    """One end of a marker axis as the camera sees it.

    Attributes
    ----------
    label
        What the end is called ("L", "x", …).
    axis
        Which axis it ends: 0, 1, 2 (x, y, z; or L, P, S).
    positive
        Whether it is the axis's positive end.
    right, up
        The screen components of its unit direction from the centre (right and up, in [−1, 1]).
    depth
        Its component along the view direction: > 0 points away from the viewer.
    """

    label: str
    axis: int
    positive: bool
    right: float
    up: float
    depth: float


def patient_directions(patient_axes: np.ndarray) -> np.ndarray:
    """World directions (rows, unit length) of the patient's L, P and S axes.

    ``patient_axes`` holds the LPS directions of the volume's x, y and z axes as rows (world
    axes are the volume's); a vector with world components ``v`` points to ``patient_axes.T @ v``
    in the patient, so the patient's axes are the columns of its inverse transpose.
    """
    directions = np.linalg.inv(np.asarray(patient_axes, dtype=np.float64).T).T
    return directions / np.linalg.norm(directions, axis=1, keepdims=True)


def marker_ends(camera: Camera, patient_axes: np.ndarray | None = None) -> tuple[MarkerEnd, ...]:
    """The labelled axis ends of the marker seen by ``camera``, the farthest first (the order to
    draw them in)."""
    basis = np.stack(camera.basis())  # rows: right, up, view
    if patient_axes is None:
        directions, labels = np.eye(3), VOLUME_LABELS
    else:
        directions, labels = patient_directions(patient_axes), PATIENT_LABELS
    ends = []
    for axis, (direction, pair) in enumerate(zip(directions, labels, strict=True)):
        for sign, label in zip((-1.0, 1.0), pair, strict=True):
            if label:
                right, up, depth = (float(c) for c in basis @ (sign * direction))
                ends.append(MarkerEnd(label, axis, sign > 0, right, up, depth))
    return tuple(sorted(ends, key=lambda end: -end.depth))
