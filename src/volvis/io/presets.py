"""Preset files: the user's saved presets, imports from 3D Slicer and ParaView, ParaView export.

Saved presets are JSON files in ``$XDG_CONFIG_HOME/volvis/presets/`` (default
``~/.config/volvis/presets/``), one per preset, written atomically and listed after the
built-ins (a saved preset replaces the built-in of its name). They are read once and kept until
a file in the folder changes (or volvis saves or removes one). An import reads a 3D Slicer
presets XML file (``VolumeProperty`` elements), a Slicer ``.vp`` file or ParaView's colour-map
JSON; the colour and opacity functions are merged onto one set of control points (each
evaluated at the other's points), so the transfer function means the same. Slicer's gradient
opacity has no 1-D equivalent: it is dropped, with a note in the preset's description where it
is not constant 1. A file that cannot be read is one :class:`PresetError` naming it; an entry
of it that cannot be used (a bad name or value, a categorical ParaView colour map) is left out
with a :class:`PresetWarning`, unless no entry can be used.
"""

from __future__ import annotations

import json
import os
import warnings
import xml.etree.ElementTree as ElementTree
from collections.abc import Callable, Mapping, Sequence
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from volvis.analysis.presets import BUILT_IN, fits
from volvis.io.scenes import describe_validation_error, write_atomically
from volvis.model import ControlPoint, Shading, TransferFunction1D, Volume
from volvis.model.preset import Preset, PresetUnits

#: Files larger than this are refused before they are parsed.
MAX_FILE_BYTES = 4 * 1024 * 1024
#: The longest preset name accepted.
MAX_NAME_LENGTH = 100
#: The key of volvis's own fields in an exported ParaView object (ParaView ignores it).
VOLVIS_KEY = "volvis"
#: The keys of a ParaView colour map for categories (a colour per listed value).
CATEGORICAL_KEYS = frozenset({"IndexedColors", "Annotations"})


class PresetError(ValueError):
    """A preset name, file or import that cannot be used; the message says which and why."""


class PresetWarning(UserWarning):
    """A preset left out: a saved file that cannot be read, an unusable entry of an import."""


# -- the user's store ------------------------------------------------------------------------


def preset_folder() -> Path:
    """Where saved presets live: ``$XDG_CONFIG_HOME/volvis/presets`` (``~/.config/...``)."""
    config = os.environ.get("XDG_CONFIG_HOME") or Path.home() / ".config"
    return Path(config) / "volvis" / "presets"


def check_name(name: str) -> str:
    """``name`` if it can name a saved preset (and its file), else a :class:`PresetError`."""
    if not name or not name.strip():
        raise PresetError("a preset needs a name")
    if name != name.strip():
        raise PresetError(f"preset name {name!r} starts or ends with a space")
    if len(name) > MAX_NAME_LENGTH:
        raise PresetError(f"preset name {name[:20]!r}… is longer than {MAX_NAME_LENGTH} characters")
    if any(c in "/\\" or not c.isprintable() for c in name) or name.startswith("."):
        raise PresetError(
            f"preset name {name!r} cannot be a file name: it may not hold / or \\ or control "
            "characters, nor start with a dot"
        )
    return name


def save_preset(preset: Preset) -> Path:
    """Write ``preset`` to the user's preset folder (atomically) and return the file."""
    path = preset_folder() / f"{check_name(preset.name)}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomically(path, preset.model_dump_json(indent=2).encode("utf-8"))
    _saved.clear()
    return path


def remove_preset(name: str) -> tuple[Path, ...]:
    """Delete the saved preset ``name`` (every file that holds it) and return the files.

    Raises
    ------
    PresetError
        ``name`` is a built-in preset or no preset at all, or a file cannot be deleted.
    """
    files = tuple(path for path, preset in _saved_files() if preset.name == name)
    if not files:
        if any(preset.name == name for preset in BUILT_IN):
            raise PresetError(f"{name!r} is a built-in preset; only saved presets can be removed")
        raise PresetError(f"no saved preset {name!r} (see `volvis presets list`)")
    _saved.clear()
    for path in files:
        try:
            path.unlink()
        except OSError as error:
            raise PresetError(f"{path}: cannot delete it: {error.strerror or error}") from None
    return files


