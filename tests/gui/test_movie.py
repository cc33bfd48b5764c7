"""File ▸ Export movie…: the dialog's camera path, the movie it writes, cancel, the wheel guard."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("PySide6")

from PIL import Image, ImageSequence
from PySide6.QtWidgets import QMessageBox
from tests.gui.gui_fakes import ControlledRender
from tests.gui.test_small_things import turn_wheel

from volvis.gui.export import ExportDialog
from volvis.gui.main_window import MainWindow
from volvis.gui.movie import HISTORY, MovieDialog, with_movie_suffix
from volvis.interaction import distinct_cameras, standard_view
from volvis.model import RenderMode, RenderSettings
from volvis.model.scene import VolumeReference
from volvis.model.settings import ImageSettings
from volvis.render import render

LOAD_MS = 60_000


@pytest.fixture
def window(qtbot, preferences, monkeypatch):
    """A main window without a volume; error boxes are recorded, unsaved changes discarded."""
    errors: list[str] = []
    monkeypatch.setattr(
        QMessageBox, "critical", lambda _parent, _title, text, *_a: errors.append(text)
    )
    monkeypatch.setattr(QMessageBox, "question", lambda *_args: QMessageBox.StandardButton.Discard)
    main = MainWindow(preferences)
    main.errors = errors
    qtbot.addWidget(main)
    yield main
    main.close()


def show_mip(window, volume) -> RenderSettings:
    """Open ``volume`` in the window in MIP mode at 40×32 (grey frames fit a GIF palette)."""
    settings = RenderSettings.for_volume(
        volume, mode=RenderMode.MIP, image=ImageSettings(width=40, height=32)
    )
    window.document.open(volume, VolumeReference(demo=True, sha256=volume.sha256), settings)
    return settings


def gif_frames(path) -> list[np.ndarray]:
    with Image.open(path) as image:
        return [np.asarray(frame.convert("RGB")) for frame in ImageSequence.Iterator(image)]


def test_the_dialog_builds_the_turntable_at_the_chosen_size(qtbot, doc):
    settings = doc.settings
    dialog = MovieDialog(settings, [settings.camera])
    qtbot.addWidget(dialog)
    assert not dialog.path_box.model().item(1).isEnabled(), "one view: no history path"
    dialog.axis_box.setCurrentIndex(dialog.axis_box.findData("x"))
    dialog.frames_field.setValue(4)
    dialog.width_field.setValue(32)
    dialog.height_field.setValue(24)
    dialog.fps_field.setValue(8)
    frames = dialog.frames()
    assert len(frames) == 4 and dialog.fps() == 8
    assert {(f.image.width, f.image.height) for f in frames} == {(32, 24)}
    turned = settings.camera.rotated((1.0, 0.0, 0.0), 90.0)
    assert frames[1].camera.rotation == pytest.approx(turned.rotation)
    assert dialog.summary.text() == "4 frames, 0.5 s"


def test_the_history_path_of_the_dialog_visits_the_undo_history_views(qtbot, doc):
    first = doc.settings.camera
    for side in ("+x", "+y"):
        doc.update(camera=standard_view(first, side))
    cameras = distinct_cameras(doc.history)
    dialog = MovieDialog(doc.settings, cameras)
    qtbot.addWidget(dialog)
    dialog.path_box.setCurrentIndex(dialog.path_box.findData(HISTORY))
    assert dialog.frames_field.isHidden() and not dialog.moves_field.isHidden()
    dialog.moves_field.setValue(1)
    assert [frame.camera for frame in dialog.frames()] == [
        first,
        standard_view(first, "+x"),
        standard_view(first, "+y"),
    ]
    dialog.moves_field.setValue(4)
    assert len(dialog.frames()) == 9 and dialog.summary.text() == "9 frames, 0.4 s"


def export_turntable(qtbot, window, settings, tmp_path) -> list[np.ndarray]:
    """Export a 3-frame turntable GIF of ``settings`` from ``window``, check that its frames
    are the rendered ones, and return them."""
    dialog = MovieDialog(settings, [settings.camera])
    qtbot.addWidget(dialog)
    dialog.frames_field.setValue(3)
    frames = dialog.frames()
    movie = tmp_path / "spin.gif"
    window.export_movie(str(movie), frames, dialog.fps())
    qtbot.waitUntil(lambda: movie.exists() and not window.exports.busy, timeout=LOAD_MS)
    written = gif_frames(movie)
    assert len(written) == 3
    volume = window.document.volume
    for frame, image in zip(frames, written, strict=True):
        np.testing.assert_array_equal(image, render(volume, frame).rgba8()[..., :3])
    return written


def test_a_small_turntable_movie_shows_the_rendered_frames(qtbot, window, small_volume, tmp_path):
    assert not window.movie_action.isEnabled(), "greyed out without a volume"
    settings = show_mip(window, small_volume)
    assert window.movie_action.isEnabled()
    written = export_turntable(qtbot, window, settings, tmp_path)
    assert not np.array_equal(written[0], written[1]), "the camera turns"
    assert window.errors == []


def test_cancel_leaves_no_movie(qtbot, window, small_volume, tmp_path, monkeypatch):
    import volvis.render as engine

    held = ControlledRender(hold=True)
    monkeypatch.setattr(engine, "render", held)
    settings = show_mip(window, small_volume)
    folder = tmp_path / "out"
    folder.mkdir()
    window.export_movie(str(folder / "spin.mp4"), [settings] * 3, 24)
    qtbot.waitUntil(held.started.is_set, timeout=LOAD_MS)
    assert not window.export_progress.isHidden()
    window.export_progress.cancel_button.click()
    window.exports.wait()
    assert held.cancelled, "the frame in flight stopped"
    assert list(folder.iterdir()) == []
    assert window.errors == []


def test_a_file_name_gets_the_chosen_format_suffix():
    assert with_movie_suffix("/tmp/spin", "Animated GIF (*.gif)") == "/tmp/spin.gif"
    assert with_movie_suffix("/tmp/spin.MP4", "Animated GIF (*.gif)") == "/tmp/spin.MP4"
    assert with_movie_suffix("/tmp/spin", "") == "/tmp/spin.mp4"


@pytest.mark.parametrize(
    "make", [lambda s: MovieDialog(s, [s.camera]), lambda s: ExportDialog(48, 40)]
)
def test_the_wheel_changes_a_dialog_field_only_once_it_was_clicked(qtbot, doc, make):
    dialog = make(doc.settings)
    qtbot.addWidget(dialog)
    dialog.show()
    qtbot.waitExposed(dialog)
    field = dialog.width_field
    before = field.value()
    assert not turn_wheel(field) and field.value() == before
    dialog.activateWindow()
    field.setFocus()
    qtbot.waitUntil(field.hasFocus)
    assert turn_wheel(field)
    assert field.value() > before
