"""The slice views: the crosshair (clicks, the wheel, the 3-D view's probe), the grey window
and clipping planes dragged in a view, what a view paints, and the layout in the main window."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("PySide6")

from PySide6.QtCore import QPoint, QPointF, Qt
from PySide6.QtGui import QColor
from tests.gui.test_small_things import turn_wheel

from volvis.document import Document
from volvis.gui.help import KeyboardDialog
from volvis.gui.main_window import MainWindow
from volvis.gui.overlays import AXIS_COLOURS
from volvis.gui.render_view import GESTURES
from volvis.gui.slice_views import SLICE_GESTURES, SliceViews
from volvis.interaction.slices import dragged_window, grey_levels, physical_position
from volvis.model import RenderSettings, Volume
from volvis.model.scene import VolumeReference
from volvis.model.settings import Clip, ClipPlane, GreyWindow, ImageSettings
from volvis.render.probe import Probe

#: 6 × 4 × 5 voxels (x, y, z), x 0.5 mm apart from 10 mm, y 2 mm from −5 mm, z 1 mm from 0.
SHAPE_ZYX, SPACING, ORIGIN = (5, 4, 6), (0.5, 2.0, 1.0), (10.0, -5.0, 0.0)
#: x to the patient's left, y posterior, z superior: the axial view cuts z, with x to the right.
AXIAL_SCAN = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


def phantom(shape_zyx=SHAPE_ZYX) -> Volume:
    """Every voxel's value tells where it is: ``100 z + 10 y + x``; an axial scan."""
    z, y, x = np.indices(shape_zyx)
    data = (100 * z + 10 * y + x).astype(np.float32)
    metadata = {"spacing_unit": "mm", "patient_axes": [list(row) for row in AXIAL_SCAN]}
    return Volume(data, SPACING, ORIGIN, metadata=metadata)


def open_volume(document: Document, volume: Volume) -> None:
    settings = RenderSettings.for_volume(volume, image=ImageSettings(width=48, height=40))
    document.open(volume, VolumeReference(demo=True, sha256=volume.sha256), settings)


@pytest.fixture
def volume() -> Volume:
    return phantom()


@pytest.fixture
def still_doc(volume) -> Document:
    """A document on the phantom whose clock stands still (a drag is always one undo step)."""
    document = Document(clock=lambda: 0.0)
    open_volume(document, volume)
    return document


@pytest.fixture
def views(qtbot, still_doc) -> SliceViews:
    widget = SliceViews(still_doc)
    qtbot.addWidget(widget)
    widget.resize(320, 960)
    widget.show()
    qtbot.waitExposed(widget)
    return widget


def slice_indices(views: SliceViews) -> list[int]:
    return [view.slice_index for view in views.views]


def point_of(view, index_xyz) -> QPoint:
    """The widget pixel (rounded) of voxel ``index_xyz`` in ``view``."""
    x, y = view.screen().screen_point(np.asarray(index_xyz, dtype=np.float64))
    return QPoint(round(x), round(y))


def physical(index_xyz) -> tuple[float, ...]:
    return tuple(float(i * s + o) for i, s, o in zip(index_xyz, SPACING, ORIGIN, strict=True))


def drag(qtbot, view, button, start: QPoint, moves: list[QPoint]) -> None:
    qtbot.mousePress(view, button, pos=start)
    for point in moves:
        qtbot.mouseMove(view, point)
    qtbot.mouseRelease(view, button, pos=moves[-1])


def colour_near(image, x: int, y: int, colour: QColor, reach: int = 1) -> bool:
    """Whether a pixel within ``reach`` of (x, y) has ``colour``'s RGB."""
    return any(
        image.pixelColor(x + dx, y + dy).rgb() == colour.rgb()
        for dx in range(-reach, reach + 1)
        for dy in range(-reach, reach + 1)
    )


# -- the crosshair ----------------------------------------------------------------------------


def test_the_views_start_at_the_volume_centre_with_the_patient_views(views):
    assert [view.orientation.name for view in views.views] == ["axial", "coronal", "sagittal"]
    assert views.crosshair_xyz == pytest.approx((11.25, -2.0, 2.0))  # last indices (5, 3, 4) / 2
    assert slice_indices(views) == [2, 2, 2]  # z 2; y 1.5 and x 2.5 round to even


def test_clicking_in_the_axial_view_moves_the_crosshair_and_the_other_views_slices(qtbot, views):
    axial = views.views[0]
    qtbot.mouseClick(axial, Qt.MouseButton.LeftButton, pos=point_of(axial, (4, 1, 2)))
    assert views.crosshair_xyz == pytest.approx(physical((4, 1, 2)))
    assert slice_indices(views) == [2, 1, 4]  # axial stays at z 2; coronal y 1; sagittal x 4
    coronal = views.views[1]
    qtbot.mouseClick(coronal, Qt.MouseButton.LeftButton, pos=point_of(coronal, (0, 1, 3)))
    assert slice_indices(views) == [3, 1, 0]


