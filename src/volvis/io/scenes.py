"""Scene files: atomic writes and validated, migrated reads whose errors name the file."""

from __future__ import annotations

import contextlib
import errno
import os
import secrets
import stat
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from volvis.model.scene import MAX_SCENE_JSON_BYTES, Scene, SceneFormatError

#: The longest input value quoted in a message, in characters.
SHOWN_CHARS = 60


class SceneFileError(ValueError):
    """A scene file that cannot be read, parsed or validated; the message names the file."""


def shorten(text: str, limit: int = SHOWN_CHARS) -> str:
    """``text`` cut to ``limit`` characters, the cut marked with an ellipsis."""
    return text if len(text) <= limit else text[: limit - 1] + "…"


def describe_validation_error(error: ValidationError, limit: int = 3) -> str:
    """One line naming each failing field by its dotted path: ``camera.zoom: ... (got -1)``."""
    parts = []
    for item in error.errors(include_url=False)[:limit]:
        location = ".".join(str(part) for part in item["loc"]) or "(document)"
        message = item["msg"]
        if item["type"] == "extra_forbidden":
            message = "unknown field"
        got = item.get("input")
        hidden = item["type"] == "missing" or isinstance(got, dict)
        shown = "" if hidden else f" (got {_shown(got)})"
        parts.append(f"{location}: {message}{shown}")
    more = error.error_count() - limit
    if more > 0:
        parts.append(f"and {more} more problem{'s' if more > 1 else ''}")
    return "; ".join(parts)


def _shown(value: Any) -> str:
    """``repr(value)`` cut to :data:`SHOWN_CHARS` characters."""
    try:
        return shorten(repr(value))
    except ValueError:  # an integer of more digits than Python writes out
        return "an integer of thousands of digits"


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` (same suffix) that replaces ``path`` on success.

    If the body raises (including ``KeyboardInterrupt``) the temporary file is removed and
    ``path`` is left as it was, so an interrupted write never leaves a half-written file. A file
    replaced keeps its permission bits; a symbolic link stays one: the file it points to is
    replaced. An ``OSError`` names ``path``, never the temporary file.
    """
    target = Path(path)
    final = Path(os.path.realpath(target))
    if final.is_dir():
        raise IsADirectoryError(errno.EISDIR, "it is a folder, not a file", str(target))
    temp = final.with_name(f".{final.name}.{secrets.token_hex(4)}.part{final.suffix}")
    try:
        os.close(os.open(temp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
    except OSError as error:
        raise OSError(error.errno, f"cannot write here: {error.strerror}", str(target)) from None
    try:
        yield temp
        _keep_mode(final, temp)
        os.replace(temp, final)
    except BaseException as error:
        with contextlib.suppress(FileNotFoundError):
            temp.unlink()
        renamed = _naming_target(error, temp, target) if isinstance(error, OSError) else None
        if renamed is not None:
            raise renamed from None
        raise


def _naming_target(error: OSError, temp: Path, target: Path) -> OSError | None:
    """``error`` naming ``target`` where it names the temporary file ``temp`` (else None)."""
    if str(temp) in (str(error.filename), str(error.filename2)):
        return OSError(error.errno, error.strerror, str(target))
    if str(temp) in str(error):
        return OSError(str(error).replace(str(temp), str(target)))
    return None


def _keep_mode(existing: Path, replacement: Path) -> None:
    """Give ``replacement`` the permission bits of ``existing``, if that file exists."""
    try:
        mode = stat.S_IMODE(existing.stat().st_mode)
    except FileNotFoundError:
        return
    os.chmod(replacement, mode)


def write_atomically(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` through a synced temporary file and an atomic rename."""
    with atomic_output(path) as temp, open(temp, "wb") as stream:
        stream.write(data)
        stream.flush()
        os.fsync(stream.fileno())


def save_scene(path: str | os.PathLike[str], scene: Scene) -> None:
    """Write ``scene`` as readable JSON to ``path``, atomically."""
    write_atomically(path, scene.to_json().encode("utf-8"))


def parse_scene(text: str | bytes, source: str) -> Scene:
    """Parse, migrate and validate a scene; errors are :class:`SceneFileError` naming ``source``.

    The text may be hostile: :meth:`~volvis.model.scene.Scene.from_json` refuses more than
    :data:`~volvis.model.scene.MAX_SCENE_JSON_BYTES`, deep nesting and huge numbers.
    """
    try:
        return Scene.from_json(text)
    except SceneFormatError as error:
        raise SceneFileError(f"{source}: bad scene: {error}") from None
    except ValidationError as error:
        raise SceneFileError(f"{source}: bad scene: {describe_validation_error(error)}") from None
    except RecursionError:
        raise SceneFileError(f"{source}: bad scene: the JSON is nested too deeply") from None


def load_scene(path: str | os.PathLike[str]) -> Scene:
    """Read a scene JSON file of any known schema version.

    At most :data:`~volvis.model.scene.MAX_SCENE_JSON_BYTES` (and one more) are read, whatever
    the file's size.

    Raises
    ------
    SceneFileError
        The file is missing or unreadable, too large, not JSON, of an unknown schema version,
        or a field is missing, unknown or out of range; the message names the file and field.
    """
    try:
        with open(path, "rb") as stream:
            text = stream.read(MAX_SCENE_JSON_BYTES + 1)
    except OSError as error:
        raise SceneFileError(f"{path}: cannot read scene file: {error.strerror or error}") from None
    if len(text) > MAX_SCENE_JSON_BYTES:
        raise SceneFileError(
            f"{path}: bad scene: the file is longer than the {MAX_SCENE_JSON_BYTES:,} bytes "
            "a scene may have"
        )
    return parse_scene(text, str(path))
