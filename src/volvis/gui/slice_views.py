"""The linked slice views: three orthogonal slices beside the 3-D view, sharing a crosshair.

Each view (axial, coronal and sagittal, or z, y and x: :mod:`volvis.interaction.slices`) shows
one slice of the volume in grey through the document's grey window, nearest-neighbour and in
its physical proportions, with its edges labelled, the crosshair (one line per other view, in
that view's colour: the orientation marker's colour of the axis it is normal to) and the lines
where the clipping planes cut it. A left click or drag puts the crosshair there and the other
views show its slices; the wheel scrolls through the slices; a right drag changes the grey
window; a left drag on a plane's line moves that plane along its normal. The crosshair also
follows the 3-D view's probe.
"""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import QPointF, QRectF, Qt, Signal
from PySide6.QtGui import (
    QColor,
    QFont,
    QImage,
    QMouseEvent,
    QPainter,
    QPaintEvent,
    QPalette,
    QPen,
    QWheelEvent,
)
from PySide6.QtWidgets import QSizePolicy, QVBoxLayout, QWidget

from volvis.document import Document
from volvis.gui.clip_planes import all_planes, physical_centre, with_plane
from volvis.gui.overlays import AXIS_COLOURS, plane_pen
from volvis.interaction.slices import (
    SliceOrientation,
    SliceScreen,
    distance_to_segment,
    dragged_window,
    grey_levels,
    nearest_voxel,
    physical_position,
    slice_count,
    slice_index,
    slice_orientations,
    slice_pixels,
    slice_text,
    voxel_index,
)
from volvis.model.settings import ClipPlane, GreyWindow
from volvis.model.volume import Volume
from volvis.render.probe import Probe

#: Coalesce keys of the views' gestures (one undo step each).
WINDOW_KEY, PLANE_KEY = "slice-window", "slice-plane"
#: A press this near a clipping plane's line (widget pixels) grabs the plane.
PLANE_GRAB_PX = 6.0
#: Slices one wheel notch scrolls, and with Shift held.
WHEEL_SLICES, SHIFT_WHEEL_SLICES = 1, 10
#: The wheel's angle delta of one notch.
NOTCH_DELTA = 120
#: Height of a view's title strip, the least gap between its title and the slice's words, and
#: the margin around the slice for the edge labels, pixels.
TITLE_PX, TITLE_GAP_PX, LABEL_MARGIN_PX = 18.0, 8.0, 16.0
#: Slice images kept per view (per slice index and grey window).
IMAGE_CACHE_SIZE = 32
BACKGROUND, SEPARATOR_COLOUR = QColor(16, 16, 20), QColor(70, 70, 78)
TEXT_COLOUR = QColor(210, 210, 210)
HINT_TEXT = "Open a volume to see its slices"
#: The views' pointer gestures in words, ``(gesture, effect)``, for Help ▸ Keyboard and mouse.
SLICE_GESTURES: tuple[tuple[str, str], ...] = (
    ("Left click or drag", "Put the crosshair there; the other two views show its slices"),
    ("Wheel (Shift: 10 slices)", "Next or previous slice; the crosshair moves with it"),
    ("Right drag", "Grey window: right or left widens or narrows it, up or down moves it"),
    ("Left drag on a clipping plane's line", "Move that plane along its normal"),
)


def grey_image(pixels: np.ndarray) -> QImage:
    """A QImage that owns a copy of a uint8 ``(rows, columns)`` grey array."""
    grey = np.ascontiguousarray(pixels, dtype=np.uint8)
    rows, columns = grey.shape
    return QImage(grey.data, columns, rows, columns, QImage.Format.Format_Grayscale8).copy()


def view_colour(orientation: SliceOrientation) -> QColor:
    """The colour that tells a view: the orientation marker's colour of the axis it is normal to."""
    return QColor(AXIS_COLOURS[orientation.marker_axis])


