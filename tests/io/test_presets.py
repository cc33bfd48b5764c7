"""Presets: the built-ins and their units, the user's store, Slicer and ParaView import, export."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from tests.conftest import shared_folder

from volvis.analysis.presets import (
    BUILT_IN,
    PresetMismatch,
    apply_preset,
    is_hounsfield,
    transfer_function,
    transfer_function_2d,
)
from volvis.data import nested_shells
from volvis.io import read_volume
from volvis.io.presets import (
    MAX_FILE_BYTES,
    PresetError,
    PresetWarning,
    all_presets,
    check_name,
    export_preset,
    find_preset,
    import_presets,
    merged,
    paraview_json,
    preset_folder,
    presets_for,
    read_preset_file,
    remove_preset,
    save_preset,
    saved_presets,
)
from volvis.model import RenderMode, RenderSettings, TransferFunction1D, Volume
from volvis.model.preset import Preset, PresetUnits
from volvis.model.settings import ImageSettings

PRESETS = Path(__file__).resolve().parents[2].parent / "shared" / "presets"
DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data"
#: Values at which two transfer functions are compared.
GRID = np.linspace(-3100.0, 3100.0, 20001)


@pytest.fixture
def slicer_file() -> Path:
    """Slicer's own presets file (a subset), as ../shared/presets holds it."""
    return shared_folder(PRESETS, "the preset files") / "slicer-presets-subset.xml"


def hu_volume(dtype=np.float32) -> Volume:
    """A small CT-like volume: shells of bone, soft tissue and fat in air, in HU."""
    shells = nested_shells(24, values=(250, 170, 90)).data.astype(np.float64)
    return Volume((shells * 8.0 - 1000.0).astype(dtype), name="hu")


def slicer_xml(**attributes: str) -> str:
    """A presets file holding one ``VolumeProperty`` with CT-Bone's functions and these fields."""
    fields = {
        "name": "Test",
        "scalarOpacity": "4 0 0 100 1",
        "colorTransfer": "8 0 0 0 0 100 1 0.5 0",
        "gradientOpacity": "4 0 1 255 1",
        **attributes,
    }
    shown = " ".join(f'{key}="{value}"' for key, value in fields.items())
    return f'<?xml version="1.0"?>\n<MRML>\n  <VolumeProperty {shown}/>\n</MRML>\n'


def write(tmp_path: Path, name: str, text: str | bytes) -> Path:
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    return path


# -- built-ins and units ---------------------------------------------------------------------


def test_the_built_ins_cover_ct_mr_and_generic_data():
    names = {preset.name for preset in BUILT_IN}
    for name in ("CT: bone", "CT: soft tissue", "CT: muscle", "CT: lung", "CT: vessels (contrast)"):
        assert name in names
    assert {"Grey ramp", "MR: default"} <= names
    units = {preset.name: preset.units for preset in BUILT_IN}
    assert all(u == PresetUnits.HOUNSFIELD for n, u in units.items() if n.startswith("CT"))
    assert units["MR: default"] == units["Grey ramp"] == PresetUnits.RANGE


def test_hounsfield_units_from_the_modality_or_the_value_range():
    air_to_bone = np.linspace(-1000, 2000, 64).reshape(4, 4, 4).astype(np.int16)
    assert is_hounsfield(Volume(air_to_bone))
    assert not is_hounsfield(Volume(air_to_bone, metadata={"modality": "MR"}))
    soft_only = np.linspace(-100, 200, 64).reshape(4, 4, 4).astype(np.int16)
    assert is_hounsfield(Volume(soft_only, metadata={"modality": "CT"}))
    assert not is_hounsfield(Volume(soft_only))
    assert not is_hounsfield(nested_shells(24))


@pytest.mark.data
def test_the_dicom_torso_is_hounsfield_and_the_stent_is_not():
    folder = shared_folder(DATA, "the real scans")
    torso = read_volume(folder / "pancreas_ct_dicom")
    assert torso.value_range == (-1000.0, 1988.0)  # the reader applied the rescale
    assert is_hounsfield(torso)
    stent = read_volume(folder / "stent_imageio" / "stent.npz")
    assert stent.value_range == (0.0, 2000.0)  # no rescale stored: not known to be HU
    assert not is_hounsfield(stent)
    assert any(p.name.startswith("CT") for p in presets_for(torso))
    assert not any(p.units == PresetUnits.HOUNSFIELD for p in presets_for(stent))


