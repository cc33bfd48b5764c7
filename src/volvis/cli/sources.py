"""The volume a subcommand works on: PATH, --demo or --phantom with the reader options, or a scene.

What to open is checked here in the command line's terms (its messages name the options);
:func:`volvis.io.sources.open_source` opens it, as it does for the app.
"""

from __future__ import annotations

import argparse
import contextlib
import os
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

from volvis.cli.arguments import (
    finite_float,
    key_value,
    level_or_auto,
    memory_size,
    non_negative_int,
    parse_value,
    positive_int,
)
from volvis.cli.errors import CliError, warn
from volvis.cli.progress import progress_bar
from volvis.cli.view import apply_assignments, chosen_preset, view_assignments, with_preset
from volvis.data import PHANTOMS
from volvis.document import first_settings
from volvis.io.common import format_bytes, format_dims
from volvis.io.omezarr import LEVEL_KEY, LEVELS_KEY, SCREEN_PIXELS
from volvis.io.references import open_reference
from volvis.io.scenes import load_scene
from volvis.io.sources import Source, open_source
from volvis.model import RenderSettings, Volume
from volvis.model.memory import MEMORY_BUDGET_BYTES, MEMORY_BUDGET_ENV, MEMORY_BUDGET_FRACTION
from volvis.model.scene import Scene, VolumeReference
from volvis.model.settings import ImageSettings

if TYPE_CHECKING:
    from volvis.render.engine import RenderResult


