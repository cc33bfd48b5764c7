"""The specification's data exploration (§3) for any volume: every technique, measured.

:func:`explore` renders the slicer, MIP, compositing, 2-D TF and shaded 2-D TF images from
automatic defaults (:mod:`volvis.report.auto_tf`) and times full-resolution and interactive
frames of each; :func:`write_report` writes them as one HTML page with the PNGs beside it.
"""

from __future__ import annotations

import os
import platform
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from volvis.io.png import encode_png
from volvis.io.scenes import write_atomically
from volvis.model import RenderMode, RenderSettings, Volume
from volvis.model.scene import Scene, VolumeReference
from volvis.report import auto_tf
from volvis.report.auto_tf import JointHistogram, Material


@dataclass(frozen=True)
class Technique:
    """One row of the specification's Table 4.1 and how its image is made.

    Attributes
    ----------
    key
        File-name friendly name (``mip``).
    title
        Name in the report.
    description
        What the image shows, one sentence.
    ratings
        The specification's ratings (visibility of surface, distinguishable items, showing
        bigger picture, responsiveness, view control); None where the table has no row.
    """

    key: str
    title: str
    description: str
    ratings: tuple[str, str, str, str, str] | None


#: The techniques in the order of the specification (its Table 4.1 calls the slicer "Scanner").
TECHNIQUES: tuple[Technique, ...] = (
    Technique(
        "slicer",
        "Slicer",
        "The view-aligned plane through the volume centre, grey by value.",
        ("Low", "Medium", "Low", "High", "Low"),
    ),
    Technique(
        "mip",
        "MIP",
        "Maximum intensity along each ray: the densest parts, seen through everything.",
        ("Low", "High", "Medium", "Medium/high", "Medium/high"),
    ),
    Technique(
        "composite",
        "Compositing",
        "Front-to-back compositing through the automatic 1-D TF (one tent per histogram peak).",
        ("Medium/high", "High", "High", "Low/medium", "High"),
    ),
    Technique(
        "tf2d",
        "2-D transfer function",
        "Levoy's 2-D TF with triangle widgets on the arches of the 2-D histogram, unshaded.",
        ("High", "Medium/high", "High", "Low", "Medium/high"),
    ),
    Technique(
        "tf2d_shaded",
        "2-D transfer function, Phong shaded",
        "The same widgets with Phong shading (light at the eye).",
        None,
    ),
)

#: Column titles of the specification's Table 4.1, in its order.
RATING_COLUMNS = (
    "Visibility of surface",
    "Distinguishable items",
    "Showing bigger picture",
    "Responsiveness",
    "View control",
)


@dataclass(frozen=True)
class Timing:
    """Measured frame times of one technique, seconds."""

    full_s: tuple[float, ...]
    interactive_s: tuple[float, ...]
    interactive_factor: int

    @property
    def median_full_s(self) -> float:
        """Median full-resolution frame time."""
        return statistics.median(self.full_s)

    @property
    def median_interactive_s(self) -> float:
        """Median interactive (every k-th pixel) frame time."""
        return statistics.median(self.interactive_s)


@dataclass(frozen=True)
class Result:
    """One technique's image (a PNG carrying its scene) and its timing."""

    technique: Technique
    scene: Scene
    png: bytes
    timing: Timing


@dataclass(frozen=True)
class Exploration:
    """Everything the report shows."""

    facts: dict
    counts: np.ndarray
    edges: np.ndarray
    materials: tuple[Material, ...]
    joint: JointHistogram
    results: tuple[Result, ...]
    machine: dict[str, str] = field(default_factory=dict)