def test_a_ct_preset_is_cut_to_the_value_range_and_means_the_same_there():
    volume = hu_volume()
    bone = find_preset("CT: bone")
    function = transfer_function(bone, volume)
    low, high = volume.value_range
    assert (function.points[0].value, function.points[-1].value) == (low, high)
    inside = np.linspace(low, high, 999)
    np.testing.assert_allclose(function.evaluate(inside), bone.tf1d.evaluate(inside), atol=1e-12)


def test_a_range_preset_stretches_over_any_volume():
    volume = nested_shells(24)
    assert transfer_function(find_preset("Grey ramp"), volume) == TransferFunction1D.ramp(
        *volume.value_range
    )


def test_a_ct_preset_is_refused_on_data_that_is_not_hounsfield():
    with pytest.raises(PresetMismatch, match=r"Hounsfield units.*does not look like CT"):
        transfer_function(find_preset("CT: bone"), nested_shells(24))


def test_applying_a_preset_sets_the_tf_and_its_shading():
    volume = hu_volume()
    settings = apply_preset(RenderSettings(), find_preset("CT: bone"), volume)
    assert settings.shading.enabled and settings.tf1d.points[0].value == volume.value_range[0]
    kept = apply_preset(settings, find_preset("Grey ramp"), volume)
    assert kept.shading == settings.shading


# -- the user's store ------------------------------------------------------------------------


def test_saved_presets_live_in_the_config_folder_and_are_listed_after_the_built_ins(
    private_config,
):
    preset = Preset(name="my bone", units=PresetUnits.HOUNSFIELD, tf1d=TransferFunction1D())
    path = save_preset(preset)
    assert path == private_config / "volvis" / "presets" / "my bone.json"
    assert not list(path.parent.glob(".*"))  # no temporary file left by the atomic write
    assert [p.name for p in all_presets()][-1] == "my bone"
    assert find_preset("my bone") == preset


def test_a_saved_preset_replaces_the_built_in_of_its_name():
    replacement = Preset(name="Grey ramp", tf1d=TransferFunction1D())
    save_preset(replacement)
    assert [p.name for p in all_presets()].count("Grey ramp") == 1
    assert find_preset("Grey ramp") == replacement


@pytest.mark.parametrize(
    "name", ["", "  ", " padded", "../escape", "a/b", "a\\b", ".hidden", "nul\x00", "x" * 101]
)
def test_hostile_names_are_refused(name):
    with pytest.raises(PresetError, match="name"):
        check_name(name)
    with pytest.raises(PresetError):
        save_preset(Preset.model_construct(name=name, tf1d=TransferFunction1D()))
    assert not preset_folder().exists() or not any(preset_folder().iterdir())


def test_an_unknown_name_says_where_to_look():
    with pytest.raises(PresetError, match=r"no preset 'nope' \(see `volvis presets list`\)"):
        find_preset("nope")


def test_a_broken_saved_file_is_left_out_with_a_warning():
    preset_folder().mkdir(parents=True)
    (preset_folder() / "broken.json").write_text("{not json")
    with pytest.warns(PresetWarning, match="broken.json: not a preset"):
        names = [p.name for p in all_presets()]
    assert names == [p.name for p in BUILT_IN]


# -- merging colour and opacity --------------------------------------------------------------


def test_merging_keeps_both_functions_at_every_value():
    opacity = [(-1000.0, 0.0), (-100.0, 0.0), (-99.0, 0.15), (200.0, 0.5)]
    colour = [(-1000.0, 0.3, 0.3, 1.0), (0.0, 1.0, 0.0, 0.0), (500.0, 1.0, 1.0, 1.0)]
    function = merged(opacity, colour)
    rgba = function.evaluate(GRID)
    np.testing.assert_allclose(rgba[:, 3], np.interp(GRID, *np.transpose(opacity)), atol=1e-12)
    xs, r, g, b = np.transpose(colour)
    for channel, values in enumerate((r, g, b)):
        np.testing.assert_allclose(rgba[:, channel], np.interp(GRID, xs, values), atol=1e-12)


def test_merging_keeps_a_jump_as_two_points():
    function = merged([(0.0, 0.0), (10.0, 0.0), (10.0, 1.0), (20.0, 1.0)], [(0, 1, 1, 1)])
    assert [(p.value, p.a) for p in function.points] == [
        (0.0, 0.0),
        (10.0, 0.0),
        (10.0, 1.0),
        (20.0, 1.0),
    ]


