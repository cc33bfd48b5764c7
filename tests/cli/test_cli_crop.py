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


CUT = (
    'clip.cut={"point_xyz": [10, 9, 7], "normal_xyz": [0, 0, -1],'
    ' "front": {"mode": "composite", "opacity": 0.5}}'
)


def test_a_cutting_plane_set_on_the_command_line_draws_two_halves_kept_in_the_scene(
    volvis, npy_volume, tmp_path
):
    whole, cut, again = (tmp_path / f"{name}.png" for name in ("whole", "cut", "again"))
    common = ["--mode", "mip", "--size", "48x40"]
    assert volvis("render", npy_volume, *common, "-o", whole).code == 0
    assert volvis("render", npy_volume, *common, "--set", CUT, "-o", cut).code == 0
    assert not np.array_equal(read_png(whole)[0], read_png(cut)[0])
    front = read_png_scene(cut).settings.clip.cut.front
    assert front.mode == "composite" and front.opacity == 0.5
    assert volvis("rerender", cut, "-o", again).code == 0
    assert np.array_equal(read_png(cut)[0], read_png(again)[0])
    hidden = "clip.cut.front.mode=null"
    assert volvis("render", npy_volume, "--set", CUT, "--set", hidden, "-o", again).code == 0
    assert read_png_scene(again).settings.clip.cut.front.mode is None


def test_a_cut_beside_six_clipping_planes_is_one_error(volvis, npy_volume, tmp_path):
    plane = '{"point_xyz": [1, 1, 1], "normal_xyz": [1, 0, 0]}'
    planes = f"clip.planes=[{', '.join([plane] * 6)}]"
    result = volvis("render", npy_volume, "--set", planes, "--set", CUT, "-o", tmp_path / "x.png")
    assert result.code == 2
    assert "at most 6 planes in all" in result.err
