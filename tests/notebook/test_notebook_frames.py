"""The notebook's worker and scheduler: the latest request wins, k×k frames while dragging, the
full frame after the idle pause (the desktop app's policy, without Qt)."""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Iterator

import numpy as np
import pytest

from volvis.document import Document
from volvis.model import Camera, RenderSettings, Volume
from volvis.model.scene import VolumeReference
from volvis.notebook.frames import FrameScheduler, IdleTimer
from volvis.render import RenderCancelled, RenderResult
from volvis.render.budget import FrameBudget, FramePass
from volvis.render.frame_queue import FrameWorker

SMALL = RenderSettings(image={"width": 16, "height": 16})


class FakeRenderer:
    """Takes ``seconds`` a frame, polling ``cancel``; records what it was asked for."""

    def __init__(self, seconds: float = 0.0) -> None:
        self.seconds = seconds
        self.calls: list[tuple[RenderSettings, bool]] = []
        self.started = threading.Event()

    def __call__(self, volume, settings, *, cancel=None, interactive=False, progress=None):
        self.calls.append((settings, interactive))
        self.started.set()
        deadline = time.monotonic() + self.seconds
        while time.monotonic() < deadline:
            if cancel is not None and cancel():
                raise RenderCancelled("render cancelled")
            time.sleep(0.001)
        k = settings.sampling.interactive_factor if interactive else 1
        height, width = settings.image.height, settings.image.width
        image = np.zeros((height, width, 3), np.float32)
        return RenderResult(image, settings, self.seconds, width * height, k)


def volume() -> Volume:
    return Volume(np.zeros((4, 4, 4), np.uint8))


class Delivered:
    """The frames a worker delivered, ``(settings, interactive, label)``."""

    def __init__(self, worker: FrameWorker) -> None:
        self.frames: list[tuple[RenderSettings, bool, str]] = []
        worker.frame_ready.connect(self._add)

    def _add(self, result, request) -> None:
        self.frames.append((result.settings, request.interactive, request.label))


@pytest.fixture
def worker_and_renderer():
    renderer = FakeRenderer(0.05)
    worker = FrameWorker(renderer, ready_function=lambda _volume, _settings: True)
    yield worker, renderer
    worker.shutdown()


def zoomed(settings: RenderSettings, zoom: float) -> RenderSettings:
    return settings.model_copy(update={"camera": Camera(zoom=zoom)})


def test_a_new_request_cancels_the_full_frame_in_flight(worker_and_renderer):
    worker, renderer = worker_and_renderer
    delivered = Delivered(worker)
    data = volume()
    worker.request_passes(data, [FramePass(SMALL, False, "full")])
    assert renderer.started.wait(2.0)
    newest = zoomed(SMALL, 2.0)
    worker.request_passes(data, [FramePass(newest, False, "full")])
    assert worker.wait_idle(5.0)
    assert [frame[0] for frame in delivered.frames] == [newest]


def test_superseded_pending_passes_are_dropped(worker_and_renderer):
    worker, renderer = worker_and_renderer
    delivered = Delivered(worker)
    data = volume()
    stale = [FramePass(zoomed(SMALL, z), True, "1/3 res") for z in (1.5, 2.0, 2.5)]
    worker.request_passes(data, [FramePass(SMALL, True, "1/3 res"), *stale])
    assert renderer.started.wait(2.0)
    newest = zoomed(SMALL, 3.0)
    worker.request_passes(data, [FramePass(newest, True, "1/3 res")])
    assert worker.wait_idle(5.0)
    # The interactive frame in flight is left to finish (a drag stays fluid); the rest is dropped.
    assert [frame[0] for frame in delivered.frames] == [SMALL, newest]


def test_a_failing_frame_is_reported(worker_and_renderer):
    def broken(*_args, **_kwargs):
        raise ValueError("no such thing")

    worker = FrameWorker(broken, ready_function=lambda _volume, _settings: True)
    failures = []
    worker.frame_failed.connect(lambda _request, message: failures.append(message))
    worker.request_passes(volume(), [FramePass(SMALL, False, "full")])
    assert worker.wait_idle(5.0)
    worker.shutdown()
    assert failures == ["ValueError: no such thing"]


