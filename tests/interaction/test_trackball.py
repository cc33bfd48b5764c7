"""The trackball maths: rotations reverse exactly, pans and zooms keep everything else."""

from __future__ import annotations

import numpy as np
import pytest

from volvis.interaction import (
    STANDARD_VIEWS,
    DragMode,
    Trackball,
    Viewport,
    panned,
    reset,
    sphere_point,
    standard_view,
    zoomed,
)
from volvis.interaction.trackball import ZOOM_RANGE
from volvis.model import Camera, Projection
from volvis.model.camera import SCAN_VIEW

VIEWPORT = Viewport(left=10.0, top=20.0, width=400.0, height=300.0)
DIAGONAL = 250.0


def same_rotation(a: Camera, b: Camera) -> bool:
    """Quaternions q and -q are the same rotation."""
    qa, qb = np.array(a.rotation), np.array(b.rotation)
    return bool(np.allclose(qa, qb, atol=1e-9) or np.allclose(qa, -qb, atol=1e-9))


def screen_position(camera: Camera, point: np.ndarray, viewport: Viewport) -> np.ndarray:
    """Pointer pixel where an orthographic ``camera`` shows the world ``point``."""
    right, up, _ = camera.basis()
    scale = DIAGONAL / (camera.zoom * viewport.shorter_side)
    u = (float(point @ right) - camera.pan[0]) / scale
    v = (float(point @ up) - camera.pan[1]) / scale
    cx, cy = viewport.centre
    return np.array([cx + u, cy - v])


def drag(ball: Trackball, camera: Camera, path: list[tuple[float, float]], mode=DragMode.ROTATE):
    ball.press(*path[0], camera, VIEWPORT, mode)
    for point in path[1:]:
        camera_now = ball.drag(*point)
    ball.release()
    return camera_now


def test_sphere_points_are_unit_and_face_the_viewer():
    for x, y in [(210, 170), (10, 20), (410, 320), (1000, -500)]:
        p = sphere_point(x, y, VIEWPORT)
        assert np.linalg.norm(p) == pytest.approx(1.0)
        assert p[2] > 0
    assert np.allclose(sphere_point(210, 170, VIEWPORT), [0, 0, 1])


@pytest.mark.parametrize("start", [Camera(), Camera.from_angles(30, 20, 10, zoom=2.0)])
def test_a_drag_and_its_reverse_return_the_camera(start):
    ball = Trackball(DIAGONAL)
    a, b = (150.0, 120.0), (330.0, 260.0)
    turned = drag(ball, start, [a, (200.0, 200.0), b])
    assert not same_rotation(turned, start)
    back = drag(ball, turned, [b, a])
    assert same_rotation(back, start)
    assert back.zoom == start.zoom and back.pan == start.pan


def test_dragging_back_to_the_press_point_restores_the_camera():
    ball = Trackball(DIAGONAL)
    camera = Camera.from_angles(45, -10)
    ball.press(100, 100, camera, VIEWPORT)
    ball.drag(300, 250)
    assert same_rotation(ball.drag(100, 100), camera)


def test_a_rightward_drag_turns_the_front_of_the_volume_right():
    """The point nearest the viewer follows the pointer: it moves to the right on screen."""
    camera = Camera(rotation=(1.0, 0.0, 0.0, 0.0))
    turned = drag(Trackball(DIAGONAL), camera, [(210, 170), (260, 170)])
    front = np.array([0.0, 0.0, 100.0])  # the identity camera looks along -z from +z
    before = screen_position(camera, front, VIEWPORT)
    after = screen_position(turned, front, VIEWPORT)
    assert after[0] > before[0] + 10
    assert after[1] == pytest.approx(before[1], abs=1e-6)


def test_an_upward_drag_turns_the_front_upwards():
    camera = Camera(rotation=(1.0, 0.0, 0.0, 0.0))  # the identity looks along -z from +z
    turned = drag(Trackball(DIAGONAL), camera, [(210, 170), (210, 120)])
    front = np.array([0.0, 0.0, 100.0])
    assert (
        screen_position(turned, front, VIEWPORT)[1]
        < screen_position(camera, front, VIEWPORT)[1] - 10
    )


def test_pan_moves_the_volume_with_the_pointer_and_keeps_the_distance():
    camera = Camera.from_angles(20, 35, zoom=1.7, projection=Projection.PERSPECTIVE)
    moved = drag(Trackball(DIAGONAL), camera, [(100, 100), (130, 80), (160, 140)], DragMode.PAN)
    assert moved.zoom == camera.zoom
    assert moved.rotation == camera.rotation
    assert moved.projection is camera.projection and moved.fov_deg == camera.fov_deg
    for point in (np.zeros(3), np.array([30.0, -20.0, 5.0])):
        shift = screen_position(moved, point, VIEWPORT) - screen_position(camera, point, VIEWPORT)
        assert shift == pytest.approx([60.0, 40.0])


def test_pan_and_its_reverse_return_the_camera():
    camera = Camera(pan=(3.0, -4.0), zoom=0.5)
    there = panned(camera, 25.0, -13.0, VIEWPORT, DIAGONAL)
    assert panned(there, -25.0, 13.0, VIEWPORT, DIAGONAL).pan == pytest.approx(camera.pan)


def test_wheel_zooms_by_a_fixed_factor_within_limits():
    camera = Camera(zoom=1.0)
    assert zoomed(camera, 1).zoom == pytest.approx(1.1)
    assert zoomed(zoomed(camera, 3), -3).zoom == pytest.approx(1.0)
    assert zoomed(camera, 10_000).zoom == ZOOM_RANGE[1]
    assert zoomed(camera, -10_000).zoom == ZOOM_RANGE[0]
    assert zoomed(camera, 2).rotation == camera.rotation


def test_drag_without_press_is_an_error():
    with pytest.raises(RuntimeError, match="without a press"):
        Trackball().drag(1, 2)


def test_reset_keeps_projection_only():
    camera = Camera.from_angles(10, 20, zoom=3, pan=(1, 2), projection="perspective", fov_deg=50)
    fresh = reset(camera)
    assert fresh.rotation == SCAN_VIEW and fresh.zoom == 1.0 and fresh.pan == (0.0, 0.0)
    assert fresh.projection is Projection.PERSPECTIVE and fresh.fov_deg == 50


@pytest.mark.parametrize("side", list(STANDARD_VIEWS))
def test_standard_views_look_along_their_axis(side):
    camera = standard_view(Camera(zoom=2.0, pan=(5.0, 5.0)), side)
    right, up, view = camera.basis()
    expected_view, expected_up = STANDARD_VIEWS[side]
    assert view == pytest.approx(expected_view, abs=1e-12)
    assert up == pytest.approx(expected_up, abs=1e-12)
    assert np.cross(right, up) == pytest.approx(-view, abs=1e-12)
    assert camera.zoom == 2.0 and camera.pan == (0.0, 0.0)


def test_standard_view_from_minus_z_is_the_default_scan_view():
    assert same_rotation(standard_view(Camera(), "-z"), Camera())


def test_unknown_standard_view_names_the_choices():
    with pytest.raises(ValueError, match=r"\+x"):
        standard_view(Camera(), "up")
