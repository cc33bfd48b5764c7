"""Compile every kernel ahead of time, so the first real frame does not wait for Numba.

A cold Numba compile takes seconds per technique and voxel type; the results are cached on disk
(``kernel_cache``), so doing it once at install time makes the desktop app's first frames and
the first command-line renders immediate. The kernels compile in parallel, one process per
kernel at a time (as many processes as cores): each kernel's cache index is written by one
process only, so no two processes race on it. A last pass in the calling process then renders
every case again, loading what the others cached (and compiling anything they could not).
Two warm-ups at once (a background one and a second install) take turns on a lock file.

:func:`compile_elsewhere` compiles one kernel the same way for a front end: in a process of its
own, so the front end's threads keep the interpreter (a compile in a thread of the app froze its
window for a second at a time). :func:`start_loading_compile` does the same for the Numba
passes that loading a volume runs (``volvis.model.gradient``: a compile of them in the app's
loading thread held its window up to 140 ms at a time); until they are cached, the app runs
them in NumPy.
"""

from __future__ import annotations

import contextlib
import fcntl
import multiprocessing
import os
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numba
import numpy as np

from volvis.model import gradient
from volvis.model.settings import Clip, CutPlane, ImageSettings, RenderMode, RenderSettings
from volvis.model.shading import Shading
from volvis.model.volume import Volume
from volvis.render.derived import KERNEL_DTYPES, kernel_dtype
from volvis.render.engine import frame_kernels, kernel_cached, render
from volvis.render.kernel_cache import cache_folder, prune_other_versions
from volvis.render.kernels.layers import lay_over
from volvis.render.registry import MODES


@dataclass(frozen=True)
class Compiled:
    """One warm-up render: the modes of one kernel for one voxel type, and its wall time."""

    modes: tuple[RenderMode, ...]
    dtype: str
    elapsed_s: float


Report = Callable[[Compiled, float], None]
"""Called after each :class:`Compiled` with the fraction of the warm-up done."""


def _tiny_volume(dtype: str) -> Volume:
    """An 8³ volume with a bright core, so every technique takes samples."""
    z, y, x = np.mgrid[:8, :8, :8]
    core = ((x - 3.5) ** 2 + (y - 3.5) ** 2 + (z - 3.5) ** 2 < 6).astype(np.float64)
    return Volume((core * 100 + x).astype(dtype), name=f"warm-up {dtype}")


#: The technique whose warm-up also compiles the layering of a cut's halves and of caps
#: (``kernels.layers``), so that one process only writes its cache.
LAYERING_MODE = RenderMode.SLICER


def _render_modes(modes: tuple[RenderMode, ...], dtype: str) -> Compiled:
    """Render the tiny volume in each of ``modes`` (shaded) and convert it to 8 bits (and, for
    :data:`LAYERING_MODE`, once more with a cutting plane)."""
    start = time.perf_counter()
    volume = _tiny_volume(dtype)
    for mode in modes:
        settings = RenderSettings.for_volume(
            volume, mode=mode, image=ImageSettings(width=8, height=8), shading=Shading(enabled=True)
        )
        render(volume, settings).rgba8()  # the 8-bit conversion is compiled too
        if mode is LAYERING_MODE:
            cut = CutPlane(point_xyz=(3.5, 3.5, 3.5), normal_xyz=(0.0, 0.0, 1.0))
            render(volume, settings.model_copy(update={"clip": Clip(cut=cut)}))
    return Compiled(modes, dtype, time.perf_counter() - start)


def _kernel_modes(wanted: tuple[RenderMode, ...] | None = None) -> list[tuple[RenderMode, ...]]:
    """The modes grouped by the kernel they run (compositing and the 2-D TF share one), the
    kernel of the default technique (the app's first frame) first; only the kernels of
    ``wanted`` modes if given."""
    groups: dict[int, list[RenderMode]] = {}
    for mode, entry in MODES.items():
        groups.setdefault(id(entry.kernel), []).append(RenderMode(mode))
    first = RenderSettings().mode
    kernels = sorted((tuple(modes) for modes in groups.values()), key=lambda m: first not in m)
    return [modes for modes in kernels if wanted is None or set(modes) & set(wanted)]


def _compile_kernel(modes: tuple[RenderMode, ...], dtypes: tuple[str, ...], queue) -> None:
    """Worker process: compile one kernel for every type, reporting each on ``queue``."""
    for dtype in dtypes:
        queue.put(_render_modes(modes, dtype))


