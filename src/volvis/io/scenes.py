"""Scene files: atomic writes and validated, migrated reads whose errors name the file."""

from __future__ import annotations

import contextlib
import os
import secrets
from collections.abc import Iterator
from pathlib import Path

from pydantic import ValidationError

from volvis.model.scene import Scene, SceneFormatError


class SceneFileError(ValueError):
    """A scene file that cannot be read, parsed or validated; the message names the file."""


def describe_validation_error(error: ValidationError, limit: int = 3) -> str:
    """One line naming each failing field by its dotted path: ``camera.zoom: ... (got -1)``."""
    parts = []
    for item in error.errors(include_url=False)[:limit]:
        location = ".".join(str(part) for part in item["loc"]) or "(document)"
        message = item["msg"]
        if item["type"] == "extra_forbidden":
            message = "unknown field"
        got = item.get("input")
        shown = f" (got {got!r})" if item["type"] != "missing" and not isinstance(got, dict) else ""
        parts.append(f"{location}: {message}{shown}")
    more = error.error_count() - limit
    if more > 0:
        parts.append(f"and {more} more problem{'s' if more > 1 else ''}")
    return "; ".join(parts)


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` (same suffix) that replaces ``path`` on success.

    If the body raises (including ``KeyboardInterrupt``) the temporary file is removed and
    ``path`` is left as it was, so an interrupted write never leaves a half-written file.
    """
    target = Path(path)
    temp = target.with_name(f".{target.name}.{secrets.token_hex(4)}.part{target.suffix}")
    try:
        os.close(os.open(temp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
    except OSError as error:
        raise OSError(error.errno, f"cannot write here: {error.strerror}", str(target)) from None
    try:
        yield temp
        os.replace(temp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            temp.unlink()
        raise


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
    """Parse, migrate and validate a scene; errors are :class:`SceneFileError` naming ``source``."""
    try:
        return Scene.from_json(text)
    except SceneFormatError as error:
        raise SceneFileError(f"{source}: bad scene: {error}") from None
    except ValidationError as error:
        raise SceneFileError(f"{source}: bad scene: {describe_validation_error(error)}") from None


def load_scene(path: str | os.PathLike[str]) -> Scene:
    """Read a scene JSON file of any known schema version.

    Raises
    ------
    SceneFileError
        The file is missing or unreadable, not JSON, of an unknown schema version, or a field is
        missing, unknown or out of range; the message names the file and the field.
    """
    try:
        text = Path(path).read_bytes()
    except OSError as error:
        raise SceneFileError(f"{path}: cannot read scene file: {error.strerror or error}") from None
    return parse_scene(text, str(path))
