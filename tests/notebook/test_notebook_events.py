"""The view's pointer events → camera: the trackball's expectations, through jupyter_rfb events."""

from __future__ import annotations

import math

import numpy as np
import pytest
from tests.interaction.test_trackball import DIAGONAL, same_rotation, screen_position

from volvis.document import Document
from volvis.interaction import Viewport
from volvis.model import Camera, RenderSettings, Volume
from volvis.model.camera import SCAN_VIEW
from volvis.model.scene import VolumeReference
from volvis.notebook.events import ViewGestures

VIEW_PX = (400.0, 300.0)
#: The whole view, where the frame is shown.
VIEWPORT = Viewport(0.0, 0.0, *VIEW_PX)


def cube_of_diagonal(diagonal: float) -> Volume:
    """A 2×2×2 volume whose box diagonal is ``diagonal`` world units."""
    spacing = diagonal / math.sqrt(3.0)
    return Volume(np.zeros((2, 2, 2), np.uint8), spacing=(spacing,) * 3)


@pytest.fixture
def document() -> Document:
    volume = cube_of_diagonal(DIAGONAL)
    document = Document()
    document.open(volume, VolumeReference(phantom="cube", sha256=volume.sha256), RenderSettings())
    return document


def pointer(kind: str, x: float, y: float, button: int = 1) -> dict:
    """A jupyter_rfb pointer event (new-style keys)."""
    buttons = () if kind == "pointer_up" else (button,)
    return {"type": kind, "x": x, "y": y, "button": button, "buttons": buttons, "modifiers": ()}


def drag(gestures: ViewGestures, path: list[tuple[float, float]], button: int = 1) -> None:
    gestures.handle(pointer("pointer_down", *path[0], button))
    for point in path[1:]:
        gestures.handle(pointer("pointer_move", *point, button))
    gestures.handle(pointer("pointer_up", *path[-1], button))


def with_camera(document: Document, camera: Camera) -> Document:
    document.update(camera=camera)
    document.end_gesture()
    return document


def test_a_rightward_left_drag_turns_the_front_of_the_volume_right(document):
    camera = with_camera(document, Camera(rotation=(1.0, 0.0, 0.0, 0.0))).settings.camera
    drag(ViewGestures(document, VIEW_PX), [(200, 150), (250, 150)])
    front = np.array([0.0, 0.0, 100.0])
    before = screen_position(camera, front, VIEWPORT)
    after = screen_position(document.settings.camera, front, VIEWPORT)
    assert after[0] > before[0] + 10
    assert after[1] == pytest.approx(before[1], abs=1e-6)


def test_an_upward_drag_turns_the_front_upwards(document):
    camera = with_camera(document, Camera(rotation=(1.0, 0.0, 0.0, 0.0))).settings.camera
    drag(ViewGestures(document, VIEW_PX), [(200, 150), (200, 100)])
    front = np.array([0.0, 0.0, 100.0])
    moved = screen_position(document.settings.camera, front, VIEWPORT)
    assert moved[1] < screen_position(camera, front, VIEWPORT)[1] - 10


def test_a_drag_and_its_reverse_return_the_camera_and_each_drag_is_one_undo_step(document):
    start = with_camera(document, Camera.from_angles(30, 20, 10, zoom=2.0)).settings.camera
    gestures = ViewGestures(document, VIEW_PX)
    a, b = (150.0, 120.0), (330.0, 260.0)
    drag(gestures, [a, (200.0, 200.0), b])
    turned = document.settings.camera
    assert not same_rotation(turned, start)
    drag(gestures, [b, a])
    assert same_rotation(document.settings.camera, start)
    assert document.settings.camera.zoom == start.zoom
    document.undo()
    assert same_rotation(document.settings.camera, turned)
    document.undo()
    assert same_rotation(document.settings.camera, start)


def test_drag_moves_are_continuous_edits_and_the_release_ends_the_gesture(document):
    seen: list[bool] = []
    document.settings_changed.connect(lambda _settings, continuous: seen.append(continuous))
    gestures = ViewGestures(document, VIEW_PX)
    gestures.handle(pointer("pointer_down", 100, 100))
    assert gestures.dragging
    gestures.handle(pointer("pointer_move", 120, 110))
    gestures.handle(pointer("pointer_move", 140, 120))
    gestures.handle(pointer("pointer_up", 140, 120))
    assert seen == [True, True]
    assert not gestures.dragging
    assert document.history[-2].camera != document.settings.camera  # the drag: one undo step
    assert len(document.history) == 2


@pytest.mark.parametrize("button", [2, 3])
def test_right_and_middle_drags_pan_with_the_pointer(document, button):
    camera = with_camera(
        document, Camera.from_angles(20, 35, zoom=1.7, projection="perspective")
    ).settings.camera
    drag(ViewGestures(document, VIEW_PX), [(100, 100), (130, 80), (160, 140)], button)
    moved = document.settings.camera
    assert moved.zoom == camera.zoom and moved.rotation == camera.rotation
    for point in (np.zeros(3), np.array([30.0, -20.0, 5.0])):
        shift = screen_position(moved, point, VIEWPORT) - screen_position(camera, point, VIEWPORT)
        assert shift == pytest.approx([60.0, 40.0])


def test_the_view_size_sets_the_trackball_viewport(document):
    gestures = ViewGestures(document, VIEW_PX)
    gestures.resize(800, 600)
    assert gestures.viewport == Viewport(0.0, 0.0, 800.0, 600.0)
    camera = with_camera(document, Camera(rotation=(1.0, 0.0, 0.0, 0.0))).settings.camera
    drag(gestures, [(400, 300), (400, 300)])  # the centre of the larger view: no turn
    assert same_rotation(document.settings.camera, camera)


def test_one_wheel_notch_zooms_by_the_trackballs_factor(document):
    gestures = ViewGestures(document, VIEW_PX)
    gestures.handle({"type": "wheel", "x": 5, "y": 5, "dx": 0, "dy": -100, "modifiers": ()})
    assert document.settings.camera.zoom == pytest.approx(1.1)
    gestures.handle({"type": "wheel", "x": 5, "y": 5, "dx": 0, "dy": 100, "modifiers": ()})
    assert document.settings.camera.zoom == pytest.approx(1.0)


def test_a_double_click_resets_the_camera_keeping_the_projection(document):
    with_camera(document, Camera.from_angles(10, 20, zoom=3, pan=(1, 2), projection="perspective"))
    ViewGestures(document, VIEW_PX).handle(pointer("double_click", 50, 50))
    camera = document.settings.camera
    assert camera.rotation == SCAN_VIEW and camera.zoom == 1.0 and camera.pan == (0.0, 0.0)
    assert camera.projection.value == "perspective"


def test_moves_without_a_press_and_other_buttons_change_nothing(document):
    gestures = ViewGestures(document, VIEW_PX)
    before = document.settings
    assert not gestures.handle(pointer("pointer_move", 10, 10))
    assert not gestures.handle(pointer("pointer_down", 10, 10, button=4))
    assert not gestures.handle(pointer("pointer_move", 50, 50, button=4))
    assert not gestures.handle({"type": "key_down", "key": "a"})
    assert document.settings is before


def test_old_style_event_type_keys_are_understood(document):
    gestures = ViewGestures(document, VIEW_PX)
    gestures.handle({"event_type": "wheel", "x": 0, "y": 0, "dy": -200})
    assert document.settings.camera.zoom == pytest.approx(1.21)
