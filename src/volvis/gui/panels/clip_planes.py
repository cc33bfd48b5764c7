"""The clipping planes: their list, adding standard planes, removing and flipping one, and the
selected plane's offset along its normal."""

from __future__ import annotations

from PySide6.QtCore import QSignalBlocker, Qt, Signal
from PySide6.QtGui import QAction
from PySide6.QtWidgets import (
    QGroupBox,
    QHBoxLayout,
    QListWidget,
    QMenu,
    QPushButton,
    QSlider,
    QVBoxLayout,
    QWidget,
)

from volvis.document import Document
from volvis.gui.clip_planes import (
    Preset,
    flipped,
    offset_reach,
    plane_at_offset,
    plane_offset,
    plane_text,
    preset_plane,
    presets,
    replaced_plane,
)
from volvis.gui.widgets import float_spin, section_with
from volvis.model.settings import MAX_CLIP_PLANES, Clip, ClipPlane
from volvis.model.volume import Volume

#: Offset slider positions per voxel (of the smallest spacing).
OFFSET_STEPS_PER_VOXEL = 10
#: Coalesce key prefix of the offset controls (one undo step per drag or run of edits).
OFFSET_KEY = "clip.planes.offset"


class ClipPlanesGroup(QGroupBox):
    """The clipping planes of the document's settings (``settings.clip.planes``).

    While there are planes one is selected (the first, unless the user picks another): the
    one Remove, Flip, the offset controls and the view's plane gestures act on.
    """

    selection_changed = Signal(object)
    """The selected plane changed: its number in ``clip.planes``, or None (no planes)."""

    def __init__(self, document: Document, parent: QWidget | None = None) -> None:
        super().__init__("Clipping planes", parent)
        self._document = document
        self._selected: int | None = None
        self._offset_step = 1.0
        self.list = QListWidget()
        self.list.setToolTip("The planes; each keeps the half its normal points away from")
        rows_px = self.list.fontMetrics().lineSpacing() * (MAX_CLIP_PLANES + 1)
        self.list.setMaximumHeight(rows_px + 2 * self.list.frameWidth())
        self.list.currentRowChanged.connect(lambda _row: self._show_selection())
        self.add_menu = QMenu(self)
        self.add_actions: dict[str, QAction] = {}
        """The Add menu's entries by preset name ("axial", …, or "x", "y", "z")."""
        self.add_button = QPushButton("Add")
        self.add_button.setMenu(self.add_menu)
        self.remove_button = QPushButton("Remove")
        self.remove_button.clicked.connect(self._remove)
        self.flip_button = QPushButton("Flip")
        self.flip_button.setToolTip("Keep the other half (negate the normal)")
        self.flip_button.clicked.connect(self._flip)
        layout = QVBoxLayout(self)
        layout.addWidget(self.list)
        layout.addLayout(self._button_row())
        layout.addLayout(self._offset_row())
        document.clip_changed.connect(lambda _clip: self._show_planes())
        document.volume_changed.connect(self._on_volume)
        if document.volume is not None:
            self._on_volume(document.volume)
        else:
            self._show_planes()

    @property
    def selected(self) -> int | None:
        """The selected plane's number in ``clip.planes`` (None: there are none)."""
        return self._selected

    def _button_row(self) -> QHBoxLayout:
        """Add (a menu of the volume's standard planes), Remove, Flip."""
        row = QHBoxLayout()
        for button in (self.add_button, self.remove_button, self.flip_button):
            row.addWidget(button)
        row.addStretch(1)
        return row

    def _offset_row(self) -> QHBoxLayout:
        """The selected plane's offset from the volume's centre along its normal: a slider
        to drag and a field to type."""
        self.offset_slider = QSlider(Qt.Orientation.Horizontal)
        self.offset_slider.setToolTip("Move the selected plane along its normal")
        self.offset_slider.valueChanged.connect(
            lambda position: self._set_offset(position * self._offset_step)
        )
        self.offset_slider.sliderReleased.connect(self._document.end_gesture)
        self.offset_field = float_spin(-1.0, 1.0, 1.0, 3)
        self.offset_field.setToolTip(
            "The selected plane's distance from the volume's centre along its normal"
        )
        self.offset_field.valueChanged.connect(self._set_offset)
        row = QHBoxLayout()
        row.addWidget(self.offset_slider, 1)
        row.addWidget(self.offset_field)
        return row

    # -- showing ----------------------------------------------------------------------------

    def _on_volume(self, volume: Volume) -> None:
        """Offer the volume's standard planes and size the offset steps to its voxels."""
        self.add_menu.clear()
        self.add_actions.clear()
        for preset in presets(volume):
            action = self.add_menu.addAction(preset.title)
            action.setToolTip(f"A {preset.name} plane through the volume's centre")
            action.triggered.connect(lambda _checked=False, p=preset: self._add(p))
            self.add_actions[preset.name] = action
        self._offset_step = min(volume.spacing) / OFFSET_STEPS_PER_VOXEL
        self.offset_field.setSingleStep(min(volume.spacing))
        self.offset_field.setSuffix(f" {volume.length_unit}")
        self._show_planes()

    def _show_planes(self) -> None:
        """Show the settings' planes, keep a selection among them, enable what applies."""
        volume, planes = self._document.volume, self._document.settings.clip.planes
        texts = (
            [] if volume is None else [plane_text(n + 1, p, volume) for n, p in enumerate(planes)]
        )
        row = min(max(self.list.currentRow(), 0), len(texts) - 1)
        with QSignalBlocker(self.list):
            while self.list.count() > len(texts):
                self.list.takeItem(self.list.count() - 1)
            while self.list.count() < len(texts):
                self.list.addItem("")
            for number, text in enumerate(texts):
                self.list.item(number).setText(text)
            self.list.setCurrentRow(row)
        self.add_button.setEnabled(volume is not None and len(planes) < MAX_CLIP_PLANES)
        self._show_selection()

    def _show_selection(self) -> None:
        """Follow the list's current row: the buttons and offset of the plane it shows."""
        row = self.list.currentRow()
        selected = row if 0 <= row < self.list.count() else None
        self.remove_button.setEnabled(selected is not None)
        self.flip_button.setEnabled(selected is not None)
        self._show_offset(selected)
        if selected != self._selected:
            self._selected = selected
            self._document.end_gesture()
            self.selection_changed.emit(selected)

    def _show_offset(self, selected: int | None) -> None:
        """Show plane ``selected``'s offset, the controls spanning the volume along its normal
        (greyed out without a plane)."""
        volume = self._document.volume
        shown = selected is not None and volume is not None
        for control in (self.offset_slider, self.offset_field):
            control.setEnabled(shown)
        if not shown:
            return
        plane = self._document.settings.clip.planes[selected]
        offset = plane_offset(plane, volume)
        reach = max(offset_reach(plane, volume), abs(offset))
        positions = round(reach / self._offset_step)
        with QSignalBlocker(self.offset_slider), QSignalBlocker(self.offset_field):
            self.offset_slider.setRange(-positions, positions)
            self.offset_slider.setValue(round(offset / self._offset_step))
            self.offset_field.setRange(-reach, reach)
            self.offset_field.setValue(offset)

    # -- editing ----------------------------------------------------------------------------

    def _set_planes(self, planes: tuple[ClipPlane, ...], coalesce: str | None = None) -> None:
        """Make ``planes`` the clipping planes, keeping the crop box."""
        clip: Clip = section_with(self._document.settings.clip, planes=planes)
        self._document.update(clip=clip, coalesce=coalesce)

    def _add(self, preset: Preset) -> None:
        """Add ``preset``'s plane through the volume's centre and select it."""
        volume, planes = self._document.volume, self._document.settings.clip.planes
        if volume is None or len(planes) >= MAX_CLIP_PLANES:
            return
        self._set_planes((*planes, preset_plane(volume, preset)))
        self.list.setCurrentRow(len(planes))

    def _remove(self) -> None:
        """Remove the selected plane."""
        planes = self._document.settings.clip.planes
        if self._selected is not None:
            self._set_planes(planes[: self._selected] + planes[self._selected + 1 :])

    def _flip(self) -> None:
        """Make the selected plane keep its other half."""
        if self._selected is not None:
            self._replace_selected(flipped(self._document.settings.clip.planes[self._selected]))

    def _set_offset(self, offset: float) -> None:
        """Move the selected plane along its normal to ``offset`` from the volume's centre."""
        volume, selected = self._document.volume, self._selected
        if volume is not None and selected is not None:
            plane = self._document.settings.clip.planes[selected]
            moved = plane_at_offset(plane, volume, offset)
            self._replace_selected(moved, coalesce=f"{OFFSET_KEY}.{selected}")

    def _replace_selected(self, plane: ClipPlane, coalesce: str | None = None) -> None:
        """Put ``plane`` in the selected plane's place."""
        planes = self._document.settings.clip.planes
        self._set_planes(replaced_plane(planes, self._selected, plane), coalesce)
