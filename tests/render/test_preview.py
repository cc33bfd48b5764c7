"""The preview shown while a kernel compiles: the maximum projection along the axis nearest the
view, placed where the engine's MIP puts the volume."""

from __future__ import annotations

import numpy as np
import pytest

from volvis.interaction import standard_view
from volvis.model import Camera, ImageSettings, RenderMode, RenderSettings, Volume
from volvis.render import render
from volvis.render.preview import _projection, preview_axis, preview_image


def _blocks() -> Volume:
    """Two bright blocks in opposite corners of an anisotropic box, one brighter."""
    data = np.zeros((20, 24, 32), dtype=np.uint8)
    data[2:8, 3:9, 4:12] = 200
    data[12:18, 14:21, 20:29] = 120
    return Volume(data, spacing=(1.0, 1.5, 2.0))


@pytest.mark.parametrize(("side", "axis"), [(None, 2), ("+x", 0), ("-y", 1), ("+z", 2)])
def test_the_preview_is_where_the_engines_mip_puts_the_volume(side, axis):
    volume = _blocks()
    settings = RenderSettings.for_volume(
        volume, mode=RenderMode.MIP, image=ImageSettings(width=64, height=48)
    )
    if side is not None:
        settings = settings.model_copy(update={"camera": standard_view(settings.camera, side)})
    assert preview_axis(settings) == axis
    preview = preview_image(volume, settings)[..., 0] > 0.05
    mip = render(volume, settings).image[..., 0] > 0.05
    assert preview.any() and mip.any()
    assert np.mean(preview == mip) > 0.97  # the same pixels, up to nearest-voxel edges


def test_a_turn_about_the_view_axis_turns_the_preview():
    volume = _blocks()
    settings = RenderSettings.for_volume(
        volume, mode=RenderMode.MIP, image=ImageSettings(width=48, height=48)
    )
    turned = settings.model_copy(update={"camera": settings.camera.rotated((0.0, 0.0, 1.0), 90)})
    assert preview_axis(turned) == preview_axis(settings)
    preview = preview_image(volume, turned)[..., 0] > 0.05
    mip = render(volume, turned).image[..., 0] > 0.05
    assert np.mean(preview == mip) > 0.97


def test_the_background_shows_where_the_volume_is_not():
    volume = _blocks()
    image = ImageSettings(width=80, height=40, background=(0.2, 0.4, 0.6))
    settings = RenderSettings.for_volume(volume, image=image, camera=Camera(zoom=0.5))
    preview = preview_image(volume, settings)
    np.testing.assert_allclose(preview[0, 0], (0.2, 0.4, 0.6), rtol=1e-6)
    assert preview.dtype == np.float32 and preview.shape == (40, 80, 3)


def test_a_large_volume_is_projected_from_every_nth_voxel():
    volume = Volume(np.zeros((4, 4, 1030), dtype=np.uint8))
    projection, stride = _projection(volume, 2)
    assert stride == 3 and projection.shape == (2, 344)
