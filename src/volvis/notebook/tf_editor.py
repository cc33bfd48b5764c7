"""The 1-D transfer function editor beside the view: a small remote-frame-buffer canvas.

It shows the opacity curve over the histogram (:func:`volvis.notebook.tf_curve.draw_curve`) and
edits the document's ``tf1d``: drag a point to move it (value and opacity), double click on the
curve's plot to add a point, double click on a point to remove it. A drag's edits share one
coalesce key, so they are one undo step and render as interactive frames, as in the app.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from jupyter_rfb import RemoteFrameBuffer

from volvis.document import Document
from volvis.model.transfer import TransferFunction1D
from volvis.notebook.tf_curve import CurveAxes, added, draw_curve, moved, point_at, removed

#: Coalesce key of a point's drag.
TF_DRAG_KEY = "tf1d.drag"
#: Default size of the editor, CSS pixels.
EDITOR_SIZE_PX = (300, 150)
#: Histogram bins drawn behind the curve.
HISTOGRAM_BINS = 128


class TransferFunctionEditor(RemoteFrameBuffer):
    """Edits ``document``'s 1-D transfer function with the pointer.

    Parameters
    ----------
    document
        The document whose ``tf1d`` is edited; it must have a volume.
    size_px
        ``(width, height)`` in CSS pixels.
    """

    def __init__(self, document: Document, size_px: tuple[int, int] = EDITOR_SIZE_PX) -> None:
        width, height = size_px
        super().__init__(css_width=f"{width}px", css_height=f"{height}px", resizable=False)
        if document.volume is None:
            raise ValueError("the transfer function editor needs a document with a volume")
        self._document = document
        self._size_px = (float(width), float(height))
        self._counts = document.volume.histogram(HISTOGRAM_BINS)[0]
        self._dragged: int | None = None
        document.tf1d_changed.connect(self._on_changed)
        document.volume_changed.connect(self._on_volume)

    @property
    def axes(self) -> CurveAxes:
        """The pixel mapping of the editor at its size now."""
        low, high = self._document.volume.value_range
        return CurveAxes(low, high, *self._size_px)

    def picture(self) -> np.ndarray:
        """The editor's picture, uint8 ``(H, W, 3)``."""
        return draw_curve(self._document.settings.tf1d, self._counts, self.axes, self._dragged)

    def get_frame(self) -> np.ndarray:
        """The picture for jupyter_rfb's next draw."""
        return self.picture()

    def handle_event(self, event: Mapping[str, Any]) -> None:
        """Apply one jupyter_rfb event (see the module docstring)."""
        kind = event.get("type", event.get("event_type"))
        if kind == "resize":
            self._size_px = (float(event["width"]), float(event["height"]))
            self.request_draw()
        elif kind == "pointer_down" and event.get("button") == 1:
            self._press(float(event["x"]), float(event["y"]))
        elif kind == "pointer_move" and self._dragged is not None:
            self._drag(float(event["x"]), float(event["y"]))
        elif kind == "pointer_up" and self._dragged is not None:
            self._dragged = None
            self._document.end_gesture()
            self.request_draw()
        elif kind == "double_click":
            self._double_click(float(event["x"]), float(event["y"]))

    def _press(self, x: float, y: float) -> None:
        self._dragged = point_at(self._document.settings.tf1d, self.axes, x, y)
        self.request_draw()

    def _drag(self, x: float, y: float) -> None:
        value, opacity = self.axes.from_pixels(x, y)
        function = moved(self._document.settings.tf1d, self._dragged, value, opacity)
        self._document.update(tf1d=function, coalesce=TF_DRAG_KEY)

    def _double_click(self, x: float, y: float) -> None:
        function: TransferFunction1D = self._document.settings.tf1d
        index = point_at(function, self.axes, x, y)
        self._dragged = None
        if index is None:
            self._document.update(tf1d=added(function, *self.axes.from_pixels(x, y)))
        else:
            self._document.update(tf1d=removed(function, index))

    def _on_changed(self, _function: TransferFunction1D) -> None:
        self.request_draw()

    def _on_volume(self, volume: Any) -> None:
        self._counts = volume.histogram(HISTOGRAM_BINS)[0]
        self.request_draw()
