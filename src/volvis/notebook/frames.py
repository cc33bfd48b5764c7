"""When to render what in a notebook: :class:`FrameScheduler`, the shared policy of
:mod:`volvis.scheduler` with its idle pause on :class:`IdleTimer`, a :class:`threading.Timer`,
so the full frame comes while the kernel waits for the next message."""

from __future__ import annotations

import threading
from collections.abc import Callable

from volvis import scheduler
from volvis.document import Document
from volvis.render.budget import FrameBudget
from volvis.render.frame_queue import FrameWorker


class IdleTimer:
    """A restartable single-shot timer (a :class:`volvis.scheduler.Countdown`): ``callback``
    runs on a thread of its own ``delay_s`` after the last :meth:`start`, unless stopped first.

    Parameters
    ----------
    delay_s
        Seconds from :meth:`start` to the call.
    callback
        What runs when the countdown ends.
    """

    def __init__(self, delay_s: float, callback: Callable[[], None]) -> None:
        self.delay_s = delay_s
        self._callback = callback
        self._lock = threading.Lock()
        self._timer: threading.Timer | None = None

    @property
    def active(self) -> bool:
        """Whether the callback is due."""
        with self._lock:
            return self._timer is not None

    def start(self) -> None:
        """(Re)start the countdown."""
        with self._lock:
            if self._timer is not None:
                self._timer.cancel()
            self._timer = threading.Timer(max(self.delay_s, 0.0), self._fire)
            self._timer.daemon = True
            self._timer.start()

    def stop(self) -> None:
        """Cancel the countdown (nothing happens when it was not running)."""
        with self._lock:
            if self._timer is not None:
                self._timer.cancel()
            self._timer = None

    def _fire(self) -> None:
        with self._lock:
            if self._timer is not threading.current_thread():
                return  # restarted or stopped meanwhile
            self._timer = None
        self._callback()


class FrameScheduler(scheduler.FrameScheduler):
    """Turns document changes into render requests (:class:`volvis.scheduler.FrameScheduler`)
    with the idle pause on an :class:`IdleTimer`. Document edits come on the kernel's thread,
    frames and the timer on their own; the shared scheduler's lock guards its state.

    Parameters
    ----------
    document, worker, budget
        As for :class:`volvis.scheduler.FrameScheduler` (the budget's ``target_ms`` is the
        frame time aimed at while dragging).
    idle_delay_s
        Seconds without an edit before the full frame.
    """

    def __init__(
        self,
        document: Document,
        worker: FrameWorker,
        idle_delay_s: float = scheduler.IDLE_DELAY_S,
        budget: FrameBudget | None = None,
    ) -> None:
        super().__init__(document, worker, lambda due: IdleTimer(idle_delay_s, due), budget)
