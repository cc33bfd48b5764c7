"""The value probe against volumes whose answer is known in closed form.

The camera is ``voxel_camera``'s: looking down −z, one pixel one voxel, so pixel (row i,
column j) looks along the voxel column x = j, y = ny − 1 − i, entering at z = nz − 1, with
samples on the voxel centres at step 1.
"""

from __future__ import annotations

import numpy as np
import pytest
from tests.render.helpers import constant_tf, voxel_camera, voxel_settings

from volvis.model import (
    Camera,
    ControlPoint,
    IsoSurface,
    Projection,
    RenderMode,
    Sampling,
    SlicerSettings,
    TransferFunction1D,
    TransferFunction2D,
    TriangleWidget,
    Volume,
)
from volvis.render.probe import probe

SHAPE = (21, 21, 21)
SIZE = (21, 21)
#: The pixel looking along the voxel column x = 7, y = 21 − 1 − 6 = 14.
ROW, COLUMN = 6, 7
X, Y = 7, 14
ORIGIN = (10.0, -20.0, 30.0)


def noise() -> Volume:
    """float32 noise in [1, 2) (no ties), its corner voxel at ORIGIN."""
    data = 1.0 + np.random.default_rng(3).random(SHAPE).astype(np.float32)
    return Volume(data, origin=ORIGIN)


def probed(volume: Volume, mode: RenderMode, row: int = ROW, column: int = COLUMN, **fields):
    settings = voxel_settings(volume, SIZE, mode=mode, **fields)
    return probe(volume, settings, row, column)


def probed_constant(sampling: Sampling):
    """The probe of ``ROW, COLUMN`` on the noise under a constant TF of opacity 0.2."""
    volume = noise()
    settings = voxel_settings(
        volume,
        (SHAPE[2], SHAPE[1]),
        mode=RenderMode.COMPOSITE,
        tf1d=constant_tf(0.2),
        sampling=sampling,
    )
    return probe(volume, settings, ROW, COLUMN)


def assert_at_voxel(result, volume: Volume, z: int) -> None:
    assert result.index_xyz == pytest.approx((X, Y, z))
    assert result.position == pytest.approx((ORIGIN[0] + X, ORIGIN[1] + Y, ORIGIN[2] + z))
    assert result.value == pytest.approx(float(volume.data[z, Y, X]))


def test_compositing_shows_the_sample_where_the_opacity_reaches_one_half():
    volume = noise()
    # A = 1 − 0.8^(k + 1) reaches 0.5 at the fourth sample: 0.8^4 = 0.41.
    result = probed(volume, RenderMode.COMPOSITE, tf1d=constant_tf(0.2))
    assert result.what == "first visible"
    assert_at_voxel(result, volume, SHAPE[0] - 1 - 3)


def test_the_opacity_is_corrected_for_the_step():
    volume = noise()
    # Half steps: A = 1 − 0.8^(m / 2) after m samples reaches 0.5 at m = 7, 3 voxels in.
    result = probed(
        volume,
        RenderMode.COMPOSITE,
        tf1d=constant_tf(0.2),
        sampling=Sampling(step_voxels=0.5, early_termination=1.0),
    )
    assert_at_voxel(result, volume, SHAPE[0] - 1 - 3)


def test_a_lower_early_termination_threshold_is_reached_first():
    volume = noise()
    result = probed(
        volume,
        RenderMode.COMPOSITE,
        tf1d=constant_tf(0.2),
        sampling=Sampling(early_termination=0.3),
    )
    assert_at_voxel(result, volume, SHAPE[0] - 1 - 1)  # 1 − 0.8² = 0.36


def test_a_faint_ray_shows_the_sample_that_adds_the_most():
    data = np.zeros(SHAPE, np.uint8)
    data[4, Y, X] = 200
    data[12, Y, X] = 100
    volume = Volume(data, origin=ORIGIN)
    tf = TransferFunction1D(
        points=(ControlPoint(value=0.0, a=0.0), ControlPoint(value=255.0, a=255.0 / 200 * 0.3))
    )
    # Opacity 0.15 at z = 12 in front, 0.3 at z = 4 behind: 0.85 · 0.3 > 0.15, A stays below ½.
    result = probed(volume, RenderMode.COMPOSITE, tf1d=tf)
    assert_at_voxel(result, volume, 4)


