"""``volvis scene``, ``defaults`` and ``schema``: scene documents on the command line."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from volvis.cli.arguments import add_command, check_output
from volvis.cli.sources import (
    add_source_arguments,
    has_source,
    load_source,
    require_recordable_path,
)
from volvis.cli.view import (
    add_view_arguments,
    apply_assignments,
    chosen_preset,
    view_assignments,
    with_preset,
)
from volvis.document import first_settings
from volvis.io.png import read_png_scene
from volvis.io.scenes import load_scene, write_atomically
from volvis.model.scene import Scene, scene_json_schema

SCENE_EXAMPLES = """\
examples:
  volvis scene pig.png                 (the scene embedded in a PNG volvis wrote)
  volvis scene old.json -o new.json    (an older scene file, migrated to today's schema)
"""

DEFAULTS_EXAMPLES = """\
examples:
  volvis defaults pig8.fld -o pig.json    (edit it, then: volvis render --scene pig.json ...)
  volvis defaults --demo --mode tf2d --set shading.enabled=true
  volvis defaults tooth.raw --shape 103 94 161 --dtype uint8

The 1-D TF ramps over the volume's value range and the 2-D TF's triangle widget follows its
largest gradient magnitude (the VolVis template), so the gradient volume is computed.
"""

SCHEMA_EXAMPLES = """\
examples:
  volvis schema -o volvis-scene.schema.json
  volvis schema | python -m json.tool
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``scene``, ``defaults`` and ``schema`` subcommands."""
    parser = add_command(
        subparsers,
        "scene",
        help="print the scene embedded in a PNG (or a scene file, migrated)",
        description="Print the scene of a PNG written by volvis, or of a scene JSON file of any "
        "schema version, as current-version JSON.",
        epilog=SCENE_EXAMPLES,
    )
    parser.add_argument("file", metavar="IMG.png|SCENE.json", help="a volvis PNG or scene file")
    parser.add_argument("-o", "--output", metavar="FILE.json", help="write the scene here instead")
    parser.set_defaults(handler=run_scene)

    parser = add_command(
        subparsers,
        "defaults",
        help="print the default scene for a volume (a starting point to edit)",
        description="Print the scene volvis would render a volume with by default. Without a "
        "volume, the built-in demo volume is used.",
        epilog=DEFAULTS_EXAMPLES,
    )
    add_source_arguments(parser, required=False)
    add_view_arguments(parser)
    parser.add_argument("-o", "--output", metavar="FILE.json", help="write the scene here instead")
    parser.set_defaults(handler=run_defaults)

    parser = add_command(
        subparsers,
        "schema",
        help="print the JSON Schema of scene files",
        description="Print the JSON Schema (draft 2020-12) that scene files of the current "
        "schema version follow; editors can use it to check and complete scene files.",
        epilog=SCHEMA_EXAMPLES,
    )
    parser.add_argument("-o", "--output", metavar="FILE.json", help="write the schema here instead")
    parser.set_defaults(handler=run_schema)


def _emit(text: str, output: str | None) -> None:
    """Print ``text`` or write it atomically to ``output``."""
    if output is None:
        print(text, end="" if text.endswith("\n") else "\n")
    else:
        write_atomically(output, text.encode("utf-8"))


def _check_output(args: argparse.Namespace) -> None:
    """Refuse a bad ``-o`` before any work."""
    if args.output is not None:
        check_output(args.output, None)


def run_scene(args: argparse.Namespace) -> int:
    """Print (or save) the scene of a PNG or a scene file."""
    _check_output(args)
    scene = (
        load_scene(args.file)
        if Path(args.file).suffix.lower() == ".json"
        else read_png_scene(args.file)
    )
    _emit(scene.to_json(), args.output)
    return 0


def run_defaults(args: argparse.Namespace) -> int:
    """Print (or save) the default scene of a volume."""
    _check_output(args)
    if not has_source(args):
        args.demo = True
    require_recordable_path(args)
    assignments = view_assignments(args)
    preset = chosen_preset(args)
    source = load_source(args)
    settings = with_preset(first_settings(source.volume), preset, source.volume)
    settings = apply_assignments(settings, assignments)
    _emit(Scene(volume=source.reference, settings=settings).to_json(), args.output)
    return 0


def run_schema(args: argparse.Namespace) -> int:
    """Print (or save) the scene JSON Schema."""
    _check_output(args)
    _emit(json.dumps(scene_json_schema(), indent=2), args.output)
    return 0
