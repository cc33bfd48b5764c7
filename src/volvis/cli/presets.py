"""``volvis presets``: list the built-in and saved presets, import Slicer/ParaView files, export,
remove a saved one."""

from __future__ import annotations

import argparse

from volvis.analysis.presets import BUILT_IN
from volvis.cli.arguments import add_command, check_output
from volvis.io.presets import (
    all_presets,
    export_preset,
    find_preset,
    import_presets,
    preset_folder,
    remove_preset,
    saved_presets,
)

PRESETS_EXAMPLES = """\
examples:
  volvis presets list
  volvis presets import slicer-presets.xml       (every preset in it is saved under its name)
  volvis presets import CT-Bone.vp
  volvis presets import paraview-maps.json
  volvis presets export "CT: bone" -o ct-bone.json
  volvis presets remove CT-Bone                  (saved presets only)
  volvis render ct-folder --preset "CT: bone" -o bone.png
  volvis render pig8.fld --preset "Boundaries (2-D)" -o edges.png

Saved presets live in $XDG_CONFIG_HOME/volvis/presets/ (default ~/.config/volvis/presets/),
one JSON file each. CT presets are in Hounsfield units and apply to CT data only. A 2-D preset
(its name ends in "(2-D)") sets the 2-D transfer function and the tf2d mode.
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``presets`` subcommand with its ``list``, ``import``, ``export`` and ``remove``
    actions."""
    parser = add_command(
        subparsers,
        "presets",
        help="list, import (3D Slicer, ParaView) and export transfer-function presets",
        description="The transfer-function presets `--preset NAME` chooses: the built-in ones "
        "and those saved in the user's preset folder.",
        epilog=PRESETS_EXAMPLES,
    )
    actions = parser.add_subparsers(dest="action", metavar="ACTION", title="actions", required=True)
    listing = add_command(
        actions,
        "list",
        help="the built-in and saved presets, one name a line",
        description="Print the name of every built-in and saved preset, one a line.",
        epilog="examples:\n  volvis presets list\n",
    )
    listing.set_defaults(handler=run_list)
    importing = add_command(
        actions,
        "import",
        help="save every preset of a Slicer presets XML, a Slicer .vp or a ParaView JSON file",
        description="Read a 3D Slicer presets XML file (VolumeProperty elements), a Slicer .vp "
        "file or ParaView colour-map JSON and save each preset in it under its own name. "
        "Slicer's gradient opacity has no 1-D equivalent and is dropped (noted in the preset's "
        "description).",
        epilog="examples:\n  volvis presets import presets.xml\n"
        "  volvis presets import maps.json\n",
    )
    importing.add_argument("file", metavar="FILE", help="an .xml, .vp or .json preset file")
    importing.set_defaults(handler=run_import)
    exporting = add_command(
        actions,
        "export",
        help="write a preset as ParaView colour-map JSON",
        description="Write the preset NAME as ParaView's colour-map JSON: a list holding one "
        "object with Name, RGBPoints and Points (volvis's units and shading ride along under "
        "the key `volvis`, which ParaView ignores).",
        epilog='examples:\n  volvis presets export "CT: bone" -o ct-bone.json\n',
    )
    exporting.add_argument("name", metavar="NAME", help="a name `volvis presets list` shows")
    exporting.add_argument(
        "-o", "--output", required=True, metavar="FILE.json", help="the file to write"
    )
    exporting.set_defaults(handler=run_export)
    removing = add_command(
        actions,
        "remove",
        help="delete a saved preset",
        description="Delete the saved preset NAME from the user's preset folder. Built-in "
        "presets cannot be removed (a saved preset of a built-in's name hides it until removed).",
        epilog="examples:\n  volvis presets remove CT-Bone\n",
    )
    removing.add_argument("name", metavar="NAME", help="a saved preset's name")
    removing.set_defaults(handler=run_remove)


def run_list(_args: argparse.Namespace) -> int:
    """Print every preset's name, one a line (unreadable saved files are warned about)."""
    for preset in all_presets():
        print(preset.name)
    return 0


def run_import(args: argparse.Namespace) -> int:
    """Save each preset of the file and say where, and which replaced a saved one."""
    saved = {preset.name for preset in saved_presets()}
    built_in = {preset.name for preset in BUILT_IN}
    presets = import_presets(args.file)
    for preset in presets:
        line = f"saved preset {preset.name!r} ({preset.units.value})"
        if preset.name in saved:
            line = f"replaced saved preset {preset.name!r} ({preset.units.value})"
        elif preset.name in built_in:
            line += ", in place of the built-in of that name"
        print(line)
        saved.add(preset.name)
    print(f"{len(presets)} preset{'s' if len(presets) > 1 else ''} saved in {preset_folder()}")
    return 0


def run_export(args: argparse.Namespace) -> int:
    """Write the preset as ParaView JSON."""
    check_output(args.output, (".json",))
    preset = find_preset(args.name)
    export_preset(preset, args.output)
    print(f"wrote {args.output} ({preset.name!r}, {len(preset.tf1d.points)} points)")
    return 0


def run_remove(args: argparse.Namespace) -> int:
    """Delete a saved preset and say which files went."""
    for path in remove_preset(args.name):
        print(f"removed preset {args.name!r} ({path})")
    return 0
