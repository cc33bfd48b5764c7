"""The slice views' geometry: which axis each view cuts, how its slice lies on screen, the
mappings between widget pixels, voxels and physical positions, the clipping planes' lines and
drags, and the grey window drag."""

from __future__ import annotations

import numpy as np
import pytest

from volvis.interaction.slices import (
    MIN_WINDOW_FRACTION,
    WINDOW_DRAG_PX,
    SliceScreen,
    distance_to_segment,
    dragged_window,
    grey_levels,
    patient_axis_map,
    physical_position,
    slice_index,
    slice_orientations,
    slice_pixels,
    slice_text,
    voxel_index,
)
from volvis.model.settings import ClipPlane
from volvis.model.volume import Volume

#: 6 × 4 × 5 voxels (x, y, z), x 0.5 mm apart from 10 mm, y 2 mm from −5 mm, z 1 mm from 0.
SHAPE_ZYX, SPACING, ORIGIN = (5, 4, 6), (0.5, 2.0, 1.0), (10.0, -5.0, 0.0)
#: A coronal acquisition: x runs to the patient's left, y to inferior, z to posterior.
CORONAL_AXES = ((1.0, 0.0, 0.0), (0.0, 0.0, -1.0), (0.0, 1.0, 0.0))
#: A sagittal acquisition: x runs posterior, y inferior, z to the patient's right.
SAGITTAL_AXES = ((0.0, 1.0, 0.0), (0.0, 0.0, -1.0), (-1.0, 0.0, 0.0))
#: The widget area the slices are fitted into: left, top, width, height (pixels).
AREA_PX = (0.0, 0.0, 300.0, 200.0)


def phantom(patient_axes=None) -> Volume:
    """Every voxel's value tells where it is: ``100 z + 10 y + x``."""
    z, y, x = np.indices(SHAPE_ZYX)
    data = (100 * z + 10 * y + x).astype(np.float32)
    metadata = {"spacing_unit": "mm"}
    if patient_axes is not None:
        metadata["patient_axes"] = [list(row) for row in patient_axes]
    return Volume(data, SPACING, ORIGIN, metadata=metadata)


def every_voxel() -> np.ndarray:
    """The indices ``(N, 3)`` (x, y, z) of every voxel of the phantom."""
    z, y, x = np.indices(SHAPE_ZYX)
    return np.column_stack([x.ravel(), y.ravel(), z.ravel()])


def value_at(index_xyz) -> float:
    x, y, z = index_xyz
    return 100 * z + 10 * y + x


def patient_step(volume: Volume, axis: int) -> np.ndarray:
    """The patient's (L, P, S) displacement of one voxel step along volume axis ``axis``."""
    return volume.patient_axes[axis] * volume.spacing[axis]


# -- the views --------------------------------------------------------------------------------


def test_without_patient_axes_the_views_are_z_y_and_x_with_the_remaining_axes_right_and_up():
    """... but the z view shows y down, as the 3-D scan view does."""
    z_view, y_view, x_view = slice_orientations(phantom())
    assert [view.title for view in (z_view, y_view, x_view)] == ["z (x–y)", "y (x–z)", "x (y–z)"]
    assert [(v.axis, v.right_axis, v.up_axis) for v in (z_view, y_view, x_view)] == [
        (2, 0, 1),
        (1, 0, 2),
        (0, 1, 2),
    ]
    assert [(v.right_sign, v.up_sign) for v in (z_view, y_view, x_view)] == [
        (1, -1),
        (1, 1),
        (1, 1),
    ]
    assert z_view.labels == ("", "x", "", "y") and x_view.labels == ("", "y", "z", "")


@pytest.mark.parametrize("patient_axes", [None, np.eye(3), CORONAL_AXES, SAGITTAL_AXES])
def test_each_voxel_shows_its_value_where_the_screen_maps_it(patient_axes):
    volume = phantom(patient_axes)
    voxels = every_voxel()
    for view in slice_orientations(volume):
        screen = SliceScreen.fit(volume, view, AREA_PX)
        columns, rows = np.rint(screen.image_position(voxels)).astype(int).T
        for voxel, column, row in zip(voxels, columns, rows, strict=True):
            pixels = slice_pixels(volume, view, int(voxel[view.axis]))
            assert pixels.shape == (screen.rows, screen.columns)
            assert pixels[row, column] == value_at(voxel)


