"""When to render what, for every front end: :class:`FrameScheduler` asks for frames within the
frame-time budget while the user edits, then coarse to full frames once idle.

The policy is toolkit-free; a front end supplies the clock of the idle pause (a
:class:`Countdown`: a Qt timer in the app, a :class:`threading.Timer` in the notebook) and a
worker whose ``preparing`` and ``frame_ready`` signals it connects to
(:class:`volvis.render.frame_queue.FrameWorker` or the app's Qt adapter of it). Edits, frames and
the timer may come on different threads (they do in the notebook), so the scheduler's state is
guarded by a lock; in the app they all come on the GUI thread and the lock is never contended.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from typing import Any, Protocol

from volvis.document import Document
from volvis.model.settings import RenderSettings
from volvis.model.volume import Volume
from volvis.render import RenderResult
from volvis.render.budget import FrameBudget, FramePass
from volvis.render.frame_queue import FrameRequest

#: Default idle time before the full-resolution frame, seconds (specification §2.1.5).
IDLE_DELAY_S = 1.0


class Countdown(Protocol):
    """What the scheduler needs of its idle timer: a restartable single-shot countdown that
    calls back ``delay_s`` seconds after the last :meth:`start`, unless stopped first."""

    delay_s: float
    """Seconds from :meth:`start` to the call."""

    @property
    def active(self) -> bool:
        """Whether the call is due."""
        ...

    def start(self) -> None:
        """(Re)start the countdown."""
        ...

    def stop(self) -> None:
        """Cancel the countdown."""
        ...


class Connectable(Protocol):
    """A signal the scheduler connects to (a psygnal or a Qt signal instance)."""

    def connect(self, slot: Callable[..., Any]) -> Any:
        """Call ``slot`` on every emission."""
        ...


class Worker(Protocol):
    """What the scheduler needs of a render worker."""

    preparing: Connectable
    """``FrameRequest``: a frame starts whose kernel must first be loaded or compiled."""
    frame_ready: Connectable
    """``(RenderResult, FrameRequest)``: a frame finished."""

    def request_passes(self, volume: Volume, passes: Sequence[FramePass]) -> list[FrameRequest]:
        """Render these frames next, replacing what was asked before."""
        ...


class FrameScheduler:
    """Turns document changes into render requests.

    A continuous edit (a drag, a slider, the wheel) asks for the frame the budget plans
    (:meth:`FrameBudget.plan`) and restarts the idle timer; when the timer runs out, the budget's
    refinement passes are rendered, coarse to full. A discrete edit (a menu, a control, undo,
    opening a file) asks for the refinement passes at once. Every frame rendered without a
    kernel compile teaches the budget its cost; opening a volume resets it.

    Parameters
    ----------
    document
        The document whose settings are shown.
    worker
        The worker that renders the requests.
    idle_timer
        ``idle_timer(callback) -> Countdown``: makes the idle timer that calls ``callback``.
    budget
        The frame-time budget (a new one unless given).
    """

    def __init__(
        self,
        document: Document,
        worker: Worker,
        idle_timer: Callable[[Callable[[], None]], Countdown],
        budget: FrameBudget | None = None,
    ) -> None:
        self._document = document
        self._worker = worker
        self.budget = budget if budget is not None else FrameBudget()
        """The frame-time budget (its ``target_ms`` is the frame time aimed at while editing)."""
        self._lock = threading.RLock()
        self._compiled: set[int] = set()
        self._on_screen: RenderSettings | None = None
        self._idle = idle_timer(self.render_full)
        document.settings_changed.connect(self._on_settings_changed)
        document.volume_changed.connect(self._on_volume_changed)
        worker.preparing.connect(self._on_preparing)
        worker.frame_ready.connect(self._on_frame)

    @property
    def idle_delay_s(self) -> float:
        """Seconds without an edit before the full frame."""
        return self._idle.delay_s

    @idle_delay_s.setter
    def idle_delay_s(self, value: float) -> None:
        self._idle.delay_s = max(0.0, float(value))

    @property
    def waiting_for_idle(self) -> bool:
        """Whether a full frame is due when the idle timer runs out."""
        return self._idle.active

    def render_full(self) -> None:
        """Ask for the current snapshot's refinement passes, ending with the full frame, now."""
        self._idle.stop()
        volume = self._document.volume
        if volume is None:
            return
        with self._lock:
            passes = self.budget.refinement(self._document.settings, self._on_screen)
            self._worker.request_passes(volume, passes)

    def render_interactive(self) -> None:
        """Ask for the budget's frame now and the refinement passes after the idle delay."""
        volume = self._document.volume
        if volume is None:
            return
        with self._lock:
            frame = self.budget.plan(self._document.settings)
            if frame.interactive:
                self._worker.request_passes(volume, [frame])
        if not frame.interactive:
            self.render_full()
            return
        self._idle.start()

    def close(self) -> None:
        """Stop the idle timer (the worker is shut down by its owner)."""
        self._idle.stop()

    def _on_volume_changed(self, _volume: object) -> None:
        with self._lock:
            self.budget.reset()

    def _on_preparing(self, request: FrameRequest) -> None:
        with self._lock:
            self._compiled.add(request.serial)

    def _on_frame(self, result: RenderResult, request: FrameRequest) -> None:
        with self._lock:
            compiled = request.serial in self._compiled
            self._compiled = {serial for serial in self._compiled if serial > request.serial}
            self._on_screen = request.settings if request.interactive else None
            if not compiled and request.volume is self._document.volume:
                self.budget.observe(result)

    def _on_settings_changed(self, _settings: RenderSettings, continuous: bool) -> None:
        if continuous:
            self.render_interactive()
        else:
            self.render_full()
