"""The render view's gestures edit the camera; drags give interactive frames, then a full one."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("PySide6")

from gui_fakes import ControlledRender
from PySide6.QtCore import QPoint, Qt

from volvis.gui.frames import FrameScheduler
from volvis.gui.render_view import RenderView
from volvis.gui.render_worker import RenderWorker
from volvis.model import Camera
from volvis.model.settings import Sampling
from volvis.render.budget import FrameBudget


@pytest.fixture
def view(qtbot, doc):
    widget = RenderView(doc)
    widget.resize(240, 200)
    qtbot.addWidget(widget)
    widget.show()
    qtbot.waitExposed(widget)
    return widget


def drag(qtbot, widget, points, button=Qt.MouseButton.LeftButton):
    qtbot.mousePress(widget, button, pos=QPoint(*points[0]))
    for point in points[1:]:
        qtbot.mouseMove(widget, QPoint(*point))
    qtbot.mouseRelease(widget, button, pos=QPoint(*points[-1]))


def test_a_left_drag_rotates_the_camera_in_one_undo_step(qtbot, view, doc):
    start = doc.settings.camera
    drag(qtbot, view, [(120, 100), (140, 100), (170, 110), (190, 120)])
    turned = doc.settings.camera
    assert turned.rotation != start.rotation
    assert turned.zoom == start.zoom and turned.pan == start.pan
    assert doc.undo()
    assert doc.settings.camera == start
    assert not doc.can_undo


def test_a_right_drag_pans_and_keeps_the_rotation_and_zoom(qtbot, view, doc):
    start = doc.settings.camera
    drag(qtbot, view, [(100, 100), (130, 90)], Qt.MouseButton.RightButton)
    moved = doc.settings.camera
    assert moved.rotation == start.rotation and moved.zoom == start.zoom
    assert moved.pan[0] < 0 and moved.pan[1] < 0  # content follows the pointer right and up


def test_a_middle_drag_pans_too(qtbot, view, doc):
    drag(qtbot, view, [(100, 100), (100, 130)], Qt.MouseButton.MiddleButton)
    assert doc.settings.camera.pan[1] > 0  # content moves down with the pointer


def test_the_wheel_zooms(qtbot, view, doc):
    from PySide6.QtCore import QPointF
    from PySide6.QtGui import QWheelEvent
    from PySide6.QtWidgets import QApplication

    event = QWheelEvent(
        QPointF(100, 100),
        QPointF(view.mapToGlobal(QPoint(100, 100))),
        QPoint(0, 0),
        QPoint(0, 240),
        Qt.MouseButton.NoButton,
        Qt.KeyboardModifier.NoModifier,
        Qt.ScrollPhase.NoScrollPhase,
        False,
    )
    QApplication.sendEvent(view, event)
    assert doc.settings.camera.zoom == pytest.approx(1.21)


def test_a_double_click_resets_the_camera(qtbot, view, doc):
    doc.update(camera=Camera.from_angles(40, 20, zoom=3.0, pan=(2.0, 1.0)))
    qtbot.mouseDClick(view, Qt.MouseButton.LeftButton, pos=QPoint(100, 100))
    assert doc.settings.camera == Camera()


def test_the_view_paints_the_frame_scaled_to_fit(qtbot, view, doc):
    frame = np.zeros((40, 48, 4), np.uint8)
    frame[..., 0] = 255
    frame[..., 3] = 255
    view.show_frame(frame)
    rect = view.image_rect()
    assert rect.width() == pytest.approx(240) and rect.height() == pytest.approx(200)
    grabbed = view.grab().toImage()
    centre = grabbed.pixelColor(120, 100)
    assert (centre.red(), centre.green(), centre.blue()) == (255, 0, 0)


@pytest.fixture
def rendering(qtbot, view, doc):
    render = ControlledRender()
    worker = RenderWorker(render)
    scheduler = FrameScheduler(doc, worker, idle_delay_ms=400, budget=FrameBudget(target_ms=0))
    frames = []
    worker.frame_ready.connect(lambda result, request: frames.append(request.interactive))
    yield render, scheduler, frames
    worker.shutdown()


def test_a_drag_gives_interactive_frames_then_one_full_frame_when_idle(qtbot, view, doc, rendering):
    render, scheduler, frames = rendering
    drag(qtbot, view, [(100, 100), (120, 100), (140, 105)])
    qtbot.waitUntil(lambda: len(frames) >= 1, timeout=5000)
    assert all(frames), "frames during the drag are interactive"
    assert scheduler.waiting_for_idle
    qtbot.waitUntil(lambda: frames[-1] is False, timeout=5000)
    assert frames.count(False) == 1
    interactive_calls = [s for s, interactive in render.calls if interactive]
    assert interactive_calls and all(s.sampling.interactive_factor == 3 for s in interactive_calls)
    assert render.calls[-1] == (doc.settings, False)


def test_a_menu_like_edit_renders_a_full_frame_at_once(qtbot, doc, rendering):
    _, scheduler, frames = rendering
    doc.update(mode="mip")
    qtbot.waitUntil(lambda: frames == [False], timeout=5000)
    assert not scheduler.waiting_for_idle


def test_interactive_factor_one_renders_full_frames_while_dragging(qtbot, view, doc, rendering):
    _, _, frames = rendering
    doc.update(sampling=Sampling(interactive_factor=1))
    frames.clear()
    drag(qtbot, view, [(100, 100), (130, 100)])
    qtbot.waitUntil(lambda: len(frames) >= 1, timeout=5000)
    assert not any(frames)
