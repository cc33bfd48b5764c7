"""``volvis presets list | import | export`` and ``--preset NAME`` of render and animate."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from tests.cli.conftest import PHANTOM
from tests.conftest import shared_folder
from tests.io.test_presets import hu_volume

from volvis.analysis.presets import BUILT_IN, transfer_function
from volvis.io.png import read_png_scene
from volvis.io.presets import find_preset, read_preset_file
from volvis.model.scene import Scene

SLICER = Path(__file__).resolve().parents[2].parent / "shared" / "presets"
SMALL = "24x20"


@pytest.fixture
def slicer_file() -> Path:
    return shared_folder(SLICER, "the preset files") / "slicer-presets-subset.xml"


@pytest.fixture
def hu_file(tmp_path: Path) -> Path:
    """A small float32 CT-like volume in HU as a NumPy file."""
    path = tmp_path / "hu.npy"
    np.save(path, np.asarray(hu_volume().data))
    return path


def test_list_prints_one_name_a_line(volvis):
    result = volvis("presets", "list")
    assert result.code == 0
    assert result.out.splitlines() == [p.name for p in BUILT_IN]


def test_import_saves_every_preset_and_list_shows_them(volvis, slicer_file):
    result = volvis("presets", "import", slicer_file)
    assert result.code == 0, result.err
    assert "saved preset 'CT-Bone' (HU)" in result.out and "8 presets saved in" in result.out
    names = volvis("presets", "list").out.splitlines()
    assert names[: len(BUILT_IN)] == [p.name for p in BUILT_IN] and "MR-Default" in names


def test_export_writes_paraview_json_that_imports_as_the_same_preset(volvis, tmp_path):
    out = tmp_path / "bone.json"
    result = volvis("presets", "export", "CT: bone", "-o", out)
    assert result.code == 0 and f"wrote {out}" in result.out
    (colour_map,) = json.loads(out.read_text())
    assert {"Name", "RGBPoints", "Points", "ColorSpace"} <= set(colour_map)
    assert read_preset_file(out) == (find_preset("CT: bone"),)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["presets", "export", "nope", "-o", "x.json"], "no preset 'nope'"),
        (["presets", "export", "CT: bone", "-o", "x.txt"], "must end in .json"),
        (["presets", "import", "missing.xml"], "missing.xml: cannot read it"),
        (["presets"], "the following arguments are required: ACTION"),
    ],
)
def test_errors_are_one_line(volvis, argv, message):
    result = volvis(*argv)
    assert result.code == 2 and message in result.err
    assert result.err.startswith("volvis: error:") and result.err.count("\n") == 1


def test_a_bad_import_is_one_line(volvis, tmp_path):
    bad = tmp_path / "bad.xml"
    bad.write_text('<!DOCTYPE x [<!ENTITY a "b">]><MRML/>')
    result = volvis("presets", "import", bad)
    assert result.code == 2 and "document type or entities" in result.err
    assert result.err.count("\n") == 1


def test_render_with_a_ct_preset_on_hu_data(volvis, tmp_path, hu_file):
    out = tmp_path / "bone.png"
    result = volvis("render", hu_file, "--preset", "CT: bone", "--size", SMALL, "-o", out)
    assert result.code == 0, result.err
    settings = read_png_scene(out).settings
    assert settings.shading.enabled and settings.tf1d.points[0].value == -1000.0


def test_set_applies_after_the_preset(volvis, tmp_path, hu_file):
    out = tmp_path / "flat.png"
    argv = ["--preset", "CT: bone", "--set", "shading.enabled=false", "--size", SMALL]
    assert volvis("render", hu_file, *argv, "-o", out).code == 0
    assert not read_png_scene(out).settings.shading.enabled


def test_a_ct_preset_is_refused_on_other_data(volvis, tmp_path):
    result = volvis("render", *PHANTOM, "--preset", "CT: bone", "-o", tmp_path / "x.png")
    assert result.code == 2 and "--preset: preset 'CT: bone' is in Hounsfield units" in result.err
    assert not (tmp_path / "x.png").exists()


def test_an_unknown_preset_is_refused_before_reading(volvis, tmp_path):
    result = volvis("render", tmp_path / "none.npy", "--preset", "nope", "-o", tmp_path / "x.png")
    assert result.code == 2 and "--preset: no preset 'nope'" in result.err


def test_animate_takes_a_preset(volvis, tmp_path):
    out = tmp_path / "spin.gif"
    argv = [*PHANTOM, "--preset", "Grey ramp", "--frames", "2", "--size", SMALL, "-o", out]
    result = volvis("animate", *argv)
    assert result.code == 0, result.err
    assert out.exists()


def test_import_says_which_presets_replace_saved_ones(volvis, slicer_file):
    assert volvis("presets", "import", slicer_file).code == 0
    again = volvis("presets", "import", slicer_file)
    assert again.code == 0 and "replaced saved preset 'CT-Bone' (HU)" in again.out
    assert "saved preset 'CT-Bone'" not in again.out.replace("replaced saved", "")


def test_remove_deletes_a_saved_preset_and_refuses_a_built_in(volvis, slicer_file):
    assert volvis("presets", "import", slicer_file).code == 0
    result = volvis("presets", "remove", "CT-Bone")
    assert result.code == 0 and result.out.startswith("removed preset 'CT-Bone' (")
    assert "CT-Bone" not in volvis("presets", "list").out.splitlines()
    refused = volvis("presets", "remove", "CT: bone")
    assert refused.code == 2 and refused.err.count("\n") == 1
    assert "'CT: bone' is a built-in preset; only saved presets can be removed" in refused.err
    assert "no saved preset 'CT-Bone'" in volvis("presets", "remove", "CT-Bone").err


def test_a_file_with_one_bad_entry_imports_the_rest_with_a_warning_line(volvis, tmp_path):
    maps = [
        {"Name": "Labels", "IndexedColors": [1, 0, 0]},
        {"Name": "Ramp", "RGBPoints": [0, 0, 0, 0, 1, 1, 1, 1]},
    ]
    path = tmp_path / "maps.json"
    path.write_text(json.dumps(maps))
    result = volvis("presets", "import", path)
    assert result.code == 0 and "saved preset 'Ramp' (value)" in result.out
    assert result.err.startswith("volvis: warning:") and result.err.count("\n") == 1
    assert "preset 'Labels' left out: a categorical colour map" in result.err


def test_render_with_a_2d_preset_switches_to_the_2d_mode(volvis, tmp_path):
    out = tmp_path / "edges.png"
    result = volvis("render", *PHANTOM, "--preset", "Boundaries (2-D)", "--size", SMALL, "-o", out)
    assert result.code == 0, result.err
    settings = read_png_scene(out).settings
    assert settings.mode == "tf2d" and settings.tf2d.widgets[0].intensity == 125.0


def test_a_2d_preset_is_not_exported_as_paraview_json(volvis, tmp_path):
    result = volvis("presets", "export", "Boundaries (2-D)", "-o", tmp_path / "x.json")
    assert result.code == 2 and "ParaView's colour maps hold 1-D ones only" in result.err
    assert not (tmp_path / "x.json").exists()


def test_defaults_take_a_preset(volvis, hu_file):
    result = volvis("defaults", hu_file, "--preset", "CT: bone")
    assert result.code == 0, result.err
    assert Scene.from_json(result.out).settings.tf1d == transfer_function(
        find_preset("CT: bone"), hu_volume()
    )
