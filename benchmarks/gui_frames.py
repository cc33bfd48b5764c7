"""Benchmark: the desktop app's frames as a person meets them (the targets of issue 12).

Drives the real ``MainWindow`` (Qt offscreen unless ``QT_QPA_PLATFORM`` says otherwise) on pig8,
the stent CT, the Boston teapot and the DICOM torso of ``../shared/data``, with the view at
851×774 pixels and the frame-time budget at its default. Per data set it takes the transfer
functions the app opens with ("default") and a semi-transparent one ("semi": the 1-D TF rising
to opacity 0.2, the 2-D widgets at 0.3 of their opacity), in every mode (composite and tf2d
with and without shading; the modes that read no TF once). Per case it sets the mode and waits
for the full frame (which loads or compiles the kernel if need be), then drags the view as a
person would (pointer moves 16 ms apart), releases and waits for the full frame.
A 5 ms ``QTimer`` ticks all along; its lateness is the UI thread's event-loop latency.

Measured per case: the median time of the frames shown during the drag (``elapsed_s``), how
many a second were shown, the most frequent k and step, the seconds from the release to the
full frame on screen (the idle delay and the refinement passes included) and the full frame's
own time, the largest tick lateness during the drag and the refinement, and during the set-up
frame when its kernel was not loaded yet. A second process with an empty Numba cache opens pig8
and renders its first frame while the timer ticks: the UI latency during a real compile.

Results go to ``benchmarks/results/gui_frames.json``; after a full run the section of
``benchmarks/README.md`` between the ``gui-results`` markers is rewritten from it
(``--update-readme`` does only that).

Run ``python benchmarks/gui_frames.py [--datasets pig8 stent teapot dicom] [--quick |
--update-readme]``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

from PySide6.QtCore import QEventLoop, QPointF, QSettings, Qt, QTimer
from PySide6.QtGui import QMouseEvent
from PySide6.QtWidgets import QApplication, QMessageBox
from render_vs_vtk import machine_info, with_section

from volvis.gui.app import freeze_start_up_objects
from volvis.gui.main_window import MainWindow
from volvis.model import ControlPoint, RenderMode, RenderSettings, TransferFunction1D
from volvis.render import kernel_ready
from volvis.render.warmup import ready_compiler_in_background

REPO_ROOT = Path(__file__).resolve().parents[1]
DATA = REPO_ROOT.parent / "shared" / "data"
DATASETS = {
    "pig8": DATA / "pig8.fld",
    "stent": DATA / "stent_imageio" / "stent.npz",
    "teapot": DATA / "teapot_scivis" / "BostonTeapot.nhdr",
    "dicom": DATA / "pancreas_ct_dicom",
}
RESULTS_JSON = REPO_ROOT / "benchmarks" / "results" / "gui_frames.json"
README = REPO_ROOT / "benchmarks" / "README.md"
RESULTS_BEGIN = "<!-- gui-results:begin: written by gui_frames.py from the JSON -->"
RESULTS_END = "<!-- gui-results:end -->"
#: The view's size, pixels (the view of a 1280×820 window).
VIEW_PX = (851, 774)
#: The cases per TF: (name, mode, shading); the modes that read no TF run with "default" only.
TF_CASES = (
    ("composite", RenderMode.COMPOSITE, False),
    ("composite+shading", RenderMode.COMPOSITE, True),
    ("tf2d", RenderMode.TF2D, False),
    ("tf2d+shading", RenderMode.TF2D, True),
)
OTHER_CASES = (
    ("slicer", RenderMode.SLICER, False),
    ("mip", RenderMode.MIP, False),
    ("minip", RenderMode.MINIP, False),
    ("average", RenderMode.AVERAGE, False),
    ("isosurface", RenderMode.ISOSURFACE, False),
)
#: The pointer: a move every DRAG_MOVE_MS for DRAG_MOVES moves, from DRAG_REACH_PX left of the
#: view's centre to as far right of it, on a wave (the trackball turns with the path's end only).
DRAG_MOVE_MS = 16
DRAG_MOVES = 75
DRAG_REACH_PX = 150
#: The latency probe's period, milliseconds.
TICK_MS = 5
#: Longest wait for a frame, seconds (a first frame may compile its kernel).
FRAME_TIMEOUT_S = 600.0


class Ticker:
    """A ``TICK_MS`` timer on the UI thread that records how late each tick came."""

    def __init__(self) -> None:
        self._timer = QTimer()
        self._timer.setTimerType(Qt.TimerType.PreciseTimer)
        self._timer.setInterval(TICK_MS)
        self._timer.timeout.connect(self._tick)
        self._last = time.perf_counter()
        self.worst_ms = 0.0
        self._timer.start()

    def _tick(self) -> None:
        now = time.perf_counter()
        self.worst_ms = max(self.worst_ms, (now - self._last) * 1000.0 - TICK_MS)
        self._last = now

    def restart(self) -> None:
        """Start a new measurement."""
        self._last = time.perf_counter()
        self.worst_ms = 0.0


def wait_until(predicate: Callable[[], bool], timeout_s: float = FRAME_TIMEOUT_S) -> None:
    """Run the event loop until ``predicate()`` holds (polled every 10 ms, without spinning)."""
    loop = QEventLoop()
    poll = QTimer()
    poll.setInterval(10)
    poll.timeout.connect(lambda: loop.quit() if predicate() else None)
    deadline = time.perf_counter() + timeout_s
    poll.start()
    while not predicate():
        if time.perf_counter() > deadline:
            raise TimeoutError("no frame in time")
        loop.exec()
    poll.stop()


class Frames:
    """The frames the window shows: ``(time, result, request)``."""

    def __init__(self, window: MainWindow) -> None:
        self.shown: list[tuple[float, object, object]] = []
        self._window = window
        window.worker.frame_ready.connect(
            lambda result, request: self.shown.append((time.perf_counter(), result, request))
        )

    def full_frame(self) -> tuple[float, object] | None:
        """The time and result of the full frame of the current settings, if shown."""
        for at, result, request in reversed(self.shown):
            if not request.interactive and result.settings == self._window.document.settings:
                return at, result
        return None


def semi_transparent(settings: RenderSettings, volume) -> RenderSettings:
    """``settings`` with the semi-transparent transfer functions."""
    low, high = volume.value_range
    tf1d = TransferFunction1D(
        points=(
            ControlPoint(value=low, r=0.0, g=0.0, b=0.0, a=0.0),
            ControlPoint(value=low + 0.25 * (high - low), r=0.8, g=0.4, b=0.2, a=0.0),
            ControlPoint(value=high, r=1.0, g=0.95, b=0.85, a=0.2),
        )
    )
    widgets = tuple(
        widget.model_copy(update={"opacity": 0.3 * widget.opacity})
        for widget in settings.tf2d.widgets
    )
    tf2d = settings.tf2d.model_copy(update={"widgets": widgets})
    return settings.model_copy(update={"tf1d": tf1d, "tf2d": tf2d})


def mouse(window: MainWindow, kind, x: float, y: float) -> None:
    """Send a left-button mouse event at ``(x, y)`` to the render view."""
    buttons = (
        Qt.MouseButton.NoButton
        if kind is QMouseEvent.Type.MouseButtonRelease
        else Qt.MouseButton.LeftButton
    )
    position = QPointF(x, y)
    event = QMouseEvent(
        kind,
        position,
        window.view.mapToGlobal(position),
        Qt.MouseButton.LeftButton,
        buttons,
        Qt.KeyboardModifier.NoModifier,
    )
    QApplication.sendEvent(window.view, event)


def drag(window: MainWindow) -> float:
    """Drag the view across, one move every ``DRAG_MOVE_MS``; returns the release time."""
    cx, cy = window.view.width() / 2.0, window.view.height() / 2.0
    points = [
        (
            cx + DRAG_REACH_PX * (2 * i / DRAG_MOVES - 1),
            cy + DRAG_REACH_PX / 3 * math.sin(2 * math.pi * i / DRAG_MOVES),
        )
        for i in range(DRAG_MOVES + 1)
    ]
    mouse(window, QMouseEvent.Type.MouseButtonPress, *points[0])
    remaining = iter(points[1:])
    released: list[float] = []

    def move() -> None:
        point = next(remaining, None)
        if point is None:
            mover.stop()
            mouse(window, QMouseEvent.Type.MouseButtonRelease, *points[-1])
            released.append(time.perf_counter())
        else:
            mouse(window, QMouseEvent.Type.MouseMove, *point)

    mover = QTimer()
    mover.setTimerType(Qt.TimerType.PreciseTimer)
    mover.setInterval(DRAG_MOVE_MS)
    mover.timeout.connect(move)
    mover.start()
    wait_until(lambda: bool(released))
    return released[0]


def run_case(window, frames, ticker, settings: RenderSettings) -> dict:
    """Show ``settings``, then drag and wait for the full frame; the case's figures."""
    document = window.document
    ready = kernel_ready(document.volume, settings)
    ticker.restart()
    started = time.perf_counter()
    document.replace_settings(settings)
    wait_until(lambda: frames.full_frame() is not None)
    record = {"kernel_ready": ready}
    if not ready:
        record["first_frame_s"] = time.perf_counter() - started
        record["first_frame_late_ms"] = ticker.worst_ms
    count = len(frames.shown)
    ticker.restart()
    drag_start = time.perf_counter()
    released = drag(window)
    wait_until(lambda: frames.full_frame() is not None)
    full_at, full = frames.full_frame()
    during = [(at, r, q) for at, r, q in frames.shown[count:] if at <= released]
    in_drag = [r for _, r, q in frames.shown[count:] if q.interactive and "refining" not in q.label]
    plans = Counter(
        (r.interactive_factor, r.settings.sampling.step_voxels) for r in in_drag
    ).most_common(1)
    record |= {
        "drag_frames": len(in_drag),
        "drag_median_ms": 1000 * statistics.median(r.elapsed_s for r in in_drag),
        "drag_fps": len(during) / (released - drag_start),
        "drag_plan": list(plans[0][0]),
        "release_to_full_s": full_at - released,
        "idle_delay_s": window.scheduler.idle_delay_ms / 1000,
        "full_frame_s": full.elapsed_s,
        "ui_late_ms": ticker.worst_ms,
    }
    return record


