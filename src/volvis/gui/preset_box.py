"""The preset box of a transfer-function tab: choose a preset, or remove a saved one.

The box lists the presets of its tab's kind (1-D or 2-D) that fit the open volume
(:func:`volvis.io.presets.presets_for`: built-in and saved, CT presets only for CT data), after
any entries of the tab's own (the 1-D tab's automatic TF). Choosing one applies it as one undo
step and leaves the box on its prompt. Its context menu (a right click) removes a saved preset
of its kind, after asking; built-in presets are not offered. The list is read again whenever
it opens, so presets saved or removed elsewhere show.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Literal

from PySide6.QtCore import QSignalBlocker
from PySide6.QtGui import QContextMenuEvent
from PySide6.QtWidgets import QComboBox, QMenu, QMessageBox, QWidget

from volvis.analysis.presets import apply_preset
from volvis.document import Document
from volvis.io.presets import PresetError, presets_for, remove_preset, saved_presets
from volvis.model.preset import Preset

#: The settings section a box's presets set.
Section = Literal["tf1d", "tf2d"]
#: What the box shows while nothing is chosen.
PROMPT = "choose…"


class PresetBox(QComboBox):
    """The presets of one kind that fit the document's volume, applied when chosen.

    Parameters
    ----------
    document
        The session whose volume the presets must fit and whose settings they change.
    section
        ``"tf1d"`` or ``"tf2d"``: which presets are listed (those that have that function).
    extras
        Entries listed first, by their text, with what choosing each does.
    apply
        What choosing a preset does (given the preset; the volume is open); default: apply it
        to the document's settings (``apply_preset``) as one undo step.
    """

    def __init__(
        self,
        document: Document,
        section: Section,
        extras: Mapping[str, Callable[[], None]] | None = None,
        apply: Callable[[Preset], None] | None = None,
        parent: QWidget | None = None,
    ) -> None:
        super().__init__(parent)
        self._document = document
        self._apply = apply or self._apply_to_settings
        self._section = section
        self._extras = dict(extras or {})
        self._presets: dict[str, Preset] = {}
        self.setPlaceholderText(PROMPT)
        self.activated.connect(self._choose)
        document.volume_changed.connect(lambda _volume: self.refresh())
        self.refresh()

    def refresh(self) -> None:
        """List the presets of this kind that fit the current volume (none without a volume)."""
        volume = self._document.volume
        found = () if volume is None else presets_for(volume)
        self._presets = {p.name: p for p in found if getattr(p, self._section) is not None}
        with QSignalBlocker(self):
            self.clear()
            self.addItems([*self._extras, *self._presets] if volume is not None else [])
            self.setCurrentIndex(-1)

    def showPopup(self) -> None:
        """Open the list, read again first."""
        self.refresh()
        super().showPopup()

    def removable(self) -> tuple[str, ...]:
        """The names of the saved presets of this kind, which the context menu removes."""
        return tuple(p.name for p in saved_presets() if getattr(p, self._section) is not None)

    def removal_menu(self) -> QMenu:
        """A menu with one "Remove saved preset" action per saved preset of this kind."""
        menu = QMenu(self)
        names = self.removable()
        for name in names:
            menu.addAction(f"Remove saved preset {name!r}…", lambda name=name: self.remove(name))
        if not names:
            menu.addAction("No saved presets to remove").setEnabled(False)
        return menu

    def contextMenuEvent(self, event: QContextMenuEvent) -> None:
        self.removal_menu().exec(event.globalPos())

    def remove(self, name: str) -> None:
        """Ask, then delete the saved preset ``name`` (a problem is shown in a message box)."""
        answer = QMessageBox.question(
            self, "Remove preset", f"Remove the saved preset {name!r}? Its file is deleted."
        )
        if answer != QMessageBox.StandardButton.Yes:
            return
        try:
            remove_preset(name)
        except PresetError as error:
            QMessageBox.critical(self, "Cannot remove the preset", str(error))
        self.refresh()

    def _choose(self, index: int) -> None:
        name = self.itemText(index)
        volume = self._document.volume
        if name in self._extras:
            self._extras[name]()
        elif volume is not None and name in self._presets:
            self._apply(self._presets[name])
        with QSignalBlocker(self):
            self.setCurrentIndex(-1)

    def _apply_to_settings(self, preset: Preset) -> None:
        """Apply ``preset`` to the document's settings."""
        settings = apply_preset(self._document.settings, preset, self._document.volume)
        self._document.replace_settings(settings)
