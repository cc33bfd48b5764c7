"""Scene: everything needed to reproduce an image — the volume reference and the render settings.

A scene is stored as JSON, in scene files and in the PNGs volvis writes (docs/architecture.md).
Older documents are brought up to date by a chain of migrations, one per schema version, before
they are validated:

- version 0 (pre-release): ``settings.tf1d`` was a flat list of ``[value, r, g, b, a]`` rows and
  ``settings.camera`` held ``azimuth_deg`` / ``elevation_deg`` (and optionally ``roll_deg``)
  instead of a rotation quaternion.
- version 1: ``settings.tf1d = {"points": [{"value", "r", "g", "b", "a"}, ...]}`` and
  ``settings.camera.rotation = [w, x, y, z]``.
- version 2 (current): the optional ``build``, the software and CPU that rendered the image a
  scene came with (an older volvis then says the scene is newer instead of naming the field).
"""

from __future__ import annotations

import copy
import json
from collections.abc import Callable
from typing import Annotated, Any, Literal

from pydantic import Field, StringConstraints, ValidationError, model_validator

from volvis.model.base import Frozen
from volvis.model.camera import Camera
from volvis.model.settings import RenderSettings
from volvis.model.transfer import MAX_CONTROL_POINTS
from volvis.model.volume import READER_OPTIONS, SOURCE_PATH, Volume

#: The scene schema version this code writes.
SCHEMA_VERSION = 4

#: Most bytes of a scene's JSON text (UTF-8). The largest scene the settings' limits allow (every
#: transfer function and string at its longest) stays well below it; readers refuse longer text
#: before parsing it (the PNG reader bounds its scene chunk by it).
MAX_SCENE_JSON_BYTES = 1024 * 1024
#: Deepest nesting of arrays and objects in a scene document (the current schema needs 6).
MAX_SCENE_DEPTH = 32
#: Most items of any list or object in a scene: its longest list is a 1-D TF's points.
MAX_SCENE_ITEMS = MAX_CONTROL_POINTS
#: Longest path of a volume reference, characters.
MAX_PATH_CHARS = 4096
#: Longest name (phantom, reader option, its text value, a build field), characters.
MAX_NAME_CHARS = 256
#: Most reader options of a volume reference, and most numbers in one of them.
MAX_READER_OPTIONS = 32
MAX_OPTION_ITEMS = 16

#: A short text: a name, a version, a reader option's key or text value.
Name = Annotated[str, StringConstraints(max_length=MAX_NAME_CHARS)]
#: An integer reader option (a byte offset, a shape), within int64.
OptionInt = Annotated[int, Field(ge=-(2**63), lt=2**63)]
ReaderOption = (
    bool
    | OptionInt
    | float
    | Name
    | Annotated[list[OptionInt], Field(max_length=MAX_OPTION_ITEMS)]
    | Annotated[list[float], Field(max_length=MAX_OPTION_ITEMS)]
)


class SceneFormatError(ValueError):
    """A scene document that is not JSON, has no usable schema version or cannot be migrated."""


class VolumeReference(Frozen):
    """Which volume a scene shows: where it comes from and the content digest of its voxels.

    Exactly one source is given: a ``path`` (file or DICOM folder, as the user gave it), the
    built-in ``demo`` volume, or an analytic ``phantom`` by name.
    """

    path: Annotated[str, StringConstraints(max_length=MAX_PATH_CHARS)] | None = Field(
        default=None, description="file or DICOM folder, as given"
    )
    sha256: str = Field(
        pattern=r"^[0-9a-f]{64}$",
        description="Volume.sha256 of the voxels (dtype, shape and bytes)",
    )
    demo: bool = Field(default=False, description="the built-in demo volume (volvis.data)")
    phantom: Name | None = Field(
        default=None, description="name of an analytic phantom (volvis.data.make_phantom)"
    )
    options: dict[Name, ReaderOption] = Field(
        default_factory=dict,
        max_length=MAX_READER_OPTIONS,
        description="reader options, e.g. shape/dtype/spacing for headerless raw files",
    )

    @model_validator(mode="after")
    def _one_source(self) -> VolumeReference:
        sources = [self.path is not None, self.demo, self.phantom is not None]
        if sum(sources) != 1:
            raise ValueError("a volume reference needs exactly one of 'path', 'demo' or 'phantom'")
        return self

    @classmethod
    def of(cls, volume: Volume) -> VolumeReference | None:
        """The reference of a volume read from a file or folder (its metadata's
        :data:`~volvis.model.volume.SOURCE_PATH` and
        :data:`~volvis.model.volume.READER_OPTIONS`); None for a volume built in memory or
        read with options a scene cannot hold."""
        path = volume.metadata.get(SOURCE_PATH)
        if path is None:
            return None
        options = dict(volume.metadata.get(READER_OPTIONS, {}))
        try:
            return cls(path=str(path), sha256=volume.sha256, options=options)
        except ValidationError:
            return None

    def describe(self) -> str:
        """Short human-readable name of the source: the path, ``demo`` or ``phantom NAME``."""
        if self.demo:
            return "the built-in demo volume"
        if self.phantom is not None:
            return f"phantom {self.phantom!r}"
        return str(self.path)


