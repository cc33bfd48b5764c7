"""The main window: the render view, the docked panels, menus, status bar and file handling."""

from __future__ import annotations

import logging
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from PySide6.QtCore import QEvent, QObject, QSettings, Qt, QTimer
from PySide6.QtGui import QAction, QCloseEvent, QDragEnterEvent, QDropEvent, QKeySequence
from PySide6.QtWidgets import (
    QApplication,
    QDialog,
    QDockWidget,
    QFileDialog,
    QLabel,
    QMainWindow,
    QMenu,
    QMessageBox,
    QSizePolicy,
    QSplitter,
    QTabWidget,
    QWidget,
)

from volvis.document import Document
from volvis.gui import loading
from volvis.gui.cluster import ClusterLink, where_text
from volvis.gui.export import ExportDialog, export_png, scene_at_size, settings_at_size
from volvis.gui.frames import IDLE_DELAY_MS, FrameScheduler
from volvis.gui.help import KeyboardDialog, about_text, shortcut_rows
from volvis.gui.loading import Loaded
from volvis.gui.movie import ask_movie, export_movie
from volvis.gui.overlays import OVERLAY_TEXTS, Overlay
from volvis.gui.panels import RendererPanel, VolumeInfoPanel
from volvis.gui.probe import ProbeReader
from volvis.gui.render_view import GESTURES, RenderView
from volvis.gui.render_worker import RenderWorker
from volvis.gui.slice_views import SLICE_GESTURES, SliceViews
from volvis.gui.task_progress import TaskProgress
from volvis.gui.tasks import Task, TaskRunner
from volvis.gui.tf1d_editor import TF1DEditor
from volvis.gui.tf2d_editor import TF2DEditor
from volvis.gui.widgets import SECTION_NAMES, guard_wheels
from volvis.interaction import STANDARD_VIEWS, distinct_cameras, reset, standard_view
from volvis.interaction.views import first_view
from volvis.io import VolumeReadError, supported_formats
from volvis.io.common import format_bytes
from volvis.io.errors import DataOutsideFolder
from volvis.io.png import PngError
from volvis.io.scenes import SceneFileError, save_scene
from volvis.model.camera import Projection
from volvis.model.memory import MEMORY_BUDGET_BYTES, SizeError, parse_size
from volvis.model.settings import ImageSettings, RenderSettings
from volvis.model.volume import Volume
from volvis.render.bricked import BrickFrame, level_text
from volvis.render.budget import TARGET_FRAME_MS
from volvis.render.frame_queue import FrameRequest
from volvis.render.levels import detail_label
from volvis.render.preview import preview_image, preview_label
from volvis.render.registry import MODES
from volvis.render.warmup import compile_elsewhere

#: Entries kept in File ▸ Open recent.
RECENT_LIMIT = 10
#: The widest frame time the status bar shows, and the padding and border of its labels (px).
_WIDEST_FRAME_TIME, _LABEL_PADDING_PX = "99999 ms", 14
#: Longest side of the image that follows the view, pixels.
FIT_LIMIT_PX = 2048
#: Scene files offered by the scene dialogs.
SCENE_FILTER = "volvis scenes (*.json *.png);;Scene JSON (*.json);;PNG written by volvis (*.png)"
#: Errors of a file the user can act on: their messages say what is wrong with it.
FILE_ERRORS = (VolumeReadError, SceneFileError, PngError, OSError)
#: How long a refusal stays in the status bar, milliseconds.
REFUSAL_MS = 6000
#: The share of the central area's width the slice views take when shown.
SLICE_VIEWS_SHARE = 1 / 3

logger = logging.getLogger(__name__)


def open_filter() -> str:
    """The Open… dialog's filter: every supported format, then each one, then all files."""
    rows, patterns = [], []
    for info in supported_formats():
        globs = " ".join(f"*{suffix}" for suffix in info.suffixes)
        if globs:
            rows.append(f"{info.name} ({globs})")
            patterns.append(globs)
    return ";;".join([f"All volumes ({' '.join(patterns)})", *rows, "All files (*)"])


def history_text(verb: str, sections: tuple[str, ...]) -> str:
    """An Edit menu entry: ``verb`` and the sections its step changes (``"&Undo Camera"``)."""
    return " ".join([verb, ", ".join(SECTION_NAMES[name] for name in sections)]).rstrip()


def frame_text(request: FrameRequest, level: int = 0, bricks: BrickFrame | None = None) -> str:
    """The status bar's words for a frame: what it shows, the pyramid level it read (in bricks,
    or the level in memory), the level of detail it read if coarser, and its size
    (``"1/8 res · level 2: 128×128×34 voxels · 851×774"``)."""
    image, volume = request.settings.image, request.volume
    shape = volume.data.shape
    stored = "" if bricks is None else bricks.label()
    if bricks is None and volume.pyramid is not None:
        count = len(volume.pyramid.levels)
        stored = level_text(volume.pyramid_level, count, volume.shape_xyz, "in memory")
    parts = [request.label, stored, detail_label(level, shape), f"{image.width}×{image.height}"]
    return " · ".join(part for part in parts if part)


