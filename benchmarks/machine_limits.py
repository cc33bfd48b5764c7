"""Benchmark: what this machine allows a CPU ray caster, and how near volvis comes to it.

Two limits are measured:

- **Memory bandwidth**: NumPy copying a 512 MiB array (one thread: read + write) and a Numba
  parallel sum reading it (every Numba thread), in GB/s.
- **The innermost loop's cost per sample**: a Numba kernel that does only what every
  compositing sample must (a trilinear sample, a 1-D table lookup, the front-to-back "over"),
  without empty-space skipping, early termination, clipping or shading, casting orthographic rays
  through a volume along an oblique direction. It runs on a volume that fits the caches (64³
  uint8) and on one that does not (512³ uint16, 256 MiB), in Msamples per second per core.

The latest ``render_vs_vtk.py`` results (``results/render_vs_vtk.json``) are then set against
the loop: each semi-transparent compositing case's Msamples/s/core as a fraction of the loop's on
a volume of its size class. The figures go to ``results/machine_limits.json`` and the section of
``benchmarks/README.md`` between the ``limits:begin`` and ``limits:end`` markers.

Run ``python benchmarks/machine_limits.py [--repeats N | --update-readme]`` on a quiet machine.
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import platform
import statistics
import time
from pathlib import Path

import numba
import numpy as np
from render_vs_vtk import with_section

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
README = HERE / "README.md"
BEGIN, END = "<!-- limits:begin -->", "<!-- limits:end -->"
#: Bytes of the array the bandwidth is measured on.
BANDWIDTH_BYTES = 512 * 2**20
#: Image side (pixels) and samples per ray of the loop.
IMAGE_PX, SAMPLES_PER_RAY = 256, 256
#: The ``render_vs_vtk`` mode compared with the loop.
SEMI_COMPOSITE = "semi composite"


@numba.njit(parallel=True, fastmath=True)
def _parallel_sum(values):  # pragma: no cover - compiled
    """The sum of ``values`` in chunks, one run per thread at a time (vectorised: fastmath)."""
    chunks = numba.get_num_threads() * 8
    size = values.size
    partial = np.zeros(chunks)
    for chunk in numba.prange(chunks):
        total = 0.0
        for i in range(chunk * size // chunks, (chunk + 1) * size // chunks):
            total += values[i]
        partial[chunk] = total
    return partial.sum()


@numba.njit(parallel=True, fastmath=True, cache=True)
def _composite_loop(data, table, origin, right, up, direction, step, samples, image):
    """Orthographic rays through ``data`` (z, y, x) starting on a plane: trilinear sample,
    table lookup, front-to-back over; no skipping, no early termination."""
    nz, ny, nx = data.shape
    height, width = image.shape[:2]
    for row in numba.prange(height):
        for col in range(width):
            ox = origin[0] + col * right[0] + row * up[0]
            oy = origin[1] + col * right[1] + row * up[1]
            oz = origin[2] + col * right[2] + row * up[2]
            r = g = b = a = 0.0
            for s in range(samples):
                x = min(max(ox + s * step * direction[0], 0.0), nx - 1.001)
                y = min(max(oy + s * step * direction[1], 0.0), ny - 1.001)
                z = min(max(oz + s * step * direction[2], 0.0), nz - 1.001)
                i, j, k = int(x), int(y), int(z)
                fx, fy, fz = x - i, y - j, z - k
                c00 = data[k, j, i] * (1 - fx) + data[k, j, i + 1] * fx
                c01 = data[k, j + 1, i] * (1 - fx) + data[k, j + 1, i + 1] * fx
                c10 = data[k + 1, j, i] * (1 - fx) + data[k + 1, j, i + 1] * fx
                c11 = data[k + 1, j + 1, i] * (1 - fx) + data[k + 1, j + 1, i + 1] * fx
                value = (c00 * (1 - fy) + c01 * fy) * (1 - fz) + (c10 * (1 - fy) + c11 * fy) * fz
                entry = min(int(value), table.shape[0] - 1)
                rest = 1.0 - a
                r += rest * table[entry, 0]
                g += rest * table[entry, 1]
                b += rest * table[entry, 2]
                a += rest * table[entry, 3]
            image[row, col, 0] = r
            image[row, col, 1] = g
            image[row, col, 2] = b


def bandwidth(repeats: int) -> dict:
    """Copy (one thread) and parallel read bandwidth, GB/s (best of ``repeats``)."""
    source = np.ones(BANDWIDTH_BYTES // 4, dtype=np.float32)
    target = np.empty_like(source)
    _parallel_sum(source[:1024])
    copies, reads = [], []
    for _ in range(repeats):
        start = time.perf_counter()
        np.copyto(target, source)
        copies.append(2 * BANDWIDTH_BYTES / (time.perf_counter() - start) / 1e9)
        start = time.perf_counter()
        _parallel_sum(source)
        reads.append(BANDWIDTH_BYTES / (time.perf_counter() - start) / 1e9)
    return {
        "copy_one_thread_gb_s": max(copies),
        "read_all_threads_gb_s": max(reads),
        "threads": numba.get_num_threads(),
    }


def loop_rate(shape_zyx: tuple[int, int, int], dtype: str, repeats: int) -> dict:
    """The loop's Msamples/s/core on a volume of ``shape_zyx`` and ``dtype`` (median)."""
    rng = np.random.default_rng(7)
    high = 255 if dtype == "uint8" else 4095
    data = rng.integers(0, high + 1, size=shape_zyx).astype(dtype)
    table = rng.random((high + 1, 4)).astype(np.float32) * 0.02
    direction = np.array([0.8, 0.45, 0.4]) / np.linalg.norm([0.8, 0.45, 0.4])
    right = np.cross(direction, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, direction)
    side = max(shape_zyx)
    pixel = side / IMAGE_PX
    centre = np.array(shape_zyx[::-1], dtype=np.float64) / 2.0
    origin = centre - 0.5 * side * (direction + right + up)
    step = math.sqrt(3.0) * side / SAMPLES_PER_RAY
    image = np.zeros((IMAGE_PX, IMAGE_PX, 3))
    arguments = (data, table, origin, right * pixel, up * pixel, direction, step)
    _composite_loop(*arguments, SAMPLES_PER_RAY, image)
    seconds = []
    for _ in range(repeats):
        start = time.perf_counter()
        _composite_loop(*arguments, SAMPLES_PER_RAY, image)
        seconds.append(time.perf_counter() - start)
    samples = IMAGE_PX * IMAGE_PX * SAMPLES_PER_RAY
    median = statistics.median(seconds)
    return {
        "shape_zyx": list(shape_zyx),
        "dtype": dtype,
        "bytes": int(data.nbytes),
        "ms_per_frame": median * 1e3,
        "msamples_per_s_per_core": samples / median / numba.get_num_threads() / 1e6,
    }


