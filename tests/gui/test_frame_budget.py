"""Frames in the app: the budget's drag frames, the refinement passes after the pause, what the
status bar says, and the render size following the window."""

from __future__ import annotations

import math

import pytest

pytest.importorskip("PySide6")

from gui_fakes import ControlledRender
from PySide6.QtCore import QPoint, Qt
from PySide6.QtWidgets import QApplication, QMessageBox

from volvis.gui.frames import FrameScheduler
from volvis.gui.main_window import MainWindow
from volvis.gui.render_view import RESIZE_SETTLE_MS
from volvis.gui.render_worker import RenderWorker
from volvis.model.camera import Camera
from volvis.render.budget import MAX_FACTOR, FrameBudget, FramePass, cast_rays, frame_settings


def slow(settings, k: int) -> float:
    """A frame cost that only k = 8 keeps under 33 ms at 48×40 pixels: 1 ms a ray."""
    return cast_rays(settings.image.width, settings.image.height, k) * 1e-3


@pytest.fixture
def worker(qtbot):
    made = []

    def make(render, ready_function=lambda _volume, _settings: True) -> RenderWorker:
        made.append(RenderWorker(render, ready_function=ready_function))
        return made[-1]

    yield make
    for each in made:
        each.shutdown()


def passes(settings, factors) -> list[FramePass]:
    return [FramePass(frame_settings(settings, k, 1.0), k > 1, f"k{k}") for k in factors]


def test_the_worker_delivers_each_pass_in_order(qtbot, worker, doc):
    render = ControlledRender()
    shown = []
    render_worker = worker(render)
    render_worker.frame_ready.connect(lambda _result, request: shown.append(request.label))
    render_worker.request_passes(doc.volume, passes(doc.settings, [4, 2, 1]))
    qtbot.waitUntil(lambda: shown == ["k4", "k2", "k1"], timeout=5000)
    assert [interactive for _, interactive in render.calls] == [True, True, False]


def test_a_new_request_drops_the_pending_passes_and_cancels_the_one_in_flight(qtbot, worker, doc):
    render = ControlledRender(hold=True)
    shown = []
    render_worker = worker(render)
    render_worker.frame_ready.connect(lambda _result, request: shown.append(request.label))
    render_worker.request_passes(doc.volume, passes(doc.settings, [2, 1]))
    assert render.started.wait(5)
    render_worker.request(doc.volume, doc.settings)
    qtbot.waitUntil(lambda: len(render.cancelled) == 1, timeout=5000)
    render.release.set()
    qtbot.waitUntil(lambda: render_worker.idle, timeout=5000)
    qtbot.waitUntil(lambda: shown == ["full"], timeout=5000)
    assert [s for s, _ in render.calls] == [passes(doc.settings, [2])[0].settings, doc.settings]


@pytest.fixture
def frames(qtbot, worker, doc):
    """A scheduler with the budget over the slow fake renderer, and the frames it shows."""
    render_worker = worker(ControlledRender(cost_s=slow))
    scheduler = FrameScheduler(doc, render_worker, idle_delay_ms=300, budget=FrameBudget(33))
    shown = []
    render_worker.frame_ready.connect(lambda result, request: shown.append((result, request)))
    return scheduler, shown


def settled(qtbot, shown, count: int) -> None:
    qtbot.waitUntil(lambda: len(shown) >= count and shown[-1][1].label == "full", timeout=5000)


def test_a_pause_shows_coarse_to_full_passes(qtbot, doc, frames):
    scheduler, shown = frames
    scheduler.render_full()
    settled(qtbot, shown, 2)
    assert [r.interactive_factor for r, _ in shown] == [3, 1], "before any timing: the set k"
    shown.clear()
    doc.update(camera=Camera.from_angles(30, 10))
    settled(qtbot, shown, 1)
    assert [r.interactive_factor for r, _ in shown] == [8, 4, 1], "k = 2 costs a quarter"
    assert [q.label for _, q in shown] == ["refining 1/3", "refining 2/3", "full"]
    assert shown[-1][0].settings == doc.settings


def test_drag_frames_follow_the_budget_then_refine_after_the_pause(qtbot, doc, frames):
    scheduler, shown = frames
    scheduler.render_full()
    settled(qtbot, shown, 2)
    shown.clear()
    for degrees in range(5, 30, 5):
        count = len(shown)
        doc.update(camera=Camera.from_angles(degrees, 10), coalesce="camera.drag")
        qtbot.waitUntil(lambda: len(shown) > count, timeout=5000)  # noqa: B023
    drag = [request for _, request in shown]
    assert all(q.interactive and q.settings.sampling.interactive_factor == MAX_FACTOR for q in drag)
    assert scheduler.waiting_for_idle
    settled(qtbot, shown, len(drag) + 1)
    refined = [result.interactive_factor for result, _ in shown[len(drag) :]]
    assert refined == [4, 1], "no pass as coarse as the drag frame on screen"
    assert shown[-1][0].settings == doc.settings


