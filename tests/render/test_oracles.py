"""NumPy oracles that both the reference renderer and the engine must satisfy.

Each test builds a case whose answer is known in closed form (a maximum along an axis, a slice,
``1 − (1 − α)^n``, the triangle-widget formula, a Phong term) and checks every renderer.
"""

from __future__ import annotations

import numpy as np
import pytest
from tests.render.helpers import (
    IDENTITY,
    blob_volume,
    constant_tf,
    random_volume,
    settings_for,
    voxel_camera,
    voxel_settings,
)

from volvis.model import (
    Camera,
    ControlPoint,
    ImageSettings,
    IsoSurface,
    Projection,
    RenderMode,
    Sampling,
    Shading,
    SlicerSettings,
    TransferFunction1D,
    TransferFunction2D,
    TriangleWidget,
    Volume,
)

#: Noise volume (z, y, x) = (15, 20, 16): x and z sides of 16 and 15 voxels, odd depth.
NOISE_SHAPE = (15, 20, 16)
#: The camera that looks down +z (180° about y): right = −x, up = +y, both exact.
LOOK_UP_Z = (0.0, 0.0, 1.0, 0.0)


def grey(volume: Volume, values: np.ndarray) -> np.ndarray:
    """Expected RGB of grey values under the default window (low = 0, high = volume max)."""
    return np.repeat((values / volume.value_range[1])[..., None], 3, axis=-1)


def z_projection_image(values_yx: np.ndarray, towards_plus_z: bool) -> np.ndarray:
    """Image of a (y, x) map seen along z: row 0 is the largest y; +z views mirror x."""
    image = np.flipud(values_yx)
    return image[:, ::-1] if towards_plus_z else image


@pytest.mark.parametrize("towards_plus_z", [False, True], ids=["view-z", "view+z"])
@pytest.mark.parametrize(
    ("mode", "reduce"),
    [(RenderMode.MIP, np.max), (RenderMode.MINIP, np.min), (RenderMode.AVERAGE, np.mean)],
)
def test_axis_aligned_projection_equals_numpy_reduction(renderer, mode, reduce, towards_plus_z):
    volume = random_volume(NOISE_SHAPE)
    size = (16, 20)
    rotation = LOOK_UP_Z if towards_plus_z else (1.0, 0.0, 0.0, 0.0)
    settings = voxel_settings(
        volume, size, voxel_camera(volume, size, rotation=rotation), mode=mode
    )
    expected = grey(volume, z_projection_image(reduce(volume.data, axis=0), towards_plus_z))
    image = renderer.render(volume, settings)
    np.testing.assert_allclose(image, expected, atol=renderer.exact_atol, rtol=0)


@pytest.mark.parametrize(
    ("angles", "expected_of"),
    [
        ({"azimuth_deg": 90.0}, lambda m: np.flipud(m.max(axis=2).T)[:, ::-1]),
        ({"elevation_deg": 90.0}, lambda m: m.max(axis=1)),
    ],
    ids=["view-x", "view-y"],
)
def test_mip_along_x_and_y_equals_numpy_max(renderer, angles, expected_of):
    # Zero faces: whether a ray grazing the box face hits it or not, its pixel is black.
    volume = random_volume((16, 16, 16), shell=True)
    size = (16, 16)
    rotation = Camera.from_angles(**angles, start=IDENTITY).rotation
    settings = voxel_settings(volume, size, voxel_camera(volume, size, rotation=rotation))
    settings = settings.model_copy(update={"mode": RenderMode.MIP})
    image = renderer.render(volume, settings)
    np.testing.assert_allclose(image, grey(volume, expected_of(volume.data)), atol=1e-6, rtol=0)


@pytest.mark.parametrize("depth_index", [0, 4, 7, 14])
def test_axis_aligned_slice_equals_data_slice(renderer, depth_index):
    volume = random_volume(NOISE_SHAPE)
    size = (16, 20)
    offset = (NOISE_SHAPE[0] - 1) / 2.0 - depth_index  # view −z: world z = −offset
    settings = voxel_settings(
        volume, size, mode=RenderMode.SLICER, slicer=SlicerSettings(offset=offset)
    )
    expected = grey(volume, np.flipud(volume.data[depth_index]).astype(np.float64))
    np.testing.assert_allclose(
        renderer.render(volume, settings), expected, atol=renderer.exact_atol, rtol=0
    )


