"""A volume larger than this machine's memory, end to end: convert, open, frames, zoom, memory.

Run by hand (see benchmarks/README.md, "Larger than memory"):

    python3 benchmarks/large_volume.py [--shape 2048 2048 3840] [--cache DIR] [--update-readme]

The first run writes a synthetic uint16 volume (cells: spherical shells on a lattice inside an
ellipsoidal body, on an empty background) as a raw file, converts it with ``volvis convert``
into an OME-Zarr pyramid in the cache (timing it and sampling its memory), and removes the raw
file; later runs reuse the store. Every measurement runs in a new process, whose resident memory
is sampled every 50 ms (the curve's peak is reported, with the budget). "Cold" runs first evict
the store's files from the page cache (``posix_fadvise`` DONTNEED), so chunks come from disk.

Measured, each in its own process, at 512² with the default settings (composite):
open (``read_volume``); the first frame at zoom 1 (its automatic level); the view zoomed 8×
into the centre (its automatic level, level 0), cold and then warm in the same process, with
the bytes read from the store; the same with a 2 GiB budget, smaller than the bricks the view
needs (the cache then reads again only what does not fit).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
SHAPE_XYZ = (2048, 2048, 3840)
CELL_PERIOD_VOXELS = 96
CELL_RADIUS_VOXELS = 30.0


def default_cache() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache")
    return Path(base) / "volvis-bench"


def synthetic_slice(z: int, shape_xyz: tuple[int, int, int], grids) -> np.ndarray:
    """Slice ``z`` of the synthetic volume, uint16 ``[y, x]``."""
    nz = shape_xyz[2]
    body_xy, cell_xy = grids
    zz = (z - (nz - 1) / 2) / (0.47 * nz)
    body = body_xy + np.float32(zz * zz)
    dz = (z % CELL_PERIOD_VOXELS) - CELL_PERIOD_VOXELS / 2
    radius = np.sqrt(cell_xy + np.float32(dz * dz))
    shell = np.exp(-(((radius - CELL_RADIUS_VOXELS) / 3.0) ** 2))
    inside = body < 1.0
    values = np.where(inside, 600.0 + 300.0 * (1.0 - body) + 2400.0 * shell, 0.0)
    return values.astype(np.uint16)


def write_raw(path: Path, shape_xyz: tuple[int, int, int]) -> None:
    """The synthetic volume as a raw uint16 file, slice by slice."""
    nx, ny, _nz = shape_xyz
    y, x = np.meshgrid(np.arange(ny, dtype=np.float32), np.arange(nx, dtype=np.float32),
                       indexing="ij")  # fmt: skip
    body_xy = ((x - (nx - 1) / 2) / (0.47 * nx)) ** 2 + ((y - (ny - 1) / 2) / (0.47 * ny)) ** 2
    half = CELL_PERIOD_VOXELS / 2
    cell_xy = ((x % CELL_PERIOD_VOXELS) - half) ** 2 + ((y % CELL_PERIOD_VOXELS) - half) ** 2
    grids = (body_xy.astype(np.float32), cell_xy.astype(np.float32))
    partial = path.with_suffix(".partial")
    with open(partial, "wb") as out:
        for z in range(shape_xyz[2]):
            out.write(synthetic_slice(z, shape_xyz, grids).tobytes())
            if z % 256 == 0:
                print(f"  raw slice {z} of {shape_xyz[2]}", flush=True)
    os.replace(partial, path)


class Memory:
    """Samples a process's resident memory every 50 ms (the curve: seconds, bytes)."""

    def __init__(self, pid: int) -> None:
        self.pid, self.curve = pid, []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._start = time.perf_counter()
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                text = Path(f"/proc/{self.pid}/status").read_text()
            except OSError:
                return
            for line in text.splitlines():
                if line.startswith("VmRSS:"):
                    rss = int(line.split()[1]) * 1024
                    self.curve.append((time.perf_counter() - self._start, rss))
            time.sleep(0.05)

    def stop(self) -> int:
        self._stop.set()
        self._thread.join()
        return max((rss for _t, rss in self.curve), default=0)


def run_sampled(argv: list[str], env: dict | None = None) -> tuple[float, int, list, str]:
    """Run ``argv``; its wall seconds, peak resident bytes, memory curve and stdout."""
    start = time.perf_counter()
    process = subprocess.Popen(argv, stdout=subprocess.PIPE, text=True, env=env)
    memory = Memory(process.pid)
    out, _ = process.communicate()
    peak = memory.stop()
    if process.returncode:
        raise SystemExit(f"{argv[:4]} failed ({process.returncode})")
    return time.perf_counter() - start, peak, memory.curve, out


