"""What a user trips over: the wheel over panels, undo with focus, View toggles, Help, units."""

from __future__ import annotations

import numba
import numpy as np
import pytest

pytest.importorskip("PySide6")

from PySide6.QtCore import QPoint, QPointF, Qt, qVersion
from PySide6.QtGui import QWheelEvent
from PySide6.QtWidgets import (
    QAbstractSlider,
    QApplication,
    QGroupBox,
    QLineEdit,
    QMessageBox,
    QScrollArea,
    QSpinBox,
    QVBoxLayout,
    QWidget,
)

from volvis.document import SECTIONS
from volvis.gui.help import KeyboardDialog
from volvis.gui.main_window import MainWindow
from volvis.gui.panels import RendererPanel, VolumeInfoPanel
from volvis.gui.render_view import GESTURES
from volvis.gui.slice_views import SLICE_GESTURES
from volvis.gui.widgets import SECTION_NAMES, guard_wheels
from volvis.interaction import standard_view
from volvis.io.scenes import save_scene
from volvis.model import RenderMode, RenderSettings, Volume
from volvis.model.scene import Scene, VolumeReference
from volvis.render.kernel_cache import cache_folder

LOAD_MS = 60_000


@pytest.fixture
def window(qtbot, preferences, monkeypatch):
    """A main window with no volume (nothing is rendered); message boxes are recorded and
    unsaved changes discarded."""
    shown: list[tuple[str, str]] = []
    for name in ("critical", "about"):
        monkeypatch.setattr(
            QMessageBox, name, lambda _parent, title, text, *_args: shown.append((title, text))
        )
    monkeypatch.setattr(QMessageBox, "question", lambda *_args: QMessageBox.StandardButton.Discard)
    main = MainWindow(preferences)
    main.shown = shown
    qtbot.addWidget(main)
    main.show()
    qtbot.waitExposed(main)
    return main


def turn_wheel(widget, notches: int = 1, modifiers=Qt.KeyboardModifier.NoModifier) -> bool:
    """Send wheel notches (up: positive) over ``widget``'s centre; whether it took the event."""
    centre = QPointF(widget.rect().center())
    event = QWheelEvent(
        centre,
        QPointF(widget.mapToGlobal(centre)),
        QPoint(0, 0),
        QPoint(0, 120 * notches),
        Qt.MouseButton.NoButton,
        modifiers,
        Qt.ScrollPhase.NoScrollPhase,
        False,
    )
    QApplication.sendEvent(widget, event)
    return event.isAccepted()


def test_the_wheel_changes_a_panel_control_only_once_it_was_clicked(qtbot, window):
    panel = window.renderer_panel
    spin, combo = panel.step_field, panel.mode_box
    controls = [spin, combo, window.tf1d_editor.opacity_field]
    before = [spin.value(), combo.currentIndex(), controls[2].value()]
    for control in controls:
        assert control.focusPolicy() == Qt.FocusPolicy.StrongFocus
        assert not turn_wheel(control), "the event goes on to the panel, which scrolls"
    assert [spin.value(), combo.currentIndex(), controls[2].value()] == before
    spin.setFocus()
    qtbot.waitUntil(spin.hasFocus)
    assert turn_wheel(spin)
    assert spin.value() > before[0]


def test_the_wheel_guard_covers_controls_added_later(qtbot):
    panel = QWidget()
    qtbot.addWidget(panel)
    text = QLineEdit()
    QVBoxLayout(panel).addWidget(text)
    guard_wheels(panel)
    panel.show()
    box = QGroupBox(panel)
    spin = QSpinBox(box)
    spin.setRange(0, 10)
    panel.layout().addWidget(box)
    qtbot.waitUntil(spin.isVisible)
    qtbot.waitUntil(lambda: spin.focusPolicy() == Qt.FocusPolicy.StrongFocus)
    text.setFocus()
    qtbot.waitUntil(text.hasFocus)
    assert not turn_wheel(spin) and spin.value() == 0
    spin.setFocus()
    qtbot.waitUntil(spin.hasFocus)
    assert turn_wheel(spin) and spin.value() == 1


def test_the_wheel_over_an_unclicked_control_scrolls_the_renderer_panel(qtbot, doc):
    panel = RendererPanel(doc)
    guard_wheels(panel)
    qtbot.addWidget(panel)
    panel.resize(380, 300)
    panel.show()
    qtbot.waitExposed(panel)
    scroll = panel.findChild(QScrollArea)
    bar = scroll.verticalScrollBar()
    assert bar.maximum() > 0 and bar.value() == 0
    before = panel.step_field.value()
    assert not turn_wheel(panel.step_field, -1), "passed on (a real wheel event goes up)"
    assert panel.step_field.value() == before
    turn_wheel(scroll.viewport(), -1)  # where it arrives: the scroll area hands it to its bar
    assert bar.value() > 0