#: The saved presets last read, ``{stamp: ((file, preset), ...)}``: one entry at most, keyed on
#: the folder and the name, size and modification time of each file in it.
_saved: dict[tuple, tuple[tuple[Path, Preset], ...]] = {}


def _stamp(folder: Path) -> tuple:
    """What identifies the folder's contents without reading them."""
    found = []
    for path in sorted(folder.glob("*.json")):
        try:
            status = path.stat()
        except OSError:
            continue
        found.append((path.name, status.st_size, status.st_mtime_ns))
    return (folder, tuple(found))


def _saved_files() -> tuple[tuple[Path, Preset], ...]:
    """The saved presets with their files, read again only when the folder changed."""
    folder = preset_folder()
    stamp = _stamp(folder)
    if stamp not in _saved:
        _saved.clear()
        _saved[stamp] = _read_saved(folder)
    return _saved[stamp]


def _read_saved(folder: Path) -> tuple[tuple[Path, Preset], ...]:
    """Every readable preset file in ``folder``; an unreadable one is left out with a warning."""
    found = []
    for path in sorted(folder.glob("*.json")):
        try:
            found.append((path, Preset.model_validate_json(_read_bounded(path))))
        except (PresetError, ValidationError) as error:
            reason = (
                describe_validation_error(error) if isinstance(error, ValidationError) else error
            )
            warnings.warn(f"{path}: not a preset, left out: {reason}", PresetWarning, stacklevel=4)
    return tuple(found)


def saved_presets() -> tuple[Preset, ...]:
    """The user's saved presets by name; an unreadable file is left out with a warning."""
    return tuple(preset for _, preset in _saved_files())


def all_presets() -> tuple[Preset, ...]:
    """The built-in presets, then the saved ones (a saved preset replaces a built-in's name)."""
    presets = {preset.name: preset for preset in BUILT_IN}
    presets.update((preset.name, preset) for preset in saved_presets())
    return tuple(presets.values())


def presets_for(volume: Volume) -> tuple[Preset, ...]:
    """The presets whose units fit ``volume`` (CT presets only for HU data)."""
    return tuple(preset for preset in all_presets() if fits(preset, volume))


def find_preset(name: str) -> Preset:
    """The built-in or saved preset called ``name``, else a :class:`PresetError`."""
    presets = {preset.name: preset for preset in all_presets()}
    if name in presets:
        return presets[name]
    raise PresetError(f"no preset {name!r} (see `volvis presets list`)")


# -- import ----------------------------------------------------------------------------------


def import_presets(path: str | os.PathLike[str]) -> tuple[Preset, ...]:
    """Read every preset in a Slicer or ParaView file and save each under its own name."""
    presets = read_preset_file(path)
    for preset in presets:
        save_preset(preset)
    return presets


#: One entry of a preset file: what it is called there and how to make its preset.
Entry = tuple[str, Callable[[], Preset]]


def read_preset_file(path: str | os.PathLike[str]) -> tuple[Preset, ...]:
    """The presets of a Slicer presets XML file, a Slicer ``.vp`` file or ParaView JSON.

    The format is told by the first character: ``<`` XML, ``[`` or ``{`` JSON, else ``.vp``.
    An entry with a bad name or value, or a categorical ParaView colour map, is left out with a
    :class:`PresetWarning` naming it.

    Raises
    ------
    PresetError
        The file is missing, larger than :data:`MAX_FILE_BYTES`, malformed, holds a document
        type or entity declaration (XML), no preset, or no entry that can be used (the message
        says what is wrong with the first).
    """
    path = Path(path)
    data = _read_bounded(path)
    try:
        text = data.decode("utf-8-sig").lstrip()
    except UnicodeDecodeError:
        raise PresetError(f"{path}: not a preset file: not UTF-8 text") from None
    try:
        entries = _entries(path, text)
    except (ValueError, TypeError, KeyError, RecursionError) as error:
        raise PresetError(f"{path}: bad preset file: {_reason(error)}") from None
    presets, problems = [], []
    for label, make in entries:
        try:
            preset = make()
            check_name(preset.name)
        except ValidationError as error:
            problems.append((label, "bad preset", describe_validation_error(error)))
        except (ValueError, TypeError, KeyError, RecursionError) as error:
            problems.append((label, "bad preset file", _reason(error)))
        else:
            presets.append(preset)
    if not presets:
        _, kind, reason = problems[0]
        raise PresetError(f"{path}: {kind}: {reason}")
    for label, _, reason in problems:
        warnings.warn(f"{path}: preset {label!r} left out: {reason}", PresetWarning, stacklevel=2)
    return tuple(presets)


