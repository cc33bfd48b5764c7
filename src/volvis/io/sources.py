"""A volume a user opens (a file or DICOM folder, the demo, a phantom) and how a scene names it.

The command line (``PATH``, ``--demo``, ``--phantom``), the app (File ▸ Open, the demo) and a
scene's volume reference (:mod:`volvis.io.references`) all open volumes with :func:`open_source`.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from volvis.data import demo_volume, make_phantom
from volvis.io import VolumeReadError, read_volume
from volvis.io.common import Progress
from volvis.model.scene import VolumeReference
from volvis.model.volume import READER_OPTIONS, Volume

#: The keyword of :func:`~volvis.io.read_volume` that is not a reader option.
_OUTSIDE_KEY = "allow_outside_folder"


@dataclass(frozen=True, eq=False)
class Source:
    """A volume opened from what a user named, and the name a scene keeps for it.

    Attributes
    ----------
    volume
        The volume.
    named
        The fields of its :class:`~volvis.model.scene.VolumeReference` but the digest: ``path``
        (as given), ``demo`` or ``phantom``, and ``options``.
    """

    volume: Volume
    named: Mapping[str, Any]

    @property
    def reference(self) -> VolumeReference:
        """How a scene refers to the volume (its SHA-256 is computed on first use)."""
        return VolumeReference(sha256=self.volume.sha256, **self.named)


def open_source(
    path: str | os.PathLike[str] | None = None,
    *,
    demo: bool = False,
    phantom: str | None = None,
    options: Mapping[str, Any] | None = None,
    progress: Progress = None,
    allow_outside_folder: bool = False,
) -> Source:
    """Read the file or DICOM folder ``path``, or build the demo or the phantom ``phantom``.

    Parameters
    ----------
    path, demo, phantom
        What to open: exactly one of them.
    options
        The reader's options for a path (``shape``, ``dtype``, …), the builder's parameters for
        the demo or a phantom.
    progress
        Called with the fraction read (0..1) while a file is read.
    allow_outside_folder
        Let the file's header name a data file outside its folder (see
        :func:`~volvis.io.read_volume`). It is never one of ``options``, which a scene records:
        a scene cannot lift that check by itself.

    Raises
    ------
    VolumeReadError
        The file or folder cannot be read, or ``options`` holds ``allow_outside_folder``.
    TypeError, ValueError
        The phantom's name or a parameter is wrong (the message names it).
    """
    options = dict(options or {})
    if demo:
        return Source(demo_volume(**options), {"demo": True, "options": options})
    if phantom is not None:
        return Source(make_phantom(phantom, **options), {"phantom": phantom, "options": options})
    path = os.fspath(path)
    if _OUTSIDE_KEY in options:
        raise VolumeReadError(
            path,
            f"'{_OUTSIDE_KEY}' is not a reader option a scene may hold; it is given only "
            "by the person opening the file",
        )
    volume = read_volume(
        path, progress=progress, allow_outside_folder=allow_outside_folder, **options
    )
    # the options given and those the reader chose (read_volume records both)
    return Source(volume, {"path": path, "options": dict(volume.metadata.get(READER_OPTIONS, {}))})
