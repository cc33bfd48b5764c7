"""Export movie…: the dialog for the camera path, frames and size, and the job that writes it.

The frames and the file come from the code of ``volvis animate``: the camera paths of
:mod:`volvis.interaction.camera_paths` and :func:`volvis.report.movie.write_movie`.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from PySide6.QtGui import QStandardItemModel
from PySide6.QtWidgets import (
    QComboBox,
    QDialog,
    QDialogButtonBox,
    QFileDialog,
    QFormLayout,
    QLabel,
    QWidget,
)

from volvis.gui.export import settings_at_size
from volvis.gui.tasks import Task, TaskCancelled
from volvis.gui.widgets import guard_wheels, int_spin
from volvis.interaction.camera_paths import AXES, camera_tour, turntable
from volvis.model.camera import Camera
from volvis.model.settings import RenderSettings
from volvis.model.volume import Volume
from volvis.render import RenderCancelled
from volvis.report.movie import MOVIE_FORMATS, write_movie

#: The camera paths the dialog offers, by the data of their entries.
TURNTABLE, HISTORY = "turntable", "history"


def movie_filter() -> str:
    """The save dialog's filter: one entry per movie format."""
    return ";;".join(f"{name} (*{suffix})" for suffix, name in MOVIE_FORMATS.items())


def with_movie_suffix(path: str, chosen_filter: str) -> str:
    """``path``, ending in the chosen filter's suffix unless it ends in a movie suffix already."""
    if Path(path).suffix.lower() in MOVIE_FORMATS:
        return path
    return path + next(
        (suffix for suffix in MOVIE_FORMATS if f"*{suffix}" in chosen_filter),
        next(iter(MOVIE_FORMATS)),
    )


def export_movie(
    volume: Volume,
    frames: Sequence[RenderSettings],
    fps: int,
    path: str,
    task: Task,
    cluster: Any = None,
) -> str:
    """Render ``frames`` (on the Dask cluster of the ``distributed.Client`` ``cluster``, if
    given: Renderer ▸ Render on) and write them to ``path`` at ``fps``; a cancel leaves no
    file."""

    def report(fraction: float) -> None:
        frame = min(int(fraction * len(frames)) + 1, len(frames))
        task.progress(fraction, f"Rendering frame {frame} of {len(frames)}")

    report(0.0)
    try:
        write_movie(
            path, volume, frames, fps, progress=report, cancel=lambda: task.cancelled,
            cluster=cluster,
        )  # fmt: skip
    except RenderCancelled:
        raise TaskCancelled from None
    return os.fspath(path)


class MovieDialog(QDialog):
    """Asks for the movie's camera path, its frames, frame rate and size.

    Parameters
    ----------
    settings
        The scene's settings: every frame shows them, seen from the path's cameras.
    cameras
        The distinct cameras of the undo history, oldest first (the history path needs two).
    """

    def __init__(
        self, settings: RenderSettings, cameras: Sequence[Camera], parent: QWidget | None = None
    ) -> None:
        super().__init__(parent)
        self.setWindowTitle("Export movie")
        self._settings = settings
        self._cameras = list(cameras)
        self.path_box = QComboBox()
        self.path_box.addItem("Turntable", TURNTABLE)
        self.path_box.addItem(f"Through the undo history's views ({len(cameras)})", HISTORY)
        model = self.path_box.model()
        if len(cameras) < 2 and isinstance(model, QStandardItemModel):
            model.item(1).setEnabled(False)
            model.item(1).setToolTip("Turn or zoom the view first: the history has one view")
        self.axis_box = QComboBox()
        for name in AXES:
            self.axis_box.addItem(f"{name} axis of the volume", name)
        self.axis_box.setCurrentIndex(self.axis_box.findData("y"))
        self.frames_field = int_spin(1, 3600)
        self.frames_field.setValue(36)
        self.moves_field = int_spin(1, 600)
        self.moves_field.setValue(12)
        self.moves_field.setToolTip("1 steps from view to view; more glide between them")
        self.fps_field = int_spin(1, 120, 1, " fps")
        self.fps_field.setValue(24)
        self.width_field = int_spin(1, 8192, 16, " px")
        self.height_field = int_spin(1, 8192, 16, " px")
        self.width_field.setValue(settings.image.width)
        self.height_field.setValue(settings.image.height)
        self.summary = QLabel()
        buttons = QDialogButtonBox(
            QDialogButtonBox.StandardButton.Ok | QDialogButtonBox.StandardButton.Cancel
        )
        buttons.accepted.connect(self.accept)
        buttons.rejected.connect(self.reject)
        self._form = QFormLayout(self)
        self._form.addRow("Camera path", self.path_box)
        self._form.addRow("Turn about", self.axis_box)
        self._form.addRow("Frames", self.frames_field)
        self._form.addRow("Frames per move", self.moves_field)
        self._form.addRow("Frame rate", self.fps_field)
        self._form.addRow("Width", self.width_field)
        self._form.addRow("Height", self.height_field)
        self._form.addRow(self.summary)
        self._form.addRow(buttons)
        self.path_box.currentIndexChanged.connect(self._update)
        for field in (self.frames_field, self.moves_field, self.fps_field):
            field.valueChanged.connect(self._update)
        guard_wheels(self)
        self._update()

    @property
    def history(self) -> bool:
        """Whether the movie follows the undo history's views (else it is a turntable)."""
        return self.path_box.currentData() == HISTORY

    def frames(self) -> list[RenderSettings]:
        """Each frame's settings, at the chosen size, along the chosen camera path."""
        sized = settings_at_size(self._settings, *self.size_px())
        if self.history:
            return camera_tour(sized, self._cameras, self.moves_field.value())
        return turntable(sized, self.axis_box.currentData(), self.frames_field.value())

    def fps(self) -> int:
        """The chosen frame rate, frames per second."""
        return self.fps_field.value()

    def size_px(self) -> tuple[int, int]:
        """The chosen ``(width, height)``."""
        return self.width_field.value(), self.height_field.value()

    def _update(self) -> None:
        for field, turntable_row in (
            (self.axis_box, True),
            (self.frames_field, True),
            (self.moves_field, False),
        ):
            self._form.setRowVisible(field, turntable_row != self.history)
        count = len(self.frames())
        self.summary.setText(f"{count} frames, {count / self.fps():.1f} s")
        self.adjustSize()


def ask_movie(
    parent: QWidget, settings: RenderSettings, cameras: Sequence[Camera], folder: str
) -> tuple[str, list[RenderSettings], int] | None:
    """Ask for the movie and its file: ``(path, frames, fps)``, or None when the user cancels."""
    dialog = MovieDialog(settings, cameras, parent)
    if dialog.exec() != QDialog.DialogCode.Accepted:
        return None
    path, chosen = QFileDialog.getSaveFileName(parent, "Export movie", folder, movie_filter())
    if not path:
        return None
    return with_movie_suffix(path, chosen), dialog.frames(), dialog.fps()
