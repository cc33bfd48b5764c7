"""Benchmark: volvis against VTK's CPU ray caster, ``vtkFixedPointVolumeRayCastMapper``.

Both renderers draw the same volume with the same camera, transfer function, sample distance and
image size, interleaved in one run (volvis frame, VTK frame, volvis, VTK, ...), the camera turning
a few degrees between frames so that no image cache helps. Per mode it prints the median seconds
of each, their ratio, volvis's samples per second and the PSNR between the two pictures, plus the
gradient-volume time, the interactive frame time and the first render in a fresh process; the same
figures go to ``benchmarks/results/render_vs_vtk.json`` and PNGs of the first timed frame of each
renderer to ``benchmarks/results/``.

VTK's side (the offscreen pipeline and how it is matched to volvis) is ``vtk_pipeline.py``, imported
only for a run. After a full run the results section of ``benchmarks/README.md`` (between the
``results:begin`` and ``results:end`` marker comments) is rewritten from the JSON;
``--update-readme`` does only that, from the JSON already there, without VTK.

Two kinds of transfer function are measured: a *surface* one (transparent, then opaque within a
short range of values: rays stop early, most of the volume is skipped) and the *semi-transparent*
one a user meets first, the automatic TF of ``volvis.analysis.auto_tf`` placed on each volume's
histogram (a band per material, opacities 0.04–0.5: most rays run through the whole volume). The
volumes are pig8 and the demo (uint8), the stent CT and the DICOM torso (int16), the teapot
(uint16) and a 512³ uint16 volume (the demo at 256³ scaled to 16 bits and doubled along every
axis). "Msamples/s/core" divides volvis's samples per second by its Numba threads.

Run ``python benchmarks/render_vs_vtk.py [--frames N] [--size PX] [--datasets pig8 demo ...]
[--quick | --update-readme]`` (``pip install -e '.[bench]'`` first).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import statistics
import subprocess
import sys
import textwrap
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import imageio.v3 as iio
import numba
import numpy as np

from volvis.analysis.auto_tf import auto_tf1d
from volvis.analysis.histograms import joint_histogram
from volvis.analysis.materials import (
    border_value,
    material_histogram,
    split_background,
    volume_materials,
)
from volvis.data import demo_volume
from volvis.interaction.views import first_view
from volvis.io import read_volume
from volvis.model import (
    Camera,
    ControlPoint,
    ImageSettings,
    RenderMode,
    RenderSettings,
    Sampling,
    Shading,
    TransferFunction1D,
    TransferFunction2D,
    TriangleWidget,
    Volume,
)
from volvis.model.camera import quaternion_from_axis_angle
from volvis.render import render

if TYPE_CHECKING:
    from vtk_pipeline import VtkRayCaster

REPO_ROOT = Path(__file__).resolve().parents[1]
PIG8_PATH = REPO_ROOT.parent / "shared" / "data" / "pig8.fld"
RESULTS_DIR = REPO_ROOT / "benchmarks" / "results"
#: The full run's results, from which the README's results section is written.
RESULTS_JSON = RESULTS_DIR / "render_vs_vtk.json"
README = REPO_ROOT / "benchmarks" / "README.md"
#: The README's results section lies between these two lines.
RESULTS_BEGIN = "<!-- results:begin: written by render_vs_vtk.py from the JSON -->"
RESULTS_END = "<!-- results:end -->"
#: Degrees the camera turns about ``ROTATION_AXIS`` between two frames.
ROTATION_STEP_DEG = 7.0
ROTATION_AXIS = (0.2, 1.0, 0.1)
#: Pixels that miss by more than this (per channel) count as differing.
DIFF_THRESHOLD = 8.0 / 255.0


# ---------------------------------------------------------------------------------------------
# Data sets, transfer functions and the benchmarked modes
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Dataset:
    """A volume with the transfer function and first view the benchmark uses for it."""

    name: str
    volume: Volume
    tf1d: TransferFunction1D
    tf2d: TransferFunction2D
    camera: Camera
    semi_tf1d: TransferFunction1D
    """The semi-transparent TF (the volume's automatic TF, see the module notes)."""


def surface_tf(low: float, high: float, value_max: float) -> TransferFunction1D:
    """Transparent below ``low``, opaque near-white by ``high`` (near-white: see module notes)."""
    return TransferFunction1D(
        points=(
            ControlPoint(value=low, r=1.0, g=0.85, b=0.75, a=0.0),
            ControlPoint(value=high, r=1.0, g=0.95, b=0.9, a=1.0),
            ControlPoint(value=max(value_max, high), r=1.0, g=1.0, b=1.0, a=1.0),
        )
    )


def surface_widget(volume: Volume, intensity: float) -> TransferFunction2D:
    """One wide triangle widget on the boundary around ``intensity``.

    Radius 0.8 × the largest value and g_min 5 % of the largest gradient magnitude: a narrower
    widget keeps so thin a layer of the boundary that one-voxel steps alias it into rings, and
    the cut-off drops the noise of homogeneous material.
    """
    value_max, gradient_max = volume.value_range[1], volume.max_gradient
    widget = TriangleWidget.template(
        value_max,
        gradient_max,
        intensity=intensity,
        radius=0.8 * value_max,
        g_min=0.05 * gradient_max,
        opacity=0.9,
        color=(1.0, 0.9, 0.8),
    )
    return TransferFunction2D(widgets=(widget,))


def pig8_dataset() -> Dataset:
    """The VolVis piggy bank: its plastic shell (values ~130) over a base plate (~45).

    The base plate lies at large y, so the view is turned upside down (up = world -y) and tilted.
    """
    volume = read_volume(PIG8_PATH)
    upright = Camera(rotation=quaternion_from_axis_angle((1.0, 0.0, 0.0), 180.0))
    return Dataset(
        name="pig8",
        volume=volume,
        tf1d=surface_tf(50.0, 120.0, volume.value_range[1]),
        tf2d=surface_widget(volume, intensity=110.0),
        camera=upright.rotated((1.0, 0.0, 0.0), -20.0).rotated((0.0, 1.0, 0.0), 30.0),
        semi_tf1d=auto_tf1d(volume),
    )


def demo_dataset() -> Dataset:
    """The built-in demo piggy bank: its ceramic shell (values ~120); +y is up."""
    volume = demo_volume()
    return Dataset(
        name="demo",
        volume=volume,
        tf1d=surface_tf(70.0, 120.0, volume.value_range[1]),
        tf2d=surface_widget(volume, intensity=115.0),
        camera=Camera().rotated((1.0, 0.0, 0.0), -20.0).rotated((0.0, 1.0, 0.0), 30.0),
        semi_tf1d=auto_tf1d(volume),
    )


def scan_dataset(name: str, volume: Volume) -> Dataset:
    """A scan seen as the app first shows it (``first_view``), its surface TF on the boundary of
    its main material (the most voxels: the teapot's body, a CT's soft tissue) and its automatic
    TF as the semi-transparent one."""
    joint = joint_histogram(volume)
    _background, materials = split_background(
        volume_materials(volume, joint), material_histogram(joint), border_value(volume)
    )
    low, high = volume.value_range
    main = max(materials, key=lambda material: material.voxels) if materials else None
    start = main.low if main is not None else low + 0.5 * (high - low)
    end = main.value if main is not None else high
    return Dataset(
        name=name,
        volume=volume,
        tf1d=surface_tf(start, max(end, start + 1e-3 * (high - low)), high),
        tf2d=surface_widget(volume, intensity=start),
        camera=Camera(rotation=first_view(volume, joint)),
        semi_tf1d=auto_tf1d(volume, joint),
    )


def large_volume() -> Volume:
    """512³ uint16: the demo at 256³, its values times 256, each voxel doubled along every axis."""
    small = demo_volume(256).data.astype(np.uint16) * np.uint16(256)
    data = small.repeat(2, axis=0).repeat(2, axis=1).repeat(2, axis=2)
    return Volume(data, name="demo 512³ uint16")


DATA = REPO_ROOT.parent / "shared" / "data"
DATASETS: dict[str, Callable[[], Dataset]] = {
    "pig8": pig8_dataset,
    "demo": demo_dataset,
    "stent": lambda: scan_dataset("stent", read_volume(DATA / "stent_imageio" / "stent.npz")),
    "dicom": lambda: scan_dataset("dicom", read_volume(DATA / "pancreas_ct_dicom")),
    "teapot": lambda: scan_dataset(
        "teapot", read_volume(DATA / "teapot_scivis" / "BostonTeapot.nhdr")
    ),
    "large": lambda: scan_dataset("large", large_volume()),
}


@dataclass(frozen=True)
class Mode:
    """One benchmarked technique: the volvis mode, shading, and whether VTK can draw it too."""

    name: str
    mode: RenderMode
    shaded: bool
    with_vtk: bool
    semi: bool = False
    """Whether it draws the semi-transparent TF (else the surface one)."""


#: How a semi-transparent mode's name begins (the table shows it beside its surface twin).
SEMI = "semi "

MODES = (
    Mode("mip", RenderMode.MIP, shaded=False, with_vtk=True),
    Mode("composite", RenderMode.COMPOSITE, shaded=False, with_vtk=True),
    Mode("composite+shading", RenderMode.COMPOSITE, shaded=True, with_vtk=True),
    Mode(f"{SEMI}composite", RenderMode.COMPOSITE, shaded=False, with_vtk=True, semi=True),
    Mode(f"{SEMI}composite+shading", RenderMode.COMPOSITE, shaded=True, with_vtk=True, semi=True),
    Mode("tf2d+shading", RenderMode.TF2D, shaded=True, with_vtk=False),
)


def settings_for(dataset: Dataset, mode: Mode, size_px: int) -> RenderSettings:
    """Settings of the benchmark's first frame: step 1 voxel, orthographic, ``size_px`` square."""
    return RenderSettings(
        mode=mode.mode,
        camera=dataset.camera,
        image=ImageSettings(width=size_px, height=size_px),
        sampling=Sampling(step_voxels=1.0),
        tf1d=dataset.semi_tf1d if mode.semi else dataset.tf1d,
        tf2d=dataset.tf2d,
        shading=Shading(enabled=mode.shaded),
    )


def turned(settings: RenderSettings, frame: int) -> RenderSettings:
    """``settings`` with the camera turned ``frame`` steps about the benchmark's axis."""
    camera = settings.camera.rotated(ROTATION_AXIS, frame * ROTATION_STEP_DEG)
    return settings.model_copy(update={"camera": camera})


# ---------------------------------------------------------------------------------------------
# Measurements
# ---------------------------------------------------------------------------------------------


def psnr_db(a: np.ndarray, b: np.ndarray) -> float:
    """Peak signal-to-noise ratio of two images in [0, 1], in dB (inf when equal)."""
    mse = float(np.mean((a.astype(np.float64) - b.astype(np.float64)) ** 2))
    return float("inf") if mse == 0.0 else 10.0 * np.log10(1.0 / mse)


def differing_fraction(a: np.ndarray, b: np.ndarray) -> float:
    """Fraction of pixels where some channel differs by more than ``DIFF_THRESHOLD``."""
    return float(np.mean(np.abs(a - b).max(axis=-1) > DIFF_THRESHOLD))


def volvis_frame(
    volume: Volume, settings: RenderSettings, **options
) -> tuple[float, int, np.ndarray]:
    """Render one volvis frame; return its wall seconds, sample count and image."""
    start = time.perf_counter()
    result = render(volume, settings, **options)
    seconds = time.perf_counter() - start
    return seconds, int(result.samples), result.image


def save_png(path: Path, image: np.ndarray) -> None:
    """Write an RGB float image in [0, 1] as an 8-bit PNG."""
    iio.imwrite(path, np.round(np.clip(image, 0.0, 1.0) * 255.0).astype(np.uint8))


def run_mode(dataset: Dataset, vtk: VtkRayCaster, mode: Mode, size_px: int, frames: int) -> dict:
    """Interleaved timed frames of one mode (after one untimed warm-up frame of each renderer)."""
    base = settings_for(dataset, mode, size_px)
    if mode.with_vtk:
        vtk.configure(base)
    record: dict = {
        "dataset": dataset.name,
        "mode": mode.name,
        "volvis_threads": numba.get_num_threads(),
        "volvis_s": [],
        "samples": [],
    }
    if mode.with_vtk:
        record |= {"vtk_s": [], "psnr_db": [], "psnr_ray_cast_db": [], "differing": []}
    for frame in range(-1, frames):
        settings = turned(base, frame)
        seconds, samples, image = volvis_frame(dataset.volume, settings)
        vtk_frame = vtk.render(settings) if mode.with_vtk else None
        if frame < 0:
            continue
        record["volvis_s"].append(seconds)
        record["samples"].append(samples)
        if frame == 0:
            save_png(RESULTS_DIR / f"{dataset.name}_{mode.name}_volvis.png", image)
        if vtk_frame is not None:
            add_comparison(record, image, *vtk_frame)
            if frame == 0:
                save_png(RESULTS_DIR / f"{dataset.name}_{mode.name}_vtk.png", vtk_frame[1])
    return summarise(record)


def add_comparison(
    record: dict, image: np.ndarray, vtk_s: float, window: np.ndarray, ray_cast: np.ndarray
) -> None:
    """Append one VTK frame's time and its agreement with volvis's ``image`` to ``record``."""
    record["vtk_s"].append(vtk_s)
    record["psnr_db"].append(psnr_db(image, window))
    record["psnr_ray_cast_db"].append(psnr_db(image, ray_cast))
    record["differing"].append(differing_fraction(image, window))


def summarise(record: dict) -> dict:
    """Add medians, the VTK / volvis ratio and volvis's samples per second to a mode's record."""
    volvis_s = statistics.median(record["volvis_s"])
    rates = [n / s for n, s in zip(record["samples"], record["volvis_s"], strict=True)]
    record |= {"volvis_median_s": volvis_s, "volvis_min_s": min(record["volvis_s"])}
    record["volvis_samples_per_s"] = statistics.median(rates)
    if "vtk_s" in record:
        vtk_s = statistics.median(record["vtk_s"])
        record |= {
            "vtk_median_s": vtk_s,
            "vtk_min_s": min(record["vtk_s"]),
            "ratio_vtk_over_volvis": vtk_s / volvis_s,
            "psnr_median_db": statistics.median(record["psnr_db"]),
            "psnr_ray_cast_median_db": statistics.median(record["psnr_ray_cast_db"]),
            "differing_median": statistics.median(record["differing"]),
        }
    return record


def gradient_timing(path: Path) -> dict:
    """Seconds for pig8's gradient volume on fresh Volume objects.

    The first call loads the kernel; ``warm_s`` is the second call (on a new Volume, so nothing
    is cached); ``later_s`` are two more such calls, for the spread.
    """
    volume = read_volume(path)
    seconds = []
    for _ in range(4):
        fresh = Volume(volume.data, spacing=volume.spacing, origin=volume.origin, name=volume.name)
        start = time.perf_counter()
        fresh.gradient()
        seconds.append(time.perf_counter() - start)
        del fresh
    return {"first_s": seconds[0], "warm_s": seconds[1], "later_s": seconds[2:]}


def interactive_timing(dataset: Dataset, size_px: int, frames: int) -> dict:
    """Median full and interactive (k = 3) frame seconds of shaded compositing.

    ``drag_s`` is the median of interactive frames rendered one after another while the camera
    turns, as while the user drags, over the same views as the full frames; ``interactive_s``
    interleaves them instead (full frame, then the interactive frame of the same view), the cost
    of the first interactive frame of a drag, which starts with the caches of a full frame.
    """
    base = settings_for(dataset, MODES[2], size_px)
    base = base.model_copy(update={"sampling": Sampling(step_voxels=1.0, interactive_factor=3)})
    full, fast, drag = [], [], []
    for frame in range(-1, frames):
        settings = turned(base, frame)
        full_s, _, _ = volvis_frame(dataset.volume, settings)
        fast_s, _, _ = volvis_frame(dataset.volume, settings, interactive=True)
        if frame >= 0:
            full.append(full_s)
            fast.append(fast_s)
    for frame in range(-1, frames):
        drag_s, _, _ = volvis_frame(dataset.volume, turned(base, frame), interactive=True)
        if frame >= 0:
            drag.append(drag_s)
    full_s, fast_s = statistics.median(full), statistics.median(fast)
    drag_s = statistics.median(drag)
    return {
        "k": 3,
        "full_s": full_s,
        "interactive_s": fast_s,
        "fraction": fast_s / full_s,
        "drag_s": drag_s,
        "drag_fraction": drag_s / full_s,
    }


FIRST_RENDER_SCRIPT = textwrap.dedent(
    """
    import sys, time
    start = time.perf_counter()
    from volvis.io import read_volume
    from volvis.model import RenderSettings
    from volvis.render import render
    imported = time.perf_counter()
    settings = RenderSettings.model_validate_json(sys.stdin.read())
    volume = read_volume(sys.argv[1])
    read = time.perf_counter()
    render(volume, settings)
    done = time.perf_counter()
    print(imported - start, read - imported, done - read)
    """
)


def first_render_timing(path: Path, settings: RenderSettings, runs: int) -> dict:
    """A fresh ``python -c`` reading ``path`` and rendering once (Numba cache warm).

    One untimed run first makes sure the on-disk Numba cache holds every kernel it needs.
    Reports medians over ``runs`` of the whole process's wall seconds and of the seconds spent
    importing volvis, reading the file and rendering (gradient volume included).
    """
    process_s, phases_s = [], []
    for run in range(runs + 1):
        start = time.perf_counter()
        completed = subprocess.run(
            [sys.executable, "-c", FIRST_RENDER_SCRIPT, str(path)],
            input=settings.model_dump_json(),
            capture_output=True,
            text=True,
            check=True,
        )
        if run > 0:
            process_s.append(time.perf_counter() - start)
            phases_s.append([float(x) for x in completed.stdout.split()[-3:]])
    import_s, read_s, render_s = (statistics.median(p) for p in zip(*phases_s, strict=True))
    return {
        "mode": "composite+shading",
        "process_s": statistics.median(process_s),
        "import_read_render_s": import_s + read_s + render_s,
        "import_s": import_s,
        "read_s": read_s,
        "render_s": render_s,
    }


# ---------------------------------------------------------------------------------------------
# Report
# ---------------------------------------------------------------------------------------------


def machine_info(vtk_version: str) -> dict:
    """CPU model, core count and memory of this machine, the date of the run and the versions
    of Python, Numba and VTK (``vtk_version``)."""
    model = platform.processor() or "unknown"
    lscpu = subprocess.run(["lscpu"], capture_output=True, text=True, check=False).stdout
    for line in lscpu.splitlines():
        if line.startswith("Model name:"):
            model = line.split(":", 1)[1].strip()
    mem_kib = 0
    for line in Path("/proc/meminfo").read_text().splitlines():
        if line.startswith("MemTotal:"):
            mem_kib = int(line.split()[1])
    return {
        "cpu": model,
        "cores": os.cpu_count(),
        "memory_gib": round(mem_kib / 2**20, 1),
        "date": datetime.date.today().isoformat(),
        "python": platform.python_version(),
        "numba": numba.__version__,
        "vtk": vtk_version,
    }


def _cells(r: dict) -> list[str]:
    """The table's cells after data and mode for one record ("–" where there is no figure)."""
    vtk = "vtk_median_s" in r
    threads = r.get("volvis_threads")
    rate = r["volvis_samples_per_s"] / 1e6
    return [
        f"{r['volvis_median_s']:.3f}",
        f"{r['vtk_median_s']:.3f}" if vtk else "–",
        f"{r['ratio_vtk_over_volvis']:.2f}×" if vtk else "–",
        f"{rate:.1f}",
        f"{rate / threads:.1f}" if threads else "–",
        f"{r['psnr_median_db']:.1f}" if vtk else "–",
        f"{r['psnr_ray_cast_median_db']:.1f}" if vtk else "–",
        f"{100 * r['differing_median']:.1f} %" if vtk else "–",
    ]


def table(records: list[dict]) -> str:
    """The per-mode results as a Markdown table: a row per data set and mode, each cell
    "surface TF / semi-transparent TF" where the mode was run with both."""
    rows: dict[tuple[str, str], list[list[str]]] = {}
    for r in records:
        rows.setdefault((r["dataset"], r["mode"].removeprefix(SEMI)), []).append(_cells(r))
    lines = [
        "| data | mode | volvis s | VTK s | VTK / volvis | volvis Msamples/s "
        "| Msamples/s/core | PSNR dB | PSNR ray-cast dB | px > 8/255 |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for (dataset, mode), cases in rows.items():
        cells = [" / ".join(column) for column in zip(*cases, strict=True)]
        lines.append(f"| {dataset} | {mode} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def extra_lines(report: dict) -> str:
    """The gradient, interactive and first-render figures, one line each."""
    lines = []
    if "gradient" in report:
        g = report["gradient"]
        later = ", ".join(f"{t:.3f}" for t in g["later_s"])
        lines.append(
            f"gradient volume of pig8: {g['warm_s']:.3f} s warm (first call {g['first_s']:.3f} s, "
            f"later calls {later} s)"
        )
    if "interactive" in report:
        i = report["interactive"]
        lines.append(
            f"interactive k={i['k']} frame in a drag (pig8, composite+shading, interactive frames "
            f"in a row): {i['drag_s'] * 1e3:.2f} ms vs full {i['full_s'] * 1e3:.2f} ms = "
            f"{i['drag_fraction']:.3f} of the full frame; the first one after a full frame "
            f"{i['interactive_s'] * 1e3:.2f} ms = {i['fraction']:.3f}"
        )
    if "first_render" in report:
        f = report["first_render"]
        lines.append(
            f"first render in a new process (read pig8 + {f['mode']}, Numba cache warm): "
            f"{f['process_s']:.2f} s whole process, {f['import_read_render_s']:.2f} s from the "
            f"first import (import {f['import_s']:.2f} + read {f['read_s']:.2f} "
            f"+ render {f['render_s']:.2f})"
        )
    return "\n".join(lines)


def results_section(report: dict) -> str:
    """The README's results section (Markdown) of a run's JSON ``report``: when and on what it
    ran, the per-mode table and the extra lines."""
    machine, threads = report["machine"], report["threads"]
    run = (
        f"{machine['date']}: {report['frames']} timed frames per mode at {report['size_px']}² "
        f"pixels ({report['interactive_frames']} of each kind in the interactive line), on "
        f"{machine['cpu']}, {machine['cores']} cores, {machine['memory_gib']} GiB; Python "
        f"{machine['python']}, Numba {machine['numba']} ({threads['volvis_numba']} threads), VTK "
        f"{machine['vtk']} (mapper {threads['vtk_mapper']} threads, {threads['vtk_window']}). "
        f"1-minute load average {report['load_average_start']:.2f} at the start, "
        f"{report['load_average_end']:.2f} at the end."
    )
    bullets = [
        textwrap.fill(line, width=100, initial_indent="- ", subsequent_indent="  ")
        for line in extra_lines(report).splitlines()
    ]
    return "\n\n".join([textwrap.fill(run, width=100), table(report["modes"]), "\n".join(bullets)])


def with_section(readme: str, begin_marker: str, end_marker: str, section: str) -> str:
    """``readme`` with the text between the two marker lines replaced by ``section``."""
    begin, end = readme.find(begin_marker), readme.find(end_marker)
    if begin < 0 or end < begin:
        raise ValueError(f"the README has no {begin_marker!r} ... {end_marker!r} section")
    head = readme[: begin + len(begin_marker)]
    return f"{head}\n\n{section}\n\n{readme[end:]}"


def with_results(readme: str, report: dict) -> str:
    """``readme`` with the text between :data:`RESULTS_BEGIN` and :data:`RESULTS_END` replaced
    by :func:`results_section` of ``report``."""
    return with_section(readme, RESULTS_BEGIN, RESULTS_END, results_section(report))


def write_readme(report: dict) -> None:
    """Rewrite the results section of ``benchmarks/README.md`` from ``report``."""
    README.write_text(with_results(README.read_text(encoding="utf-8"), report), encoding="utf-8")


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """Command-line options."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=5, help="timed frames per mode (default 5)")
    parser.add_argument(
        "--interactive-frames",
        type=int,
        default=30,
        help="frames of each kind in the interactive line (default 30; they are quick)",
    )
    parser.add_argument("--size", type=int, default=512, help="image width = height in pixels")
    parser.add_argument(
        "--datasets", nargs="+", choices=list(DATASETS), default=list(DATASETS), help="volumes"
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help="smoke run: 2 frames at 256 px, result file *_quick.json (README left alone)",
    )
    parser.add_argument(
        "--update-readme",
        action="store_true",
        help="run nothing: rewrite the README's results section from the existing JSON",
    )
    args = parser.parse_args(argv)
    if args.quick:
        args.frames, args.size = min(args.frames, 2), min(args.size, 256)
        args.interactive_frames = min(args.interactive_frames, 4)
    if args.frames < 1 or args.interactive_frames < 1 or args.size < 8:
        parser.error("--frames and --interactive-frames must be at least 1, --size at least 8")
    return args


def main(argv: list[str] | None = None) -> dict:
    """Run the benchmark, print the table and write the JSON report and, after a full run, the
    README's results section (``--update-readme``: only the latter, from the existing JSON)."""
    args = parse_args(argv)
    if args.update_readme:
        report = json.loads(RESULTS_JSON.read_text())
        write_readme(report)
        print(f"wrote {README.relative_to(REPO_ROOT)} from {RESULTS_JSON.relative_to(REPO_ROOT)}")
        return report
    from vtk_pipeline import VtkRayCaster, default_threads, vtk_version  # only a run needs VTK

    RESULTS_DIR.mkdir(parents=True, exist_ok=True)
    report: dict = {
        "machine": machine_info(vtk_version()),
        "frames": args.frames,
        "interactive_frames": args.interactive_frames,
        "size_px": args.size,
    }
    report["load_average_start"] = os.getloadavg()[0]
    records = []
    for name in args.datasets:
        dataset = DATASETS[name]()
        vtk = VtkRayCaster(dataset.volume, args.size, args.size)
        report["threads"] = {
            "volvis_numba": numba.get_num_threads(),
            "vtk_mapper": vtk.threads,
            "vtk_multithreader_default": default_threads(),
            "vtk_window": vtk.window_class,
        }
        print(
            f"{name}: {dataset.volume.shape_xyz} voxels; threads: volvis (Numba) "
            f"{numba.get_num_threads()}, VTK mapper {vtk.threads} of {os.cpu_count()} cores; "
            f"VTK window {vtk.window_class}",
            flush=True,
        )
        for mode in MODES:
            records.append(run_mode(dataset, vtk, mode, args.size, args.frames))
            print(table(records[-1:]).splitlines()[-1], flush=True)
        if name == "pig8":
            report["gradient"] = gradient_timing(PIG8_PATH)
            report["interactive"] = interactive_timing(dataset, args.size, args.interactive_frames)
            first = settings_for(dataset, MODES[2], args.size)
            report["first_render"] = first_render_timing(PIG8_PATH, first, 1 if args.quick else 3)
    report["modes"] = records
    report["load_average_end"] = os.getloadavg()[0]
    print()
    print(table(records))
    print(extra_lines(report))
    print(
        f"1-minute load average: {report['load_average_start']:.2f} at the start, "
        f"{report['load_average_end']:.2f} at the end ({os.cpu_count()} cores)"
    )
    out = RESULTS_DIR / "render_vs_vtk_quick.json" if args.quick else RESULTS_JSON
    out.write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {out.relative_to(REPO_ROOT)}")
    if not args.quick:
        write_readme(report)
        print(f"wrote {README.relative_to(REPO_ROOT)}")
    return report


if __name__ == "__main__":
    main()
