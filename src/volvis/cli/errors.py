"""User errors and warnings of the command line: one line each on stderr."""

from __future__ import annotations

import sys


class CliError(Exception):
    """A user error: printed as one line ``volvis: error: <message>``, exit status 2."""


def warn(message: str) -> None:
    """Print ``volvis: warning: <message>`` on stderr."""
    print(f"volvis: warning: {message}", file=sys.stderr)
