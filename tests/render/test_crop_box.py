"""The crop box: the image of a cropped volume is the image of the volume sliced to the box."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from tests.render.helpers import blob_volume

from volvis.model import Camera, ImageSettings, IsoSurface, RenderMode, RenderSettings, Sampling
from volvis.model.settings import Clip, ClipPlane
from volvis.model.volume import Volume
from volvis.render import engine, render
from volvis.render.probe import probe

#: x0, y0, z0, x1, y1, z1 (voxel indices) of a box that cuts every face of the blob.
BOX = (5, 8, 3, 40, 37, 30)
CAMERAS = {
    "front": Camera(),
    "turned": Camera(zoom=1.3, pan=(0.1, -0.2)).rotated((0.3, 1.0, 0.2), 37.0),
}
TOLERANCE = 1.0 / 255.0


def _blob(*, inverted: bool = False) -> Volume:
    return blob_volume("uint8", (0.7, 1.0, 1.6), (40, 48, 56), inverted=inverted)


@pytest.fixture(scope="module")
def full() -> Volume:
    return _blob()


def _sliced(volume: Volume, box) -> Volume:
    x0, y0, z0, x1, y1, z1 = box
    data = np.ascontiguousarray(volume.data[z0 : z1 + 1, y0 : y1 + 1, x0 : x1 + 1])
    return Volume(data, spacing=volume.spacing)


def _settings(
    volume: Volume, mode: RenderMode, camera: Camera, *, shaded: bool = False
) -> RenderSettings:
    return RenderSettings.for_volume(
        volume,
        mode=mode,
        camera=camera,
        image=ImageSettings(width=64, height=56),
        sampling=Sampling(step_voxels=0.7),
        shading={"enabled": shaded},
        isosurface=IsoSurface(value=120.0),
    )


def _cropped(settings: RenderSettings, box) -> RenderSettings:
    return settings.model_copy(update={"clip": Clip(box=(box[:3], box[3:]))})


def _same_view_of_the_slice(full: Volume, settings: RenderSettings, box) -> RenderSettings:
    """``settings`` for the sliced volume, framed as the cropped full volume is: the same
    pixel size, the image centre (and the slicer's plane) on the same world point."""
    sliced = _sliced(full, box)
    corners = np.asarray(box, dtype=np.float64)
    centre_index = (np.asarray(full.shape_xyz, dtype=np.float64) - 1.0) / 2.0
    offset = ((corners[:3] + corners[3:]) / 2.0 - centre_index) * np.asarray(full.spacing)
    right, up, view = settings.camera.basis()
    camera = settings.camera.model_copy(
        update={
            "zoom": settings.camera.zoom * sliced.diagonal / full.diagonal,
            "pan": (settings.camera.pan[0] - offset @ right, settings.camera.pan[1] - offset @ up),
        }
    )
    slicer = settings.slicer.model_copy(update={"offset": settings.slicer.offset - offset @ view})
    return settings.model_copy(update={"camera": camera, "slicer": slicer})


UNSHADED = [
    RenderMode.COMPOSITE,
    RenderMode.MIP,
    RenderMode.MINIP,
    RenderMode.AVERAGE,
    RenderMode.SLICER,
]


@pytest.mark.parametrize("camera", CAMERAS, ids=str)
@pytest.mark.parametrize("mode", UNSHADED, ids=str)
def test_a_cropped_volume_looks_like_the_volume_sliced_to_the_box(full, mode, camera):
    if mode is RenderMode.MINIP:  # the blob's empty faces are the minimum of every ray
        full = _blob(inverted=True)
    uncropped = _settings(full, mode, CAMERAS[camera])
    cropped = _cropped(uncropped, BOX)
    image = render(full, cropped).image
    sliced = render(_sliced(full, BOX), _same_view_of_the_slice(full, uncropped, BOX)).image
    assert np.abs(image - sliced).max() <= TOLERANCE
    assert np.abs(image - render(full, uncropped).image).max() > 0.1, "the box cuts something"


@pytest.mark.parametrize("camera", CAMERAS, ids=str)
@pytest.mark.parametrize("mode", [RenderMode.ISOSURFACE, RenderMode.COMPOSITE, RenderMode.TF2D])
def test_shaded_crops_differ_from_the_slice_only_on_the_cut_faces(full, mode, camera):
    """The cut faces are shaded with the gradient of the whole volume (central differences
    reach beyond the box); a sliced volume has only one-sided differences there."""
    uncropped = _settings(full, mode, CAMERAS[camera], shaded=True)
    cropped = _cropped(uncropped, BOX)
    image = render(full, cropped).image
    sliced = render(_sliced(full, BOX), _same_view_of_the_slice(full, uncropped, BOX)).image
    differing = (np.abs(image - sliced) > TOLERANCE).any(axis=2)
    assert differing.mean() < 0.02


def test_a_box_beyond_the_volume_is_cut_to_it(full):
    settings = _settings(full, RenderMode.MIP, Camera())
    huge = _cropped(settings, (0, 0, 0, 1e6, 1e6, 1e6))
    assert np.array_equal(render(full, huge).image, render(full, settings).image)


def test_the_probe_finds_nothing_outside_the_box(full):
    settings = _settings(full, RenderMode.MIP, Camera())
    thin = _cropped(settings, (0, 0, 0, 55, 47, 2))
    centre = (settings.image.height // 2, settings.image.width // 2)
    assert probe(full, settings, *centre).value > probe(full, thin, *centre).value


@pytest.mark.parametrize("mode", [RenderMode.COMPOSITE, RenderMode.TF2D, RenderMode.ISOSURFACE])
def test_empty_space_skipping_stays_exact_inside_the_clip_region(full, mode, monkeypatch):
    """Starting rays at their first non-empty block, with a box and an oblique plane, changes
    no pixel and no sample count."""
    plane = ClipPlane(point_xyz=(20.0, 24.0, 30.0), normal_xyz=(0.5, -1.0, 0.7))
    settings = _settings(full, mode, CAMERAS["turned"], shaded=True).model_copy(
        update={"clip": Clip(box=(BOX[:3], BOX[3:]), planes=(plane,))}
    )
    skipping = engine.render(full, settings)
    entry = engine.MODES[mode]
    assert entry.start_blocks is not None
    monkeypatch.setitem(engine.MODES, mode, dataclasses.replace(entry, start_blocks=None))
    walked = engine.render(full, settings)
    assert np.array_equal(skipping.image, walked.image)
    assert skipping.samples == walked.samples > 0


@pytest.mark.parametrize("mode", UNSHADED, ids=str)
def test_a_box_wholly_beyond_the_volume_keeps_nothing(full, mode):
    settings = _settings(full, mode, CAMERAS["turned"])
    beyond = _cropped(settings, (60, 0, 0, 70, 47, 39))  # x from 60: the volume ends at 55
    assert not render(full, beyond).image.any()
