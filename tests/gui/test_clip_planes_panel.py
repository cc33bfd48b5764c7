"""The clipping planes: their section in the Volume panel, their outlines over the view, and
moving and turning the selected plane by dragging in the view."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("PySide6")

from PySide6.QtCore import QPoint, Qt
from tests.gui.test_crop_box_panel import (
    ORIGIN,
    PLAIN,
    SHAPE_ZYX,
    SPACING,
    frame_interior,
    grabbed,
    open_volume,
    plain_view,
    projection_of,
    still_document,
)

from volvis.document import Document
from volvis.gui.clip_planes import (
    all_planes,
    drag_distance,
    index_points,
    moved_plane,
    normal_tick,
    physical_centre,
    physical_points,
    plane_offset,
    plane_polygon,
    turned_normal,
    unit_normal,
)
from volvis.gui.crop_box import ViewProjection, box_corners, drawn_box, flat_box, whole_box
from volvis.gui.help import KeyboardDialog
from volvis.gui.main_window import history_text
from volvis.gui.overlays import Overlay, widget_point
from volvis.gui.render_view import GESTURES, RenderView
from volvis.interaction import Viewport, orbit
from volvis.model import Camera, Volume
from volvis.model.camera import Projection
from volvis.model.settings import MAX_CLIP_PLANES, Clip, ClipPlane
from volvis.render.rays import clip_rows

#: The physical centre of the test volume: last indices (7, 4, 5) halved, × spacing + origin.
CENTRE = (11.75, -1.0, 2.5)
#: A coronal acquisition: x runs to the patient's left, y to inferior, z to posterior.
CORONAL_AXES = ((1.0, 0.0, 0.0), (0.0, 0.0, -1.0), (0.0, 1.0, 0.0))


def make_volume(patient_axes=None) -> Volume:
    """The crop box tests' volume (x 0.5 mm apart, y 2 mm, z 1 mm), with ``patient_axes``."""
    data = np.arange(np.prod(SHAPE_ZYX), dtype=np.float32).reshape(SHAPE_ZYX)
    metadata = {"spacing_unit": "mm"}
    if patient_axes is not None:
        metadata["patient_axes"] = [list(row) for row in patient_axes]
    return Volume(data, SPACING, ORIGIN, metadata=metadata)


@pytest.fixture
def volume() -> Volume:
    return make_volume()


@pytest.fixture
def still_doc(volume) -> Document:
    return still_document(volume)


def shown_texts(group) -> list[str]:
    return [group.list.item(row).text() for row in range(group.list.count())]


def normals(document: Document) -> list[tuple[float, ...]]:
    return [plane.normal_xyz for plane in document.settings.clip.planes]


# -- the section ---------------------------------------------------------------------------------


def test_the_presets_of_a_volume_without_patient_axes_are_normal_to_x_y_and_z(planes, still_doc):
    assert planes.list.count() == 0 and planes.selected is None
    assert not planes.remove_button.isEnabled() and not planes.flip_button.isEnabled()
    assert not planes.offset_field.isEnabled()
    assert [action.text() for action in planes.add_menu.actions()] == [
        "Normal along x",
        "Normal along y",
        "Normal along z",
    ]
    for name in "xyz":
        planes.add_actions[name].trigger()
    assert normals(still_doc) == [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)]
    assert all(plane.point_xyz == CENTRE for plane in still_doc.settings.clip.planes)
    assert shown_texts(planes)[0] == "Plane 1: x (keeps −x), through (11.75, -1, 2.5) mm"
    assert planes.selected == 2 and planes.list.currentRow() == 2  # the plane added last
    assert history_text("&Undo", still_doc.undo_sections) == "&Undo Clipping"


def test_the_presets_of_a_patient_volume_follow_the_patient_axes(planes, still_doc):
    open_volume(still_doc, make_volume(CORONAL_AXES))
    assert [action.text() for action in planes.add_menu.actions()] == [
        "Axial (normal I–S)",
        "Coronal (normal A–P)",
        "Sagittal (normal R–L)",
    ]
    for name in ("axial", "coronal", "sagittal"):
        planes.add_actions[name].trigger()
    assert np.allclose(normals(still_doc), [(0.0, -1.0, 0.0), (0.0, 0.0, 1.0), (1.0, 0.0, 0.0)])
    texts = shown_texts(planes)
    assert texts[0].startswith("Plane 1: axial (keeps I), through (11.75, -1, 2.5)")
    assert texts[1].startswith("Plane 2: coronal (keeps A)")
    assert texts[2].startswith("Plane 3: sagittal (keeps R)")


