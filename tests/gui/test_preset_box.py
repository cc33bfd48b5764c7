"""The preset boxes of the TF tabs: 2-D presets in the 2-D tab, removing a saved preset."""

from __future__ import annotations

import pytest

pytest.importorskip("PySide6")

from PySide6.QtWidgets import QMessageBox

from volvis.analysis.presets import BUILT_IN, transfer_function_2d
from volvis.gui.tf1d_editor import AUTOMATIC, TF1DEditor
from volvis.gui.tf2d_editor import TF2DEditor
from volvis.io.presets import find_preset, preset_folder, save_preset
from volvis.model import RenderMode, TransferFunction1D
from volvis.model.preset import Preset


def names(box) -> list[str]:
    return [box.itemText(i) for i in range(box.count())]


@pytest.fixture
def editors(qtbot, doc):
    one, two = TF1DEditor(doc), TF2DEditor(doc)
    qtbot.addWidget(one)
    qtbot.addWidget(two)
    return one, two


def test_each_tab_lists_the_presets_of_its_kind_that_fit(editors):
    one, two = editors
    generic_2d = [p.name for p in BUILT_IN if p.tf2d is not None and not p.name.startswith("CT")]
    assert names(two.preset_box) == generic_2d, "no CT presets on data that is not CT"
    assert names(one.preset_box)[0] == AUTOMATIC
    assert not set(names(one.preset_box)) & set(generic_2d)
    assert two.preset_box.currentIndex() == -1 and two.preset_box.placeholderText()


def test_a_2d_preset_sets_the_widgets_and_the_mode_in_one_undo_step(editors, doc, small_volume):
    _, two = editors
    before = doc.settings
    two.preset_box.activated.emit(names(two.preset_box).index("Boundaries (2-D)"))
    preset = find_preset("Boundaries (2-D)")
    assert doc.settings.tf2d == transfer_function_2d(preset, small_volume)
    assert doc.settings.mode == RenderMode.TF2D and two.preset_box.currentIndex() == -1
    doc.undo()
    assert doc.settings == before


def test_the_context_menu_removes_a_saved_preset_after_asking(editors, monkeypatch):
    one, two = editors
    save_preset(Preset(name="mine", tf1d=TransferFunction1D()))
    one.preset_box.refresh()
    assert "mine" in names(one.preset_box)
    assert one.preset_box.removable() == ("mine",) and two.preset_box.removable() == ()
    menu = one.preset_box.removal_menu()
    (action,) = menu.actions()
    assert "mine" in action.text()
    monkeypatch.setattr(QMessageBox, "question", lambda *a: QMessageBox.StandardButton.No)
    action.trigger()
    assert (preset_folder() / "mine.json").exists(), "kept when the user says no"
    monkeypatch.setattr(QMessageBox, "question", lambda *a: QMessageBox.StandardButton.Yes)
    action.trigger()
    assert not (preset_folder() / "mine.json").exists()
    assert "mine" not in names(one.preset_box)
    (nothing,) = two.preset_box.removal_menu().actions()
    assert not nothing.isEnabled(), "built-in presets are not offered"
