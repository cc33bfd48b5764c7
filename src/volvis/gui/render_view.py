"""The render view: paints the latest frame and turns pointer gestures into camera edits."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from PySide6.QtCore import QEvent, QPointF, QRectF, QSize, Qt, QTimer, Signal
from PySide6.QtGui import QImage, QMouseEvent, QPainter, QPaintEvent, QResizeEvent, QWheelEvent
from PySide6.QtWidgets import QSizePolicy, QWidget

from volvis.document import Document
from volvis.gui.clip_planes import (
    all_planes,
    drag_distance,
    moved_plane,
    outline_px,
    turned_normal,
    with_plane,
)
from volvis.gui.crop_box import (
    FaceHandle,
    ViewProjection,
    drawn_box,
    face_handles,
    flat_box,
    moved_face,
    nearest_handle,
    nested_box,
    top_index,
)
from volvis.gui.overlays import Overlay, paint_overlays, plane_outlines
from volvis.gui.widgets import section_with, to_qcolor
from volvis.interaction import DragMode, Trackball, Viewport, reset, zoomed
from volvis.interaction.slices import distance_to_segment
from volvis.model.camera import Camera
from volvis.model.settings import ClipPlane

#: Coalesce keys of the view's gestures (one undo step each).
DRAG_KEY = "camera.drag"
WHEEL_KEY = "camera.wheel"
FACE_KEY = "clip.face"
PLANE_MOVE_KEY, PLANE_TURN_KEY = "clip.planes.move", "clip.planes.turn"
#: A press this near a crop box face's handle (widget pixels) grabs the face.
HANDLE_GRAB_PX = 8.0
#: A click this near a plane's outline (widget pixels) selects the plane.
PLANE_PICK_PX = 6.0
#: A press and release of the left button at most this far apart (widget pixels) is a click.
CLICK_SLOP_PX = 3.0
#: The button and modifier that drag a crop box face instead of the camera.
FACE_BUTTON, FACE_MODIFIER = Qt.MouseButton.LeftButton, Qt.KeyboardModifier.ShiftModifier
#: The button that drags the selected clipping plane, and the modifiers that move it along its
#: normal or turn it (with exactly these modifiers held).
PLANE_BUTTON = Qt.MouseButton.LeftButton
PLANE_MOVE_MODIFIERS = Qt.KeyboardModifier.ControlModifier
PLANE_TURN_MODIFIERS = Qt.KeyboardModifier.ControlModifier | Qt.KeyboardModifier.ShiftModifier
#: Quiet time after the last resize (or change of pixel ratio) before :attr:`RenderView.resized`.
RESIZE_SETTLE_MS = 150
#: What a drag with each mouse button does to the camera.
DRAG_BUTTONS = {
    Qt.MouseButton.LeftButton: DragMode.ROTATE,
    Qt.MouseButton.RightButton: DragMode.PAN,
    Qt.MouseButton.MiddleButton: DragMode.PAN,
}
#: The view's pointer gestures in words, ``(gesture, effect)``, for Help ▸ Keyboard and mouse.
GESTURES: tuple[tuple[str, str], ...] = (
    *(
        (f"{button.name.removesuffix('Button')} drag", f"{mode.name.capitalize()} the camera")
        for button, mode in DRAG_BUTTONS.items()
    ),
    ("Shift+left drag on a face handle", "Move that face of the crop box"),
    ("Click on a plane's outline", "Select that clipping plane (or the cutting plane)"),
    ("Ctrl+left drag", "Move the selected clipping plane along its normal"),
    ("Ctrl+Shift+left drag", "Turn the selected clipping plane (a trackball of its own)"),
    ("Wheel", "Zoom in or out"),
    ("Double click", "Reset the camera"),
    ("Hover", "Read the position and value under the pointer (status bar)"),
)


def image_from_rgba(rgba: np.ndarray) -> QImage:
    """A QImage that owns a copy of a uint8 ``(H, W, 4)`` RGBA array."""
    pixels = np.ascontiguousarray(rgba, dtype=np.uint8)
    height, width, _ = pixels.shape
    return QImage(pixels.data, width, height, 4 * width, QImage.Format.Format_RGBA8888).copy()


def fit_rect(image_width: int, image_height: int, area: QRectF) -> QRectF:
    """The largest rectangle of the image's aspect ratio centred in ``area``."""
    scale = min(area.width() / max(image_width, 1), area.height() / max(image_height, 1))
    width, height = image_width * scale, image_height * scale
    return QRectF(
        area.left() + (area.width() - width) / 2.0,
        area.top() + (area.height() - height) / 2.0,
        width,
        height,
    )