class SliceView(QWidget):
    """One slice view of the document's volume.

    Parameters
    ----------
    document
        Whose volume, grey window and clipping planes it shows, and edits.
    position
        Which of the volume's views (:func:`~volvis.interaction.slices.slice_orientations`):
        0, 1 or 2 (axial, coronal, sagittal; or z, y, x).
    """

    crosshair_requested = Signal(object)
    """The user put the crosshair at a physical point ``(x, y, z)`` (a click, drag or wheel)."""

    def __init__(self, document: Document, position: int, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self._document = document
        self._position = position
        self._orientations: tuple[SliceOrientation, ...] = ()
        self._crosshair: np.ndarray | None = None
        self._images: dict[tuple[int, float, float], QImage] = {}
        self._selected_plane: int | None = None
        self._wheel_delta = 0
        self._dragging_crosshair = False
        self._window_drag: tuple[QPointF, tuple[float, float]] | None = None
        self._plane_drag: tuple[int, ClipPlane, QPointF, SliceScreen] | None = None
        self.setMouseTracking(True)
        self.setMinimumSize(120, 100)
        self.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Expanding)
        self.setCursor(Qt.CursorShape.CrossCursor)
        document.window_changed.connect(lambda _window: self.update())
        document.clip_changed.connect(lambda _clip: self.update())

    # -- state ------------------------------------------------------------------------------

    @property
    def orientation(self) -> SliceOrientation | None:
        """The view's orientation (None before a volume is shown)."""
        return self._orientations[self._position] if self._orientations else None

    @property
    def slice_index(self) -> int | None:
        """The slice shown: the crosshair's along the view's axis (None without a volume)."""
        volume, orientation = self._document.volume, self.orientation
        if volume is None or orientation is None or self._crosshair is None:
            return None
        return slice_index(volume, orientation, self._crosshair)

    def show_volume(self, volume: Volume) -> None:
        """Show ``volume``'s slices from now on (its views, a fresh image cache)."""
        self._orientations = slice_orientations(volume)
        self._images.clear()
        self.update()

    def set_crosshair(self, point_xyz: np.ndarray) -> None:
        """Show the slice through the physical point ``point_xyz`` and the crosshair at it."""
        self._crosshair = np.asarray(point_xyz, dtype=np.float64)
        self.update()

    def select_plane(self, number: int | None) -> None:
        """Highlight plane ``number`` of ``all_planes`` (the clipping planes, then the cutting
        plane; None: none)."""
        self._selected_plane = number
        self.update()

    def screen(self) -> SliceScreen | None:
        """Where the slice is drawn now (None without a volume)."""
        volume, orientation = self._document.volume, self.orientation
        if volume is None or orientation is None:
            return None
        margin = LABEL_MARGIN_PX
        area = (margin, TITLE_PX + margin, self.width() - 2 * margin)
        return SliceScreen.fit(volume, orientation, (*area, self.height() - TITLE_PX - 2 * margin))

    def plane_lines(self, screen: SliceScreen) -> list[tuple[int, np.ndarray]]:
        """The clipping planes that cut the slice: each plane's number and its line's ends
        ``(2, 2)`` (widget pixels)."""
        volume, index = self._document.volume, self.slice_index
        lines = []
        for number, plane in enumerate(all_planes(self._document.settings.clip)):
            segment = screen.plane_segment(volume, plane, index)
            if segment is not None:
                lines.append((number, segment))
        return lines

    def plane_at(self, position: QPointF) -> int | None:
        """The number of the clipping plane whose line passes within :data:`PLANE_GRAB_PX` of
        a widget position (the nearest), or None."""
        screen = self.screen()
        if screen is None or self.slice_index is None:
            return None
        point = np.array([position.x(), position.y()])
        near = [
            (distance_to_segment(point, segment), number)
            for number, segment in self.plane_lines(screen)
        ]
        distance, number = min(near, default=(np.inf, None))
        return number if distance <= PLANE_GRAB_PX else None

    # -- painting -----------------------------------------------------------------------------

    def paintEvent(self, _event: QPaintEvent) -> None:
        painter = QPainter(self)
        painter.fillRect(self.rect(), BACKGROUND)
        volume, screen, index = self._document.volume, self.screen(), self.slice_index
        if volume is None or screen is None or index is None:
            painter.setPen(Qt.GlobalColor.gray)
            painter.drawText(self.rect(), Qt.AlignmentFlag.AlignCenter, HINT_TEXT)
            return
        rect = QRectF(screen.left_px, screen.top_px, screen.width_px, screen.height_px)
        painter.drawImage(rect, self._slice_image(volume, index))  # not smoothed: nearest voxel
        self._paint_title(painter, volume, index)
        self._paint_labels(painter, rect)
        self._paint_crosshair(painter, screen, volume, rect)
        self._paint_planes(painter, screen)
        painter.end()

    def _slice_image(self, volume: Volume, index: int) -> QImage:
        """Slice ``index`` in grey through the document's window (cached)."""
        low, high = self._document.settings.window.resolve(volume.value_range)
        key = (index, low, high)
        if key not in self._images:
            if len(self._images) >= IMAGE_CACHE_SIZE:
                del self._images[next(iter(self._images))]
            pixels = slice_pixels(volume, self.orientation, index)
            self._images[key] = grey_image(grey_levels(pixels, (low, high)))
        return self._images[key]

    def _paint_title(self, painter: QPainter, volume: Volume, index: int) -> None:
        """The view's title in its colour (left) and the slice in words (right, shortened to
        the room the title leaves)."""
        strip = QRectF(4.0, 0.0, self.width() - 8.0, TITLE_PX)
        font = QFont(painter.font())
        font.setBold(True)
        painter.setFont(font)
        painter.setPen(view_colour(self.orientation))
        align = Qt.AlignmentFlag.AlignVCenter
        painter.drawText(strip, align | Qt.AlignmentFlag.AlignLeft, self.orientation.title)
        room_px = strip.width() - painter.fontMetrics().horizontalAdvance(self.orientation.title)
        font.setBold(False)
        painter.setFont(font)
        painter.setPen(TEXT_COLOUR)
        text = slice_text(volume, self.orientation, index)
        elided = painter.fontMetrics().elidedText(
            text, Qt.TextElideMode.ElideRight, int(room_px - TITLE_GAP_PX)
        )
        painter.drawText(strip, align | Qt.AlignmentFlag.AlignRight, elided)

    def _paint_labels(self, painter: QPainter, rect: QRectF) -> None:
        """The slice's edge labels, centred beside each edge."""
        left, right, top, bottom = self.orientation.labels
        margin, centre = LABEL_MARGIN_PX, Qt.AlignmentFlag.AlignCenter
        painter.setPen(TEXT_COLOUR)
        for text, box in (
            (left, QRectF(rect.left() - margin, rect.top(), margin, rect.height())),
            (right, QRectF(rect.right(), rect.top(), margin, rect.height())),
            (top, QRectF(rect.left(), rect.top() - margin, rect.width(), margin)),
            (bottom, QRectF(rect.left(), rect.bottom(), rect.width(), margin)),
        ):
            painter.drawText(box, centre, text)

    def _paint_planes(self, painter: QPainter, screen: SliceScreen) -> None:
        """The clipping planes' lines, the selected one last and wider (as in the 3-D view)."""
        lines = sorted(self.plane_lines(screen), key=lambda line: line[0] == self._selected_plane)
        painter.setRenderHint(QPainter.RenderHint.Antialiasing)
        planes = all_planes(self._document.settings.clip)
        for number, (start, end) in lines:
            painter.setPen(plane_pen(planes[number], number == self._selected_plane))
            painter.drawLine(QPointF(*start), QPointF(*end))

    def _paint_crosshair(
        self, painter: QPainter, screen: SliceScreen, volume: Volume, rect: QRectF
    ) -> None:
        """The crosshair's two lines, each in the colour of the view whose slice it is (not
        antialiased: they are vertical and horizontal)."""
        x, y = screen.screen_point(voxel_index(volume, self._crosshair))
        by_axis = {orientation.axis: orientation for orientation in self._orientations}
        painter.setPen(QPen(view_colour(by_axis[self.orientation.right_axis]), 1.0))
        painter.drawLine(QPointF(x, rect.top()), QPointF(x, rect.bottom()))
        painter.setPen(QPen(view_colour(by_axis[self.orientation.up_axis]), 1.0))
        painter.drawLine(QPointF(rect.left(), y), QPointF(rect.right(), y))

    # -- pointer ----------------------------------------------------------------------------

    def mousePressEvent(self, event: QMouseEvent) -> None:
        screen = self.screen()
        if screen is None or self.slice_index is None:
            return
        position = event.position()
        if event.button() == Qt.MouseButton.RightButton:
            window = self._document.settings.window.resolve(self._document.volume.value_range)
            self._window_drag = (position, window)
        elif event.button() == Qt.MouseButton.LeftButton:
            number = self.plane_at(position)
            if number is None:
                self._dragging_crosshair = True
                self._put_crosshair(position)
            else:
                plane = all_planes(self._document.settings.clip)[number]
                self._plane_drag = (number, plane, position, screen)
        else:
            return
        event.accept()

    def mouseMoveEvent(self, event: QMouseEvent) -> None:
        position = event.position()
        if self._dragging_crosshair:
            self._put_crosshair(position)
        elif self._window_drag is not None:
            self._drag_window(position)
        elif self._plane_drag is not None:
            self._drag_plane(position)
        else:
            grabbed = self.plane_at(position) is not None
            self.setCursor(Qt.CursorShape.SizeAllCursor if grabbed else Qt.CursorShape.CrossCursor)
            return
        event.accept()

    def mouseReleaseEvent(self, event: QMouseEvent) -> None:
        if self._window_drag is not None or self._plane_drag is not None:
            self._document.end_gesture()
        self._dragging_crosshair = False
        self._window_drag = self._plane_drag = None
        event.accept()

    def wheelEvent(self, event: QWheelEvent) -> None:
        volume, index = self._document.volume, self.slice_index
        if volume is None or index is None:
            return
        self._wheel_delta += event.angleDelta().y()
        notches = int(self._wheel_delta / NOTCH_DELTA)
        self._wheel_delta -= notches * NOTCH_DELTA
        shift = event.modifiers() & Qt.KeyboardModifier.ShiftModifier
        steps = notches * (SHIFT_WHEEL_SLICES if shift else WHEEL_SLICES)
        if steps:
            last = slice_count(volume, self.orientation) - 1
            point = voxel_index(volume, self._crosshair)
            point[self.orientation.axis] = min(max(index + steps, 0), last)
            self.crosshair_requested.emit(physical_position(volume, point))
        event.accept()

    def _put_crosshair(self, position: QPointF) -> None:
        """Ask for the crosshair at the voxel under ``position`` (the nearest inside)."""
        volume, screen = self._document.volume, self.screen()
        index = screen.index_at(np.array([position.x(), position.y()]), self.slice_index)
        self.crosshair_requested.emit(physical_position(volume, nearest_voxel(volume, index)))

    def _drag_window(self, position: QPointF) -> None:
        """Set the grey window for the drag from its press to ``position``."""
        pressed, window = self._window_drag
        moved_px = (position.x() - pressed.x(), position.y() - pressed.y())
        low, high = dragged_window(window, moved_px, self._document.volume.value_range)
        self._document.update(window=GreyWindow(low=low, high=high), coalesce=WINDOW_KEY)

    def _drag_plane(self, position: QPointF) -> None:
        """Move the dragged plane along its normal to follow the pointer since the press."""
        number, plane, pressed, screen = self._plane_drag
        clip = self._document.settings.clip
        moved_px = np.array([position.x() - pressed.x(), position.y() - pressed.y()])
        point = screen.dragged_plane_point(self._document.volume, plane, moved_px)
        if point is None or number >= len(all_planes(clip)):
            return
        moved = plane.model_copy(update={"point_xyz": point})
        clip = with_plane(clip, number, moved)
        self._document.update(clip=clip, coalesce=PLANE_KEY)


