"""When to render what in the app: :class:`FrameScheduler`, the shared policy of
:mod:`volvis.scheduler` with its idle pause on a Qt timer, so every edit, frame and refinement
is handled on the GUI thread."""

from __future__ import annotations

from collections.abc import Callable

from PySide6.QtCore import QObject, QTimer

from volvis import scheduler
from volvis.document import Document
from volvis.gui.render_worker import RenderWorker
from volvis.render.budget import FrameBudget

#: Default idle time before the full-resolution frame, milliseconds (specification §2.1.5).
IDLE_DELAY_MS = round(1000 * scheduler.IDLE_DELAY_S)


class QtIdleTimer:
    """The scheduler's idle timer (a :class:`volvis.scheduler.Countdown`) on a single-shot
    :class:`QTimer`: ``callback`` runs on the GUI thread ``delay_ms`` after the last start.

    Parameters
    ----------
    delay_ms
        The countdown, milliseconds.
    callback
        Called on the GUI thread when the countdown runs out.
    parent
        The QTimer's parent.
    """

    def __init__(
        self, delay_ms: int, callback: Callable[[], None], parent: QObject | None = None
    ) -> None:
        self._timer = QTimer(parent)
        self._timer.setSingleShot(True)
        self._timer.setInterval(delay_ms)
        self._timer.timeout.connect(callback)

    @property
    def delay_s(self) -> float:
        """Seconds from :meth:`start` to the call."""
        return self._timer.interval() / 1000

    @delay_s.setter
    def delay_s(self, value: float) -> None:
        self._timer.setInterval(round(1000 * value))

    @property
    def active(self) -> bool:
        """Whether the call is due."""
        return self._timer.isActive()

    def start(self) -> None:
        """(Re)start the countdown."""
        self._timer.start()

    def stop(self) -> None:
        """Cancel the countdown."""
        self._timer.stop()


class FrameScheduler(scheduler.FrameScheduler, QObject):
    """Turns document changes into render requests (:class:`volvis.scheduler.FrameScheduler`)
    with the idle pause on a Qt timer.

    It is a QObject so that Qt delivers the worker's signals and the timer's to it on the GUI
    thread and drops them once it is deleted.

    Parameters
    ----------
    document, budget
        As for :class:`volvis.scheduler.FrameScheduler` (the budget's ``target_ms`` is the
        app's preference).
    worker
        The app's worker.
    idle_delay_ms
        Milliseconds without input before the full frame.
    parent
        The Qt parent.
    """

    def __init__(
        self,
        document: Document,
        worker: RenderWorker,
        idle_delay_ms: int = IDLE_DELAY_MS,
        budget: FrameBudget | None = None,
        parent: QObject | None = None,
    ) -> None:
        QObject.__init__(self, parent)
        scheduler.FrameScheduler.__init__(
            self, document, worker, lambda due: QtIdleTimer(idle_delay_ms, due, self), budget
        )

    @property
    def idle_delay_ms(self) -> int:
        """Milliseconds without input before the full frame."""
        return round(1000 * self.idle_delay_s)

    @idle_delay_ms.setter
    def idle_delay_ms(self, value: int) -> None:
        self.idle_delay_s = max(0, int(value)) / 1000