class RenderBuild(Frozen):
    """The software and CPU that rendered an image.

    The same build on the same CPU renders a scene bit for bit; another one may differ in the
    last bits of its float arithmetic (docs/rendering.md, "Reproducibility").
    """

    volvis: Name = Field(description="volvis version")
    sources: Name = Field(description="hash of the renderer's sources (volvis.render)")
    numba: Name = Field(description="Numba version")
    llvmlite: Name = Field(description="llvmlite version (the LLVM that compiled the kernels)")
    cpu: Name = Field(description="the CPU the kernels were compiled for, as LLVM names it")


class Scene(Frozen):
    """A reproducible image: schema version, volume reference, render settings and, for a
    rendered image, the build that rendered it."""

    schema_version: Literal[SCHEMA_VERSION] = SCHEMA_VERSION
    volume: VolumeReference
    settings: RenderSettings = RenderSettings()
    build: RenderBuild | None = Field(
        default=None,
        description="the build that rendered the image this scene came with (None in scene "
        "files and in PNGs of older versions)",
    )

    def to_json(self) -> str:
        """Readable JSON (indented, every field written) of this scene."""
        return self.model_dump_json(indent=2) + "\n"

    @classmethod
    def from_json(cls, text: str | bytes) -> Scene:
        """Parse, migrate and validate a scene document.

        Raises
        ------
        SceneFormatError
            The text is longer than :data:`MAX_SCENE_JSON_BYTES`, is not a JSON object, nests
            deeper than :data:`MAX_SCENE_DEPTH` or its schema version is unknown.
        pydantic.ValidationError
            A field is missing, unknown or out of range (the error names it).
        """
        if _too_long(text):
            raise SceneFormatError(
                f"longer than the {MAX_SCENE_JSON_BYTES} bytes of JSON a scene may have"
            )
        try:
            document = json.loads(text)
        except RecursionError:
            raise SceneFormatError(f"nested deeper than {MAX_SCENE_DEPTH} levels") from None
        except ValueError as error:  # JSONDecodeError, UnicodeDecodeError, too long an integer
            raise SceneFormatError(f"not valid JSON: {error}") from None
        return cls.from_dict(document)

    @classmethod
    def from_dict(cls, document: Any) -> Scene:
        """Migrate a decoded scene document to the current schema and validate it."""
        return cls.model_validate(migrate(document))


