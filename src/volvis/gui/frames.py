"""When to render what: interactive frames while the user edits, one full frame once idle."""

from __future__ import annotations

from PySide6.QtCore import QObject, QTimer

from volvis.document import Document
from volvis.gui.render_worker import RenderWorker
from volvis.model.settings import RenderSettings

#: Default idle time before the full-resolution frame, milliseconds (specification §2.1.5).
IDLE_DELAY_MS = 1000


class FrameScheduler(QObject):
    """Turns document changes into render requests.

    A continuous edit (a drag, a slider, a spin box, the wheel) asks for an interactive frame
    and restarts the idle timer; when the timer runs out, one full frame is rendered. A
    discrete edit (a menu, a combo box, undo, opening a file) asks for a full frame at once.
    """

    def __init__(
        self,
        document: Document,
        worker: RenderWorker,
        idle_delay_ms: int = IDLE_DELAY_MS,
        parent: QObject | None = None,
    ) -> None:
        super().__init__(parent)
        self._document = document
        self._worker = worker
        self._idle = QTimer(self)
        self._idle.setSingleShot(True)
        self._idle.setInterval(idle_delay_ms)
        self._idle.timeout.connect(self.render_full)
        document.settings_changed.connect(self._on_settings_changed)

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
        """Ask for a full-resolution frame of the current snapshot now."""
        self._idle.stop()
        if self._document.volume is not None:
            self._worker.request(self._document.volume, self._document.settings, interactive=False)

    def render_interactive(self) -> None:
        """Ask for an interactive frame now and a full one after the idle delay."""
        volume = self._document.volume
        if volume is None:
            return
        settings = self._document.settings
        if settings.sampling.interactive_factor == 1:
            self.render_full()
            return
        self._worker.request(volume, settings, interactive=True)
        self._idle.start()

    def _on_settings_changed(self, _settings: RenderSettings, continuous: bool) -> None:
        if continuous:
            self.render_interactive()
        else:
            self.render_full()
