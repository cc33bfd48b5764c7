"""Benchmark: frames cast on a Dask cluster (sort-last) against one process.

On this machine, a ``LocalCluster`` of 2 single-threaded worker processes against this process
with 2 Numba threads, at 512² with each data set's default settings (``RenderSettings.
for_volume``: the automatic semi-transparent transfer function), unshaded compositing and MIP:

- **frame**: median seconds of a frame, the two paths interleaved frame by frame;
- **overhead**: the cluster frame less its slowest part's cast on its worker (scheduling,
  sending the settings and rays, the partial images' transfer, the merge);
- **bytes**: the partial images received per frame;
- **turntable**: frames per second of a 36-frame turntable, one frame after the other.

The data sets: pig8 (``../shared/data/pig8.fld``) and a synthetic 512³ uint16 volume (256 MiB;
the out-of-core store of issue 15 is not built yet). Results go to ``results/
cluster_frames.json``; copy the table into ``benchmarks/README.md``.

Run ``python benchmarks/cluster_frames.py [--repeats N] [--datasets pig8 synthetic]``.
"""

from __future__ import annotations

import argparse
import datetime
import json
import platform
import statistics
import time
from pathlib import Path

import numba
import numpy as np

from volvis.interaction.camera_paths import turntable
from volvis.io import read_volume
from volvis.model import RenderMode, RenderSettings, Volume
from volvis.render import distributed, render

HERE = Path(__file__).resolve().parent
SHARED = HERE.parent.parent / "shared" / "data"
RESULTS = HERE / "results"
MODES = (RenderMode.COMPOSITE, RenderMode.MIP)


def _synthetic() -> Volume:
    """A 512³ uint16 volume of nested soft shells (smooth, so compositing sees structure)."""
    axis = np.linspace(-1.0, 1.0, 512, dtype=np.float32)
    z, y, x = np.meshgrid(axis, axis, axis, indexing="ij", sparse=True)
    radius = np.sqrt(x * x + (1.2 * y) ** 2 + (0.9 * z) ** 2)
    data = 3000.0 * np.exp(-((((radius % 0.3) - 0.15) / 0.05) ** 2)) * (radius < 1.0)
    return Volume(data.astype(np.uint16), name="synthetic-512")


def _volume(name: str) -> Volume:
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
        cluster.append(render(volume, settings, cluster=client).elapsed_s)
        frame = distributed.last_frame
        overhead.append(frame.elapsed_s - frame.worker_s)
        sent.append(frame.bytes_received)
    frames = turntable(settings, "y", 36)
    start = time.perf_counter()
    for frame_settings in frames:
        render(volume, frame_settings)
    local_fps = len(frames) / (time.perf_counter() - start)
    start = time.perf_counter()
    for frame_settings in frames:
        render(volume, frame_settings, cluster=client)
    cluster_fps = len(frames) / (time.perf_counter() - start)
    return {
        "local_ms": 1e3 * statistics.median(local),
        "cluster_ms": 1e3 * statistics.median(cluster),
        "overhead_ms": 1e3 * statistics.median(overhead),
        "bytes_per_frame": int(statistics.median(sent)),
        "turntable_fps_local": local_fps,
        "turntable_fps_cluster": cluster_fps,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=9)
    parser.add_argument("--datasets", nargs="+", default=["pig8", "synthetic"])
    args = parser.parse_args()
    numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
    client = distributed.connect(None, 2)
    rows = []
    try:
        for name in args.datasets:
            volume = _volume(name)
            for mode in MODES:
                row = {"dataset": name, "mode": mode.value, **_case(client, volume, mode,
                                                                   args.repeats)}  # fmt: skip
                rows.append(row)
                print(
                    f"{name:10s} {mode.value:9s} local {row['local_ms']:7.1f} ms  cluster "
                    f"{row['cluster_ms']:7.1f} ms  overhead {row['overhead_ms']:5.1f} ms  "
                    f"{row['bytes_per_frame'] / 2**20:5.2f} MiB/frame  turntable "
                    f"{row['turntable_fps_local']:5.2f} / {row['turntable_fps_cluster']:5.2f} fps",
                    flush=True,
                )
    finally:
        cluster = client.cluster
        client.close()
        cluster.close()
    RESULTS.mkdir(exist_ok=True)
    machine = platform.processor() or platform.machine()
    summary = {
        "date": datetime.date.today().isoformat(),
        "machine": machine,
        "cores": numba.config.NUMBA_NUM_THREADS,
        "rows": rows,
    }
    (RESULTS / "cluster_frames.json").write_text(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()
