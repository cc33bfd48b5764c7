"""When to render what: frames within the frame-time budget while the user edits, then coarse to
full frames once idle."""

from __future__ import annotations

from PySide6.QtCore import QObject, QTimer

from volvis.document import Document
from volvis.gui.render_worker import FrameRequest, RenderWorker
from volvis.model.settings import RenderSettings
from volvis.render import RenderResult
from volvis.render.budget import FrameBudget

#: Default idle time before the full-resolution frame, milliseconds (specification §2.1.5).
IDLE_DELAY_MS = 1000


class FrameScheduler(QObject):
    """Turns document changes into render requests.

    A continuous edit (a drag, a slider, a spin box, the wheel) asks for the frame the budget
    plans (:meth:`FrameBudget.plan`) and restarts the idle timer; when the timer runs out, the
    budget's refinement passes are rendered, coarse to full. A discrete edit (a menu, a combo
    box, undo, opening a file) asks for the refinement passes at once. Every frame rendered
    without a kernel compile teaches the budget its cost; opening a volume resets it.
    """

    def __init__(
        self,
        document: Document,
        worker: RenderWorker,
        idle_delay_ms: int = IDLE_DELAY_MS,
        budget: FrameBudget | None = None,
        parent: QObject | None = None,
    ) -> None:
        super().__init__(parent)
        self._document = document
        self._worker = worker
        self.budget = budget if budget is not None else FrameBudget()
        """The frame-time budget (its ``target_ms`` is the app's preference)."""
        self._compiled: set[int] = set()
        self._on_screen: RenderSettings | None = None
        self._idle = QTimer(self)
        self._idle.setSingleShot(True)
        self._idle.setInterval(idle_delay_ms)
        self._idle.timeout.connect(self.render_full)
        document.settings_changed.connect(self._on_settings_changed)
        document.volume_changed.connect(lambda _volume: self.budget.reset())
        worker.preparing.connect(self._on_preparing)
        worker.frame_ready.connect(self._on_frame)

    @property
    def idle_delay_ms(self) -> int:
        """Milliseconds without input before the full frame."""
        return self._idle.interval()

    @idle_delay_ms.setter
    def idle_delay_ms(self, value: int) -> None:
        self._idle.setInterval(max(0, int(value)))

    @property
    def waiting_for_idle(self) -> bool:
        """Whether a full frame is due when the idle timer runs out."""
        return self._idle.isActive()

    def render_full(self) -> None:
        """Ask for the current snapshot's refinement passes, ending with the full frame, now."""
        self._idle.stop()
        if self._document.volume is not None:
            passes = self.budget.refinement(self._document.settings, self._on_screen)
            self._worker.request_passes(self._document.volume, passes)

    def render_interactive(self) -> None:
        """Ask for the budget's frame now and the refinement passes after the idle delay."""
        volume = self._document.volume
        if volume is None:
            return
        frame = self.budget.plan(self._document.settings)
        if not frame.interactive:
            self.render_full()
            return
        self._worker.request_passes(volume, [frame])
        self._idle.start()

    def _on_preparing(self, request: FrameRequest) -> None:
        self._compiled.add(request.serial)

    def _on_frame(self, result: RenderResult, request: FrameRequest) -> None:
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
