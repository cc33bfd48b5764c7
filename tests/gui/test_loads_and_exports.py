"""Opening and exporting run side by side; a file that cannot open is one message in a box."""

from __future__ import annotations

import logging

import numpy as np
import pytest

pytest.importorskip("PySide6")

from tests.gui.gui_fakes import Answers, ControlledRender, HeldJob, same_but_size

from volvis.gui import loading
from volvis.gui.main_window import MainWindow
from volvis.io.png import write_png
from volvis.io.scenes import save_scene
from volvis.model import RenderSettings
from volvis.model.scene import Scene, VolumeReference

LOAD_MS = 60_000


@pytest.fixture
def answers(monkeypatch) -> Answers:
    return Answers().install(monkeypatch)


@pytest.fixture
def window(qtbot, preferences, doc, answers):
    """A window showing ``doc``; left without a running job."""
    main = MainWindow(preferences, doc)
    qtbot.addWidget(main)
    main.show()
    qtbot.waitExposed(main)
    yield main
    for runner in (main.loads, main.exports):
        runner.cancel()
        runner.wait()
    main.close()


@pytest.fixture
def held_load(monkeypatch) -> HeldJob:
    """Opening a volume file waits until the test releases it."""
    held = HeldJob(loading.load_volume)
    monkeypatch.setattr(loading, "load_volume", held)
    return held


@pytest.fixture
def held_export(monkeypatch) -> ControlledRender:
    """Rendering an exported image waits until the test releases it."""
    held = ControlledRender(hold=True)
    monkeypatch.setattr("volvis.gui.export.render", held)
    return held


def start_both(qtbot, window, held_load, held_export, volume_file, target) -> None:
    """Start opening ``volume_file``, then exporting ``target``; both wait for the test."""
    window.open_path(volume_file)
    qtbot.waitUntil(held_load.started.is_set, timeout=LOAD_MS)
    window.export_image(str(target), 32, 24)
    qtbot.waitUntil(held_export.started.is_set, timeout=LOAD_MS)


def test_an_export_started_while_a_file_loads_leaves_the_load_running(
    qtbot, window, answers, held_load, held_export, volume_file, tmp_path
):
    before, target = window.document.volume, tmp_path / "while.png"
    start_both(qtbot, window, held_load, held_export, volume_file, target)
    assert window.load_progress.isVisible() and window.export_progress.isVisible()
    assert not held_load.tasks[0].cancelled
    held_export.release.set()
    qtbot.waitUntil(lambda: not window.exports.busy, timeout=LOAD_MS)
    assert target.exists() and window.loads.busy
    held_load.release.set()
    qtbot.waitUntil(lambda: window.document.volume is not before, timeout=LOAD_MS)
    assert answers.errors == []


def test_each_job_has_its_own_cancel(qtbot, window, held_load, held_export, volume_file, tmp_path):
    before, target = window.document.volume, tmp_path / "cancelled.png"
    start_both(qtbot, window, held_load, held_export, volume_file, target)
    window.export_progress.cancel_button.click()
    window.exports.wait()
    assert held_export.cancelled and not target.exists()
    assert window.load_progress.isVisible() and not held_load.tasks[0].cancelled
    window.load_progress.cancel_button.click()
    window.loads.wait()
    assert held_load.tasks[0].cancelled and window.document.volume is before


def test_a_second_export_is_refused_while_one_runs(qtbot, window, held_export, tmp_path):
    first, second = tmp_path / "first.png", tmp_path / "second.png"
    window.export_image(str(first), 32, 24)
    qtbot.waitUntil(held_export.started.is_set, timeout=LOAD_MS)
    window.export_image(str(second), 32, 24)
    assert "export is running" in window.statusBar().currentMessage()
    held_export.release.set()
    qtbot.waitUntil(lambda: not window.exports.busy, timeout=LOAD_MS)
    assert len(held_export.calls) == 1 and first.exists() and not second.exists()


def test_a_second_load_replaces_the_first(qtbot, window, answers, held_load, volume_file, tmp_path):
    np.save(tmp_path / "other.npy", np.arange(512, dtype=np.uint16).reshape(8, 8, 8))
    window.open_path(volume_file)
    qtbot.waitUntil(held_load.started.is_set, timeout=LOAD_MS)
    window.open_path(str(tmp_path / "other.npy"))
    assert held_load.tasks[0].cancelled
    held_load.release.set()
    qtbot.waitUntil(lambda: window.document.volume.shape_xyz == (8, 8, 8), timeout=LOAD_MS)
    assert answers.errors == []


