"""The clipping planes: their list, adding standard planes, removing and flipping one, the
selected plane's offset along its normal, and making one the cutting plane with its front
half's technique and opacity."""

from __future__ import annotations

from PySide6.QtCore import QSignalBlocker, Qt, Signal
from PySide6.QtGui import QAction
from PySide6.QtWidgets import (
    QComboBox,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QListWidget,
    QMenu,
    QPushButton,
    QSlider,
    QVBoxLayout,
    QWidget,
)

from volvis.analysis.presets import transfer_function, transfer_function_2d
from volvis.document import Document
from volvis.gui.clip_planes import (
    Preset,
    all_planes,
    as_clipping_plane,
    as_cut,
    flipped,
    is_cut,
    offset_reach,
    plane_at_offset,
    plane_offset,
    plane_text,
    preset_plane,
    presets,
    with_plane,
    without_plane,
)
from volvis.gui.preset_box import PresetBox
from volvis.gui.widgets import float_spin, section_with
from volvis.model.preset import Preset as TransferPreset
from volvis.model.settings import MAX_CLIP_PLANES, CapStyle, Clip, ClipPlane, FrontHalf
from volvis.model.volume import Volume
from volvis.render.registry import MODES

#: Offset slider positions per voxel (of the smallest spacing).
OFFSET_STEPS_PER_VOXEL = 10
#: Coalesce key prefix of the offset controls (one undo step per drag or run of edits).
OFFSET_KEY = "clip.planes.offset"
#: What the Cut faces box offers for each cap style.
CAP_TEXTS = {
    CapStyle.NONE: "Open",
    CapStyle.GREY: "Grey slice",
    CapStyle.TF: "Slice through the 1-D transfer function",
}
#: What the front transfer function box says while the front half uses the renderer's (and
#: its entry that makes it so), or one of its own.
SAME_TF_TEXT, OWN_TF_TEXT = "TF: the renderer's", "TF: its own"
#: Coalesce key of the front half's opacity field.
FRONT_OPACITY_KEY = "clip.cut.front.opacity"
#: What the front technique box says for a hidden front half.
HIDDEN_TEXT = "Hidden"