def scene_json_schema() -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of the current scene document."""
    schema = Scene.model_json_schema(mode="validation")
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = f"volvis scene, schema version {SCHEMA_VERSION}"
    return schema


def _migrate_0_to_1(document: dict[str, Any]) -> dict[str, Any]:
    """Version 0 → 1: TF rows become control points, camera angles become a quaternion."""
    settings = document.get("settings")
    if not isinstance(settings, dict):
        return document
    rows = settings.get("tf1d")
    if isinstance(rows, list):
        settings["tf1d"] = {"points": [_control_point_from_row(row) for row in rows]}
    camera = settings.get("camera")
    if isinstance(camera, dict) and not {"azimuth_deg", "elevation_deg", "roll_deg"}.isdisjoint(
        camera
    ):
        angles = {
            k: camera.pop(k) for k in ("azimuth_deg", "elevation_deg", "roll_deg") if k in camera
        }
        try:
            rotation = Camera.from_angles(**{k: float(v) for k, v in angles.items()}).rotation
        except (TypeError, ValueError):
            raise SceneFormatError(
                f"schema 0 camera angles must be numbers, got {angles}"
            ) from None
        camera["rotation"] = list(rotation)
    return document


def _control_point_from_row(row: Any) -> Any:
    """A schema-0 ``[value, r, g, b, a]`` row as a control point mapping (other shapes pass on)."""
    if isinstance(row, list) and len(row) == 5:
        return dict(zip(("value", "r", "g", "b", "a"), row, strict=True))
    if isinstance(row, list):
        raise SceneFormatError(
            f"schema 0 tf1d rows are [value, r, g, b, a]; got a row of {len(row)} numbers: {row}"
        )
    return row


def _migrate_1_to_2(document: dict[str, Any]) -> dict[str, Any]:
    """Version 1 → 2: nothing to change (version 2 adds the optional ``build``)."""
    return document


def _migrate_2_to_3(document: dict[str, Any]) -> dict[str, Any]:
    """Version 2 → 3: nothing to change (version 3 adds ``settings.clip``, default no cut)."""
    return document


def _migrate_3_to_4(document: dict[str, Any]) -> dict[str, Any]:
    """Version 3 → 4: nothing to change (version 4 adds ``settings.clip.cut`` and
    ``settings.clip.cap``, by default no cut and open cut faces)."""
    return document


#: ``MIGRATIONS[v]`` turns a version-``v`` document into a version ``v + 1`` document.
MIGRATIONS: dict[int, Callable[[dict[str, Any]], dict[str, Any]]] = {
    0: _migrate_0_to_1,
    1: _migrate_1_to_2,
    2: _migrate_2_to_3,
    3: _migrate_3_to_4,
}


def migrate(document: Any) -> dict[str, Any]:
    """Bring a decoded scene document of any known schema version up to :data:`SCHEMA_VERSION`.

    The input is not modified.
    """
    if not isinstance(document, dict):
        raise SceneFormatError(f"a scene is a JSON object, got {type(document).__name__}")
    _check_shape(document)
    version = document.get("schema_version")
    if version is None:
        raise SceneFormatError("the scene has no 'schema_version'")
    if isinstance(version, bool) or not isinstance(version, int):
        raise SceneFormatError(f"schema_version must be an integer, got {version!r}")
    if version > SCHEMA_VERSION or version < min(MIGRATIONS, default=SCHEMA_VERSION):
        raise SceneFormatError(
            f"unknown schema_version {version} (this volvis reads versions "
            f"{min(MIGRATIONS)} to {SCHEMA_VERSION}; a newer volvis may have written it)"
        )
    document = copy.deepcopy(document)
    while version < SCHEMA_VERSION:
        document = MIGRATIONS[version](document)
        version += 1
        document["schema_version"] = version
    return document


def _check_shape(document: Any) -> None:
    """Refuse, without recursion and before validation, lists and dicts nested deeper than
    :data:`MAX_SCENE_DEPTH` or longer than :data:`MAX_SCENE_ITEMS` (validating half a million
    wrong list items would take seconds and hundreds of megabytes)."""
    pending = [(document, 1)]
    while pending:
        node, depth = pending.pop()
        if isinstance(node, dict):
            node = list(node.values())
        if not isinstance(node, list):
            continue
        if depth > MAX_SCENE_DEPTH:
            raise SceneFormatError(f"nested deeper than {MAX_SCENE_DEPTH} levels")
        if len(node) > MAX_SCENE_ITEMS:
            raise SceneFormatError(
                f"a list or object of {len(node):,} items; a scene's longest (the transfer "
                f"function's points) holds at most {MAX_SCENE_ITEMS}"
            )
        pending.extend((child, depth + 1) for child in node)


def _too_long(text: str | bytes) -> bool:
    """Whether ``text`` is more than :data:`MAX_SCENE_JSON_BYTES` bytes of UTF-8 (a longer
    ``str`` is not encoded to find out)."""
    if len(text) > MAX_SCENE_JSON_BYTES or isinstance(text, bytes):
        return len(text) > MAX_SCENE_JSON_BYTES
    return len(text.encode("utf-8", "surrogatepass")) > MAX_SCENE_JSON_BYTES


#: ``encode(uint8 (H, W, 3|4) pixels, scene or None) -> PNG bytes``, the scene in a text chunk.
ScenePngEncoder = Callable[[Any, "Scene | None"], bytes]
_png_encoders: list[ScenePngEncoder] = []


def register_png_encoder(encode: ScenePngEncoder) -> None:
    """Name the function that writes PNGs carrying a scene (``volvis.io.png`` does, when it is
    imported), so that layers below the PNG writer (a rendered frame's ``_repr_png_``) can
    write them too."""
    _png_encoders[:] = [encode]


def png_with_scene(pixels: Any, scene: Scene | None) -> bytes | None:
    """PNG bytes of ``pixels`` carrying ``scene`` (if given); None before a PNG writer was
    registered (:func:`register_png_encoder`)."""
    return _png_encoders[0](pixels, scene) if _png_encoders else None
