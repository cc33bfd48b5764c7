"""The app's render worker: :class:`RenderWorker`, a Qt face on
:class:`volvis.render.frame_queue.FrameWorker`.

The toolkit-free worker (shared with the notebook) renders the latest requested snapshot on its
own thread and holds the rules: the newest request wins, an interactive frame in flight is kept
when the next request is interactive too, ``preparing`` and ``preview_ready`` while a kernel
compiles. This adapter owns one and re-emits its signals as Qt signals; they are emitted on the
worker thread, so Qt delivers them queued to receivers in the GUI thread.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial
from typing import Any

from PySide6.QtCore import QObject, Signal

from volvis.model.settings import RenderSettings
from volvis.model.volume import Volume
from volvis.render import kernel_ready, render
from volvis.render.budget import FramePass
from volvis.render.frame_queue import (
    FrameRequest,
    FrameWorker,
    PrepareFunction,
    PreviewFunction,
    ReadyFunction,
    RenderFunction,
)

#: The :class:`FrameWorker` signals a :class:`RenderWorker` re-emits as Qt signals.
_FORWARDED = ("frame_ready", "frame_failed", "progressed", "preparing", "preview_ready")


class RenderWorker(QObject):
    """Renders requests one at a time on its own thread; results arrive as Qt signals.

    Its signals (``_FORWARDED``) are those of :class:`~volvis.render.frame_queue.FrameWorker`,
    as Qt signals.

    Parameters
    ----------
    render_function, ready_function, prepare_function, preview_function
        Those of :class:`~volvis.render.frame_queue.FrameWorker`.
    parent
        The Qt parent.
    """

    # Each re-emits the FrameWorker signal of its name, with the same arguments.
    frame_ready = Signal(object, object)
    frame_failed = Signal(object, str)
    progressed = Signal(object, float)
    preparing = Signal(object)
    preview_ready = Signal(object, object)

    def __init__(
        self,
        render_function: RenderFunction = render,
        parent: QObject | None = None,
        ready_function: ReadyFunction = kernel_ready,
        prepare_function: PrepareFunction | None = None,
        preview_function: PreviewFunction | None = None,
    ) -> None:
        super().__init__(parent)
        self._render_here = render_function
        self.core = FrameWorker(render_function, ready_function, prepare_function, preview_function)
        """The toolkit-free worker that renders (its signals come on the worker thread)."""
        for name in _FORWARDED:
            getattr(self.core, name).connect(getattr(self, name).emit)

    @property
    def idle(self) -> bool:
        """Whether nothing is rendering or waiting to render."""
        return self.core.idle

    def request(
        self, volume: Volume, settings: RenderSettings, interactive: bool = False
    ) -> FrameRequest:
        """Render this snapshot next; see :meth:`FrameWorker.request`."""
        return self.core.request(volume, settings, interactive)

    def request_passes(self, volume: Volume, passes: Sequence[FramePass]) -> list[FrameRequest]:
        """Render these frames in order next; see :meth:`FrameWorker.request_passes`."""
        return self.core.request_passes(volume, passes)

    def render_on(self, client: Any) -> None:
        """Cast the next full frames on the Dask cluster of ``client`` (a
        ``distributed.Client``; None: here again)."""
        here = self._render_here
        self.core.render_function = here if client is None else partial(here, cluster=client)

    def cancel(self) -> None:
        """Drop the pending requests and cancel the frame in flight."""
        self.core.cancel()

    def shutdown(self, timeout_s: float = 5.0) -> None:
        """Stop the worker thread (cancelling any frame) and wait for it."""
        self.core.shutdown(timeout_s)
