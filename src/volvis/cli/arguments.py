"""What every subcommand's arguments share: the help layout, ``KEY=VALUE`` values, output checks."""

from __future__ import annotations

import argparse
import functools
import json
import math
import os
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from volvis.cli.errors import CliError
from volvis.io.scenes import shorten
from volvis.model.memory import SizeError, parse_size

#: The most digits of an integer in a JSON value of an option (a 64-bit integer has 20).
MAX_INT_DIGITS = 20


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


def positive_int(text: str, most: int | None = None) -> int:
    """An option's whole number of at least 1 (and at most ``most``) (argparse ``type``)."""
    value = whole_number(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    if most is not None and value > most:
        raise argparse.ArgumentTypeError(f"must be at most {most:,}, got {shorten(str(value))}")
    return value


def at_most(most: int) -> Callable[[str], int]:
    """:func:`positive_int` with an upper bound, as an argparse ``type``."""
    return functools.partial(positive_int, most=most)


def non_negative_int(text: str) -> int:
    """An option's whole number of at least 0 (argparse ``type``)."""
    value = whole_number(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be at least 0, got {value}")
    return value


def finite_float(text: str) -> float:
    """An option's number, neither infinite nor NaN (argparse ``type``)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {shorten(text)!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {shorten(text)!r}")
    return value


def level_or_auto(text: str) -> int | None:
    """A pyramid level of at least 0, or ``auto`` for None (argparse ``type``)."""
    return None if text.strip().lower() == "auto" else non_negative_int(text)


def memory_size(text: str) -> int:
    """An option's size in bytes, such as ``4GiB``, ``512MB`` or ``2e9`` (argparse ``type``)."""
    try:
        return parse_size(text)
    except SizeError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def whole_number(text: str) -> int:
    """``text`` as an integer of at most 18 digits, a longer one refused unconverted
    (argparse ``type``)."""
    if len(text.strip().lstrip("+-")) > 18:
        raise argparse.ArgumentTypeError(f"{shorten(text)} has too many digits")
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a whole number, got {shorten(text)!r}"
        ) from None


def key_value(text: str) -> tuple[str, str]:
    """Split ``KEY=VALUE`` (for ``argparse`` ``type=``)."""
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {shorten(text)!r}")
    return key.strip(), value


def parse_value(text: str, option: str) -> Any:
    """A command-line value: JSON when it parses (numbers, true/false, lists), else the string.

    Deep nesting and numbers past a bound (``1e999``, ``10**400``, ``NaN``) are a
    :class:`CliError` that starts with ``option``.
    """
    try:
        return json.loads(
            text, parse_int=_bounded_int, parse_float=_finite_float, parse_constant=_no_constant
        )
    except json.JSONDecodeError:
        return text
    except _OutOfBounds as error:
        raise CliError(f"{option}: {error}") from None
    except RecursionError:
        raise CliError(f"{option}: the value is nested too deeply") from None


class _OutOfBounds(ValueError):
    """A JSON number past a bound of :func:`parse_value`."""


def _bounded_int(digits: str) -> int:
    count = len(digits.lstrip("-"))
    if count > MAX_INT_DIGITS:
        raise _OutOfBounds(
            f"the integer {shorten(digits, 24)} has {count} digits, more than {MAX_INT_DIGITS}"
        )
    return int(digits)


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise _OutOfBounds(f"the number {shorten(text, 24)} is beyond the floating-point range")
    return value


def _no_constant(name: str) -> float:
    raise _OutOfBounds(f"{name} is not a number an option may be")


def check_output(path: str, suffixes: Sequence[str] | None, option: str = "-o") -> str:
    """Refuse, before any work, an output with another suffix (None: any), an output that is a
    folder, or one in a folder that is missing or cannot be written to."""
    target = Path(path)
    if suffixes is not None and target.suffix.lower() not in suffixes:
        raise CliError(f"{option} {path}: the file name must end in {' or '.join(suffixes)}")
    if target.is_dir():
        raise CliError(f"{option} {path}: it is a folder; give a file name")
    folder = Path(os.path.realpath(target)).parent  # a symbolic link's file is replaced
    if not folder.is_dir():
        shown = target.parent if folder == Path(os.path.realpath(target.parent)) else folder
        problem = "is a file, not a folder" if folder.exists() else "does not exist"
        raise CliError(f"{option} {path}: the folder {shown} {problem}")
    _check_writable(folder, path, option)
    return path


def check_output_folder(path: str, option: str = "-o") -> str:
    """Refuse, before any work, an output folder that is a file, or that cannot be made or
    written to (its missing parents are made when it is written)."""
    folder = Path(path)
    existing = next((p for p in (folder, *folder.parents) if p.exists()), None)
    if existing is None:
        raise CliError(f"{option} {path}: none of its folders exists")
    if not existing.is_dir():
        where = "it is" if existing == folder else f"{existing} is"
        raise CliError(f"{option} {path}: {where} a file, not a folder")
    _check_writable(existing, path, option)
    return path


def _check_writable(folder: Path, path: str, option: str) -> None:
    """Refuse a folder in which no file can be made (tried with an unnamed temporary file)."""
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as error:
        raise CliError(
            f"{option} {path}: cannot write in the folder {folder}: {error.strerror or error}"
        ) from None
