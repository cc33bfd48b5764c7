"""Coarser levels of detail for the frames shown while the user drags (``volvis.render.levels``)."""

from __future__ import annotations

import numpy as np
import pytest

from volvis.analysis.downsample import Reduction
from volvis.model import (
    Camera,
    ControlPoint,
    ImageSettings,
    RenderMode,
    RenderSettings,
    Sampling,
    TransferFunction1D,
    Volume,
)
from volvis.model.camera import Projection
from volvis.model.settings import ClipPlane
from volvis.render import render
from volvis.render.engine import frame_level
from volvis.render.levels import MAX_LEVEL, interactive_level, level_volume

REDUCE = {Reduction.MEAN: np.mean, Reduction.MAX: np.max, Reduction.MIN: np.min}


def _blocks(data: np.ndarray, factor: int) -> np.ndarray:
    """``data`` edge-padded to whole blocks and split as (nz, f, ny, f, nx, f)."""
    padded = np.pad(data, [(0, -n % factor) for n in data.shape], mode="edge")
    nz, ny, nx = (n // factor for n in padded.shape)
    return padded.reshape(nz, factor, ny, factor, nx, factor)


@pytest.mark.parametrize("reduction", list(Reduction), ids=lambda r: r.value)
@pytest.mark.parametrize("dtype", ["uint8", "int16", "float32"])
@pytest.mark.parametrize("level", [1, 2])
def test_a_level_summarises_each_block_of_voxels(reduction, dtype, level):
    data = np.random.default_rng(5).integers(-50 if dtype != "uint8" else 0, 200, (13, 10, 11))
    volume = Volume(data.astype(dtype), spacing=(0.5, 1.0, 2.0))
    coarse = level_volume(volume, level, reduction)
    # level 2 halves level 1, which rounds its means: the oracle does the same
    expected = volume.data
    for _ in range(level):
        expected = REDUCE[reduction](_blocks(expected, 2), axis=(1, 3, 5))
        if np.issubdtype(volume.data.dtype, np.integer):
            expected = np.floor(expected + 0.5)
        expected = expected.astype(volume.data.dtype)
    np.testing.assert_allclose(coarse.data, expected, rtol=1e-6)
    assert coarse.data.dtype == volume.data.dtype and coarse.spacing == volume.spacing
    assert level_volume(volume, level, reduction) is coarse, "built once per volume"


def _cube_volume(corner: int, size: int, n: int = 32) -> Volume:
    data = np.zeros((n, n, n), dtype=np.uint8)
    data[corner : corner + size, corner : corner + size, corner : corner + size] = 200
    return Volume(data, spacing=(1.0, 1.0, 1.0))


def _mip(volume: Volume, camera: Camera, level: int) -> np.ndarray:
    settings = RenderSettings.for_volume(
        volume,
        mode=RenderMode.MIP,
        camera=camera,
        image=ImageSettings(width=96, height=96),
        sampling=Sampling(interactive_factor=1, step_voxels=0.25),
    )
    return render(volume, settings, level=level).image[..., 0]


def _centroid(image: np.ndarray) -> np.ndarray:
    rows, cols = np.indices(image.shape)
    return np.array([(rows * image).sum(), (cols * image).sum()]) / image.sum()


@pytest.mark.parametrize(
    "camera",
    [
        Camera.from_angles(35.0, 20.0),
        Camera.from_angles(-50.0, 65.0).model_copy(update={"projection": Projection.PERSPECTIVE}),
    ],
    ids=["turned", "perspective"],
)
@pytest.mark.parametrize("level", [1, 2])
def test_a_level_shows_each_block_where_its_voxels_are(camera, level):
    volume = _cube_volume(corner=12, size=4)  # one whole block of 4 at level 2
    fine, coarse = _mip(volume, camera, 0), _mip(volume, camera, level)
    assert coarse.max() > 0.5
    np.testing.assert_allclose(_centroid(coarse), _centroid(fine), atol=0.25)


def test_a_level_keeps_the_opacity_per_length_of_the_full_resolution():
    volume = Volume(np.full((24, 24, 24), 100, dtype=np.uint8))
    glass = TransferFunction1D(
        points=(ControlPoint(value=0.0, a=0.03), ControlPoint(value=255.0, a=0.03))
    )
    settings = RenderSettings.for_volume(
        volume,
        mode=RenderMode.COMPOSITE,
        camera=Camera.from_angles(30.0, 15.0),
        image=ImageSettings(width=40, height=40),
        sampling=Sampling(step_voxels=0.5),
        tf1d=glass,
        shading={"enabled": False},
    )
    centre = [render(volume, settings, level=level).image[20, 20] for level in (0, 1, 2)]
    assert 0.2 < centre[0][0] < 0.95, "a semi-transparent pixel"
    np.testing.assert_allclose(centre[1], centre[0], atol=1e-5)
    np.testing.assert_allclose(centre[2], centre[0], atol=1e-5)


def _settings(mode: RenderMode, zoom: float = 1.0, **fields) -> RenderSettings:
    return RenderSettings(
        mode=mode,
        camera=Camera(zoom=zoom),
        image=ImageSettings(width=100, height=100),
        **fields,
    )


def test_a_frame_reads_the_coarsest_level_whose_voxels_fit_its_blocks():
    volume = Volume(np.zeros((200, 200, 200), dtype=np.uint8))  # ~3.5 voxels a pixel at zoom 1
    mip = _settings(RenderMode.MIP)
    assert [interactive_level(volume, mip, k) for k in (1, 2, 8)] == [0, 2, 2]
    close = _settings(RenderMode.MIP, zoom=8.0)  # ~2.3 pixels a voxel
    assert [interactive_level(volume, close, k) for k in (2, 3, 5, 8)] == [0, 0, 1, 1]
    assert interactive_level(Volume(np.zeros((12, 200, 200), dtype=np.uint8)), mip, 8) == 0
    assert MAX_LEVEL == 2


def test_full_frames_the_2d_tf_the_slicer_and_clipped_frames_read_the_full_resolution():
    volume = Volume(np.zeros((200, 200, 200), dtype=np.uint8))
    assert frame_level(volume, _settings(RenderMode.COMPOSITE), 8) == 2
    assert frame_level(volume, _settings(RenderMode.COMPOSITE), 1) == 0
    for mode in (RenderMode.TF2D, RenderMode.SLICER):
        assert frame_level(volume, _settings(mode), 8) == 0
    plane = ClipPlane(point_xyz=(0.0, 0.0, 0.0), normal_xyz=(1.0, 0.0, 0.0))
    clipped = _settings(RenderMode.MIP, clip={"planes": (plane,)})
    assert frame_level(volume, clipped, 8) == 0
    with pytest.raises(ValueError, match="levels of detail 0 … 0, not 1"):
        render(volume, clipped, interactive=True, level=1)
    interactive = render(volume, _settings(RenderMode.MIP), interactive=True)
    assert interactive.level == 2 and render(volume, _settings(RenderMode.MIP)).level == 0


def test_the_status_names_the_level_a_frame_read():
    from volvis.render.levels import detail_label

    assert detail_label(0, (134, 512, 512)) == ""
    assert detail_label(2, (134, 512, 511)) == "level 2: 128×128×34 voxels"
