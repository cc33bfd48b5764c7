"""The specification's data exploration (§3) for any volume: every technique, measured.

:func:`explore` renders the slicer, MIP, compositing, 2-D TF and shaded 2-D TF images from
automatic defaults (:mod:`volvis.analysis.auto_tf`) and times full-resolution and interactive
frames of each; :func:`write_report` writes them as one HTML page with the PNGs beside it.
"""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from volvis.analysis.auto_tf import auto_tf1d, auto_tf2d
from volvis.analysis.histograms import JointHistogram, joint_histogram
from volvis.analysis.materials import volume_materials
from volvis.io.png import encode_png
from volvis.io.scenes import write_atomically
from volvis.model import RenderMode, RenderSettings, Volume
from volvis.model.scene import Scene, VolumeReference
from volvis.report.page import render_page
from volvis.report.results import TECHNIQUES, Exploration, Result, Timing


def technique_settings(
    base: RenderSettings, volume: Volume, joint: JointHistogram
) -> dict[str, RenderSettings]:
    """The settings of each technique's image: ``base`` with its mode and automatic TFs."""
    tf1d = auto_tf1d(volume, joint=joint)
    tf2d = auto_tf2d(volume, joint=joint)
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


def machine_facts(cluster: Any = None) -> dict[str, str]:
    """What the timings were measured on (full frames on the Dask cluster of the client
    ``cluster``, if given)."""
    import numba

    facts = {} if cluster is None else {"full frames on": _cluster_facts(cluster)}
    return facts | {
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "CPU cores": str(os.cpu_count()),
        "Numba threads": str(numba.get_num_threads()),
        "Python": platform.python_version(),
        "NumPy": np.__version__,
        "Numba": numba.__version__,
    }


def _cluster_facts(client: Any) -> str:
    """The Dask cluster of ``client``: its scheduler, workers and threads."""
    workers = client.scheduler_info(n_workers=-1)["workers"].values()
    threads = sum(int(worker.get("nthreads", 1)) for worker in workers)
    return f"Dask cluster at {client.scheduler.address}: {len(workers)} workers, {threads} threads"


def measure(
    volume: Volume,
    settings: RenderSettings,
    repeats: int,
    tick: Callable[[], None],
    cluster: Any = None,
) -> tuple[np.ndarray, Timing]:
    """Render once to warm up (compiling and baking caches), then time ``repeats`` of each kind
    (on the Dask cluster of the client ``cluster``, if given: ``volvis.render.render``).

    Returns the first full frame's RGBA pixels and the timing; ``tick`` is called per render.
    """
    from volvis.render import render

    pixels = render(volume, settings, cluster=cluster).rgba8()
    tick()
    times: dict[bool, list[float]] = {False: [], True: []}
    for interactive in (False, True):
        for _ in range(repeats):
            start = time.perf_counter()
            render(volume, settings, interactive=interactive, cluster=cluster)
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
    cluster: Any = None,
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
    cluster
        A ``distributed.Client``: full frames are cast on its Dask cluster (the report says
        so); interactive frames stay here.
    """
    if repeats < 1:
        raise ValueError(f"repeats must be at least 1, got {repeats}")
    from volvis.render.build import current_build
    from volvis.report.facts import volume_facts

    joint = joint_histogram(volume)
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
        scene = Scene(volume=reference, settings=settings[technique.key], build=current_build())
        pixels, timing = measure(volume, scene.settings, repeats, tick, cluster)
        results.append(Result(technique, scene, encode_png(pixels, scene), timing))
    return Exploration(
        facts=volume_facts(volume, reference.describe()),
        counts=counts,
        edges=edges,
        materials=tuple(volume_materials(volume, joint)),
        joint=joint,
        results=tuple(results),
        machine=machine_facts(cluster),
    )


def write_report(exploration: Exploration, directory: str | os.PathLike[str]) -> Path:
    """Write ``index.html`` and one PNG per technique (each carrying its scene) to ``directory``.

    Returns the path of the HTML page, which is self-contained (the images are inline too).
    """
    folder = Path(directory)
    folder.mkdir(parents=True, exist_ok=True)
    for result in exploration.results:
        write_atomically(folder / f"{result.technique.key}.png", result.png)
    page = folder / "index.html"
    write_atomically(page, render_page(exploration).encode("utf-8"))
    return page