def _entries(path: Path, text: str) -> list[Entry]:
    """The entries of a preset file's ``text`` (at least one), by its format."""
    if text.startswith("<"):
        entries = _from_slicer_xml(text)
    elif text.startswith(("[", "{")):
        entries = _from_paraview(text)
    elif path.suffix.lower() == ".vp" or _starts_with_a_number(text):
        entries = [(path.stem, partial(_from_slicer, path.stem, _vp_fields(text)))]
    else:
        raise ValueError(
            "not a 3D Slicer presets XML file, a Slicer .vp file or ParaView colour-map JSON"
        )
    if not entries:
        raise ValueError("it holds no preset")
    return entries


def _starts_with_a_number(text: str) -> bool:
    """Whether the first line is a number, as a Slicer ``.vp`` file's (its interpolation)."""
    first = text.split("\n", 1)[0].strip()
    try:
        float(first)
    except ValueError:
        return False
    return True


def _reason(error: Exception) -> str:
    if isinstance(error, KeyError):
        return f"missing {error.args[0]}"
    if isinstance(error, RecursionError):
        return "nested too deeply"
    return str(error)


def _read_bounded(path: Path) -> bytes:
    """The bytes of ``path`` if it is a file of at most :data:`MAX_FILE_BYTES`."""
    try:
        with open(path, "rb") as stream:
            data = stream.read(MAX_FILE_BYTES + 1)
    except OSError as error:
        raise PresetError(f"{path}: cannot read it: {error.strerror or error}") from None
    if len(data) > MAX_FILE_BYTES:
        raise PresetError(f"{path}: larger than {MAX_FILE_BYTES // 2**20} MiB: not a preset file")
    return data


def merged(
    opacity: Sequence[tuple[float, float]], colour: Sequence[tuple[float, float, float, float]]
) -> TransferFunction1D:
    """One function from an opacity ``(x, a)`` and a colour ``(x, r, g, b)`` function.

    Both are piecewise linear and clamped beyond their ends (as VTK's are), so evaluating each
    at the union of their control points gives the same function; a jump (two points at one x)
    is kept as two points.
    """
    a_x, a_v = _knots(opacity)
    c_x, c_v = _knots(colour)
    points = []
    for x in np.unique(np.concatenate([a_x, c_x])):
        a_left, a_right = _limits(a_x, a_v, x)
        c_left, c_right = _limits(c_x, c_v, x)
        sides = [(c_left, a_left)]
        if not (np.array_equal(a_left, a_right) and np.array_equal(c_left, c_right)):
            sides.append((c_right, a_right))
        for (r, g, b), (a,) in sides:
            points.append(ControlPoint(value=float(x), r=r, g=g, b=b, a=a))
    return TransferFunction1D(points=tuple(points))


def _knots(rows: Sequence[Sequence[float]]) -> tuple[np.ndarray, np.ndarray]:
    """Positions ``(n,)`` and values ``(n, k)`` of a function's points, in order of position."""
    array = np.asarray(rows, dtype=np.float64)
    if array.ndim != 2 or len(array) == 0 or not np.isfinite(array).all():
        raise ValueError("a function needs finite control points")
    order = np.argsort(array[:, 0], kind="stable")
    return array[order, 0], array[order, 1:]