def make_window() -> MainWindow:
    """A main window with private preferences and its view at ``VIEW_PX``."""
    QMessageBox.question = lambda *_args, **_kwargs: QMessageBox.StandardButton.Discard
    preferences = QSettings(
        str(Path(tempfile.mkdtemp()) / "volvis.ini"), QSettings.Format.IniFormat
    )
    window = MainWindow(preferences)
    window.resize(1280, 820)
    window.show()
    QApplication.processEvents()
    view = window.view
    window.resize(
        window.width() + VIEW_PX[0] - view.width(), window.height() + VIEW_PX[1] - view.height()
    )
    QApplication.processEvents()
    return window


def start_as_the_app() -> MainWindow:
    """:func:`make_window` as ``volvis.gui.app.main`` starts: Numba's CPU target loaded first,
    the start-up objects left out of later garbage collections."""
    ready_compiler_in_background().join()
    window = make_window()
    freeze_start_up_objects()
    return window


def open_volume(window: MainWindow, frames: Frames, path: Path) -> float:
    """Open ``path`` and wait for its full frame; returns the seconds that took."""
    started = time.perf_counter()
    window.open_path(path)
    wait_until(lambda: window.document.volume is not None and not window.loads.busy)
    window.fit_image_to_view()
    wait_until(lambda: frames.full_frame() is not None)
    return time.perf_counter() - started


