"""The render worker: frames off the UI thread, the latest request wins."""

from __future__ import annotations

import pytest

pytest.importorskip("PySide6")

from gui_fakes import ControlledRender

from volvis.gui.render_worker import RenderWorker
from volvis.model import RenderSettings
from volvis.model.settings import ImageSettings
from volvis.render import render

SMALL = ImageSettings(width=8, height=6)


def settings(zoom: float) -> RenderSettings:
    return RenderSettings(image=SMALL).model_copy(
        update={"camera": RenderSettings().camera.model_copy(update={"zoom": zoom})}
    )


@pytest.fixture
def worker_with(qtbot):
    made = []

    def make(render) -> RenderWorker:
        worker = RenderWorker(render)
        made.append(worker)
        return worker

    yield make
    for worker in made:
        worker.shutdown()


def test_a_frame_arrives_on_the_ui_thread(qtbot, worker_with, small_volume):
    worker = worker_with(ControlledRender())
    with qtbot.waitSignal(worker.frame_ready, timeout=5000) as blocker:
        request = worker.request(small_volume, settings(1.0))
    result, delivered = blocker.args
    assert delivered is request
    assert result.settings == settings(1.0) and result.interactive_factor == 1


def test_a_new_request_cancels_the_frame_in_flight(qtbot, worker_with, small_volume):
    render = ControlledRender(hold=True)
    worker = worker_with(render)
    shown = []
    worker.frame_ready.connect(lambda result, request: shown.append(result.settings))
    worker.request(small_volume, settings(1.0))
    assert render.started.wait(5)
    worker.request(small_volume, settings(2.0))
    qtbot.waitUntil(lambda: render.cancelled == [settings(1.0)], timeout=5000)
    render.release.set()
    qtbot.waitUntil(lambda: shown == [settings(2.0)], timeout=5000)
    assert [s for s, _ in render.calls] == [settings(1.0), settings(2.0)]


def test_only_the_latest_pending_request_is_rendered(qtbot, worker_with, small_volume):
    render = ControlledRender(hold=True)
    worker = worker_with(render)
    shown = []
    worker.frame_ready.connect(lambda result, request: shown.append(result.settings))
    worker.request(small_volume, settings(1.0), interactive=True)
    assert render.started.wait(5)
    for zoom in (2.0, 3.0, 4.0):
        worker.request(small_volume, settings(zoom), interactive=True)
    render.release.set()
    qtbot.waitUntil(lambda: len(shown) == 2, timeout=5000)
    assert shown == [settings(1.0), settings(4.0)]
    assert render.cancelled == []


def test_an_interactive_frame_in_flight_is_cancelled_by_a_full_request(
    qtbot, worker_with, small_volume
):
    render = ControlledRender(hold=True)
    worker = worker_with(render)
    worker.request(small_volume, settings(1.0), interactive=True)
    assert render.started.wait(5)
    worker.request(small_volume, settings(1.0), interactive=False)
    qtbot.waitUntil(lambda: len(render.cancelled) == 1, timeout=5000)
    render.release.set()
    qtbot.waitUntil(lambda: worker.idle, timeout=5000)


def test_a_failing_render_reports_its_message(qtbot, worker_with, small_volume):
    def broken(*_args, **_kwargs):
        raise ValueError("bad settings")

    worker = worker_with(broken)
    with qtbot.waitSignal(worker.frame_failed, timeout=5000) as blocker:
        worker.request(small_volume, settings(1.0))
    assert "bad settings" in blocker.args[1]


def test_the_real_renderer_renders_a_small_frame(qtbot, worker_with, small_volume):
    worker = worker_with(render)
    with qtbot.waitSignal(worker.frame_ready, timeout=60000) as blocker:
        worker.request(small_volume, RenderSettings.for_volume(small_volume, image=SMALL))
    result, _ = blocker.args
    assert result.rgba8().shape == (6, 8, 4)
    assert result.rgba8()[..., :3].max() > 0


@pytest.mark.parametrize("ready", [False, True])
def test_a_frame_whose_kernel_is_not_loaded_is_announced_first(
    qtbot, worker_with, small_volume, ready
):
    worker = RenderWorker(ControlledRender(), ready_function=lambda _volume, _settings: ready)
    announced = []
    worker.preparing.connect(announced.append)
    try:
        with qtbot.waitSignal(worker.frame_ready, timeout=5000):
            request = worker.request(small_volume, settings(1.0))
    finally:
        worker.shutdown()
    assert announced == ([] if ready else [request])
