"""What the libraries behind the readers (tifffile, nibabel, pydicom) warn or log, caught.

They report damage they work around through :mod:`logging` or :mod:`warnings`; printed as they
come, that is noise on the console (tracebacks among it). :func:`caught_notes` collects both
instead, so each reader can turn them into a VolumeReadError or a VolumeReadWarning of its own;
the readers' own VolumeReadWarnings pass through unchanged.
"""

from __future__ import annotations

import logging
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field

from volvis.io.errors import VolumeReadWarning


@dataclass
class Notes:
    """Messages caught in one block: ``logged`` (warning level or above) and ``warned``."""

    logged: list[str] = field(default_factory=list)
    warned: list[str] = field(default_factory=list)

    @property
    def messages(self) -> list[str]:
        """Every distinct message, logged ones first (libraries often log and warn alike)."""
        return list(dict.fromkeys(self.logged + self.warned))


class _Collector(logging.Filter):
    """Takes a logger's records of warning level or above out of the way, keeping the text."""

    def __init__(self, notes: Notes) -> None:
        super().__init__()
        self.notes = notes

    def filter(self, record: logging.LogRecord) -> bool:
        if record.levelno < logging.WARNING:
            return True
        self.notes.logged.append(record.getMessage())
        return False  # no handler sees it: nothing printed, no traceback


@contextmanager
def caught_notes(*logger_names: str) -> Iterator[Notes]:
    """Collect what the block warns, and logs on the loggers named, instead of printing it.

    The :class:`Notes` yielded is complete when the block has ended; VolumeReadWarnings are
    not collected but warned again as they were.
    """
    notes = Notes()
    collector = _Collector(notes)
    loggers = [logging.getLogger(name) for name in logger_names]
    for logger in loggers:
        logger.addFilter(collector)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            yield notes
    finally:
        for logger in loggers:
            logger.removeFilter(collector)
    for caught_warning in caught:
        if issubclass(caught_warning.category, VolumeReadWarning):
            warnings.warn_explicit(
                caught_warning.message,
                caught_warning.category,
                caught_warning.filename,
                caught_warning.lineno,
            )
        else:
            notes.warned.append(str(caught_warning.message))
