"""Scene documents: JSON round trip, validation naming the field, migration, JSON Schema."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from pydantic import ValidationError

from volvis.model import Camera, ControlPoint, RenderMode, RenderSettings, TransferFunction1D
from volvis.model.scene import (
    MIGRATIONS,
    SCHEMA_VERSION,
    RenderBuild,
    Scene,
    SceneFormatError,
    VolumeReference,
    migrate,
    scene_json_schema,
)

SCENES = Path(__file__).resolve().parents[1] / "data" / "scenes"
DIGEST = "ab" * 32


def _scene(**settings) -> Scene:
    return Scene(
        volume=VolumeReference(path="head.nrrd", sha256=DIGEST), settings=RenderSettings(**settings)
    )


def test_json_round_trip_keeps_every_setting():
    scene = _scene(
        mode=RenderMode.TF2D,
        camera=Camera.from_angles(20.0, -35.0, 5.0, zoom=2.5),
        tf1d=TransferFunction1D(
            points=(ControlPoint(value=3.5, a=0.0), ControlPoint(value=99.0, g=0.2))
        ),
    )
    assert Scene.from_json(scene.to_json()) == scene


def test_scene_json_is_readable_and_versioned():
    document = json.loads(_scene().to_json())
    assert document["schema_version"] == SCHEMA_VERSION
    assert document["volume"] == {
        "path": "head.nrrd",
        "sha256": DIGEST,
        "demo": False,
        "phantom": None,
        "options": {},
    }
    assert set(document["settings"]) == set(RenderSettings.model_fields)


def test_a_typo_in_a_scene_file_names_the_field():
    document = json.loads(_scene().to_json())
    document["settings"]["camera"]["zom"] = 2.0
    with pytest.raises(ValidationError) as error:
        Scene.from_dict(document)
    assert error.value.errors()[0]["loc"] == ("settings", "camera", "zom")


def test_a_volume_reference_has_exactly_one_source():
    with pytest.raises(ValidationError, match="exactly one"):
        VolumeReference(path="a.fld", demo=True, sha256=DIGEST)
    with pytest.raises(ValidationError, match="exactly one"):
        VolumeReference(sha256=DIGEST)
    with pytest.raises(ValidationError, match="sha256"):
        VolumeReference(demo=True, sha256="not-a-digest")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("{not json", "not valid JSON"),
        ("[1, 2]", "a scene is a JSON object"),
        ('{"volume": {}}', "no 'schema_version'"),
        ('{"schema_version": "1"}', "must be an integer"),
        ('{"schema_version": 7}', "unknown schema_version 7"),
        ('{"schema_version": -1}', "unknown schema_version -1"),
    ],
)
def test_bad_documents_say_what_is_wrong(text, message):
    with pytest.raises(SceneFormatError, match=message):
        Scene.from_json(text)


def test_every_old_version_has_a_migration_and_an_example_file():
    assert sorted(MIGRATIONS) == list(range(min(MIGRATIONS), SCHEMA_VERSION))
    for version in MIGRATIONS:
        document = json.loads((SCENES / f"schema-v{version}.json").read_text())
        assert document["schema_version"] == version
        assert Scene.from_dict(document).schema_version == SCHEMA_VERSION


def test_schema_0_example_migrates_to_the_same_image_settings():
    old = json.loads((SCENES / "schema-v0.json").read_text())
    scene = Scene.from_dict(old)
    settings = scene.settings
    expected_camera = Camera.from_angles(30.0, 15.0, zoom=1.5)
    np.testing.assert_allclose(settings.camera.rotation, expected_camera.rotation, atol=1e-12)
    assert settings.camera.zoom == 1.5
    assert [(p.value, p.r, p.g, p.b, p.a) for p in settings.tf1d.points] == [
        tuple(row) for row in old["settings"]["tf1d"]
    ]
    assert settings.image.background == (0.0, 0.0, 0.2)
    assert settings.shading.enabled
    assert scene.volume.path == "../shared/data/pig8.fld"
    assert scene.build is None, "a scene from before builds were recorded"


def test_migration_leaves_its_input_alone_and_checks_rows():
    old = {
        "schema_version": 0,
        "volume": {"demo": True, "sha256": DIGEST},
        "settings": {"tf1d": [[0, 1, 1, 1]]},
    }
    before = json.dumps(old)
    with pytest.raises(SceneFormatError, match="rows are \\[value, r, g, b, a\\]"):
        migrate(old)
    assert json.dumps(old) == before


def test_schema_0_camera_with_roll_only():
    old = {
        "schema_version": 0,
        "volume": {"demo": True, "sha256": DIGEST},
        "settings": {"camera": {"roll_deg": 90}},
    }
    rotation = Scene.from_dict(old).settings.camera.rotation
    np.testing.assert_allclose(rotation, Camera.from_angles(roll_deg=90.0).rotation, atol=1e-12)


def test_json_schema_describes_the_current_document():
    schema = scene_json_schema()
    assert schema["$schema"].endswith("2020-12/schema")
    assert set(schema["required"]) == {"volume"}
    assert schema["properties"]["schema_version"]["const"] == SCHEMA_VERSION
    assert schema["additionalProperties"] is False
    jsonschema.validate(json.loads(_scene().to_json()), schema)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({"schema_version": 1, "volume": {"sha256": DIGEST}, "extra": 1}, schema)


def test_a_rendered_scene_records_its_build_and_round_trips():
    build = RenderBuild(
        volvis="0.1.0", sources="0123abcd", numba="0.68.1", llvmlite="0.50.0", cpu="znver3"
    )
    scene = _scene().model_copy(update={"build": build})
    document = json.loads(scene.to_json())
    assert document["build"]["cpu"] == "znver3"
    jsonschema.validate(document, scene_json_schema())
    assert Scene.from_json(scene.to_json()) == scene
    assert json.loads(_scene().to_json())["build"] is None
