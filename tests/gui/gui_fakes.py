"""Stand-ins the GUI tests control: a render function that can block until released, records
cancels and reports the frame time a test gives it; a job that waits the same way; message
boxes that record what they showed and answer questions; a comparison of settings that ignores
the image size, which follows the window."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from PySide6.QtWidgets import QMessageBox

from volvis.render import RenderCancelled


@dataclass
class FakeResult:
    """What the worker hands on: the settings, the block size, the cost, the level of detail,
    where it was cast (here) and a blank image."""

    settings: object
    interactive_factor: int
    elapsed_s: float = 0.001
    samples: int = 0
    level: int = 0
    cluster: object = None
    bricks: object = None

    def rgba8(self) -> np.ndarray:
        image = self.settings.image
        return np.full((image.height, image.width, 4), 255, np.uint8)


class ControlledRender:
    """Renders instantly, or (with ``hold``) waits until ``release`` is set or it is cancelled.

    ``cost_s(settings, k)`` is the ``elapsed_s`` each frame reports (1 ms unless given).
    """

    def __init__(
        self, hold: bool = False, cost_s: Callable[[object, int], float] | None = None
    ) -> None:
        self.hold = hold
        self.cost_s = cost_s if cost_s is not None else lambda _settings, _k: 0.001
        self.started = threading.Event()
        self.release = threading.Event()
        self.calls: list[tuple[object, bool]] = []
        self.cancelled: list[object] = []

    def __call__(
        self, volume, settings, *, progress=None, cancel=None, interactive=False, cluster=None
    ):
        self.calls.append((settings, interactive))
        self.started.set()
        while self.hold and not self.release.is_set():
            if cancel is not None and cancel():
                self.cancelled.append(settings)
                raise RenderCancelled("cancelled")
            time.sleep(0.001)
        if progress is not None:
            progress(1.0)
        k = settings.sampling.interactive_factor if interactive else 1
        return FakeResult(settings, k, self.cost_s(settings, k))


class HeldJob:
    """Wraps a task job ``job(*args, task, **options)``: waits until ``release`` is set
    (checking for cancel), then runs ``job``. ``tasks`` holds the task of each call."""

    def __init__(self, job: Callable[..., object]) -> None:
        self.job = job
        self.started = threading.Event()
        self.release = threading.Event()
        self.tasks: list[object] = []

    def __call__(self, *args, **options):
        task = args[-1]
        self.tasks.append(task)
        self.started.set()
        while not self.release.wait(0.001):
            task.check()
        return self.job(*args, **options)


class Answers:
    """Stands in for the message boxes: records what was shown and answers questions."""

    def __init__(self) -> None:
        self.errors: list[tuple[str, str]] = []
        self.warnings: list[tuple[str, str]] = []
        self.questions = 0
        self.answer = QMessageBox.StandardButton.Discard

    def critical(self, _parent, title, text, *args, **kwargs):
        self.errors.append((title, text))
        return QMessageBox.StandardButton.Ok

    def warning(self, _parent, title, text, *args, **kwargs):
        self.warnings.append((title, text))
        return QMessageBox.StandardButton.Ok

    def question(self, *args, **kwargs):
        self.questions += 1
        return self.answer

    def install(self, monkeypatch) -> Answers:
        """Put this recorder in place of ``QMessageBox.critical``, ``warning`` and ``question``."""
        for name in ("critical", "warning", "question"):
            monkeypatch.setattr(QMessageBox, name, getattr(self, name))
        return self


def same_but_size(first, second) -> bool:
    """Whether two ``RenderSettings`` agree except for the image size (it follows the window)."""
    return first.model_copy(update={"image": second.image}) == second


def drop_file(window, path) -> None:
    """Drop the file ``path`` on ``window`` as a file manager would."""
    from PySide6.QtCore import QMimeData, QPointF, Qt, QUrl
    from PySide6.QtGui import QDropEvent

    mime = QMimeData()
    mime.setUrls([QUrl.fromLocalFile(str(path))])
    event = QDropEvent(
        QPointF(10, 10),
        Qt.DropAction.CopyAction,
        mime,
        Qt.MouseButton.LeftButton,
        Qt.KeyboardModifier.NoModifier,
    )
    window.dropEvent(event)
