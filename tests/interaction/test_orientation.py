"""The orientation marker's axes: the volume's or the patient's, as the camera sees them."""

from __future__ import annotations

import numpy as np
import pytest

from volvis.interaction.orientation import marker_ends, patient_directions
from volvis.model.camera import Camera


def ends_by_label(camera: Camera, patient_axes=None) -> dict[str, tuple[float, float, float]]:
    return {e.label: (e.right, e.up, e.depth) for e in marker_ends(camera, patient_axes)}


def test_the_scan_view_shows_x_right_y_down_and_z_away():
    ends = ends_by_label(Camera())
    assert ends == {
        "x": pytest.approx((1, 0, 0)),
        "y": pytest.approx((0, -1, 0)),
        "z": pytest.approx((0, 0, 1)),
    }


def test_a_transverse_series_from_the_feet_shows_l_right_and_a_up():
    ends = ends_by_label(Camera(), np.eye(3))
    assert set(ends) == set("RLAPIS")
    assert ends["L"] == pytest.approx((1, 0, 0)) and ends["R"] == pytest.approx((-1, 0, 0))
    assert ends["A"] == pytest.approx((0, 1, 0))
    assert ends["S"] == pytest.approx((0, 0, 1))  # looking from the feet towards the head


def test_the_ends_turn_with_the_camera_and_come_farthest_first():
    camera = Camera().rotated((0.0, 1.0, 0.0), 30.0)
    ends = marker_ends(camera, np.eye(3))
    depths = [end.depth for end in ends]
    assert depths == sorted(depths, reverse=True)
    for end in ends:
        assert end.right**2 + end.up**2 + end.depth**2 == pytest.approx(1.0)
    left = next(end for end in ends if end.label == "L")
    assert left.right == pytest.approx(np.cos(np.radians(30.0)))


def test_patient_directions_invert_the_axes_of_an_oblique_sagittal_series():
    angle = np.radians(20.0)
    row = np.array([0.0, np.cos(angle), np.sin(angle)])  # P, tilted towards S
    column = np.array([0.0, np.sin(angle), -np.cos(angle)])  # I, tilted towards P
    axes = np.stack([row, column, np.cross(row, column)])
    directions = patient_directions(axes)
    # A world vector v points to axes.T @ v in the patient: L, P and S come out as themselves.
    np.testing.assert_allclose(axes.T @ directions.T, np.eye(3), atol=1e-12)