def test_dragging_the_crosshair_follows_the_pointer(qtbot, views):
    axial = views.views[0]
    start, end = point_of(axial, (1, 1, 2)), point_of(axial, (5, 0, 2))
    drag(qtbot, axial, Qt.MouseButton.LeftButton, start, [point_of(axial, (3, 2, 2)), end])
    assert slice_indices(views) == [2, 0, 5]


def test_the_wheel_scrolls_one_slice_per_notch_and_ten_with_shift(views, still_doc):
    axial, coronal, _ = views.views
    turn_wheel(axial, 1)
    assert slice_indices(views) == [3, 2, 2]
    assert views.crosshair_xyz[2] == pytest.approx(3.0)
    turn_wheel(axial, -2)
    assert slice_indices(views) == [1, 2, 2]
    turn_wheel(coronal, 1, Qt.KeyboardModifier.ShiftModifier)
    assert slice_indices(views) == [1, 3, 2]  # stopped at the last slice (y 3)
    open_volume(still_doc, phantom((30, 4, 6)))
    assert slice_indices(views)[0] == 14  # z 29 / 2 = 14.5, to even
    turn_wheel(axial, 1, Qt.KeyboardModifier.ShiftModifier)
    assert slice_indices(views) == [24, 2, 2]


def test_a_probe_with_a_position_moves_the_crosshair_and_one_without_does_not(views):
    views.follow_probe(Probe("surface", 120.0, (4.0, 3.0, 1.0), physical((4, 3, 1)), None))
    assert views.crosshair_xyz == pytest.approx(physical((4, 3, 1)))
    assert slice_indices(views) == [1, 3, 4]
    views.follow_probe(Probe("mean", 50.0, None, None, None))
    views.follow_probe(None)
    assert slice_indices(views) == [1, 3, 4]


def test_another_volume_resets_the_crosshair_to_its_centre(views, still_doc):
    views.set_crosshair(physical((0, 0, 0)))
    open_volume(still_doc, phantom((3, 3, 3)))
    assert views.crosshair_xyz == pytest.approx(physical((1, 1, 1)))
    assert slice_indices(views) == [1, 1, 1]


# -- what a view paints -------------------------------------------------------------------------


def test_a_view_paints_the_voxels_grey_where_they_map_and_the_crosshair_in_the_views_colours(
    qtbot, views, still_doc
):
    still_doc.update(window=GreyWindow(low=0.0, high=600.0))
    views.set_crosshair(physical((1, 2, 3)))
    axial = views.views[0]
    image = axial.grab().toImage()
    assert image.width() == axial.width()  # device pixel ratio 1 offscreen
    for voxel in [(4, 0, 3), (0, 3, 3), (5, 1, 3)]:  # away from the crosshair's lines
        point = point_of(axial, voxel)
        grey = int(grey_levels(np.array([100 * 3 + 10 * voxel[1] + voxel[0]]), (0, 600))[0])
        assert image.pixelColor(point).getRgb()[:3] == (grey, grey, grey)
    across, down = point_of(axial, (1, 2, 3)).x(), point_of(axial, (1, 2, 3)).y()
    sagittal_colour, coronal_colour = QColor(AXIS_COLOURS[0]), QColor(AXIS_COLOURS[1])
    assert colour_near(image, across, point_of(axial, (1, 0, 3)).y(), sagittal_colour)
    assert colour_near(image, point_of(axial, (4, 2, 3)).x(), down, coronal_colour)


def test_without_a_volume_the_views_show_a_hint(qtbot):
    views = SliceViews(Document())
    qtbot.addWidget(views)
    views.resize(200, 400)
    views.show()
    assert views.crosshair_xyz is None and all(view.slice_index is None for view in views.views)
    assert all(view.orientation is None and view.screen() is None for view in views.views)
    assert not views.views[0].grab().isNull()  # paints the hint


# -- the grey window --------------------------------------------------------------------------


def test_a_right_drag_changes_the_window_in_one_undo_step(qtbot, views, still_doc, volume):
    before = still_doc.settings.window
    start = before.resolve(volume.value_range)
    coronal = views.views[1]
    pressed = coronal.rect().center()
    moves = [pressed + QPoint(20, 0), pressed + QPoint(40, -30)]
    drag(qtbot, coronal, Qt.MouseButton.RightButton, pressed, moves)
    low, high = dragged_window(start, (40.0, -30.0), volume.value_range)
    assert (still_doc.settings.window.low, still_doc.settings.window.high) == pytest.approx(
        (low, high)
    )
    assert high - low > start[1] - start[0] and (low + high) / 2 > sum(start) / 2
    assert still_doc.undo() and still_doc.settings.window == before
    assert not still_doc.can_undo


