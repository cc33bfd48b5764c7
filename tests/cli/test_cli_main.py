"""The ``volvis`` entry point: help, dispatch to the desktop app, one-line usage errors."""

from __future__ import annotations

import io
import json
import subprocess
import sys
import types

import pytest
from tests.cli.conftest import SIZE

from volvis.analysis.auto_tf import auto_tf1d
from volvis.cli.main import main
from volvis.io import read_volume
from volvis.model import RenderSettings
from volvis.model.scene import SCHEMA_VERSION, Scene

COMMANDS = (
    "gui",
    "info",
    "render",
    "rerender",
    "scene",
    "defaults",
    "schema",
    "animate",
    "explore",
    "presets",
)


def test_help_lists_every_command_with_examples(volvis):
    result = volvis("--help")
    assert result.code == 0
    for command in COMMANDS:
        assert f"    {command} " in result.out
    assert "examples:" in result.out and "volvis render --demo -o demo.png" in result.out


@pytest.mark.parametrize("command", COMMANDS)
def test_every_command_has_help_with_examples(volvis, command):
    result = volvis(command, "--help")
    assert result.code == 0
    assert result.out.startswith(f"usage: volvis {command}")
    assert "examples:" in result.out and f"volvis {command}" in result.out.split("examples:")[1]


def test_usage_errors_are_one_line(volvis):
    result = volvis("render", "--demo", "--size", "big", "-o", "x.png")
    assert result.code == 2
    assert result.err.startswith("volvis: error: argument --size: size must be WIDTHxHEIGHT")
    assert result.err.count("\n") == 1


def test_a_mistyped_command_is_not_taken_for_a_file(volvis):
    result = volvis("rendr", "--demo")
    assert result.code == 2 and "unknown command 'rendr' (did you mean 'render'?)" in result.err


@pytest.fixture
def fake_gui(monkeypatch):
    """A stand-in ``volvis.gui.app`` recording how it was called; a display is declared."""
    calls = []
    module = types.ModuleType("volvis.gui.app")
    module.main = lambda path, scene: calls.append((path, scene)) or 0
    monkeypatch.setitem(sys.modules, "volvis.gui.app", module)
    monkeypatch.setenv("QT_QPA_PLATFORM", "offscreen")
    return calls


@pytest.mark.parametrize(
    ("argv", "call"),
    [
        ([], (None, None)),
        (["gui"], (None, None)),
        (["gui", "pig.fld"], ("pig.fld", None)),
        (["pig.fld"], ("pig.fld", None)),
        (["--scene", "s.json"], (None, "s.json")),
        (["gui", "head.nrrd", "--scene", "s.json"], ("head.nrrd", "s.json")),
    ],
)
def test_the_desktop_app_is_the_default_command(volvis, fake_gui, argv, call):
    assert volvis(*argv).code == 0
    assert fake_gui == [call]


def test_without_a_display_the_app_is_not_started(volvis, fake_gui, monkeypatch):
    for name in ("DISPLAY", "WAYLAND_DISPLAY", "QT_QPA_PLATFORM"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    result = volvis("pig.fld")
    assert result.code == 2
    assert (
        result.err.startswith("volvis: error: no display available")
        and "volvis render --demo -o demo.png" in result.err
    )
    assert result.err.count("\n") == 1
    assert fake_gui == []


def test_without_pyside6_the_app_says_how_to_install_it(volvis, monkeypatch):
    monkeypatch.setitem(sys.modules, "volvis.gui.app", None)
    monkeypatch.setenv("QT_QPA_PLATFORM", "offscreen")
    result = volvis()
    assert result.code == 2
    assert (
        result.err == "volvis: error: the desktop app needs PySide6 (pip install 'volvis[gui]')\n"
    )


class _ClosedPipe(io.StringIO):
    """A stdout whose reader has gone, as under ``volvis schema | head -1``."""

    def write(self, text: str) -> int:
        raise BrokenPipeError(32, "Broken pipe")


def test_a_reader_that_stops_reading_ends_the_command_quietly(monkeypatch, capsys):
    monkeypatch.setattr(sys, "stdout", _ClosedPipe())
    assert main(["schema"]) == 141
    assert capsys.readouterr().err == ""


def test_schema_prints_the_scene_json_schema(volvis):
    result = volvis("schema")
    assert result.code == 0
    schema = json.loads(result.out)
    assert schema["properties"]["schema_version"]["const"] == SCHEMA_VERSION
    assert {"volume", "settings"} <= set(schema["properties"])


def test_defaults_follow_the_volume(volvis, npy_volume, tmp_path):
    result = volvis("defaults", npy_volume)
    assert result.code == 0, result.err
    scene = Scene.from_json(result.out)
    assert scene.settings.tf1d == auto_tf1d(read_volume(npy_volume)), "the automatic TF"
    assert scene.settings.tf2d.widgets[0].intensity == 125.0
    assert scene.volume.path == str(npy_volume)
    out = tmp_path / "d.json"
    assert volvis("defaults", npy_volume, "--mode", "mip", "--size", SIZE, "-o", out).code == 0
    saved = Scene.from_json(out.read_text())
    assert saved.settings.mode == "mip" and saved.settings.image.width == 48
    assert saved.settings.tf1d == scene.settings.tf1d


def test_defaults_without_a_volume_describe_the_demo(volvis):
    result = volvis("defaults")
    assert result.code == 0
    scene = Scene.from_json(result.out)
    assert scene.volume.demo
    assert isinstance(scene.settings, RenderSettings)


def test_scene_migrates_an_old_scene_file(volvis, tmp_path):
    from pathlib import Path

    old = Path(__file__).resolve().parents[1] / "data" / "scenes" / "schema-v0.json"
    out = tmp_path / "new.json"
    result = volvis("scene", old, "-o", out)
    assert result.code == 0 and result.out == ""
    document = json.loads(out.read_text())
    assert document["schema_version"] == SCHEMA_VERSION
    assert document["settings"]["tf1d"]["points"][1] == {
        "value": 60.0,
        "r": 0.9,
        "g": 0.6,
        "b": 0.4,
        "a": 0.05,
    }


def test_scene_of_a_file_without_one(volvis, tmp_path):
    plain = tmp_path / "plain.png"
    from PIL import Image

    Image.new("RGB", (3, 3)).save(plain)
    result = volvis("scene", plain)
    assert result.code == 2 and "carries no volvis scene" in result.err and str(plain) in result.err


def test_the_command_line_starts_without_the_renderer_qt_or_zarr():
    code = (
        "import sys, volvis.cli.main; "
        "print(sorted(m for m in ('volvis.render', 'PySide6', 'zarr') if m in sys.modules))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    assert out.strip() == "[]"
