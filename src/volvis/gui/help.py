"""The Help menu's dialogs: the keyboard and mouse reference, and About volvis."""

from __future__ import annotations

from collections.abc import Sequence
from html import escape

import PySide6
from PySide6.QtCore import qVersion
from PySide6.QtGui import QKeySequence
from PySide6.QtWidgets import (
    QDialog,
    QDialogButtonBox,
    QHeaderView,
    QMenuBar,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from volvis.render.build import current_build
from volvis.render.kernel_cache import cache_folder

Row = tuple[str, str]


def shortcut_rows(menu_bar: QMenuBar) -> list[Row]:
    """``(keys, menu entry)`` of every menu action with a shortcut, in menu order."""
    rows = []
    for menu_action in menu_bar.actions():
        menu = menu_action.menu()
        title = menu_action.text().replace("&", "")
        for action in menu.actions():
            if not action.shortcut().isEmpty():
                keys = action.shortcut().toString(QKeySequence.SequenceFormat.NativeText)
                rows.append((keys, f"{title} ▸ {action.text().replace('&', '')}"))
    return rows


class KeyboardDialog(QDialog):
    """Help ▸ Keyboard and mouse: a table of the shortcuts, then the pointer gestures.

    Parameters
    ----------
    shortcuts, gestures, slice_gestures
        ``(keys or gesture, what it does)`` rows: the menus', the render view's and the slice
        views'.
    parent
        The window it belongs to.
    """

    def __init__(
        self,
        shortcuts: Sequence[Row],
        gestures: Sequence[Row],
        parent: QWidget | None = None,
        *,
        slice_gestures: Sequence[Row] = (),
    ) -> None:
        super().__init__(parent)
        self.setWindowTitle("Keyboard and mouse")
        rows = [
            *shortcuts,
            *(("Render view: " + gesture, what) for gesture, what in gestures),
            *(("Slice views: " + gesture, what) for gesture, what in slice_gestures),
        ]
        self.table = QTableWidget(len(rows), 2)
        self.table.setHorizontalHeaderLabels(["Keys or gesture", "Does"])
        self.table.verticalHeader().hide()
        self.table.setEditTriggers(QTableWidget.EditTrigger.NoEditTriggers)
        for row, cells in enumerate(rows):
            for column, text in enumerate(cells):
                self.table.setItem(row, column, QTableWidgetItem(text))
        self.table.resizeColumnsToContents()
        self.table.horizontalHeader().setSectionResizeMode(1, QHeaderView.ResizeMode.Stretch)
        buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Close)
        buttons.rejected.connect(self.reject)
        layout = QVBoxLayout(self)
        layout.addWidget(self.table)
        layout.addWidget(buttons)
        self.resize(520, 480)

    def rows(self) -> list[Row]:
        """The rows shown."""
        return [
            (self.table.item(row, 0).text(), self.table.item(row, 1).text())
            for row in range(self.table.rowCount())
        ]


def about_text() -> str:
    """Help ▸ About volvis (rich text): the versions this build runs and its kernel cache."""
    build = current_build()
    lines = [
        f"<b>volvis {escape(build.volvis)}</b>: volume ray casting",
        f"Renderer sources {escape(build.sources[:12])}",
        f"Numba {escape(build.numba)}, llvmlite {escape(build.llvmlite)}, CPU {escape(build.cpu)}",
        f"Qt {escape(qVersion())}, PySide6 {escape(PySide6.__version__)}",
        f"Kernel cache: {escape(str(cache_folder()))}",
    ]
    return "<br>".join(lines)