# -- 3D Slicer -------------------------------------------------------------------------------


def test_every_slicer_preset_is_imported_under_its_own_name(slicer_file):
    presets = import_presets(slicer_file)
    names = [p.name for p in presets]
    assert names == [
        "CT-AAA",
        "CT-Bone",
        "CT-Chest-Contrast-Enhanced",
        "CT-Fat",
        "CT-Lung",
        "CT-MIP",
        "CT-Soft-Tissue",
        "MR-Default",
    ]
    assert {p.name for p in all_presets()} >= set(names)
    units = {p.name: p.units for p in presets}
    assert units["CT-Bone"] == PresetUnits.HOUNSFIELD and units["MR-Default"] == PresetUnits.VALUE


def test_a_slicer_preset_means_what_it_meant_in_slicer(slicer_file):
    bone = next(p for p in read_preset_file(slicer_file) if p.name == "CT-Bone")
    opacity = np.array([-3024, 0, -16.4458, 0, 641.385, 0.715686, 3071, 0.705882]).reshape(-1, 2)
    colour = np.array(
        [
            [-3024, 0, 0, 0],
            [-16.4458, 0.729412, 0.254902, 0.301961],
            [641.385, 0.905882, 0.815686, 0.552941],
            [3071, 1, 1, 1],
        ]
    )
    rgba = bone.tf1d.evaluate(GRID)
    np.testing.assert_allclose(rgba[:, 3], np.interp(GRID, *opacity.T), atol=1e-12)
    for channel in range(3):
        expected = np.interp(GRID, colour[:, 0], colour[:, channel + 1])
        np.testing.assert_allclose(rgba[:, channel], expected, atol=1e-12)
    shading = bone.shading
    assert shading is not None and shading.enabled
    assert (shading.ambient, shading.diffuse, shading.specular, shading.shininess) == (
        0.1,
        0.9,
        0.2,
        10.0,
    )


def test_a_gradient_opacity_is_dropped_with_a_note(tmp_path):
    path = write(tmp_path, "g.xml", slicer_xml(gradientOpacity="4 0 0 100 1"))
    (preset,) = read_preset_file(path)
    assert "gradient opacity was dropped" in preset.description
    (constant,) = read_preset_file(write(tmp_path, "c.xml", slicer_xml()))
    assert "gradient" not in constant.description


def test_a_slicer_vp_file(tmp_path):
    text = "1\n1\n0.9\n0.1\n0.2\n10\n4 0 0 100 1\n4 0 1 255 1\n8 0 0 0 0 100 1 1 1\n"
    (preset,) = read_preset_file(write(tmp_path, "Ramp.vp", text))
    assert preset.name == "Ramp" and preset.units == PresetUnits.VALUE
    assert preset.shading is not None and preset.shading.diffuse == 0.9
    assert preset.shading.ambient == 0.1
    assert preset.tf1d.evaluate(np.array([50.0]))[0] == pytest.approx([0.5, 0.5, 0.5, 0.5])


# -- ParaView --------------------------------------------------------------------------------


def paraview(**fields) -> str:
    return json.dumps([{"Name": "Map", "RGBPoints": [0, 0, 0, 1, 10, 1, 0, 0], **fields}])


def test_a_paraview_map_with_and_without_opacity(tmp_path):
    (with_points,) = read_preset_file(
        write(tmp_path, "a.json", paraview(Points=[0, 0.2, 0.5, 0, 10, 0.8, 0.5, 0]))
    )
    assert with_points.tf1d.evaluate(np.array([5.0]))[0] == pytest.approx([0.5, 0, 0.5, 0.5])
    (ramp,) = read_preset_file(write(tmp_path, "b.json", paraview(ColorSpace="Diverging")))
    assert ramp.tf1d.evaluate(np.array([0.0, 10.0]))[:, 3] == pytest.approx([0.0, 1.0])
    assert "ramp" in ramp.description and "not Diverging" in ramp.description


@pytest.mark.parametrize("name", [p.name for p in BUILT_IN if p.tf1d is not None])
def test_an_exported_built_in_imports_as_the_same_preset(tmp_path, name):
    preset = find_preset(name)
    path = tmp_path / "out.json"
    export_preset(preset, path)
    (colour_map,) = json.loads(path.read_text())
    assert colour_map["Name"] == name and colour_map["ColorSpace"] == "RGB"
    assert len(colour_map["RGBPoints"]) == len(colour_map["Points"]) == 4 * len(preset.tf1d.points)
    assert colour_map["Points"][2:4] == [0.5, 0]
    assert read_preset_file(path) == (preset,)


