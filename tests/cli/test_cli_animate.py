"""``volvis animate``: turntable movies with N frames, nothing left behind when interrupted."""

from __future__ import annotations

import numpy as np
from PIL import Image, ImageSequence
from tests.cli.conftest import SIZE

from volvis.io.png import read_png


def _gif_frames(path) -> list[np.ndarray]:
    with Image.open(path) as image:
        return [np.asarray(frame.convert("RGB")) for frame in ImageSequence.Iterator(image)]


def _mip(volvis, command: str, volume, *options):
    """Run ``command`` (animate or render) on ``volume`` in MIP mode at the test size."""
    return volvis(command, volume, "--mode", "mip", "--size", SIZE, *options)


def test_animate_writes_a_gif_turntable_with_n_frames(volvis, npy_volume, tmp_path):
    movie = tmp_path / "spin.gif"
    result = _mip(volvis, "animate", npy_volume, "--frames", "4", "--axis", "y", "-o", movie)
    assert result.code == 0, result.err
    frames = _gif_frames(movie)
    assert len(frames) == 4
    assert frames[0].shape == (40, 48, 3)
    # Frame i is the camera turned by i * 90 degrees about world +y. The default (scan) view has
    # world −y up, so that is --azimuth −90·i (grey MIP frames fit the GIF palette exactly).
    for index in (0, 1, 3):
        still = tmp_path / f"still{index}.png"
        rendered = _mip(volvis, "render", npy_volume, "--azimuth", str(-90 * index), "-o", still)
        assert rendered.code == 0
        np.testing.assert_array_equal(frames[index], read_png(still)[0][..., :3])


def test_animate_starts_from_a_scene_and_writes_mp4(volvis, npy_volume, tmp_path):
    import imageio.v2 as imageio

    scene = tmp_path / "s.json"
    assert volvis("defaults", npy_volume, "--mode", "mip", "--size", "33x21", "-o", scene).code == 0
    movie = tmp_path / "spin.mp4"
    result = volvis("animate", "--scene", scene, "--frames", "3", "--axis", "x", "-o", movie)
    assert result.code == 0, result.err
    with imageio.get_reader(movie) as reader:
        assert reader.count_frames() == 3
        assert reader.get_data(0).shape == (22, 34, 3), "odd sizes are padded to even for H.264"


def test_animate_needs_a_movie_name(volvis, npy_volume, tmp_path):
    result = volvis("animate", npy_volume, "--frames", "2", "-o", tmp_path / "spin.avi")
    assert result.code == 2 and "must end in .mp4 or .gif" in result.err
    result = volvis("animate", npy_volume, "--frames", "0", "-o", tmp_path / "spin.gif")
    assert result.code == 2 and "--frames" in result.err


def test_ctrl_c_during_a_movie_leaves_no_file(volvis, npy_volume, tmp_path, monkeypatch):
    import volvis.render as engine

    original, calls = engine.render, []

    def interrupted_render(volume, settings, **options):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return original(volume, settings, **options)

    monkeypatch.setattr(engine, "render", interrupted_render)
    folder = tmp_path / "out"
    folder.mkdir()
    result = _mip(volvis, "animate", npy_volume, "--frames", "5", "-o", folder / "spin.gif")
    assert result.code == 130
    assert list(folder.iterdir()) == []
