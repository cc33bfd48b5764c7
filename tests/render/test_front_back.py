"""Front and back techniques on either side of a cutting plane (``clip.cut``)."""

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
    glass_tf,
    settings_for,
    two_widgets,
)
from tests.render.reference import reference_render

from volvis.model import Camera, IsoSurface, RenderMode, Shading
from volvis.model.settings import Clip, ClipPlane, CutPlane, FrontHalf
from volvis.render.cut import front_first
from volvis.render.probe import probe

#: Through the blob's centre (16 × 20 × 24 voxels, unit spacing), obliquely.
POINT, NORMAL = (11.5, 9.5, 7.5), (0.6, -0.3, 1.0)
#: Back technique, front technique, the front's sections and its opacity.
PAIRS = {
    "mip-behind-glass": (RenderMode.MIP, RenderMode.COMPOSITE, {"tf1d": "glass"}, 0.8),
    "surface-front-hidden": (RenderMode.ISOSURFACE, None, {}, 1.0),
    "composite-behind-widgets": (RenderMode.COMPOSITE, RenderMode.TF2D, {"tf2d": "two"}, 1.0),
    "average-behind-surface": (RenderMode.AVERAGE, RenderMode.ISOSURFACE, {"iso": True}, 0.5),
    "widgets-behind-slice": (RenderMode.TF2D, RenderMode.SLICER, {}, 0.7),
    "minip-behind-mip": (RenderMode.MINIP, RenderMode.MIP, {}, 0.4),
}


def _front(volume, front_mode, sections, opacity) -> FrontHalf:
    named = {
        "tf1d": glass_tf(volume) if "tf1d" in sections else None,
        "tf2d": two_widgets(volume) if "tf2d" in sections else None,
        "isosurface": IsoSurface(
            value=float(np.mean(volume.value_range)) * 0.6, color=(1, 0.4, 0.2)
        )
        if "iso" in sections
        else None,
    }
    return FrontHalf(mode=front_mode, opacity=opacity, **named)


def _cut_settings(volume, back_mode, front: FrontHalf, camera: Camera):
    shading = Shading(enabled=True) if back_mode is RenderMode.COMPOSITE else Shading()
    cut = CutPlane(point_xyz=POINT, normal_xyz=NORMAL, front=front)
    return settings_for(volume, mode=back_mode, camera=camera, shading=shading, clip=Clip(cut=cut))


@pytest.mark.parametrize("name", list(PAIRS))
@pytest.mark.parametrize(
    "camera", [TURNED, BEHIND, PERSPECTIVE], ids=["turned", "behind", "perspective"]
)
def test_front_and_back_agree_with_the_reference(name, camera):
    back_mode, front_mode, sections, opacity = PAIRS[name]
    volume = blob_volume("uint8")
    front = _front(volume, front_mode, sections, opacity)
    settings = _cut_settings(volume, back_mode, front, camera)
    expected = reference_render(volume, settings)
    uncut = reference_render(volume, settings.model_copy(update={"clip": Clip()}))
    assert np.abs(expected - uncut).max() > 0.05, "the cut must change the picture"
    image = engine_image(volume, settings)
    error = np.abs(image - expected)
    assert error.max() <= ONE_LEVEL + 1e-6, describe_disagreement(error, image, expected)


def test_the_half_each_ray_meets_first_is_laid_over_the_other():
    """Both halves opaque (a surface in front, a MIP behind): seen from either side, the
    picture is the nearer half's wherever that half draws anything."""
    volume = blob_volume("uint8")
    surface = IsoSurface(value=40.0)
    front = FrontHalf(mode=RenderMode.ISOSURFACE, isosurface=surface)
    flipped = tuple(-c for c in NORMAL)
    nearer = []
    for camera in (TURNED, BEHIND):
        settings = _cut_settings(volume, RenderMode.MIP, front, camera)
        front_is_near = front_first(volume, settings)
        nearer.append(front_is_near)
        mode, normal = (
            (RenderMode.ISOSURFACE, flipped) if front_is_near else (RenderMode.MIP, NORMAL)
        )
        alone = settings.model_copy(
            update={
                "mode": mode,
                "isosurface": surface,
                "clip": Clip(planes=(ClipPlane(point_xyz=POINT, normal_xyz=normal),)),
            }
        )
        near = engine_image(volume, alone)
        drawn = near.max(axis=2) > 0.0
        assert drawn.mean() > 0.1
        image = engine_image(volume, settings)
        np.testing.assert_allclose(image[drawn], near[drawn], atol=1e-6)
    assert sorted(nearer) == [False, True], "the two cameras see opposite sides of the cut"


