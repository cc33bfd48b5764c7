"""The crop box: its fields in the Volume panel, its outline over the view, dragging its faces."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("PySide6")

from PySide6.QtCore import QPoint, Qt
from PySide6.QtGui import QImage

from volvis.document import Document
from volvis.gui.crop_box import (
    BOX_EDGES,
    ViewProjection,
    box_corners,
    box_edges_px,
    cut_box,
    drawn_box,
    face_handles,
    flat_box,
    moved_face,
    nested_box,
    top_index,
    whole_box,
)
from volvis.gui.main_window import history_text
from volvis.gui.overlays import Overlay, widget_point
from volvis.gui.render_view import RenderView
from volvis.model import Camera, RenderSettings, Volume
from volvis.model.camera import Projection
from volvis.model.scene import VolumeReference
from volvis.model.settings import Clip, ImageSettings
from volvis.render.derived import kernel_data
from volvis.render.rays import ray_parameters

#: x 0.5 mm apart from 10 mm, y 2 mm from −5 mm, z 1 mm from 0: the last indices are (7, 4, 5).
SPACING, ORIGIN, SHAPE_ZYX = (0.5, 2.0, 1.0), (10.0, -5.0, 0.0), (6, 5, 8)
PLAIN = (40, 90, 160)


def open_volume(document: Document, volume: Volume, **fields) -> None:
    settings = RenderSettings.for_volume(volume, image=ImageSettings(width=48, height=40), **fields)
    document.open(volume, VolumeReference(demo=True, sha256=volume.sha256), settings)


@pytest.fixture
def volume() -> Volume:
    data = np.arange(np.prod(SHAPE_ZYX), dtype=np.float32).reshape(SHAPE_ZYX)
    return Volume(data, SPACING, ORIGIN, metadata={"spacing_unit": "mm"})


def still_document(volume: Volume) -> Document:
    """A document on ``volume`` whose clock stands still: edits of one field (or a drag)
    always merge into one undo step."""
    document = Document(clock=lambda: 0.0)
    open_volume(document, volume)
    return document


@pytest.fixture
def still_doc(volume) -> Document:
    return still_document(volume)


@pytest.fixture
def crop(panel):
    """The Volume panel's crop box group (the panel fixture keeps the panel alive)."""
    return panel.crop


def shown_box(crop) -> tuple[float, ...]:
    return tuple(crop.fields[name].value() for name in ("x0", "y0", "z0", "x1", "y1", "z1"))


# -- the fields ---------------------------------------------------------------------------------


def test_crop_starts_from_the_whole_volume_and_off_is_no_box(crop, still_doc):
    assert still_doc.settings.clip.box is None and not crop.crop_box.isChecked()
    assert not any(spin.isEnabled() for spin in crop.fields.values())
    assert not crop.reset_button.isEnabled()
    crop.crop_box.setChecked(True)
    assert flat_box(still_doc.settings.clip.box) == (0.0, 0.0, 0.0, 7.0, 4.0, 5.0)
    assert all(spin.isEnabled() for spin in crop.fields.values()) and crop.reset_button.isEnabled()
    assert history_text("&Undo", still_doc.undo_sections) == "&Undo Clipping"
    crop.crop_box.setChecked(False)
    assert still_doc.settings.clip.box is None


def test_the_fields_span_the_volume_in_voxels_and_show_physical_positions(crop, still_doc):
    crop.crop_box.setChecked(True)
    assert [crop.fields[name].maximum() for name in ("x1", "y1", "z1")] == [7.0, 4.0, 5.0]
    assert crop.fields["x0"].suffix() == " vx" and crop.fields["x0"].decimals() == 1
    crop.fields["x0"].setValue(3.0)
    crop.fields["y1"].setValue(2.5)
    assert flat_box(still_doc.settings.clip.box) == (3.0, 0.0, 0.0, 7.0, 2.5, 5.0)
    assert crop.positions["x0"].text() == "11.5 mm"  # 3 × 0.5 + 10
    assert crop.positions["y1"].text() == "0 mm"  # 2.5 × 2 − 5
    assert crop.positions["z1"].text() == "5 mm"


def test_a_face_stays_in_the_volume_and_short_of_the_opposite_face(crop, still_doc):
    crop.crop_box.setChecked(True)
    crop.fields["x0"].setValue(5.0)
    crop.fields["x1"].setValue(2.0)  # below x0: stops just above it
    assert flat_box(still_doc.settings.clip.box)[3] == pytest.approx(5.1)
    assert crop.fields["x1"].value() == pytest.approx(5.1)
    crop.fields["z1"].setValue(99.0)
    assert flat_box(still_doc.settings.clip.box)[5] == 5.0


