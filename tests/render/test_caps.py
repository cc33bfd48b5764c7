"""Caps: the faces where clipping planes cut the volume open show the slice through them."""

from __future__ import annotations

import numpy as np
import pytest
from tests.render.helpers import (
    BEHIND,
    ONE_LEVEL,
    PERSPECTIVE,
    TURNED,
    blob_volume,
    describe_disagreement,
    engine_image,
    random_volume,
    settings_for,
    voxel_camera,
    voxel_settings,
)
from tests.render.reference import reference_render

from volvis.model import (
    ControlPoint,
    GreyWindow,
    RenderMode,
    Shading,
    TransferFunction1D,
)
from volvis.model.settings import CapStyle, Clip, ClipPlane, CutPlane, FrontHalf
from volvis.render import kernel_ready, render
from volvis.render.caps import capped_planes
from volvis.render.rays import ray_parameters

#: A crop box and two planes through the blob (16 × 20 × 24 voxels, x fastest), each facing one
#: of the cameras above.
PLANES = (
    ClipPlane(point_xyz=(12.0, 10.0, 8.0), normal_xyz=(1.0, -0.5, 0.8)),
    ClipPlane(point_xyz=(9.0, 10.0, 6.0), normal_xyz=(-0.8, 0.3, -0.6)),
)
BOX = ((1.0, 2.0, 1.0), (21.0, 18.0, 14.0))
#: The modes that take caps (the slicer shows its own plane).
CAPPED_MODES = [mode for mode in RenderMode if mode is not RenderMode.SLICER]


def _capped(volume, settings) -> tuple[ClipPlane, ...]:
    """The planes a frame of ``settings`` caps."""
    rays = ray_parameters(volume, volume.data.shape, settings.camera, 1, 1)
    return capped_planes(volume, settings, rays)


def _cap_tf(volume) -> TransferFunction1D:
    """Clear at the volume's low end, nearly opaque and orange at its high end."""
    low, high = volume.value_range
    return TransferFunction1D(
        points=(
            ControlPoint(value=low, r=0.2, g=0.3, b=0.9, a=0.0),
            ControlPoint(value=high, r=1.0, g=0.6, b=0.2, a=0.9),
        )
    )


def _settings(volume, mode, camera, cap, **fields):
    shading = Shading(enabled=True) if mode is RenderMode.COMPOSITE else Shading()
    clip = Clip(box=BOX, planes=PLANES, cap=cap)
    return settings_for(
        volume,
        mode=mode,
        camera=camera,
        shading=shading,
        clip=clip,
        tf1d=_cap_tf(volume),
        **fields,
    )


@pytest.mark.parametrize("cap", [CapStyle.GREY, CapStyle.TF], ids=str)
@pytest.mark.parametrize("mode", CAPPED_MODES, ids=str)
@pytest.mark.parametrize(
    "camera", [TURNED, BEHIND, PERSPECTIVE], ids=["turned", "behind", "perspective"]
)
def test_caps_agree_with_the_reference(mode, camera, cap):
    volume = blob_volume("uint8", inverted=mode is RenderMode.MINIP)
    settings = _settings(volume, mode, camera, cap)
    assert _capped(volume, settings), "some plane faces the camera"
    expected = reference_render(volume, settings)
    open_cut = reference_render(
        volume, settings.model_copy(update={"clip": Clip(box=BOX, planes=PLANES)})
    )
    assert np.abs(expected - open_cut).max() > 0.05, "the caps must show"
    image = engine_image(volume, settings)
    error = np.abs(image - expected)
    assert error.max() <= ONE_LEVEL + 1e-6, describe_disagreement(error, image, expected)


def test_a_grey_cap_seen_face_on_is_the_slice_of_voxel_values():
    """Looking down −z at a plane z = 6 (it cuts away z > 6): every pixel is the grey of the
    voxel at z index 6 under it, whatever the technique draws behind it."""
    volume = random_volume((15, 20, 16))
    size = (16, 20)
    plane = ClipPlane(point_xyz=(0.0, 0.0, 6.0), normal_xyz=(0.0, 0.0, 1.0))
    for mode in (RenderMode.MIP, RenderMode.COMPOSITE, RenderMode.ISOSURFACE):
        settings = voxel_settings(
            volume,
            size,
            voxel_camera(volume, size),
            mode=mode,
            window=GreyWindow(low=0.0, high=255.0),
            clip=Clip(planes=(plane,), cap=CapStyle.GREY),
        )
        expected = np.repeat(np.flipud(volume.data[6] / 255.0)[..., None], 3, axis=-1)
        np.testing.assert_allclose(engine_image(volume, settings), expected, atol=2e-6, rtol=0)


def test_a_plane_the_rays_leave_through_has_no_cap_and_the_slicer_none():
    volume = blob_volume("uint8")
    settings = _settings(volume, RenderMode.MIP, TURNED, CapStyle.GREY)
    facing = _capped(volume, settings)
    assert len(facing) == 1 and facing[0] in PLANES
    behind = _capped(volume, settings.model_copy(update={"camera": BEHIND}))
    assert len(behind) == 1 and behind[0] is not facing[0]
    slicer = settings.model_copy(update={"mode": RenderMode.SLICER})
    assert _capped(volume, slicer) == ()
    open_slicer = slicer.model_copy(update={"clip": Clip(box=BOX, planes=PLANES)})
    assert np.array_equal(render(volume, slicer).image, render(volume, open_slicer).image)


def test_each_half_of_a_cut_caps_its_own_side_of_the_cut():
    """A hidden front half and grey caps: the cut face is capped like a clipping plane's."""
    volume = blob_volume("uint8")
    point, normal = (11.5, 9.5, 7.5), (0.6, -0.3, 1.0)
    cut = Clip(cut=CutPlane(point_xyz=point, normal_xyz=normal), cap=CapStyle.GREY)
    plane = Clip(planes=(ClipPlane(point_xyz=point, normal_xyz=normal),), cap=CapStyle.GREY)
    for camera in (TURNED, BEHIND):
        settings = settings_for(volume, mode=RenderMode.COMPOSITE, camera=camera, clip=cut)
        clipped = settings.model_copy(update={"clip": plane})
        assert np.abs(engine_image(volume, settings) - engine_image(volume, clipped)).max() < 1e-6
    assert kernel_ready(volume, settings)


@pytest.mark.parametrize(
    "camera", [TURNED, BEHIND, PERSPECTIVE], ids=["turned", "behind", "perspective"]
)
def test_caps_with_a_cut_and_a_visible_front_agree_with_the_reference(camera):
    volume = blob_volume("uint8")
    front = FrontHalf(mode=RenderMode.COMPOSITE, opacity=0.7)
    cut = CutPlane(point_xyz=(11.5, 9.5, 7.5), normal_xyz=(0.2, -0.3, 1.0), front=front)
    clip = Clip(box=BOX, planes=PLANES[:1], cut=cut, cap=CapStyle.TF)
    settings = settings_for(
        volume, mode=RenderMode.ISOSURFACE, camera=camera, clip=clip, tf1d=_cap_tf(volume)
    )
    expected = reference_render(volume, settings)
    image = engine_image(volume, settings)
    error = np.abs(image - expected)
    assert error.max() <= ONE_LEVEL + 1e-6, describe_disagreement(error, image, expected)