def _distinct(dtypes: tuple[str, ...]) -> tuple[str, ...]:
    """One voxel type per kernel type (int8 compiles nothing int16 did not)."""
    kernel_types = {str(kernel_dtype(np.dtype(d))): None for d in dtypes}
    return tuple(kernel_types)


def _lock_path():
    """The warm-up lock file of the running kernel version (its folder made if need be)."""
    folder = cache_folder()
    folder.mkdir(parents=True, exist_ok=True)
    return folder / "warmup.lock"


@contextlib.contextmanager
def _one_at_a_time() -> Iterator[None]:
    """Hold the warm-up lock (waits for another warm-up)."""
    with open(_lock_path(), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        yield


def warming_up() -> bool:
    """Whether a warm-up of the running kernel version is compiling now (holds the lock)."""
    with open(_lock_path(), "w") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return True
        fcntl.flock(lock, fcntl.LOCK_UN)
        return False


def warm_up(
    dtypes: tuple[str, ...] = tuple(str(d) for d in KERNEL_DTYPES),
    report: Report | None = None,
    processes: int | None = None,
    modes: tuple[RenderMode, ...] | None = None,
) -> int:
    """Remove other kernel versions' caches, then compile every kernel (those of ``modes`` if
    given) for each voxel type of ``dtypes`` on ``processes`` processes (default: one per core,
    at most one per kernel); returns the number of renders of the last pass. ``report`` hears
    of each compile."""
    with _one_at_a_time():
        return _warm_up(dtypes, report, processes, _kernel_modes(modes))


def _compile_in_parallel(
    kernels: list[tuple[RenderMode, ...]], types: tuple[str, ...], workers: int, report: Report
) -> None:
    """Compile each kernel for ``types`` in a process of its own, ``workers`` at a time."""
    total = len(kernels) * len(types)
    context = multiprocessing.get_context("spawn")
    with context.Manager() as manager, ProcessPoolExecutor(workers, mp_context=context) as pool:
        queue = manager.Queue()
        futures = [pool.submit(_compile_kernel, modes, types, queue) for modes in kernels]
        done = 0
        while True:
            finished = all(future.done() for future in futures)
            while not queue.empty():
                done += 1
                report(queue.get(), done / total)
            if finished:
                break
            time.sleep(0.05)
        for future in futures:
            future.result()  # a worker's error is raised here


def _warm_up(
    dtypes: tuple[str, ...],
    report: Report | None,
    processes: int | None,
    kernels: list[tuple[RenderMode, ...]],
) -> int:
    """:func:`warm_up` of ``kernels`` under the lock."""
    prune_other_versions()
    types = _distinct(dtypes)
    workers = min(processes or os.cpu_count() or 1, len(kernels))
    if workers > 1:
        _compile_in_parallel(kernels, types, workers, report or (lambda _compiled, _done: None))
    cases = [(modes, dtype) for dtype in types for modes in kernels]
    for index, (modes, dtype) in enumerate(cases):
        compiled = _render_modes(modes, dtype)
        if workers == 1 and report is not None:
            report(compiled, (index + 1) / len(cases))
    for dtype in types:
        _compile_loading(dtype)
    return sum(len(modes) for modes, _dtype in cases)


#: Niceness added to a front end's compile processes, so the front end's own threads (its UI)
#: get the cores first while they compile.
COMPILE_NICENESS = 10


def _niced(target: Callable[..., object], *args: object) -> None:
    """Process entry point: lower this process's priority by :data:`COMPILE_NICENESS`, then
    run ``target(*args)``."""
    os.nice(COMPILE_NICENESS)
    target(*args)


def _start_niced(target: Callable[..., object], *args: object):
    """A started compile process running ``target(*args)`` at lower priority (:func:`_niced`)."""
    context = multiprocessing.get_context("spawn")
    process = context.Process(
        target=_niced, args=(target, *args), name="volvis-compile", daemon=True
    )
    process.start()
    return process


#: The Numba passes loading a volume runs (its gradient volume, largest gradient magnitude and
#: strided magnitudes for the first transfer functions), compiled per voxel type.
LOADING_PASSES = (
    gradient._gradient_slab,
    gradient._largest_magnitudes,
    gradient._strided_magnitudes,
)


def _compile_loading(dtype: str) -> None:
    """Run :data:`LOADING_PASSES` on a tiny volume of ``dtype`` (compiling what is not cached)."""
    volume = _tiny_volume(dtype)
    gradient.max_gradient_magnitude(volume.data)
    gradient.strided_magnitudes(volume.data, 2)
    volume.gradient()


def loading_cached(dtype: np.dtype | str) -> bool:
    """Whether :data:`LOADING_PASSES` are loaded or in the on-disk cache for voxels of
    ``dtype`` (the first argument of each is the voxel array)."""
    name = str(np.dtype(dtype))
    return all(
        any(str(signature[0].dtype) == name for signature in dispatcher.signatures)
        or any(str(key[0][0].dtype) == name for key in dispatcher._cache._cache_file._load_index())
        for dispatcher in LOADING_PASSES
    )


def _nothing() -> None:
    """The function :func:`ready_compiler` compiles."""


def ready_compiler() -> None:
    """Compile a function that does nothing, so that Numba loads its CPU target now.

    The first compile or cache load of a process imports Numba's typing registries (and SciPy's
    BLAS where SciPy is installed): about half a second of holding the interpreter, in pieces
    of up to 110 ms. A front end does it in a thread while it starts, so no later kernel load
    stalls its window.
    """
    numba.njit("void()")(_nothing)


def ready_compiler_in_background() -> threading.Thread:
    """:func:`ready_compiler` in a daemon thread, started; join it before the window shows."""
    thread = threading.Thread(target=ready_compiler, name="volvis-ready-compiler", daemon=True)
    thread.start()
    return thread


_compiling: dict[tuple[tuple[RenderMode, ...], str], multiprocessing.process.BaseProcess] = {}
_compiling_lock = threading.Lock()
_loading: dict[str, multiprocessing.process.BaseProcess] = {}


def start_loading_compile(dtype: np.dtype | str) -> multiprocessing.process.BaseProcess | None:
    """Start compiling :data:`LOADING_PASSES` for ``dtype`` in a process of its own (niced,
    as the kernels' compiles), unless they are cached or compiling already; returns that
    process (None when cached)."""
    name = str(np.dtype(dtype))
    with _compiling_lock:
        if loading_cached(name):
            return None
        process = _loading.get(name)
        if process is None or (not process.is_alive() and process.exitcode != 0):
            process = _start_niced(_compile_loading, name)
            _loading[name] = process
        return process


def _compile_process(modes: tuple[RenderMode, ...], dtype: str):
    """The process compiling ``modes``' kernel for ``dtype``, started if none is running."""
    with _compiling_lock:
        process = _compiling.get((modes, dtype))
        if process is None or not process.is_alive():
            process = _start_niced(_render_modes, modes, dtype)
            _compiling[(modes, dtype)] = process
        return process


def _wait_for_warm_up(
    volume: Volume, settings: RenderSettings, cancel: Callable[[], bool] | None
) -> bool | None:
    """While a warm-up runs, wait for it to cache the kernel: True once cached, False if
    cancelled, None when no warm-up is running (or it ended without the kernel)."""
    while warming_up():
        if kernel_cached(volume, settings):
            return True
        if cancel is not None and cancel():
            return False
        time.sleep(0.1)
    return True if kernel_cached(volume, settings) else None


def compile_elsewhere(
    volume: Volume,
    settings: RenderSettings,
    cancel: Callable[[], bool] | None = None,
    on_compile: Callable[[], object] | None = None,
) -> bool:
    """Make the kernels of a frame of ``settings`` (``engine.frame_kernels``) cached on disk
    without compiling in this process: wait for a running warm-up to cache them, or compile
    them in processes of their own, one per kernel (polling ``cancel``; a cancelled wait leaves
    the compiles running for the next frame). ``on_compile`` is called first when a kernel is
    not cached already. Returns whether the kernels are now cached; a render then loads them."""
    if kernel_cached(volume, settings):
        return True
    if on_compile is not None:
        on_compile()
    waited = _wait_for_warm_up(volume, settings, cancel)
    if waited is not None:
        return waited
    dtype = str(kernel_dtype(volume.data.dtype))
    processes = [_compile_process(modes, dtype) for modes in _frame_groups(volume, settings)]
    while any(process.is_alive() for process in processes):
        processes[0].join(0.05)
        if cancel is not None and cancel():
            return False
    return all(process.exitcode == 0 for process in processes)


def _frame_groups(volume: Volume, settings: RenderSettings) -> list[tuple[RenderMode, ...]]:
    """The warm-up groups (``_kernel_modes``) that compile the kernels a frame calls."""
    kernels = frame_kernels(volume, settings)
    return [
        modes
        for modes in _kernel_modes()
        if MODES[modes[0]].kernel in kernels or (LAYERING_MODE in modes and lay_over in kernels)
    ]
