"""Benchmark: quality per unit of time, point sampling against pre-integration (and VTK).

For each volume with its semi-transparent TF (``render_vs_vtk.py``'s automatic TF, unshaded
compositing at 512², orthographic), every renderer draws the same view at steps of 4, 2, 1, 0.5
and 0.25 voxels, and its image is compared with its own converged image at a tiny step (1/8
voxel): volvis with point sampling, volvis with pre-integrated classification
(``sampling.pre_integrated``) and VTK's ``vtkFixedPointVolumeRayCastMapper`` (its window image
against its own at 1/8). Frames of the three alternate, the median of a few is the time.

Reported per volume: the PSNR against the converged image and the frame time at each step, and
for PSNR targets of 35, 40 and 45 dB the time of the quickest step that reaches the target
("time to PSNR"; "–" where no step does). The JSON goes to ``results/quality_time.json`` and the
table to ``README.md`` between the ``quality:begin`` and ``quality:end`` markers.

Run ``python benchmarks/quality_time.py [--frames N] [--size PX] [--datasets pig8 ...]
[--update-readme]`` (``pip install -e '.[bench]'`` first).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import statistics
import textwrap
from pathlib import Path

import numba
from render_vs_vtk import (
    DATASETS,
    MODES,
    SEMI,
    Dataset,
    machine_info,
    psnr_db,
    settings_for,
    volvis_frame,
    with_section,
)

from volvis.model import RenderSettings, Sampling

HERE = Path(__file__).resolve().parent
RESULTS_JSON = HERE / "results" / "quality_time.json"
README = HERE / "README.md"
BEGIN, END = "<!-- quality:begin -->", "<!-- quality:end -->"
#: Steps of the timed frames and of the converged images, voxels.
STEPS = (4.0, 2.0, 1.0, 0.5, 0.25)
CONVERGED_STEP = 0.125
#: PSNR targets of the time-to-PSNR columns, dB.
TARGETS_DB = (35.0, 40.0, 45.0)
#: The renderers, in the order their frames alternate.
METHODS = ("point", "pre-integrated", "vtk")
DEFAULT_DATASETS = ("pig8", "stent", "dicom", "teapot")


def at_step(settings: RenderSettings, step_voxels: float, pre_integrated: bool) -> RenderSettings:
    """``settings`` at another step, with or without pre-integration."""
    sampling = Sampling(step_voxels=step_voxels, pre_integrated=pre_integrated)
    return settings.model_copy(update={"sampling": sampling})


def frame(method: str, dataset: Dataset, vtk, settings: RenderSettings, step_voxels: float):
    """One frame of ``method`` at ``step_voxels``: (seconds, RGB image in [0, 1])."""
    stepped = at_step(settings, step_voxels, method == "pre-integrated")
    if method == "vtk":
        vtk.configure(stepped)
        seconds, window, _ray_cast = vtk.render(stepped)
        return seconds, window
    seconds, _samples, image = volvis_frame(dataset.volume, stepped)
    return seconds, image


def run_dataset(dataset: Dataset, vtk, size_px: int, frames: int) -> dict:
    """PSNR and median time of each method at each step (frames interleaved across methods)."""
    semi = next(m for m in MODES if m.name == f"{SEMI}composite")
    settings = settings_for(dataset, semi, size_px)
    converged = {m: frame(m, dataset, vtk, settings, CONVERGED_STEP)[1] for m in METHODS}
    record: dict = {"dataset": dataset.name, "steps": {}}
    for step in STEPS:
        times: dict[str, list[float]] = {m: [] for m in METHODS}
        images = {}
        for repeat in range(-1, frames):
            for method in METHODS:
                seconds, images[method] = frame(method, dataset, vtk, settings, step)
                if repeat >= 0:
                    times[method].append(seconds)
        record["steps"][str(step)] = {
            m: {"s": statistics.median(times[m]), "psnr_db": psnr_db(images[m], converged[m])}
            for m in METHODS
        }
        print(dataset.name, step, record["steps"][str(step)], flush=True)
    return record


def time_to(record: dict, method: str, target_db: float) -> float | None:
    """Seconds of the quickest step whose image reaches ``target_db`` (None: none does)."""
    reached = [
        by_method[method]["s"]
        for by_method in record["steps"].values()
        if by_method[method]["psnr_db"] >= target_db
    ]
    return min(reached) if reached else None


def _triple(values) -> str:
    return " / ".join("–" if v is None else v for v in values)


def table(records: list[dict]) -> str:
    """Markdown: per volume, PSNR at steps 2 and 1 and the time to each target, each cell
    "point / pre-integrated / VTK"."""
    targets = " | ".join(f"ms to {t:.0f} dB" for t in TARGETS_DB)
    lines = [
        f"| data | dB at step 2 | dB at step 1 | {targets} |",
        "|---|---:|---:|" + "---:|" * len(TARGETS_DB),
    ]
    for r in records:
        cells = [
            _triple(f"{r['steps'][step][m]['psnr_db']:.1f}" for m in METHODS)
            for step in ("2.0", "1.0")
        ]
        for target in TARGETS_DB:
            seconds = (time_to(r, m, target) for m in METHODS)
            cells.append(_triple(None if s is None else f"{1e3 * s:.0f}" for s in seconds))
        lines.append(f"| {r['dataset']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def section(report: dict) -> str:
    """The README's section: when and where it ran, and the table."""
    machine = report["machine"]
    head = (
        f"Measured {machine['date']} on {machine['cpu']}, {machine['cores']} cores "
        f"({report['threads']} Numba threads), {report['size_px']}², {report['frames']} frames "
        f"per step; load average {report['load_average_start']:.2f} → "
        f"{report['load_average_end']:.2f}. Cells: point / pre-integrated / VTK."
    )
    return f"{textwrap.fill(head, width=100)}\n\n{table(report['records'])}"


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """Command-line options."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=3, help="timed frames per step (3)")
    parser.add_argument("--size", type=int, default=512, help="image width = height in pixels")
    parser.add_argument(
        "--datasets", nargs="+", choices=list(DATASETS), default=list(DEFAULT_DATASETS)
    )
    parser.add_argument(
        "--update-readme", action="store_true", help="rewrite the README's section from the JSON"
    )
    args = parser.parse_args(argv)
    if args.frames < 1 or args.size < 8:
        parser.error("--frames must be at least 1 and --size at least 8")
    return args


def main(argv: list[str] | None = None) -> dict:
    """Run the benchmark (or only rewrite the README's section from the JSON)."""
    args = parse_args(argv)
    if args.update_readme:
        report = json.loads(RESULTS_JSON.read_text())
    else:
        from vtk_pipeline import VtkRayCaster, vtk_version  # only a run needs VTK

        report = {
            "machine": machine_info(vtk_version()),
            "date": datetime.date.today().isoformat(),
            "threads": numba.get_num_threads(),
            "size_px": args.size,
            "frames": args.frames,
            "load_average_start": os.getloadavg()[0],
            "records": [],
        }
        for name in args.datasets:
            dataset = DATASETS[name]()
            vtk = VtkRayCaster(dataset.volume, args.size, args.size)
            report["records"].append(run_dataset(dataset, vtk, args.size, args.frames))
        report["load_average_end"] = os.getloadavg()[0]
        RESULTS_JSON.parent.mkdir(parents=True, exist_ok=True)
        RESULTS_JSON.write_text(json.dumps(report, indent=2) + "\n")
    print(section(report))
    README.write_text(with_section(README.read_text(encoding="utf-8"), BEGIN, END, section(report)))
    return report


if __name__ == "__main__":
    main()