def write_hostile(folder, name: str) -> str:
    """A file that must not open: a broken NRRD, scene or PNG, or a scene without its volume."""
    path = folder / name
    if name == "plain.png":
        write_png(path, np.zeros((4, 4, 3), np.uint8))
    elif name == "orphan.json":
        save_scene(
            path,
            Scene(
                volume=VolumeReference(path="gone.npy", sha256="0" * 64), settings=RenderSettings()
            ),
        )
    else:
        contents = {
            "broken.nrrd": b"NRRD0004\ntype: banana\n\n",
            "broken.json": b'{"version": ',
            "fake.png": b"GIF89a not a png",
        }
        path.write_bytes(contents[name])
    return str(path)


@pytest.mark.parametrize(
    "name", ["broken.nrrd", "broken.json", "fake.png", "plain.png", "orphan.json"]
)
def test_a_hostile_file_is_one_message_and_the_scene_stays(qtbot, window, answers, tmp_path, name):
    before, settings = window.document.volume, window.document.settings
    window.open_path(write_hostile(tmp_path, name))
    qtbot.waitUntil(lambda: answers.errors != [], timeout=LOAD_MS)
    [(title, text)] = answers.errors
    assert title == "Cannot open" and name in text and "kept" in text
    assert "unexpectedly" not in text and "Traceback" not in text
    assert window.document.volume is before
    assert same_but_size(window.document.settings, settings)
    assert not window.loads.busy and window.load_progress.isHidden()


@pytest.mark.parametrize(
    "error, words",
    [
        (RuntimeError("reader state lost"), "volvis failed unexpectedly"),
        (MemoryError(), "not enough memory"),
    ],
)
def test_an_unexpected_error_in_the_load_worker_is_a_dialog(
    qtbot, window, answers, monkeypatch, caplog, volume_file, error, words
):
    def fail(_path, _task, **_options):
        raise error

    monkeypatch.setattr(loading, "load_volume", fail)
    before = window.document.volume
    with caplog.at_level(logging.ERROR, logger="volvis.gui.main_window"):
        window.open_path(volume_file)
        qtbot.waitUntil(lambda: answers.errors != [], timeout=LOAD_MS)
    [(title, text)] = answers.errors
    assert title == "Cannot open" and "shells.npy" in text and words in text and "kept" in text
    assert window.document.volume is before and window.load_progress.isHidden()
    assert [record.exc_info[1] for record in caplog.records] == [error], "details are logged"


def test_a_failure_while_showing_the_loaded_volume_is_a_dialog(
    qtbot, window, answers, monkeypatch, volume_file
):
    def fail(_counts):
        raise ValueError("histogram of the wrong length")

    monkeypatch.setattr(window.tf1d_editor, "set_histogram", fail)
    window.open_path(volume_file)
    qtbot.waitUntil(lambda: answers.errors != [], timeout=LOAD_MS)
    [(title, text)] = answers.errors
    assert title == "Cannot open" and "shells.npy" in text
    assert "volvis failed unexpectedly" in text and "histogram of the wrong length" in text
    assert not window.loads.busy


def _header_with_outside_data(tmp_path) -> str:
    """A MetaImage header whose data file lies in the folder above it."""
    inside = tmp_path / "inside"
    inside.mkdir()
    data = (np.arange(6 * 5 * 4) % 7).astype(np.uint8)
    (tmp_path / "outside.raw").write_bytes(data.tobytes())
    header = inside / "h.mhd"
    header.write_text(
        "NDims = 3\nDimSize = 6 5 4\nElementType = MET_UCHAR\nElementDataFile = ../outside.raw\n"
    )
    return str(header)


@pytest.mark.parametrize("allowed", [True, False])
def test_data_outside_the_headers_folder_is_read_only_when_the_user_says_so(
    qtbot, window, answers, tmp_path, allowed
):
    from PySide6.QtWidgets import QMessageBox

    before = window.document.volume
    answers.answer = QMessageBox.StandardButton.Yes if allowed else QMessageBox.StandardButton.No
    window.open_volume(_header_with_outside_data(tmp_path))
    qtbot.waitUntil(lambda: answers.questions == 1, timeout=LOAD_MS)
    if allowed:
        qtbot.waitUntil(lambda: window.document.volume is not before, timeout=LOAD_MS)
        assert window.document.volume.shape_xyz == (6, 5, 4)
    else:
        qtbot.waitUntil(lambda: not window.loads.busy, timeout=LOAD_MS)
        assert window.document.volume is before
    assert answers.errors == []