def add_source_arguments(parser: argparse.ArgumentParser, *, required: bool = True) -> None:
    """PATH | --demo | --phantom NAME [--phantom-param KEY=VALUE ...], plus the reader options."""
    group = parser.add_mutually_exclusive_group(required=required)
    group.add_argument("path", nargs="?", metavar="PATH", help="volume file or DICOM folder")
    group.add_argument("--demo", action="store_true", help="use the built-in demo volume")
    group.add_argument(
        "--phantom",
        metavar="NAME",
        help=f"use an analytic phantom ({', '.join(PHANTOMS)})",
    )
    parser.add_argument(
        "--phantom-param",
        metavar="KEY=VALUE",
        type=key_value,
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
        "--shape",
        nargs=3,
        type=positive_int,
        metavar=("X", "Y", "Z"),
        help="voxels along x, y, z",
    )
    group.add_argument(
        "--dtype", metavar="TYPE", help="voxel type, e.g. uint8, int16, <u2, float32"
    )
    group.add_argument(
        "--byte-order",
        choices=("little", "big"),
        help="raw: the order of a voxel's bytes (default: the one --dtype names, as in >u2, "
        "else little)",
    )
    group.add_argument(
        "--offset",
        type=non_negative_int,
        metavar="BYTES",
        help="raw: bytes before the voxels (a header to skip)",
    )
    group.add_argument(
        "--spacing",
        nargs=3,
        type=finite_float,
        metavar=("X", "Y", "Z"),
        help="voxel size along x, y, z",
    )
    group.add_argument("--format", metavar="NAME", help="force a reader (e.g. raw, fld, nrrd)")
    group.add_argument(
        "--series", metavar="UID", help="DICOM: the series to read, by SeriesInstanceUID"
    )
    group.add_argument(
        "--array", metavar="NAME", help=".npz: the array to read, when it holds several"
    )
    group.add_argument(
        "--index",
        type=non_negative_int,
        metavar="N",
        help="NIfTI: the volume of a 4-D series to read, from 0",
    )
    group.add_argument(
        "--allow-gaps",
        action="store_true",
        help="DICOM: read a series with broken or missing slices, warning about each gap",
    )
    group.add_argument(
        "--level",
        type=level_or_auto,
        metavar="N|auto",
        help="OME-Zarr: the pyramid level to read, 0 the finest (default auto: the coarsest "
        "whose voxels are no larger than a pixel of the image, or coarser to fit the memory "
        "budget)",
    )
    group.add_argument(
        "--time", type=non_negative_int, metavar="T", help="OME-Zarr: the time point, from 0"
    )
    group.add_argument(
        "--channel", type=non_negative_int, metavar="C", help="OME-Zarr: the channel, from 0"
    )
    add_memory_budget(group)
    group.add_argument(
        "--allow-outside-folder",
        action="store_true",
        help="let a header (.nhdr, .mhd, .fld) name a data file outside its own folder",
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


#: The reader options of the command line, by their keyword in ``read_volume``, as given.
READER_OPTIONS = (
    "shape",
    "dtype",
    "byte_order",
    "offset",
    "spacing",
    "format",
    "series",
    "array",
    "index",
    "allow_gaps",
    "level",
    "time",
    "channel",
)


def add_memory_budget(parser: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    """The ``--memory-budget SIZE`` option (see :func:`memory_budget`)."""
    parser.add_argument(
        "--memory-budget",
        type=memory_size,
        metavar="SIZE",
        help="memory for volume data, e.g. 4GiB, 512MB, 2e9 or 25%% (of the physical memory); "
        f"default ${MEMORY_BUDGET_ENV}, else {MEMORY_BUDGET_FRACTION * 100:g}%% of the physical "
        "memory; picks the OME-Zarr level",
    )


@contextlib.contextmanager
def read_context(args: argparse.Namespace) -> Iterator[None]:
    """While the body runs, reads take ``--memory-budget`` as the memory budget (when given)
    and, for a command that draws images, the image's shorter side times ``--zoom`` as the
    pixels an automatic OME-Zarr level is chosen for (``omezarr.SCREEN_PIXELS``)."""
    token = MEMORY_BUDGET_BYTES.set(getattr(args, "memory_budget", None))
    screen = SCREEN_PIXELS.set(_screen_pixels(args))
    try:
        yield
    finally:
        SCREEN_PIXELS.reset(screen)
        MEMORY_BUDGET_BYTES.reset(token)


def _screen_pixels(args: argparse.Namespace) -> float | None:
    """The pixels across the volume's diagonal in the image a drawing command makes (its
    ``--size`` or the default image, times ``--zoom``); None for other commands."""
    if not hasattr(args, "size"):
        return None
    default = ImageSettings()
    width, height = args.size or (default.width, default.height)
    return min(width, height) * (getattr(args, "zoom", None) or 1.0)


def reader_options(args: argparse.Namespace) -> dict[str, Any]:
    """The reader options given on the command line (only those given), as a scene keeps them.

    ``--allow-outside-folder`` is not one of them: a scene never lifts that check by itself.
    """
    options: dict[str, Any] = {}
    for name in READER_OPTIONS:
        value = getattr(args, name, None)
        if value is not None and value is not False and value != []:  # given (0 counts)
            options[name] = list(value) if isinstance(value, list | tuple) else value
    return options


def has_source(args: argparse.Namespace) -> bool:
    """Whether PATH, --demo or --phantom was given."""
    return bool(args.path or args.demo or args.phantom)


def load_source(args: argparse.Namespace) -> Source:
    """The volume named by PATH / --demo / --phantom and the reader options."""
    options = reader_options(args)
    allow_outside = getattr(args, "allow_outside_folder", False)
    if args.phantom_param and not args.phantom:
        raise CliError("--phantom-param needs --phantom NAME")
    if (args.demo or args.phantom) and (options or allow_outside):
        given = [f"--{name}" for name in options] + ["--allow-outside-folder"] * allow_outside
        raise CliError(f"reader options ({', '.join(given)}) apply to files only")
    if args.demo:
        return open_source(demo=True)
    if args.phantom:
        params = {
            key: parse_value(text, f"--phantom-param {key}") for key, text in args.phantom_param
        }
        try:
            return open_source(phantom=args.phantom, options=params)
        except (TypeError, ValueError) as error:
            raise CliError(f"--phantom {args.phantom}: {error}") from None
    with progress_bar(f"reading {Path(args.path).name}") as update, read_context(args):
        return open_source(
            args.path, options=options, progress=update, allow_outside_folder=allow_outside
        )


def level_note(source: Source, result: RenderResult | None = None) -> str:
    """ ", OME-Zarr level L of N (dims)" for a volume read from a pyramid of several levels (the
    level ``result`` read in bricks, with the bytes read, where it did), else ""."""
    bricks = None if result is None else result.bricks
    if bricks is not None:
        dims, read = format_dims(bricks.shape_xyz), format_bytes(bricks.bytes_read)
        return f", OME-Zarr level {bricks.level} of {bricks.levels} ({dims}) in bricks, {read} read"
    metadata = source.volume.metadata
    levels, level = metadata.get(LEVELS_KEY), metadata.get(LEVEL_KEY)
    if not isinstance(levels, list) or len(levels) < 2 or not isinstance(level, int):
        return ""
    return f", OME-Zarr level {level} of {len(levels)} ({format_dims(source.volume.shape_xyz)})"


def describe_source(source: Source) -> str:
    """The source's name as :meth:`VolumeReference.describe` gives it, without making the
    reference (a file name that is not UTF-8 can be described, not recorded)."""
    path = source.named.get("path")
    return str(path) if path is not None else source.reference.describe()


def require_recordable_path(args: argparse.Namespace) -> None:
    """Refuse, before reading it, a PATH that a scene cannot record: one whose name is not
    valid UTF-8 (scene files are JSON, which is UTF-8)."""
    path = getattr(args, "path", None)
    if path is None:
        return
    try:
        os.fspath(path).encode("utf-8")
    except UnicodeEncodeError:
        raise CliError(
            f"{path}: the file name is not valid UTF-8, so the scene of the image cannot "
            "record it; rename the file (or a link to it) to a UTF-8 name"
        ) from None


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
    ``--force``); with a source the scene's settings are applied to that volume; without a
    scene the volume's first settings (:func:`volvis.document.first_settings`, as the app
    opens it with) are used. Then ``--preset`` and the other view options apply.
    """
    assignments = view_assignments(args)
    preset = chosen_preset(args)
    scene: Scene | None = load_scene(args.scene) if getattr(args, "scene", None) else None
    if has_source(args):
        source = load_source(args)
    elif scene is not None:
        with read_context(args):
            volume = load_reference(scene.volume, scene_path=str(args.scene), force=args.force)
        source = Source(volume, scene.volume.model_dump(exclude={"sha256"}))
    else:
        raise CliError("give a volume (PATH, --demo or --phantom NAME) or --scene FILE")
    settings = scene.settings if scene is not None else first_settings(source.volume)
    settings = with_preset(settings, preset, source.volume)
    return source, apply_assignments(settings, assignments)