def test_remove_takes_the_selected_plane_and_keeps_a_selection(planes, still_doc):
    for name in "xyz":
        planes.add_actions[name].trigger()
    planes.list.setCurrentRow(1)
    planes.remove_button.click()
    assert normals(still_doc) == [(1.0, 0.0, 0.0), (0.0, 0.0, 1.0)]
    assert planes.selected == 1 and shown_texts(planes)[1].startswith("Plane 2: z")
    planes.remove_button.click()
    planes.remove_button.click()
    assert still_doc.settings.clip.planes == () and planes.selected is None
    assert not planes.remove_button.isEnabled() and not planes.flip_button.isEnabled()


def test_flip_negates_the_normal_and_keeps_the_point(planes, still_doc):
    planes.add_actions["y"].trigger()
    planes.flip_button.click()
    (plane,) = still_doc.settings.clip.planes
    assert plane.normal_xyz == (-0.0, -1.0, -0.0) and plane.point_xyz == CENTRE
    assert shown_texts(planes)[0].startswith("Plane 1: y (keeps +y)")
    assert still_doc.undo() and normals(still_doc) == [(0.0, 1.0, 0.0)]


def test_add_is_disabled_at_the_most_planes_the_settings_hold(planes, still_doc):
    for _ in range(MAX_CLIP_PLANES - 1):
        planes.add_actions["x"].trigger()
    assert planes.add_button.isEnabled()
    planes.add_actions["z"].trigger()
    assert len(still_doc.settings.clip.planes) == MAX_CLIP_PLANES
    assert not planes.add_button.isEnabled()
    planes.add_actions["z"].trigger()  # the menu entry, reached some other way, adds nothing
    assert len(still_doc.settings.clip.planes) == MAX_CLIP_PLANES
    planes.remove_button.click()
    assert planes.add_button.isEnabled()


OBLIQUE = ClipPlane(point_xyz=(12.0, 0.0, 3.0), normal_xyz=(1.0, 2.0, 0.0))


def test_the_offset_field_moves_the_point_along_the_normal_in_one_undo_step(
    planes, still_doc, volume
):
    open_volume(still_doc, volume, clip=Clip(planes=(OBLIQUE,)))
    assert planes.offset_field.suffix() == " mm"
    assert planes.offset_field.value() == pytest.approx(plane_offset(OBLIQUE, volume), abs=1e-3)
    reach = (3.5 * 1.0 + 8.0 * 2.0) / np.sqrt(5.0) / 2.0  # |n̂| · extent (3.5, 8, 5), halved
    assert planes.offset_field.maximum() == pytest.approx(reach, abs=1e-3)
    for offset in (0.5, 1.0, 1.5):
        planes.offset_field.setValue(offset)
    (plane,) = still_doc.settings.clip.planes
    assert plane.normal_xyz == OBLIQUE.normal_xyz
    assert plane_offset(plane, volume) == pytest.approx(1.5)
    moved = np.subtract(plane.point_xyz, OBLIQUE.point_xyz)
    assert np.allclose(np.cross(moved, OBLIQUE.normal_xyz), 0.0)  # along the normal
    assert still_doc.undo() and still_doc.settings.clip.planes == (OBLIQUE,)
    assert planes.offset_field.value() == pytest.approx(plane_offset(OBLIQUE, volume), abs=1e-3)


def test_a_drag_of_the_offset_slider_is_one_undo_step_until_released(planes, still_doc, volume):
    planes.add_actions["x"].trigger()
    step = min(SPACING) / 10.0
    for position in (5, 10, 20):
        planes.offset_slider.setValue(position)
    assert still_doc.settings.clip.planes[0].point_xyz == pytest.approx(
        (11.75 + 20 * step, -1, 2.5)
    )
    assert planes.offset_field.value() == pytest.approx(20 * step)
    planes.offset_slider.sliderReleased.emit()
    planes.offset_slider.setValue(-4)
    assert still_doc.undo() and planes.offset_slider.value() == 20
    assert still_doc.undo() and still_doc.settings.clip.planes[0].point_xyz == CENTRE


