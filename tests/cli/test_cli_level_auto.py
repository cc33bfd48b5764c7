"""``volvis render STORE`` with an automatic level reads the coarsest pyramid level whose voxels
are no larger than a pixel of the image (the whole volume's diagonal across its shorter side),
and the scene it writes pins that level."""

from __future__ import annotations

import pytest

from volvis.io.png import read_png_scene


@pytest.fixture
def store(volvis, npy_volume, tmp_path):
    """The test blob converted with chunks of 8: levels 22×18×14, 11×9×7 and 6×5×4 (spacing 1,
    2 and 4), diagonal 31.7 voxels."""
    path = tmp_path / "blob.ome.zarr"
    assert volvis("convert", npy_volume, path, "--chunk", "8").code == 0
    return path


@pytest.mark.parametrize(
    ("options", "level"),
    [
        (["--size", "32x40"], 0),  # a pixel is 0.99 voxels
        (["--size", "8x8"], 1),  # 3.96 voxels: level 1's 2 fit, level 2's 4 not
        (["--size", "4x6"], 2),  # 7.9 voxels
        (["--size", "16x16", "--zoom", "0.25"], 2),  # the volume drawn 4 pixels across
        (["--size", "4x4", "--level", "0"], 0),  # asked for
        (["--size", "4x4", "--level", "auto"], 2),
    ],
)
def test_the_automatic_level_follows_the_pixel_size(volvis, store, tmp_path, options, level):
    out = tmp_path / "frame.png"
    result = volvis("render", store, *options, "-o", out)
    assert result.code == 0, result.err
    assert read_png_scene(out).volume.options["level"] == level
    assert f"OME-Zarr level {level} of 3 (" in result.out  # the user is told


def test_the_default_image_reads_the_finest_level_of_a_small_store(volvis, store, tmp_path):
    out = tmp_path / "frame.png"
    assert volvis("render", store, "-o", out).code == 0  # 512² pixels: far finer than a voxel
    assert read_png_scene(out).volume.options["level"] == 0
