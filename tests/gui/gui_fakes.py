"""A render function the tests control: it can block until released, records cancels and
reports the frame time a test gives it."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from volvis.render import RenderCancelled


@dataclass
class FakeResult:
    """What the worker hands on: the settings, the block size, the cost and a blank image."""

    settings: object
    interactive_factor: int
    elapsed_s: float = 0.001
    samples: int = 0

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

    def __call__(self, volume, settings, *, progress=None, cancel=None, interactive=False):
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