def technique_settings(
    base: RenderSettings, volume: Volume, joint: JointHistogram
) -> dict[str, RenderSettings]:
    """The settings of each technique's image: ``base`` with its mode and automatic TFs."""
    tf1d = auto_tf.auto_tf1d(volume, joint=joint)
    tf2d = auto_tf.auto_tf2d(volume, joint=joint)
    unshaded = base.shading.model_copy(update={"enabled": False})
    shaded = base.shading.model_copy(update={"enabled": True})
    updates = {
        "slicer": {"mode": RenderMode.SLICER},
        "mip": {"mode": RenderMode.MIP},
        "composite": {"mode": RenderMode.COMPOSITE, "tf1d": tf1d, "shading": unshaded},
        "tf2d": {"mode": RenderMode.TF2D, "tf2d": tf2d, "shading": unshaded},
        "tf2d_shaded": {"mode": RenderMode.TF2D, "tf2d": tf2d, "shading": shaded},
    }
    return {key: base.model_copy(update=update) for key, update in updates.items()}


def machine_facts() -> dict[str, str]:
    """What the timings were measured on."""
    import numba

    return {
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "CPU cores": str(os.cpu_count()),
        "Numba threads": str(numba.get_num_threads()),
        "Python": platform.python_version(),
        "NumPy": np.__version__,
        "Numba": numba.__version__,
    }


def measure(
    volume: Volume, settings: RenderSettings, repeats: int, tick: Callable[[], None]
) -> tuple[np.ndarray, Timing]:
    """Render once to warm up (compiling and baking caches), then time ``repeats`` of each kind.

    Returns the first full frame's RGBA pixels and the timing; ``tick`` is called per render.
    """
    from volvis.render import render

    pixels = render(volume, settings).rgba8()
    tick()
    times: dict[bool, list[float]] = {False: [], True: []}
    for interactive in (False, True):
        for _ in range(repeats):
            start = time.perf_counter()
            render(volume, settings, interactive=interactive)
            times[interactive].append(time.perf_counter() - start)
            tick()
    timing = Timing(tuple(times[False]), tuple(times[True]), settings.sampling.interactive_factor)
    return pixels, timing


def explore(
    volume: Volume,
    reference: VolumeReference,
    base: RenderSettings,
    *,
    repeats: int = 5,
    progress: Callable[[float], None] | None = None,
) -> Exploration:
    """Render and time every technique of :data:`TECHNIQUES` on ``volume``.

    Parameters
    ----------
    volume
        The volume to explore.
    reference
        How scenes refer to it (its ``sha256`` must be the volume's).
    base
        Camera, image size, sampling and other settings shared by every image.
    repeats
        Number of timed frames per technique and kind (full, interactive); at least 1.
    progress
        Called with the fraction of renders done.
    """
    if repeats < 1:
        raise ValueError(f"repeats must be at least 1, got {repeats}")
    from volvis.report.facts import volume_facts

    joint = auto_tf.joint_histogram(volume)
    counts, edges = volume.histogram()
    settings = technique_settings(base, volume, joint)
    total, done = len(TECHNIQUES) * (1 + 2 * repeats), 0

    def tick() -> None:
        nonlocal done
        done += 1
        if progress is not None:
            progress(done / total)

    results = []
    for technique in TECHNIQUES:
        scene = Scene(volume=reference, settings=settings[technique.key])
        pixels, timing = measure(volume, scene.settings, repeats, tick)
        results.append(Result(technique, scene, encode_png(pixels, scene), timing))
    return Exploration(
        facts=volume_facts(volume, reference.describe()),
        counts=counts,
        edges=edges,
        materials=tuple(auto_tf.volume_materials(volume, joint)),
        joint=joint,
        results=tuple(results),
        machine=machine_facts(),
    )


def write_report(exploration: Exploration, directory: str | os.PathLike[str]) -> Path:
    """Write ``index.html`` and one PNG per technique (each carrying its scene) to ``directory``.

    Returns the path of the HTML page, which is self-contained (the images are inline too).
    """
    from volvis.report.page import render_page

    folder = Path(directory)
    folder.mkdir(parents=True, exist_ok=True)
    for result in exploration.results:
        write_atomically(folder / f"{result.technique.key}.png", result.png)
    page = folder / "index.html"
    write_atomically(page, render_page(exploration).encode("utf-8"))
    return page
