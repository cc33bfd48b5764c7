"""Sort-last frames (``volvis.render.distributed``) cast part by part in this process: every
technique, view and clipping equals the whole frame within 1/255."""

from __future__ import annotations

import math

import numpy as np
import pytest
from tests.render.helpers import BEHIND, PERSPECTIVE, TURNED, blob_volume, settings_for

from volvis.model import (
    Camera,
    IsoSurface,
    Projection,
    RenderMode,
    RenderSettings,
    Sampling,
    Shading,
    TransferFunction2D,
    TriangleWidget,
)
from volvis.model.settings import Clip, ClipPlane
from volvis.render import distributed, render
from volvis.render.arguments import background_rgb, jitter_world
from volvis.render.derived import kernel_data
from volvis.render.distributed import (
    cast_on_worker,
    merge,
    over,
    part_volume,
    parts_of,
    split_volume,
    visibility_order,
)
from volvis.render.kernels.layers import lay_over
from volvis.render.rays import ray_parameters
from volvis.render.registry import MODES, Merge

ONE_LEVEL = 1.0 / 255.0
SIZE = (40, 32)


def sort_last(volume, settings: RenderSettings, parts: int, brick: int = 8) -> np.ndarray:
    """The frame of ``settings`` (no cut) merged from ``parts`` parts cast here
    (``distributed.sort_last`` with ``cast_on_worker`` in this process)."""
    width, height = settings.image.width, settings.image.height
    shape = kernel_data(volume).shape
    rays = ray_parameters(
        volume, shape, settings.camera, width, height, settings.clip,
        jitter_world(volume, settings),
    )  # fmt: skip
    ghost = math.ceil(settings.sampling.step_voxels) + 3
    tree, pieces = parts_of(shape, parts, ghost, brick)
    volumes = [
        part_volume(np.ascontiguousarray(volume.data[piece.voxels]), volume.spacing,
                    volume.value_range)
        for piece in pieces
    ]  # fmt: skip

    def cast(rays_of, crossings):
        return {
            index: cast_on_worker(volumes[index], settings, rays_of[index], 1, crossing)
            for index, crossing in crossings.items()
        }

    rgba, _samples = distributed.sort_last(volume, settings, rays, tree, pieces, cast)
    image = np.empty((height, width, 3), np.float32)
    image[...] = background_rgb(settings)
    lay_over(rgba, image, 1.0)
    return image


def _widgets() -> TransferFunction2D:
    return TransferFunction2D(
        widgets=(
            TriangleWidget(intensity=150.0, radius=45.0, g_max=60.0, color=(1.0, 0.6, 0.3),
                           opacity=0.35),
        )
    )  # fmt: skip


def _settings(volume, mode: RenderMode, camera: Camera = TURNED, **fields) -> RenderSettings:
    """Small frames of ``mode`` seen by ``camera`` (early termination at its default)."""
    if mode is RenderMode.TF2D:
        fields.setdefault("tf2d", _widgets())
    if mode is RenderMode.ISOSURFACE:
        fields.setdefault("isosurface", IsoSurface(value=120.0))
    return settings_for(volume, size=SIZE, mode=mode, camera=camera, **fields)


@pytest.fixture(scope="module")
def volume():
    return blob_volume("uint8", shape_zyx=(30, 34, 38))


@pytest.mark.parametrize("mode", [m for m in RenderMode if MODES[m].merge is not None])
@pytest.mark.parametrize("parts", [2, 7])
def test_every_technique_equals_the_whole_frame(mode, parts):
    volume = blob_volume("uint8", shape_zyx=(30, 34, 38), inverted=mode is RenderMode.MINIP)
    settings = _settings(volume, mode)
    whole = render(volume, settings).image
    assert np.abs(sort_last(volume, settings, parts) - whole).max() <= ONE_LEVEL
    assert np.abs(whole - background_rgb(settings)).max() > 0.1  # the volume shows


@pytest.mark.parametrize(
    "mode", [RenderMode.COMPOSITE, RenderMode.TF2D, RenderMode.ISOSURFACE, RenderMode.AVERAGE]
)
@pytest.mark.parametrize("octant", range(8))
def test_views_from_every_octant(volume, mode, octant):
    azimuth = 45.0 + 90.0 * (octant % 4)
    elevation = 30.0 if octant < 4 else -30.0
    camera = Camera.from_angles(azimuth_deg=azimuth, elevation_deg=elevation, zoom=1.6)
    if octant % 2:
        camera = camera.model_copy(update={"projection": Projection.PERSPECTIVE})
    settings = _settings(volume, mode, camera, shading=Shading(enabled=True))
    assert np.abs(sort_last(volume, settings, 8) - render(volume, settings).image).max() <= (
        ONE_LEVEL
    )


