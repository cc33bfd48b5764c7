"""The crop box fields: on or off, its six faces in voxels (with their physical positions)."""

from __future__ import annotations

from PySide6.QtCore import QSignalBlocker
from PySide6.QtWidgets import (
    QCheckBox,
    QDoubleSpinBox,
    QGridLayout,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QVBoxLayout,
    QWidget,
)

from volvis.document import Document
from volvis.gui.crop_box import (
    FlatBox,
    flat_box,
    moved_face,
    nested_box,
    physical_position,
    top_index,
    whole_box,
)
from volvis.gui.widgets import float_spin, section_with
from volvis.model.settings import Clip
from volvis.model.volume import Volume

#: The faces as ``(name, axis, upper)``, in the fields' order: x0, x1, y0, y1, z0, z1.
FACES = tuple(
    (f"{'xyz'[axis]}{int(upper)}", axis, upper) for axis in range(3) for upper in (False, True)
)
#: Coalesce key prefix of the face fields (one undo step per run of edits of one field).
FIELD_KEY = "clip.box"


class CropBoxGroup(QGroupBox):
    """The crop box of the document's settings (``settings.clip.box``), in voxel indices.

    "Crop" off is no box; turning it on starts from the whole volume. Each face's field spans
    the volume along its axis and stays short of the opposite face.
    """

    def __init__(self, document: Document, parent: QWidget | None = None) -> None:
        super().__init__("Crop box", parent)
        self._document = document
        self.crop_box = QCheckBox("Crop")
        self.crop_box.setToolTip("Draw only what lies inside the box, in every technique")
        self.crop_box.toggled.connect(self._cropping_toggled)
        self.reset_button = QPushButton("Reset")
        self.reset_button.setToolTip("Make the box the whole volume")
        self.reset_button.clicked.connect(self._reset)
        self.fields: dict[str, QDoubleSpinBox] = {}
        """The face fields by name (``"x0"`` … ``"z1"``)."""
        self.positions: dict[str, QLabel] = {}
        """Each face's physical position (index × spacing + origin), by face name."""
        top = QHBoxLayout()
        top.addWidget(self.crop_box)
        top.addStretch(1)
        top.addWidget(self.reset_button)
        layout = QVBoxLayout(self)
        layout.addLayout(top)
        layout.addLayout(self._face_grid())
        document.clip_changed.connect(self._on_clip)
        document.volume_changed.connect(self._on_volume)
        if document.volume is not None:
            self._on_volume(document.volume)
        else:
            self._on_clip(document.settings.clip)

    def _face_grid(self) -> QGridLayout:
        """Rows x, y and z: the lower face's field and position, then the upper face's."""
        grid = QGridLayout()
        for name, axis, upper in FACES:
            spin = float_spin(0.0, 1.0, 1.0, 1, " vx")
            spin.setToolTip(
                f"{'Upper' if upper else 'Lower'} {'xyz'[axis]} face of the box, voxel index "
                "(its physical position beside it)"
            )
            spin.valueChanged.connect(
                lambda index, face=(name, axis, upper): self._face_edited(face, index)
            )
            position = QLabel("—")
            column = 1 + 2 * int(upper)
            grid.addWidget(spin, axis, column)
            grid.addWidget(position, axis, column + 1)
            self.fields[name], self.positions[name] = spin, position
        for axis in range(3):
            grid.addWidget(QLabel("xyz"[axis]), axis, 0)
        grid.setColumnStretch(2, 1)
        grid.setColumnStretch(4, 1)
        return grid

    def _on_volume(self, volume: Volume) -> None:
        for name, axis, _upper in FACES:
            with QSignalBlocker(self.fields[name]):
                self.fields[name].setRange(0.0, float(top_index(volume)[axis]))
        self._on_clip(self._document.settings.clip)

    def _on_clip(self, clip: Clip) -> None:
        """Show ``clip``: the box's faces, or greyed-out fields for the whole volume."""
        volume = self._document.volume
        cropping = clip.box is not None
        with QSignalBlocker(self.crop_box):
            self.crop_box.setChecked(cropping)
        self.crop_box.setEnabled(volume is not None)
        self.reset_button.setEnabled(cropping and volume is not None)
        if volume is None:
            for spin in self.fields.values():
                spin.setEnabled(False)
            return
        box = flat_box(clip.box) if cropping else whole_box(volume)
        for name, axis, upper in FACES:
            index = box[axis + 3 * int(upper)]
            spin = self.fields[name]
            with QSignalBlocker(spin):
                spin.setValue(index)
            spin.setEnabled(cropping)
            position = physical_position(volume, axis, spin.value())
            self.positions[name].setText(f"{position:.5g} {volume.length_unit}")

    def _cropping_toggled(self, cropping: bool) -> None:
        volume = self._document.volume
        box = whole_box(volume) if cropping and volume is not None else None
        self._set_box(box)

    def _reset(self) -> None:
        if self._document.volume is not None:
            self._set_box(whole_box(self._document.volume))

    def _face_edited(self, face: tuple[str, int, bool], index: float) -> None:
        """Move ``face`` (of ``FACES``) to ``index``, kept in the volume and short of the
        opposite face."""
        volume, box = self._document.volume, self._document.settings.clip.box
        if volume is not None and box is not None:
            name, axis, upper = face
            moved = moved_face(flat_box(box), axis, upper, index, top_index(volume))
            self._set_box(moved, coalesce=f"{FIELD_KEY}.{name}")
        self._on_clip(self._document.settings.clip)

    def _set_box(self, box: FlatBox | None, coalesce: str | None = None) -> None:
        """Make ``box`` the crop box, keeping the clipping planes."""
        nested = None if box is None else nested_box(box)
        clip = section_with(self._document.settings.clip, box=nested)
        self._document.update(clip=clip, coalesce=coalesce)
