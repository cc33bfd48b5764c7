"""GUI test fixtures: offscreen Qt, small volumes, a document, a private preferences file."""

from __future__ import annotations

import os

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

import numpy as np
import pytest

from volvis.data import nested_shells
from volvis.document import Document
from volvis.model import RenderSettings, Volume
from volvis.model.scene import VolumeReference
from volvis.model.settings import ImageSettings


@pytest.fixture(scope="session")
def small_volume() -> Volume:
    """A 24³ volume of nested shells: several materials, real gradients."""
    return nested_shells(24)


@pytest.fixture
def doc(small_volume: Volume) -> Document:
    """A document showing the small volume at 48×40 pixels."""
    document = Document()
    settings = RenderSettings.for_volume(small_volume, image=ImageSettings(width=48, height=40))
    document.open(small_volume, VolumeReference(demo=True, sha256=small_volume.sha256), settings)
    return document


@pytest.fixture
def volume_file(tmp_path, small_volume: Volume) -> str:
    """The small volume saved as a NumPy file."""
    path = tmp_path / "shells.npy"
    np.save(path, np.asarray(small_volume.data))
    return str(path)


@pytest.fixture
def preferences(tmp_path):
    """A QSettings file of the test's own, so no test touches the user's volvis settings."""
    from PySide6.QtCore import QSettings

    return QSettings(str(tmp_path / "volvis.ini"), QSettings.Format.IniFormat)


@pytest.fixture
def answers(monkeypatch):
    """The message boxes replaced by a recorder (``gui_fakes.Answers``)."""
    from tests.gui.gui_fakes import Answers

    return Answers().install(monkeypatch)


@pytest.fixture
def window(qtbot, preferences, answers):
    """A new main window on screen at 760×520 (no volume); unsaved changes are dropped."""
    from volvis.gui.main_window import MainWindow

    main = MainWindow(preferences)
    qtbot.addWidget(main)
    main.resize(760, 520)
    main.show()
    qtbot.waitExposed(main)
    yield main
    main.document.mark_saved(main.document.scene_path or "unused.json")
    main.close()


@pytest.fixture
def shown_window(qtbot, monkeypatch, preferences, doc):
    """A main window showing ``doc``, on screen; unsaved changes are discarded at the end."""
    from PySide6.QtWidgets import QMessageBox

    from volvis.gui.main_window import MainWindow

    discard = QMessageBox.StandardButton.Discard
    monkeypatch.setattr(QMessageBox, "question", lambda *_args, **_kwargs: discard)
    main = MainWindow(preferences, doc)
    qtbot.addWidget(main)
    main.show()
    qtbot.waitExposed(main)
    yield main
    main.close()


@pytest.fixture
def panel(qtbot, still_doc):
    """The Volume panel on the test module's ``still_doc`` fixture, kept alive by ``qtbot``."""
    from volvis.gui.panels import VolumeInfoPanel

    widget = VolumeInfoPanel(still_doc)
    qtbot.addWidget(widget)
    return widget


@pytest.fixture
def planes(panel):
    """The Volume panel's clipping planes section (the panel fixture keeps the panel alive)."""
    return panel.planes