# -- clipping planes --------------------------------------------------------------------------


@pytest.fixture
def planed(still_doc) -> ClipPlane:
    """A plane through x index 2, keeping the patient's right (the half its normal, L, points
    away from)."""
    plane = ClipPlane(point_xyz=physical((2, 0, 0)), normal_xyz=(1.0, 0.0, 0.0))
    still_doc.update(clip=Clip(planes=(plane,)))
    still_doc.end_gesture()
    return plane


def test_dragging_a_planes_line_moves_it_along_its_normal_in_one_undo_step(
    qtbot, views, still_doc, planed
):
    axial = views.views[0]
    screen = axial.screen()
    grab = point_of(axial, (2, 3, 2))
    assert axial.plane_at(QPointF(grab + QPoint(5, 0))) == 0
    moved_px = 3 * round(screen.width_px / screen.columns)  # about 3 voxels to the right (L)
    drag(qtbot, axial, Qt.MouseButton.LeftButton, grab, [grab + QPoint(moved_px, 0)])
    distance_mm = moved_px * screen.columns * SPACING[0] / screen.width_px
    moved = still_doc.settings.clip.planes[0]
    x, y, z = planed.point_xyz
    assert moved.point_xyz == pytest.approx((x + distance_mm, y, z))
    assert moved.normal_xyz == planed.normal_xyz
    assert views.crosshair_xyz == pytest.approx((11.25, -2.0, 2.0))  # the crosshair stayed
    assert still_doc.undo() and still_doc.settings.clip.planes == (planed,)
    assert still_doc.can_undo and still_doc.undo_sections == ("clip",)  # the plane's adding


def test_a_press_away_from_the_line_moves_the_crosshair_not_the_plane(qtbot, views, planed):
    axial = views.views[0]
    assert axial.plane_at(QPointF(point_of(axial, (4, 1, 2)))) is None
    qtbot.mouseClick(axial, Qt.MouseButton.LeftButton, pos=point_of(axial, (4, 1, 2)))
    assert slice_indices(views) == [2, 1, 4]


def test_the_cursor_changes_over_a_planes_line(qtbot, views, planed):
    axial = views.views[0]
    qtbot.mouseMove(axial, point_of(axial, (2, 2, 2)) + QPoint(3, 0))
    assert axial.cursor().shape() == Qt.CursorShape.SizeAllCursor
    qtbot.mouseMove(axial, point_of(axial, (5, 2, 2)))
    assert axial.cursor().shape() == Qt.CursorShape.CrossCursor


def test_a_plane_parallel_to_a_view_has_no_line_there(views, planed):
    lines = [len(view.plane_lines(view.screen())) for view in views.views]
    assert lines == [1, 1, 0]  # the sagittal view is parallel to the plane x = const


# -- the main window --------------------------------------------------------------------------


def test_the_layout_toggle_shows_the_views_beside_the_3d_view_and_persists(
    qtbot, shown_window, preferences
):
    window = shown_window
    action = window.slice_views_action
    assert not action.isChecked() and not window.slice_views.isVisible()
    assert action.shortcut().toString() == "Ctrl+L"
    action.trigger()
    assert window.slice_views.isVisible() and preferences.value("slice_views", type=bool)
    total = window.view.width() + window.slice_views.width()
    assert window.slice_views.width() == pytest.approx(total / 3, abs=0.05 * total)
    document = window.document
    qtbot.waitUntil(lambda: document.settings.image.width == window.view.size_px()[0])
    again = MainWindow(preferences)
    qtbot.addWidget(again)
    again.show()
    assert again.slice_views_action.isChecked() and again.slice_views.isVisible()
    again.slice_views_action.trigger()
    assert not again.slice_views.isVisible()
    assert not preferences.value("slice_views", type=bool)


def test_the_windows_probe_moves_the_crosshair(shown_window):
    views = shown_window.slice_views
    point = tuple(physical_position(shown_window.document.volume, (3.2, 7.0, 10.8)))
    shown_window.probe.probed.emit(Probe("maximum", 1.0, None, point, None), "Maximum: 1")
    assert views.crosshair_xyz == pytest.approx(point)
    assert slice_indices(views) == [11, 7, 3]  # the views along z, y and x


def test_the_help_lists_the_slice_views_gestures(qtbot):
    rows = KeyboardDialog([], GESTURES, slice_gestures=SLICE_GESTURES).rows()
    assert ("Slice views: Right drag", SLICE_GESTURES[2][1]) in rows
    assert len(rows) == len(GESTURES) + len(SLICE_GESTURES)