def test_the_z_view_has_the_first_y_row_at_the_top_and_x_to_the_right():
    """As the 3-D scan view (and an image viewer) shows it: y down."""
    volume = phantom()
    z_view = slice_orientations(volume)[0]
    pixels = slice_pixels(volume, z_view, 2)
    assert pixels[0, 0] == value_at((0, 0, 2)) and pixels[-1, -1] == value_at((5, 3, 2))
    assert z_view.labels == ("", "x", "", "y")


def test_the_slice_keeps_its_physical_proportions_letterboxed_in_the_middle():
    volume = phantom()
    z_view = slice_orientations(volume)[0]
    screen = SliceScreen.fit(volume, z_view, AREA_PX)
    # 6 × 0.5 mm across, 4 × 2 mm up: 3 mm × 8 mm, 25 pixels per mm fill the height
    assert (screen.columns, screen.rows) == (6, 4)
    assert (screen.left_px, screen.top_px, screen.width_px, screen.height_px) == (
        112.5,
        0.0,
        75.0,
        200.0,
    )
    np.testing.assert_allclose(screen.screen_point([0, 0, 0]), [118.75, 25.0])
    np.testing.assert_allclose(screen.screen_point([5, 3, 0]), [181.25, 175.0])


def test_widget_pixels_voxels_and_physical_positions_map_back_and_forth():
    volume = phantom(CORONAL_AXES)
    voxels = every_voxel().astype(np.float64)
    for view in slice_orientations(volume):
        screen = SliceScreen.fit(volume, view, (10.0, 20.0, 170.0, 90.0))
        for voxel in voxels:
            back = screen.index_at(screen.screen_point(voxel), voxel[view.axis])
            np.testing.assert_allclose(back, voxel, atol=1e-9)
    np.testing.assert_allclose(physical_position(volume, [2, 1, 3]), [11.0, -3.0, 3.0])
    np.testing.assert_allclose(voxel_index(volume, [11.0, -3.0, 3.0]), [2, 1, 3])


def test_the_slice_of_a_point_is_its_nearest_voxel_along_the_view_axis_within_the_volume():
    volume = phantom()
    z_view, y_view, _ = slice_orientations(volume)
    assert slice_index(volume, z_view, (11.0, -3.0, 2.4)) == 2
    assert slice_index(volume, z_view, (11.0, -3.0, 99.0)) == 4
    assert slice_index(volume, y_view, (11.0, -3.9, 2.0)) == 1  # (−3.9 + 5) / 2 = 0.55
    assert slice_text(volume, z_view, 2) == "slice 3/5 · z 2.0 mm"
    assert slice_text(volume, y_view, 0) == "slice 1/4 · y -5.0 mm"


# -- patient orientation ----------------------------------------------------------------------


def test_an_axial_scan_gets_the_radiological_views():
    axial, coronal, sagittal = slice_orientations(phantom(np.eye(3)))
    assert [view.name for view in (axial, coronal, sagittal)] == ["axial", "coronal", "sagittal"]
    assert (axial.axis, axial.right_axis, axial.right_sign, axial.up_axis, axial.up_sign) == (
        2,
        0,
        1,
        1,
        -1,
    )
    assert axial.labels == ("R", "L", "A", "P")
    assert (coronal.axis, coronal.right_axis, coronal.up_axis, coronal.up_sign) == (1, 0, 2, 1)
    assert coronal.labels == ("R", "L", "S", "I")
    assert (sagittal.axis, sagittal.right_axis, sagittal.right_sign) == (0, 1, 1)
    assert sagittal.labels == ("A", "P", "S", "I")
    assert [view.marker_axis for view in (axial, coronal, sagittal)] == [2, 1, 0]


def test_a_coronal_acquisition_cuts_the_axes_nearest_the_patient_directions_and_flips():
    axial, coronal, sagittal = slice_orientations(phantom(CORONAL_AXES))
    assert (axial.axis, coronal.axis, sagittal.axis) == (1, 2, 0)  # y ~ I, z ~ P, x ~ L
    # axial: L (+x) to the right, anterior (−z) up
    assert (axial.right_axis, axial.right_sign, axial.up_axis, axial.up_sign) == (0, 1, 2, -1)
    # coronal and sagittal: superior (−y) up
    assert (coronal.up_axis, coronal.up_sign, sagittal.up_axis, sagittal.up_sign) == (1, -1, 1, -1)
    assert (sagittal.right_axis, sagittal.right_sign) == (2, 1)  # posterior (+z) to the right


