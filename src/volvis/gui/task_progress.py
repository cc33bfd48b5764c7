"""The status bar's view of one task runner: what its job does, how far it got, and Cancel."""

from __future__ import annotations

from PySide6.QtWidgets import QHBoxLayout, QLabel, QProgressBar, QPushButton, QWidget

from volvis.gui.tasks import TaskRunner

#: Width of the progress bar, pixels.
BAR_WIDTH_PX = 180


class TaskProgress(QWidget):
    """Shows the running job of ``runner`` and hides while none runs; Cancel cancels that job.

    Parameters
    ----------
    runner
        The runner whose job this shows.
    cancel_tip
        The Cancel button's tooltip (which job it stops).
    """

    def __init__(self, runner: TaskRunner, cancel_tip: str, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.label = QLabel()
        self.bar = QProgressBar()
        self.bar.setFixedWidth(BAR_WIDTH_PX)
        self.bar.setTextVisible(True)
        self.cancel_button = QPushButton("Cancel")
        self.cancel_button.setToolTip(cancel_tip)
        layout = QHBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        for widget in (self.label, self.bar, self.cancel_button):
            layout.addWidget(widget)
        self.cancel_button.clicked.connect(runner.cancel)
        runner.started.connect(self._on_started)
        runner.progressed.connect(self._on_progress)
        runner.ended.connect(self.hide)
        self.hide()

    def _on_started(self, label: str) -> None:
        self._on_progress(None, label)
        self.show()

    def _on_progress(self, fraction: float | None, text: str) -> None:
        if fraction is None:
            self.bar.setRange(0, 0)
        else:
            self.bar.setRange(0, 1000)
            self.bar.setValue(int(fraction * 1000))
        self.bar.setFormat("%p%" if fraction is not None else "")
        self.label.setText(text)
