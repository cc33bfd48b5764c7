"""User errors and warnings of the command line: one line each on stderr."""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from collections.abc import Iterator


class CliError(Exception):
    """A user error: printed as one line ``volvis: error: <message>``, exit status 2."""


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread like Ctrl+C so that partial output is removed."""


def printable(text: str) -> str:
    """``text`` with the undecodable bytes of a file name (kept as surrogates) as ``\\xNN``."""
    try:
        return text.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")
    except UnicodeError:
        return text.encode("utf-8", "backslashreplace").decode("utf-8")


def warn(message: str) -> None:
    """Print ``volvis: warning: <message>`` on stderr."""
    print(f"volvis: warning: {printable(message)}", file=sys.stderr)


@contextlib.contextmanager
def sigterm_interrupts() -> Iterator[None]:
    """While the body runs, SIGTERM raises :class:`Terminated` in the main thread (as Ctrl+C
    raises ``KeyboardInterrupt``), so atomic writes remove their temporary files; the previous
    handler is put back after. Outside the main thread nothing changes."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def terminate(_signal_number: int, _frame: object) -> None:
        raise Terminated

    previous = signal.signal(signal.SIGTERM, terminate)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
