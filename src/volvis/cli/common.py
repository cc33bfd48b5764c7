"""What the subcommands share: the volume source and reader options, settings overrides, progress.

Heavy modules (the readers, the renderer and its Numba kernels) are imported inside the functions
that need them, so ``volvis --help`` and ``volvis scene`` start quickly.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pydantic import ValidationError

from volvis.io.scenes import describe_validation_error, load_scene
from volvis.model import Camera, RenderMode, RenderSettings, Volume
from volvis.model.scene import Scene, VolumeReference

if TYPE_CHECKING:
    from volvis.render import RenderResult


class CliError(Exception):
    """A user error: printed as one line ``volvis: error: <message>``, exit status 2."""


def warn(message: str) -> None:
    """Print ``volvis: warning: <message>`` on stderr."""
    print(f"volvis: warning: {message}", file=sys.stderr)


# --------------------------------------------------------------------------- argument helpers


class HelpFormatter(argparse.HelpFormatter):
    """Wraps one-paragraph descriptions; keeps multi-line texts (the example epilogs) as written."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        if "\n" in text:
            return "".join(indent + line for line in text.splitlines(keepends=True))
        return super()._fill_text(text, width, indent)


def add_command(
    subparsers: argparse._SubParsersAction, name: str, *, help: str, description: str, epilog: str
) -> argparse.ArgumentParser:
    """Add the subcommand ``name``; ``epilog`` (its examples) is shown as written."""
    return subparsers.add_parser(
        name, help=help, description=description, epilog=epilog, formatter_class=HelpFormatter
    )


def add_scene_source_arguments(parser: argparse.ArgumentParser, scene_help: str) -> None:
    """What :func:`scene_and_volume` reads: an optional source, --scene FILE and --force."""
    add_source_arguments(parser, required=False)
    parser.add_argument("--scene", metavar="FILE", help=scene_help)
    parser.add_argument(
        "--force",
        action="store_true",
        help="with --scene alone: warn instead of failing on a digest mismatch",
    )