@pytest.mark.parametrize("mode", [RenderMode.COMPOSITE, RenderMode.MIP, RenderMode.ISOSURFACE])
def test_eye_inside_the_volume(volume, mode):
    camera = PERSPECTIVE.model_copy(update={"fov_deg": 160.0})  # 0.09 diagonals from the centre
    settings = _settings(volume, mode, camera)
    eye = ray_parameters(volume, volume.data.shape, camera, 8, 8)[0]["origin"].tolist()
    assert np.all(np.abs(eye) < np.asarray(volume.shape_xyz) / 2 - 1), "the eye is inside"
    assert np.abs(sort_last(volume, settings, 8) - render(volume, settings).image).max() <= (
        ONE_LEVEL
    )


@pytest.mark.parametrize("step", [1.0, 0.5, 2.0])
def test_axis_aligned_rays_take_samples_on_the_faces_once(volume, step):
    """Looking down z with whole steps, samples lie exactly on the parts' faces."""
    camera = Camera.from_angles(azimuth_deg=0.0, elevation_deg=0.0, zoom=1.3)
    for mode in (RenderMode.AVERAGE, RenderMode.COMPOSITE):
        sampling = Sampling(step_voxels=step, early_termination=1.0)
        settings = _settings(volume, mode, camera, sampling=sampling)
        assert np.abs(sort_last(volume, settings, 8) - render(volume, settings).image).max() <= (
            ONE_LEVEL
        )


@pytest.mark.parametrize(
    "sampling",
    [
        Sampling(pre_integrated=True, step_voxels=2.0, early_termination=1.0),
        Sampling(jitter=True, step_voxels=1.5, early_termination=1.0),
    ],
)
def test_sampling_options(volume, sampling):
    settings = _settings(
        volume, RenderMode.COMPOSITE, BEHIND, sampling=sampling, shading=Shading(enabled=True)
    )
    assert np.abs(sort_last(volume, settings, 6) - render(volume, settings).image).max() <= (
        ONE_LEVEL
    )


@pytest.mark.parametrize("mode", [RenderMode.COMPOSITE, RenderMode.TF2D, RenderMode.ISOSURFACE])
@pytest.mark.parametrize("termination", [0.95, 0.5])
def test_early_termination_across_parts(volume, mode, termination):
    """A ray that reaches the threshold only with the parts in front of it is cast again by
    its part, stopping where the whole frame's ray stops: the same pixels."""
    sampling = Sampling(early_termination=termination)
    settings = _settings(volume, mode, BEHIND, sampling=sampling, shading=Shading(enabled=True))
    difference = np.abs(sort_last(volume, settings, 8) - render(volume, settings).image)
    assert difference.max() <= 1.0 - termination + 1e-6
    assert np.mean(difference.max(axis=2) <= ONE_LEVEL) >= 0.9
    assert difference.max() <= ONE_LEVEL


def test_the_crossing_pixels_are_those_that_reach_the_threshold_across_parts():
    front = ((0, 1, 0, 3), np.array([[[0.2, 0.2, 0.2, 0.5], [0, 0, 0, 0], [0.5, 0.5, 0.5, 0.995]]],
                                    np.float32))  # fmt: skip
    back = ((0, 1, 0, 3), np.array([[[0.9, 0.0, 0.0, 0.99]] * 3], np.float32))
    _out, (none, (box, where, stop)) = over([front, back], (1, 3), 0.99)
    assert none is None and box == (0, 1, 0, 3)
    assert where.tolist() == [[True, False, False]]  # no front; terminated in front
    assert stop[0, 0] == pytest.approx((0.99 - 0.5) / 0.5)


def test_crop_box_and_clipping_plane(volume):
    clip = Clip(
        box=((4.0, 3.0, 2.0), (30.0, 28.0, 25.0)),
        planes=(ClipPlane(point_xyz=(19.0, 17.0, 14.0), normal_xyz=(0.3, -0.5, 0.8)),),
    )
    for mode in (RenderMode.COMPOSITE, RenderMode.MIP):
        settings = _settings(volume, mode, clip=clip)
        assert np.abs(sort_last(volume, settings, 7) - render(volume, settings).image).max() <= (
            ONE_LEVEL
        )


