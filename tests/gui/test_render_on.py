"""Renderer ▸ Render on: full frames on a Dask scheduler's workers, the status bar saying so;
an unreachable scheduler is a dialog and the app renders here; the choice is kept."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("PySide6")
pytest.importorskip("distributed")

from tests.gui.test_main_window import LOAD_MS, wait_for_full_frame

from volvis.gui.main_window import MainWindow
from volvis.render import render


@pytest.fixture(scope="module")
def scheduler():
    from distributed import LocalCluster

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                           dashboard_address=":0")  # fmt: skip
    yield cluster.scheduler_address
    cluster.close()


def _enter(window, address: str) -> None:
    field = window.renderer_panel.scheduler_field
    field.setText(address)
    field.editingFinished.emit()


def test_full_frames_come_from_the_cluster(qtbot, window, scheduler, preferences):
    window.open_demo()
    wait_for_full_frame(qtbot, window)
    local = window.last_frame
    assert local.cluster is None and window.where_label.isHidden()
    _enter(window, scheduler)
    qtbot.waitUntil(lambda: window.last_frame.cluster is not None, timeout=LOAD_MS)
    frame = window.last_frame
    assert frame.cluster.workers == 2
    assert "2 Dask workers · cluster" in window.where_label.text()
    assert not window.where_label.isHidden()
    expected = render(window.document.volume, frame.settings).image
    assert np.abs(frame.image - expected).max() <= 1.0 / 255.0
    assert preferences.value("scheduler_address") == scheduler
    _enter(window, "")
    qtbot.waitUntil(lambda: window.last_frame.cluster is None, timeout=LOAD_MS)
    assert window.where_label.isHidden()
    assert preferences.value("scheduler_address") == ""


def test_an_unreachable_scheduler_is_a_dialog_and_frames_stay_here(
    qtbot, window, answers, preferences
):
    window.open_demo()
    wait_for_full_frame(qtbot, window)
    _enter(window, "tcp://127.0.0.1:9")
    qtbot.waitUntil(lambda: bool(answers.warnings), timeout=15_000)
    title, text = answers.warnings[0]
    assert title == "Render on"
    assert "Cannot reach the Dask scheduler at tcp://127.0.0.1:9" in text
    assert "Frames stay on this machine" in text
    assert window.renderer_panel.scheduler_field.text() == ""
    assert preferences.value("scheduler_address") == ""
    window.document.update(shading={"enabled": True})
    wait_for_full_frame(qtbot, window)
    assert window.last_frame.cluster is None


def test_the_address_is_kept_and_connected_at_start(qtbot, preferences, answers, scheduler):
    preferences.setValue("scheduler_address", scheduler)
    main = MainWindow(preferences)
    qtbot.addWidget(main)
    try:
        assert main.renderer_panel.scheduler_field.text() == scheduler
        qtbot.waitUntil(lambda: main.cluster.client is not None, timeout=LOAD_MS)
        assert main.cluster.address == scheduler
    finally:
        main.close()


def test_a_movie_export_renders_on_the_cluster(
    qtbot, window, scheduler, small_volume, tmp_path, monkeypatch
):
    from tests.gui.test_movie import export_turntable, show_mip

    from volvis.render import distributed

    on_cluster = []
    frames_of = distributed.frames

    def recorded(*args, **options):
        on_cluster.append(args[0])
        return frames_of(*args, **options)

    monkeypatch.setattr(distributed, "frames", recorded)
    settings = show_mip(window, small_volume)
    _enter(window, scheduler)
    qtbot.waitUntil(lambda: window.cluster.client is not None, timeout=LOAD_MS)
    export_turntable(qtbot, window, settings, tmp_path)
    assert on_cluster == [window.cluster.client]
