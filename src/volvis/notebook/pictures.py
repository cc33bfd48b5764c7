"""Static pictures for notebooks: a volume and its reference, settings from keywords, and
rendered frames that display as PNGs carrying their scene.

Every :class:`~volvis.render.RenderResult` displays as a PNG carrying its scene (the volume's
reference, the frame's settings and this build; see ``RenderResult.scene``). A volume read by
path names itself (``VolumeReference.of``); :func:`with_scene` gives a frame the reference the
notebook opened it with instead, and :func:`render` renders and does that in one call.
"""

from __future__ import annotations

import base64
import dataclasses
import html
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from volvis.document import SECTIONS, first_settings
from volvis.io.sources import open_source
from volvis.model.overrides import apply_changes
from volvis.model.scene import Scene, VolumeReference
from volvis.model.settings import RenderSettings
from volvis.model.volume import Volume
from volvis.render import RenderResult
from volvis.render import render as render_frame
from volvis.render.build import current_build

#: What a notebook passes to open a volume: a path, or a volume already read.
VolumeOrPath = Volume | str | os.PathLike[str]


@dataclass(frozen=True, eq=False)
class Opened:
    """A volume a notebook shows and how a scene refers to it (None: it cannot)."""

    volume: Volume
    reference: VolumeReference | None


class MissingReference(ValueError):
    """A scene was asked for a volume whose origin is not known."""


def open_volume(volume_or_path: VolumeOrPath, reference: VolumeReference | None = None) -> Opened:
    """Read ``volume_or_path`` (a file or DICOM folder) or take the volume given.

    A path's reference is the one the command line and the app record
    (:func:`volvis.io.sources.open_source`). A volume read by :func:`volvis.read_volume` is referred
    to by :meth:`VolumeReference.of` (its path and reader options) unless ``reference`` is given
    (a volume built in memory has none: its pictures carry no scene).

    Raises
    ------
    volvis.io.VolumeReadError
        The path cannot be read.
    TypeError
        ``volume_or_path`` is neither a volume nor a path.
    ValueError
        ``reference``'s digest is not the volume's.
    """
    if isinstance(volume_or_path, Volume):
        volume = volume_or_path
        reference = reference if reference is not None else VolumeReference.of(volume)
    elif isinstance(volume_or_path, str | os.PathLike):
        source = open_source(volume_or_path)
        volume, reference = source.volume, reference or source.reference
    else:
        raise TypeError(f"expected a volvis.Volume or a path, got {type(volume_or_path).__name__}")
    if reference is not None and reference.sha256 != volume.sha256:
        raise ValueError(
            f"the reference's digest {reference.sha256[:12]}… is not the volume's "
            f"{volume.sha256[:12]}… ({reference.describe()})"
        )
    return Opened(volume, reference)


def settings_for(
    volume: Volume,
    settings: RenderSettings | None,
    fields: Mapping[str, Any],
    *,
    caller: str,
    options: tuple[str, ...] = (),
) -> RenderSettings:
    """``settings`` (default: the volume's first settings) changed by ``fields``, validated.

    A keyword names a settings section: its value replaces the section (``mode="mip"``,
    ``camera=Camera(...)``), or a mapping changes only the fields it names
    (``shading={"enabled": True}`` keeps the coefficients).

    Raises
    ------
    TypeError
        A keyword is neither one of ``options`` nor a settings section; the message names every
        valid one.
    volvis.model.overrides.UnknownSettingError
        A mapping names a field its section does not have.
    pydantic.ValidationError
        A value is not valid for its field (the error names the field).
    """
    check_keywords(fields, caller=caller, options=options)
    base = settings if settings is not None else first_settings(volume)
    return apply_changes(base, _changes(fields))


def check_keywords(fields: Mapping[str, Any], *, caller: str, options: tuple[str, ...]) -> None:
    """Refuse keywords that are neither one of ``options`` nor a settings section.

    Raises
    ------
    TypeError
        Naming the unknown keywords and every valid one.
    """
    unknown = sorted(set(fields) - set(SECTIONS) - set(options))
    if unknown:
        valid = ", ".join((*options, *SECTIONS))
        raise TypeError(
            f"{caller}() got unexpected keyword argument(s) {', '.join(map(repr, unknown))}; "
            f"valid keywords: {valid}"
        )