def test_slice_through_the_tf_lies_over_the_background(renderer):
    volume = random_volume(NOISE_SHAPE)
    size = (16, 20)
    background = (0.2, 0.4, 0.6)
    settings = voxel_settings(
        volume,
        size,
        mode=RenderMode.SLICER,
        slicer=SlicerSettings(use_tf=True),
        image=ImageSettings(width=size[0], height=size[1], background=background),
    )
    rgba = settings.tf1d.evaluate(np.flipud(volume.data[NOISE_SHAPE[0] // 2]))
    expected = rgba[..., 3:] * rgba[..., :3] + (1 - rgba[..., 3:]) * np.asarray(background)
    np.testing.assert_allclose(
        renderer.render(volume, settings), expected, atol=renderer.tf_atol, rtol=0
    )


@pytest.mark.parametrize("offset", [0.0, 3.5])
def test_perspective_slice_is_the_orthographic_slice_scaled_by_distance(renderer, offset):
    volume = blob_volume("float32")
    camera = Camera.from_angles(azimuth_deg=25.0, elevation_deg=-15.0, pan=(1.5, -0.5), zoom=1.3)
    perspective = camera.model_copy(update={"projection": Projection.PERSPECTIVE, "fov_deg": 40.0})
    distance = volume.diagonal / (2.0 * np.tan(np.radians(40.0) / 2.0))
    # Both cameras map pixels to the same points on the plane when the ortho zoom shrinks by
    # distance / (distance + offset) (the perspective footprint grows with the plane's depth).
    scaled = camera.model_copy(update={"zoom": camera.zoom * distance / (distance + offset)})
    slicer = SlicerSettings(offset=offset)
    ortho_image = renderer.render(
        volume, settings_for(volume, mode=RenderMode.SLICER, camera=scaled, slicer=slicer)
    )
    perspective_image = renderer.render(
        volume, settings_for(volume, mode=RenderMode.SLICER, camera=perspective, slicer=slicer)
    )
    assert ortho_image.max() > 0.5
    np.testing.assert_allclose(perspective_image, ortho_image, atol=renderer.tf_atol, rtol=0)


def test_narrow_perspective_mip_approaches_orthographic(renderer):
    volume = blob_volume("float32")
    camera = Camera.from_angles(azimuth_deg=-30.0, elevation_deg=20.0)
    narrow = camera.model_copy(update={"projection": Projection.PERSPECTIVE, "fov_deg": 1.5})
    ortho_image = renderer.render(volume, settings_for(volume, mode=RenderMode.MIP, camera=camera))
    narrow_image = renderer.render(volume, settings_for(volume, mode=RenderMode.MIP, camera=narrow))
    assert np.abs(narrow_image - ortho_image).max() < 0.05


def constant_volume(value: float = 100.0, shape_zyx=(16, 16, 16)) -> Volume:
    """A float32 volume holding one value everywhere (its gradient is zero)."""
    return Volume(np.full(shape_zyx, value, dtype=np.float32), name="constant")


@pytest.mark.parametrize("shading", [False, True], ids=["unshaded", "zero-gradient-shaded"])
@pytest.mark.parametrize("step_voxels", [1.0, 0.5])
@pytest.mark.parametrize("alpha", [0.05, 0.3])
def test_constant_volume_composites_to_closed_form(renderer, alpha, step_voxels, shading):
    volume = constant_volume()
    size = (16, 16)
    colour, background = np.array([1.0, 0.5, 0.25]), np.array([0.2, 0.3, 0.4])
    settings = voxel_settings(
        volume,
        size,
        mode=RenderMode.COMPOSITE,
        tf1d=constant_tf(alpha, tuple(colour)),
        sampling=Sampling(step_voxels=step_voxels, early_termination=1.0),
        shading=Shading(enabled=shading),
        image=ImageSettings(width=16, height=16, background=tuple(background)),
    )
    samples = round(15 / step_voxels) + 1  # 16 voxels deep: 15 voxel lengths, both ends sampled
    transparency = (1.0 - alpha) ** (samples * step_voxels)
    expected = (1.0 - transparency) * colour + transparency * background
    image = renderer.render(volume, settings)
    np.testing.assert_allclose(image, np.broadcast_to(expected, image.shape), atol=renderer.tf_atol)


def test_early_termination_stops_after_the_sample_that_reaches_the_threshold(renderer):
    volume = constant_volume()
    settings = voxel_settings(
        volume,
        (16, 16),
        mode=RenderMode.COMPOSITE,
        tf1d=constant_tf(0.3),
        sampling=Sampling(early_termination=0.9),
    )
    # 1 − 0.7^6 = 0.882 < 0.9 ≤ 1 − 0.7^7 = 0.918: the 7th sample is the last one.
    expected = 1.0 - 0.7**7
    image = renderer.render(volume, settings)
    np.testing.assert_allclose(image, np.full(image.shape, expected), atol=renderer.tf_atol)


# The triangle widget of the 2-D TF oracles: apex (100, g_base=2), top edge 60..140 at g_max=10,
# cut off below g_min=4; r = radius / (g_max − g_base) = 5.
WIDGET = TriangleWidget(
    intensity=100.0,
    radius=40.0,
    opacity=0.5,
    color=(0.2, 0.6, 1.0),
    g_base=2.0,
    g_min=4.0,
    g_max=10.0,
)


def levoy_opacity(value: float, gradient: float) -> float:
    """The docs/rendering.md formula for ``WIDGET``, written out for the oracle."""
    g_rel = gradient - 2.0
    if not 4.0 <= gradient <= 10.0 or g_rel <= 0:
        return 0.0
    distance = abs(100.0 - value)
    return 0.5 * (1.0 - distance / (5.0 * g_rel)) if distance <= 5.0 * g_rel else 0.0


@pytest.mark.parametrize(
    ("value", "gradient", "alpha"),
    [
        (100.0, 6.0, 0.5),  # on the axis of the triangle
        (110.0, 6.0, 0.25),  # halfway to the edge: r·g' = 20
        (90.0, 6.0, 0.25),
        (120.0, 6.0, 0.0),  # on the edge
        (100.0, 3.9, 0.0),  # below g_min: cut off even on the axis
        (105.0, 4.0, 0.25),  # exactly g_min: r·g' = 10
        (130.0, 10.0, 0.125),  # exactly g_max: r·g' = 40
        (100.0, 10.5, 0.0),  # above g_max
    ],
)
def test_triangle_widget_opacity_follows_the_design_formula(value, gradient, alpha):
    assert levoy_opacity(value, gradient) == pytest.approx(alpha)
    rgba = TransferFunction2D(widgets=(WIDGET,)).evaluate(np.array(value), np.array(gradient))
    assert rgba[3] == pytest.approx(alpha, abs=1e-12)


def test_levoy_apex_widget_is_opaque_only_at_its_value_where_the_gradient_is_zero():
    apex = TriangleWidget(intensity=50.0, radius=10.0, opacity=0.8, g_max=5.0)
    rgba = TransferFunction2D(widgets=(apex,)).evaluate(np.array([50.0, 51.0]), np.zeros(2))
    np.testing.assert_allclose(rgba[:, 3], [0.8, 0.0])


def test_two_widgets_combine_opacity_and_weight_colours():
    second = TriangleWidget(
        intensity=110.0, radius=40.0, opacity=0.4, color=(1.0, 0.0, 0.0), g_max=10.0
    )
    rgba = TransferFunction2D(widgets=(WIDGET, second)).evaluate(np.array(110.0), np.array(6.0))
    alpha_1, alpha_2 = 0.25, 0.4  # second: on its own axis
    assert rgba[3] == pytest.approx(1.0 - (1.0 - alpha_1) * (1.0 - alpha_2))
    expected = (alpha_1 * np.array(WIDGET.color) + alpha_2 * np.array(second.color)) / 0.65
    np.testing.assert_allclose(rgba[:3], expected)


def ramp_volume(slope: float, shape_zyx=(16, 16, 17)) -> Volume:
    """``f = 100 + slope·(x − 8)``: constant along each z ray, ``|∇f| = slope`` everywhere."""
    x = np.arange(shape_zyx[2], dtype=np.float64)
    data = np.broadcast_to(100.0 + slope * (x - 8.0), shape_zyx).astype(np.float32)
    return Volume(data, name=f"ramp-{slope}")


@pytest.mark.parametrize("slope", [3.0, 4.0, 6.0, 10.0, 11.0])
def test_tf2d_render_of_a_ramp_follows_the_widget_edges(renderer, slope):
    volume = ramp_volume(slope)
    size = (17, 16)
    settings = voxel_settings(
        volume, size, mode=RenderMode.TF2D, tf2d=TransferFunction2D(widgets=(WIDGET,))
    )
    alpha = np.array([levoy_opacity(100.0 + slope * (x - 8.0), slope) for x in range(17)])
    opacity = 1.0 - (1.0 - alpha) ** 16  # 16 samples along z
    expected = np.broadcast_to(opacity[None, :, None] * np.asarray(WIDGET.color), (16, 17, 3))
    image = renderer.render(volume, settings)
    np.testing.assert_allclose(image, expected, atol=renderer.tf_atol, rtol=0)


@pytest.mark.parametrize("two_sided", [False, True])
@pytest.mark.parametrize("rising_towards_eye", [False, True])
def test_shading_lights_faces_turned_to_the_eye(renderer, rising_towards_eye, two_sided):
    # View −z, eye on the +z side. N = −∇f / |∇f|: where f rises towards the eye, N points away.
    z = np.arange(16, dtype=np.float32)
    ramp = 10.0 * (z if rising_towards_eye else 15.0 - z)
    volume = Volume(np.broadcast_to(ramp[:, None, None], (16, 16, 16)).copy(), name="z-ramp")
    shading = Shading(enabled=True, two_sided=two_sided)
    settings = voxel_settings(
        volume, (16, 16), mode=RenderMode.COMPOSITE, tf1d=constant_tf(0.2), shading=shading
    )
    facing = 1.0 if (two_sided or not rising_towards_eye) else 0.0
    intensity = shading.ambient + shading.diffuse * facing + shading.specular * facing
    expected = intensity * (1.0 - 0.8**16)
    image = renderer.render(volume, settings)
    np.testing.assert_allclose(image, np.full(image.shape, expected), atol=renderer.tf_atol)


def sphere_volume(n: int = 21, radius: float = 7.0) -> Volume:
    """float32 ``radius − distance from the centre``: positive inside a sphere."""
    axis = np.arange(n, dtype=np.float64) - (n - 1) / 2.0
    z, y, x = np.meshgrid(axis, axis, axis, indexing="ij")
    return Volume((radius - np.sqrt(x * x + y * y + z * z)).astype(np.float32), name="sphere")


@pytest.mark.parametrize("mode", [RenderMode.ISOSURFACE, RenderMode.COMPOSITE])
def test_phong_sphere_is_brightest_where_its_normal_faces_the_eye(renderer, mode):
    volume = sphere_volume()
    size = (21, 21)
    settings = voxel_settings(
        volume,
        size,
        mode=mode,
        isosurface=IsoSurface(value=0.0, color=(0.8, 0.8, 0.8)),
        tf1d=TransferFunction1D(
            points=(ControlPoint(value=0.0, a=0.0), ControlPoint(value=1.0, r=0.8, g=0.8, b=0.8))
        ),
        shading=Shading(enabled=True),
    )
    brightness = renderer.render(volume, settings).sum(axis=2)
    row, col = np.unravel_index(np.argmax(brightness), brightness.shape)
    assert (row, col) == (10, 10)
    centre_row = brightness[10, 10:]
    lit = centre_row[centre_row > 0]
    if mode == RenderMode.ISOSURFACE:
        assert np.all(np.diff(lit) <= 1e-6), "brightness must fall off towards the silhouette"
    assert lit[0] == pytest.approx(3 * 0.8 * (0.1 + 0.7 + 0.2), abs=0.03)
    assert lit[-1] < 0.5 * lit[0]


def test_isosurface_hit_is_refined_between_samples(renderer):
    # f = x·(15 − z): along a −z ray at column x the k-th sample is x·k, the crossing of iso sits
    # at k* = iso / x and the interpolated gradient there is exactly (k*, 0, −x).
    nz, nx = 16, 16
    z, x = np.meshgrid(np.arange(nz), np.arange(nx), indexing="ij")
    data = np.broadcast_to((x * (nz - 1 - z))[:, None, :], (nz, 16, nx)).astype(np.uint8)
    volume = Volume(data, name="iso-ramp")
    iso, colour = 37.5, np.array([0.9, 0.6, 0.3])
    shading = Shading()
    settings = voxel_settings(
        volume,
        (16, 16),
        mode=RenderMode.ISOSURFACE,
        isosurface=IsoSurface(value=iso, color=tuple(colour)),
    )
    columns = np.arange(nx, dtype=np.float64)
    with np.errstate(divide="ignore"):
        facing = columns / np.sqrt(columns**2 + (iso / columns) ** 2)
    intensity = shading.ambient + shading.diffuse * facing + shading.specular * facing**10
    expected = np.clip(intensity[:, None] * colour, 0.0, 1.0)
    expected[columns * (nz - 1) < iso] = 0.0  # these rays never reach the iso value
    image = renderer.render(volume, settings)
    np.testing.assert_allclose(image, np.broadcast_to(expected, image.shape), atol=renderer.tf_atol)


def composite_settings(volume: Volume, shaded: bool = True, **sampling):
    """A composite of the blob phantom through the default ramp TF, rotated camera."""
    return settings_for(
        volume,
        mode=RenderMode.COMPOSITE,
        camera=Camera.from_angles(azimuth_deg=35.0, elevation_deg=25.0, zoom=1.4),
        shading=Shading(enabled=shaded),
        sampling=Sampling(**sampling),
    )


def test_opacity_correction_makes_step_half_look_like_step_one(renderer):
    # Unshaded: with shading, normals of a thin shell change within half a voxel, which is
    # resolution, not opacity. Uncorrected, step 0.5 differs from step 1 by up to 0.25 here.
    volume = blob_volume("float32")
    faint = TransferFunction1D(
        points=(ControlPoint(value=0.0, a=0.0), ControlPoint(value=1.0, a=0.3))
    )
    base = composite_settings(volume, shaded=False).model_copy(update={"tf1d": faint})
    fine = base.model_copy(update={"sampling": Sampling(step_voxels=0.5)})
    coarse_image, fine_image = renderer.render(volume, base), renderer.render(volume, fine)
    assert coarse_image.max() > 0.8
    difference = np.abs(fine_image - coarse_image)
    assert difference.max() < 0.02
    assert difference.mean() < 0.002


def test_early_termination_changes_pixels_by_at_most_its_slack(renderer):
    volume = blob_volume("uint8")
    dense = TransferFunction1D(points=(ControlPoint(value=0.0, a=0.0), ControlPoint(value=60.0)))
    full = composite_settings(volume, early_termination=1.0).model_copy(update={"tf1d": dense})
    early = full.model_copy(update={"sampling": Sampling(early_termination=0.99)})
    difference = np.abs(renderer.render(volume, full) - renderer.render(volume, early))
    assert difference.max() > 0, "the case must terminate some rays early"
    assert difference.max() <= 0.01 + renderer.tf_atol


@pytest.mark.parametrize("size", [(32, 24), (31, 22)], ids=["whole-blocks", "clamped-edge"])
def test_interactive_frame_fills_blocks_with_the_centre_pixel(renderer, size):
    volume = blob_volume("uint8")
    settings = settings_for(
        volume, size=size, mode=RenderMode.MIP, camera=Camera.from_angles(20.0, 10.0)
    )
    full = renderer.render(volume, settings)
    quick = renderer.render(volume, settings, interactive=True)
    k = settings.sampling.interactive_factor
    height, width = size[1], size[0]
    for top in range(0, height, k):
        for left in range(0, width, k):
            centre = (min(top + k // 2, height - 1), min(left + k // 2, width - 1))
            block = quick[top : top + k, left : left + k]
            np.testing.assert_allclose(block, np.broadcast_to(full[centre], block.shape), atol=1e-7)


@pytest.mark.parametrize("mode", [RenderMode.MIP, RenderMode.SLICER])
def test_single_slice_volume_shows_its_slice(renderer, mode):
    # A box of zero thickness along z: every −z ray meets it in exactly one sample.
    volume = random_volume((1, 20, 16))
    settings = voxel_settings(volume, (16, 20), mode=mode)
    expected = grey(volume, np.flipud(volume.data[0]).astype(np.float64))
    np.testing.assert_allclose(
        renderer.render(volume, settings), expected, atol=renderer.exact_atol, rtol=0
    )
