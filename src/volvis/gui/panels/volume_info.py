"""The volume information panel: dimensions, spacing, type, values, size, source and header."""

from __future__ import annotations

from PySide6.QtCore import Qt
from PySide6.QtWidgets import QFormLayout, QLabel, QPlainTextEdit, QVBoxLayout, QWidget

from volvis.document import Document
from volvis.model.volume import Volume


def describe_volume(volume: Volume, source: str) -> dict[str, str]:
    """The rows of the panel: label → text."""
    nx, ny, nz = volume.shape_xyz
    low, high = volume.value_range
    extent = " × ".join(f"{e:.4g}" for e in volume.extent_xyz)
    return {
        "Name": volume.name,
        "Source": source,
        "Dimensions": f"{nx} × {ny} × {nz} voxels (x × y × z)",
        "Spacing": " × ".join(f"{s:.4g}" for s in volume.spacing),
        "Extent": extent,
        "Voxel type": str(volume.data.dtype),
        "Values": f"{low:.6g} … {high:.6g}",
        "Size": f"{volume.nbytes / 2**20:.1f} MiB",
    }


class VolumeInfoPanel(QWidget):
    """Facts about the loaded volume and its reader metadata."""

    def __init__(self, document: Document, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self._document = document
        self._form = QFormLayout()
        self._labels: dict[str, QLabel] = {}
        for row in (
            "Name",
            "Source",
            "Dimensions",
            "Spacing",
            "Extent",
            "Voxel type",
            "Values",
            "Size",
        ):
            label = QLabel("—")
            label.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)
            label.setWordWrap(True)
            self._labels[row] = label
            self._form.addRow(row, label)
        self.metadata = QPlainTextEdit()
        self.metadata.setReadOnly(True)
        layout = QVBoxLayout(self)
        layout.addLayout(self._form)
        layout.addWidget(QLabel("Metadata"))
        layout.addWidget(self.metadata, 1)
        document.volume_changed.connect(self._on_volume)
        if document.volume is not None:
            self._on_volume(document.volume)

    def text(self, row: str) -> str:
        """The text shown in ``row``."""
        return self._labels[row].text()

    def _on_volume(self, volume: Volume) -> None:
        reference = self._document.reference
        source = reference.describe() if reference is not None else "—"
        for row, text in describe_volume(volume, source).items():
            self._labels[row].setText(text)
        lines = [
            f"{key}: {value}"
            for key, value in sorted(volume.metadata.items(), key=lambda kv: str(kv[0]))
        ]
        self.metadata.setPlainText("\n".join(lines))
