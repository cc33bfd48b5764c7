"""No silent compile: a frame waiting for its kernel is announced, and the status bar's mode
label names the technique of the frame on screen, not the one asked for."""

from __future__ import annotations

import pytest

pytest.importorskip("PySide6")

from gui_fakes import ControlledRender

from volvis.model import RenderMode
from volvis.render import MODES


@pytest.fixture
def window(shown_window):
    """The shown main window (``conftest.shown_window``)."""
    return shown_window


def test_the_label_names_the_frame_on_screen_while_the_next_kernel_is_prepared(qtbot, window):
    render = ControlledRender(hold=True)
    prepared = []
    window.worker.core.render_function = render
    window.worker.core._ready = lambda _volume, settings: settings.mode is not RenderMode.MIP
    window.worker.core._prepare = lambda _volume, settings, cancel, _compile: prepared.append(
        (settings, cancel)
    )
    window.scheduler.render_full()
    render.release.set()
    qtbot.waitUntil(lambda: window.mode_label.text() == MODES[RenderMode.COMPOSITE].label)
    render.release.clear()
    render.started.clear()
    window.document.update(mode=RenderMode.MIP)
    assert render.started.wait(5)
    qtbot.waitUntil(window.preparing_label.isVisible)
    assert "Maximum intensity projection" in window.preparing_label.text()
    assert window.mode_label.text() == MODES[RenderMode.COMPOSITE].label
    render.release.set()
    qtbot.waitUntil(lambda: window.mode_label.text() == MODES[RenderMode.MIP].label)
    assert not window.preparing_label.isVisible()
    # the app prepares only the frame whose kernel is not ready, with a way to stop waiting
    assert prepared and all(settings.mode is RenderMode.MIP for settings, _cancel in prepared)
    assert prepared[-1][1]() is False


def test_the_app_compiles_a_missing_kernel_in_another_process(window):
    from volvis.render.warmup import compile_elsewhere

    assert window.worker.core._prepare is compile_elsewhere


def _compiling(window, render):
    """Make the worker's next frame of a MIP wait for a compile that asks for the preview."""
    window.worker.core.render_function = render
    window.worker.core._ready = lambda _volume, settings: settings.mode is not RenderMode.MIP

    def prepare(_volume, _settings, _cancel, on_compile):
        on_compile()

    window.worker.core._prepare = prepare


def test_a_new_volume_shows_a_labelled_preview_while_its_kernel_compiles(qtbot, window, doc):
    render = ControlledRender(hold=True)
    _compiling(window, render)
    shown = []
    window.view.show_frame = lambda rgba, interactive=False: shown.append(rgba)
    mip = doc.settings.model_copy(update={"mode": RenderMode.MIP})
    doc.open(doc.volume.__class__(doc.volume.data.copy(), name="another"), doc.reference, mip)
    qtbot.waitUntil(lambda: bool(shown))
    assert shown[0].shape == (mip.image.height, mip.image.width, 4)
    assert window.mode_label.text().startswith("Preview in NumPy at 1/")
    assert MODES[RenderMode.MIP].label in window.mode_label.text()
    render.release.set()
    qtbot.waitUntil(lambda: window.mode_label.text() == MODES[RenderMode.MIP].label)


def test_a_frame_on_screen_stays_while_the_next_technique_compiles(qtbot, window):
    render = ControlledRender()
    window.worker.core.render_function = render
    window.scheduler.render_full()
    qtbot.waitUntil(lambda: window.mode_label.text() == MODES[RenderMode.COMPOSITE].label)
    _compiling(window, ControlledRender(hold=True))
    previews = []
    window.worker.preview_ready.connect(lambda rgba, request: previews.append(request))
    window.document.update(mode=RenderMode.MIP)
    qtbot.waitUntil(lambda: bool(previews))
    assert window.mode_label.text() == MODES[RenderMode.COMPOSITE].label


def test_a_new_request_while_a_compile_waits_still_gets_its_frame(qtbot, window):
    import threading

    compiled = threading.Event()
    waits = []
    window.worker.core.render_function = ControlledRender()
    window.worker.core._ready = lambda _volume, _settings: compiled.is_set()

    def prepare(_volume, settings, cancel, on_compile):
        waits.append(settings)
        on_compile()
        while not compiled.is_set():
            if cancel():
                return False
            threading.Event().wait(0.005)
        return True

    window.worker.core._prepare = prepare
    frames = []
    window.worker.frame_ready.connect(lambda result, request: frames.append(request))
    window.scheduler.render_full()
    qtbot.waitUntil(lambda: bool(waits))
    window.document.resize_image(40, 30)  # the view's size changes while the compile waits
    qtbot.waitUntil(lambda: len(waits) >= 2)  # the waiting frame gave way, even interactive
    compiled.set()
    qtbot.waitUntil(lambda: bool(frames))
    assert frames[-1].settings.image.width == 40
    assert window.mode_label.text() == MODES[RenderMode.COMPOSITE].label