def run_dataset(window, frames, ticker, name: str, quick: bool) -> list[dict]:
    """Every case of one data set."""
    open_s = open_volume(window, frames, DATASETS[name])
    base = window.document.settings
    image = base.image
    print(f"{name}: opened in {open_s:.1f} s at {image.width}×{image.height}", flush=True)
    volume = window.document.volume
    variants = {"default": base, "semi": semi_transparent(base, volume)}
    cases = [(tf, case) for tf in variants for case in TF_CASES]
    cases += [("–", case) for case in OTHER_CASES]
    if quick:
        cases = cases[:1] + cases[-1:]
    records = []
    for tf, (mode_name, mode, shaded) in cases:
        settings = variants.get(tf, base)
        shading = settings.shading.model_copy(update={"enabled": shaded})
        settings = settings.model_copy(update={"mode": mode, "shading": shading})
        record = {"dataset": name, "tf": tf, "mode": mode_name}
        record |= run_case(window, frames, ticker, settings)
        records.append(record)
        print(table([record]).splitlines()[-1], flush=True)
    return records


def compile_probe() -> dict:
    """In this process (started with an empty Numba cache): open pig8 and wait for its first
    full frame while the ticker runs; the largest lateness and how long it took."""
    QApplication.instance() or QApplication([])
    window = start_as_the_app()
    frames, ticker = Frames(window), Ticker()
    seconds = open_volume(window, frames, DATASETS["pig8"])
    return {"seconds": seconds, "ui_late_ms": ticker.worst_ms}


