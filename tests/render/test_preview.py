"""The preview shown while a kernel compiles: the frame's technique cast coarse in NumPy, placed
and coloured as the engine's frame (up to its coarse pixels and nearest-voxel samples)."""

from __future__ import annotations

import numpy as np
import pytest

from volvis.interaction import standard_view
from volvis.model import (
    Camera,
    ControlPoint,
    ImageSettings,
    Projection,
    RenderMode,
    RenderSettings,
    TransferFunction1D,
    Volume,
)
from volvis.model.settings import Clip, ClipPlane
from volvis.render import render
from volvis.render.preview import (
    PREVIEW_PIXELS,
    _step,
    _stride,
    preview_factor,
    preview_image,
    preview_label,
)


def _blocks() -> Volume:
    """Two bright blocks in opposite corners of an anisotropic box, one brighter."""
    data = np.zeros((20, 24, 32), dtype=np.uint8)
    data[2:8, 3:9, 4:12] = 200
    data[12:18, 14:21, 20:29] = 120
    return Volume(data, spacing=(1.0, 1.5, 2.0))


def _settings(volume: Volume, mode: RenderMode, **fields) -> RenderSettings:
    tf = TransferFunction1D(
        points=(
            ControlPoint(value=0, r=0, g=0, b=0, a=0),
            ControlPoint(value=100, r=0.2, g=0.5, b=1.0, a=0.05),
            ControlPoint(value=255, r=1.0, g=0.8, b=0.3, a=0.3),
        )
    )
    image = ImageSettings(width=64, height=48)
    return RenderSettings.for_volume(volume, mode=mode, image=image, tf1d=tf, **fields)


VIEWS = [
    None,
    ("side", "+x"),
    ("side", "-y"),
    ("turn", ((1.0, 2.0, 0.5), 37.0)),
    ("perspective", None),
]


def _viewed(settings: RenderSettings, view) -> RenderSettings:
    camera = settings.camera
    if view is None:
        return settings
    kind, value = view
    if kind == "side":
        camera = standard_view(camera, value)
    elif kind == "turn":
        camera = camera.rotated(*value)
    else:
        camera = camera.model_copy(update={"projection": Projection.PERSPECTIVE})
    return settings.model_copy(update={"camera": camera})


@pytest.mark.parametrize("view", VIEWS)
@pytest.mark.parametrize(
    "mode", [RenderMode.MIP, RenderMode.MINIP, RenderMode.AVERAGE, RenderMode.COMPOSITE]
)
def test_the_preview_is_the_engines_frame_up_to_its_coarse_samples(mode, view):
    volume = _blocks()
    if mode is RenderMode.MINIP:  # dark blocks in a bright box
        volume = Volume(255 - volume.data, spacing=volume.spacing)
    settings = _viewed(_settings(volume, mode), view)
    preview = preview_image(volume, settings)
    frame = render(volume, settings).image[..., :3]
    assert preview.shape == frame.shape and preview.dtype == np.float32
    shown = np.abs(frame - settings.image.background).max(axis=-1) > 0.02
    previewed = np.abs(preview - settings.image.background).max(axis=-1) > 0.02
    assert shown.any() and np.mean(shown == previewed) > 0.95
    assert np.mean(np.abs(preview - frame)) < 0.03


def test_the_composite_preview_tracks_the_transfer_function():
    volume = _blocks()
    settings = _settings(volume, RenderMode.COMPOSITE)
    red = settings.tf1d.model_copy(
        update={
            "points": tuple(p.model_copy(update={"g": 0, "b": 0}) for p in settings.tf1d.points)
        }
    )
    preview = preview_image(volume, settings.model_copy(update={"tf1d": red}))
    assert preview[..., 0].max() > 0.5 and preview[..., 1:].max() < 1e-6


def test_the_crop_box_and_clipping_planes_cut_the_preview():
    volume = _blocks()
    settings = _settings(volume, RenderMode.MIP)
    whole = preview_image(volume, settings)
    kept_left = Clip(planes=(ClipPlane(point_xyz=(0.0, 0.0, 0.0), normal_xyz=(1.0, 0.0, 0.0)),))
    cut = preview_image(volume, settings.model_copy(update={"clip": kept_left}))
    frame = render(volume, settings.model_copy(update={"clip": kept_left})).image[..., :3]
    assert np.mean(np.abs(cut - frame)) < 0.03
    assert cut.sum() < whole.sum()
    boxed = Clip(box=((0, 0, 0), (2, 2, 2)))
    assert preview_image(volume, settings.model_copy(update={"clip": boxed})).max() == 0.0


def test_the_background_shows_where_the_volume_is_not():
    volume = _blocks()
    image = ImageSettings(width=80, height=40, background=(0.2, 0.4, 0.6))
    settings = RenderSettings.for_volume(volume, image=image, camera=Camera(zoom=0.5))
    preview = preview_image(volume, settings)
    np.testing.assert_allclose(preview[0, 0], (0.2, 0.4, 0.6), rtol=1e-6)
    assert preview.dtype == np.float32 and preview.shape == (40, 80, 3)


def test_the_cost_is_bounded_whatever_the_frame_and_volume():
    assert preview_factor(_settings(_blocks(), RenderMode.MIP)) == 1
    big = RenderSettings(image=ImageSettings(width=1920, height=1080))
    assert -(-1920 // preview_factor(big)) <= PREVIEW_PIXELS
    long = Volume(np.zeros((4, 4, 1030), dtype=np.uint8))
    assert _stride(long) == 9
    flat = Volume(np.zeros((4, 400, 400), dtype=np.uint8), spacing=(1.0, 1.0, 1000.0))
    distance, count = _step(flat, _stride(flat))
    assert count == 512 and distance > _stride(flat)


@pytest.mark.parametrize(
    ("mode", "names"),
    [
        (RenderMode.COMPOSITE, ["Compositing", "unshaded"]),
        (RenderMode.AVERAGE, ["Average"]),
        (RenderMode.TF2D, ["Maximum intensity projection", "in place of 2-D transfer function"]),
        (RenderMode.ISOSURFACE, ["in place of Isosurface"]),
    ],
)
def test_the_label_names_what_the_preview_shows(mode, names):
    volume = _blocks()
    label = preview_label(_settings(volume, mode))
    assert label.startswith("Preview in NumPy at 1/1 resolution")
    assert all(name in label for name in names)


def test_techniques_without_a_preview_of_their_own_show_the_mip():
    volume = _blocks()
    tf2d = preview_image(volume, _settings(volume, RenderMode.TF2D))
    mip = preview_image(volume, _settings(volume, RenderMode.MIP))
    np.testing.assert_array_equal(tf2d, mip)
