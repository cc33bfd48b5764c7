"""The volume a scene refers to: the demo, a phantom, or a file found as given or beside the scene.

Whether a volume whose SHA-256 differs from the one the scene records may be used is left to
the caller (the command line refuses it unless forced, the app warns).
"""

from __future__ import annotations

import os
from pathlib import Path

from volvis.io.common import Progress
from volvis.io.errors import VolumeReadError
from volvis.io.sources import open_source
from volvis.model.scene import VolumeReference
from volvis.model.volume import Volume


def reference_candidates(path: str | os.PathLike[str], base_dir: Path) -> list[Path]:
    """Where a scene's volume ``path`` may be: as given, then (when relative) in ``base_dir``."""
    given = Path(os.fspath(path))
    if given.is_absolute():
        return [given]
    return [given, base_dir / given]


def open_reference(
    reference: VolumeReference, scene_path: str | os.PathLike[str], *, progress: Progress = None
) -> Volume:
    """Build or read the volume ``reference`` names; its digest is not checked here.

    Parameters
    ----------
    reference
        The scene's volume reference.
    scene_path
        The scene file (or PNG) the reference came from: a relative volume path is also looked
        for in its folder, and it is named in errors.
    progress
        Called with the fraction read (0..1) while a file is read.

    Raises
    ------
    VolumeReadError
        Naming the scene file, the volume and the SHA-256 it needs when no candidate file
        exists or a phantom cannot be built; any reader error otherwise.
    """
    if reference.demo or reference.phantom is not None:
        return _build(reference, scene_path)
    assert reference.path is not None
    candidates = reference_candidates(reference.path, Path(os.fspath(scene_path)).parent)
    existing = next((c for c in candidates if c.exists()), None)
    if existing is None:
        folders = [str(Path(os.path.abspath(c)).parent) for c in candidates]
        looked = f" (looked for in {' and in '.join(folders)})" if len(folders) > 1 else ""
        raise VolumeReadError(
            scene_path,
            f"needs the volume {reference.path} (sha256 {reference.sha256}), "
            f"which is missing{looked}",
        )
    return open_source(existing, options=reference.options, progress=progress).volume


def _build(reference: VolumeReference, scene_path: str | os.PathLike[str]) -> Volume:
    """The demo volume or the phantom of ``reference``, with its options."""
    try:
        return open_source(
            demo=reference.demo, phantom=reference.phantom, options=reference.options
        ).volume
    except (TypeError, ValueError) as error:
        raise VolumeReadError(
            scene_path, f"cannot build {reference.describe()} it names: {error}"
        ) from None