class SliceViews(QWidget):
    """The three slice views stacked vertically, and their shared crosshair.

    Parameters
    ----------
    document
        Whose volume the views show.
    """

    def __init__(self, document: Document, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self._document = document
        self._crosshair: np.ndarray | None = None
        self.views = tuple(SliceView(document, position) for position in range(3))
        self.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Expanding)
        palette = self.palette()
        palette.setColor(QPalette.ColorRole.Window, SEPARATOR_COLOUR)  # between the views
        self.setPalette(palette)
        self.setAutoFillBackground(True)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.setSpacing(2)
        for view in self.views:
            layout.addWidget(view)
            view.crosshair_requested.connect(self.set_crosshair)
        document.volume_changed.connect(self._on_volume)
        if document.volume is not None:
            self._on_volume(document.volume)

    @property
    def crosshair_xyz(self) -> tuple[float, float, float] | None:
        """The crosshair's physical point (None without a volume)."""
        if self._crosshair is None:
            return None
        return tuple(float(c) for c in self._crosshair)  # type: ignore[return-value]

    def set_crosshair(self, point_xyz: np.ndarray) -> None:
        """Put the crosshair at the physical point ``point_xyz`` (moved into the volume's box
        of voxel centres); every view shows its slice through it."""
        volume = self._document.volume
        if volume is None:
            return
        top = np.asarray(volume.shape_xyz) - 1
        index = np.clip(voxel_index(volume, point_xyz), 0, top)
        self._crosshair = physical_position(volume, index)
        for view in self.views:
            view.set_crosshair(self._crosshair)

    def follow_probe(self, result: Probe | None, _text: str = "") -> None:
        """Move the crosshair to the 3-D view's probe (``ProbeReader.probed``), where it has a
        position."""
        if result is not None and result.position is not None:
            self.set_crosshair(np.asarray(result.position))

    def select_plane(self, number: int | None) -> None:
        """Highlight clipping plane ``number`` in every view, as the 3-D view does."""
        for view in self.views:
            view.select_plane(number)

    def _on_volume(self, volume: Volume) -> None:
        for view in self.views:
            view.show_volume(volume)
        self.set_crosshair(physical_centre(volume))