def against_volvis(loops: list[dict]) -> list[dict]:
    """Each semi-transparent compositing case of the last ``render_vs_vtk`` run: its
    Msamples/s/core and that as a fraction of the loop's in and out of the caches."""
    path = RESULTS / "render_vs_vtk.json"
    if not path.is_file():
        return []
    cached, uncached = sorted(loops, key=lambda loop: loop["bytes"])
    rows = []
    for record in json.loads(path.read_text())["modes"]:
        if record["mode"] != SEMI_COMPOSITE:
            continue
        rate = record["volvis_samples_per_s"] / record["volvis_threads"] / 1e6
        rows.append(
            {
                "dataset": record["dataset"],
                "msamples_per_s_per_core": rate,
                "of_cached_loop": rate / cached["msamples_per_s_per_core"],
                "of_uncached_loop": rate / uncached["msamples_per_s_per_core"],
            }
        )
    return rows


def section(report: dict) -> str:
    """The README section of ``report``."""
    band = report["bandwidth"]
    lines = [
        f"Measured {report['date']} on {report['machine']} ({band['threads']} Numba threads).",
        "",
        f"- Memory bandwidth: copy {band['copy_one_thread_gb_s']:.1f} GB/s (one thread, read + "
        f"write), parallel read {band['read_all_threads_gb_s']:.1f} GB/s.",
    ]
    for loop in report["loops"]:
        shape = "×".join(str(n) for n in loop["shape_zyx"][::-1])
        lines.append(
            f"- The bare loop on {shape} {loop['dtype']} ({loop['bytes'] / 2**20:.3g} MiB): "
            f"{loop['msamples_per_s_per_core']:.0f} Msamples/s/core "
            f"({1e3 / loop['msamples_per_s_per_core']:.1f} ns a sample)."
        )
    if report["volvis"]:
        cases = ", ".join(
            f"{r['dataset']} {r['msamples_per_s_per_core']:.0f} ({r['of_cached_loop']:.0%} / "
            f"{r['of_uncached_loop']:.0%})"
            for r in report["volvis"]
        )
        lines.append(
            "- volvis's semi-transparent compositing (`render_vs_vtk.py`), Msamples/s/core\n"
            f"  (fraction of the loop in / out of the caches): {cases}."
        )
    return "\n".join(lines)


def write_readme(report: dict) -> None:
    """Replace the section between the markers of ``benchmarks/README.md``."""
    README.write_text(with_section(README.read_text(encoding="utf-8"), BEGIN, END, section(report)))


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7, help="timed runs per figure")
    parser.add_argument(
        "--update-readme", action="store_true", help="rewrite the README section from the JSON"
    )
    args = parser.parse_args(argv)
    if args.update_readme:
        report = json.loads((RESULTS / "machine_limits.json").read_text())
        write_readme(report)
        return report
    loops = [
        loop_rate((64, 64, 64), "uint8", args.repeats),
        loop_rate((512, 512, 512), "uint16", args.repeats),
    ]
    report = {
        "date": datetime.date.today().isoformat(),
        "machine": f"{platform.processor() or platform.machine()}, {platform.system()}",
        "bandwidth": bandwidth(args.repeats),
        "loops": loops,
        "volvis": against_volvis(loops),
    }
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "machine_limits.json").write_text(json.dumps(report, indent=2) + "\n")
    write_readme(report)
    print(section(report))
    return report


if __name__ == "__main__":
    main()
