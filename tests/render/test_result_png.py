"""A rendered frame displays as a PNG carrying its scene (``RenderResult._repr_png_``)."""

from __future__ import annotations

import dataclasses
import io

import numpy as np
import pytest
from PIL import Image

import volvis
from volvis.io.png import PngError, read_png_scene
from volvis.io.references import open_reference
from volvis.model import ImageSettings, RenderMode, RenderSettings
from volvis.model.scene import VolumeReference
from volvis.render import render

SETTINGS = RenderSettings(mode=RenderMode.MIP, image=ImageSettings(width=24, height=20))


def _scene(png: bytes, tmp_path):
    path = tmp_path / "frame.png"
    path.write_bytes(png)
    return read_png_scene(path)


@pytest.fixture
def ramp_file(tmp_path):
    data = np.arange(9 * 10 * 11, dtype=np.uint8).reshape(9, 10, 11)
    path = tmp_path / "ramp.raw"
    data.tofile(path)
    return path


def test_a_frame_of_a_file_carries_the_scene_that_renders_it_again(ramp_file, tmp_path):
    options = {"shape": [11, 10, 9], "dtype": "uint8"}
    volume = volvis.read_volume(ramp_file, **options)
    result = render(volume, SETTINGS)
    png = result._repr_png_()
    with Image.open(io.BytesIO(png)) as image:
        assert np.array_equal(np.asarray(image), result.rgba8())
    scene = _scene(png, tmp_path)
    assert scene.volume == VolumeReference(
        path=str(ramp_file), sha256=volume.sha256, options=options
    )
    assert scene.settings == SETTINGS and scene.build is not None
    again = render(open_reference(scene.volume, tmp_path / "frame.png"), scene.settings)
    assert np.array_equal(again.image, result.image)


def test_a_frame_of_a_volume_built_in_memory_shows_without_a_scene(tmp_path):
    result = render(volvis.Volume(np.zeros((4, 5, 6), dtype=np.uint8)), SETTINGS)
    assert result.scene() is None
    with pytest.raises(PngError, match="no volvis scene"):
        _scene(result._repr_png_(), tmp_path)


def test_a_given_reference_names_the_volume_and_the_result_keeps_no_volume_alive(ramp_file):
    volume = volvis.read_volume(ramp_file, shape=[11, 10, 9], dtype="uint8")
    result = render(volume, SETTINGS)
    named = VolumeReference(demo=True, sha256=volume.sha256)
    assert dataclasses.replace(result, reference=named).scene().volume == named
    del volume
    assert result.volume() is None and result.scene() is None


def test_a_frame_of_a_pyramid_pins_the_level_the_budget_chose(tmp_path):
    from volvis.io.omezarr_write import write_omezarr

    data = (np.arange(40**3) % 200).astype(np.uint8).reshape(40, 40, 40)
    store = write_omezarr(volvis.Volume(data), tmp_path / "p.ome.zarr")
    volume = volvis.read_volume(store)  # no level given: the reader chooses (level 0 fits)
    scene = render(volume, SETTINGS).scene()
    assert scene.volume.options == {"level": 0}
