"""Benchmark: frames cast on a Dask cluster (sort-last) against one process.

On this machine, a ``LocalCluster`` of 2 single-threaded worker processes against this process
with 2 Numba threads, at 512² with each data set's default settings (``RenderSettings.
for_volume``: the automatic semi-transparent transfer function), unshaded compositing and MIP:

- **frame**: median seconds of a frame, the two paths interleaved frame by frame;
- **overhead**: the cluster frame less its slowest part's cast on its worker (scheduling,
  sending the settings and rays, the partial images' transfer, the merge);
- **bytes**: the partial images received per frame;
- **turntable**: frames per second of a 36-frame turntable: here, on the cluster one frame
  after the other (sort-last), and whole frames in parallel (``distributed.frames``);
- **re-cast**: the turntable's frames with pixels cast again (rays reaching early termination
  across parts, ``distributed.over``) and those pixels in all.

The data sets: pig8 (``../shared/data/pig8.fld``), a synthetic 512³ uint16 volume (256 MiB) and
the 30 GiB OME-Zarr store of ``large_volume.py`` (made by it first), whose workers read their
parts of the frame's level (level 3 at 512²) from the store. Results go to ``results/
cluster_frames.json`` and the section of ``benchmarks/README.md`` between the ``cluster:begin``
and ``cluster:end`` markers.

Run ``python benchmarks/cluster_frames.py [--repeats N] [--datasets pig8 synthetic]
[--update-readme]`` (the last only rewrites the README's section from the JSON).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import numba
import numpy as np
from render_vs_vtk import machine_info, with_section

from volvis.interaction.camera_paths import turntable
from volvis.io import read_volume
from volvis.model import RenderMode, RenderSettings, Volume
from volvis.render import distributed, render

HERE = Path(__file__).resolve().parent
SHARED = HERE.parent.parent / "shared" / "data"
RESULTS_JSON = HERE / "results" / "cluster_frames.json"
README = HERE / "README.md"
BEGIN, END = "<!-- cluster:begin -->", "<!-- cluster:end -->"
NAMES = {"pig8": "pig8", "synthetic": "512³ uint16", "store": "30 GiB store"}
MODES = (RenderMode.COMPOSITE, RenderMode.MIP)


def _synthetic() -> Volume:
    """A 512³ uint16 volume of nested soft shells (smooth, so compositing sees structure)."""
    axis = np.linspace(-1.0, 1.0, 512, dtype=np.float32)
    z, y, x = np.meshgrid(axis, axis, axis, indexing="ij", sparse=True)
    radius = np.sqrt(x * x + (1.2 * y) ** 2 + (0.9 * z) ** 2)
    data = 3000.0 * np.exp(-((((radius % 0.3) - 0.15) / 0.05) ** 2)) * (radius < 1.0)
    return Volume(data.astype(np.uint16), name="synthetic-512")


def _volume(name: str) -> Volume:
    if name == "store":
        from large_volume import SHAPE_XYZ, default_cache, store_name

        path = default_cache() / store_name(SHAPE_XYZ)
        if not path.is_dir():
            raise SystemExit(f"{path} is missing: run benchmarks/large_volume.py first")
        return read_volume(path)
    return read_volume(SHARED / "pig8.fld") if name == "pig8" else _synthetic()


def _settings(volume: Volume, mode: RenderMode) -> RenderSettings:
    settings = RenderSettings.for_volume(volume, mode=mode)
    return settings.model_copy(update={"image": settings.image.model_copy(
        update={"width": 512, "height": 512})})  # fmt: skip


def _case(client, volume: Volume, mode: RenderMode, repeats: int) -> dict:
    settings = _settings(volume, mode)
    render(volume, settings)
    render(volume, settings, cluster=client)  # parts sent, kernels loaded on the workers
    local, cluster, overhead, sent = [], [], [], []
    for _ in range(repeats):
        local.append(render(volume, settings).elapsed_s)
        result = render(volume, settings, cluster=client)
        cluster.append(result.elapsed_s)
        frame = result.cluster
        overhead.append(result.elapsed_s - frame.worker_s)
        sent.append(frame.bytes_received)
    frames = turntable(settings, "y", 36)
    start = time.perf_counter()
    for frame_settings in frames:
        render(volume, frame_settings)
    local_fps = len(frames) / (time.perf_counter() - start)
    start = time.perf_counter()
    recast = [render(volume, f, cluster=client).cluster.recast_pixels for f in frames]
    cluster_fps = len(frames) / (time.perf_counter() - start)
    list(distributed.frames(client, volume, frames[:2]))  # the volume on every worker
    start = time.perf_counter()
    assert all(result.cluster.whole for result in distributed.frames(client, volume, frames))
    whole_fps = len(frames) / (time.perf_counter() - start)
    return {
        "local_ms": 1e3 * statistics.median(local),
        "cluster_ms": 1e3 * statistics.median(cluster),
        "overhead_ms": 1e3 * statistics.median(overhead),
        "bytes_per_frame": int(statistics.median(sent)),
        "turntable_fps_local": local_fps,
        "turntable_fps_cluster": cluster_fps,
        "turntable_fps_whole": whole_fps,
        "turntable_recast_frames": sum(pixels > 0 for pixels in recast),
        "turntable_recast_pixels": sum(recast),
    }


def section(report: dict) -> str:
    """The README's section: when and where it ran, and the table."""
    machine = report["machine"]
    lines = [
        f"{machine['date']}, {machine['cpu']}, {machine['cores']} cores, {report['repeats']} "
        "repeats.",
        "",
        "| data, mode | local | cluster | overhead | received | turntable local / cluster / "
        "whole | re-cast |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for row in report["rows"]:
        lines.append(
            f"| {NAMES[row['dataset']]}, {row['mode']} | {row['local_ms']:.1f} ms | "
            f"{row['cluster_ms']:.1f} ms | {row['overhead_ms']:.1f} ms | "
            f"{row['bytes_per_frame'] / 2**20:.2f} MiB | {row['turntable_fps_local']:.2f} / "
            f"{row['turntable_fps_cluster']:.2f} / {row['turntable_fps_whole']:.2f} fps | "
            f"{row['turntable_recast_frames']} "
            f"frames, {row['turntable_recast_pixels']:,} px |"
        )
    return "\n".join(lines)


def run(args: argparse.Namespace) -> dict:
    """Measure every case on a new local cluster."""
    numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
    client = distributed.connect(None, 2)
    rows = []
    try:
        for name in args.datasets:
            volume = _volume(name)
            for mode in MODES:
                rows.append({"dataset": name, "mode": mode.value,
                             **_case(client, volume, mode, args.repeats)})  # fmt: skip
    finally:
        cluster = client.cluster
        client.close()
        cluster.close()
    return {"machine": machine_info("–"), "repeats": args.repeats, "rows": rows}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=9)
    parser.add_argument("--datasets", nargs="+", choices=sorted(NAMES), default=list(NAMES))
    parser.add_argument("--update-readme", action="store_true", help="only rewrite the README")
    args = parser.parse_args()
    if args.update_readme:
        report = json.loads(RESULTS_JSON.read_text())
    else:
        report = run(args)
        RESULTS_JSON.write_text(json.dumps(report, indent=2) + "\n")
    print(section(report))
    README.write_text(with_section(README.read_text(encoding="utf-8"), BEGIN, END, section(report)))


if __name__ == "__main__":
    main()