class ClipPlanesGroup(QGroupBox):
    """The clipping planes of the document's settings (``settings.clip.planes``), then its
    cutting plane (``settings.clip.cut``), numbered as one list (``all_planes``).

    While there are planes one is selected (the first, unless the user picks another): the
    one Remove, Flip, Cut, the offset controls and the view's plane gestures act on; with the
    cutting plane selected, the front half's technique and opacity can be chosen.
    """

    selection_changed = Signal(object)
    """The selected plane changed: its number in ``all_planes``, or None (no planes)."""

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
        self.cut_button = QPushButton("Front/back")
        self.cut_button.setCheckable(True)
        self.cut_button.setToolTip(
            "Make the selected plane the cutting plane: the half it keeps is drawn with the "
            "renderer's technique, the other (front) half with a technique of its own"
        )
        self.cut_button.toggled.connect(self._toggle_cut)
        layout = QVBoxLayout(self)
        layout.addWidget(self.list)
        layout.addLayout(self._button_row())
        layout.addLayout(self._offset_row())
        layout.addLayout(self._front_row())
        layout.addLayout(self._cap_row())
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
        for button in (self.add_button, self.remove_button, self.flip_button, self.cut_button):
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

    def _front_row(self) -> QHBoxLayout:
        """The cutting plane's front half: its technique (or hidden) and its opacity."""
        self.front_box = QComboBox()
        self.front_box.addItem(HIDDEN_TEXT, "")
        for mode, entry in MODES.items():
            self.front_box.addItem(entry.label, mode.value)
        self.front_box.setToolTip(
            "How the front half (the side the cutting plane's normal points to) is drawn; its "
            "transfer functions are the renderer's unless a scene gives it its own"
        )
        self.front_box.currentIndexChanged.connect(lambda _index: self._set_front(None))
        self.front_opacity = float_spin(0.0, 100.0, 5.0, 0, " %")
        self.front_opacity.setToolTip("Opacity of the front half's picture over the back half's")
        self.front_opacity.valueChanged.connect(lambda _value: self._set_front(FRONT_OPACITY_KEY))
        self.front_tf_box = PresetBox(
            self._document, "tf1d", {SAME_TF_TEXT: self._share_tfs}, apply=self._front_preset
        )
        self.front_tf_box.setToolTip(
            "The front half's transfer function: the renderer's, or a preset of its own"
        )
        row = QHBoxLayout()
        row.addWidget(QLabel("Front"))
        row.addWidget(self.front_box, 1)
        row.addWidget(self.front_opacity)
        row.addWidget(self.front_tf_box, 1)
        return row

    def _cap_row(self) -> QHBoxLayout:
        """What the planes' cut faces show (``clip.cap``)."""
        self.cap_box = QComboBox()
        for style, text in CAP_TEXTS.items():
            self.cap_box.addItem(text, style.value)
        self.cap_box.setToolTip(
            "What the faces where the planes cut the volume open show: nothing (look into the "
            "volume), the slice through the plane in the grey window, or coloured by the 1-D "
            "transfer function"
        )
        self.cap_box.currentIndexChanged.connect(lambda _index: self._set_cap())
        row = QHBoxLayout()
        row.addWidget(QLabel("Cut faces"))
        row.addWidget(self.cap_box, 1)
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
        volume, planes = self._document.volume, all_planes(self._document.settings.clip)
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
        cap = self._document.settings.clip.cap
        with QSignalBlocker(self.cap_box):
            self.cap_box.setCurrentIndex(self.cap_box.findData(cap.value))
        self.cap_box.setEnabled(bool(planes))
        self._show_selection()

    def _show_selection(self) -> None:
        """Follow the list's current row: the buttons and offset of the plane it shows."""
        row = self.list.currentRow()
        selected = row if 0 <= row < self.list.count() else None
        self.remove_button.setEnabled(selected is not None)
        self.flip_button.setEnabled(selected is not None)
        self._show_front(selected)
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
        plane = all_planes(self._document.settings.clip)[selected]
        offset = plane_offset(plane, volume)
        reach = max(offset_reach(plane, volume), abs(offset))
        positions = round(reach / self._offset_step)
        with QSignalBlocker(self.offset_slider), QSignalBlocker(self.offset_field):
            self.offset_slider.setRange(-positions, positions)
            self.offset_slider.setValue(round(offset / self._offset_step))
            self.offset_field.setRange(-reach, reach)
            self.offset_field.setValue(offset)

    def _show_front(self, selected: int | None) -> None:
        """The Cut button's state, and the front half's controls where the cutting plane is
        selected (greyed out otherwise)."""
        clip = self._document.settings.clip
        cut = selected is not None and is_cut(clip, selected)
        with QSignalBlocker(self.cut_button):
            self.cut_button.setEnabled(selected is not None)
            self.cut_button.setChecked(cut)
        for control in (self.front_box, self.front_opacity, self.front_tf_box):
            control.setEnabled(cut)
        front = clip.cut.front if cut else FrontHalf()
        own = front.tf1d is not None or front.tf2d is not None
        self.front_tf_box.setPlaceholderText(OWN_TF_TEXT if own else SAME_TF_TEXT)
        with QSignalBlocker(self.front_box), QSignalBlocker(self.front_opacity):
            shown = "" if front.mode is None else front.mode.value
            self.front_box.setCurrentIndex(self.front_box.findData(shown))
            self.front_opacity.setValue(100.0 * front.opacity)

    # -- editing ----------------------------------------------------------------------------

    def _set_clip(self, clip: Clip, coalesce: str | None = None) -> None:
        """Make ``clip`` the settings' clip (planes, cutting plane and crop box)."""
        self._document.update(clip=clip, coalesce=coalesce)

    def _add(self, preset: Preset) -> None:
        """Add ``preset``'s plane through the volume's centre and select it."""
        volume, clip = self._document.volume, self._document.settings.clip
        if volume is None or len(all_planes(clip)) >= MAX_CLIP_PLANES:
            return
        planes = (*clip.planes, preset_plane(volume, preset))
        self._set_clip(section_with(clip, planes=planes))
        self.list.setCurrentRow(len(planes) - 1)

    def _remove(self) -> None:
        """Remove the selected plane."""
        if self._selected is not None:
            self._set_clip(without_plane(self._document.settings.clip, self._selected))

    def _flip(self) -> None:
        """Make the selected plane keep its other half (the cutting plane: swap its halves)."""
        if self._selected is not None:
            plane = all_planes(self._document.settings.clip)[self._selected]
            self._replace_selected(flipped(plane))

    def _toggle_cut(self, cut: bool) -> None:
        """Make the selected clipping plane the cutting plane, or the cutting plane a clipping
        plane again; it stays selected (the last of the list either way)."""
        clip = self._document.settings.clip
        if self._selected is None or cut == is_cut(clip, self._selected):
            return
        clip = as_cut(clip, self._selected) if cut else as_clipping_plane(clip)
        self._set_clip(clip)
        self.list.setCurrentRow(len(all_planes(clip)) - 1)

    def _set_front(self, coalesce: str | None) -> None:
        """Give the cutting plane's front half the technique and opacity the controls show."""
        clip = self._document.settings.clip
        if self._selected is not None and is_cut(clip, self._selected):
            mode = self.front_box.currentData() or None
            self._replace_front(coalesce, mode=mode, opacity=self.front_opacity.value() / 100.0)

    def _set_cap(self) -> None:
        """Make the planes' cut faces show what the Cut faces box says."""
        cap = CapStyle(self.cap_box.currentData())
        self._set_clip(section_with(self._document.settings.clip, cap=cap))

    def _front_preset(self, preset: TransferPreset) -> None:
        """Give the front half the preset's transfer functions (on the open volume)."""
        volume = self._document.volume
        tfs = {"tf1d": transfer_function(preset, volume)}
        if preset.tf2d is not None:
            tfs["tf2d"] = transfer_function_2d(preset, volume)
        self._replace_front(**tfs)

    def _share_tfs(self) -> None:
        """Let the front half use the renderer's transfer functions."""
        self._replace_front(tf1d=None, tf2d=None)

    def _replace_front(self, coalesce: str | None = None, **fields) -> None:
        """The cutting plane's front half with ``fields`` replaced."""
        clip = self._document.settings.clip
        if clip.cut is not None:
            front = section_with(clip.cut.front, **fields)
            self._set_clip(section_with(clip, cut=section_with(clip.cut, front=front)), coalesce)

    def _set_offset(self, offset: float) -> None:
        """Move the selected plane along its normal to ``offset`` from the volume's centre."""
        volume, selected = self._document.volume, self._selected
        if volume is not None and selected is not None:
            plane = all_planes(self._document.settings.clip)[selected]
            moved = plane_at_offset(plane, volume, offset)
            self._replace_selected(moved, coalesce=f"{OFFSET_KEY}.{selected}")

    def _replace_selected(self, plane: ClipPlane, coalesce: str | None = None) -> None:
        """Put ``plane`` in the selected plane's place."""
        self._set_clip(with_plane(self._document.settings.clip, self._selected, plane), coalesce)
