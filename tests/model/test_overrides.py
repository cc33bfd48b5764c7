"""Settings changed by dotted key (volvis.model.overrides): applied in order, validated once."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from volvis.model import Camera, RenderMode, RenderSettings
from volvis.model.overrides import UnknownSettingError, apply_changes, check_keys


def test_sections_and_dotted_keys_are_applied_in_order():
    settings = apply_changes(
        RenderSettings(),
        [("mode", "mip"), ("camera.zoom", 2.0), ("image.width", 64), ("camera.zoom", 3.0)],
    )
    assert settings.mode is RenderMode.MIP
    assert settings.camera.zoom == 3.0 and settings.image.width == 64
    assert settings.tf1d == RenderSettings().tf1d


def test_a_section_may_be_a_model_and_untouched_sections_stay_as_they_are():
    base = RenderSettings()
    camera = Camera(zoom=1.5)
    settings = apply_changes(base, [("camera", camera)])
    assert settings.camera is camera
    assert settings.shading is base.shading


def test_list_entries_are_reached_by_index():
    settings = apply_changes(RenderSettings(), [("tf1d.points.0.a", 0.25)])
    assert settings.tf1d.points[0].a == 0.25


@pytest.mark.parametrize(
    ("key", "message"),
    [
        ("camera.zom", "unknown setting 'camera.zom' (camera has rotation, zoom"),
        ("colour", "unknown setting 'colour' (settings has mode, camera,"),
        ("mode.x", "unknown setting 'mode.x' (mode has no fields)"),
        ("tf2d.widgets.5.opacity", "(tf2d.widgets has no entries)"),
    ],
)
def test_an_unknown_key_is_named_with_its_position(key, message):
    with pytest.raises(UnknownSettingError) as caught:
        apply_changes(RenderSettings(), [("camera.zoom", 2.0), (key, 1)])
    assert message in str(caught.value)
    assert (caught.value.key, caught.value.position) == (key, 1)


def test_values_are_validated_once_at_the_end():
    with pytest.raises(ValidationError, match="zoom"):
        apply_changes(RenderSettings(), [("camera.zoom", -1)])
    settings = apply_changes(RenderSettings(), [("image.width", "nonsense"), ("image.width", 32)])
    assert settings.image.width == 32


def test_keys_are_checked_before_settings_exist_as_far_as_the_first_list():
    check_keys(["camera.zoom", "tf1d.points.99.a", "tf1d.points.99.nonsense"])
    with pytest.raises(UnknownSettingError) as caught:
        check_keys(["camera.zoom", "shading.enable"])
    assert caught.value.position == 1 and "shading has" in str(caught.value)
