"""Jobs that open a volume, the demo or a scene: read, digest, gradients, histograms, defaults.

They run on a :class:`~volvis.gui.tasks.Task` thread and return a :class:`Loaded`; nothing here
touches the document or a widget, so a failed or cancelled load leaves the session as it was.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from volvis.document import first_settings
from volvis.gui.stats import VolumeStats, compute_stats
from volvis.gui.tasks import Task
from volvis.io.png import read_png_scene
from volvis.io.references import open_reference
from volvis.io.scenes import load_scene
from volvis.io.sources import Source, open_source
from volvis.model import gradient
from volvis.model.scene import Scene, VolumeReference
from volvis.model.settings import RenderSettings
from volvis.model.volume import Volume
from volvis.render.warmup import loading_cached, start_loading_compile

#: Suffixes that open as scenes rather than volumes (a PNG written by volvis carries its scene).
SCENE_SUFFIXES = (".json", ".png")


@dataclass(frozen=True, eq=False)
class Loaded:
    """A volume ready to show.

    Attributes
    ----------
    volume, reference
        The volume and where it came from.
    settings
        The settings to show it with: the scene's, or the defaults for the volume.
    stats
        Its histograms.
    scene_path
        The scene file it was opened from, if any.
    warning
        Something the user should know although the load succeeded (e.g. a changed volume).
    """

    volume: Volume
    reference: VolumeReference
    settings: RenderSettings
    stats: VolumeStats
    scene_path: str | None = None
    warning: str | None = None


def is_scene_path(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` names a scene (JSON, or a PNG carrying one) rather than a volume."""
    return Path(path).suffix.lower() in SCENE_SUFFIXES


@contextlib.contextmanager
def _analysis_passes(volume: Volume) -> Iterator[None]:
    """Within the block, the gradient passes run compiled where they are cached for the
    volume's voxel type, else in NumPy (the same values) while another process compiles them
    for the next volume of that type: a first volume does not wait for a compile."""
    if loading_cached(volume.data.dtype):
        yield
        return
    start_loading_compile(volume.data.dtype)
    with gradient.uncompiled():
        yield


def _prepare(volume: Volume, task: Task) -> VolumeStats:
    """The digest and the statistics of ``volume`` (within :func:`_analysis_passes`)."""
    task.progress(None, "Computing the digest")
    _ = volume.sha256
    stats = compute_stats(volume, lambda fraction: task.progress(fraction, "Computing gradients"))
    task.progress(1.0, "Ready")
    return stats


def _with_defaults(source: Source, task: Task) -> Loaded:
    """``source`` ready to show with the defaults for its volume."""
    volume = source.volume
    with _analysis_passes(volume):
        stats = _prepare(volume, task)
        task.progress(None, "Choosing the transfer function and view")
        settings = first_settings(volume)
    return Loaded(volume, source.reference, settings, stats)


def load_volume(
    path: str | os.PathLike[str], task: Task, *, allow_outside_folder: bool = False
) -> Loaded:
    """Read the volume file or DICOM folder ``path`` and its defaults (``allow_outside_folder``:
    its header may name a data file outside its folder)."""
    text = f"Reading {Path(path).name}"
    task.progress(None, text)
    source = open_source(
        path,
        progress=lambda fraction: task.progress(fraction, text),
        allow_outside_folder=allow_outside_folder,
    )
    task.check()
    return _with_defaults(source, task)


def load_demo(task: Task) -> Loaded:
    """Build the built-in demo volume and its defaults."""
    task.progress(None, "Building the demo volume")
    return _with_defaults(open_source(demo=True), task)


def read_scene(path: str | os.PathLike[str]) -> Scene:
    """The scene in a scene JSON file or a PNG that volvis wrote (errors name the file)."""
    if Path(path).suffix.lower() == ".png":
        return read_png_scene(path)
    return load_scene(path)


def load_scene_file(path: str | os.PathLike[str], task: Task) -> Loaded:
    """Read the scene file ``path`` and the volume it refers to."""
    task.progress(None, f"Reading {Path(path).name}")
    scene = read_scene(path)
    text = f"Reading {scene.volume.describe()}"
    task.progress(None, text)
    volume = open_reference(scene.volume, path, progress=lambda f: task.progress(f, text))
    task.check()
    with _analysis_passes(volume):
        stats = _prepare(volume, task)
    warning = None
    reference = scene.volume
    if volume.sha256 != reference.sha256:
        reference = reference.model_copy(update={"sha256": volume.sha256})
        warning = (
            f"{scene.volume.describe()} is not the volume the scene {path} was saved with "
            "(its SHA-256 differs); the images may differ from the saved ones."
        )
    return Loaded(volume, reference, scene.settings, stats, os.fspath(path), warning)
