"""The main window: opening, bad input, saving, exporting, undo, quitting, preferences."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("PySide6")

from PySide6.QtWidgets import QApplication, QMessageBox
from tests.analysis.test_first_picture import potted
from tests.gui.gui_fakes import drop_file

from volvis.gui.main_window import MainWindow, open_filter
from volvis.interaction.views import SCAN_VIEW_UPRIGHT
from volvis.io.png import read_png, read_png_scene
from volvis.io.scenes import load_scene, save_scene
from volvis.model import RenderMode, RenderSettings
from volvis.model.camera import SCAN_VIEW, Projection
from volvis.model.scene import Scene, VolumeReference

DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data"
LOAD_MS = 60_000


def wait_for_full_frame(qtbot, window) -> None:
    def full_frame_of_current_volume():
        frame = window.last_frame
        return (
            frame is not None
            and frame.interactive_factor == 1
            and frame.settings == window.document.settings
        )

    qtbot.waitUntil(full_frame_of_current_volume, timeout=LOAD_MS)


def open_and_wait(qtbot, window, path) -> None:
    window.open_path(path)
    qtbot.waitUntil(lambda: not window.loads.busy, timeout=LOAD_MS)


def test_the_demo_renders_and_the_view_can_be_grabbed(qtbot, window):
    window.open_demo()
    qtbot.waitUntil(lambda: window.document.volume is not None, timeout=LOAD_MS)
    wait_for_full_frame(qtbot, window)
    assert window.dims_label.text() == "160×160×160 uint8"
    assert window.resolution_label.text().startswith("full ")
    assert window.frame_label.text().endswith(" ms")
    grabbed = window.view.grab().toImage()
    assert grabbed.width() == window.view.width()
    pixels = np.array(
        [
            [grabbed.pixelColor(x, y).value() for x in range(0, grabbed.width(), 8)]
            for y in range(0, grabbed.height(), 8)
        ]
    )
    assert pixels.max() > 60 and pixels.min() == 0, "the pig is drawn over the black background"
    settings = window.document.settings.image
    assert (settings.width, settings.height) == (window.view.width(), window.view.height())


def test_opening_a_file_shows_it_and_remembers_it(qtbot, window, volume_file, small_volume):
    open_and_wait(qtbot, window, volume_file)
    assert window.document.volume.sha256 == small_volume.sha256
    assert window.info_panel.text("Dimensions").startswith("24 × 24 × 24")
    assert window.recent_files()[0] == os.path.abspath(volume_file)
    assert [a.text() for a in window.recent_menu.actions()] == [os.path.abspath(volume_file)]
    assert "shells.npy" in window.windowTitle()
    assert window.tf1d_editor.canvas._counts is not None


def test_a_bad_file_shows_an_error_naming_it_and_keeps_the_volume(
    qtbot, window, volume_file, answers, tmp_path
):
    open_and_wait(qtbot, window, volume_file)
    kept, settings = window.document.volume, window.document.settings
    bad = tmp_path / "broken.nrrd"
    bad.write_bytes(b"NRRD0004\ntype: banana\n\n")
    open_and_wait(qtbot, window, str(bad))
    assert len(answers.errors) == 1
    _, text = answers.errors[0]
    assert str(bad) in text and "kept" in text
    assert window.document.volume is kept and window.document.settings == settings


def test_a_missing_file_is_reported(qtbot, window, answers, tmp_path):
    open_and_wait(qtbot, window, str(tmp_path / "nowhere.fld"))
    assert "nowhere.fld" in answers.errors[0][1]
    assert window.document.volume is None


def test_an_invalid_scene_names_the_file_and_field_and_keeps_the_scene(
    qtbot, window, volume_file, answers, tmp_path
):
    open_and_wait(qtbot, window, volume_file)
    settings = window.document.settings
    scene = json.loads(window.document.scene.to_json())
    scene["settings"]["camera"]["zooom"] = 2
    bad = tmp_path / "typo.json"
    bad.write_text(json.dumps(scene))
    open_and_wait(qtbot, window, str(bad))
    text = answers.errors[0][1]
    assert "typo.json" in text and "zooom" in text
    assert window.document.settings == settings and window.document.scene_path is None


def test_save_and_reopen_a_scene(qtbot, window, volume_file, tmp_path, monkeypatch):
    open_and_wait(qtbot, window, volume_file)
    window.document.update(mode="mip")
    assert window.isWindowModified()
    target = tmp_path / "saved.json"
    monkeypatch.setattr(
        "PySide6.QtWidgets.QFileDialog.getSaveFileName", lambda *args, **kwargs: (str(target), "")
    )
    assert window.save_scene()
    assert not window.document.modified and not window.isWindowModified()
    assert load_scene(target).settings == window.document.settings
    window.document.update(mode="slicer")
    assert window.save_scene()
    assert load_scene(target).settings.mode is RenderMode.SLICER
    window.document.update(mode="composite")
    open_and_wait(qtbot, window, str(target))
    assert window.document.settings.mode is RenderMode.SLICER
    assert window.document.scene_path == str(target)


def test_export_writes_a_png_of_the_chosen_size_with_its_scene(
    qtbot, window, volume_file, tmp_path
):
    open_and_wait(qtbot, window, volume_file)
    target = tmp_path / "picture.png"
    window.export_image(str(target), 64, 48)
    qtbot.waitUntil(lambda: target.exists() and not window.exports.busy, timeout=LOAD_MS)
    pixels, _ = read_png(target)
    assert pixels.shape[:2] == (48, 64)
    scene = read_png_scene(target)
    assert (scene.settings.image.width, scene.settings.image.height) == (64, 48)
    assert scene.settings.camera == window.document.settings.camera
    assert scene.build is not None, "the PNG records the build that rendered it"


def test_undo_and_redo_from_the_edit_menu(qtbot, window, volume_file):
    open_and_wait(qtbot, window, volume_file)
    assert not window.undo_action.isEnabled()
    panel = window.renderer_panel
    panel.mode_box.setCurrentIndex(panel.mode_box.findData("mip"))
    assert window.document.settings.mode is RenderMode.MIP
    assert window.undo_action.isEnabled()
    window.undo_action.trigger()
    assert window.document.settings.mode is RenderMode.COMPOSITE
    assert panel.mode_box.currentData() == "composite"
    window.redo_action.trigger()
    assert panel.mode_box.currentData() == "mip"


def test_the_view_menu_sets_standard_views_and_the_projection(qtbot, window, volume_file):
    open_and_wait(qtbot, window, volume_file)
    window.look_from("+x")
    _, _, view = window.document.settings.camera.basis()
    assert view == pytest.approx([-1, 0, 0], abs=1e-12)
    window.perspective_action.trigger()
    assert window.document.settings.camera.projection is Projection.PERSPECTIVE
    assert window.perspective_action.isChecked()
    window.reset_camera()
    assert window.document.settings.camera.rotation == SCAN_VIEW


def test_a_volume_opens_upright_and_reset_camera_goes_back_there(qtbot, window, tmp_path):
    path = tmp_path / "plant.npy"
    np.save(path, np.asarray(potted(base_at_first_row=True).data))
    open_and_wait(qtbot, window, path)
    assert window.document.settings.camera.rotation == SCAN_VIEW_UPRIGHT
    window.look_from("+x")
    window.reset_camera()
    assert window.document.settings.camera.rotation == SCAN_VIEW_UPRIGHT


def test_a_cancelled_load_leaves_the_session_as_it_was(qtbot, window, volume_file):
    window.open_path(volume_file)
    assert window.load_progress.isVisible()
    window.load_progress.cancel_button.click()
    assert not window.load_progress.isVisible()
    window.loads.wait()
    QApplication.processEvents()
    assert window.document.volume is None


def test_quitting_with_unsaved_changes_asks_first(qtbot, window, volume_file, answers):
    open_and_wait(qtbot, window, volume_file)
    window.document.update(mode="mip")
    answers.answer = QMessageBox.StandardButton.Cancel
    window.close()
    assert answers.questions == 1 and window.isVisible()
    answers.answer = QMessageBox.StandardButton.Discard
    window.close()
    assert not window.isVisible()


def test_geometry_and_recent_files_persist(qtbot, window, volume_file, preferences, answers):
    open_and_wait(qtbot, window, volume_file)
    window.close()
    assert preferences.value("geometry") is not None
    again = MainWindow(preferences)
    qtbot.addWidget(again)
    assert again.recent_files() == [os.path.abspath(volume_file)]


def test_dropping_a_file_opens_it(qtbot, window, volume_file):
    drop_file(window, volume_file)
    qtbot.waitUntil(lambda: window.document.volume is not None, timeout=LOAD_MS)


def test_the_open_filter_lists_the_formats():
    text = open_filter()
    assert text.startswith("All volumes (") and "*.fld" in text and "*.nrrd" in text
    assert text.endswith("All files (*)")


@pytest.mark.data
def test_the_piggy_bank_renders_in_every_mode(qtbot, window):
    path = DATA / "pig8.fld"
    if not path.exists():
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(f"the real scans are not at {DATA}")
        pytest.skip(f"the real scans are not at {DATA}")
    open_and_wait(qtbot, window, str(path))
    assert window.dims_label.text() == "256×256×180 uint8"
    image = window.document.settings.image.model_copy(update={"width": 96, "height": 80})
    window.document.update(image=image)
    for mode in RenderMode:
        window.document.update(mode=mode)
        wait_for_full_frame(qtbot, window)
        assert window.last_frame.image.max() > 0.05, f"{mode} shows the pig"


def test_a_scene_finds_its_volume_beside_it_and_warns_when_it_changed(
    qtbot, window, volume_file, small_volume, answers, tmp_path
):
    settings = RenderSettings.for_volume(small_volume, mode="mip")
    for sha256, warnings in ((small_volume.sha256, 0), ("0" * 64, 1)):
        scene = Scene(
            volume=VolumeReference(path=Path(volume_file).name, sha256=sha256), settings=settings
        )
        target = tmp_path / "beside.json"
        save_scene(target, scene)
        open_and_wait(qtbot, window, str(target))
        assert answers.errors == []
        assert window.document.volume.sha256 == small_volume.sha256
        assert window.document.settings.mode is RenderMode.MIP
        assert len(answers.warnings) == warnings
    assert "SHA-256" in answers.warnings[0][1]
    assert window.document.reference.sha256 == small_volume.sha256


def test_the_frame_time_label_has_room_for_any_frame_time(window):
    label = window.frame_label
    label.setText("12345 ms")
    assert label.minimumWidth() >= label.fontMetrics().horizontalAdvance("12345 ms") + 12