def technique_text(settings: RenderSettings) -> str:
    """The status bar's words for a frame's technique, and its cutting plane's front half:
    ``"Isosurface · front: Compositing (1-D transfer function) at 35%"``."""
    text = MODES[settings.mode].label
    cut = settings.clip.cut
    if cut is None:
        return text
    if cut.front.mode is None:
        return f"{text} · front hidden"
    return f"{text} · front: {MODES[cut.front.mode].label} at {cut.front.opacity:.0%}"


def problem_text(path: str, error: BaseException) -> str:
    """The message of ``error``, starting with the file's name when it does not name it."""
    text = str(error) or type(error).__name__
    return text if path in text or Path(path).name in text else f"{path}: {text}"


def load_problem_text(path: str, error: BaseException) -> str:
    """What went wrong opening ``path``: the file's problem, or that volvis failed on it."""
    if isinstance(error, MemoryError):
        return f"{path}: there is not enough memory to open it."
    if isinstance(error, FILE_ERRORS):
        return problem_text(path, error)
    detail = f"{type(error).__name__}: {error}" if str(error) else type(error).__name__
    return f"{path}: volvis failed unexpectedly while opening it ({detail})."


def edited_since(before: RenderSettings, after: RenderSettings) -> bool:
    """Whether ``after`` differs from ``before`` by more than the image size (which follows the
    window, :meth:`Document.resize_image`)."""
    return settings_at_size(before, after.image.width, after.image.height) != after


