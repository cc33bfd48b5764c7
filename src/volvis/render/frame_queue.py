"""Rendering off the caller's thread: :class:`FrameWorker`, which renders the latest requested
snapshot, and :class:`FrameRequest`, one frame it was asked for.

Both front ends use it: the notebook directly, the desktop app through a thin Qt adapter
(``volvis.gui.render_worker.RenderWorker``) that re-emits its signals as Qt signals. Results
arrive as psygnal signals emitted on the worker's own thread.

A request is one frame or a sequence of passes (coarse to full, each delivered as it finishes). A
new request replaces the pending passes and cancels the frame in flight through the renderer's
``cancel`` callback, so the newest scene always wins. One exception keeps a drag fluid: an
interactive frame in flight is left to finish when the new request starts with an interactive
frame too (it is a few milliseconds from done, and cancelling every frame of a fast drag would
show none), unless it is still waiting for its kernel.

Before a frame whose kernel is not yet loaded (the first frame of a technique: Numba loads it
from its cache or compiles it, up to a minute), the worker says so (``preparing``), so a front
end never shows a stale frame without a word and its scheduler does not teach the frame-time
budget a compile. With a ``prepare_function`` (the app's:
:func:`volvis.render.warmup.compile_elsewhere`) a compile runs in another process, and with a
``preview_function`` a quick picture of the volume (``preview_ready``) comes before a compile.
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from psygnal import Signal

from volvis.model.settings import RenderSettings
from volvis.model.volume import Volume
from volvis.render.budget import FramePass, level_label
from volvis.render.engine import RenderCancelled, kernel_ready, render

RenderFunction = Callable[..., Any]
ReadyFunction = Callable[[Volume, RenderSettings], bool]
PrepareFunction = Callable[..., object]
"""``prepare(volume, settings, cancel, on_compile)``: see :class:`FrameWorker`."""
PreviewFunction = Callable[[Volume, RenderSettings], np.ndarray]


@dataclass(frozen=True, eq=False)
class FrameRequest:
    """One frame to render: the snapshot, whether it is a fast interactive frame, and what it
    shows (:attr:`volvis.render.budget.FramePass.label`)."""

    serial: int
    volume: Volume
    settings: RenderSettings
    interactive: bool
    label: str


class FrameWorker:
    """Renders requests one at a time on its own thread; results arrive as psygnal signals,
    emitted on that thread.

    Parameters
    ----------
    render_function
        ``render(volume, settings, *, progress, cancel, interactive) -> RenderResult``;
        :func:`volvis.render.render` unless given.
    ready_function
        ``ready(volume, settings) -> bool``: whether that frame's kernel is loaded;
        :func:`volvis.render.kernel_ready` unless given.
    prepare_function
        ``prepare(volume, settings, cancel, on_compile)``: makes a frame's kernel ready before
        the frame whose kernel is not, calling ``on_compile()`` if it must compile (the render
        itself does it unless given).
    preview_function
        ``preview(volume, settings) -> float32 (H, W, 3)``: a quick picture sent while a
        kernel compiles (:func:`volvis.render.preview.preview_image` in the app).
    """

    frame_ready = Signal(object, object)
    """A frame finished: ``(RenderResult, FrameRequest)``."""
    frame_failed = Signal(object, str)
    """A frame could not be rendered: ``(FrameRequest, message)``."""
    progressed = Signal(object, float)
    """Progress of a full frame: ``(FrameRequest, fraction)``."""
    preparing = Signal(object)
    """A frame starts whose kernel must first be loaded or compiled: ``FrameRequest``."""
    preview_ready = Signal(object, object)
    """A preview while that frame's kernel compiles: ``(uint8 RGBA (H, W, 4), FrameRequest)``."""

    def __init__(
        self,
        render_function: RenderFunction = render,
        ready_function: ReadyFunction = kernel_ready,
        prepare_function: PrepareFunction | None = None,
        preview_function: PreviewFunction | None = None,
    ) -> None:
        self.render_function = render_function
        """What renders each frame (a front end may swap it between frames: the app's Dask
        scheduler)."""
        self._ready = ready_function
        self._prepare = prepare_function
        self._preview = preview_function
        self._preparing = False
        self._condition = threading.Condition()
        self._pending: deque[FrameRequest] = deque()
        self._running: FrameRequest | None = None
        self._cancelled_through = 0
        self._serial = 0
        self._stopping = False
        self._thread = threading.Thread(target=self._loop, name="volvis-render", daemon=True)
        self._thread.start()

    @property
    def idle(self) -> bool:
        """Whether nothing is rendering or waiting to render."""
        with self._condition:
            return self._is_idle()

    def wait_idle(self, timeout_s: float | None = None) -> bool:
        """Block until nothing is rendering or pending (or the worker stops); returns whether
        that happened within ``timeout_s`` seconds."""
        with self._condition:
            return self._condition.wait_for(lambda: self._stopping or self._is_idle(), timeout_s)

    def request(
        self, volume: Volume, settings: RenderSettings, interactive: bool = False
    ) -> FrameRequest:
        """Render this snapshot next; cancels the frame in flight (see the module docstring)."""
        k = settings.sampling.interactive_factor if interactive else 1
        (request,) = self.request_passes(
            volume, [FramePass(settings, interactive, level_label(k, None))]
        )
        return request

    def request_passes(self, volume: Volume, passes: Sequence[FramePass]) -> list[FrameRequest]:
        """Render these frames in order next, each delivered as it finishes; cancels the frame
        in flight and the passes still pending (see the module docstring)."""
        with self._condition:
            requests = [self._make_request(volume, frame) for frame in passes]
            if self._running is not None and not self._keeps_running(requests):
                self._cancelled_through = self._running.serial
            self._pending = deque(requests)
            self._condition.notify_all()
        return requests

    def cancel(self) -> None:
        """Drop the pending requests and cancel the frame in flight."""
        with self._condition:
            self._pending.clear()
            self._cancelled_through = self._serial
            self._condition.notify_all()

    def shutdown(self, timeout_s: float = 5.0) -> None:
        """Stop the worker thread (cancelling any frame) and wait for it."""
        with self._condition:
            self._stopping = True
            self._pending.clear()
            self._cancelled_through = self._serial
            self._condition.notify_all()
        self._thread.join(timeout_s)

    def _is_idle(self) -> bool:
        """Whether nothing is rendering or pending (call holding the condition)."""
        return not self._pending and self._running is None

    def _make_request(self, volume: Volume, frame: FramePass) -> FrameRequest:
        """The next request, numbered (call holding the condition)."""
        self._serial += 1
        return FrameRequest(self._serial, volume, frame.settings, frame.interactive, frame.label)

    def _keeps_running(self, requests: list[FrameRequest]) -> bool:
        """Whether the frame in flight may finish although ``requests`` replace it: both are
        interactive and it is not waiting for its kernel (call holding the condition)."""
        running = self._running
        return (
            running is not None
            and running.interactive
            and not self._preparing
            and bool(requests)
            and requests[0].interactive
        )

    def _is_cancelled(self, request: FrameRequest) -> bool:
        return self._stopping or request.serial <= self._cancelled_through

    def _next(self) -> FrameRequest | None:
        with self._condition:
            self._running = None
            self._condition.notify_all()
            while not self._pending and not self._stopping:
                self._condition.wait()
            if self._stopping:
                return None
            request = self._pending.popleft()
            self._running = request
            return request

    def _loop(self) -> None:
        while (request := self._next()) is not None:
            self._render_one(request)

    def _send_preview(self, request: FrameRequest) -> None:
        """Emit ``preview_ready`` for ``request`` (if there is a preview function)."""
        if self._preview is not None:
            image = self._preview(request.volume, request.settings)
            rgba = np.full((*image.shape[:2], 4), 255, dtype=np.uint8)
            rgba[..., :3] = np.rint(np.clip(image, 0.0, 1.0) * np.float32(255.0))
            self.preview_ready.emit(rgba, request)

    def _prepare_kernel(self, request: FrameRequest) -> None:
        """Announce that ``request``'s kernel is not loaded and, with a prepare function, make
        it ready (sending the preview if it must compile)."""
        self.preparing.emit(request)
        if self._prepare is None:
            return
        self._preparing = True  # a frame waiting for its kernel is not nearly done
        try:
            self._prepare(
                request.volume,
                request.settings,
                lambda: self._is_cancelled(request),
                lambda: self._send_preview(request),
            )
        finally:
            self._preparing = False

    def _render_one(self, request: FrameRequest) -> None:
        def progress(fraction: float) -> None:
            if not request.interactive:
                self.progressed.emit(request, float(fraction))

        if not self._ready(request.volume, request.settings):
            self._prepare_kernel(request)
        try:
            result = self.render_function(
                request.volume,
                request.settings,
                progress=progress,
                cancel=lambda: self._is_cancelled(request),
                interactive=request.interactive,
            )
        except RenderCancelled:
            return
        except Exception as error:
            self.frame_failed.emit(request, f"{type(error).__name__}: {error}")
            return
        if not self._is_cancelled(request):
            self.frame_ready.emit(result, request)