@pytest.mark.parametrize("patient_axes", [np.eye(3), CORONAL_AXES, SAGITTAL_AXES])
def test_screen_right_and_up_point_to_the_conventions_patient_directions(patient_axes):
    volume = phantom(patient_axes)
    # per view: the patient direction (L, P, S components) to the right and the one up
    expected = {"axial": ((1, 0, 0), (0, -1, 0)), "coronal": ((1, 0, 0), (0, 0, 1))}
    expected["sagittal"] = ((0, 1, 0), (0, 0, 1))
    for view in slice_orientations(volume):
        screen = SliceScreen.fit(volume, view, AREA_PX)
        right, up = (np.array(direction) for direction in expected[view.name])
        for axis in (view.right_axis, view.up_axis):
            step = np.eye(3)[axis]
            moved_x, moved_y = screen.screen_point(step) - screen.screen_point(np.zeros(3))
            assert np.sign(moved_x) == np.sign(patient_step(volume, axis) @ right)
            assert np.sign(-moved_y) == np.sign(patient_step(volume, axis) @ up)


def test_the_left_anterior_superior_corner_shows_at_the_expected_corners():
    volume = phantom(CORONAL_AXES)
    corner = (5, 0, 0)  # x most left, y most superior, z most anterior
    axial, coronal, sagittal = slice_orientations(volume)
    assert slice_pixels(volume, axial, 0)[0, -1] == value_at(corner)  # anterior up, left right
    assert slice_pixels(volume, coronal, 0)[0, -1] == value_at(corner)  # superior up, left right
    assert slice_pixels(volume, sagittal, 5)[0, 0] == value_at(corner)  # anterior left


def test_a_sagittal_acquisition_shows_the_patient_right_on_the_screen_left():
    volume = phantom(SAGITTAL_AXES)
    axial = slice_orientations(volume)[0]
    assert (axial.axis, axial.right_axis, axial.right_sign) == (1, 2, -1)  # z runs to the right
    right_most = slice_pixels(volume, axial, 3)[:, 0]  # the screen's left column: z = 4
    assert right_most.tolist() == [value_at((x, 3, 4)) for x in range(6)]  # anterior (−x) up


def test_an_oblique_scan_takes_the_nearest_axis_for_each_patient_direction():
    turn = np.radians(30.0)
    axes = ((0.0, 0.0, 1.0), (np.cos(turn), np.sin(turn), 0.0), (-np.sin(turn), np.cos(turn), 0.0))
    volume_axes, signs = patient_axis_map(np.array(axes))
    assert volume_axes == (1, 2, 0) and signs.tolist() == [1.0, 1.0, 1.0]


# -- clipping planes ------------------------------------------------------------------------


def test_a_plane_across_the_slice_is_a_line_from_edge_to_edge():
    volume = phantom()
    screen = SliceScreen.fit(volume, slice_orientations(volume)[0], AREA_PX)
    plane = ClipPlane(point_xyz=(11.0, 0.0, 0.0), normal_xyz=(2.0, 0.0, 0.0))  # x index 2
    ends = screen.plane_segment(volume, plane, 2)
    x = 112.5 + 2.5 * 12.5
    np.testing.assert_allclose(sorted(ends.tolist(), key=lambda end: end[1]), [[x, 0], [x, 200]])


def test_an_oblique_plane_line_ends_on_the_rectangle_and_lies_in_the_plane():
    volume = phantom()
    screen = SliceScreen.fit(volume, slice_orientations(volume)[0], AREA_PX)
    plane = ClipPlane(point_xyz=(11.25, -2.0, 2.0), normal_xyz=(1.0, 1.0, 0.0))
    ends = screen.plane_segment(volume, plane, 3)
    # x + y = 9.25 mm crosses the left edge (x 9.75 mm) at y −0.5 and the right edge (x 12.75)
    # at y −3.5, both between the bottom and top edges (y −6 and 2)
    on_left_or_right = np.isclose(ends[:, 0], 112.5) | np.isclose(ends[:, 0], 187.5)
    assert on_left_or_right.all()
    points = physical_position(volume, screen.index_at(ends, 3))
    np.testing.assert_allclose(points[:, 0] + points[:, 1], 9.25)
    np.testing.assert_allclose(sorted(points[:, 0]), [9.75, 12.75])
    np.testing.assert_allclose(points[:, 2], 3.0)


def test_a_plane_parallel_to_the_slice_or_beyond_it_has_no_line():
    volume = phantom()
    screen = SliceScreen.fit(volume, slice_orientations(volume)[0], AREA_PX)
    parallel = ClipPlane(point_xyz=(11.0, 0.0, 2.0), normal_xyz=(0.0, 0.0, 1.0))
    assert screen.plane_segment(volume, parallel, 2) is None
    assert screen.dragged_plane_point(volume, parallel, np.array([10.0, 0.0])) is None
    beyond = ClipPlane(point_xyz=(99.0, 0.0, 0.0), normal_xyz=(1.0, 0.0, 0.0))
    assert screen.plane_segment(volume, beyond, 2) is None