def _changes(fields: Mapping[str, Any]) -> list[tuple[str, Any]]:
    """Dotted-key changes of keyword fields: a mapping's items one by one, else the section."""
    changes: list[tuple[str, Any]] = []
    for section, value in fields.items():
        if isinstance(value, Mapping):
            changes.extend((f"{section}.{key}", item) for key, item in value.items())
        else:
            changes.append((section, value))
    return changes


def with_scene(result: RenderResult, reference: VolumeReference | None) -> RenderResult:
    """``result``, its scene naming the volume by ``reference`` (where that is known: it knows
    reader options that the volume's own :meth:`VolumeReference.of` may not)."""
    return result if reference is None else dataclasses.replace(result, reference=reference)


def scene_of(reference: VolumeReference | None, settings: RenderSettings) -> Scene:
    """The scene of ``settings`` on the volume ``reference`` names (with this build).

    Raises
    ------
    MissingReference
        ``reference`` is None: the volume was built in memory.
    """
    if reference is None:
        raise MissingReference(
            "this volume's origin is unknown (it was built in memory or read with reader "
            "options), so no scene can name it; open it by path, or pass reference="
        )
    return Scene(volume=reference, settings=settings, build=current_build())


def render(
    volume_or_path: VolumeOrPath,
    settings: RenderSettings | None = None,
    *,
    reference: VolumeReference | None = None,
    **fields: Any,
) -> RenderResult:
    """Render one full frame that a notebook displays as a PNG carrying its scene.

    Parameters
    ----------
    volume_or_path
        A volume (from :func:`volvis.read_volume`) or a path to read.
    settings
        The settings to start from (default: the volume's first settings, as the app shows it).
    reference
        How the scene names the volume, for a volume that was not read from a path alone.
    **fields
        Settings sections to replace, e.g. ``mode="mip"``, ``image={"width": 256}``.

    Raises
    ------
    TypeError
        A keyword is not a settings section (the message names the valid ones).
    pydantic.ValidationError
        A value is not valid.
    """
    opened = open_volume(volume_or_path, reference)
    chosen = settings_for(
        opened.volume, settings, fields, caller="render", options=("settings", "reference")
    )
    return with_scene(render_frame(opened.volume, chosen), opened.reference)


@dataclass(frozen=True, eq=False)
class SideBySide:
    """Frames shown in a row with captions, each as a PNG carrying its scene (an HTML output,
    so a static notebook shows it too).

    Attributes
    ----------
    results
        The frames, left to right.
    captions
        One caption per frame (default: each frame's mode).
    """

    results: tuple[RenderResult, ...]
    captions: tuple[str, ...]

    def _repr_html_(self) -> str:
        cells = []
        for result, caption in zip(self.results, self.captions, strict=True):
            png = result._repr_png_()  # volvis.io, imported here, writes PNGs: never None
            data = base64.b64encode(png).decode("ascii")
            cells.append(
                "<figure style='margin:0 8px 0 0'>"
                f"<img src='data:image/png;base64,{data}'/>"
                f"<figcaption style='text-align:center'>{html.escape(caption)}</figcaption>"
                "</figure>"
            )
        return f"<div style='display:flex;flex-wrap:wrap'>{''.join(cells)}</div>"


def side_by_side(*results: RenderResult, captions: Sequence[str] | None = None) -> SideBySide:
    """Show frames next to each other, e.g. to compare two settings.

    Raises
    ------
    ValueError
        ``captions`` does not have one entry per frame.
    """
    chosen = tuple(captions) if captions is not None else tuple(r.settings.mode for r in results)
    if len(chosen) != len(results):
        raise ValueError(f"{len(results)} frames but {len(chosen)} captions")
    return SideBySide(tuple(results), tuple(str(c) for c in chosen))
