"""``volvis gui``: open the desktop app (imported lazily; no Qt import without a display)."""

from __future__ import annotations

import argparse
import os
import sys

from volvis.cli.arguments import add_command
from volvis.cli.errors import CliError
from volvis.cli.sources import add_memory_budget, read_context

GUI_EXAMPLES = """\
examples:
  volvis                          (the app with the built-in demo volume)
  volvis pig8.fld                 (the same as: volvis gui pig8.fld)
  volvis gui --scene pig.json     (a saved scene, with its volume)
"""

#: Modules whose absence means the GUI is not installed (rather than broken).
_GUI_MODULES = ("PySide6", "shiboken6", "volvis.gui")


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``gui`` subcommand."""
    parser = add_command(
        subparsers,
        "gui",
        help="open the desktop app (the default when no command is given)",
        description="Open the interactive desktop app, optionally with a volume or a scene.",
        epilog=GUI_EXAMPLES,
    )
    parser.add_argument(
        "path", nargs="?", metavar="PATH", help="volume file or DICOM folder to open"
    )
    parser.add_argument("--scene", metavar="FILE", help="scene JSON to open")
    add_memory_budget(parser)
    parser.set_defaults(handler=run_gui)


def display_available() -> bool:
    """Whether Qt can show a window: a display server, or an explicitly chosen Qt platform."""
    if sys.platform in ("win32", "darwin"):
        return True
    return any(os.environ.get(name) for name in ("DISPLAY", "WAYLAND_DISPLAY", "QT_QPA_PLATFORM"))


def run_gui(args: argparse.Namespace) -> int:
    """Start the desktop app and return its exit status."""
    if not display_available():
        raise CliError(
            "no display available (DISPLAY and WAYLAND_DISPLAY are unset); render the demo "
            "to a PNG with `volvis render --demo -o demo.png` (`volvis render --help`)"
        )
    try:
        from volvis.gui.app import main as gui_main
    except ImportError as error:
        if error.name is None or not error.name.startswith(_GUI_MODULES):
            raise
        raise CliError("the desktop app needs PySide6 (pip install 'volvis[gui]')") from None
    with read_context(args):  # the app's loading threads start in this context
        return int(gui_main(args.path, args.scene) or 0)