def test_undo_and_a_scene_show_in_the_list(planes, still_doc, volume):
    chosen = []
    planes.selection_changed.connect(chosen.append)
    planes.add_actions["z"].trigger()
    assert still_doc.undo() and planes.list.count() == 0 and planes.selected is None
    assert chosen == [0, None]
    scene_planes = (ClipPlane(point_xyz=(11.0, 0.0, 1.0), normal_xyz=(0.0, 0.0, -2.0)), OBLIQUE)
    open_volume(still_doc, volume, clip=Clip(planes=scene_planes))
    assert shown_texts(planes) == [
        "Plane 1: z (keeps +z), through (11, 0, 1) mm",
        "Plane 2: oblique, normal (0.447, 0.894, 0), through (12, 0, 3) mm",
    ]
    assert planes.selected == 0 and chosen[-1] == 0
    assert planes.offset_field.value() == pytest.approx(1.5)  # −(1 − 2.5)


def test_the_crop_box_fields_keep_the_planes(panel, still_doc):
    panel.planes.add_actions["x"].trigger()
    panel.crop.crop_box.setChecked(True)
    panel.crop.fields["x0"].setValue(2.0)
    assert flat_box(still_doc.settings.clip.box)[0] == 2.0
    assert normals(still_doc) == [(1.0, 0.0, 0.0)]


# -- the outline's geometry ----------------------------------------------------------------------


def on_box_faces(points_index: np.ndarray, box) -> bool:
    """Whether every point lies in the box and on one of its faces."""
    lower, upper = np.array(box[:3]), np.array(box[3:])
    inside = ((points_index >= lower - 1e-9) & (points_index <= upper + 1e-9)).all()
    on_face = np.isclose(points_index, lower) | np.isclose(points_index, upper)
    return bool(inside and on_face.any(axis=1).all())


def turns_one_way(points_index: np.ndarray, normal, volume: Volume) -> bool:
    """Whether the polygon's corners go round counter-clockwise about ``normal``."""
    points = physical_points(volume, points_index)
    sides = np.roll(points, -1, axis=0) - points
    turns = np.cross(sides, np.roll(sides, -1, axis=0)) @ np.asarray(normal)
    return bool((turns > 0).all())


def test_an_axis_aligned_plane_through_the_centre_cuts_the_box_s_cross_section(volume):
    box = whole_box(volume)  # (0, 0, 0, 7, 4, 5)
    polygon = plane_polygon(ClipPlane(point_xyz=CENTRE, normal_xyz=(0.0, 1.0, 0.0)), box, volume)
    assert polygon.shape == (4, 3)
    assert sorted(map(tuple, polygon)) == [(0, 2, 0), (0, 2, 5), (7, 2, 0), (7, 2, 5)]
    assert turns_one_way(polygon, (0.0, 1.0, 0.0), volume)


@pytest.mark.parametrize(
    ("normal", "corners"),
    [((1 / 2.5, 1 / 7.0, -1 / 4.5), 6), ((1.0, 1.0, 1.0), 4), ((0.3, -2.0, 0.7), 4)],
)
def test_an_oblique_plane_cuts_a_polygon_on_the_plane_and_the_box_faces(volume, normal, corners):
    box = (
        1.0,
        0.5,
        0.0,
        6.0,
        4.0,
        4.5,
    )  # 2.5 × 7 × 4.5 mm: a normal (1/2.5, 1/7, ±1/4.5) cuts six faces
    plane = ClipPlane(
        point_xyz=tuple(physical_points(volume, np.array([3.5, 2.25, 2.25]))), normal_xyz=normal
    )
    polygon = plane_polygon(plane, box, volume)
    assert 3 <= len(polygon) <= 6 and len(polygon) == corners
    distances = (physical_points(volume, polygon) - plane.point_xyz) @ unit_normal(plane)
    assert np.allclose(distances, 0.0, atol=1e-9)
    assert on_box_faces(polygon, box)
    assert turns_one_way(polygon, normal, volume)


