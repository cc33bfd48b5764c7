"""The crop box from the command line: ``--set clip.box=...`` crops, the PNG's scene keeps it."""

from __future__ import annotations

import numpy as np

from volvis.io.png import read_png, read_png_scene


def test_a_crop_box_set_on_the_command_line_crops_and_is_kept_in_the_scene(
    volvis, npy_volume, tmp_path
):
    whole, cropped, again = (tmp_path / f"{name}.png" for name in ("whole", "cropped", "again"))
    common = ["--mode", "mip", "--size", "48x40"]
    assert volvis("render", npy_volume, *common, "-o", whole).code == 0
    box = "clip.box=[[0,0,0],[30,30,6]]"
    assert volvis("render", npy_volume, *common, "--set", box, "-o", cropped).code == 0
    assert not np.array_equal(read_png(whole)[0], read_png(cropped)[0])
    assert read_png_scene(cropped).settings.clip.box == ((0.0, 0.0, 0.0), (30.0, 30.0, 6.0))
    assert volvis("rerender", cropped, "-o", again).code == 0
    assert np.array_equal(read_png(cropped)[0], read_png(again)[0])


def test_a_crop_box_with_its_corners_reversed_is_one_error(volvis, npy_volume, tmp_path):
    result = volvis(
        "render", npy_volume, "--set", "clip.box=[[9,0,0],[3,5,5]]", "-o", tmp_path / "x.png"
    )
    assert result.code == 2
    assert "lower corner index must be below the upper" in result.err