def _limits(xs: np.ndarray, values: np.ndarray, x: float) -> tuple[np.ndarray, np.ndarray]:
    """The function's values just left and just right of ``x`` (equal but at a jump)."""
    first, last = np.searchsorted(xs, x, "left"), np.searchsorted(xs, x, "right")
    if first < last:
        return values[first], values[last - 1]
    if first == 0 or first == len(xs):
        end = values[min(first, len(xs) - 1)]
        return end, end
    t = (x - xs[first - 1]) / (xs[first] - xs[first - 1])
    inside = values[first - 1] + t * (values[first] - values[first - 1])
    return inside, inside


def _groups(numbers: Sequence[float], size: int, what: str) -> list[tuple[float, ...]]:
    """``numbers`` as rows of ``size`` (a list that does not divide evenly is an error)."""
    if len(numbers) == 0 or len(numbers) % size:
        raise ValueError(f"{what} needs groups of {size} numbers, got {len(numbers)}")
    return [tuple(numbers[i : i + size]) for i in range(0, len(numbers), size)]


# -- 3D Slicer ------------------------------------------------------------------------------

#: The fields of a Slicer ``.vp`` file, one a line, in order.
VP_FIELDS = (
    "interpolation",
    "shade",
    "diffuse",
    "ambient",
    "specular",
    "specularPower",
    "scalarOpacity",
    "gradientOpacity",
    "colorTransfer",
)


def _from_slicer_xml(text: str) -> list[Entry]:
    """The ``VolumeProperty`` elements of a Slicer presets (MRML) file."""
    lowered = text.lower()
    if "<!doctype" in lowered or "<!entity" in lowered:
        raise ValueError("it declares a document type or entities, which presets never do")
    try:
        root = ElementTree.fromstring(text)
    except ElementTree.ParseError as error:
        raise ValueError(f"not well-formed XML: {error}") from None
    return [
        (
            element.attrib.get("name", ""),
            partial(_from_slicer, element.attrib.get("name", ""), element.attrib),
        )
        for element in root.iter("VolumeProperty")
    ]


def _vp_fields(text: str) -> dict[str, str]:
    """A ``.vp`` file's lines as the fields of :data:`VP_FIELDS`."""
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    if len(lines) != len(VP_FIELDS):
        raise ValueError(
            f"a Slicer .vp file has {len(VP_FIELDS)} lines ({', '.join(VP_FIELDS)}), "
            f"this one {len(lines)}"
        )
    return dict(zip(VP_FIELDS, lines, strict=True))


def _slicer_function(fields: Mapping[str, str], key: str, size: int) -> list[tuple[float, ...]]:
    """A Slicer function string ``"count v0 v1 …"`` as rows of ``size``."""
    try:
        numbers = [float(word) for word in fields[key].split()]
    except ValueError:
        raise ValueError(f"{key} holds something that is not a number") from None
    if not numbers or numbers[0] != len(numbers) - 1:
        raise ValueError(f"{key} must start with the count of the numbers that follow")
    return _groups(numbers[1:], size, key)


def _from_slicer(name: str, fields: Mapping[str, str]) -> Preset:
    """A preset of a Slicer volume property's fields (names as in MRML)."""
    notes = []
    gradient = _slicer_function(fields, "gradientOpacity", 2) if "gradientOpacity" in fields else []
    if any(a != 1.0 for _, a in gradient):
        notes.append("Slicer's gradient opacity was dropped (it has no 1-D equivalent)")
    if float(fields.get("interpolation", 1)) != 1:
        notes.append("nearest-value interpolation read as linear")
    shading = Shading(
        enabled=float(fields.get("shade", 0)) != 0,
        ambient=float(fields.get("ambient", 0.1)),
        diffuse=float(fields.get("diffuse", 0.7)),
        specular=float(fields.get("specular", 0.2)),
        shininess=float(fields.get("specularPower", 10)),
    )
    units = PresetUnits.HOUNSFIELD if name.upper().startswith("CT") else PresetUnits.VALUE
    return Preset(
        name=name,
        units=units,
        tf1d=merged(
            _slicer_function(fields, "scalarOpacity", 2),
            _slicer_function(fields, "colorTransfer", 4),
        ),
        shading=shading,
        description="; ".join(["imported from 3D Slicer", *notes]),
    )


