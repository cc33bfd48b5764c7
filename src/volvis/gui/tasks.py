"""Long jobs (reading a volume, computing its gradients, exporting an image) off the UI thread.

A job is a function of a :class:`Task` handle, run on a Python thread. It reports progress
through the handle and calls :meth:`Task.check` (or passes the handle's ``cancelled`` to a
library) so that Cancel stops it. Its result or error comes back on the UI thread. A new job
cancels the one running on the same runner: only the latest one's outcome is delivered. The
window keeps one runner for opening and one for exporting, so neither cancels the other.
"""

from __future__ import annotations

import contextvars
import threading
from collections.abc import Callable
from typing import Any

from PySide6.QtCore import QObject, Signal, Slot


class TaskCancelled(Exception):
    """Raised inside a job when the user cancelled it."""


class Task:
    """The handle a job uses to report progress and to learn that it was cancelled."""

    def __init__(self, serial: int, report: Callable[[int, object, str], None]) -> None:
        self.serial = serial
        self._report = report
        self._cancel = threading.Event()

    @property
    def cancelled(self) -> bool:
        """Whether the user asked the job to stop."""
        return self._cancel.is_set()

    def cancel(self) -> None:
        """Ask the job to stop."""
        self._cancel.set()

    def check(self) -> None:
        """Raise :class:`TaskCancelled` if the job was cancelled."""
        if self._cancel.is_set():
            raise TaskCancelled

    def progress(self, fraction: float | None, text: str = "") -> None:
        """Report the fraction done (None: unknown) and what is being done; checks for cancel."""
        self.check()
        self._report(self.serial, fraction, text)


class TaskRunner(QObject):
    """Runs one job at a time on a worker thread and reports on the UI thread."""

    started = Signal(str)
    """A job started; the argument is its label."""
    progressed = Signal(object, str)
    """Progress of the running job: ``(fraction or None, text)``."""
    ended = Signal()
    """The running job ended (finished, failed or cancelled)."""
    _outcome = Signal(int, object, object)
    _progress = Signal(int, object, str)

    def __init__(self, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._serial = 0
        self._task: Task | None = None
        self._callbacks: tuple[Callable[[Any], None], Callable[[BaseException], None]] | None = None
        self._threads: list[threading.Thread] = []
        self._outcome.connect(self._deliver)
        self._progress.connect(self._forward_progress)

    @property
    def busy(self) -> bool:
        """Whether a job is running."""
        return self._task is not None

    def run(
        self,
        label: str,
        job: Callable[[Task], Any],
        on_done: Callable[[Any], None],
        on_error: Callable[[BaseException], None],
    ) -> Task:
        """Start ``job``, cancelling the running one; the callbacks run on the UI thread."""
        self.cancel()
        self._serial += 1
        task = Task(self._serial, self._progress.emit)
        self._task = task
        self._callbacks = (on_done, on_error)
        context = contextvars.copy_context()  # e.g. the memory budget `volvis gui` was given
        thread = threading.Thread(
            target=context.run, args=(self._work, task, job), name=f"volvis-{label}", daemon=True
        )
        self._threads = [t for t in self._threads if t.is_alive()] + [thread]
        self.started.emit(label)
        thread.start()
        return task

    def cancel(self) -> None:
        """Cancel the running job; its outcome is dropped."""
        if self._task is not None:
            self._task.cancel()
            self._task = None
            self._callbacks = None
            self.ended.emit()

    def wait(self, timeout_s: float = 5.0) -> None:
        """Wait for the worker threads to end (for shutdown and tests)."""
        for thread in self._threads:
            thread.join(timeout_s)

    def _work(self, task: Task, job: Callable[[Task], Any]) -> None:
        try:
            result = job(task)
        except TaskCancelled:
            return
        except BaseException as error:
            self._outcome.emit(task.serial, None, error)
        else:
            self._outcome.emit(task.serial, result, None)

    @Slot(int, object, object)
    def _deliver(self, serial: int, result: object, error: object) -> None:
        if self._task is None or serial != self._task.serial or self._callbacks is None:
            return
        on_done, on_error = self._callbacks
        self._task = None
        self._callbacks = None
        self.ended.emit()
        if error is not None:
            on_error(error)  # type: ignore[arg-type]
        else:
            on_done(result)

    @Slot(int, object, str)
    def _forward_progress(self, serial: int, fraction: object, text: str) -> None:
        if self._task is not None and serial == self._task.serial:
            self.progressed.emit(fraction, text)
