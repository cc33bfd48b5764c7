"""The value probe in the app: what the pixel under the pointer shows, read as it moves.

The render view reports the pixel under the pointer; the reader probes it
(:func:`volvis.render.probe.probe`, about a millisecond on the UI thread) at most once per
:data:`PROBE_INTERVAL_MS`, always for the latest position, and says what it found in words for
the status bar. Leaving the view, dragging or another volume clear it.
"""

from __future__ import annotations

from PySide6.QtCore import QObject, QTimer, Signal

from volvis.document import Document
from volvis.gui.plot import format_value, value_unit
from volvis.gui.render_view import RenderView
from volvis.model.volume import Volume
from volvis.render.probe import Probe, probe

#: Least time between two probes (the pointer's positions in between are skipped).
PROBE_INTERVAL_MS = 15
#: How the status bar names each kind of probed sample (``Probe.what``).
WHAT_TEXTS = {
    "first visible": "First visible sample",
    "surface": "Surface",
    "maximum": "Maximum",
    "minimum": "Minimum",
    "mean": "Mean along the ray",
    "slice": "Slice",
}
NOTHING_TEXT = "Nothing visible under the pointer"


def probe_text(result: Probe | None, volume: Volume) -> str:
    """The probe in words: ``"Surface: 128 HU at (12.5, −3.0, 40.2) mm, |∇f| 26.7"``."""
    if result is None:
        return NOTHING_TEXT
    unit = value_unit(volume)
    text = f"{WHAT_TEXTS[result.what]}: {format_value(result.value)}{' ' + unit if unit else ''}"
    if result.position is not None:
        place = ", ".join(f"{c:.1f}" for c in result.position)
        text += f" at ({place}) {volume.length_unit}"
    if result.gradient_magnitude is not None:
        text += f", |∇f| {format_value(result.gradient_magnitude)}"
    return text


class ProbeReader(QObject):
    """Probes the pixel under the pointer of a render view.

    Parameters
    ----------
    document
        Whose volume and settings the frame shows.
    view
        The render view whose ``hovered`` pixels are probed.
    """

    probed = Signal(object, str)
    """A probe (None: nothing visible, or no pixel under the pointer) and its text ("" when
    the pointer is off the frame)."""

    def __init__(self, document: Document, view: RenderView, parent: QObject | None = None):
        super().__init__(parent)
        self._document = document
        self._pixel: tuple[int, int] | None = None
        self._pending = False
        self._timer = QTimer(self)
        self._timer.setSingleShot(True)
        self._timer.setInterval(PROBE_INTERVAL_MS)
        self._timer.timeout.connect(lambda: self._read() if self._pending else None)
        view.hovered.connect(self._on_hovered)
        document.volume_changed.connect(lambda _volume: self._on_hovered(None))

    def _on_hovered(self, pixel: tuple[int, int] | None) -> None:
        self._pixel = pixel
        if pixel is None:
            self._timer.stop()
            self._pending = False
            self.probed.emit(None, "")
        elif self._timer.isActive():
            self._pending = True
        else:
            self._read()

    def _read(self) -> None:
        """Probe the latest pixel, then wait ``PROBE_INTERVAL_MS`` before the next probe."""
        self._pending = False
        volume, pixel = self._document.volume, self._pixel
        if volume is None or pixel is None:
            return
        result = probe(volume, self._document.settings, *pixel)
        self.probed.emit(result, probe_text(result, volume))
        self._timer.start()
