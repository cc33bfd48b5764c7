"""Scene files and PNGs with scenes (volvis.io.scenes, volvis.io.png): atomic, errors name files."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from volvis.io.png import SCENE_KEY, PngError, read_png, read_png_scene, write_png
from volvis.io.scenes import SceneFileError, atomic_output, load_scene, save_scene, write_atomically
from volvis.model import RenderMode, RenderSettings
from volvis.model.scene import SCHEMA_VERSION, Scene, VolumeReference

SCENES = Path(__file__).resolve().parents[1] / "data" / "scenes"


@pytest.fixture
def scene() -> Scene:
    return Scene(
        volume=VolumeReference(
            phantom="sphere", sha256="cd" * 32, options={"n": 24, "soft": False}
        ),
        settings=RenderSettings(mode=RenderMode.MIP),
    )


def test_save_and_load_a_scene(tmp_path, scene):
    path = tmp_path / "view.json"
    save_scene(path, scene)
    assert load_scene(path) == scene
    assert json.loads(path.read_text())["settings"]["mode"] == "mip"
    assert [p.name for p in tmp_path.iterdir()] == ["view.json"]


@pytest.mark.parametrize("version", [0, 1])
def test_loading_an_old_scene_file_migrates_it(version):
    assert load_scene(SCENES / f"schema-v{version}.json").schema_version == SCHEMA_VERSION


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (None, "cannot read scene file"),
        ("{", "not valid JSON"),
        ('{"schema_version": 9}', "unknown schema_version 9"),
        (
            '{"schema_version": 1, "volume": {"demo": true, "sha256": "'
            + "0" * 64
            + '"}, "setings": {}}',
            "setings: unknown field",
        ),
        (
            '{"schema_version": 1, "volume": {"demo": true, "sha256": "' + "0" * 64 + '"},'
            ' "settings": {"camera": {"zoom": -1}}}',
            "settings.camera.zoom: Input should be greater than or equal to 0.001",
        ),
    ],
)
def test_scene_file_errors_name_the_file_and_the_problem(tmp_path, content, message):
    path = tmp_path / "bad.json"
    if content is not None:
        path.write_text(content)
    with pytest.raises(SceneFileError) as error:
        load_scene(path)
    assert str(error.value).startswith(f"{path}: ")
    assert message in str(error.value)


def test_an_interrupted_write_leaves_the_old_file_and_no_temporary(tmp_path):
    path = tmp_path / "out.gif"
    path.write_bytes(b"old")
    with pytest.raises(KeyboardInterrupt), atomic_output(path) as temp:
        assert temp.suffix == ".gif" and temp.parent == tmp_path
        temp.write_bytes(b"half")
        raise KeyboardInterrupt
    assert path.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["out.gif"]


def test_atomic_writes_get_the_usual_permissions(tmp_path):
    path = tmp_path / "a.bin"
    write_atomically(path, b"data")
    umask = os.umask(0)
    os.umask(umask)
    assert path.read_bytes() == b"data"
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask


def test_png_carries_its_scene_and_pixels(tmp_path, scene):
    pixels = np.random.default_rng(1).integers(0, 256, (5, 7, 4), dtype=np.uint8)
    pixels[..., 3] = 255
    path = tmp_path / "img.png"
    write_png(path, pixels, scene)
    back, text = read_png(path)
    np.testing.assert_array_equal(back, pixels)
    assert Scene.from_json(text) == scene
    assert read_png_scene(path) == scene


def test_png_errors_name_the_file(tmp_path):
    plain = tmp_path / "plain.png"
    write_png(plain, np.zeros((2, 2, 3), dtype=np.uint8))
    with pytest.raises(PngError, match=f"{plain}: carries no volvis scene .*{SCENE_KEY}"):
        read_png_scene(plain)
    garbage = tmp_path / "garbage.png"
    garbage.write_bytes(b"not a png at all")
    with pytest.raises(PngError, match=f"{garbage}: not a readable PNG"):
        read_png(garbage)
    with pytest.raises(PngError, match="cannot read image"):
        read_png(tmp_path / "missing.png")


def test_a_png_with_a_broken_scene_names_the_file(tmp_path):
    from PIL import Image, PngImagePlugin

    info = PngImagePlugin.PngInfo()
    info.add_itxt(SCENE_KEY, '{"schema_version": 1, "volume": {"demo": true}}')
    path = tmp_path / "broken.png"
    Image.new("RGB", (2, 2)).save(path, pnginfo=info)
    with pytest.raises(
        SceneFileError, match=r"broken.png \(embedded scene\): bad scene: volume.sha256"
    ):
        read_png_scene(path)
