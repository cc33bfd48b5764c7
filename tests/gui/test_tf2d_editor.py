"""The 2-D transfer-function editor: every triangle handle drags its parameter."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("PySide6")

from PySide6.QtCore import QPoint, QPointF, Qt
from tests.gui.test_small_things import turn_wheel

from volvis.gui.plot import plot_area
from volvis.gui.stats import compute_stats
from volvis.gui.tf2d_editor import ZOOM_PER_NOTCH, Handle, TF2DEditor, adjusted
from volvis.model import TransferFunction2D, TriangleWidget, Volume


@pytest.fixture
def editor(qtbot, doc, small_volume):
    widget = TF2DEditor(doc)
    qtbot.addWidget(widget)
    widget.resize(460, 560)
    widget.show()
    qtbot.waitExposed(widget)
    widget.set_stats(compute_stats(small_volume))
    return widget


@pytest.fixture
def triangle(doc, small_volume):
    """One widget well inside the plot, with distinct gradient handles."""
    g_top = small_volume.max_gradient
    widget = TriangleWidget(
        intensity=120.0,
        radius=40.0,
        opacity=0.5,
        g_base=0.1 * g_top,
        g_min=0.3 * g_top,
        g_max=0.7 * g_top,
    )
    doc.update(tf2d=TransferFunction2D(widgets=(widget,)))
    return widget


def pixel(canvas, value: float, gradient: float) -> QPoint:
    x_axis, y_axis = canvas.axes()
    return QPointF(x_axis.to_px(value), y_axis.to_px(gradient)).toPoint()


def handle_pixel(canvas, handle: Handle, index: int = 0) -> QPoint:
    return canvas.handle_positions(canvas.function.widgets[index])[handle].toPoint()


def drag(qtbot, canvas, start: QPoint, end: QPoint) -> None:
    qtbot.mousePress(canvas, Qt.MouseButton.LeftButton, pos=start)
    middle = QPoint((start.x() + end.x()) // 2, (start.y() + end.y()) // 2)
    qtbot.mouseMove(canvas, middle)
    qtbot.mouseMove(canvas, end)
    qtbot.mouseRelease(canvas, Qt.MouseButton.LeftButton, pos=end)


def value_step(canvas) -> float:
    x_axis, _ = canvas.axes()
    return (x_axis.high - x_axis.low) / (x_axis.end_px - x_axis.start_px)


def gradient_step(canvas) -> float:
    _, y_axis = canvas.axes()
    return y_axis.high / (y_axis.start_px - y_axis.end_px)


def test_dragging_the_apex_sideways_moves_the_intensity_only(qtbot, editor, doc, triangle):
    canvas = editor.canvas
    start = handle_pixel(canvas, Handle.APEX)
    drag(qtbot, canvas, start, start + QPoint(40, -25))
    moved = doc.settings.tf2d.widgets[0]
    assert moved.intensity == pytest.approx(
        120.0 + 40 * value_step(canvas), abs=1.5 * value_step(canvas)
    )
    assert (moved.radius, moved.g_base, moved.g_min, moved.g_max) == (
        triangle.radius,
        triangle.g_base,
        triangle.g_min,
        triangle.g_max,
    )
    doc.undo()
    assert doc.settings.tf2d.widgets[0] == triangle


@pytest.mark.parametrize("handle, direction", [(Handle.RIGHT, 1), (Handle.LEFT, -1)])
def test_dragging_a_top_corner_sets_the_radius(qtbot, editor, doc, triangle, handle, direction):
    canvas = editor.canvas
    start = handle_pixel(canvas, handle)
    drag(qtbot, canvas, start, start + QPoint(direction * 30, 10))
    resized = doc.settings.tf2d.widgets[0]
    assert resized.radius == pytest.approx(
        40.0 + 30 * value_step(canvas), abs=1.5 * value_step(canvas)
    )
    assert resized.intensity == triangle.intensity and resized.g_max == triangle.g_max


@pytest.mark.parametrize("handle", [Handle.G_BASE, Handle.G_MIN, Handle.G_MAX])
def test_dragging_a_gradient_handle_sets_its_magnitude(qtbot, editor, doc, triangle, handle):
    canvas = editor.canvas
    start = handle_pixel(canvas, handle)
    drag(qtbot, canvas, start, start + QPoint(5, -12))
    changed = doc.settings.tf2d.widgets[0]
    before = getattr(triangle, handle.value)
    assert getattr(changed, handle.value) == pytest.approx(
        before + 12 * gradient_step(canvas), abs=1.5 * gradient_step(canvas)
    )
    others = {"g_base", "g_min", "g_max"} - {handle.value}
    assert all(getattr(changed, name) == getattr(triangle, name) for name in others)
    assert changed.intensity == triangle.intensity and changed.radius == triangle.radius


def test_dragging_the_body_shifts_the_triangle(qtbot, editor, doc, triangle):
    canvas = editor.canvas
    inside = pixel(canvas, 120.0, 0.6 * triangle.g_max)
    drag(qtbot, canvas, inside, inside + QPoint(-20, 0))
    assert doc.settings.tf2d.widgets[0].intensity == pytest.approx(
        120.0 - 20 * value_step(canvas), abs=1.5 * value_step(canvas)
    )


def test_g_min_wins_where_it_sits_on_g_base(qtbot, editor, doc, small_volume):
    template = doc.settings.tf2d.widgets[0]
    assert template.g_base == template.g_min == 0.0
    canvas = editor.canvas
    start = handle_pixel(canvas, Handle.G_MIN)
    drag(qtbot, canvas, start, start + QPoint(0, -30))
    changed = doc.settings.tf2d.widgets[0]
    assert changed.g_min > 0.0 and changed.g_base == 0.0


def test_gradient_edits_push_their_neighbours_to_stay_ordered(triangle):
    raised = adjusted(triangle, "g_base", triangle.g_max * 0.9)
    assert raised.g_min == raised.g_base == pytest.approx(triangle.g_max * 0.9)
    lowered = adjusted(triangle, "g_min", 0.0)
    assert lowered.g_base == lowered.g_min == 0.0
    squashed = adjusted(triangle, "g_max", 0.0, min_step=0.01)
    assert squashed.g_max == triangle.g_min
    assert adjusted(triangle, "radius", -5.0, min_step=0.5).radius == 0.5


def test_add_select_and_remove_widgets(qtbot, editor, doc, triangle):
    editor.add_button.click()
    assert len(doc.settings.tf2d.widgets) == 2 and editor.canvas.selected == 1
    assert editor.widget_box.count() == 2 and editor.widget_box.currentIndex() == 1
    editor.widget_box.activated.emit(0)
    assert editor.canvas.selected == 0
    assert editor.fields["intensity"].value() == pytest.approx(120.0)
    editor.remove_button.click()
    assert doc.settings.tf2d.widgets[0].intensity != 120.0
    assert len(doc.settings.tf2d.widgets) == 1


def test_a_click_on_a_widget_selects_it(qtbot, editor, doc, triangle):
    editor.add_button.click()
    qtbot.mouseClick(
        editor.canvas, Qt.MouseButton.LeftButton, pos=handle_pixel(editor.canvas, Handle.APEX, 0)
    )
    assert editor.canvas.selected == 0


def test_the_fields_edit_the_selected_widget(qtbot, editor, doc, triangle):
    editor.fields["opacity"].setValue(0.8)
    editor.fields["g_min"].setValue(triangle.g_max * 2)
    widget = doc.settings.tf2d.widgets[0]
    assert widget.opacity == 0.8
    assert widget.g_min == pytest.approx(triangle.g_max, abs=1e-3)
    assert editor.fields["g_min"].value() == pytest.approx(widget.g_min, abs=1e-3)


def test_a_scene_change_updates_the_editor_without_feeding_back(qtbot, editor, doc, triangle):
    changes = []
    doc.settings_changed.connect(lambda *args: changes.append(args))
    other = triangle.model_copy(update={"intensity": 77.0, "opacity": 0.25})
    doc.update(tf2d=TransferFunction2D(widgets=(other,)))
    assert len(changes) == 1
    assert editor.canvas.function.widgets[0] == other
    assert editor.fields["intensity"].value() == pytest.approx(77.0)
    assert editor.fields["opacity"].value() == pytest.approx(0.25)


def test_delete_removes_the_selected_widget(qtbot, editor, doc, triangle):
    qtbot.mouseClick(
        editor.canvas, Qt.MouseButton.LeftButton, pos=handle_pixel(editor.canvas, Handle.APEX)
    )
    qtbot.keyClick(editor.canvas, Qt.Key.Key_Delete)
    assert doc.settings.tf2d.widgets == ()
    assert not editor.fields["intensity"].isEnabled()


def test_automatic_and_reset(qtbot, editor, doc, small_volume):
    editor.auto_button.click()
    assert len(doc.settings.tf2d.widgets) >= 1
    editor.reset_button.click()
    template = TriangleWidget.template(small_volume.value_range[1], small_volume.max_gradient)
    assert doc.settings.tf2d.widgets == (template,)


def test_the_histogram_image_puts_low_gradients_at_the_bottom():
    from volvis.gui.tf2d_editor import histogram_image

    counts = np.zeros((4, 3), np.int64)
    counts[0, 1] = 1000
    counts[3, 2] = 10
    image = histogram_image(counts)
    assert image.shape == (4, 3) and image.dtype == np.uint8
    assert image[3, 1] == 255 and image[0, 2] > 0
    assert image[1:3].max() == 0


def gradient_triangle(volume, intensity: float, radius: float, *fractions: float) -> TriangleWidget:
    """A widget with g_base, g_min and g_max at these fractions of the largest gradient."""
    g_base, g_min, g_max = (f * volume.max_gradient for f in fractions)
    return TriangleWidget(
        intensity=intensity, radius=radius, opacity=1.0, g_base=g_base, g_min=g_min, g_max=g_max
    )


@pytest.mark.parametrize(
    "shape, zoom",
    [
        ((235.0, 15.0, 0.1, 0.3, 0.7), 1.0),  # at the right edge: the rail goes left
        ((125.0, 125.0, 0.1, 0.3, 0.7), 1.0),  # as wide as the range: no room beside it
        ((120.0, 40.0, 0.10, 0.11, 0.13), 1.0),  # handles close together: labels apart
        ((120.0, 40.0, 0.0, 0.5, 1.0), 4.0),  # g_max above the zoomed axis
    ],
)
def test_every_handle_and_label_stays_inside_the_widget(editor, doc, small_volume, shape, zoom):
    doc.update(tf2d=TransferFunction2D(widgets=(gradient_triangle(small_volume, *shape),)))
    canvas = editor.canvas
    canvas.set_gradient_top(canvas.full_gradient_top() / zoom)
    area = plot_area(canvas.width(), canvas.height())
    widget = canvas.function.widgets[0]
    for handle, position in canvas.handle_positions(widget).items():
        assert area.adjusted(-0.5, -0.5, 0.5, 0.5).contains(position), handle
        assert canvas.rect().adjusted(6, 6, -6, -6).contains(position.toPoint()), handle
    labels = [rect for rect, _text in canvas.label_rects(widget)]
    assert labels
    for index, rect in enumerate(labels):
        assert area.contains(rect), rect
        assert not any(rect.intersects(other) for other in labels[index + 1 :])


def test_the_rail_labels_name_coinciding_handles_once(editor, doc, small_volume):
    doc.update(
        tf2d=TransferFunction2D(widgets=(gradient_triangle(small_volume, 120, 40, 0, 0, 1),))
    )
    canvas = editor.canvas
    assert [text for _rect, text in canvas.label_rects(canvas.function.widgets[0])] == [
        "max",
        "base = min",
    ]


def test_ctrl_wheel_and_the_field_zoom_the_gradient_axis(qtbot, editor, doc, triangle):
    canvas = editor.canvas
    full = canvas.full_gradient_top()
    assert canvas.axes()[1].high == full
    assert editor.gradient_top_field.value() == pytest.approx(full, abs=1e-3)
    assert not turn_wheel(canvas), "a plain wheel turn passes on"
    assert canvas.axes()[1].high == full
    assert turn_wheel(canvas, 2, Qt.KeyboardModifier.ControlModifier)
    assert canvas.axes()[1].high == pytest.approx(full / ZOOM_PER_NOTCH**2)
    assert editor.gradient_top_field.value() == pytest.approx(full / ZOOM_PER_NOTCH**2, abs=1e-3)
    editor.gradient_top_field.setValue(full / 4)
    assert canvas.axes()[1].high == pytest.approx(full / 4, abs=1e-3)
    editor.full_range_button.click()
    assert canvas.axes()[1].high == full
    canvas.set_gradient_top(full / 8)
    doc.open(Volume(np.asarray(doc.volume.data) // 2, name="half"), doc.reference)
    assert canvas.gradient_top() == canvas.full_gradient_top(), "another volume: the full range"


def test_a_zoomed_widget_is_cut_off_at_the_plot(qtbot, editor, doc, small_volume):
    doc.update(
        tf2d=TransferFunction2D(widgets=(gradient_triangle(small_volume, 120, 40, 0, 0.5, 1),))
    )
    canvas = editor.canvas
    canvas.set_gradient_top(canvas.full_gradient_top() / 4)
    image = canvas.grab().toImage()
    area = plot_area(canvas.width(), canvas.height())
    x = round(canvas.axes()[0].to_px(120.0))
    assert image.pixelColor(x, round(area.top()) + 3) != image.pixelColor(2, 2), "drawn inside"
    assert image.pixelColor(x, round(area.top()) - 3) == image.pixelColor(2, 2), "not above"


def test_the_axes_name_their_units(editor, doc):
    assert editor.canvas.captions() == ("value", "|∇f| (value/voxel)")
    ticks = editor.canvas.axes()[1].ticks(90.0)
    assert ticks[0] == 0.0 and len(ticks) >= 2


def test_a_zoomed_top_corner_follows_the_pointer(qtbot, editor, doc, small_volume):
    doc.update(
        tf2d=TransferFunction2D(widgets=(gradient_triangle(small_volume, 120, 40, 0, 0, 1),))
    )
    canvas = editor.canvas
    canvas.set_gradient_top(canvas.full_gradient_top() / 4)
    start = handle_pixel(canvas, Handle.RIGHT)
    assert start.y() == round(plot_area(canvas.width(), canvas.height()).top())
    drag(qtbot, canvas, start, start + QPoint(20, 0))
    assert handle_pixel(canvas, Handle.RIGHT).x() == pytest.approx(start.x() + 20, abs=1)
    assert doc.settings.tf2d.widgets[0].g_max == small_volume.max_gradient


def test_no_widget_is_added_beyond_the_limit(qtbot, editor, doc, triangle):
    from volvis.model.transfer import MAX_WIDGETS, TransferFunction2D

    doc.update(tf2d=TransferFunction2D(widgets=(triangle,) * (MAX_WIDGETS - 1)))
    editor.add_button.click()
    assert len(doc.settings.tf2d.widgets) == MAX_WIDGETS
    assert not editor.add_button.isEnabled()
    editor.add_widget()
    assert len(doc.settings.tf2d.widgets) == MAX_WIDGETS