def run_compile_probe() -> dict:
    """:func:`compile_probe` in a child process with an empty Numba cache."""
    with tempfile.TemporaryDirectory() as cache:
        env = os.environ | {"NUMBA_CACHE_DIR": cache}
        out = subprocess.run(
            [sys.executable, __file__, "--compile-probe"],
            env=env,
            capture_output=True,
            text=True,
            check=True,
        ).stdout
    return json.loads(out.strip().splitlines()[-1])


#: The table's columns after data and mode: heading and the cell of one record.
_COLUMNS = (
    ("drag ms", lambda r: f"{r['drag_median_ms']:.0f}"),
    ("drag fps", lambda r: f"{r['drag_fps']:.1f}"),
    ("k, step", lambda r: "{}, {:g}".format(*r["drag_plan"])),
    ("release → full s", lambda r: f"{r['release_to_full_s']:.2f}"),
    ("full s", lambda r: f"{r['full_frame_s']:.2f}"),
    ("UI late ms", lambda r: f"{r['ui_late_ms']:.0f}"),
)


def table(records: list[dict]) -> str:
    """The per-case results as a Markdown table: a row per data set and mode, each cell
    "default TF / semi-transparent TF" where the mode reads a TF."""
    rows: dict[tuple[str, str], list[dict]] = {}
    for r in records:
        rows.setdefault((r["dataset"], r["mode"]), []).append(r)
    lines = [
        "| data | mode | " + " | ".join(name for name, _ in _COLUMNS) + " |",
        "|---|---|" + "---:|" * len(_COLUMNS),
    ]
    for (dataset, mode), cases in rows.items():
        cells = [" / ".join(show(r) for r in cases) for _, show in _COLUMNS]
        lines.append(f"| {dataset} | {mode} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def summary_lines(report: dict) -> list[str]:
    """The run's totals, one line each."""
    records = report["cases"]
    over = [r for r in records if r["drag_median_ms"] > report["target_ms"]]
    excess = [r["release_to_full_s"] - r["idle_delay_s"] - r["full_frame_s"] for r in records]
    lines = [
        f"median drag frame within {report['target_ms']} ms in {len(records) - len(over)} of "
        f"{len(records)} cases; worst {max(r['drag_median_ms'] for r in records):.0f} ms",
        f"release → full frame minus (idle delay + one full frame): median "
        f"{statistics.median(excess):.2f} s, worst {max(excess):.2f} s (the refinement passes)",
        f"UI thread: largest tick lateness during drags and refinement "
        f"{max(r['ui_late_ms'] for r in records):.0f} ms",
    ]
    first = [r for r in records if "first_frame_s" in r]
    if first:
        lines.append(
            f"first frame of a technique not yet loaded in the process ({len(first)} cases): "
            f"at most {max(r['first_frame_s'] for r in first):.1f} s, UI at most "
            f"{max(r['first_frame_late_ms'] for r in first):.0f} ms late"
        )
    if "compile" in report:
        c = report["compile"]
        lines.append(
            f"UI thread during a kernel compile (a new process with an empty Numba cache opens "
            f"pig8 and renders it, {c['seconds']:.0f} s): largest tick lateness "
            f"{c['ui_late_ms']:.0f} ms"
        )
    return lines


def results_section(report: dict) -> str:
    """The README's results section of a run's JSON ``report``."""
    m = report["machine"]
    run = (
        f"{m['date']}: the view at {report['view_px'][0]}×{report['view_px'][1]} pixels, "
        f"target {report['target_ms']} ms, idle delay {report['idle_delay_ms']} ms, on {m['cpu']}, "
        f"{m['cores']} cores, {m['memory_gib']} GiB; Python {m['python']}, Numba {m['numba']}, "
        f"Qt platform {report['qt_platform']}. 1-minute load average "
        f"{report['load_average_start']:.2f} at the start, {report['load_average_end']:.2f} at "
        "the end."
    )
    bullets = [
        textwrap.fill(line, width=100, initial_indent="- ", subsequent_indent="  ")
        for line in summary_lines(report)
    ]
    return "\n\n".join([textwrap.fill(run, width=100), table(report["cases"]), "\n".join(bullets)])


def write_readme(report: dict) -> None:
    """Rewrite the section of ``benchmarks/README.md`` between the markers from ``report``."""
    readme = README.read_text(encoding="utf-8")
    section = results_section(report)
    README.write_text(with_section(readme, RESULTS_BEGIN, RESULTS_END, section), encoding="utf-8")


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--datasets", nargs="+", choices=sorted(DATASETS), default=list(DATASETS), help="volumes"
    )
    parser.add_argument(
        "--quick", action="store_true", help="smoke run: two cases per data set, no compile probe"
    )
    parser.add_argument(
        "--update-readme", action="store_true", help="rewrite the README section from the JSON"
    )
    parser.add_argument("--compile-probe", action="store_true", help=argparse.SUPPRESS)
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> None:
    """Run the benchmark, print the table, write the JSON and (after a full run) the README."""
    args = parse_args(argv)
    if args.update_readme:
        write_readme(json.loads(RESULTS_JSON.read_text()))
        return
    if args.compile_probe:
        print(json.dumps(compile_probe()))
        return
    app = QApplication.instance() or QApplication([])
    window = start_as_the_app()
    frames, ticker = Frames(window), Ticker()
    machine = machine_info("")
    del machine["vtk"]
    report: dict = {
        "machine": machine,
        "qt_platform": app.platformName(),
        "view_px": list(window.view.size_px()),
        "target_ms": window.scheduler.budget.target_ms,
        "idle_delay_ms": window.scheduler.idle_delay_ms,
        "load_average_start": os.getloadavg()[0],
    }
    records = []
    for name in args.datasets:
        records += run_dataset(window, frames, ticker, name, args.quick)
    report["cases"] = records
    window.close()
    if not args.quick:
        report["compile"] = run_compile_probe()
    report["load_average_end"] = os.getloadavg()[0]
    print()
    print(table(records))
    print("\n".join(summary_lines(report)))
    out = RESULTS_JSON.with_name("gui_frames_quick.json") if args.quick else RESULTS_JSON
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=2) + "\n")
    if not args.quick:
        write_readme(report)


if __name__ == "__main__":
    main()
