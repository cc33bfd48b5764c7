"""The view options (``--preset``, ``--mode``, ``--size``, camera shortcuts, ``--set``) as settings.

The preset (:mod:`volvis.io.presets`) applies first, once the volume is read; the other options
become dotted-key changes (:mod:`volvis.model.overrides`), applied in the order of the help
text, ``--set`` last; a wrong name, key or value is a :class:`CliError` naming the option.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

from pydantic import ValidationError

from volvis.analysis.presets import PresetMismatch, apply_preset
from volvis.cli.arguments import finite_float, key_value, parse_value
from volvis.cli.errors import CliError
from volvis.io.presets import PresetError, find_preset
from volvis.io.scenes import describe_validation_error, shorten
from volvis.model import Camera, RenderMode, RenderSettings, Volume
from volvis.model.overrides import UnknownSettingError, apply_changes, check_keys
from volvis.model.preset import Preset

#: A view option as a change: ``(option, dotted_key, value)``, the option as the user gave it;
#: the value may be a function of the settings it applies to (the camera angles turn their view).
Assignment = tuple[str, str, Any]


def parse_size(text: str) -> tuple[int, int]:
    """``"WxH"`` (or ``W×H``) as positive integers (width, height)."""
    parts = text.lower().replace("×", "x").split("x")
    try:
        width, height = (int(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"size must be WIDTHxHEIGHT, e.g. 640x480, got {shorten(text)!r}"
        ) from None
    if width < 1 or height < 1:
        raise argparse.ArgumentTypeError(f"size must be positive, got {shorten(text)!r}")
    return width, height


def add_view_arguments(
    parser: argparse.ArgumentParser, *, with_mode: bool = True, with_preset: bool = True
) -> None:
    """--preset, --mode, --set, --size and the camera shortcuts of render, animate, explore."""
    group = parser.add_argument_group("view (applied in this order, --set last)")
    if with_preset:
        group.add_argument(
            "--preset",
            metavar="NAME",
            help="a transfer-function preset (`volvis presets list`): the 1-D TF and its "
            "shading; CT presets only on CT data",
        )
    if with_mode:
        group.add_argument(
            "--mode", choices=[m.value for m in RenderMode], help="rendering technique"
        )
    group.add_argument(
        "--size", type=parse_size, metavar="WxH", help="image size in pixels, e.g. 640x480"
    )
    group.add_argument(
        "--azimuth",
        type=finite_float,
        metavar="DEG",
        help="camera turned about the screen's vertical axis, from the volume's first view "
        "(or the scene's)",
    )
    group.add_argument(
        "--elevation", type=finite_float, metavar="DEG", help="camera tilted up (after azimuth)"
    )
    group.add_argument(
        "--roll", type=finite_float, metavar="DEG", help="camera rolled about the view axis"
    )
    group.add_argument(
        "--zoom", type=finite_float, metavar="Z", help="1 = the volume diagonal fills the image"
    )
    group.add_argument(
        "--set",
        dest="assignments",
        metavar="KEY=VALUE",
        type=key_value,
        action="append",
        default=[],
        help="any setting by its dotted path, value in JSON: camera.zoom=2, "
        "shading.enabled=true, image.background=[0,0,0.2] (repeatable, applied last)",
    )


def view_assignments(args: argparse.Namespace) -> list[Assignment]:
    """The overrides given on the command line as ``(option, dotted_key, value)``, in order.

    Unknown setting names are refused here, before any volume is read.
    """
    found: list[Assignment] = []
    if getattr(args, "mode", None):
        found.append(("--mode", "mode", args.mode))
    if getattr(args, "size", None):
        found += [("--size", "image.width", args.size[0]), ("--size", "image.height", args.size[1])]
    angles = [getattr(args, name, None) for name in ("azimuth", "elevation", "roll")]
    if any(a is not None for a in angles):
        azimuth, elevation, roll = (a or 0.0 for a in angles)

        def turned(settings: RenderSettings) -> list[float]:
            start = settings.camera.rotation
            return list(Camera.from_angles(azimuth, elevation, roll, start=start).rotation)

        found.append(("--azimuth/--elevation/--roll", "camera.rotation", turned))
    if getattr(args, "zoom", None) is not None:
        found.append(("--zoom", "camera.zoom", args.zoom))
    for key, text in getattr(args, "assignments", []):
        option = f"--set {key}={shorten(text, 40)}"
        found.append((option, key, parse_value(text, f"--set {key}")))
    try:
        check_keys(key for _, key, _ in found)
    except UnknownSettingError as error:
        raise _naming_option(error, found) from None
    return found


def chosen_preset(args: argparse.Namespace) -> Preset | None:
    """The preset ``--preset`` names (None without one), looked up before any volume is read."""
    name = getattr(args, "preset", None)
    if name is None:
        return None
    try:
        return find_preset(name)
    except PresetError as error:
        raise CliError(f"--preset: {error}") from None


def with_preset(settings: RenderSettings, preset: Preset | None, volume: Volume) -> RenderSettings:
    """``settings`` with ``preset`` applied to ``volume`` (unchanged without one)."""
    if preset is None:
        return settings
    try:
        return apply_preset(settings, preset, volume)
    except PresetMismatch as error:
        raise CliError(f"--preset: {error}") from None


def apply_assignments(
    settings: RenderSettings, assignments: Sequence[Assignment]
) -> RenderSettings:
    """``settings`` with each ``(option, dotted_key, value)`` applied, validated at the end (a
    value that is a function is given ``settings``)."""
    changes = [
        (key, value(settings) if callable(value) else value) for _, key, value in assignments
    ]
    try:
        return apply_changes(settings, changes)
    except UnknownSettingError as error:
        raise _naming_option(error, assignments) from None
    except ValidationError as error:
        raise CliError(f"invalid setting: {describe_validation_error(error)}") from None


def _naming_option(error: UnknownSettingError, assignments: Sequence[Assignment]) -> CliError:
    """``error`` as a :class:`CliError` that starts with the option that gave the key."""
    return CliError(f"{assignments[error.position][0]}: {error}")
