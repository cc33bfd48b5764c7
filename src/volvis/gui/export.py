"""Export image…: the size dialog and the job that renders at that size and writes the PNG."""

from __future__ import annotations

import os

from PySide6.QtWidgets import (
    QDialog,
    QDialogButtonBox,
    QFormLayout,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QWidget,
)

from volvis.gui.tasks import Task, TaskCancelled
from volvis.gui.widgets import guard_wheels, int_spin
from volvis.io.png import write_png
from volvis.model.scene import Scene
from volvis.model.settings import RenderSettings
from volvis.model.volume import Volume
from volvis.render import RenderCancelled, render
from volvis.render.build import current_build


def settings_at_size(settings: RenderSettings, width: int, height: int) -> RenderSettings:
    """``settings`` at ``width × height`` pixels (same framing: the zoom follows the short side)."""
    image = settings.image.model_copy(update={"width": int(width), "height": int(height)})
    return settings.model_copy(update={"image": image})


def scene_at_size(scene: Scene, width: int, height: int) -> Scene:
    """``scene`` at ``width × height`` pixels (:func:`settings_at_size`)."""
    sized = settings_at_size(scene.settings, width, height)
    return Scene.model_validate({**dict(scene), "settings": sized})


def export_png(volume: Volume, scene: Scene, path: str | os.PathLike[str], task: Task) -> str:
    """Render ``scene`` at full resolution and write it to ``path`` with the scene embedded."""
    task.progress(0.0, "Rendering the image")
    try:
        result = render(
            volume,
            scene.settings,
            progress=lambda fraction: task.progress(fraction, "Rendering the image"),
            cancel=lambda: task.cancelled,
        )
    except RenderCancelled:
        raise TaskCancelled from None
    task.progress(None, "Writing the PNG")
    write_png(path, result.rgba8(), scene.model_copy(update={"build": current_build()}))
    return os.fspath(path)


class ExportDialog(QDialog):
    """Asks for the exported image's size; starts at the scene's size."""

    def __init__(self, width: int, height: int, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setWindowTitle("Export image")
        self._base = (width, height)
        self.width_field = int_spin(1, 16384, 16, " px")
        self.height_field = int_spin(1, 16384, 16, " px")
        self.width_field.setValue(width)
        self.height_field.setValue(height)
        scales = QHBoxLayout()
        for factor in (1, 2, 4):
            button = QPushButton(f"{factor}×")
            button.clicked.connect(lambda _checked=False, f=factor: self.scale(f))
            scales.addWidget(button)
        buttons = QDialogButtonBox(
            QDialogButtonBox.StandardButton.Ok | QDialogButtonBox.StandardButton.Cancel
        )
        buttons.accepted.connect(self.accept)
        buttons.rejected.connect(self.reject)
        form = QFormLayout(self)
        form.addRow("Width", self.width_field)
        form.addRow("Height", self.height_field)
        form.addRow("Scale", scales)
        form.addRow(QLabel("The PNG carries its scene, so it can be reopened and re-rendered."))
        form.addRow(buttons)
        guard_wheels(self)

    def scale(self, factor: int) -> None:
        """Set the size to ``factor`` times the scene's size."""
        self.width_field.setValue(self._base[0] * factor)
        self.height_field.setValue(self._base[1] * factor)

    def size_px(self) -> tuple[int, int]:
        """The chosen ``(width, height)``."""
        return self.width_field.value(), self.height_field.value()