def test_a_hidden_front_is_a_clipping_plane():
    volume = blob_volume("uint8")
    for mode in (RenderMode.COMPOSITE, RenderMode.MIP, RenderMode.ISOSURFACE):
        settings = _cut_settings(volume, mode, FrontHalf(), PERSPECTIVE)
        plane = ClipPlane(point_xyz=POINT, normal_xyz=NORMAL)
        clipped = settings.model_copy(update={"clip": Clip(planes=(plane,))})
        assert np.abs(engine_image(volume, settings) - engine_image(volume, clipped)).max() < 1e-6


def test_a_transparent_front_leaves_the_back_alone():
    volume = blob_volume("uint8")
    front = FrontHalf(mode=RenderMode.COMPOSITE, opacity=0.0)
    settings = _cut_settings(volume, RenderMode.MIP, front, TURNED)
    hidden = settings.model_copy(
        update={"clip": Clip(cut=CutPlane(point_xyz=POINT, normal_xyz=NORMAL))}
    )
    assert np.abs(engine_image(volume, settings) - engine_image(volume, hidden)).max() < 1e-6


def test_interactive_frames_with_a_cut_agree_with_the_reference():
    volume = blob_volume("uint8")
    front = FrontHalf(mode=RenderMode.COMPOSITE, tf1d=glass_tf(volume), opacity=0.6)
    settings = _cut_settings(volume, RenderMode.ISOSURFACE, front, PERSPECTIVE)
    settings = settings.model_copy(
        update={"sampling": settings.sampling.model_copy(update={"interactive_factor": 3})}
    )
    expected = reference_render(volume, settings, interactive=True)
    image = engine_image(volume, settings, interactive=True)
    assert np.abs(image - expected).max() <= ONE_LEVEL + 1e-6


def test_the_cut_counts_as_one_of_the_six_planes():
    plane = ClipPlane(point_xyz=(0.0, 0.0, 0.0), normal_xyz=(0.0, 0.0, 1.0))
    cut = CutPlane(point_xyz=(0.0, 0.0, 0.0), normal_xyz=(1.0, 0.0, 0.0))
    Clip(planes=(plane,) * 5, cut=cut)
    with pytest.raises(ValueError, match="at most 6 planes in all"):
        Clip(planes=(plane,) * 6, cut=cut)
    with pytest.raises(ValueError, match="has no direction"):
        CutPlane(point_xyz=(0.0, 0.0, 0.0), normal_xyz=(0.0, 0.0, 0.0))
    with pytest.raises(ValueError):
        FrontHalf(opacity=1.5)


def test_the_probe_reads_the_half_each_ray_meets_first():
    """With an opaque MIP in front, the probe finds what the front half alone shows."""
    volume = blob_volume("uint8")
    front = FrontHalf(mode=RenderMode.MIP)
    for camera in (TURNED, BEHIND):
        settings = _cut_settings(volume, RenderMode.ISOSURFACE, front, camera)
        if front_first(volume, settings):
            break
    assert front_first(volume, settings)
    flipped = ClipPlane(point_xyz=POINT, normal_xyz=tuple(-c for c in NORMAL))
    alone = settings.model_copy(update={"mode": RenderMode.MIP, "clip": Clip(planes=(flipped,))})
    height, width = settings.image.height, settings.image.width
    found = 0
    for row in range(0, height, 3):
        for column in range(0, width, 3):
            expected = probe(volume, alone, row, column)
            if expected is not None:
                assert probe(volume, settings, row, column) == expected
                found += 1
    assert found > 10