def test_anisotropic_int16():
    volume = blob_volume("int16", spacing=(0.7, 1.0, 1.9), shape_zyx=(20, 36, 30))
    for mode in (RenderMode.COMPOSITE, RenderMode.MINIP, RenderMode.ISOSURFACE):
        fields = {"isosurface": IsoSurface(value=800.0)} if mode is RenderMode.ISOSURFACE else {}
        settings = _settings(volume, mode, PERSPECTIVE, **fields)
        assert np.abs(sort_last(volume, settings, 5) - render(volume, settings).image).max() <= (
            ONE_LEVEL
        )


def test_split_tiles_the_volume_on_bricks():
    tree, boxes = split_volume((30, 70, 130), 6, brick=16)
    assert len(boxes) == 6
    voxels = np.zeros((30, 70, 130), np.int64)
    for lower, upper in boxes:
        low = [0 if math.isinf(v) else int(v) for v in lower]
        high = [n if math.isinf(v) else int(v) for v, n in zip(upper, (130, 70, 30), strict=True)]
        assert all(v % 16 == 0 for v in low)
        voxels[low[2] : high[2], low[1] : high[1], low[0] : high[0]] += 1
    assert np.all(voxels == 1)
    rays = ray_parameters(blob_volume(shape_zyx=(30, 70, 130)), (30, 70, 130), TURNED, 8, 8)
    assert sorted(visibility_order(tree, rays)) == list(range(6))


def test_visibility_order_follows_the_rays():
    """Orthographic: each part comes before every part whose centre lies further along the
    view direction across a plane; perspective: the eye's part first."""
    volume = blob_volume(shape_zyx=(32, 32, 32))
    tree, boxes = split_volume((32, 32, 32), 8, brick=8)
    centres = np.array([[(max(lo, 0) + min(hi, 32)) / 2 for lo, hi in zip(*box, strict=True)]
                        for box in boxes])  # fmt: skip
    for camera in (TURNED, BEHIND):
        rays = ray_parameters(volume, (32, 32, 32), camera, 8, 8)
        direction = np.array(rays[0]["direction"].tolist())
        depths = centres[visibility_order(tree, rays)] @ direction
        assert np.all(np.diff(depths) > -16.0)  # octants of a cube: front to back
        assert depths[0] == depths.min() and depths[-1] == depths.max()
    inside = PERSPECTIVE.model_copy(update={"fov_deg": 160.0, "pan": (3.0, 2.0)})
    rays = ray_parameters(volume, (32, 32, 32), inside, 8, 8)
    eye = np.array(rays[0]["origin"].tolist()) + 15.5
    assert np.all((eye > 0.0) & (eye < 31.0)), "the eye is inside the volume"
    first = boxes[visibility_order(tree, rays)[0]]
    assert all(lo <= e < hi for lo, hi, e in zip(*first, eye, strict=True))


def test_merge_stops_behind_a_terminated_part():
    front = ((0, 1, 0, 2), np.array([[[0.5, 0.5, 0.5, 0.995], [0.2, 0.2, 0.2, 0.4]]], np.float32))
    back = ((0, 1, 0, 2), np.array([[[1.0, 0.0, 0.0, 1.0], [1.0, 0.0, 0.0, 1.0]]], np.float32))
    out = merge([front, back], Merge.OVER, (1, 2), 0.99)
    assert np.allclose(out[0, 0], [0.5, 0.5, 0.5, 0.995])
    assert np.allclose(out[0, 1], [0.8, 0.2, 0.2, 1.0])
    assert np.allclose(merge([front, back], Merge.OVER, (1, 2), 1.0)[0, 0, 0], 0.505)


def test_merge_weights_means_by_samples_and_keeps_misses_clear():
    first = ((0, 1, 0, 1), np.array([[[0.2, 3.0, 0.0, 1.0]]], np.float32))
    second = ((0, 1, 0, 2), np.array([[[0.6, 1.0, 0.0, 1.0], [1.7, 2.0, 0.0, 1.0]]], np.float32))
    out = merge([first, second], Merge.MEAN, (2, 2), 0.99)
    assert np.isclose(out[0, 0, 0], 0.3) and out[0, 0, 3] == 1.0
    assert out[0, 1, 0] == 1.0  # clipped
    assert np.all(out[1] == 0.0)
    assert merge([first, second], Merge.MIN, (2, 2), 0.99)[0, 0, 0] == pytest.approx(0.2)
    assert merge([first, second], Merge.MAX, (2, 2), 0.99)[0, 0, 0] == pytest.approx(0.6)