def evict(store: Path) -> None:
    """Drop the store's files from the page cache, so the next read comes from disk."""
    for root, _dirs, files in os.walk(store):
        for name in files:
            descriptor = os.open(os.path.join(root, name), os.O_RDONLY)
            try:
                os.posix_fadvise(descriptor, 0, 0, os.POSIX_FADV_DONTNEED)
            finally:
                os.close(descriptor)


def store_name(shape_xyz: tuple[int, int, int]) -> str:
    """The folder name of the converted store of a synthetic volume of ``shape_xyz``."""
    return "synthetic-{}x{}x{}.ome.zarr".format(*shape_xyz)


def ensure_store(cache: Path, shape_xyz: tuple[int, int, int]) -> tuple[Path, dict]:
    """The converted store (made on first use) and the conversion's figures (kept beside it)."""
    store = cache / store_name(shape_xyz)
    name = store.name.removesuffix(".ome.zarr")
    facts_file = cache / f"{name}.convert.json"
    if store.exists() and facts_file.exists():
        return store, json.loads(facts_file.read_text())
    cache.mkdir(parents=True, exist_ok=True)
    raw = cache / f"{name}.raw"
    if not raw.exists():
        print(f"writing {raw} ({math.prod(shape_xyz) * 2 / 2**30:.1f} GiB)", flush=True)
        write_raw(raw, shape_xyz)
    print(f"converting to {store}", flush=True)
    argv = [sys.executable, "-m", "volvis.cli", "convert", str(raw), str(store), "--shape",
            *map(str, shape_xyz), "--dtype", "uint16"]  # fmt: skip
    seconds, peak, curve, _out = run_sampled(argv)
    facts = {"seconds": seconds, "peak_rss": peak, "curve": curve[:: max(1, len(curve) // 200)]}
    facts_file.write_text(json.dumps(facts))
    raw.unlink()
    return store, facts


CASE_SCRIPT = """
import json, sys, time
start = time.perf_counter()
from volvis.io import read_volume
from volvis.model import Camera, ImageSettings, RenderSettings
from volvis.model.memory import MEMORY_BUDGET_BYTES
from volvis.render import render
store, zoom, repeats, budget = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
if budget != "default":
    MEMORY_BUDGET_BYTES.set(int(budget))
imported = time.perf_counter()
volume = read_volume(store)
opened = time.perf_counter()
settings = RenderSettings.for_volume(
    volume, image=ImageSettings(width=512, height=512), camera=Camera(zoom=zoom)
)
frames = []
for _ in range(repeats):
    began = time.perf_counter()
    result = render(volume, settings)
    bricks = result.bricks
    frames.append({
        "seconds": time.perf_counter() - began,
        "level": volume.pyramid_level if bricks is None else bricks.level,
        "bytes_read": 0 if bricks is None else bricks.bytes_read,
        "parts_cast": 0 if bricks is None else bricks.parts_cast,
        "parts_skipped": 0 if bricks is None else bricks.parts_skipped,
        "cache_bytes": 0 if bricks is None else bricks.cache_bytes,
        "samples": result.samples,
    })
print(json.dumps({
    "import_s": imported - start, "open_s": opened - imported, "frames": frames,
    "budget": volume.pyramid.budget_bytes, "held_level": volume.pyramid_level,
    "level_bytes": [l.voxels * volume.data.itemsize for l in volume.pyramid.levels],
}))
"""


def run_case(store: Path, zoom: float, repeats: int, budget: str, cold: bool) -> dict:
    """One process: open the store, render ``repeats`` frames at ``zoom``; with its wall time
    from launch, peak memory and curve."""
    if cold:
        evict(store)
    argv = [sys.executable, "-c", CASE_SCRIPT, str(store), str(zoom), str(repeats), budget]
    seconds, peak, curve, out = run_sampled(argv)
    facts = json.loads(out.strip().splitlines()[-1])
    return facts | {"process_s": seconds, "peak_rss": peak, "curve": curve, "cold": cold,
                    "zoom": zoom, "budget_asked": budget}  # fmt: skip


SERIES = ROOT.parent / "shared" / "data" / "pancreas_ct_dicom"


def convert_series(cache: Path) -> dict | None:
    """``volvis convert`` of the DICOM torso series (512×512×134 int16): seconds and peak
    resident bytes (None where ``../shared`` is missing)."""
    if not SERIES.is_dir():
        return None
    with tempfile.TemporaryDirectory(dir=cache) as folder:
        argv = [sys.executable, "-m", "volvis.cli", "convert", str(SERIES),
                str(Path(folder) / "torso.ome.zarr")]  # fmt: skip
        seconds, peak, _curve, _out = run_sampled(argv)
    return {"seconds": seconds, "peak_rss": peak}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shape", type=int, nargs=3, default=SHAPE_XYZ, metavar=("X", "Y", "Z"))
    parser.add_argument("--cache", type=Path, default=default_cache())
    parser.add_argument("--only-store", action="store_true", help="make the store and stop")
    parser.add_argument("--budget", default="default", help="bytes, or 'default'")
    parser.add_argument("--json", type=Path, help="write every figure and curve here")
    parser.add_argument("--update-readme", action="store_true")
    args = parser.parse_args()
    store, convert = ensure_store(args.cache, tuple(args.shape))
    print(json.dumps({"store": str(store), "convert_s": convert["seconds"],
                      "convert_peak_rss": convert["peak_rss"]}))  # fmt: skip
    if args.only_store:
        return
    cases = {
        "zoom 1": run_case(store, 1.0, 2, args.budget, cold=True),
        "zoom 8": run_case(store, 8.0, 2, args.budget, cold=True),
        "zoom 8, 2 GiB budget": run_case(store, 8.0, 3, str(2 * 2**30), cold=True),
    }
    for name, case in cases.items():
        print(name, json.dumps({k: v for k, v in case.items() if k != "curve"}), flush=True)
    report = {"convert": convert, "cases": cases, "store": str(store), "shape": args.shape,
              "machine": machine(), "date": time.strftime("%Y-%m-%d"),
              "convert_series": convert_series(args.cache)}  # fmt: skip
    if args.json:
        args.json.write_text(json.dumps(report))
    section = table(report)
    print(section)
    if args.update_readme:
        from render_vs_vtk import with_section

        readme = ROOT / "benchmarks" / "README.md"
        text = with_section(readme.read_text(), BEGIN, END, section)
        readme.write_text(text)


BEGIN, END = "<!-- large:begin -->", "<!-- large:end -->"


def machine() -> str:
    """The CPU and memory, in words."""
    lines = Path("/proc/cpuinfo").read_text().splitlines()
    model = next((line.split(":", 1)[1].strip() for line in lines if "model name" in line), "?")
    memory = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    return f"{model}, {os.cpu_count()} cores, {memory / 2**30:.1f} GiB"


def gib(count: float) -> str:
    return f"{count / 2**30:.2f} GiB"


def _series(report: dict) -> str:
    """``; of the DICOM torso series: …`` where it was measured."""
    series = report.get("convert_series")
    if not series:
        return ""
    return f"; of the DICOM torso series: {series['seconds']:.1f} s, {gib(series['peak_rss'])}"


def table(report: dict) -> str:
    """The README's section: the conversion, then a row per case."""
    convert, shape = report["convert"], report["shape"]
    raw = math.prod(shape) * 2
    lines = [
        f"{report['date']}, {report['machine']}: {shape[0]}×{shape[1]}×{shape[2]} uint16 "
        f"({gib(raw)}), 512² composite, default settings. `volvis convert` of the raw file: "
        f"{convert['seconds']:.0f} s, peak RSS {gib(convert['peak_rss'])}{_series(report)}.",
        "",
        "| view | level read | open | first frame (cold) | again (warm) | read from the store "
        "| process, launch to first frame | peak RSS | for bricks |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, case in report["cases"].items():
        first, again = case["frames"][0], case["frames"][-1]
        launch = case["import_s"] + case["open_s"] + first["seconds"]
        lines.append(
            f"| {name} | {first['level']} | {case['open_s']:.2f} s | {first['seconds']:.2f} s "
            f"| {again['seconds']:.2f} s, {gib(again['bytes_read'])} read "
            f"| {gib(first['bytes_read'])} ({first['parts_cast']} "
            f"parts, {first['parts_skipped']} skipped) | {launch:.2f} s | {gib(case['peak_rss'])} "
            f"| {gib(case['budget'])} |"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    main()