def test_a_frame_that_waited_for_a_compile_teaches_the_budget_nothing(qtbot, worker, doc):
    compiling = iter([False])
    render_worker = worker(
        ControlledRender(cost_s=lambda _settings, _k: 60.0),
        ready_function=lambda _volume, _settings: next(compiling, True),
    )
    budget = FrameBudget(33)
    scheduler = FrameScheduler(doc, render_worker, budget=budget)
    shown = []
    render_worker.frame_ready.connect(lambda _result, request: shown.append(request))
    scheduler.render_full()
    qtbot.waitUntil(lambda: len(shown) == 2, timeout=5000)
    assert budget.predict_ms(doc.settings, 1) == pytest.approx(60_000, rel=0.01)
    doc.open(doc.volume, doc.reference, doc.settings)
    assert math.isnan(budget.predict_ms(doc.settings, 1)), "another volume: nothing known"


# -- the main window ------------------------------------------------------------------------


@pytest.fixture
def window(qtbot, monkeypatch, preferences, doc):
    discard = QMessageBox.StandardButton.Discard
    monkeypatch.setattr(QMessageBox, "question", lambda *_args, **_kwargs: discard)
    main = MainWindow(preferences, doc)
    main.worker.core.render_function = ControlledRender(cost_s=slow)
    main.worker.core._ready = lambda _volume, _settings: True
    qtbot.addWidget(main)
    main.resize(900, 600)
    main.show()
    qtbot.waitExposed(main)
    qtbot.waitUntil(lambda: doc.settings.image.width == main.view.size_px()[0], timeout=5000)
    yield main
    main.close()


def test_the_status_bar_says_what_each_frame_shows(qtbot, window, doc):
    texts = []
    window.worker.frame_ready.connect(lambda *_args: texts.append(window.resolution_label.text()))
    qtbot.waitUntil(lambda: window.worker.idle, timeout=5000)
    QApplication.processEvents()
    texts.clear()
    qtbot.mousePress(window.view, Qt.MouseButton.LeftButton, pos=QPoint(200, 200))
    qtbot.mouseMove(window.view, QPoint(240, 210))
    qtbot.waitUntil(lambda: bool(texts), timeout=5000)
    qtbot.mouseRelease(window.view, Qt.MouseButton.LeftButton, pos=QPoint(240, 210))
    qtbot.waitUntil(lambda: texts[-1].startswith("full"), timeout=5000)
    width, height = doc.settings.image.width, doc.settings.image.height
    assert texts[0].startswith(f"1/{MAX_FACTOR} res")
    assert texts[-1] == f"full · {width}×{height}"
    assert any(text.startswith("refining 1/") for text in texts)


def test_the_render_size_follows_the_window_without_an_undo_step(qtbot, window, doc):
    doc.update(mode="mip")
    sizes = []
    doc.image_changed.connect(lambda image: sizes.append((image.width, image.height)))
    for width in (1000, 1050, 1100):
        window.resize(width, 640)
        QApplication.processEvents()
    qtbot.waitUntil(lambda: len(sizes) == 1, timeout=5000)
    qtbot.wait(2 * RESIZE_SETTLE_MS)
    assert sizes == [window.view.size_px()], "one change once the size settles"
    assert doc.undo_sections == ("mode",)
    doc.undo()
    assert (doc.settings.image.width, doc.settings.image.height) == sizes[0]
    assert not doc.modified
    assert doc.scene.settings.image == doc.settings.image, "the scene records the size used"


def test_the_render_size_counts_device_pixels(qtbot, window, doc, monkeypatch):
    monkeypatch.setattr(window.view, "devicePixelRatioF", lambda: 2.0)
    window.fit_image_to_view()
    image = doc.settings.image
    assert (image.width, image.height) == (2 * window.view.width(), 2 * window.view.height())


def test_the_frame_time_is_a_preference(qtbot, window, preferences):
    window.renderer_panel.budget_field.setValue(50)
    assert window.scheduler.budget.target_ms == 50
    window.renderer_panel.budget_field.setValue(0)
    assert not window.scheduler.budget.enabled
    assert window.renderer_panel.budget_field.text() == "off"
    again = MainWindow(preferences)
    qtbot.addWidget(again)
    assert again.scheduler.budget.target_ms == 0
    assert again.renderer_panel.budget_field.value() == 0
