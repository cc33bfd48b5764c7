"""Absurd settings: every number finite and no boolean, bounded counts and strings, scenes that
always round-trip and fit a PNG's scene chunk, documents that cannot nest without end."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import pytest
from pydantic import ValidationError

from volvis.io.png import encode_png, read_png_scene
from volvis.model import (
    Camera,
    ControlPoint,
    GreyWindow,
    ImageSettings,
    IsoSurface,
    RenderMode,
    RenderSettings,
    Sampling,
    Shading,
    SlicerSettings,
    TransferFunction1D,
    TransferFunction2D,
    TriangleWidget,
)
from volvis.model.scene import (
    MAX_NAME_CHARS,
    MAX_OPTION_ITEMS,
    MAX_PATH_CHARS,
    MAX_READER_OPTIONS,
    MAX_SCENE_DEPTH,
    MAX_SCENE_JSON_BYTES,
    RenderBuild,
    Scene,
    SceneFormatError,
    VolumeReference,
)
from volvis.model.settings import MIN_STEP_VOXELS, Clip
from volvis.model.transfer import MAX_CONTROL_POINTS, MAX_WIDGETS

DIGEST = "ab" * 32
#: Floats whose JSON text is as long as a float64's gets (17 digits, a three-digit exponent).
TINY = 1.2345678901234567e-300
HUGE = -1.2345678901234567e300
#: The character that JSON writes longest (``\u0001``, six bytes).
LONGEST_CHAR = "\x01"


def _widget(**fields) -> TriangleWidget:
    return TriangleWidget(intensity=100.0, radius=20.0, g_max=50.0, **fields)


def _rich_settings() -> RenderSettings:
    """Settings with every optional number set, so that each float field shows in the JSON."""
    return RenderSettings(
        mode=RenderMode.TF2D,
        camera=Camera.from_angles(20.0, 10.0, zoom=1.5, pan=(0.5, -0.25)),
        window=GreyWindow(low=-10.0, high=200.0),
        tf2d=TransferFunction2D(widgets=(_widget(g_base=1.0, g_min=2.0),)),
        shading=Shading(enabled=True),
        slicer=SlicerSettings(offset=3.5),
        isosurface=IsoSurface(value=90.0),
        clip=Clip(box=((1.0, 2.0, 3.0), (40.0, 50.0, 60.0))),
    )


def _leaves(node: Any, path: tuple = ()) -> list[tuple[tuple, Any]]:
    """Every ``(path, value)`` leaf of a JSON document."""
    if isinstance(node, dict):
        return [leaf for key, child in node.items() for leaf in _leaves(child, (*path, key))]
    if isinstance(node, list):
        return [leaf for index, child in enumerate(node) for leaf in _leaves(child, (*path, index))]
    return [(path, node)]


def _number_leaves(document: dict) -> list[tuple]:
    return [
        path
        for path, value in _leaves(document)
        if isinstance(value, int | float) and not isinstance(value, bool)
    ]


def _replaced(document: dict, path: tuple, value: Any) -> dict:
    copy = json.loads(json.dumps(document))
    node = copy
    for part in path[:-1]:
        node = node[part]
    node[path[-1]] = value
    return copy


RICH = _rich_settings().model_dump(mode="json")


def _float_paths() -> list[tuple]:
    """Paths of the float fields of :data:`RICH` (ints are the image size and k)."""
    ints = {("image", "width"), ("image", "height"), ("sampling", "interactive_factor")}
    return [path for path in _number_leaves(RICH) if path not in ints]


def test_the_rich_settings_reach_every_section_and_the_tuples():
    paths = {path[0] for path in _float_paths()}
    assert paths == set(RenderSettings.model_fields) - {"mode"}
    assert ("camera", "pan", 1) in _float_paths()
    assert ("tf2d", "widgets", 0, "color", 2) in _float_paths()


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_every_float_field_refuses_nan_and_infinity(bad):
    for path in _float_paths():
        with pytest.raises(ValidationError) as error:
            RenderSettings.model_validate(_replaced(RICH, path, bad))
        messages = [item["msg"] for item in error.value.errors()]
        assert "Input should be a finite number" in messages, path


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity", "1e999"])
def test_json_nan_and_overflowing_literals_are_refused(literal):
    document = json.loads(_scene().to_json())
    text = json.dumps(document).replace('"zoom": 1.0', f'"zoom": {literal}')
    assert literal in text
    with pytest.raises(ValidationError, match="finite number") as error:
        Scene.from_json(text)
    assert error.value.errors()[0]["loc"] == ("settings", "camera", "zoom")


@pytest.mark.parametrize("flag", [True, False])
def test_every_number_field_refuses_booleans(flag):
    for path in _number_leaves(RICH):
        with pytest.raises(ValidationError, match="not a boolean"):
            RenderSettings.model_validate(_replaced(RICH, path, flag))


def test_booleans_stay_booleans_where_a_field_takes_them():
    reference = VolumeReference(demo=True, sha256=DIGEST, options={"gzip": True, "scale": 2.0})
    assert reference.options == {"gzip": True, "scale": 2.0}
    assert Shading(enabled=True).enabled is True
    with pytest.raises(ValidationError, match="not a boolean"):
        VolumeReference(demo=True, sha256=DIGEST, options={"shape": [4, True, 4]})


def test_huge_integers_for_floats_are_a_validation_error():
    for path in _float_paths():
        with pytest.raises(ValidationError):
            RenderSettings.model_validate(_replaced(RICH, path, 10**400))


def test_cameras_read_back_bit_for_bit():
    rng = np.random.default_rng(7)
    for _ in range(500):
        camera = Camera(rotation=tuple(rng.normal(size=4) * rng.uniform(1e-3, 1e3)))
        turned = camera.rotated(tuple(rng.normal(size=3)), float(rng.uniform(-180.0, 180.0)))
        for written in (camera, turned):
            assert Camera.model_validate_json(written.model_dump_json()) == written


def test_the_step_has_a_floor_of_one_64th_voxel():
    assert Sampling(step_voxels=MIN_STEP_VOXELS).step_voxels == 1.0 / 64.0
    with pytest.raises(ValidationError, match=r"greater than or equal to 0\.015625"):
        Sampling(step_voxels=0.015)


def test_a_window_too_narrow_to_scale_by_is_refused():
    with pytest.raises(ValidationError, match="at least 1e-308"):
        GreyWindow(low=0.0, high=5e-324)
    with pytest.raises(ValidationError, match="must be finite"):
        GreyWindow(low=-1.7e308, high=1.7e308)
    low, high = GreyWindow(high=5e-324).resolve((0.0, 1.0))
    assert math.isfinite(1.0 / (high - low))


def test_counts_are_bounded():
    points = tuple(ControlPoint(value=float(i)) for i in range(MAX_CONTROL_POINTS))
    assert len(TransferFunction1D(points=points).points) == MAX_CONTROL_POINTS
    with pytest.raises(ValidationError, match=f"at most {MAX_CONTROL_POINTS} items"):
        TransferFunction1D(points=(*points, ControlPoint(value=0.5)))
    with pytest.raises(ValidationError, match=f"at most {MAX_WIDGETS} items"):
        TransferFunction2D(widgets=(_widget(),) * (MAX_WIDGETS + 1))
    with pytest.raises(ValidationError, match="at most"):
        VolumeReference(
            demo=True, sha256=DIGEST, options={str(i): i for i in range(MAX_READER_OPTIONS + 1)}
        )
    with pytest.raises(ValidationError, match="at most"):
        VolumeReference(demo=True, sha256=DIGEST, options={"shape": [1] * (MAX_OPTION_ITEMS + 1)})


def test_strings_are_bounded():
    with pytest.raises(ValidationError, match=f"at most {MAX_PATH_CHARS} characters"):
        VolumeReference(path="a" * (MAX_PATH_CHARS + 1), sha256=DIGEST)
    with pytest.raises(ValidationError, match=f"at most {MAX_NAME_CHARS} characters"):
        VolumeReference(phantom="a" * (MAX_NAME_CHARS + 1), sha256=DIGEST)
    with pytest.raises(ValidationError, match=f"at most {MAX_NAME_CHARS} characters"):
        RenderBuild(volvis="1", sources="x", numba="1", llvmlite="1", cpu="c" * 1000)


def _scene(**settings) -> Scene:
    return Scene(
        volume=VolumeReference(demo=True, sha256=DIGEST), settings=RenderSettings(**settings)
    )


def _largest_scene() -> Scene:
    """The longest scene the limits allow: every list full, every float and string at its
    longest JSON."""
    name = LONGEST_CHAR * MAX_NAME_CHARS
    options = {f"{i:03d}{name}"[:MAX_NAME_CHARS]: name for i in range(MAX_READER_OPTIONS)}
    colour = (TINY, TINY, TINY)
    points = tuple(
        ControlPoint(value=HUGE * (1.0 + i * 1e-15), r=TINY, g=TINY, b=TINY, a=TINY)
        for i in range(MAX_CONTROL_POINTS)
    )
    widget = TriangleWidget(
        intensity=HUGE, radius=-HUGE, opacity=TINY, color=colour,
        g_base=TINY, g_min=TINY, g_max=-HUGE,
    )  # fmt: skip
    settings = RenderSettings(
        mode=RenderMode.ISOSURFACE,
        camera=Camera(
            rotation=(-1.0, 2.0, -3.0, 4.0), zoom=1.2345678901234567e-3, pan=(HUGE, HUGE)
        ),
        image=ImageSettings(background=colour),
        sampling=Sampling(step_voxels=1.2345678901234567, early_termination=TINY),
        window=GreyWindow(low=HUGE, high=HUGE / 2.0),
        tf1d=TransferFunction1D(points=points),
        tf2d=TransferFunction2D(widgets=(widget,) * MAX_WIDGETS),
        shading=Shading(ambient=TINY, diffuse=TINY, specular=TINY, shininess=TINY),
        slicer=SlicerSettings(offset=HUGE),
        isosurface=IsoSurface(value=HUGE, color=colour),
    )
    return Scene(
        volume=VolumeReference(path=LONGEST_CHAR * MAX_PATH_CHARS, sha256=DIGEST, options=options),
        settings=settings,
        build=RenderBuild(volvis=name, sources=name, numba=name, llvmlite=name, cpu=name),
    )


def test_the_largest_scene_fits_its_bound_and_round_trips_through_a_png(tmp_path):
    scene = _largest_scene()
    assert len(scene.settings.tf1d.points) == MAX_CONTROL_POINTS
    readable = scene.to_json().encode("utf-8")
    compact = scene.model_dump_json().encode("utf-8")
    assert len(compact) <= len(readable) < MAX_SCENE_JSON_BYTES
    assert len(readable) > MAX_SCENE_JSON_BYTES / 8, "the scene is not as large as it gets"
    assert Scene.from_json(readable) == scene
    path = tmp_path / "largest.png"
    path.write_bytes(encode_png(np.zeros((2, 3, 3), dtype=np.uint8), scene))
    assert read_png_scene(path) == scene


def test_a_scene_longer_than_the_bound_is_refused_before_parsing():
    padding = " " * MAX_SCENE_JSON_BYTES
    text = _scene().to_json()
    with pytest.raises(SceneFormatError, match="longer than the"):
        Scene.from_json(text + padding)
    with pytest.raises(SceneFormatError, match="longer than the"):
        Scene.from_json((text + padding).encode("utf-8"))
    multibyte = text + "\u00e9" * (MAX_SCENE_JSON_BYTES // 2)  # fewer characters than bytes
    with pytest.raises(SceneFormatError, match="longer than the"):
        Scene.from_json(multibyte)


@pytest.mark.parametrize(
    "text",
    [
        "[" * 100_000,
        '{"schema_version": 2, "x": ' + "[" * 500 + "]" * 500 + "}",
        '{"schema_version": 2, "volume": {"options": {"a": ' + "[" * 40 + "]" * 40 + "}}}",
    ],
    ids=["unclosed", "500 deep", "40 deep in the options"],
)
def test_deep_nesting_is_a_format_error(text):
    with pytest.raises(SceneFormatError, match="nested deeper than"):
        Scene.from_json(text)


def test_a_deep_decoded_document_is_a_format_error():
    document: dict = {"schema_version": 2}
    node = document
    for _ in range(100_000):
        node["x"] = {}
        node = node["x"]
    with pytest.raises(SceneFormatError, match=f"nested deeper than {MAX_SCENE_DEPTH}"):
        Scene.from_dict(document)


def test_an_integer_too_long_for_python_is_a_format_error():
    with pytest.raises(SceneFormatError, match="not valid JSON"):
        Scene.from_json('{"schema_version": 2, "x": ' + "9" * 5000 + "}")
