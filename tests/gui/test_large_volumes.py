"""A volume larger than the app's memory budget: Renderer ▸ Memory for volumes sets the budget
(kept in the preferences; a wrong size is a dialog), an OME-Zarr store beyond it opens with an
overview level in memory, and full frames read the finer level in bricks, the status bar saying
which level and how it was read."""

from __future__ import annotations

import pytest

pytest.importorskip("PySide6")

from tests.gui.test_main_window import LOAD_MS
from tests.render.helpers import blob_volume

from volvis.gui.main_window import MainWindow
from volvis.io.omezarr_write import write_omezarr
from volvis.model.memory import MEMORY_BUDGET_BYTES


@pytest.fixture(autouse=True)
def budget_here():
    """The memory budget the test sets is gone after it."""
    token = MEMORY_BUDGET_BYTES.set(None)
    yield
    MEMORY_BUDGET_BYTES.reset(token)


def _enter(window, text: str) -> None:
    field = window.renderer_panel.memory_field
    field.setText(text)
    field.editingFinished.emit()


def _open_store(qtbot, window, tmp_path):
    """A store of the blob beyond a budget of 20 kB, opened in the window; its volume."""
    store = write_omezarr(blob_volume("uint8", shape_zyx=(40, 44, 48)), tmp_path / "b.ome.zarr",
                          chunk=16)  # fmt: skip
    _enter(window, "20000")
    window.open_path(store)
    qtbot.waitUntil(
        lambda: getattr(window.document.volume, "name", "") == "b.ome.zarr", timeout=LOAD_MS
    )
    return window.document.volume


def test_a_store_beyond_the_budget_shows_its_level_read_in_bricks(qtbot, window, tmp_path):
    volume = _open_store(qtbot, window, tmp_path)
    assert volume.pyramid is not None and volume.pyramid_level > 0
    qtbot.waitUntil(lambda: getattr(window.last_frame, "bricks", None) is not None,
                    timeout=LOAD_MS)  # fmt: skip
    assert window.last_frame.bricks.level < volume.pyramid_level
    assert "voxels, in bricks" in window.resolution_label.text()


def test_the_budget_is_kept_and_a_wrong_one_is_a_dialog(window, answers, preferences):
    _enter(window, "2GiB")
    assert MEMORY_BUDGET_BYTES.get() == 2 * 2**30
    assert preferences.value("memory_budget") == "2GiB"
    _enter(window, "lots")
    assert answers.warnings and answers.warnings[-1][0] == "Memory for volumes"
    assert "is not a size" in answers.warnings[-1][1]
    assert window.renderer_panel.memory_field.text() == "2GiB"  # the kept one again
    assert MEMORY_BUDGET_BYTES.get() == 2 * 2**30
    _enter(window, "")
    assert MEMORY_BUDGET_BYTES.get() is None


def test_the_kept_budget_applies_at_start(qtbot, preferences, answers):
    preferences.setValue("memory_budget", "300MB")
    main = MainWindow(preferences)
    qtbot.addWidget(main)
    assert MEMORY_BUDGET_BYTES.get() == 300 * 10**6
    assert main.renderer_panel.memory_field.text() == "300MB"
    main.close()


def test_the_histogram_says_which_level_it_counts(qtbot, window, tmp_path):
    level = _open_store(qtbot, window, tmp_path).pyramid_level
    note = window.tf1d_editor.level_note
    assert note.isVisibleTo(window) and note.text().startswith(f"of level {level} (")


def test_a_budget_given_on_the_command_line_is_shown_and_wins(qtbot, preferences, answers):
    preferences.setValue("memory_budget", "300MB")
    MEMORY_BUDGET_BYTES.set(20_000_000)  # volvis gui --memory-budget 20MB
    main = MainWindow(preferences)
    qtbot.addWidget(main)
    assert MEMORY_BUDGET_BYTES.get() == 20_000_000
    assert main.renderer_panel.memory_field.text() == "20000000"
    main.close()
