"""The ``volvis`` command: parse, dispatch, and turn every user error into one line and exit 2."""

from __future__ import annotations

import argparse
import contextlib
import difflib
import logging
import os
import sys
import warnings
from collections.abc import Iterator, Sequence
from pathlib import Path

from pydantic import ValidationError

from volvis import __version__
from volvis.cli import animate, convert, explore, gui, info, presets, render, scenes, warmup
from volvis.cli.arguments import HelpFormatter
from volvis.cli.errors import CliError, Terminated, printable, warn
from volvis.io.errors import VolumeReadError
from volvis.io.png import PngError
from volvis.io.presets import PresetError
from volvis.io.scenes import SceneFileError, describe_validation_error
from volvis.model.scene import SceneFormatError
from volvis.model.settings import ClusterError, FrameTooCostly

#: Subcommand modules, in the order ``--help`` lists them.
COMMANDS = (gui, info, convert, render, scenes, animate, explore, presets, warmup)

EPILOG = """\
examples:
  volvis                                   open the desktop app with the demo volume
  volvis pig8.fld                          open a file in the desktop app
  volvis info pig8.fld --json              what the file holds
  volvis render --demo -o demo.png         an image without a display
  volvis defaults pig8.fld -o pig.json     a scene to edit; then:
  volvis render --scene pig.json -o pig.png
  volvis rerender pig.png -o again.png     the same pixels again, from the PNG alone
  volvis animate --demo --frames 36 -o spin.gif
  volvis explore pig8.fld -o pig-report    an HTML report of every technique, with timings
  volvis presets list                      the transfer-function presets --preset NAME takes

`volvis COMMAND --help` describes each command.
"""

#: Errors a user can act on: printed as ``volvis: error: <message>``.
USER_ERRORS = (
    CliError,
    VolumeReadError,
    SceneFileError,
    SceneFormatError,
    PngError,
    PresetError,
    FrameTooCostly,
    ClusterError,
    OSError,
)

#: Warnings of the libraries volvis uses that a user cannot act on: not shown.
SILENCED_WARNINGS = (
    DeprecationWarning,
    PendingDeprecationWarning,
    FutureWarning,
    ImportWarning,
    ResourceWarning,
)


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one-line :class:`CliError` s."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise CliError(f"{message} (see `{self.prog} --help`)")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand."""
    parser = _Parser(
        prog="volvis",
        description="Interactive, reproducible volume visualization by ray casting: slicer, MIP, "
        "compositing, Levoy 2-D transfer functions and Phong shading.",
        epilog=EPILOG,
        formatter_class=HelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"volvis {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", title="commands")
    for module in COMMANDS:
        module.register(subparsers)
    return parser


def _command_names(parser: argparse.ArgumentParser) -> list[str]:
    for action in parser._subparsers._group_actions:  # type: ignore[union-attr]
        if isinstance(action, argparse._SubParsersAction):
            return list(action.choices)
    return []