@dataclass(frozen=True)
class PlaneDrag:
    """A drag of a clipping plane, from its press.

    Attributes
    ----------
    number
        The plane's number in ``all_planes`` (the clipping planes, then the cutting plane).
    plane
        The plane as it was at the press.
    pressed
        Where the press was, widget pixels.
    turn
        Whether the drag turns the plane (else it moves it along its normal).
    camera, viewport
        The camera and the trackball's viewport at the press.
    """

    number: int
    plane: ClipPlane
    pressed: QPointF
    turn: bool
    camera: Camera
    viewport: Viewport


class RenderView(QWidget):
    """Shows frames scaled to fit (aspect kept); left drag rotates, right/middle drag pans,
    the wheel zooms, a double click resets the camera, a Shift+left drag on a crop box
    face's handle moves that face, and a Ctrl+left (Ctrl+Shift+left) drag moves (turns) the
    selected clipping plane."""

    resized = Signal(int, int)
    """The view settled at a new size: ``(width, height)`` in device pixels."""
    hovered = Signal(object)
    """The pointer rests over image pixel ``(row, column)`` of the settings' image, or None
    (off the frame, gone from the view, or dragging)."""
    plane_clicked = Signal(int)
    """A click on plane ``number``'s outline (its number in ``all_planes``)."""

    def __init__(self, document: Document, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self._document = document
        self._settle = QTimer(self)
        self._settle.setSingleShot(True)
        self._settle.setInterval(RESIZE_SETTLE_MS)
        self._settle.timeout.connect(lambda: self.resized.emit(*self.size_px()))
        self._trackball = Trackball()
        self._pressed_at = QPointF()
        self._image: QImage | None = None
        self._interactive_frame = False
        self._overlays = set(Overlay)
        self._face_drag: tuple[FaceHandle, QPointF] | None = None
        self._plane_drag: PlaneDrag | None = None
        self._selected_plane: int | None = None
        self.setMouseTracking(True)
        self.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Expanding)
        self.setMinimumSize(200, 200)
        self.setFocusPolicy(Qt.FocusPolicy.StrongFocus)
        self.setCursor(Qt.CursorShape.OpenHandCursor)
        document.volume_changed.connect(self._on_volume)
        document.image_changed.connect(lambda _image: self.update())
        document.clip_changed.connect(lambda _clip: self.update())
        if document.volume is not None:
            self._on_volume(document.volume)

    def sizeHint(self) -> QSize:
        return QSize(720, 640)

    @property
    def image(self) -> QImage | None:
        """The frame shown last (None before the first)."""
        return self._image

    def show_frame(self, rgba: np.ndarray, interactive: bool = False) -> None:
        """Show a uint8 ``(H, W, 4)`` frame."""
        self._image = image_from_rgba(rgba)
        self._interactive_frame = interactive
        self.update()

    def clear(self) -> None:
        """Show no frame."""
        self._image = None
        self.update()

    def image_rect(self) -> QRectF:
        """Where the frame is drawn, in widget pixels."""
        if self._image is not None:
            width, height = self._image.width(), self._image.height()
        else:
            image = self._document.settings.image
            width, height = image.width, image.height
        return fit_rect(width, height, QRectF(self.rect()))

    def size_px(self) -> tuple[int, int]:
        """The view's size in device pixels (its size times the device pixel ratio)."""
        ratio = self.devicePixelRatioF()
        return max(1, round(self.width() * ratio)), max(1, round(self.height() * ratio))

    def pixel_at(self, position: QPointF) -> tuple[int, int] | None:
        """The image pixel ``(row, column)`` under a widget position, or None off the frame."""
        rect = self.image_rect()
        if self._document.volume is None or not rect.contains(position):
            return None
        image = self._document.settings.image
        row = int((position.y() - rect.top()) / rect.height() * image.height)
        column = int((position.x() - rect.left()) / rect.width() * image.width)
        return min(row, image.height - 1), min(column, image.width - 1)

    def image_position(self, position: QPointF) -> np.ndarray:
        """The image pixel position ``(row, column)`` of a widget position, fractional
        (integers at pixel centres), in the settings' image."""
        rect, image = self.image_rect(), self._document.settings.image
        return np.array(
            [
                (position.y() - rect.top()) / rect.height() * image.height - 0.5,
                (position.x() - rect.left()) / rect.width() * image.width - 0.5,
            ]
        )

    def face_handle_at(self, position: QPointF) -> FaceHandle | None:
        """The crop box face handle drawn under a widget position (within
        :data:`HANDLE_GRAB_PX`), or None: no box, outline hidden or no handle near."""
        volume, settings = self._document.volume, self._document.settings
        box = None if volume is None else drawn_box(settings.clip.box, volume)
        if box is None or Overlay.CROP_BOX not in self._overlays:
            return None
        image = settings.image
        projection = ViewProjection.of(volume, settings.camera, image.width, image.height)
        radius_px = HANDLE_GRAB_PX * image.width / self.image_rect().width()
        handles = face_handles(box, projection)
        return nearest_handle(handles, self.image_position(position), radius_px)

    @property
    def selected_plane(self) -> int | None:
        """The number in ``all_planes`` (the clipping planes, then the cutting plane) of the plane
        highlighted and dragged (None: none)."""
        planes = all_planes(self._document.settings.clip)
        selected = self._selected_plane
        return selected if selected is not None and selected < len(planes) else None

    def select_plane(self, number: int | None) -> None:
        """Highlight and drag plane ``number`` of ``all_planes`` from now on (None: none)."""
        self._selected_plane = number
        self.update()

    def overlay_shown(self, overlay: Overlay) -> bool:
        """Whether ``overlay`` is drawn over the frame."""
        return overlay in self._overlays

    def set_overlay(self, overlay: Overlay, shown: bool) -> None:
        """Draw ``overlay`` over the frame or not."""
        if shown:
            self._overlays.add(overlay)
        else:
            self._overlays.discard(overlay)
        self.update()

    def viewport(self) -> Viewport:
        """The drawn frame's rectangle for the trackball."""
        rect = self.image_rect()
        return Viewport(rect.left(), rect.top(), rect.width(), rect.height())

    # -- size ---------------------------------------------------------------------------------

    def resizeEvent(self, event: QResizeEvent) -> None:
        super().resizeEvent(event)
        self._settle.start()

    def event(self, event: QEvent) -> bool:
        if event.type() == QEvent.Type.DevicePixelRatioChange:
            self._settle.start()
        return super().event(event)

    # -- painting ---------------------------------------------------------------------------

    def paintEvent(self, _event: QPaintEvent) -> None:
        painter = QPainter(self)
        painter.fillRect(self.rect(), to_qcolor(self._document.settings.image.background))
        if self._image is None:
            painter.setPen(Qt.GlobalColor.gray)
            text = "Loading…" if self._document.volume is None else "Rendering…"
            painter.drawText(self.rect(), Qt.AlignmentFlag.AlignCenter, text)
            return
        painter.setRenderHint(
            QPainter.RenderHint.SmoothPixmapTransform, not self._interactive_frame
        )
        painter.drawImage(self.image_rect(), self._image)
        if self._document.volume is not None:
            paint_overlays(
                painter,
                self.image_rect(),
                self._document.volume,
                self._document.settings,
                self._overlays,
                self.selected_plane,
            )
        painter.end()

    # -- pointer ----------------------------------------------------------------------------

    def _on_volume(self, volume) -> None:
        self._trackball = Trackball(volume.diagonal)

    def mousePressEvent(self, event: QMouseEvent) -> None:
        if self._document.volume is None:
            return
        if self._press_plane(event):
            return
        if event.button() == FACE_BUTTON and event.modifiers() & FACE_MODIFIER:
            handle = self.face_handle_at(event.position())
            if handle is not None:
                self.hovered.emit(None)
                self._face_drag = (handle, event.position())
                self.setCursor(Qt.CursorShape.SizeAllCursor)
                event.accept()
                return
        mode = DRAG_BUTTONS.get(event.button())
        if mode is None:
            return
        self.hovered.emit(None)
        position = event.position()
        self._pressed_at = position
        self._trackball.press(
            position.x(), position.y(), self._document.settings.camera, self.viewport(), mode
        )
        self.setCursor(Qt.CursorShape.ClosedHandCursor)
        event.accept()

    def _press_plane(self, event: QMouseEvent) -> bool:
        """Start dragging the selected plane where the press is one of its gestures; returns
        whether it was."""
        modifiers, number = event.modifiers(), self.selected_plane
        turn = modifiers == PLANE_TURN_MODIFIERS
        if event.button() != PLANE_BUTTON or number is None:
            return False
        if not (turn or modifiers == PLANE_MOVE_MODIFIERS):
            return False
        settings = self._document.settings
        plane = all_planes(settings.clip)[number]
        self._plane_drag = PlaneDrag(
            number, plane, event.position(), turn, settings.camera, self.viewport()
        )
        self.hovered.emit(None)
        self.setCursor(Qt.CursorShape.SizeAllCursor)
        event.accept()
        return True

    def mouseMoveEvent(self, event: QMouseEvent) -> None:
        if self._face_drag is not None:
            self._drag_face(event.position())
            event.accept()
            return
        if self._plane_drag is not None:
            self._drag_plane(event.position())
            event.accept()
            return
        if not self._trackball.active:
            self.hovered.emit(self.pixel_at(event.position()))
            return
        position: QPointF = event.position()
        camera = self._trackball.drag(position.x(), position.y())
        self._document.update(camera=camera, coalesce=DRAG_KEY)
        event.accept()

    def leaveEvent(self, event: QEvent) -> None:
        self.hovered.emit(None)
        super().leaveEvent(event)

    def _drag_face(self, position: QPointF) -> None:
        """Move the grabbed face by the pointer's move along the face's axis on screen."""
        handle, pressed = self._face_drag
        box, volume = self._document.settings.clip.box, self._document.volume
        if box is None or volume is None:
            return
        moved_px = self.image_position(position) - self.image_position(pressed)
        index = handle.index_after(moved_px)
        moved = moved_face(flat_box(box), handle.axis, handle.upper, index, top_index(volume))
        clip = section_with(self._document.settings.clip, box=nested_box(moved))
        self._document.update(clip=clip, coalesce=FACE_KEY)

    def _drag_plane(self, position: QPointF) -> None:
        """Move or turn the dragged plane for the pointer now at ``position``."""
        drag, clip = self._plane_drag, self._document.settings.clip
        if self._document.volume is None or drag.number >= len(all_planes(clip)):
            return
        plane = self._turned_plane(position) if drag.turn else self._moved_plane(position)
        clip = with_plane(clip, drag.number, plane)
        self._document.update(clip=clip, coalesce=PLANE_TURN_KEY if drag.turn else PLANE_MOVE_KEY)

    def _moved_plane(self, position: QPointF) -> ClipPlane:
        """The dragged plane moved along its normal by the pointer's move along the normal on
        screen since the press."""
        drag, volume, image = self._plane_drag, self._document.volume, self._document.settings.image
        projection = ViewProjection.of(volume, drag.camera, image.width, image.height)
        moved_px = self.image_position(position) - self.image_position(drag.pressed)
        return moved_plane(drag.plane, drag_distance(drag.plane, volume, projection, moved_px))

    def _turned_plane(self, position: QPointF) -> ClipPlane:
        """The dragged plane turned about its point by the trackball's turn since the press."""
        drag = self._plane_drag
        start, end = (drag.pressed.x(), drag.pressed.y()), (position.x(), position.y())
        normal = turned_normal(drag.plane, drag.camera, drag.viewport, start, end)
        return drag.plane.model_copy(update={"normal_xyz": normal})

    def mouseReleaseEvent(self, event: QMouseEvent) -> None:
        if self._face_drag is not None or self._plane_drag is not None:
            self._face_drag = self._plane_drag = None
            self._document.end_gesture()
            self.setCursor(Qt.CursorShape.OpenHandCursor)
            event.accept()
            return
        if self._trackball.active:
            self._trackball.release()
            self._document.end_gesture()
            self.setCursor(Qt.CursorShape.OpenHandCursor)
            self._pick_plane(event)
            event.accept()

    def _pick_plane(self, event: QMouseEvent) -> None:
        """Select the plane whose outline a left click (a press and release in one place) is
        on."""
        moved = event.position() - self._pressed_at
        if event.button() != Qt.MouseButton.LeftButton or moved.manhattanLength() > CLICK_SLOP_PX:
            return
        number = self.plane_at(event.position())
        if number is not None:
            self.select_plane(number)
            self.plane_clicked.emit(number)

    def plane_at(self, position: QPointF) -> int | None:
        """The number in ``all_planes`` of the plane whose drawn outline is nearest a widget
        position, within :data:`PLANE_PICK_PX` (None: none that near, or outlines hidden)."""
        volume, settings = self._document.volume, self._document.settings
        if volume is None or Overlay.CLIP_PLANES not in self._overlays:
            return None
        image = settings.image
        projection = ViewProjection.of(volume, settings.camera, image.width, image.height)
        widget_px = self.image_rect().width() / image.width
        point = self.image_position(position)
        distances = {
            number: min(distance_to_segment(point, segment) for segment in segments) * widget_px
            for number, polygon in plane_outlines(volume, settings)
            if (segments := outline_px(polygon, projection))
        }
        nearest = min(distances, key=distances.get, default=None)
        return nearest if nearest is not None and distances[nearest] <= PLANE_PICK_PX else None

    def mouseDoubleClickEvent(self, event: QMouseEvent) -> None:
        if self._document.volume is not None and event.button() == Qt.MouseButton.LeftButton:
            self._trackball.release()
            self._document.update(camera=reset(self._document.settings.camera))
            event.accept()

    def wheelEvent(self, event: QWheelEvent) -> None:
        if self._document.volume is None:
            return
        steps = event.angleDelta().y() / 120.0
        if steps:
            self._document.update(
                camera=zoomed(self._document.settings.camera, steps), coalesce=WHEEL_KEY
            )
        event.accept()
