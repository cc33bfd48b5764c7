"""The notebook explorer: controls edit one valid settings snapshot; scenes; PNGs with scenes."""

from __future__ import annotations

import io

import numpy as np
import pytest
from PIL import Image

pytest.importorskip("jupyter_rfb", reason="needs the notebook extra (pip install -e '.[notebook]')")

import volvis
from volvis.io.png import read_png_scene
from volvis.io.sources import open_source
from volvis.model import RenderMode, RenderSettings
from volvis.notebook import MissingReference, render, side_by_side
from volvis.notebook.controls import NO_PRESET, colour_hex, hex_colour

SIZE = {"width": 32, "height": 32}


@pytest.fixture(scope="module")
def source():
    return open_source(phantom="sphere", options={"n": 24})


@pytest.fixture
def explorer(source):
    widget = volvis.show(source.volume, reference=source.reference, image=SIZE, idle_delay_s=0.05)
    widget.wait()
    yield widget
    widget.close()


def scene_of_png(data: bytes, tmp_path):
    path = tmp_path / "shown.png"
    path.write_bytes(data)
    return read_png_scene(path)


def test_show_takes_settings_as_keywords_validated(source):
    widget = volvis.show(
        source.volume, reference=source.reference, image=SIZE, mode="mip", shading={"enabled": True}
    )
    try:
        assert widget.settings.mode is RenderMode.MIP
        assert widget.settings.shading.enabled
        assert widget.settings.image.width == 32
        assert widget.wait().settings == widget.settings
    finally:
        widget.close()


def test_a_wrong_keyword_names_the_valid_ones_before_reading_anything():
    with pytest.raises(TypeError, match=r"'colour'.*valid keywords: settings, .*mode, camera"):
        volvis.show("no/such/file.nrrd", colour="red")


def test_a_wrong_value_is_a_validation_error(source):
    from pydantic import ValidationError

    with pytest.raises(ValidationError):
        volvis.show(source.volume, reference=source.reference, mode="hologram")


def test_every_control_change_keeps_the_settings_a_valid_snapshot(explorer):
    controls = explorer.controls
    controls.mode.value = "mip"
    assert explorer.settings.mode is RenderMode.MIP
    controls.shading.value = not explorer.settings.shading.enabled
    assert explorer.settings.shading.enabled == controls.shading.value
    controls.step.value = 0.5
    assert explorer.settings.sampling.step_voxels == pytest.approx(0.5)
    controls.pre_integrated.value = True
    assert explorer.settings.sampling.pre_integrated
    assert explorer.settings.sampling.step_voxels == pytest.approx(0.5)
    explorer.update(sampling={"pre_integrated": False})
    assert not controls.pre_integrated.value
    controls.mode.value = "tf2d"
    controls.triangle_sliders["opacity"].value = 0.25
    assert explorer.settings.tf2d.widgets[0].opacity == pytest.approx(0.25)
    controls.triangle_colour.value = "#ff0000"
    assert explorer.settings.tf2d.widgets[0].color == (1.0, 0.0, 0.0)
    assert isinstance(explorer.settings, RenderSettings)
    RenderSettings.model_validate(explorer.settings.model_dump())
    assert explorer.wait().settings == explorer.settings


def test_a_refused_value_leaves_the_settings_and_says_why(explorer):
    before = explorer.settings
    g_max = before.tf2d.widgets[0].g_max
    explorer.controls.triangle_sliders["g_min"].value = g_max  # fine: g_min may reach g_max
    explorer.controls.triangle_sliders["g_base"].value = g_max  # g_base must stay below g_max
    assert explorer.settings.tf2d.widgets[0].g_base < explorer.settings.tf2d.widgets[0].g_max
    assert "not applied" in explorer.controls.status.value


def test_presets_apply_and_the_controls_follow(explorer):
    names = [name for name in explorer.controls.preset.options if name != NO_PRESET]
    assert names, "a non-CT volume still has the range presets"
    explorer.controls.preset.value = names[0]
    assert explorer.controls.preset.value == NO_PRESET
    assert explorer.controls.mode.value == explorer.settings.mode.value
    assert explorer.document.can_undo