def test_the_outline_and_its_tick_agree_with_the_renderer_s_planes(volume):
    plane = ClipPlane(point_xyz=(12.2, 0.4, 2.6), normal_xyz=(-0.4, 1.0, 0.3))
    polygon = plane_polygon(plane, whole_box(volume), volume)
    row = clip_rows((plane,), volume)[0]  # kept: row[:3] · index + row[3] ≥ 0
    assert np.allclose(polygon @ row[:3] + row[3], 0.0, atol=1e-9)
    centre, tip = normal_tick(polygon, plane, volume, 0.1)
    assert centre @ row[:3] + row[3] == pytest.approx(0.0, abs=1e-9)
    assert tip @ row[:3] + row[3] > 0.0  # the tick points into the half kept
    tip_mm = (physical_points(volume, tip) - plane.point_xyz) @ unit_normal(plane)
    assert tip_mm == pytest.approx(-0.1 * volume.diagonal)  # into the kept half


def test_a_plane_near_a_corner_cuts_a_triangle(volume):
    box = whole_box(volume)
    near_corner = physical_points(volume, np.array([0.5, 0.5, 0.5]))
    polygon = plane_polygon(
        ClipPlane(point_xyz=tuple(near_corner), normal_xyz=(1, 1, 1)), box, volume
    )
    assert len(polygon) == 3 and on_box_faces(polygon, box)


def test_a_plane_outside_the_box_or_only_touching_it_cuts_nothing(volume):
    box = whole_box(volume)
    corner = tuple(physical_points(volume, box_corners(box)[0]))
    for plane in (
        ClipPlane(point_xyz=(100.0, 0.0, 0.0), normal_xyz=(1.0, 0.2, 0.0)),
        ClipPlane(point_xyz=corner, normal_xyz=(1.0, 1.0, 1.0)),  # touches one corner
    ):
        assert plane_polygon(plane, box, volume).shape == (0, 3)


def test_a_plane_on_a_face_of_the_box_cuts_that_face(volume):
    box = (1.0, 1.0, 1.0, 5.0, 3.0, 4.0)
    face = tuple(physical_points(volume, np.array([5.0, 2.0, 2.0])))
    polygon = plane_polygon(ClipPlane(point_xyz=face, normal_xyz=(-1.0, 0.0, 0.0)), box, volume)
    assert sorted(map(tuple, polygon)) == [(5, 1, 1), (5, 1, 4), (5, 3, 1), (5, 3, 4)]


# -- the outline in the view and the drags -------------------------------------------------------


@pytest.fixture
def view(qtbot, still_doc):
    return plain_view(qtbot, still_doc)


def side_midpoints(widget: RenderView, document: Document, number: int) -> list[tuple[int, int]]:
    """Widget pixels (x, y) halfway along each side of plane ``number``'s outline in the crop
    box, or the volume's box."""
    settings, volume = document.settings, document.volume
    box = drawn_box(settings.clip.box, volume) or whole_box(volume)
    polygon = plane_polygon(all_planes(settings.clip)[number], box, volume)
    pixels = projection_of(document).pixels(polygon)
    middles = (pixels + np.roll(pixels, -1, axis=0)) / 2.0
    image = settings.image
    points = [widget_point(widget.image_rect(), image.width, image.height, m) for m in middles]
    return [(round(point.x()), round(point.y())) for point in points]


def near_colours(pixels: np.ndarray, x: int, y: int) -> np.ndarray:
    return pixels[y - 1 : y + 2, x - 1 : x + 2].reshape(-1, 3).astype(int)


def lit(view: RenderView, document: Document, number: int, colour) -> bool:
    """Whether, near the middle of every side of plane ``number``'s outline, some pixel has
    ``colour`` (a test of an RGB ``(N, 3)`` array)."""
    pixels = grabbed(view)
    middles = side_midpoints(view, document, number)
    return all(colour(near_colours(pixels, x, y)).any() for x, y in middles)


def bright(near: np.ndarray) -> np.ndarray:
    return near.sum(axis=1) > sum(PLAIN) + 100


def light_blue(near: np.ndarray) -> np.ndarray:
    return bright(near) & (near[:, 2] > 200)


def amber(near: np.ndarray) -> np.ndarray:
    return (near[:, 0] > 200) & (near[:, 2] < 130)