class MainWindow(QMainWindow):
    """The volvis application window.

    Parameters
    ----------
    preferences
        Where window geometry, recent files and the idle delay persist (the user's volvis
        settings unless given; tests pass a private file).
    document
        The session state (a new one unless given).
    """

    def __init__(
        self, preferences: QSettings | None = None, document: Document | None = None
    ) -> None:
        super().__init__()
        self.preferences = preferences if preferences is not None else QSettings("volvis", "volvis")
        self.document = document if document is not None else Document()
        self.worker = RenderWorker(
            parent=self, prepare_function=compile_elsewhere, preview_function=preview_image
        )
        self._frame_volume: Any = None
        self.scheduler = FrameScheduler(self.document, self.worker, parent=self)
        self.cluster = ClusterLink(self)
        self.loads = TaskRunner(self)
        self.exports = TaskRunner(self)
        self.view = RenderView(self.document, self)
        self.probe = ProbeReader(self.document, self.view, self)
        self.slice_views = SliceViews(self.document)
        self.central = QSplitter(Qt.Orientation.Horizontal)
        self.central.setChildrenCollapsible(False)
        self.central.addWidget(self.view)
        self.central.addWidget(self.slice_views)
        self.setCentralWidget(self.central)
        self.setAcceptDrops(True)
        self.last_frame: Any = None
        self._build_docks()
        self._build_status_bar()
        self._build_menus()
        self._connect()
        self._restore_preferences()
        self._update_title()
        QApplication.instance().installEventFilter(self)

    # -- construction -----------------------------------------------------------------------

    def _build_docks(self) -> None:
        self.info_panel = VolumeInfoPanel(self.document)
        self.renderer_panel = RendererPanel(self.document)
        self.tf1d_editor = TF1DEditor(self.document)
        self.tf2d_editor = TF2DEditor(self.document)
        self.docks: dict[str, QDockWidget] = {}
        previous = None
        for title, widget in (
            ("Volume", self.info_panel),
            ("Renderer", self.renderer_panel),
            ("Transfer function", self.tf1d_editor),
            ("2-D transfer function", self.tf2d_editor),
        ):
            dock = QDockWidget(title, self)
            dock.setObjectName(f"dock-{title}")
            dock.setWidget(widget)
            dock.setFeatures(
                QDockWidget.DockWidgetFeature.DockWidgetMovable
                | QDockWidget.DockWidgetFeature.DockWidgetFloatable
                | QDockWidget.DockWidgetFeature.DockWidgetClosable
            )
            dock.toggleViewAction().triggered.connect(
                lambda shown, dock=dock: dock.raise_() if shown else None
            )
            guard_wheels(widget)
            self.addDockWidget(Qt.DockWidgetArea.RightDockWidgetArea, dock)
            if previous is not None:
                self.tabifyDockWidget(previous, dock)
            previous = dock
            self.docks[title] = dock
        self.setTabPosition(Qt.DockWidgetArea.RightDockWidgetArea, QTabWidget.TabPosition.North)
        self.docks["Renderer"].raise_()

    def _build_status_bar(self) -> None:
        bar = self.statusBar()
        self.probe_label = QLabel()
        self.probe_label.setToolTip("What the pixel under the pointer shows")
        self.probe_label.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Preferred)
        bar.addWidget(self.probe_label, 1)
        self.preparing_label = QLabel()
        self.preparing_label.hide()
        bar.addPermanentWidget(self.preparing_label)
        self.mode_label = QLabel()
        self.mode_label.setToolTip("The technique of the frame on screen")
        self.frame_label = QLabel("—")
        self.where_label = QLabel()
        self.where_label.setToolTip(
            "Where the frame on screen was cast: the Dask cluster's workers and the time it took "
            "them, sending and merging included (Renderer ▸ Render on)"
        )
        self.where_label.hide()
        self.resolution_label = QLabel("—")
        self.dims_label = QLabel("no volume")
        self.load_progress = TaskProgress(self.loads, "Stop opening; the current scene stays")
        self.export_progress = TaskProgress(self.exports, "Stop the export; no file is left")
        for widget in (self.load_progress, self.export_progress):
            bar.addPermanentWidget(widget)
        labels = (
            self.mode_label, self.frame_label, self.where_label, self.resolution_label,
            self.dims_label,
        )  # fmt: skip
        for label in labels:
            label.setStyleSheet("padding: 0 6px; border-left: 1px solid palette(mid);")
            bar.addPermanentWidget(label)
        # Room for any frame time, so the label neither clips nor jumps from frame to frame.
        widest = self.frame_label.fontMetrics().horizontalAdvance(_WIDEST_FRAME_TIME)
        self.frame_label.setMinimumWidth(widest + _LABEL_PADDING_PX)

    def _action(
        self,
        menu: QMenu,
        text: str,
        slot: Callable[[], Any],
        shortcut: QKeySequence | str | None = None,
        tip: str = "",
    ) -> QAction:
        action = QAction(text, self)
        if shortcut is not None:
            action.setShortcut(QKeySequence(shortcut))
        action.setStatusTip(tip)
        action.triggered.connect(lambda _checked=False: slot())
        menu.addAction(action)
        return action

    def _build_menus(self) -> None:
        menus = self.menuBar()
        file_menu = menus.addMenu("&File")
        self._action(
            file_menu,
            "&Open…",
            self.open_dialog,
            QKeySequence.StandardKey.Open,
            "Open a volume file",
        )
        self._action(
            file_menu,
            "Open &folder…",
            self.open_folder_dialog,
            "Ctrl+Shift+D",
            "Open a DICOM series, a folder of TIFF slices or an OME-Zarr image (.ome.zarr)",
        )
        self._action(
            file_menu, "Open d&emo", self.open_demo, "Ctrl+Shift+E", "The built-in piggy bank"
        )
        self.recent_menu = file_menu.addMenu("Open &recent")
        file_menu.addSeparator()
        self._action(file_menu, "Open &scene…", self.open_scene_dialog, "Ctrl+Shift+O")
        self.save_action = self._action(
            file_menu, "&Save scene", self.save_scene, QKeySequence.StandardKey.Save
        )
        self.save_as_action = self._action(
            file_menu, "Save scene &as…", self.save_scene_as, "Ctrl+Shift+S"
        )
        self.export_action = self._action(file_menu, "&Export image…", self.export_dialog, "Ctrl+E")
        self.movie_action = self._action(
            file_menu,
            "Export &movie…",
            self.movie_dialog,
            "Ctrl+Shift+M",
            "A turntable or the undo history's views as an MP4 or GIF",
        )
        file_menu.addSeparator()
        self._action(file_menu, "&Quit", self.close, QKeySequence.StandardKey.Quit)
        edit_menu = menus.addMenu("&Edit")
        self.undo_action = self._action(edit_menu, "&Undo", self.document.undo, "Ctrl+Z")
        self.redo_action = self._action(edit_menu, "&Redo", self.document.redo, "Ctrl+Shift+Z")
        view_menu = menus.addMenu("&View")
        self._action(view_menu, "&Reset camera", self.reset_camera, "Ctrl+0")
        for number, side in enumerate(STANDARD_VIEWS, start=1):
            self._action(
                view_menu,
                f"View from {side.upper()}",
                lambda side=side: self.look_from(side),
                f"Ctrl+{number}",
            )
        view_menu.addSeparator()
        self.perspective_action = self._action(
            view_menu, "&Perspective projection", self.toggle_perspective, "Ctrl+P"
        )
        self.perspective_action.setCheckable(True)
        self.slice_views_action = self._action(
            view_menu,
            "&Slice views",
            self._show_slice_views,
            "Ctrl+L",
            "Axial, coronal and sagittal slices beside the 3-D view, with a linked crosshair",
        )
        self.slice_views_action.setCheckable(True)
        view_menu.addSeparator()
        self.overlay_actions = {
            overlay: self._action(view_menu, text, lambda o=overlay: self._show_overlay(o))
            for overlay, text in OVERLAY_TEXTS.items()
        }
        for action in self.overlay_actions.values():
            action.setCheckable(True)
        view_menu.addSeparator()
        for dock in self.docks.values():
            view_menu.addAction(dock.toggleViewAction())
        help_menu = menus.addMenu("&Help")
        self._action(
            help_menu,
            "&Keyboard and mouse",
            self.show_keyboard_help,
            QKeySequence.StandardKey.HelpContents,
            "The shortcuts and the render view's gestures",
        )
        self._action(help_menu, "&About volvis", self.show_about)
        self._history_keys = [self.undo_action.shortcut(), self.redo_action.shortcut()]
        self._rebuild_recent_menu()
        self._update_actions()

    def _connect(self) -> None:
        doc = self.document
        doc.history_changed.connect(self._update_actions)
        doc.modified_changed.connect(lambda _modified: self._update_title())
        doc.scene_path_changed.connect(lambda _path: self._update_title())
        doc.volume_changed.connect(self._on_volume)
        doc.camera_changed.connect(
            lambda camera: self.perspective_action.setChecked(
                camera.projection is Projection.PERSPECTIVE
            )
        )
        self.probe.probed.connect(self._on_probe)
        self.probe.probed.connect(self.slice_views.follow_probe)
        self.worker.frame_ready.connect(self._on_frame)
        self.worker.frame_failed.connect(self._on_frame_failed)
        self.worker.preparing.connect(self._on_preparing)
        self.worker.preview_ready.connect(self._on_preview)
        self.worker.progressed.connect(self._on_render_progress)
        self.renderer_panel.fit_requested.connect(self.fit_image_to_view)
        self.renderer_panel.idle_delay_changed.connect(self._set_idle_delay)
        self.renderer_panel.frame_budget_changed.connect(self._set_frame_budget)
        self.renderer_panel.scheduler_changed.connect(self.cluster.connect_to)
        self.renderer_panel.memory_budget_changed.connect(self._set_memory_budget)
        self.cluster.connected.connect(self._on_cluster)
        self.cluster.failed.connect(self._on_cluster_failed)
        self.view.resized.connect(lambda _width, _height: self.fit_image_to_view())
        planes = self.info_panel.planes
        for widget in (self.view, self.slice_views):
            planes.selection_changed.connect(widget.select_plane)
            widget.select_plane(planes.selected)
        self.view.plane_clicked.connect(planes.list.setCurrentRow)

    def _restore_preferences(self) -> None:
        geometry = self.preferences.value("geometry")
        if geometry is not None:
            self.restoreGeometry(geometry)
        else:
            self.resize(1280, 820)
        state = self.preferences.value("window_state")
        if state is not None:
            self.restoreState(state)
        for overlay, action in self.overlay_actions.items():
            action.setChecked(self.preferences.value(f"overlay_{overlay}", True, type=bool))
            self._show_overlay(overlay)
        self.slice_views_action.setChecked(self.preferences.value("slice_views", False, type=bool))
        self._show_slice_views()
        delay = int(self.preferences.value("idle_delay_ms", IDLE_DELAY_MS))
        self.scheduler.idle_delay_ms = delay
        self.renderer_panel.set_idle_delay(delay)
        target_ms = int(self.preferences.value("frame_budget_ms", TARGET_FRAME_MS))
        self.scheduler.budget.target_ms = target_ms
        self.renderer_panel.set_frame_budget(target_ms)
        given = MEMORY_BUDGET_BYTES.get()  # `volvis gui --memory-budget` comes first
        if given is None:
            budget = str(self.preferences.value("memory_budget", ""))
            self.renderer_panel.set_memory_budget(budget)
            self._set_memory_budget(budget, quiet=True)
        else:
            self.renderer_panel.set_memory_budget(str(given))
        address = str(self.preferences.value("scheduler_address", ""))
        self.renderer_panel.set_scheduler(address)
        self.cluster.connect_to(address)

    def _set_memory_budget(self, text: str, quiet: bool = False) -> None:
        """Renderer ▸ Memory for volumes: the budget of the volumes opened from now on (""
        the default), kept in the preferences; a size that is not one is a dialog."""
        try:
            budget = parse_size(text) if text else None
        except SizeError as error:
            QMessageBox.warning(
                self, "Memory for volumes", f"{error}. Give a size such as 4GiB, 512MB or 25%."
            )
            self.renderer_panel.set_memory_budget(str(self.preferences.value("memory_budget", "")))
            return
        MEMORY_BUDGET_BYTES.set(budget)  # the loading tasks copy this context
        self.preferences.setValue("memory_budget", text)
        if not quiet:
            shown = "the default" if budget is None else format_bytes(budget)
            self.statusBar().showMessage(f"Volumes opened from now on may take {shown}", 8000)

    # -- opening ----------------------------------------------------------------------------

    def open_path(self, path: str | os.PathLike[str]) -> None:
        """Open a volume file or DICOM folder, or a scene (``.json`` or a volvis PNG)."""
        path = os.fspath(path)
        if loading.is_scene_path(path):
            self.open_scene(path)
        else:
            self.open_volume(path)

    def open_volume(
        self, path: str | os.PathLike[str], *, allow_outside_folder: bool = False
    ) -> None:
        """Read a volume in the background and show it with its default settings
        (``allow_outside_folder``: its header may name a data file outside its folder)."""
        path = os.fspath(path)
        self._load(
            f"Opening {Path(path).name}",
            path,
            lambda task: loading.load_volume(path, task, allow_outside_folder=allow_outside_folder),
        )

    def open_scene(self, path: str | os.PathLike[str]) -> None:
        """Read a scene and its volume in the background and show them."""
        path = os.fspath(path)
        self._load(
            f"Opening scene {Path(path).name}",
            path,
            lambda task: loading.load_scene_file(path, task),
        )

    def open_demo(self) -> None:
        """Show the built-in demo volume."""
        self._load("Opening the demo", None, loading.load_demo)

    def open_dialog(self) -> None:
        """File ▸ Open…"""
        path, _ = QFileDialog.getOpenFileName(
            self, "Open volume", self._last_folder(), open_filter()
        )
        if path:
            self.open_path(path)

    def open_folder_dialog(self) -> None:
        """File ▸ Open folder…: a DICOM series, TIFF slices or an OME-Zarr image."""
        path = QFileDialog.getExistingDirectory(
            self, "Open folder (DICOM, TIFF slices, OME-Zarr)", self._last_folder()
        )
        if path:
            self.open_volume(path)

    def open_scene_dialog(self) -> None:
        """File ▸ Open scene…"""
        path, _ = QFileDialog.getOpenFileName(self, "Open scene", self._last_folder(), SCENE_FILTER)
        if path:
            self.open_scene(path)

    def _load(self, label: str, path: str | None, job: Callable[[Task], Loaded]) -> None:
        """Run the opening ``job`` once unsaved changes are saved or given up (a running load
        gives way to it); every way of opening comes through here."""
        if not self.confirm_discard():
            return
        released, before = self.document.settings, self.document.volume
        self.loads.run(
            label,
            job,
            lambda loaded: self._on_loaded(loaded, path, released, before),
            lambda error: self._on_load_failed(path, error, before),
        )

    def _on_loaded(
        self, loaded: Loaded, path: str | None, released: RenderSettings, before: Volume | None
    ) -> None:
        """Show ``loaded``, unless the user keeps edits made while it loaded (asked again)."""
        if edited_since(released, self.document.settings) and not self.confirm_discard():
            self.statusBar().showMessage("Kept the changes; the file was not opened.", REFUSAL_MS)
            return
        try:
            self._show_loaded(loaded, path)
        except Exception as error:
            self._on_load_failed(path, error, before)

    def _show_loaded(self, loaded: Loaded, path: str | None) -> None:
        """Make ``loaded`` the document, its histograms the editors' and ``path`` recent."""
        settings = loaded.settings
        settings = settings.model_copy(update={"image": self._fitted_image(settings.image)})
        self.document.open(loaded.volume, loaded.reference, settings, loaded.scene_path)
        self.tf1d_editor.set_histogram(loaded.stats.counts)
        self.tf2d_editor.set_stats(loaded.stats)
        if path is not None:
            self._remember(path)
        if loaded.warning:
            QMessageBox.warning(self, "Volume differs from the scene", loaded.warning)

    def _on_load_failed(
        self, path: str | None, error: BaseException, before: Volume | None
    ) -> None:
        """Say why ``path`` did not open, and whether the volume shown before is still there;
        offer to read a header's data file outside its folder."""
        if isinstance(error, DataOutsideFolder) and path and not loading.is_scene_path(path):
            self._offer_outside_folder(path, error)
            return
        if not isinstance(error, FILE_ERRORS):
            logger.error("opening %s failed", path or "the demo", exc_info=error)
        text = load_problem_text(path if path is not None else "the demo volume", error)
        volume = self.document.volume
        if volume is not None and volume is before:
            text += "\n\nThe current volume and scene are kept."
        QMessageBox.critical(self, "Cannot open", text)

    def _offer_outside_folder(self, path: str, error: DataOutsideFolder) -> None:
        """Ask whether the header ``path`` may have its data read from outside its folder."""
        answer = QMessageBox.question(
            self,
            "Data outside the header's folder",
            f"{Path(path).name}: {error.problem.split(';')[0]}.\n\nA header you did not write "
            "could make volvis read any file on this computer this way. Read it anyway?",
            QMessageBox.StandardButton.Yes | QMessageBox.StandardButton.No,
            QMessageBox.StandardButton.No,
        )
        if answer == QMessageBox.StandardButton.Yes:
            self.open_volume(path, allow_outside_folder=True)

    def _fitted_image(self, image: ImageSettings) -> ImageSettings:
        width, height = (max(side, 64) for side in self.view.size_px())
        scale = min(1.0, FIT_LIMIT_PX / max(width, height))
        return image.model_copy(update={"width": int(width * scale), "height": int(height * scale)})

    def fit_image_to_view(self) -> None:
        """Render as many pixels as the view shows in device pixels (within
        :data:`FIT_LIMIT_PX`); the view does this whenever its size settles. No undo step: the
        size follows the window (:meth:`Document.resize_image`)."""
        image = self._fitted_image(self.document.settings.image)
        self.document.resize_image(image.width, image.height)

    # -- recent files -----------------------------------------------------------------------

    def recent_files(self) -> list[str]:
        """The recently opened files, newest first."""
        value = self.preferences.value("recent_files", [])
        if isinstance(value, str):
            value = [value]
        return [str(v) for v in value or []]

    def _remember(self, path: str) -> None:
        absolute = os.path.abspath(path)
        recent = [absolute, *(p for p in self.recent_files() if p != absolute)][:RECENT_LIMIT]
        self.preferences.setValue("recent_files", recent)
        self._rebuild_recent_menu()

    def _rebuild_recent_menu(self) -> None:
        self.recent_menu.clear()
        recent = self.recent_files()
        for path in recent:
            action = self.recent_menu.addAction(path)
            action.triggered.connect(lambda _checked=False, p=path: self.open_path(p))
        self.recent_menu.setEnabled(bool(recent))

    def _last_folder(self) -> str:
        recent = self.recent_files()
        return str(Path(recent[0]).parent) if recent else str(Path.home())

    # -- saving and exporting ---------------------------------------------------------------

    def save_scene(self) -> bool:
        """File ▸ Save scene: to the scene's file, or ask for one. Returns whether it was saved."""
        if self.document.scene_path is None or not self.document.scene_path.lower().endswith(
            ".json"
        ):
            return self.save_scene_as()
        return self._write_scene(self.document.scene_path)

    def save_scene_as(self) -> bool:
        """File ▸ Save scene as…; returns whether it was saved."""
        if self.document.scene is None:
            return False
        path, _ = QFileDialog.getSaveFileName(
            self, "Save scene", self._last_folder(), "Scene JSON (*.json)"
        )
        if not path:
            return False
        if not path.lower().endswith(".json"):
            path += ".json"
        return self._write_scene(path)

    def _write_scene(self, path: str) -> bool:
        scene = self.document.scene
        if scene is None:
            return False
        try:
            save_scene(path, scene)
        except OSError as error:
            QMessageBox.critical(self, "Cannot save", f"{path}: {error.strerror or error}")
            return False
        self.document.mark_saved(path)
        self._remember(path)
        self.statusBar().showMessage(f"Saved {path}", 4000)
        return True

    def export_dialog(self) -> None:
        """File ▸ Export image…: ask for a size and a file, then render and write the PNG."""
        scene = self.document.scene
        if scene is None or self._refuse_second_export():
            return
        dialog = ExportDialog(scene.settings.image.width, scene.settings.image.height, self)
        if dialog.exec() != QDialog.DialogCode.Accepted:
            return
        path, _ = QFileDialog.getSaveFileName(
            self, "Export image", self._last_folder(), "PNG image (*.png)"
        )
        if path:
            self.export_image(
                path if path.lower().endswith(".png") else path + ".png", *dialog.size_px()
            )

    def export_image(self, path: str, width: int, height: int) -> None:
        """Render the scene at ``width × height`` in the background and write it to ``path``."""
        volume, scene = self.document.volume, self.document.scene
        if volume is None or scene is None or self._refuse_second_export():
            return
        sized = scene_at_size(scene, width, height)
        self._export(path, lambda task: export_png(volume, sized, path, task))

    def movie_dialog(self) -> None:
        """File ▸ Export movie…: ask for the camera path, size and file, then write the movie."""
        if self.document.volume is None or self._refuse_second_export():
            return
        cameras = distinct_cameras(self.document.history)
        chosen = ask_movie(self, self.document.settings, cameras, self._last_folder())
        if chosen is not None:
            self.export_movie(*chosen)

    def export_movie(self, path: str, frames: list[RenderSettings], fps: int) -> None:
        """Render ``frames`` in the background (on the cluster Renderer ▸ Render on names, if
        any) and write them to ``path`` as a movie."""
        volume = self.document.volume
        if volume is None or self._refuse_second_export():
            return
        client = self.cluster.client
        self._export(path, lambda task: export_movie(volume, frames, fps, path, task, client))

    def _export(self, path: str, job: Callable[[Task], str]) -> None:
        """Run the export ``job`` writing ``path`` beside any load (on its own runner)."""
        self.exports.run(
            f"Exporting {Path(path).name}",
            job,
            lambda written: self.statusBar().showMessage(f"Exported {written}", 5000),
            lambda error: QMessageBox.critical(self, "Cannot export", problem_text(path, error)),
        )

    def _refuse_second_export(self) -> bool:
        """Whether an export runs already; then say so in the status bar (one export at a time:
        each renders on every core, and a queued one could not show its progress or be
        cancelled on its own)."""
        if not self.exports.busy:
            return False
        self.statusBar().showMessage(
            "An export is running; wait for it to finish or cancel it first.", REFUSAL_MS
        )
        return True

    # -- view menu --------------------------------------------------------------------------

    def reset_camera(self) -> None:
        """View ▸ Reset camera: the view the volume opened in (:func:`first_view`)."""
        volume = self.document.volume
        if volume is not None:
            self.document.update(camera=reset(self.document.settings.camera, first_view(volume)))

    def look_from(self, side: str) -> None:
        """View ▸ View from ±X/±Y/±Z."""
        self.document.update(camera=standard_view(self.document.settings.camera, side))

    def toggle_perspective(self) -> None:
        """View ▸ Perspective projection (on/off)."""
        camera = self.document.settings.camera
        projection = (
            Projection.ORTHOGRAPHIC
            if camera.projection is Projection.PERSPECTIVE
            else Projection.PERSPECTIVE
        )
        self.document.update(camera=camera.model_copy(update={"projection": projection}))

    def _show_overlay(self, overlay: Overlay) -> None:
        """View ▸ Orientation marker / Colour legend (on/off, kept in the preferences)."""
        shown = self.overlay_actions[overlay].isChecked()
        self.view.set_overlay(overlay, shown)
        self.preferences.setValue(f"overlay_{overlay}", shown)

    def _show_slice_views(self) -> None:
        """View ▸ Slice views (on/off, kept in the preferences): the slice views beside the
        3-D view, :data:`SLICE_VIEWS_SHARE` of the width (the render size follows the 3-D
        view's new size)."""
        shown = self.slice_views_action.isChecked()
        opening = shown and not self.slice_views.isVisible()
        self.slice_views.setVisible(shown)
        if opening:
            width = self.central.width()
            share = round(width * SLICE_VIEWS_SHARE)
            self.central.setSizes([width - share, share])
        self.preferences.setValue("slice_views", shown)

    def _on_probe(self, result: Any, text: str) -> None:
        """Show the probe in the status bar and mark its value on the histograms."""
        self.probe_label.setText(text)
        value = None if result is None else result.value
        magnitude = None if result is None else result.gradient_magnitude
        self.tf1d_editor.canvas.set_probe(value)
        self.tf2d_editor.canvas.set_probe(value, magnitude)

    # -- help menu --------------------------------------------------------------------------

    def show_keyboard_help(self) -> None:
        """Help ▸ Keyboard and mouse: the menus' shortcuts and the views' gestures."""
        dialog = KeyboardDialog(
            shortcut_rows(self.menuBar()), GESTURES, self, slice_gestures=SLICE_GESTURES
        )
        dialog.setAttribute(Qt.WidgetAttribute.WA_DeleteOnClose)
        dialog.show()

    def show_about(self) -> None:
        """Help ▸ About volvis."""
        QMessageBox.about(self, "About volvis", about_text())

    # -- frames and tasks -------------------------------------------------------------------

    def _on_frame(self, result: Any, request: FrameRequest) -> None:
        if request.volume is not self.document.volume:
            return
        self.last_frame = result
        self._frame_volume = request.volume
        interactive = result.interactive_factor > 1
        self.view.show_frame(result.rgba8(), interactive)
        self.preparing_label.hide()
        self.mode_label.setText(technique_text(result.settings))
        self.frame_label.setText(f"{result.elapsed_s * 1000:.0f} ms")
        where = where_text(result.cluster)
        self.where_label.setText(where)
        self.where_label.setVisible(bool(where))
        self.resolution_label.setText(frame_text(request, result.level, result.bricks))

    def _on_cluster(self, client: Any, description: str) -> None:
        """Renderer ▸ Render on connected (or went back to this machine): the next full frames
        are cast there, and the choice is kept."""
        self.worker.render_on(client)
        self.preferences.setValue("scheduler_address", self.cluster.address)
        self.statusBar().showMessage(f"Full frames are cast on {description}", 8000)
        self.scheduler.render_full()

    def _on_cluster_failed(self, _address: str, message: str) -> None:
        """The scheduler could not be reached: say so in a dialog, and go on rendering here."""
        self.worker.render_on(None)
        self.renderer_panel.set_scheduler("")
        self.preferences.setValue("scheduler_address", "")
        sentence = message[:1].upper() + message[1:]
        QMessageBox.warning(self, "Render on", f"{sentence}.\n\nFrames stay on this machine.")

    def _on_frame_failed(self, _request: FrameRequest, message: str) -> None:
        self.preparing_label.hide()
        self.statusBar().showMessage(f"Render failed: {message}", 8000)

    def _on_preparing(self, request: FrameRequest) -> None:
        """Say that the next frame waits for its kernel (the frame on screen stays, and the mode
        label keeps naming it)."""
        if request.volume is not self.document.volume:
            return
        label = MODES[request.settings.mode].label
        self.preparing_label.setText(f"Preparing {label}: loading or compiling its kernel…")
        self.preparing_label.setToolTip(
            "A technique's kernel is compiled once (about half a minute, in another process) "
            "and cached; later it loads in a fraction of a second."
        )
        self.preparing_label.show()

    def _on_preview(self, rgba: Any, request: FrameRequest) -> None:
        """Show the quick picture while a kernel compiles, unless a frame of this volume is on
        screen already (that one stays, named by the mode label)."""
        if request.volume is not self.document.volume or self._frame_volume is request.volume:
            return
        self.view.show_frame(rgba, False)
        self.mode_label.setText(preview_label(request.settings))

    def _on_render_progress(self, request: FrameRequest, fraction: float) -> None:
        if fraction < 1.0:
            self.resolution_label.setText(f"{frame_text(request)} · {fraction:.0%}")

    def _on_volume(self, volume: Any) -> None:
        nx, ny, nz = volume.shape_xyz
        self.dims_label.setText(f"{nx}×{ny}×{nz} {volume.data.dtype}")
        self._update_title()

    # -- title, actions, quitting -----------------------------------------------------------

    def _update_actions(self) -> None:
        has_volume = self.document.volume is not None
        self.undo_action.setEnabled(self.document.can_undo)
        self.redo_action.setEnabled(self.document.can_redo)
        self.undo_action.setText(history_text("&Undo", self.document.undo_sections))
        self.redo_action.setText(history_text("&Redo", self.document.redo_sections))
        for action in (
            self.save_action,
            self.save_as_action,
            self.export_action,
            self.movie_action,
        ):
            action.setEnabled(has_volume)

    def _update_title(self) -> None:
        reference = self.document.reference
        name = (
            "volvis"
            if reference is None
            else (Path(reference.path).name if reference.path else reference.describe())
        )
        scene = self.document.scene_path
        suffix = f" — {Path(scene).name}" if scene else ""
        self.setWindowTitle(f"{name}{suffix}[*] — volvis")
        self.setWindowModified(self.document.modified)
        self._update_actions()

    def eventFilter(self, watched: QObject, event: QEvent) -> bool:
        """Keep undo and redo for the document while a text field of this window has focus."""
        if (
            event.type() == QEvent.Type.ShortcutOverride
            and isinstance(watched, QWidget)
            and watched.window() is self
            and QKeySequence(event.keyCombination()) in self._history_keys
        ):
            event.ignore()
            return True
        return super().eventFilter(watched, event)

    def _set_frame_budget(self, target_ms: int) -> None:
        self.scheduler.budget.target_ms = target_ms
        self.preferences.setValue("frame_budget_ms", int(target_ms))

    def _set_idle_delay(self, delay_ms: int) -> None:
        self.scheduler.idle_delay_ms = delay_ms
        self.preferences.setValue("idle_delay_ms", int(delay_ms))

    def confirm_discard(self) -> bool:
        """Ask what to do with unsaved changes; True when it is fine to go on."""
        if not self.document.modified:
            return True
        answer = QMessageBox.question(
            self,
            "Unsaved changes",
            "The scene has changes that are not saved. Save them first?",
            QMessageBox.StandardButton.Save
            | QMessageBox.StandardButton.Discard
            | QMessageBox.StandardButton.Cancel,
            QMessageBox.StandardButton.Save,
        )
        if answer == QMessageBox.StandardButton.Save:
            return self.save_scene()
        return answer == QMessageBox.StandardButton.Discard

    def closeEvent(self, event: QCloseEvent) -> None:
        if not self.confirm_discard():
            event.ignore()
            return
        self.preferences.setValue("geometry", self.saveGeometry())
        self.preferences.setValue("window_state", self.saveState())
        self.preferences.sync()
        self.loads.cancel()
        self.exports.cancel()
        self.worker.shutdown()
        self.cluster.close()
        event.accept()

    # -- drag and drop ----------------------------------------------------------------------

    def dragEnterEvent(self, event: QDragEnterEvent) -> None:
        if any(url.isLocalFile() for url in event.mimeData().urls()):
            event.acceptProposedAction()

    def dropEvent(self, event: QDropEvent) -> None:
        paths = [url.toLocalFile() for url in event.mimeData().urls() if url.isLocalFile()]
        if paths:
            event.acceptProposedAction()
            QTimer.singleShot(0, lambda: self.open_path(paths[0]))
