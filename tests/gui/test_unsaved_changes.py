"""Unsaved changes are asked about before any way of opening replaces the document."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

pytest.importorskip("PySide6")

from PySide6.QtWidgets import QFileDialog, QMessageBox
from tests.gui.gui_fakes import Answers, HeldJob, drop_file, same_but_size

from volvis.gui import loading
from volvis.gui.main_window import MainWindow
from volvis.io.scenes import load_scene, save_scene
from volvis.model import RenderMode, RenderSettings
from volvis.model.scene import Scene, VolumeReference

LOAD_MS = 60_000
Button = QMessageBox.StandardButton


@pytest.fixture
def answers(monkeypatch) -> Answers:
    return Answers().install(monkeypatch)


@pytest.fixture
def scene_file(tmp_path, volume_file, small_volume) -> str:
    """A scene beside ``volume_file`` showing it in the slicer."""
    path = tmp_path / "slices.json"
    settings = RenderSettings.for_volume(small_volume, mode="slicer")
    reference = VolumeReference(path=Path(volume_file).name, sha256=small_volume.sha256)
    save_scene(path, Scene(volume=reference, settings=settings))
    return str(path)


@pytest.fixture
def window(qtbot, preferences, doc, answers, volume_file):
    """A window showing ``doc``, with ``volume_file`` as its recent file."""
    preferences.setValue("recent_files", [os.path.abspath(volume_file)])
    main = MainWindow(preferences, doc)
    qtbot.addWidget(main)
    main.show()
    qtbot.waitExposed(main)
    yield main
    main.loads.cancel()
    main.loads.wait()
    main.document.mark_saved(main.document.scene_path or "unused.json")
    main.close()


def choose_file(monkeypatch, path: str) -> None:
    """Make the Open dialogs answer ``path``."""
    monkeypatch.setattr(QFileDialog, "getOpenFileName", lambda *_args, **_kwargs: (path, ""))


def open_file(window, monkeypatch, volume_file, _scene_file):
    choose_file(monkeypatch, volume_file)
    window.open_dialog()


def open_recent(window, _monkeypatch, _volume_file, _scene_file):
    window.recent_menu.actions()[0].trigger()


def open_demo(window, _monkeypatch, _volume_file, _scene_file):
    window.open_demo()


def drop_a_file(window, _monkeypatch, volume_file, _scene_file):
    drop_file(window, volume_file)


def open_scene(window, monkeypatch, _volume_file, scene_file):
    choose_file(monkeypatch, scene_file)
    window.open_scene_dialog()


OPENERS = [open_file, open_recent, open_demo, drop_a_file, open_scene]


def edit(window) -> RenderSettings:
    """Make an unsaved change and return the settings it leaves."""
    window.document.update(mode="mip")
    assert window.document.modified
    return window.document.settings


@pytest.mark.parametrize("opener", OPENERS)
def test_cancel_keeps_the_edited_document(
    qtbot, window, answers, monkeypatch, volume_file, scene_file, opener
):
    before, settings = window.document.volume, edit(window)
    answers.answer = Button.Cancel
    opener(window, monkeypatch, volume_file, scene_file)
    qtbot.waitUntil(lambda: answers.questions == 1)
    assert not window.loads.busy and window.load_progress.isHidden()
    assert window.document.volume is before
    assert same_but_size(window.document.settings, settings) and window.document.modified


@pytest.mark.parametrize("opener", OPENERS)
def test_discard_opens_the_new_document(
    qtbot, window, answers, monkeypatch, volume_file, scene_file, opener
):
    before = window.document.volume
    edit(window)
    opener(window, monkeypatch, volume_file, scene_file)
    qtbot.waitUntil(lambda: window.document.volume is not before, timeout=LOAD_MS)
    assert answers.questions == 1 and answers.errors == []
    assert not window.document.modified


def test_save_writes_the_changes_then_opens(
    qtbot, window, answers, monkeypatch, volume_file, tmp_path
):
    before = window.document.volume
    settings = edit(window)
    target = tmp_path / "kept.json"
    monkeypatch.setattr(QFileDialog, "getSaveFileName", lambda *_a, **_k: (str(target), ""))
    answers.answer = Button.Save
    open_file(window, monkeypatch, volume_file, None)
    assert same_but_size(load_scene(target).settings, settings)
    qtbot.waitUntil(lambda: window.document.volume is not before, timeout=LOAD_MS)
    assert window.document.settings.mode is RenderMode.COMPOSITE


def test_save_given_up_in_its_dialog_opens_nothing(
    qtbot, window, answers, monkeypatch, volume_file
):
    before, settings = window.document.volume, edit(window)
    monkeypatch.setattr(QFileDialog, "getSaveFileName", lambda *_a, **_k: ("", ""))
    answers.answer = Button.Save
    open_file(window, monkeypatch, volume_file, None)
    assert not window.loads.busy
    assert window.document.volume is before
    assert same_but_size(window.document.settings, settings)


def test_an_unchanged_document_opens_without_asking(qtbot, window, answers, volume_file):
    before = window.document.volume
    window.open_path(volume_file)
    qtbot.waitUntil(lambda: window.document.volume is not before, timeout=LOAD_MS)
    assert answers.questions == 0


def test_changes_made_while_a_file_loads_are_asked_about_again(
    qtbot, window, answers, monkeypatch, volume_file
):
    held = HeldJob(loading.load_volume)
    monkeypatch.setattr(loading, "load_volume", held)
    before = window.document.volume
    edit(window)
    window.open_path(volume_file)
    assert answers.questions == 1, "asked before the load started"
    window.document.update(mode="slicer")
    answers.answer = Button.Cancel
    held.release.set()
    qtbot.waitUntil(lambda: not window.loads.busy, timeout=LOAD_MS)
    assert answers.questions == 2
    assert window.document.volume is before
    assert window.document.settings.mode is RenderMode.SLICER and window.document.modified