def test_the_curve_editor_drags_a_point_and_adds_and_removes_points(explorer):
    editor = explorer.controls.tf1d
    function = explorer.settings.tf1d
    point = function.points[-1]
    x, y = editor.axes.to_pixels(point.value, point.a)
    editor.handle_event({"type": "pointer_down", "x": x, "y": y, "button": 1})
    editor.handle_event({"type": "pointer_move", "x": x, "y": y + 40, "button": 1})
    editor.handle_event({"type": "pointer_up", "x": x, "y": y + 40, "button": 1})
    assert explorer.settings.tf1d.points[-1].a < point.a
    count = len(explorer.settings.tf1d.points)
    middle_x = editor.axes.width_px / 2
    editor.handle_event({"type": "double_click", "x": middle_x, "y": 20.0, "button": 1})
    assert len(explorer.settings.tf1d.points) == count + 1
    added = explorer.settings.tf1d
    index = next(i for i, p in enumerate(added.points) if p not in function.points and p.a > 0.5)
    px, py = editor.axes.to_pixels(added.points[index].value, added.points[index].a)
    editor.handle_event({"type": "double_click", "x": px, "y": py, "button": 1})
    assert len(explorer.settings.tf1d.points) == count
    picture = editor.picture()
    assert picture.dtype == np.uint8 and picture.shape == (150, 300, 3)


def test_a_drag_on_the_view_turns_the_camera_and_the_full_frame_follows(explorer):
    camera = explorer.settings.camera
    view = explorer.view
    view.handle_event({"type": "pointer_down", "x": 16, "y": 16, "button": 1})
    view.handle_event({"type": "pointer_move", "x": 26, "y": 12, "button": 1})
    view.handle_event({"type": "pointer_up", "x": 26, "y": 12, "button": 1})
    assert explorer.settings.camera != camera
    full = explorer.wait()
    assert full.interactive_factor == 1 and full.settings == explorer.settings
    assert view.frame.shape == (32, 32, 4)


def test_scene_names_the_volume_and_the_settings(explorer, source):
    scene = explorer.scene()
    assert scene.volume == source.reference
    assert scene.settings == explorer.settings
    assert scene.build is not None


def test_save_png_round_trips_the_scene(explorer, tmp_path):
    explorer.update(mode="mip")
    path = explorer.save_png(tmp_path / "saved.png")
    scene = read_png_scene(path)
    assert scene.settings == explorer.settings and scene.volume == explorer.scene().volume
    with Image.open(path) as image:
        assert image.size == (32, 32)


def test_the_explorer_shows_its_last_full_frame_as_a_png_for_static_front_ends(explorer, tmp_path):
    bundle = explorer._repr_mimebundle_()
    assert "application/vnd.jupyter.widget-view+json" in bundle
    assert scene_of_png(bundle["image/png"], tmp_path).settings == explorer.settings


def test_repr_png_carries_the_scene(source, tmp_path):
    result = render(source.volume, reference=source.reference, image=SIZE, mode="average")
    data = result._repr_png_()
    assert data.startswith(b"\x89PNG")
    scene = scene_of_png(data, tmp_path)
    assert scene.volume == source.reference and scene.settings == result.settings
    with Image.open(io.BytesIO(data)) as image:
        assert np.array_equal(np.asarray(image), result.rgba8())


def test_a_volume_built_in_memory_renders_but_has_no_scene(source):
    widget = volvis.show(source.volume, image=SIZE)  # no reference: a phantom has no path
    try:
        assert widget.wait().settings == widget.settings
        with pytest.raises(MissingReference, match="reference="):
            widget.scene()
    finally:
        widget.close()


def test_side_by_side_shows_each_frame_with_its_caption(source):
    frames = [
        render(source.volume, reference=source.reference, image=SIZE, mode=m)
        for m in ("mip", "minip")
    ]
    html = side_by_side(*frames, captions=["max", "min"])._repr_html_()
    assert html.count("data:image/png;base64,") == 2 and "max" in html and "min" in html
    with pytest.raises(ValueError, match="2 frames but 1 captions"):
        side_by_side(*frames, captions=["one"])


def test_colours_convert_both_ways():
    assert colour_hex((1.0, 0.5, 0.0)) == "#ff8000"
    assert hex_colour("#ff8000") == pytest.approx((1.0, 128 / 255, 0.0))
    with pytest.raises(ValueError, match="#rrggbb"):
        hex_colour("red")