def test_each_plane_is_outlined_and_the_selected_one_stands_out(view, still_doc):
    assert (frame_interior(view) == PLAIN).all()
    still_doc.update(camera=Camera.from_angles(30.0, 25.0), clip=Clip(planes=(OBLIQUE,)))
    assert lit(view, still_doc, 0, light_blue) and not lit(view, still_doc, 0, amber)
    view.select_plane(0)
    assert lit(view, still_doc, 0, amber)
    z_plane = ClipPlane(point_xyz=CENTRE, normal_xyz=(0.0, 0.0, 1.0))
    still_doc.update(clip=Clip(planes=(OBLIQUE, z_plane)))
    assert lit(view, still_doc, 0, amber) and lit(view, still_doc, 1, bright)
    view.set_overlay(Overlay.CLIP_PLANES, False)
    assert (frame_interior(view) == PLAIN).all()


def test_with_a_crop_box_the_outline_is_where_the_plane_cuts_the_box(view, still_doc):
    still_doc.update(camera=Camera.from_angles(30.0, 25.0), clip=Clip(planes=(OBLIQUE,)))
    whole = side_midpoints(view, still_doc, 0)
    still_doc.update(clip=Clip(box=((1.0, 1.0, 1.0), (5.0, 3.0, 4.0)), planes=(OBLIQUE,)))
    assert side_midpoints(view, still_doc, 0) != whole
    view.set_overlay(Overlay.CROP_BOX, False)
    assert lit(view, still_doc, 0, light_blue)


def ctrl_drag(qtbot, widget, start: QPoint, moves: list[QPoint], shift: bool = False) -> None:
    modifiers = Qt.KeyboardModifier.ControlModifier
    if shift:
        modifiers |= Qt.KeyboardModifier.ShiftModifier
    qtbot.mousePress(widget, Qt.MouseButton.LeftButton, modifiers, start)
    for point in moves:
        qtbot.mouseMove(widget, point)
    qtbot.mouseRelease(widget, Qt.MouseButton.LeftButton, modifiers, moves[-1])


def widget_px_per_image_px(widget: RenderView, document: Document) -> float:
    return widget.image_rect().width() / document.settings.image.width


def test_a_ctrl_drag_moves_the_selected_plane_along_its_normal_in_one_undo_step(
    qtbot, view, still_doc
):
    plane_x = ClipPlane(point_xyz=CENTRE, normal_xyz=(2.0, 0.0, 0.0))
    still_doc.update(camera=Camera(), clip=Clip(planes=(OBLIQUE, plane_x)))
    view.select_plane(1)
    centre = view.image_rect().center().toPoint()  # the scan view: +x to the right
    ctrl_drag(qtbot, view, centre, [centre + QPoint(15, 4), centre + QPoint(40, -6)])
    moved_mm = 40.0 / widget_px_per_image_px(view, still_doc) * projection_of(still_doc).pixel_size
    oblique, moved = still_doc.settings.clip.planes
    assert oblique == OBLIQUE and moved.normal_xyz == plane_x.normal_xyz
    assert moved.point_xyz == pytest.approx((CENTRE[0] + moved_mm, CENTRE[1], CENTRE[2]))
    assert still_doc.settings.camera == Camera()
    assert still_doc.undo() and still_doc.settings.clip.planes == (OBLIQUE, plane_x)


def test_a_plane_seen_face_on_moves_towards_the_viewer_with_an_upward_drag(view, still_doc):
    plane = ClipPlane(point_xyz=CENTRE, normal_xyz=(0.0, 0.0, 1.0))  # the scan view looks along +z
    projection = ViewProjection.of(still_doc.volume, Camera(), 48, 40)
    distance = drag_distance(plane, still_doc.volume, projection, np.array([-10.0, 3.0]))
    assert distance == pytest.approx(-10.0 * projection.pixel_size)  # along −z, to the eye
    flipped_plane = ClipPlane(point_xyz=CENTRE, normal_xyz=(0.0, 0.0, -1.0))
    assert drag_distance(flipped_plane, still_doc.volume, projection, np.array([-10.0, 0.0])) == (
        pytest.approx(10.0 * projection.pixel_size)
    )