def test_the_idle_timer_fires_once_after_the_last_start():
    fired = []
    timer = IdleTimer(0.05, lambda: fired.append(time.monotonic()))
    for _ in range(5):
        timer.start()
        time.sleep(0.01)
    assert timer.active
    time.sleep(0.2)
    assert len(fired) == 1 and not timer.active
    timer.start()
    timer.stop()
    time.sleep(0.1)
    assert len(fired) == 1


@contextlib.contextmanager
def scheduling(document: Document, worker: FrameWorker, **options) -> Iterator[FrameScheduler]:
    """A scheduler of ``document``'s frames on ``worker``, both stopped afterwards."""
    scheduler = FrameScheduler(document, worker, **options)
    try:
        yield scheduler
    finally:
        scheduler.close()
        worker.shutdown()


def open_document(settings: RenderSettings = SMALL) -> Document:
    data = volume()
    document = Document()
    document.open(data, VolumeReference(phantom="zeros", sha256=data.sha256), settings)
    return document


def test_drag_edits_render_interactive_frames_then_the_full_frame_after_the_pause():
    renderer = FakeRenderer(0.0)
    worker = FrameWorker(renderer, ready_function=lambda _volume, _settings: True)
    delivered = Delivered(worker)
    document = open_document()
    with scheduling(document, worker, idle_delay_s=0.15, budget=FrameBudget(0)) as scheduler:
        for zoom in (1.1, 1.2, 1.3):
            document.update(camera=Camera(zoom=zoom), coalesce="camera.drag")
            assert worker.wait_idle(2.0)
        assert scheduler.waiting_for_idle
        interactive = [frame for frame in delivered.frames if frame[1]]
        assert [f[0].camera.zoom for f in interactive] == [1.1, 1.2, 1.3]
        assert all(f[0].sampling.interactive_factor == 3 for f in interactive)
        time.sleep(0.3)
        assert worker.wait_idle(2.0)
        last_settings, last_interactive, label = delivered.frames[-1]
        assert not last_interactive and label == "full"
        assert last_settings == document.settings
        assert not scheduler.waiting_for_idle


def test_a_discrete_edit_renders_the_refinement_passes_at_once_ending_full():
    renderer = FakeRenderer(0.0)
    worker = FrameWorker(renderer, ready_function=lambda _volume, _settings: True)
    delivered = Delivered(worker)
    document = open_document()
    with scheduling(document, worker, idle_delay_s=10.0) as scheduler:
        document.update(mode="mip")
        assert worker.wait_idle(2.0)
        assert delivered.frames[-1][1:] == (False, "full")
        assert delivered.frames[-1][0] == document.settings
        assert not scheduler.waiting_for_idle


def test_the_budget_plans_coarser_frames_for_slow_drags_and_learns_only_without_compiles():
    renderer = FakeRenderer(0.02)
    compiled = {"ready": False}
    worker = FrameWorker(renderer, ready_function=lambda _volume, _settings: compiled["ready"])
    document = open_document(RenderSettings(image={"width": 64, "height": 64}))
    budget = FrameBudget(5)  # a 20 ms frame misses the 5 ms target
    with scheduling(document, worker, idle_delay_s=10.0, budget=budget) as scheduler:
        scheduler.render_full()
        assert worker.wait_idle(2.0)
        assert np.isnan(budget.predict_ms(document.settings, 1))  # a compile teaches nothing
        compiled["ready"] = True
        scheduler.render_full()
        assert worker.wait_idle(2.0)
        assert budget.predict_ms(document.settings, 1) > 5
        document.update(camera=Camera(zoom=1.5), coalesce="camera.drag")
        assert worker.wait_idle(2.0)
        settings, interactive = renderer.calls[-1]
        assert interactive and settings.sampling.interactive_factor > 3
