"""No silent compile: a frame waiting for its kernel is announced, and the status bar's mode
label names the technique of the frame on screen, not the one asked for."""

from __future__ import annotations

import pytest

pytest.importorskip("PySide6")

from gui_fakes import ControlledRender
from PySide6.QtWidgets import QMessageBox

from volvis.gui.main_window import MainWindow
from volvis.model import RenderMode
from volvis.render import MODES


@pytest.fixture
def window(qtbot, monkeypatch, preferences, doc):
    discard = QMessageBox.StandardButton.Discard
    monkeypatch.setattr(QMessageBox, "question", lambda *_args, **_kwargs: discard)
    main = MainWindow(preferences, doc)
    qtbot.addWidget(main)
    main.show()
    qtbot.waitExposed(main)
    yield main
    main.close()


def test_the_label_names_the_frame_on_screen_while_the_next_kernel_is_prepared(qtbot, window):
    render = ControlledRender(hold=True)
    prepared = []
    window.worker._render = render
    window.worker._ready = lambda _volume, settings: settings.mode is not RenderMode.MIP
    window.worker._prepare = lambda _volume, settings, cancel: prepared.append((settings, cancel))
    window.scheduler.render_full()
    render.release.set()
    qtbot.waitUntil(lambda: window.mode_label.text() == MODES[RenderMode.COMPOSITE].label)
    render.release.clear()
    render.started.clear()
    window.document.update(mode=RenderMode.MIP)
    assert render.started.wait(5)
    qtbot.waitUntil(window.preparing_label.isVisible)
    assert "Maximum intensity projection" in window.preparing_label.text()
    assert "uint8" in window.preparing_label.text()
    assert window.mode_label.text() == MODES[RenderMode.COMPOSITE].label
    render.release.set()
    qtbot.waitUntil(lambda: window.mode_label.text() == MODES[RenderMode.MIP].label)
    assert not window.preparing_label.isVisible()
    # the app prepares only the frame whose kernel is not ready, with a way to stop waiting
    assert prepared and all(settings.mode is RenderMode.MIP for settings, _cancel in prepared)
    assert prepared[-1][1]() is False


def test_the_app_compiles_a_missing_kernel_in_another_process(window):
    from volvis.render.warmup import compile_elsewhere

    assert window.worker._prepare is compile_elsewhere