def _with_command(argv: list[str], commands: list[str]) -> list[str]:
    """``argv`` with ``gui`` put in front when it names no command (``volvis``, ``volvis PATH``)."""
    if not argv:
        return ["gui"]
    first = argv[0]
    if first in commands or first in ("-h", "--help", "--version"):
        return argv
    if not first.startswith("-") and not Path(first).exists():
        close = difflib.get_close_matches(first, commands, n=1)
        if close:
            raise CliError(f"unknown command {first!r} (did you mean {close[0]!r}?)")
    return ["gui", *argv]


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``volvis`` with ``argv`` (default ``sys.argv[1:]``) and return the exit status."""
    _escape_unencodable_output()
    parser = build_parser()
    try:
        args = parser.parse_args(
            _with_command(list(sys.argv[1:] if argv is None else argv), _command_names(parser))
        )
        with _one_line_warnings():
            return int(args.handler(args))
    except BrokenPipeError:  # the reader of our output (`volvis info x | head`) stopped reading
        _discard_stdout()
        return 141  # 128 + SIGPIPE, as a shell tool killed by the closed pipe would end
    except USER_ERRORS as error:
        return _fail(_message(error))
    except ValidationError as error:
        return _fail(f"invalid value: {describe_validation_error(error)}")
    except (MemoryError, RecursionError, OverflowError, UnicodeError) as error:
        return _fail(_limit_message(error))
    except SystemExit as exit_:  # --help and --version
        return exit_.code if isinstance(exit_.code, int) else 0
    except KeyboardInterrupt as interrupt:
        terminated = isinstance(interrupt, Terminated)
        print(
            f"volvis: {'terminated' if terminated else 'interrupted'}; nothing was written",
            file=sys.stderr,
        )
        return 143 if terminated else 130  # 128 + SIGTERM or SIGINT, as a shell reports them


def _limit_message(error: BaseException) -> str:
    """The one line for input past a limit of this machine or of Python itself."""
    if isinstance(error, MemoryError):
        return "not enough memory for this (a smaller volume or --size needs less)"
    if isinstance(error, RecursionError):
        return "the input is nested too deeply"
    if isinstance(error, OverflowError):
        return f"a number is too large: {error}"
    return f"text that is not valid UTF-8 (a file name?): {error}"


def _message(error: BaseException) -> str:
    """The one-line message of a user error (an OSError names its file)."""
    if isinstance(error, OSError) and error.filename is not None and error.strerror:
        return f"{error.filename}: {error.strerror}"
    return str(error)


def _discard_stdout() -> None:
    """Point the process's stdout at the null device, so that flushing it at exit does not raise
    the broken pipe again (a stand-in stdout without a file descriptor is left alone)."""
    try:
        descriptor = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):
        return
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, descriptor)
    os.close(null)


@contextlib.contextmanager
def _one_line_warnings() -> Iterator[None]:
    """While the command runs, every warning is one ``volvis: warning:`` line (those of
    :data:`SILENCED_WARNINGS` none), and so is what a library logs at warning level or above."""
    handler = _OneLineLogHandler()
    root = logging.getLogger()
    with warnings.catch_warnings():
        warnings.simplefilter("default")
        for category in SILENCED_WARNINGS:
            warnings.simplefilter("ignore", category)
        warnings.showwarning = _show_warning
        root.addHandler(handler)
        try:
            yield
        finally:
            root.removeHandler(handler)


def _show_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: object = None,
    line: str | None = None,
) -> None:
    """``warnings.showwarning``: the message's first line, after the library that warned."""
    origin = _library(filename)
    warn(f"{origin}: {_first_line(message)}" if origin else _first_line(message))


class _OneLineLogHandler(logging.Handler):
    """Prints a record of warning level or above as ``volvis: warning: LOGGER: message``."""

    def __init__(self) -> None:
        super().__init__(logging.WARNING)

    def emit(self, record: logging.LogRecord) -> None:
        warn(f"{record.name}: {_first_line(record.getMessage())}")


def _library(filename: str) -> str | None:
    """The installed package a source file belongs to (None for volvis and the standard
    library)."""
    parts = Path(filename).parts
    for index, part in enumerate(parts[:-1]):
        if part in ("site-packages", "dist-packages"):
            name = parts[index + 1].removesuffix(".py")
            return None if name == "volvis" else name
    return None


def _first_line(message: object) -> str:
    lines = str(message).strip().splitlines()
    return lines[0] if lines else ""


def _fail(message: str) -> int:
    print(f"volvis: error: {printable(message)}", file=sys.stderr)
    return 2


def _escape_unencodable_output() -> None:
    """Let stdout and stderr write what their encoding cannot (a file name's undecodable bytes)
    escaped, instead of failing on it."""
    for stream in (sys.stdout, sys.stderr):
        if getattr(stream, "errors", None) == "strict" and hasattr(stream, "reconfigure"):
            stream.reconfigure(errors="backslashreplace")


def run() -> None:
    """Console-script entry point: ``sys.exit(main())``."""
    sys.exit(main())
