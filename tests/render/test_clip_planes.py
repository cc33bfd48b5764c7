"""Clipping planes: in physical coordinates, combined with the crop box, in every technique."""

from __future__ import annotations

import numpy as np
import pytest
from tests.render.helpers import blob_volume

from volvis.model import Camera, GreyWindow, ImageSettings, RenderMode, RenderSettings, Sampling
from volvis.model.settings import MAX_CLIP_PLANES, Clip, ClipPlane
from volvis.model.volume import Volume
from volvis.render import render
from volvis.render.probe import probe

SPACING = (0.7, 1.0, 1.6)
ORIGIN = (-10.0, 5.0, 30.0)
TOLERANCE = 1.0 / 255.0
TURNED = Camera(zoom=1.2).rotated((0.3, 1.0, 0.2), 37.0)
MODES = [
    RenderMode.COMPOSITE,
    RenderMode.MIP,
    RenderMode.MINIP,
    RenderMode.AVERAGE,
    RenderMode.SLICER,
    RenderMode.ISOSURFACE,
    RenderMode.TF2D,
]


@pytest.fixture(scope="module")
def volume() -> Volume:
    blob = blob_volume("uint8", SPACING, (40, 48, 56))
    return Volume(blob.data, spacing=SPACING, origin=ORIGIN)


def _settings(volume: Volume, mode: RenderMode, clip: Clip, **fields) -> RenderSettings:
    return RenderSettings.for_volume(
        volume,
        mode=mode,
        camera=TURNED,
        image=ImageSettings(width=64, height=56),
        sampling=Sampling(step_voxels=0.7),
        clip=clip,
        **fields,
    )


def _at_index(axis: int, index: float) -> tuple[float, float, float]:
    """The physical point at voxel index ``index`` along ``axis`` (0 on the others)."""
    point = np.zeros(3)
    point[axis] = index
    return tuple(point * SPACING + ORIGIN)


def _axis(axis: int, sign: float) -> tuple[float, float, float]:
    normal = np.zeros(3)
    normal[axis] = sign * 3.0  # any length
    return tuple(normal)


@pytest.mark.parametrize("mode", MODES, ids=str)
def test_axis_aligned_planes_cut_as_the_crop_box_does(volume, mode):
    """Planes at x ≥ 5, x ≤ 40 and z ≥ 10 (voxel indices, given in physical coordinates; each
    normal points away from what it keeps) keep what the box (5, 0, 10)–(40, 47, 39) does."""
    planes = (
        ClipPlane(point_xyz=_at_index(0, 5.0), normal_xyz=_axis(0, -1.0)),
        ClipPlane(point_xyz=_at_index(0, 40.0), normal_xyz=_axis(0, 1.0)),
        ClipPlane(point_xyz=_at_index(2, 10.0), normal_xyz=_axis(2, -1.0)),
    )
    by_planes = render(volume, _settings(volume, mode, Clip(planes=planes))).image
    by_box = render(volume, _settings(volume, mode, Clip(box=((5, 0, 10), (40, 47, 39))))).image
    assert np.abs(by_planes - by_box).max() <= TOLERANCE
    whole = render(volume, _settings(volume, mode, Clip())).image
    assert np.abs(by_planes - whole).max() > 0.05, "the planes cut something"


def test_oblique_planes_and_a_box_keep_the_maximum_of_what_is_left(volume):
    """Each MIP pixel is the maximum of the samples every plane and the box keep, as the
    probe (NumPy, float64) finds it along the same ray."""
    planes = (
        ClipPlane(point_xyz=(0.0, 20.0, 60.0), normal_xyz=(-1.0, -2.0, 0.5)),
        ClipPlane(point_xyz=(5.0, 25.0, 55.0), normal_xyz=(0.3, -0.2, -1.0)),
    )
    clip = Clip(box=((2, 3, 4), (50, 44, 36)), planes=planes)
    settings = _settings(volume, RenderMode.MIP, clip, window=GreyWindow(low=0.0, high=255.0))
    image = render(volume, settings).image[..., 0]
    expected = np.zeros_like(image)
    for row in range(image.shape[0]):
        for column in range(image.shape[1]):
            found = probe(volume, settings, row, column)
            expected[row, column] = 0.0 if found is None else found.value / 255.0
    assert np.abs(image - expected).max() <= TOLERANCE
    assert 0.05 < (expected > 0).mean() < 0.8, "the planes cut part of the blob away"


def test_a_plane_and_its_flip_share_the_volume_between_them(volume):
    """What one plane keeps, its flipped twin cuts away: the larger of the two MIPs is the
    whole MIP (but for samples that move where rays enter at the plane)."""
    point, normal = (0.0, 25.0, 60.0), (0.4, -1.0, 0.3)
    kept = Clip(planes=(ClipPlane(point_xyz=point, normal_xyz=normal),))
    flipped = Clip(planes=(ClipPlane(point_xyz=point, normal_xyz=tuple(-n for n in normal)),))
    window = GreyWindow(low=0.0, high=255.0)
    halves = [
        render(volume, _settings(volume, RenderMode.MIP, clip, window=window)).image
        for clip in (kept, flipped)
    ]
    whole = render(volume, _settings(volume, RenderMode.MIP, Clip(), window=window)).image
    assert np.abs(np.maximum(*halves) - whole).max() <= 0.05
    assert np.abs(halves[0] - halves[1]).max() > 0.1


def test_at_most_six_planes():
    plane = ClipPlane(point_xyz=(0.0, 0.0, 0.0), normal_xyz=(0.0, 0.0, 1.0))
    Clip(planes=(plane,) * MAX_CLIP_PLANES)
    with pytest.raises(ValueError, match="at most 6"):
        Clip(planes=(plane,) * (MAX_CLIP_PLANES + 1))
    with pytest.raises(ValueError, match="has no direction"):
        ClipPlane(point_xyz=(0.0, 0.0, 0.0), normal_xyz=(0.0, 0.0, 0.0))