def test_a_run_of_edits_of_one_field_is_one_undo_step_and_undo_shows_in_the_fields(crop, still_doc):
    crop.crop_box.setChecked(True)
    for index in (1.0, 2.0, 3.0):
        crop.fields["y0"].setValue(index)
    crop.fields["z0"].setValue(1.0)
    assert still_doc.undo() and shown_box(crop) == (0.0, 3.0, 0.0, 7.0, 4.0, 5.0)
    assert still_doc.undo() and shown_box(crop) == (0.0, 0.0, 0.0, 7.0, 4.0, 5.0)
    assert crop.crop_box.isChecked()
    assert still_doc.undo() and not crop.crop_box.isChecked()
    assert not any(spin.isEnabled() for spin in crop.fields.values())
    assert not still_doc.can_undo


def test_reset_makes_the_box_the_whole_volume(crop, still_doc):
    crop.crop_box.setChecked(True)
    crop.fields["x0"].setValue(4.0)
    crop.reset_button.click()
    assert flat_box(still_doc.settings.clip.box) == whole_box(still_doc.volume)


def test_a_scene_box_shows_in_the_fields_and_one_beyond_the_volume_is_cut_on_edit(
    crop, still_doc, volume
):
    open_volume(still_doc, volume, clip=Clip(box=((1.0, 1.0, 1.0), (5.0, 3.0, 4.0))))
    assert crop.crop_box.isChecked() and shown_box(crop) == (1.0, 1.0, 1.0, 5.0, 3.0, 4.0)
    open_volume(still_doc, volume, clip=Clip(box=((1.0, 1.0, 1.0), (50.0, 3.0, 4.0))))
    assert crop.fields["x1"].value() == 7.0
    crop.fields["y0"].setValue(2.0)
    assert flat_box(still_doc.settings.clip.box) == (1.0, 2.0, 1.0, 7.0, 3.0, 4.0)


def test_a_volume_without_a_box_of_its_own_shows_its_whole_box(crop, still_doc, small_volume):
    open_volume(still_doc, small_volume)
    assert shown_box(crop) == (0.0, 0.0, 0.0, 23.0, 23.0, 23.0)
    assert crop.fields["z1"].maximum() == 23.0


def test_boxes_are_cut_to_the_grid_and_faces_keep_their_order():
    top = np.array([7.0, 4.0, 1.0])
    assert cut_box((-2.0, 1.0, 3.0, 9.0, 2.0, 8.0), top) == (0.0, 1.0, 0.9, 7.0, 2.0, 1.0)
    box = (1.0, 1.0, 0.0, 5.0, 3.0, 1.0)
    assert moved_face(box, 0, False, 6.0, top) == (4.9, 1.0, 0.0, 5.0, 3.0, 1.0)
    assert moved_face(box, 1, True, -3.0, top) == (1.0, 1.0, 0.0, 5.0, 1.1, 1.0)
    assert moved_face(box, 2, True, 0.5, top) == (1.0, 1.0, 0.0, 5.0, 3.0, 0.5)


# -- the projection -----------------------------------------------------------------------------


def vector(rays: np.ndarray, name: str) -> np.ndarray:
    return np.array(tuple(rays[0][name]), dtype=np.float64)


def ray_points(rays: np.ndarray, row: int, column: int, ts: np.ndarray) -> np.ndarray:
    """Index-space points at parameters ``ts`` along the ray of pixel (row, column)."""
    origin = vector(rays, "origin") + column * vector(rays, "origin_per_column")
    origin += row * vector(rays, "origin_per_row")
    direction = vector(rays, "direction") + column * vector(rays, "direction_per_column")
    direction += row * vector(rays, "direction_per_row")
    world = origin + ts[:, None] * direction
    return world * vector(rays, "inverse_spacing") + vector(rays, "centre_index")


FLAT = Volume(np.zeros((1, 9, 13), np.float32), spacing=(0.7, 1.3, 2.0), origin=(5.0, 0.0, 0.0))


