"""The volume panel: dimensions, spacing, type, values, size, source, the crop box, the
clipping planes and header."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from PySide6.QtCore import Qt
from PySide6.QtWidgets import (
    QFormLayout,
    QLabel,
    QTreeWidget,
    QTreeWidgetItem,
    QVBoxLayout,
    QWidget,
)

from volvis.document import Document
from volvis.gui.panels.clip_planes import ClipPlanesGroup
from volvis.gui.panels.crop_box import CropBoxGroup
from volvis.model.volume import Volume


def describe_volume(volume: Volume, source: str) -> dict[str, str]:
    """The rows of the panel: label → text."""
    nx, ny, nz = volume.shape_xyz
    low, high = volume.value_range
    unit = volume.length_unit
    return {
        "Name": volume.name,
        "Source": source,
        "Dimensions": f"{nx} × {ny} × {nz} voxels (x × y × z)",
        "Spacing": " × ".join(f"{s:.4g}" for s in volume.spacing) + f" {unit}",
        "Extent": " × ".join(f"{e:.4g}" for e in volume.extent_xyz) + f" {unit}",
        "Voxel type": str(volume.data.dtype),
        "Values": f"{low:.6g} … {high:.6g}",
        "Size": f"{volume.nbytes / 2**20:.1f} MiB",
    }


def value_text(value: Any) -> str:
    """A metadata value in words: numbers to 6 digits, sequences space-separated."""
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, list | tuple):
        return "  ".join(value_text(item) for item in value)
    return str(value)


def _rows(value: Any) -> list[tuple[Any, Any]] | None:
    """The child rows of a mapping (sorted by key), of a matrix (by row) or of a list of
    mappings (by entry: the levels of a pyramid), else None."""
    if isinstance(value, Mapping):
        return sorted(value.items(), key=lambda kv: str(kv[0]))
    if isinstance(value, list | tuple) and value and isinstance(value[0], list | tuple | Mapping):
        return list(enumerate(value))
    return None


def metadata_items(metadata: Mapping[Any, Any]) -> list[QTreeWidgetItem]:
    """Tree rows ``key | value`` of reader metadata; a nested mapping, matrix or list of
    mappings gets child rows."""
    return _items(_rows(metadata) or [])


def _items(rows: list[tuple[Any, Any]]) -> list[QTreeWidgetItem]:
    """One tree item per ``(key, value)`` row, with the value's own rows as children."""
    items = []
    for key, value in rows:
        children = _rows(value)
        text = "" if children is not None else value_text(value)
        item = QTreeWidgetItem([str(key).replace("_", " "), text])
        item.addChildren(_items(children or []))
        items.append(item)
    return items


class VolumeInfoPanel(QWidget):
    """Facts about the loaded volume, the crop box and clipping planes, and the reader
    metadata."""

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
        self.metadata = QTreeWidget()
        self.metadata.setHeaderLabels(["Key", "Value"])
        self.metadata.setColumnCount(2)
        self.metadata.setAlternatingRowColors(True)
        layout = QVBoxLayout(self)
        layout.addLayout(self._form)
        self.crop = CropBoxGroup(document)
        layout.addWidget(self.crop)
        self.planes = ClipPlanesGroup(document)
        layout.addWidget(self.planes)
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
        self.metadata.clear()
        self.metadata.addTopLevelItems(metadata_items(volume.metadata))
        self.metadata.expandAll()
        self.metadata.resizeColumnToContents(0)