@pytest.mark.parametrize("projection", list(Projection))
def test_a_drag_as_far_as_the_plane_s_point_moves_on_screen_moves_it_that_far(volume, projection):
    camera = Camera.from_angles(35.0, 20.0, 10.0, zoom=1.4, pan=(0.5, -0.3))
    camera = camera.model_copy(update={"projection": projection, "fov_deg": 40.0})
    view = ViewProjection.of(volume, camera, 48, 40)
    plane = ClipPlane(point_xyz=(11.5, 0.5, 2.0), normal_xyz=(0.6, -0.3, 0.2))
    distance_mm = 0.05
    ends = [plane.point_xyz, moved_plane(plane, distance_mm).point_xyz]
    moved_px = np.subtract(*view.pixels(index_points(volume, np.array(ends)))[::-1])
    assert np.hypot(*moved_px) > 0.1
    linear = projection is Projection.ORTHOGRAPHIC  # perspective: linear only near the point
    expected = pytest.approx(distance_mm, rel=1e-9 if linear else 1e-2)
    assert drag_distance(plane, volume, view, moved_px) == expected
    across = np.array([moved_px[1], -moved_px[0]])  # square to the normal on screen
    assert drag_distance(plane, volume, view, across) == pytest.approx(0.0, abs=1e-12)


def test_a_ctrl_shift_drag_turns_the_plane_about_its_point(qtbot, view, still_doc):
    start_plane = ClipPlane(
        point_xyz=(12.0, 0.0, 2.0), normal_xyz=(0.0, 0.0, -3.0)
    )  # towards the eye
    still_doc.update(camera=Camera(), clip=Clip(planes=(start_plane,)))
    view.select_plane(0)
    centre = view.image_rect().center().toPoint()
    ctrl_drag(qtbot, view, centre, [centre + QPoint(10, 0), centre + QPoint(50, 0)], shift=True)
    (turned,) = still_doc.settings.clip.planes
    assert turned.point_xyz == start_plane.point_xyz
    assert np.linalg.norm(turned.normal_xyz) == pytest.approx(1.0)
    assert turned.normal_xyz[0] > 0.3 and turned.normal_xyz[1] == pytest.approx(0.0, abs=1e-12)
    assert still_doc.settings.camera == Camera()
    assert still_doc.undo() and still_doc.settings.clip.planes == (start_plane,)


def test_the_plane_turns_as_the_camera_s_trackball_turns_the_volume():
    camera, viewport = Camera.from_angles(40.0, -20.0), Viewport(10.0, 5.0, 300.0, 200.0)
    plane = ClipPlane(point_xyz=(0.0, 0.0, 0.0), normal_xyz=(0.2, -0.5, 0.8))
    start, end = (120.0, 90.0), (200.0, 40.0)
    turned = turned_normal(plane, camera, viewport, start, end)
    orbited = orbit(camera, start, end, viewport)
    # seen by the first camera, the turned normal lies where the orbited camera sees the old one
    seen_turned = np.stack(camera.basis()) @ turned
    seen_orbited = np.stack(orbited.basis()) @ unit_normal(plane)
    assert np.allclose(seen_turned, seen_orbited, atol=1e-12)
    assert not np.allclose(turned, unit_normal(plane))


def test_a_ctrl_drag_without_planes_turns_the_camera(qtbot, view, still_doc):
    still_doc.update(camera=Camera())
    centre = view.image_rect().center().toPoint()
    ctrl_drag(qtbot, view, centre, [centre + QPoint(30, 10)])
    assert still_doc.settings.camera.rotation != Camera().rotation


def test_the_help_and_the_window_know_the_plane_gestures(qtbot, shown_window):
    rows = KeyboardDialog([], GESTURES).rows()
    assert ("Render view: Ctrl+left drag", "Move the selected clipping plane along its normal") in (
        rows
    )
    assert any(gesture == "Render view: Ctrl+Shift+left drag" for gesture, _ in rows)
    group = shown_window.info_panel.planes
    group.add_actions["x"].trigger()
    group.add_actions["y"].trigger()
    assert shown_window.view.selected_plane == 1
    group.list.setCurrentRow(0)
    assert shown_window.view.selected_plane == 0
    assert shown_window.document.undo() and shown_window.view.selected_plane == 0
    assert shown_window.document.undo() and shown_window.view.selected_plane is None


def test_the_centre_is_the_middle_of_the_grid_the_renderer_samples(volume):
    assert tuple(physical_centre(volume)) == CENTRE
