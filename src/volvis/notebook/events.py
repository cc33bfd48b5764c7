"""The view's pointer events (jupyter_rfb's event dicts) as camera edits of the document.

The gestures are the desktop app's (``volvis.gui.render_view``): a left drag turns the volume with
the trackball (:class:`~volvis.interaction.Trackball`), a right or middle drag pans it, the wheel
zooms and a double click resets the camera. A drag's edits share one coalesce key, so the
document merges them into one undo step and the scheduler renders them as interactive frames;
a release ends the gesture. Nothing here imports a widget toolkit: an event is a plain dict with
jupyter_rfb's keys (``type``, ``x``, ``y`` in CSS pixels of the view, ``button``, ``dy``, …).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from volvis.document import Document
from volvis.interaction import DragMode, Trackball, Viewport, reset, zoomed

#: Coalesce keys of the camera's gestures (the app's).
DRAG_KEY = "camera.drag"
WHEEL_KEY = "camera.wheel"
#: What a drag with each jupyter_rfb button does to the camera (1 left, 2 right, 3 middle).
DRAG_BUTTONS: dict[int, DragMode] = {1: DragMode.ROTATE, 2: DragMode.PAN, 3: DragMode.PAN}
#: The left button, whose double click resets the camera.
LEFT_BUTTON = 1
#: Wheel distance of one notch, in CSS pixels: browsers scroll 100 pixels a notch, and
#: jupyter_rfb reports lines and pages in pixels too (16 and 600 per unit).
PIXELS_PER_NOTCH = 100.0
#: The view's pointer gestures in words, ``(gesture, effect)``, shown beside the view.
GESTURES: tuple[tuple[str, str], ...] = (
    ("Left drag", "Rotate the camera"),
    ("Right or middle drag", "Pan the camera"),
    ("Wheel", "Zoom in or out (click the view first)"),
    ("Double click", "Reset the camera"),
)


class ViewGestures:
    """Turns a view's pointer events into camera edits of ``document``.

    Parameters
    ----------
    document
        The document whose camera the gestures change.
    view_size_px
        The view's size in CSS pixels ``(width, height)`` (updated by :meth:`resize`); the
        rendered frame fills it.
    """

    def __init__(self, document: Document, view_size_px: tuple[float, float]) -> None:
        self._document = document
        self._width_px, self._height_px = view_size_px
        volume = document.volume
        self._trackball = Trackball(volume.diagonal if volume is not None else 1.0)
        document.volume_changed.connect(self._on_volume)

    @property
    def viewport(self) -> Viewport:
        """Where the frame is shown, in the events' pixels: the whole view."""
        return Viewport(0.0, 0.0, self._width_px, self._height_px)

    @property
    def dragging(self) -> bool:
        """Whether a drag is under way."""
        return self._trackball.active

    def resize(self, width_px: float, height_px: float) -> None:
        """The view is now ``width_px × height_px`` CSS pixels."""
        self._width_px, self._height_px = float(width_px), float(height_px)

    def handle(self, event: Mapping[str, Any]) -> bool:
        """Apply one event; returns whether it was a camera gesture."""
        if self._document.volume is None:
            return False
        handler = {
            "pointer_down": self._press,
            "pointer_move": self._move,
            "pointer_up": self._release,
            "double_click": self._double_click,
            "wheel": self._wheel,
        }.get(str(event.get("type", event.get("event_type", ""))))
        return False if handler is None else handler(event)

    def _on_volume(self, volume: Any) -> None:
        self._trackball = Trackball(volume.diagonal)

    def _press(self, event: Mapping[str, Any]) -> bool:
        mode = DRAG_BUTTONS.get(int(event.get("button", 0)))
        if mode is None:
            return False
        camera = self._document.settings.camera
        self._trackball.press(float(event["x"]), float(event["y"]), camera, self.viewport, mode)
        return True

    def _move(self, event: Mapping[str, Any]) -> bool:
        if not self._trackball.active:
            return False
        camera = self._trackball.drag(float(event["x"]), float(event["y"]))
        self._document.update(camera=camera, coalesce=DRAG_KEY)
        return True

    def _release(self, _event: Mapping[str, Any]) -> bool:
        if not self._trackball.active:
            return False
        self._trackball.release()
        self._document.end_gesture()
        # The drag's frames were interactive: the full frame follows the idle pause, as in the
        # app (the scheduler's timer was restarted by the last move).
        return True

    def _double_click(self, event: Mapping[str, Any]) -> bool:
        if int(event.get("button", LEFT_BUTTON)) != LEFT_BUTTON:
            return False
        self._trackball.release()
        self._document.update(camera=reset(self._document.settings.camera))
        return True

    def _wheel(self, event: Mapping[str, Any]) -> bool:
        steps = -float(event.get("dy", 0.0)) / PIXELS_PER_NOTCH
        if steps:
            camera = zoomed(self._document.settings.camera, steps)
            self._document.update(camera=camera, coalesce=WHEEL_KEY)
        return True