@pytest.mark.parametrize("projection", list(Projection))
@pytest.mark.parametrize("size", [(48, 40), (31, 57)])
@pytest.mark.parametrize("flat", [False, True], ids=["shells", "flat-anisotropic"])
def test_a_point_on_the_ray_of_a_pixel_projects_to_that_pixel(small_volume, projection, size, flat):
    volume = FLAT if flat else small_volume
    camera = Camera.from_angles(35.0, 20.0, 10.0, zoom=1.7, pan=(3.0, -2.0))
    camera = camera.model_copy(update={"projection": projection, "fov_deg": 50.0})
    width, height = size
    rays = ray_parameters(volume, kernel_data(volume).shape, camera, width, height)
    view = ViewProjection.of(volume, camera, width, height)
    for row, column in ((0, 0), (height - 1, width - 1), (7, 22), (height // 2, 3)):
        points = ray_points(rays, row, column, np.array([0.5, 8.0, 40.0]))
        assert np.allclose(view.pixels(points), [(row, column)] * 3, atol=1e-9)
        if projection is Projection.PERSPECTIVE:
            assert (view.depths(points) > view.near).all()


def test_perspective_edges_are_cut_where_they_pass_behind_the_eye(small_volume):
    camera = Camera(projection=Projection.PERSPECTIVE, fov_deg=160.0)
    view = ViewProjection.of(small_volume, camera, 48, 40)
    box = whole_box(small_volume)  # the eye sits inside the volume's box
    corners = box_corners(box)
    depths = view.depths(corners)
    assert (depths < view.near).any() and (depths > view.near).any()
    crossing = next(
        (a, b) for a, b in BOX_EDGES if (depths[a] < view.near) != (depths[b] < view.near)
    )
    near_end, far_end = sorted(crossing, key=lambda corner: depths[corner])
    cut = view.segment(corners[near_end], corners[far_end])
    fraction = (view.near - depths[near_end]) / (depths[far_end] - depths[near_end])
    cut_point = corners[near_end] + fraction * (corners[far_end] - corners[near_end])
    assert np.allclose(cut, view.pixels(np.array([cut_point, corners[far_end]])))
    behind = [(a, b) for a, b in BOX_EDGES if max(depths[a], depths[b]) < view.near]
    assert behind and all(view.segment(corners[a], corners[b]) is None for a, b in behind)
    assert len(box_edges_px(box, view)) == len(BOX_EDGES) - len(behind)


def test_faces_seen_edge_on_have_no_handle_and_a_handle_drag_follows_its_axis(small_volume):
    view = ViewProjection.of(small_volume, Camera(), 48, 40)  # the scan view looks along +z
    handles = face_handles(whole_box(small_volume), view)
    assert sorted((h.axis, h.upper) for h in handles) == [
        (0, False),
        (0, True),
        (1, False),
        (1, True),
    ]
    x1 = next(h for h in handles if (h.axis, h.upper) == (0, True))
    voxel_px = 1.0 / view.pixel_size  # spacing 1
    assert np.allclose(x1.pixels_per_voxel, (0.0, voxel_px))
    assert x1.index_after(np.array([0.0, -3.0 * voxel_px])) == 20.0
    assert x1.index_after(np.array([5.0, 0.0])) == 23.0  # across the axis: no move


# -- the outline and the face drag in the view --------------------------------------------------


@pytest.fixture
def shells_doc(small_volume) -> Document:
    return still_document(small_volume)


def plain_view(qtbot, document: Document) -> RenderView:
    """A shown 320×240 view of ``document`` with a plain frame and only the outlines drawn."""
    widget = RenderView(document)
    widget.resize(320, 240)
    qtbot.addWidget(widget)
    widget.show()
    qtbot.waitExposed(widget)
    frame = np.full((40, 48, 4), 255, np.uint8)
    frame[..., :3] = PLAIN
    widget.show_frame(frame)
    widget.set_overlay(Overlay.ORIENTATION, False)
    widget.set_overlay(Overlay.LEGEND, False)
    return widget


@pytest.fixture
def view(qtbot, shells_doc):
    return plain_view(qtbot, shells_doc)


def grabbed(widget: RenderView) -> np.ndarray:
    """The widget as drawn: an ``(H, W, 3)`` RGB array of widget pixels."""
    image = widget.grab().toImage().convertToFormat(QImage.Format.Format_RGB888)
    rows = np.frombuffer(image.constBits(), np.uint8).reshape(image.height(), -1)
    return rows[:, : 3 * image.width()].reshape(image.height(), image.width(), 3).copy()


def frame_interior(widget: RenderView) -> np.ndarray:
    """The drawn frame but for a 2-pixel border (where scaling may blend in the background)."""
    frame = widget.image_rect()
    top, left = int(frame.top()) + 2, int(frame.left()) + 2
    return grabbed(widget)[top : int(frame.bottom()) - 2, left : int(frame.right()) - 2]


def projection_of(document: Document) -> ViewProjection:
    image = document.settings.image
    return ViewProjection.of(document.volume, document.settings.camera, image.width, image.height)


def edge_midpoints(widget: RenderView, document: Document) -> list[tuple[int, int]]:
    """Widget pixels (x, y) halfway along each projected edge of the document's box."""
    image, projection = document.settings.image, projection_of(document)
    points = []
    for start, end in box_edges_px(flat_box(document.settings.clip.box), projection):
        point = widget_point(widget.image_rect(), image.width, image.height, (start + end) / 2)
        points.append((round(point.x()), round(point.y())))
    return points


def test_the_outline_is_drawn_along_the_projected_edges_only_while_cropping(view, shells_doc):
    assert (frame_interior(view) == PLAIN).all()
    shells_doc.update(
        camera=Camera.from_angles(30.0, 25.0), clip=Clip(box=((3.0, 4.0, 2.0), (20.0, 18.0, 21.0)))
    )
    pixels = grabbed(view)
    for x, y in edge_midpoints(view, shells_doc):
        near = pixels[y - 1 : y + 2, x - 1 : x + 2].reshape(-1, 3)
        assert (near.sum(axis=1) > sum(PLAIN) + 100).any(), (x, y)
    view.set_overlay(Overlay.CROP_BOX, False)
    assert (frame_interior(view) == PLAIN).all()


def handle_point(widget: RenderView, document: Document, axis: int, upper: bool) -> QPoint:
    image, projection = document.settings.image, projection_of(document)
    handle = next(
        h
        for h in face_handles(flat_box(document.settings.clip.box), projection)
        if (h.axis, h.upper) == (axis, upper)
    )
    point = widget_point(widget.image_rect(), image.width, image.height, handle.pixel)
    return QPoint(round(point.x()), round(point.y()))


def shift_drag(qtbot, widget: RenderView, start: QPoint, moves: list[QPoint]) -> None:
    shift = Qt.KeyboardModifier.ShiftModifier
    qtbot.mousePress(widget, Qt.MouseButton.LeftButton, shift, start)
    for point in moves:
        qtbot.mouseMove(widget, point)
    qtbot.mouseRelease(widget, Qt.MouseButton.LeftButton, shift, moves[-1])


def test_a_shift_drag_on_a_face_handle_moves_that_face_in_one_undo_step(
    qtbot, view, shells_doc, small_volume
):
    shells_doc.update(camera=Camera(), clip=Clip(box=nested_box(whole_box(small_volume))))
    start = handle_point(view, shells_doc, axis=0, upper=True)
    widget_px_per_image_px = view.image_rect().width() / shells_doc.settings.image.width
    shift_drag(qtbot, view, start, [start + QPoint(-20, 0), start + QPoint(-60, 3)])
    expected = 23.0 - 60.0 / widget_px_per_image_px * projection_of(shells_doc).pixel_size
    box = flat_box(shells_doc.settings.clip.box)
    assert box[3] == pytest.approx(expected, abs=0.05)
    assert box[:3] + box[4:] == (0.0, 0.0, 0.0, 23.0, 23.0)
    assert shells_doc.settings.camera == Camera()
    assert shells_doc.undo() and flat_box(shells_doc.settings.clip.box) == whole_box(small_volume)


def test_a_shift_drag_away_from_the_handles_turns_the_camera(qtbot, view, shells_doc, small_volume):
    shells_doc.update(camera=Camera(), clip=Clip(box=nested_box(whole_box(small_volume))))
    centre = view.image_rect().center().toPoint()
    shift_drag(qtbot, view, centre, [centre + QPoint(30, 10)])
    assert shells_doc.settings.camera.rotation != Camera().rotation
    assert flat_box(shells_doc.settings.clip.box) == whole_box(small_volume)


def test_the_top_index_widens_a_single_voxel_axis_as_the_renderer_does():
    assert tuple(top_index(FLAT)) == (12.0, 8.0, 1.0)
    assert tuple(top_index(FLAT)) == tuple(float(n - 1) for n in kernel_data(FLAT).shape[::-1])


def test_a_box_wholly_beyond_the_volume_is_not_drawn(volume):
    top = top_index(volume)
    beyond = ((float(top[0]) + 1.0, 0.0, 0.0), (float(top[0]) + 9.0, 2.0, 2.0))
    assert drawn_box(beyond, volume) is None
    assert drawn_box(((0.0, 0.0, 0.0), (1e6, 1e6, 1e6)), volume) == whole_box(volume)