def test_dragging_a_plane_moves_its_point_along_the_normal_by_the_physical_drag():
    volume = phantom()
    screen = SliceScreen.fit(volume, slice_orientations(volume)[0], AREA_PX)  # 25 px per mm
    plane = ClipPlane(point_xyz=(11.0, 0.0, 0.0), normal_xyz=(-1.0, 0.0, 0.0))
    moved = screen.dragged_plane_point(volume, plane, np.array([25.0, 40.0]))
    np.testing.assert_allclose(moved, (12.0, 0.0, 0.0), atol=1e-12)  # 1 mm to the right
    across = ClipPlane(point_xyz=(11.0, 0.0, 0.0), normal_xyz=(0.0, 3.0, 0.0))
    moved = screen.dragged_plane_point(volume, across, np.array([25.0, 50.0]))
    np.testing.assert_allclose(moved, (11.0, 2.0, 0.0), atol=1e-12)  # 2 mm down: y grows


def test_dragging_in_a_flipped_view_follows_the_screen():
    volume = phantom(CORONAL_AXES)
    axial = slice_orientations(volume)[0]  # anterior (−z) up
    screen = SliceScreen.fit(volume, axial, AREA_PX)
    mm_per_px = volume.spacing[2] * screen.rows / screen.height_px
    plane = ClipPlane(point_xyz=(11.0, 0.0, 2.0), normal_xyz=(0.0, 0.0, 1.0))
    moved = screen.dragged_plane_point(volume, plane, np.array([0.0, -10.0]))  # up: anterior
    np.testing.assert_allclose(moved, (11.0, 0.0, 2.0 - 10.0 * mm_per_px))


def test_an_oblique_plane_dragged_keeps_its_line_under_the_pointer():
    volume = phantom()
    screen = SliceScreen.fit(volume, slice_orientations(volume)[0], AREA_PX)
    plane = ClipPlane(point_xyz=(11.25, -2.0, 2.0), normal_xyz=(1.0, 2.0, 0.5))
    grabbed = screen.plane_segment(volume, plane, 2).mean(axis=0)
    moved_px = np.array([14.0, 9.0])
    point = screen.dragged_plane_point(volume, plane, moved_px)
    assert point != plane.point_xyz
    line = screen.plane_segment(volume, plane.model_copy(update={"point_xyz": point}), 2)
    assert distance_to_segment(grabbed + moved_px, line) == pytest.approx(0.0, abs=1e-9)
    assert distance_to_segment(grabbed, line) > 5.0


def test_the_distance_to_a_segment_is_to_its_nearest_point():
    segment = np.array([[0.0, 0.0], [10.0, 0.0]])
    assert distance_to_segment(np.array([4.0, 3.0]), segment) == 3.0
    assert distance_to_segment(np.array([13.0, 4.0]), segment) == 5.0


# -- grey window ----------------------------------------------------------------------------


def test_a_horizontal_drag_changes_the_width_and_a_vertical_one_the_level():
    per_px = 1000.0 / WINDOW_DRAG_PX
    assert dragged_window((0.0, 100.0), (50.0, 0.0), (0.0, 1000.0)) == (
        50.0 - (100 + 50 * per_px) / 2,
        50.0 + (100 + 50 * per_px) / 2,
    )
    assert dragged_window((0.0, 100.0), (0.0, -25.0), (0.0, 1000.0)) == (
        25.0 * per_px,
        100.0 + 25.0 * per_px,
    )


def test_the_window_stays_open_however_far_it_is_narrowed():
    low, high = dragged_window((0.0, 100.0), (-5000.0, 0.0), (0.0, 1000.0))
    assert high - low == pytest.approx(MIN_WINDOW_FRACTION * 1000.0) and (low + high) / 2 == 50.0
    low, high = dragged_window((7.0, 8.0), (-5000.0, 0.0), (3.0, 3.0))  # a constant volume
    assert high - low == pytest.approx(MIN_WINDOW_FRACTION) and low < high


def test_grey_levels_go_from_black_at_low_to_white_at_high():
    values = np.array([-10.0, 0.0, 25.0, 50.0, 100.0, 200.0])
    assert grey_levels(values, (0.0, 100.0)).tolist() == [0, 0, 64, 128, 255, 255]