def parse_size(text: str) -> tuple[int, int]:
    """``"WxH"`` (or ``W×H``) as positive integers (width, height)."""
    parts = text.lower().replace("×", "x").split("x")
    try:
        width, height = (int(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"size must be WIDTHxHEIGHT, e.g. 640x480, got {text!r}"
        ) from None
    if width < 1 or height < 1:
        raise argparse.ArgumentTypeError(f"size must be positive, got {text!r}")
    return width, height


def _key_value(text: str) -> tuple[str, str]:
    """Split ``KEY=VALUE`` (for ``argparse`` ``type=``)."""
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    return key.strip(), value


def parse_value(text: str) -> Any:
    """A command-line value: JSON when it parses (numbers, true/false, lists), else the string."""
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def add_source_arguments(parser: argparse.ArgumentParser, *, required: bool = True) -> None:
    """PATH | --demo | --phantom NAME [--phantom-param KEY=VALUE ...], plus the reader options."""
    group = parser.add_mutually_exclusive_group(required=required)
    group.add_argument("path", nargs="?", metavar="PATH", help="volume file or DICOM folder")
    group.add_argument("--demo", action="store_true", help="use the built-in demo volume")
    group.add_argument(
        "--phantom",
        metavar="NAME",
        help="use an analytic phantom (demo, sphere, nested_shells, ramp, marschner_lobb)",
    )
    parser.add_argument(
        "--phantom-param",
        metavar="KEY=VALUE",
        type=_key_value,
        action="append",
        default=[],
        help="parameter of --phantom, e.g. n=24 (repeatable; values in JSON)",
    )
    add_reader_options(parser)


def add_reader_options(parser: argparse.ArgumentParser) -> None:
    """The reader options every subcommand that reads a volume takes (for raw files mostly)."""
    group = parser.add_argument_group(
        "reader options (headerless raw files need --shape and --dtype)"
    )
    group.add_argument(
        "--shape", nargs=3, type=int, metavar=("X", "Y", "Z"), help="voxels along x, y, z"
    )
    group.add_argument(
        "--dtype", metavar="TYPE", help="voxel type, e.g. uint8, int16, <u2, float32"
    )
    group.add_argument(
        "--spacing", nargs=3, type=float, metavar=("X", "Y", "Z"), help="voxel size along x, y, z"
    )
    group.add_argument("--format", metavar="NAME", help="force a reader (e.g. raw, fld, nrrd)")


def add_view_arguments(parser: argparse.ArgumentParser, *, with_mode: bool = True) -> None:
    """--mode, --set, --size and the camera shortcuts shared by render, animate and explore."""
    group = parser.add_argument_group("view (applied in this order, --set last)")
    if with_mode:
        group.add_argument(
            "--mode", choices=[m.value for m in RenderMode], help="rendering technique"
        )
    group.add_argument(
        "--size", type=parse_size, metavar="WxH", help="image size in pixels, e.g. 640x480"
    )
    group.add_argument("--azimuth", type=float, metavar="DEG", help="camera turned about world y")
    group.add_argument(
        "--elevation", type=float, metavar="DEG", help="camera tilted up (after azimuth)"
    )
    group.add_argument(
        "--roll", type=float, metavar="DEG", help="camera rolled about the view axis"
    )
    group.add_argument(
        "--zoom", type=float, metavar="Z", help="1 = the volume diagonal fills the image"
    )
    group.add_argument(
        "--set",
        dest="assignments",
        metavar="KEY=VALUE",
        type=_key_value,
        action="append",
        default=[],
        help="any setting by its dotted path, value in JSON: camera.zoom=2, "
        "shading.enabled=true, image.background=[0,0,0.2] (repeatable, applied last)",
    )


# --------------------------------------------------------------------------- settings overrides


def view_assignments(args: argparse.Namespace) -> list[tuple[str, str, Any]]:
    """The overrides given on the command line as ``(option, dotted_key, value)``, in order.

    Unknown setting names are refused here, before any volume is read.
    """
    found: list[tuple[str, str, Any]] = []
    if getattr(args, "mode", None):
        found.append(("--mode", "mode", args.mode))
    if getattr(args, "size", None):
        found += [("--size", "image.width", args.size[0]), ("--size", "image.height", args.size[1])]
    angles = [getattr(args, name, None) for name in ("azimuth", "elevation", "roll")]
    if any(a is not None for a in angles):
        azimuth, elevation, roll = (a or 0.0 for a in angles)
        rotation = Camera.from_angles(azimuth, elevation, roll).rotation
        found.append(("--azimuth/--elevation/--roll", "camera.rotation", list(rotation)))
    if getattr(args, "zoom", None) is not None:
        found.append(("--zoom", "camera.zoom", args.zoom))
    for key, text in getattr(args, "assignments", []):
        found.append((f"--set {key}={text}", key, parse_value(text)))
    check_assignments(found)
    return found


def _child(node: Any, part: str, where: str, key: str, option: str) -> tuple[Any, Any]:
    """The container key (or list index) ``part`` of ``node`` and the value there."""
    if isinstance(node, dict) and part in node:
        return part, node[part]
    if isinstance(node, list) and part.isdigit() and int(part) < len(node):
        return int(part), node[int(part)]
    if isinstance(node, dict):
        known = ", ".join(node)
    elif isinstance(node, list):
        known = f"indices 0..{len(node) - 1}" if node else "no entries"
    else:
        known = "no fields"
    raise CliError(f"{option}: unknown setting {key!r} ({where} has {known})")


def _assign(
    document: dict[str, Any], key: str, value: Any, option: str, *, dry: bool = False
) -> None:
    """Set ``document[a][b]... = value`` for ``key = "a.b..."``; every part must exist.

    With ``dry`` only the names are checked, as far as the first list (whose length depends
    on the settings the value lands in).
    """
    parts = key.split(".")
    node: Any = document
    for depth, part in enumerate(parts):
        if dry and isinstance(node, list):
            return
        where = ".".join(parts[:depth]) or "settings"
        index, child = _child(node, part, where, key, option)
        if depth == len(parts) - 1 and not dry:
            node[index] = value
        node = child


def check_assignments(assignments: Sequence[tuple[str, str, Any]]) -> None:
    """Refuse unknown setting names early, before a volume is read."""
    document = RenderSettings().model_dump(mode="json")
    for option, key, value in assignments:
        _assign(document, key, value, option, dry=True)


def apply_assignments(
    settings: RenderSettings, assignments: Sequence[tuple[str, str, Any]]
) -> RenderSettings:
    """``settings`` with each ``(option, dotted_key, value)`` applied, validated at the end."""
    if not assignments:
        return settings
    document = settings.model_dump(mode="json")
    for option, key, value in assignments:
        _assign(document, key, value, option)
    try:
        return RenderSettings.model_validate(document)
    except ValidationError as error:
        raise CliError(f"invalid setting: {describe_validation_error(error)}") from None


def needs_gradient(settings: RenderSettings) -> bool:
    """Whether rendering ``settings`` uses the gradient volume."""
    shaded = settings.shading.enabled and settings.mode in (RenderMode.COMPOSITE, RenderMode.TF2D)
    return shaded or settings.mode in (RenderMode.TF2D, RenderMode.ISOSURFACE)


# --------------------------------------------------------------------------- progress


@contextlib.contextmanager
def progress_bar(description: str) -> Iterator[Callable[[float], None]]:
    """A progress callback taking fractions 0..1: a tqdm bar on a terminal, silent otherwise."""
    from tqdm import tqdm

    stream = sys.stderr
    enabled = hasattr(stream, "isatty") and stream.isatty()
    with tqdm(
        total=100,
        desc=description,
        unit="%",
        leave=False,
        file=stream,
        disable=not enabled,
        bar_format="{desc}: {percentage:3.0f}%|{bar}| {elapsed}<{remaining}",
    ) as bar:

        def update(fraction: float) -> None:
            bar.update(max(0.0, min(100.0, 100.0 * fraction)) - bar.n)

        yield update


def ensure_gradient(volume: Volume) -> None:
    """Compute the volume's gradient (cached on it) with a progress bar."""
    if not volume.has_gradient:
        with progress_bar("gradient") as update:
            volume.gradient(update)


def render_frame(volume: Volume, settings: RenderSettings) -> RenderResult:
    """Render one full frame with progress bars for the gradient (when needed) and the rows."""
    from volvis.render import render

    if needs_gradient(settings):
        ensure_gradient(volume)
    with progress_bar("rendering") as update:
        return render(volume, settings, progress=update)


# --------------------------------------------------------------------------- volumes


@dataclass(frozen=True)
class Source:
    """A volume loaded for a command, and how a scene refers to it."""

    volume: Volume
    reference: VolumeReference


def reader_options(args: argparse.Namespace) -> dict[str, Any]:
    """The reader options given on the command line (only those given)."""
    options: dict[str, Any] = {}
    if getattr(args, "shape", None):
        options["shape"] = list(args.shape)
    if getattr(args, "dtype", None):
        options["dtype"] = args.dtype
    if getattr(args, "spacing", None):
        options["spacing"] = list(args.spacing)
    if getattr(args, "format", None):
        options["format"] = args.format
    return options


def read_path(path: str, options: dict[str, Any]) -> Volume:
    """Read a volume file or folder with a progress bar."""
    from volvis.io import read_volume

    with progress_bar(f"reading {Path(path).name}") as update:
        return read_volume(path, progress=update, **options)


def build_phantom(name: str, params: dict[str, Any]) -> Volume:
    """An analytic phantom by name; a bad name or parameter is a :class:`CliError`."""
    from volvis.io.phantoms import make_phantom

    try:
        return make_phantom(name, **params)
    except (TypeError, ValueError) as error:
        raise CliError(f"--phantom {name}: {error}") from None


def _reference(volume: Volume, **fields: Any) -> VolumeReference:
    return VolumeReference(sha256=volume.sha256, **fields)


def has_source(args: argparse.Namespace) -> bool:
    """Whether PATH, --demo or --phantom was given."""
    return bool(args.path or args.demo or args.phantom)


def load_source(args: argparse.Namespace) -> Source:
    """The volume named by PATH / --demo / --phantom and the reader options."""
    options = reader_options(args)
    if args.phantom_param and not args.phantom:
        raise CliError("--phantom-param needs --phantom NAME")
    if (args.demo or args.phantom) and options:
        raise CliError(
            f"reader options ({', '.join('--' + k for k in options)}) apply to files only"
        )
    if args.demo:
        from volvis.io.phantoms import demo_volume

        volume = demo_volume()
        return Source(volume, _reference(volume, demo=True))
    if args.phantom:
        params = {key: parse_value(text) for key, text in args.phantom_param}
        volume = build_phantom(args.phantom, params)
        return Source(volume, _reference(volume, phantom=args.phantom, options=params))
    volume = read_path(args.path, options)
    return Source(volume, _reference(volume, path=args.path, options=options))


def load_reference(reference: VolumeReference, *, scene_path: str, force: bool) -> Volume:
    """Load the volume a scene names (see :func:`volvis.io.references.open_reference`).

    Parameters
    ----------
    reference
        The scene's volume reference.
    scene_path
        The file the scene came from: named in messages; a relative volume path is also looked
        for beside it.
    force
        Turn a digest mismatch into a warning.
    """
    from volvis.io.references import open_reference

    with progress_bar(f"reading {reference.describe()}") as update:
        volume = open_reference(reference, scene_path, progress=update)
    if volume.sha256 != reference.sha256:
        message = (
            f"{reference.describe()} has sha256 {volume.sha256}, but {scene_path} was made from "
            f"the volume with sha256 {reference.sha256}"
        )
        if not force:
            raise CliError(f"{message}; pass --force to render it anyway")
        warn(f"{message}; rendering it anyway (--force)")
    return volume


def scene_and_volume(args: argparse.Namespace) -> tuple[Source, RenderSettings]:
    """The volume and base settings of render / animate: from the source, the scene, or both.

    With ``--scene`` and no source the scene's own volume is loaded (digest checked, see
    ``--force``); with a source the scene's settings are applied to that volume; with neither
    settings the volume's defaults (:meth:`RenderSettings.for_volume`) are used.
    """
    assignments = view_assignments(args)
    scene: Scene | None = load_scene(args.scene) if getattr(args, "scene", None) else None
    if has_source(args):
        source = load_source(args)
    elif scene is not None:
        volume = load_reference(scene.volume, scene_path=str(args.scene), force=args.force)
        source = Source(volume, scene.volume.model_copy(update={"sha256": volume.sha256}))
    else:
        raise CliError("give a volume (PATH, --demo or --phantom NAME) or --scene FILE")
    if scene is not None:
        settings = scene.settings
    else:
        ensure_gradient(source.volume)
        settings = RenderSettings.for_volume(source.volume)
    return source, apply_assignments(settings, assignments)


def check_output(path: str, suffixes: Sequence[str], option: str = "-o") -> str:
    """Refuse, before any work, an output with another suffix or in a missing folder."""
    target = Path(path)
    if target.suffix.lower() not in suffixes:
        raise CliError(f"{option} {path}: the file name must end in {' or '.join(suffixes)}")
    if not target.parent.is_dir():
        raise CliError(f"{option} {path}: the folder {target.parent} does not exist")
    return path
