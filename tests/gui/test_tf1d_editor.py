"""The 1-D TF editor: mouse edits change the scene, scene changes update the editor."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("PySide6")

from PySide6.QtCore import QPoint, QPointF, Qt
from PySide6.QtGui import QColor
from PySide6.QtWidgets import QColorDialog, QToolTip

from volvis.analysis.presets import transfer_function
from volvis.gui.plot import MARGINS
from volvis.gui.tf1d_editor import TF1DEditor, histogram_heights
from volvis.gui.tf_canvas import X_TICK_SPACING_PX, Y_TICK_SPACING_PX
from volvis.io.presets import presets_for
from volvis.model import ControlPoint, TransferFunction1D, Volume


@pytest.fixture
def editor(qtbot, doc, small_volume):
    widget = TF1DEditor(doc)
    qtbot.addWidget(widget)
    widget.resize(420, 420)
    widget.show()
    qtbot.waitExposed(widget)
    widget.set_histogram(small_volume.histogram(256)[0])
    return widget


def pixel(canvas, value: float, opacity: float) -> QPoint:
    x_axis, y_axis = canvas.axes()
    return QPointF(x_axis.to_px(value), y_axis.to_px(opacity)).toPoint()


def at_point(canvas, index: int) -> QPoint:
    return canvas.point_position(index).toPoint()


def opacity_curve(*points: tuple[float, float]) -> TransferFunction1D:
    """A white function through these ``(value, opacity)`` points."""
    return TransferFunction1D(points=tuple(ControlPoint(value=v, a=a) for v, a in points))


def record(signal) -> list:
    calls: list = []
    signal.connect(lambda *args: calls.append(args))
    return calls


def test_a_click_adds_a_point_with_the_local_colour_and_selects_it(qtbot, editor, doc):
    canvas = editor.canvas
    before = doc.settings.tf1d
    qtbot.mouseClick(canvas, Qt.MouseButton.LeftButton, pos=pixel(canvas, 100.0, 0.7))
    points = doc.settings.tf1d.points
    assert len(points) == 3
    added = points[1]
    assert added.value == pytest.approx(100.0, abs=1.0)
    assert added.a == pytest.approx(0.7, abs=0.01)
    expected = before.evaluate(np.array([added.value]))[0]
    assert (added.r, added.g, added.b) == pytest.approx(tuple(expected[:3]))
    assert canvas.selected == 1
    assert editor.value_field.value() == pytest.approx(added.value, abs=1e-3)
    assert doc.undo() and doc.settings.tf1d == before


def test_dragging_a_point_moves_it_in_one_undo_step(qtbot, editor, doc):
    canvas = editor.canvas
    doc.update(tf1d=opacity_curve((0, 0), (120, 0.5), (250, 1)))
    start = doc.settings.tf1d
    qtbot.mousePress(canvas, Qt.MouseButton.LeftButton, pos=at_point(canvas, 1))
    for value in (130, 150, 160):
        qtbot.mouseMove(canvas, pixel(canvas, value, 0.25))
    qtbot.mouseRelease(canvas, Qt.MouseButton.LeftButton, pos=pixel(canvas, 160, 0.25))
    moved = doc.settings.tf1d.points[1]
    assert moved.value == pytest.approx(160, abs=1.0) and moved.a == pytest.approx(0.25, abs=0.01)
    doc.undo()
    assert doc.settings.tf1d == start


def test_a_point_cannot_pass_its_neighbours_and_says_so(qtbot, editor, doc):
    canvas = editor.canvas
    doc.update(tf1d=opacity_curve((0, 0), (100, 0.5), (150, 0.5), (250, 1)))
    qtbot.mousePress(canvas, Qt.MouseButton.LeftButton, pos=at_point(canvas, 1))
    qtbot.mouseMove(canvas, pixel(canvas, 140, 0.5))
    assert canvas.cursor().shape() != Qt.CursorShape.ForbiddenCursor, "not there yet"
    qtbot.mouseMove(canvas, pixel(canvas, 200, 0.5))
    assert canvas.cursor().shape() == Qt.CursorShape.ForbiddenCursor
    assert "neighbour at 150" in QToolTip.text()
    qtbot.mouseRelease(canvas, Qt.MouseButton.LeftButton, pos=pixel(canvas, 200, 0.5))
    assert [p.value for p in doc.settings.tf1d.points] == [0, 150, 150, 250]
    assert canvas.cursor().shape() == Qt.CursorShape.ArrowCursor


def test_end_points_move_only_up_and_down_and_say_so(qtbot, editor, doc):
    canvas = editor.canvas
    qtbot.mousePress(canvas, Qt.MouseButton.LeftButton, pos=at_point(canvas, 1))
    qtbot.mouseMove(canvas, pixel(canvas, 200, 0.4))
    assert "only up and down" in QToolTip.text()
    qtbot.mouseRelease(canvas, Qt.MouseButton.LeftButton, pos=pixel(canvas, 200, 0.4))
    end = doc.settings.tf1d.points[-1]
    assert end.value == 250 and end.a == pytest.approx(0.4, abs=0.01)


def test_right_click_removes_an_inner_point_but_not_an_end(qtbot, editor, doc):
    canvas = editor.canvas
    qtbot.mouseClick(canvas, Qt.MouseButton.LeftButton, pos=pixel(canvas, 100, 0.7))
    assert len(doc.settings.tf1d.points) == 3
    qtbot.mouseClick(canvas, Qt.MouseButton.RightButton, pos=at_point(canvas, 1))
    assert len(doc.settings.tf1d.points) == 2
    qtbot.mouseClick(canvas, Qt.MouseButton.RightButton, pos=at_point(canvas, 0))
    assert len(doc.settings.tf1d.points) == 2


def test_delete_removes_the_selected_point(qtbot, editor, doc):
    canvas = editor.canvas
    qtbot.mouseClick(canvas, Qt.MouseButton.LeftButton, pos=pixel(canvas, 60, 0.2))
    assert canvas.selected == 1
    qtbot.keyClick(canvas, Qt.Key.Key_Delete)
    assert len(doc.settings.tf1d.points) == 2 and canvas.selected == -1


def test_a_double_click_picks_the_colour(qtbot, editor, doc, monkeypatch):
    monkeypatch.setattr(
        QColorDialog, "getColor", staticmethod(lambda *args, **kwargs: QColor(255, 0, 0))
    )
    canvas = editor.canvas
    qtbot.mouseDClick(canvas, Qt.MouseButton.LeftButton, pos=at_point(canvas, 1))
    end = doc.settings.tf1d.points[-1]
    assert (end.r, end.g, end.b) == (1.0, 0.0, 0.0)
    assert editor.colour_button.colour == (1.0, 0.0, 0.0)


def test_the_fields_edit_the_selected_point(qtbot, editor, doc):
    qtbot.mouseClick(editor.canvas, Qt.MouseButton.LeftButton, pos=pixel(editor.canvas, 100, 0.5))
    editor.value_field.setValue(80.0)
    editor.opacity_field.setValue(0.9)
    point = doc.settings.tf1d.points[1]
    assert (point.value, point.a) == (80.0, 0.9)


def test_a_scene_change_updates_the_editor_without_feeding_back(qtbot, editor, doc):
    qtbot.mouseClick(editor.canvas, Qt.MouseButton.LeftButton, pos=pixel(editor.canvas, 100, 0.5))
    changes = record(doc.settings_changed)
    new = TransferFunction1D(
        points=(
            ControlPoint(value=0, a=0),
            ControlPoint(value=42, a=0.33, r=0.2),
            ControlPoint(value=250, a=1),
        )
    )
    doc.update(tf1d=new)
    assert len(changes) == 1
    assert editor.canvas.function == new
    assert editor.value_field.value() == pytest.approx(
        42
    ) and editor.opacity_field.value() == pytest.approx(0.33)
    doc.undo()
    assert len(changes) == 2
    assert editor.canvas.function == doc.settings.tf1d


def test_presets_and_reset(qtbot, editor, doc, small_volume):
    names = [editor.preset_box.itemText(i) for i in range(editor.preset_box.count())]
    assert "Grey ramp" in names and not any(name.startswith("CT") for name in names)
    index = names.index("Automatic (from the histogram)")
    editor.preset_box.activated.emit(index)
    assert len(doc.settings.tf1d.points) > 2
    editor.reset_button.click()
    assert doc.settings.tf1d == TransferFunction1D.ramp(*small_volume.value_range)


def test_ct_presets_appear_for_hounsfield_data():
    data = np.linspace(-1000, 2000, 4 * 4 * 4).reshape(4, 4, 4).astype(np.int16)
    volume = Volume(data)
    presets = {preset.name: preset for preset in presets_for(volume)}
    assert {"CT: skin", "CT: bone"} <= set(presets)
    bone = transfer_function(presets["CT: bone"], volume)
    assert bone.points[0].value == -1000 and bone.points[-1].value == 2000
    assert bone.evaluate(np.array([0.0]))[0, 3] == 0.0
    assert bone.evaluate(np.array([1000.0]))[0, 3] == pytest.approx(0.9)


def test_histogram_scales():
    counts = np.array([1000, 10, 100, 0])
    assert histogram_heights(counts, True)[0] == 1.0
    linear = histogram_heights(counts, False)
    assert linear[2] == 1.0 and linear[1] == pytest.approx(0.1) and linear[3] == 0.0


def test_the_log_box_switches_the_histogram_scale(qtbot, editor):
    editor.log_box.setChecked(False)
    assert not editor.canvas.log_scale


def test_the_canvas_draws_the_curve_over_a_dark_plot(qtbot, editor):
    canvas = editor.canvas
    image = canvas.grab().toImage()
    off_curve = pixel(canvas, 60.0, 0.9)
    on_curve = pixel(canvas, 125.0, 0.5)
    assert image.pixelColor(off_curve).value() < 150
    assert max(image.pixelColor(on_curve + QPoint(0, dy)).value() for dy in (-1, 0, 1)) > 200


def test_the_axes_have_ticks_labels_and_units(qtbot, editor, doc):
    canvas = editor.canvas
    x_axis, y_axis = canvas.axes()
    assert y_axis.ticks(Y_TICK_SPACING_PX) == [0.0, 0.5, 1.0]
    ticks = x_axis.ticks(X_TICK_SPACING_PX)
    steps = np.diff(ticks)
    assert len(ticks) >= 3 and np.allclose(steps, steps[0]) and ticks[0] % steps[0] == 0
    assert steps[0] / (x_axis.high - x_axis.low) * (x_axis.end_px - x_axis.start_px) >= 64
    assert canvas.captions() == ("value", "opacity")
    image = canvas.grab().toImage()
    background = image.pixelColor(2, 2)

    def inked(opacity: float) -> bool:
        """Whether anything is drawn in the left margin at this opacity's height."""
        y = round(y_axis.to_px(opacity))
        return any(
            image.pixelColor(x, y + dy) != background
            for x in range(20, int(MARGINS[0]) - 6)
            for dy in range(-3, 4)
        )

    assert inked(0.5) and inked(1.0) and not inked(0.25)
    doc.open(hounsfield_volume(), doc.reference)
    assert canvas.captions() == ("value (HU)", "opacity")