def test_undo_and_redo_keys_reach_the_document_while_a_spin_box_has_focus(qtbot, window):
    window.activateWindow()
    qtbot.waitActive(window)
    spin = window.renderer_panel.step_field
    spin.setFocus()
    qtbot.waitUntil(spin.hasFocus)
    window.document.update(mode="mip")
    qtbot.keyClick(spin, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    assert window.document.settings.mode is RenderMode.COMPOSITE
    qtbot.keyClick(
        spin,
        Qt.Key.Key_Z,
        Qt.KeyboardModifier.ControlModifier | Qt.KeyboardModifier.ShiftModifier,
    )
    assert window.document.settings.mode is RenderMode.MIP


def test_the_edit_menu_names_what_undo_and_redo_change(window):
    assert set(SECTION_NAMES) == set(SECTIONS)
    document = window.document
    assert window.undo_action.text() == "&Undo" and window.redo_action.text() == "&Redo"
    document.update(mode="mip")
    settings = document.settings
    document.update(
        camera=standard_view(settings.camera, "+x"),
        shading=settings.shading.model_copy(update={"enabled": True}),
    )
    assert window.undo_action.text() == "&Undo Camera, Shading"
    document.undo()
    assert window.undo_action.text() == "&Undo Mode"
    assert window.redo_action.text() == "&Redo Camera, Shading"


def test_the_view_menu_hides_and_shows_every_panel(qtbot, window):
    for title, dock in window.docks.items():
        toggle = dock.toggleViewAction()  # shown again, the panel comes to the front of its tabs
        assert toggle.isEnabled(), title
        toggle.trigger()
        qtbot.waitUntil(lambda dock=dock: not dock.isVisible())
        toggle.trigger()
        qtbot.waitUntil(lambda dock=dock: not dock.visibleRegion().isEmpty())


def test_help_lists_the_menus_shortcuts_and_the_views_gestures(qtbot, window):
    titles = [action.text().replace("&", "") for action in window.menuBar().actions()]
    assert titles[-1] == "Help"
    help_menu = window.menuBar().actions()[-1].menu()
    keyboard, about = help_menu.actions()
    keyboard.trigger()
    dialog = window.findChild(KeyboardDialog)
    assert dialog is not None and dialog.isVisible()
    rows = dialog.rows()
    assert ("Ctrl+Z", "Edit ▸ Undo") in rows and ("Ctrl+Shift+Z", "Edit ▸ Redo") in rows
    assert ("F1", "Help ▸ Keyboard and mouse") in rows
    assert ("Render view: Left drag", "Rotate the camera") in rows
    assert len(rows) == len(GESTURES) + len(SLICE_GESTURES) + sum(
        not action.shortcut().isEmpty()
        for menu in window.menuBar().actions()
        for action in menu.menu().actions()
    )
    about.trigger()
    title, text = window.shown[-1]
    assert title == "About volvis"
    assert numba.__version__ in text and qVersion() in text and str(cache_folder()) in text


def test_the_volume_panel_shows_units_and_metadata_rows(qtbot, doc):
    data = np.zeros((3, 4, 5), np.uint8)
    metadata = {
        "format": "DICOM series",
        "spacing_unit": "mm",
        "rescale_slope": 1.0,
        "header": {"dim1": "5", "ndim": "3"},
        "affine": [[2.0, 0.0], [0.0, 0.5]],
        "ome_zarr_levels": [{"path": "0", "dtype": "uint8"}, {"path": "1", "dtype": "uint8"}],
    }
    volume = Volume(data, spacing=(2.0, 1.0, 0.5), name="ct", metadata=metadata)
    doc.open(volume, VolumeReference(path="ct", sha256=volume.sha256))
    panel = VolumeInfoPanel(doc)
    qtbot.addWidget(panel)
    assert panel.text("Spacing") == "2 × 1 × 0.5 mm"
    assert panel.text("Extent") == "8 × 3 × 1 mm"
    tree = panel.metadata
    rows = {
        tree.topLevelItem(i).text(0): tree.topLevelItem(i) for i in range(tree.topLevelItemCount())
    }
    assert rows["format"].text(1) == "DICOM series"
    assert rows["rescale slope"].text(1) == "1"
    header = rows["header"]
    assert [(header.child(i).text(0), header.child(i).text(1)) for i in range(2)] == [
        ("dim1", "5"),
        ("ndim", "3"),
    ]
    assert rows["affine"].child(1).text(1) == "0  0.5"
    level = rows["ome zarr levels"].child(1)  # a list of mappings: one row per entry
    assert level.text(0) == "1" and (level.child(1).text(0), level.child(1).text(1)) == (
        "path",
        "1",
    )
    plain = Volume(data, name="plain")
    doc.open(plain, VolumeReference(path="plain", sha256=plain.sha256))
    assert panel.text("Spacing") == "1 × 1 × 1 units"


def test_the_slicer_offset_spans_the_depth_along_the_view_in_voxel_steps(qtbot, doc):
    panel = RendererPanel(doc)
    qtbot.addWidget(panel)
    volume = doc.volume
    slider = panel.offset_slider
    spacing = min(volume.spacing)
    for side, axis in (("+z", 2), ("-x", 0)):
        doc.update(camera=standard_view(doc.settings.camera, side))
        slider.setValue(slider.maximum())
        half_depth = volume.extent_xyz[axis] / 2.0
        assert doc.settings.slicer.offset == pytest.approx(half_depth, abs=spacing / 10)
        assert panel.offset_label.text().endswith(" units")
        slider.setValue(0)
        slider.triggerAction(QAbstractSlider.SliderAction.SliderSingleStepAdd)
        assert doc.settings.slicer.offset == pytest.approx(spacing), "an arrow key moves a voxel"
    assert float(panel.offset_label.text().split()[0]) == pytest.approx(spacing)


def test_a_missing_scene_volume_is_named_once_with_where_it_was_looked_for(qtbot, window, tmp_path):
    scene_path = tmp_path / "scene.json"
    reference = VolumeReference(path="gone.npy", sha256="ab" * 32)
    save_scene(scene_path, Scene(volume=reference, settings=RenderSettings()))
    window.open_path(str(scene_path))
    qtbot.waitUntil(lambda: bool(window.shown), timeout=LOAD_MS)
    _, text = window.shown[-1]
    assert text.count("gone.npy") == 1
    assert f"looked for in {tmp_path}" in text or f"and in {tmp_path}" in text