# -- ParaView -------------------------------------------------------------------------------


def _from_paraview(text: str) -> list[Entry]:
    """The colour maps of a ParaView presets JSON file (a list of objects, or one object)."""
    try:
        document = json.loads(text)
    except json.JSONDecodeError as error:
        raise ValueError(f"not JSON: {error}") from None
    maps = [document] if isinstance(document, dict) else document
    if not isinstance(maps, list) or not all(isinstance(m, dict) for m in maps):
        raise ValueError("ParaView presets are a list of objects")
    return [
        (str(m.get("Name", f"number {number}")), partial(_from_paraview_map, m))
        for number, m in enumerate(maps, start=1)
    ]


def _from_paraview_map(colour_map: Mapping[str, Any]) -> Preset:
    """A preset of one ParaView colour map (``Name``, ``RGBPoints``, optional ``Points``)."""
    name = colour_map["Name"]
    if not isinstance(name, str):
        raise ValueError("Name must be a string")
    if "RGBPoints" not in colour_map and CATEGORICAL_KEYS & set(colour_map):
        raise ValueError(
            "a categorical colour map (IndexedColors, Annotations): colours for single values, "
            "not a transfer function"
        )
    colour = _groups(colour_map["RGBPoints"], 4, f"{name}: RGBPoints")
    notes = ["imported from ParaView"]
    space = colour_map.get("ColorSpace", "RGB")
    if space != "RGB":
        notes.append(f"colours interpolated in RGB, not {space}")
    if "Points" in colour_map:
        rows = _groups(colour_map["Points"], 4, f"{name}: Points")
        if any((mid, sharp) != (0.5, 0.0) for _, _, mid, sharp in rows):
            notes.append("opacity midpoints and sharpness read as linear")
        opacity = [(x, a) for x, a, _, _ in rows]
    else:
        low, high = min(row[0] for row in colour), max(row[0] for row in colour)
        opacity = [(low, 0.0), (high, 1.0)]
        notes.append("no opacity given: a ramp from 0 to 1, as ParaView's default")
    own = colour_map.get(VOLVIS_KEY, {})
    if not isinstance(own, dict):
        raise ValueError(f"{VOLVIS_KEY} must be an object")
    return Preset(
        name=name,
        units=own.get("units", PresetUnits.VALUE),
        tf1d=merged(opacity, colour),
        shading=own.get("shading"),
        description=own.get("description", "; ".join(notes)),
    )


def paraview_json(preset: Preset) -> str:
    """``preset`` as ParaView's colour-map JSON: a list holding one object.

    ``RGBPoints`` and ``Points`` share the preset's control points (opacity midpoint 0.5 and
    sharpness 0: linear); the units, shading and description go under :data:`VOLVIS_KEY`.

    Raises
    ------
    PresetError
        The preset has no 1-D function (a 2-D preset: ParaView's maps are 1-D).
    """
    if preset.tf1d is None:
        raise PresetError(
            f"preset {preset.name!r} is a 2-D transfer function; ParaView's colour maps hold "
            "1-D ones only"
        )
    values, rgba = preset.tf1d.as_arrays()
    own = {"units": preset.units.value, "description": preset.description}
    if preset.shading is not None:
        own["shading"] = preset.shading.model_dump()
    colour_map = {
        "Name": preset.name,
        "ColorSpace": "RGB",
        "RGBPoints": [float(v) for x, c in zip(values, rgba, strict=True) for v in (x, *c[:3])],
        "Points": [float(v) for x, c in zip(values, rgba, strict=True) for v in (x, c[3], 0.5, 0)],
        VOLVIS_KEY: own,
    }
    return json.dumps([colour_map], indent=2)


def export_preset(preset: Preset, path: str | os.PathLike[str]) -> None:
    """Write ``preset`` to ``path`` as ParaView JSON (:func:`paraview_json`), atomically."""
    write_atomically(path, paraview_json(preset).encode("utf-8"))