def test_the_colour_strip_shows_the_colour_even_where_it_is_transparent(qtbot, editor, doc):
    red = tuple(ControlPoint(value=v, r=1.0, g=0.0, b=0.0, a=a) for v, a in ((0, 0), (250, 1)))
    doc.update(tf1d=TransferFunction1D(points=red))
    bar = editor.colour_bar
    image = bar.grab().toImage()
    rect = bar.bar_rect()
    left = round(rect.left() + 0.1 * rect.width())
    top, bottom = round(rect.top() + rect.height() / 4), round(rect.bottom() - rect.height() / 4)
    assert image.pixelColor(left, top) == QColor(255, 0, 0), "the colour, opaque, on top"
    below = image.pixelColor(left, bottom)
    assert below.red() - below.green() < 40, "mostly the checkerboard where almost transparent"
    right = round(rect.right() - 3)
    end = image.pixelColor(right, bottom)
    assert end.red() > 245 and end.green() < 10, "opaque red at the top end"


def box_names(editor) -> list[str]:
    return [editor.preset_box.itemText(i) for i in range(editor.preset_box.count())]


def hounsfield_volume() -> Volume:
    return Volume(np.linspace(-1000, 2000, 6**3).reshape(6, 6, 6).astype(np.float32), name="ct")


def test_a_ct_preset_sets_the_tf_and_shading_in_one_undo_step(qtbot, editor, doc):
    volume = hounsfield_volume()
    doc.open(volume, doc.reference, doc.settings.model_copy())
    before = doc.settings
    editor.preset_box.activated.emit(box_names(editor).index("CT: bone"))
    assert doc.settings.shading.enabled and doc.settings.tf1d.points[0].value == -1000
    assert editor.preset_box.currentIndex() == -1, "the box goes back to its prompt"
    assert doc.undo() and doc.settings == before