def test_exported_slicer_presets_mean_the_same_after_import(tmp_path, slicer_file):
    for preset in read_preset_file(slicer_file):
        (again,) = read_preset_file(write(tmp_path, "x.json", paraview_json(preset)))
        assert np.abs(again.tf1d.evaluate(GRID) - preset.tf1d.evaluate(GRID)).max() < 1 / 255
        assert (again.units, again.shading) == (preset.units, preset.shading)


def test_an_exported_and_imported_preset_renders_the_same_image(tmp_path, slicer_file):
    from volvis.render import render

    volume = hu_volume()
    preset = next(p for p in read_preset_file(slicer_file) if p.name == "CT-AAA")
    (again,) = read_preset_file(write(tmp_path, "aaa.json", paraview_json(preset)))
    base = RenderSettings.for_volume(volume, image=ImageSettings(width=24, height=20))
    images = [render(volume, apply_preset(base, p, volume)).rgba8() for p in (preset, again)]
    assert images[0].max() > 0
    assert np.abs(images[0].astype(int) - images[1]).max() <= 1


# -- hostile and malformed files -------------------------------------------------------------

LAUGHS = """<?xml version="1.0"?>
<!DOCTYPE MRML [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">]>
<MRML><VolumeProperty name="&b;" scalarOpacity="2 0 0" colorTransfer="4 0 0 0 0"/></MRML>
"""
EXTERNAL = """<?xml version="1.0"?>
<!DOCTYPE MRML [<!ENTITY secret SYSTEM "file:///etc/passwd">]>
<MRML><VolumeProperty name="&secret;" scalarOpacity="2 0 0" colorTransfer="4 0 0 0 0"/></MRML>
"""


@pytest.mark.parametrize(
    ("text", "problem"),
    [
        (LAUGHS, "document type or entities"),
        (EXTERNAL, "document type or entities"),
        ("<MRML><VolumeProperty", "not well-formed XML"),
        ("<MRML/>", "holds no preset"),
        (slicer_xml(scalarOpacity="5 0 0 1 1 2"), "groups of 2"),
        (slicer_xml(scalarOpacity="4 0 0 1 1 2 2"), "count of the numbers"),
        (slicer_xml(scalarOpacity="4 0 zero 1 1"), "not a number"),
        (slicer_xml(scalarOpacity="4 0 0 1 nan"), "finite"),
        (slicer_xml(colorTransfer="4 0 2 0 0"), "less than or equal to 1"),
        (slicer_xml(name="../../etc/evil"), "cannot be a file name"),
        ('<MRML><VolumeProperty name="x" colorTransfer="4 0 0 0 0"/></MRML>', "scalarOpacity"),
        ("1\n1\n0.9\n", "has 9 lines"),
        ("[1, 2]", "list of objects"),
        ("[{", "not JSON"),
        (json.dumps([{"Name": "x"}]), "missing RGBPoints"),
        (paraview(Name="a/b"), "cannot be a file name"),
        (paraview(RGBPoints=[0, 1, 1]), "groups of 4"),
        ("[" * 100_000, "nested too deeply|not JSON"),
    ],
)
def test_a_bad_file_is_one_error_naming_it(tmp_path, text, problem):
    path = write(tmp_path, "bad.xml", text)
    with pytest.raises(PresetError, match=problem) as caught:
        import_presets(path)
    assert str(caught.value).startswith(str(path)) and "\n" not in str(caught.value)
    assert not preset_folder().exists()


def test_a_huge_or_binary_or_missing_file_is_refused_before_parsing(tmp_path):
    huge = write(tmp_path, "huge.json", b"[" + b" " * MAX_FILE_BYTES + b"]")
    with pytest.raises(PresetError, match="larger than 4 MiB"):
        read_preset_file(huge)
    with pytest.raises(PresetError, match="not UTF-8"):
        read_preset_file(write(tmp_path, "junk.vp", b"\xff\xfe\x00\x81"))
    with pytest.raises(PresetError, match="cannot read it"):
        read_preset_file(tmp_path / "missing.xml")


# -- 2-D presets, partial imports, removal, the cache ----------------------------------------


