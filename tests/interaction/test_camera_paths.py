"""Movie camera paths: the turntable, the undo history's views and the glide between views."""

from __future__ import annotations

import numpy as np
import pytest

from volvis.data import nested_shells
from volvis.document import Document
from volvis.interaction import (
    camera_tour,
    distinct_cameras,
    interpolate_camera,
    standard_view,
    turntable,
    zoomed,
)
from volvis.model import Camera, Projection, RenderSettings
from volvis.model.scene import VolumeReference
from volvis.model.transfer import TransferFunction1D


def same_rotation(a: Camera, b: Camera) -> bool:
    """Quaternions q and -q are the same rotation."""
    qa, qb = np.array(a.rotation), np.array(b.rotation)
    return bool(np.allclose(qa, qb, atol=1e-9) or np.allclose(qa, -qb, atol=1e-9))


def test_a_turntable_turns_by_equal_steps_and_loops():
    settings = RenderSettings()
    frames = turntable(settings, "z", 4)
    assert len(frames) == 4
    assert frames[0] == settings
    for index, frame in enumerate(frames):
        assert same_rotation(frame.camera, settings.camera.rotated((0, 0, 1), 90 * index))
        assert frame.model_copy(update={"camera": settings.camera}) == settings


def test_the_glide_between_two_views_ends_at_both_and_halves_the_turn():
    start = Camera(zoom=1.0, pan=(0.0, 0.0))
    end = start.rotated((0, 1, 0), 90).model_copy(
        update={"zoom": 4.0, "pan": (2.0, -2.0), "projection": Projection.PERSPECTIVE}
    )
    assert interpolate_camera(start, end, 0.0) == start
    assert same_rotation(interpolate_camera(start, end, 1.0), end)
    middle = interpolate_camera(start, end, 0.5)
    assert same_rotation(middle, start.rotated((0, 1, 0), 45))
    assert middle.zoom == pytest.approx(2.0), "the zoom changes by a constant factor"
    assert middle.pan == pytest.approx((1.0, -1.0))
    assert middle.projection is Projection.PERSPECTIVE


def test_the_glide_takes_the_shorter_way_round():
    start = Camera()
    end = start.rotated((0, 1, 0), 170)
    flipped = end.model_copy(update={"rotation": tuple(-c for c in end.rotation)})
    assert same_rotation(interpolate_camera(start, flipped, 0.5), start.rotated((0, 1, 0), 85))


def test_the_history_path_visits_each_view_of_the_undo_history_once():
    volume = nested_shells(24)
    document = Document()
    document.open(volume, VolumeReference(demo=True, sha256=volume.sha256))
    first = document.settings.camera
    document.update(camera=standard_view(first, "+x"))
    document.update(tf1d=TransferFunction1D.ramp(0.0, 0.5))
    document.update(camera=zoomed(document.settings.camera, 2.0))
    document.update(camera=standard_view(first, "+y"))
    document.undo()
    views = [first, standard_view(first, "+x"), zoomed(standard_view(first, "+x"), 2.0)]
    cameras = distinct_cameras(document.history)
    assert cameras == [*views, standard_view(first, "+y")], "undone steps are part of the path"

    stepped = camera_tour(document.settings, cameras, 1)
    assert [frame.camera for frame in stepped] == cameras
    glided = camera_tour(document.settings, cameras, 3)
    assert len(glided) == 3 * 3 + 1
    assert [frame.camera for frame in glided[::3]] == cameras
    assert all(frame.tf1d == document.settings.tf1d for frame in glided)
    assert not any(frame.camera in cameras for frame in glided[1::3]), "in-between views"
