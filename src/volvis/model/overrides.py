"""Changes to render settings by dotted key (``camera.zoom``), applied in order, validated once.

:meth:`volvis.document.Document.update` (a section at a time) and the command line's ``--set``
and view options (any field) change settings through :func:`apply_changes`.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from pydantic import BaseModel

from volvis.model.settings import RenderSettings


class UnknownSettingError(ValueError):
    """A change whose key names no setting; the message names the key and what is there.

    Attributes
    ----------
    key
        The dotted key.
    position
        Which of the changes (or keys) given it is, counting from 0.
    """

    def __init__(self, key: str, problem: str, position: int) -> None:
        super().__init__(f"unknown setting {key!r} ({problem})")
        self.key = key
        self.position = position


def apply_changes(settings: RenderSettings, changes: Iterable[tuple[str, Any]]) -> RenderSettings:
    """``settings`` with each ``(key, value)`` change applied in order, then validated.

    A key is a section (``"camera"``) or a dotted path into one (``"camera.zoom"``,
    ``"tf1d.points.0.a"``); a value is anything the field validates (a model, or its JSON form).

    Raises
    ------
    UnknownSettingError
        A key names no setting.
    pydantic.ValidationError
        A value is not valid for its field (the error names the field).
    """
    fields = _sections(settings)
    for position, (key, value) in enumerate(changes):
        _assign(fields, key, value, position)
    return RenderSettings.model_validate(fields)


def check_keys(keys: Iterable[str]) -> None:
    """Refuse keys that name no setting before there are settings to change.

    Names are checked as far as the first list index or unset optional section (``clip.cut``):
    how many entries a list has, and whether the section is set, depend on the settings the
    change is applied to.

    Raises
    ------
    UnknownSettingError
        A key names no setting.
    """
    fields = _sections(RenderSettings())
    for position, key in enumerate(keys):
        _assign(fields, key, None, position, dry=True)


def _sections(settings: RenderSettings) -> dict[str, Any]:
    """The sections of ``settings`` by name, in order (the root that keys are looked up in)."""
    return {name: getattr(settings, name) for name in RenderSettings.model_fields}


def _assign(
    fields: dict[str, Any], key: str, value: Any, position: int, *, dry: bool = False
) -> None:
    """Set ``fields[a][b]... = value`` for ``key = "a.b..."``; every part must exist.

    A model on the way is replaced by its JSON form, whose entries can be set. With ``dry``
    only the names are checked, as far as the first list.
    """
    parts = key.split(".")
    node: Any = fields
    for depth, part in enumerate(parts):
        if dry and (node is None or isinstance(node, list)):
            return
        index = _index(node, part)
        if index is None:
            where = ".".join(parts[:depth]) or "settings"
            raise UnknownSettingError(key, f"{where} has {_contents(node)}", position)
        if depth == len(parts) - 1:
            if not dry:
                node[index] = value
            return
        if isinstance(node[index], BaseModel):
            node[index] = node[index].model_dump(mode="json")
        node = node[index]


def _index(node: Any, part: str) -> str | int | None:
    """The key (or list index) ``part`` names in ``node``; None where it names nothing."""
    if isinstance(node, dict) and part in node:
        return part
    if isinstance(node, list) and part.isdigit() and int(part) < len(node):
        return int(part)
    return None


def _contents(node: Any) -> str:
    """What ``node`` holds, for a message: its keys, its indices, or no fields."""
    if isinstance(node, dict):
        return ", ".join(node)
    if isinstance(node, list):
        return f"indices 0..{len(node) - 1}" if node else "no entries"
    return "no fields"