def test_a_preset_needs_a_transfer_function():
    with pytest.raises(ValueError, match="needs a 1-D or a 2-D transfer function"):
        Preset(name="empty")


def test_a_2d_preset_scales_to_the_value_range_and_the_largest_gradient():
    volume = nested_shells(24, values=(250, 170, 90))
    low, high = volume.value_range
    preset = find_preset("Boundaries (2-D)")
    (widget,) = transfer_function_2d(preset, volume).widgets
    assert widget.intensity == pytest.approx(low + 0.5 * (high - low))
    assert widget.radius == pytest.approx(0.5 * (high - low))
    assert (widget.g_min, widget.g_max) == pytest.approx(
        (0.05 * volume.max_gradient, volume.max_gradient)
    )
    base = RenderSettings.for_volume(volume)
    settings = apply_preset(base, preset, volume)
    assert settings.mode == RenderMode.TF2D and settings.tf2d.widgets == (widget,)
    assert settings.tf1d == base.tf1d, "a 2-D preset leaves the 1-D function"


def test_ct_2d_presets_stay_in_hounsfield_units():
    volume = hu_volume()
    (widget,) = transfer_function_2d(find_preset("CT: bone boundary (2-D)"), volume).widgets
    assert (widget.intensity, widget.radius) == (500.0, 400.0)
    with pytest.raises(PresetMismatch):
        transfer_function_2d(find_preset("CT: bone boundary (2-D)"), nested_shells(24))


def test_a_2d_preset_has_no_paraview_form(tmp_path):
    with pytest.raises(PresetError, match="2-D transfer function; ParaView"):
        export_preset(find_preset("Boundaries (2-D)"), tmp_path / "x.json")
    assert not (tmp_path / "x.json").exists()


def test_a_categorical_paraview_map_is_left_out_with_a_warning(tmp_path):
    categorical = {"Name": "Labels", "IndexedColors": [1, 0, 0, 0, 1, 0], "Annotations": ["1", "a"]}
    ramp = {"Name": "Ramp", "RGBPoints": [0, 0, 0, 0, 1, 1, 1, 1]}
    path = write(tmp_path, "maps.json", json.dumps([categorical, ramp]))
    with pytest.warns(PresetWarning, match="preset 'Labels' left out: a categorical colour map"):
        presets = import_presets(path)
    assert [p.name for p in presets] == ["Ramp"] and find_preset("Ramp") == presets[0]
    alone = write(tmp_path, "labels.json", json.dumps([categorical]))
    with pytest.raises(PresetError, match=r"labels\.json: bad preset file: a categorical"):
        import_presets(alone)


def test_one_bad_slicer_preset_does_not_reject_the_file(tmp_path, slicer_file):
    text = slicer_file.read_text().replace('name="CT-Fat"', 'name="../CT-Fat"')
    path = write(tmp_path, "some-bad.xml", text)
    with pytest.warns(PresetWarning, match=r"preset '\.\./CT-Fat' left out: .*cannot be a file"):
        presets = import_presets(path)
    names = [p.name for p in presets]
    assert len(names) == 7 and "CT-Bone" in names and not any("Fat" in n for n in names)


def test_remove_deletes_a_saved_preset_and_refuses_a_built_in():
    path = save_preset(Preset(name="mine", tf1d=TransferFunction1D()))
    assert remove_preset("mine") == (path,) and not path.exists()
    assert "mine" not in [p.name for p in all_presets()]
    with pytest.raises(PresetError, match="'CT: bone' is a built-in preset; only saved presets"):
        remove_preset("CT: bone")
    with pytest.raises(PresetError, match="no saved preset 'mine'"):
        remove_preset("mine")


def test_saved_presets_are_read_once_until_the_folder_changes(monkeypatch):
    save_preset(Preset(name="one", tf1d=TransferFunction1D()))
    reads = []
    validate = Preset.model_validate_json
    monkeypatch.setattr(
        Preset, "model_validate_json", lambda data: reads.append(1) or validate(data)
    )
    for _ in range(3):
        assert [p.name for p in saved_presets()] == ["one"]
        find_preset("one")
    assert len(reads) == 1, "one read for every lookup until a file changes"
    save_preset(Preset(name="two", tf1d=TransferFunction1D()))
    assert [p.name for p in saved_presets()] == ["one", "two"]
    (preset_folder() / "two.json").unlink()  # by hand: seen too
    assert [p.name for p in saved_presets()] == ["one"]