def test_save_as_preset_lists_the_saved_preset(qtbot, editor, doc, monkeypatch, private_config):
    from PySide6.QtWidgets import QInputDialog

    monkeypatch.setattr(QInputDialog, "getText", staticmethod(lambda *a, **k: ("mine", True)))
    doc.update(tf1d=opacity_curve((0, 0), (90, 0.4), (250, 1)))
    editor.save_preset_button.click()
    assert (private_config / "volvis" / "presets" / "mine.json").is_file()
    assert "mine" in box_names(editor)
    doc.update(tf1d=TransferFunction1D.ramp(0, 250))
    editor.preset_box.activated.emit(box_names(editor).index("mine"))
    assert doc.settings.tf1d.points[1].value == 90


def test_a_hostile_preset_name_is_refused_in_a_message_box(qtbot, editor, monkeypatch):
    from PySide6.QtWidgets import QInputDialog, QMessageBox

    shown: list[str] = []
    monkeypatch.setattr(QInputDialog, "getText", staticmethod(lambda *a, **k: ("../x", True)))
    monkeypatch.setattr(
        QMessageBox, "critical", staticmethod(lambda _p, _t, text: shown.append(text))
    )
    editor.save_preset_button.click()
    assert len(shown) == 1 and "cannot be a file name" in shown[0]
    assert "../x" not in box_names(editor)


def test_the_selected_points_fields_clear_when_another_volume_loads(qtbot, editor, doc):
    qtbot.mouseClick(editor.canvas, Qt.MouseButton.LeftButton, pos=pixel(editor.canvas, 100, 0.5))
    assert editor.value_field.text()
    doc.open(hounsfield_volume(), doc.reference)
    assert editor.canvas.selected == -1
    assert editor.value_field.text() == "" and editor.opacity_field.text() == ""
    assert not editor.value_field.isEnabled()
    qtbot.mouseClick(editor.canvas, Qt.MouseButton.LeftButton, pos=at_point(editor.canvas, 0))
    assert editor.value_field.value() == pytest.approx(-1000) and editor.value_field.text()


def test_a_click_adds_no_point_beyond_the_limit(qtbot, editor, doc):
    from volvis.model.transfer import MAX_CONTROL_POINTS

    values = np.linspace(0.0, 250.0, MAX_CONTROL_POINTS)
    doc.update(tf1d=opacity_curve(*((float(v), 0.5) for v in values)))
    full = doc.settings.tf1d
    qtbot.mouseClick(editor.canvas, Qt.MouseButton.LeftButton, pos=pixel(editor.canvas, 101.3, 0.9))
    assert doc.settings.tf1d == full