def test_nothing_visible_and_a_ray_beside_the_volume_give_none():
    volume = noise()
    assert probed(volume, RenderMode.COMPOSITE, tf1d=constant_tf(0.0)) is None
    beside = voxel_camera(volume, SIZE, pan=(100.0, 0.0))
    assert probed(volume, RenderMode.MIP, camera=beside) is None


@pytest.mark.parametrize(
    ("mode", "pick", "what"),
    [(RenderMode.MIP, np.argmax, "maximum"), (RenderMode.MINIP, np.argmin, "minimum")],
)
def test_projections_show_the_extreme_sample_of_the_column(mode, pick, what):
    volume = noise()
    result = probed(volume, mode)
    assert result.what == what
    assert_at_voxel(result, volume, int(pick(volume.data[:, Y, X])))


def test_the_average_shows_the_mean_of_the_column():
    volume = noise()
    result = probed(volume, RenderMode.AVERAGE)
    assert result.what == "mean" and result.position is None
    assert result.value == pytest.approx(float(volume.data[:, Y, X].astype(np.float64).mean()))


def test_the_slicer_shows_the_plane_sample():
    volume = noise()
    centre = SHAPE[0] // 2
    result = probed(volume, RenderMode.SLICER, slicer=SlicerSettings(offset=3.0))
    assert result.what == "slice"
    assert_at_voxel(result, volume, centre - 3)  # the plane sits 3 along the view (−z)
    assert probed(volume, RenderMode.SLICER, slicer=SlicerSettings(offset=11.0)) is None


def sphere(radius: float) -> Volume:
    """``radius − distance from the centre voxel``: linear along the axes through the centre."""
    z, y, x = np.indices(SHAPE, dtype=np.float64) - SHAPE[0] // 2
    return Volume((radius - np.sqrt(x * x + y * y + z * z)).astype(np.float32), origin=ORIGIN)


@pytest.mark.parametrize("projection", list(Projection))
def test_the_isosurface_shows_the_refined_crossing(projection):
    volume = sphere(6.3)
    centre = SHAPE[0] // 2
    camera = voxel_camera(volume, SIZE, projection=projection)
    result = probed(
        volume,
        RenderMode.ISOSURFACE,
        row=centre,
        column=centre,
        camera=camera,
        isosurface=IsoSurface(value=0.0),
    )
    assert result.what == "surface"
    assert result.index_xyz == pytest.approx((centre, centre, centre + 6.3))
    assert result.value == pytest.approx(0.0, abs=1e-6)


def test_the_2d_transfer_function_classifies_by_value_and_gradient():
    ramp = np.broadcast_to(10.0 * np.arange(SHAPE[0])[:, None, None], SHAPE)
    volume = Volume(ramp.astype(np.float32), origin=ORIGIN)
    widget = TriangleWidget(intensity=50.0, radius=10.0, opacity=1.0, g_max=20.0)
    tf2d = TransferFunction2D(widgets=(widget,))
    settings = voxel_settings(volume, SIZE, mode=RenderMode.TF2D, tf2d=tf2d)
    volume.gradient()  # as the app does when a volume loads
    # |∇f| = 10 everywhere: the widget reaches ±5 around 50, so only the sample z = 5 is seen.
    result = probe(volume, settings, ROW, COLUMN)
    assert_at_voxel(result, volume, 5)
    assert result.gradient_magnitude == pytest.approx(10.0)
    fresh = Volume(volume.data, origin=ORIGIN)
    assert probe(fresh, settings, ROW, COLUMN) is None  # its gradient volume is not computed yet


def test_a_turned_camera_samples_along_its_own_view():
    volume = noise()
    side = Camera(rotation=(np.sqrt(0.5), 0.0, np.sqrt(0.5), 0.0), zoom=volume.diagonal / 21)
    result = probed(volume, RenderMode.MIP, row=ROW, column=10, camera=side)
    # Turned 90° about y: looking along −x, right = −z, row 6 at y = 14.
    column = volume.data[10, Y, :]
    assert result.index_xyz == pytest.approx((int(np.argmax(column)), Y, 10))
