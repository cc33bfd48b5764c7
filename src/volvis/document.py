"""The session's observable state: the loaded volume, the current scene snapshot and its history.

Every edit replaces the frozen :class:`~volvis.model.RenderSettings` snapshot by a new one and
emits one signal per settings section that changed (``camera_changed``, ``tf1d_changed``, …) and
then ``settings_changed``. Undo and redo walk a list of snapshots. Edits that belong to one
gesture (a mouse drag, a slider move, a run of spin-box steps) carry the same ``coalesce`` key and
become one undo step; a gesture ends with :meth:`Document.end_gesture`, with an edit of another
kind, or after ``coalesce_window_s`` without an edit.

Nothing here knows about a toolkit: the GUI connects widgets to these signals and calls
:meth:`Document.update`.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from typing import Any

from psygnal import Signal

from volvis.analysis.histograms import joint_histogram
from volvis.analysis.presets import first_transfer_functions
from volvis.interaction.views import first_view
from volvis.model.camera import Camera
from volvis.model.overrides import apply_changes
from volvis.model.scene import Scene, VolumeReference
from volvis.model.settings import ImageSettings, RenderSettings
from volvis.model.volume import Volume

#: The settings sections, in the order their signals are emitted.
SECTIONS: tuple[str, ...] = tuple(RenderSettings.model_fields)

#: Undo steps kept; older ones are dropped.
HISTORY_LIMIT = 500


def changed_sections(old: RenderSettings, new: RenderSettings) -> tuple[str, ...]:
    """The settings sections whose values differ between two snapshots, in ``SECTIONS`` order."""
    return tuple(name for name in SECTIONS if getattr(old, name) != getattr(new, name))


def first_settings(volume: Volume, **fields: Any) -> RenderSettings:
    """The settings a volume is first shown with, in the app and by the command line.

    :meth:`RenderSettings.for_volume` with the volume's first transfer functions (CT presets on
    CT data, else the automatic 1-D TF: :func:`~volvis.analysis.presets.first_transfer_functions`)
    and its first view (facing the patient, or the scan view upright:
    :func:`~volvis.interaction.views.first_view`); ``fields`` replace whole sections after that.
    Computes the joint histogram (not the gradient volume).
    """
    joint = joint_histogram(volume)
    settings = first_transfer_functions(RenderSettings.for_volume(volume), volume, joint)
    camera = Camera(rotation=first_view(volume, joint))
    return settings.model_copy(update={"camera": camera, **fields})


class Document:
    """The volume being explored and the scene that shows it.

    Parameters
    ----------
    coalesce_window_s
        Edits with the same coalesce key less than this many seconds apart merge into one undo
        step even without an explicit gesture end.
    clock
        Monotonic clock in seconds (injectable for tests).
    """

    volume_changed = Signal(object)
    """A new volume was opened; the argument is the :class:`Volume`."""
    settings_changed = Signal(object, bool)
    """The settings changed: ``(settings, continuous)``; continuous edits are part of a gesture."""
    history_changed = Signal()
    """Undo or redo became possible or impossible."""
    modified_changed = Signal(bool)
    """The "changed since the last save" flag flipped."""
    scene_path_changed = Signal(object)
    """The scene file the document is saved to (a path string, or None)."""

    mode_changed = Signal(object)
    camera_changed = Signal(object)
    image_changed = Signal(object)
    sampling_changed = Signal(object)
    window_changed = Signal(object)
    tf1d_changed = Signal(object)
    tf2d_changed = Signal(object)
    shading_changed = Signal(object)
    slicer_changed = Signal(object)
    isosurface_changed = Signal(object)
    clip_changed = Signal(object)

    def __init__(
        self, coalesce_window_s: float = 1.5, clock: Callable[[], float] = time.monotonic
    ) -> None:
        self._volume: Volume | None = None
        self._reference: VolumeReference | None = None
        self._settings = RenderSettings()
        self._saved: RenderSettings | None = self._settings
        self._scene_path: str | None = None
        self._undo: list[RenderSettings] = []
        self._redo: list[RenderSettings] = []
        self._gesture_key: str | None = None
        self._last_edit_s = -float("inf")
        self._coalesce_window_s = coalesce_window_s
        self._clock = clock

    # -- state ------------------------------------------------------------------------------

    @property
    def volume(self) -> Volume | None:
        """The loaded volume (None before the first open)."""
        return self._volume

    @property
    def reference(self) -> VolumeReference | None:
        """Where the loaded volume came from (None before the first open)."""
        return self._reference

    @property
    def settings(self) -> RenderSettings:
        """The current settings snapshot."""
        return self._settings

    @property
    def scene(self) -> Scene | None:
        """The current scene (volume reference + settings), None while no volume is open."""
        if self._reference is None:
            return None
        return Scene(volume=self._reference, settings=self._settings)

    @property
    def scene_path(self) -> str | None:
        """The scene file this document was loaded from or last saved to."""
        return self._scene_path

    @property
    def modified(self) -> bool:
        """Whether the settings differ from those last opened or saved."""
        return self._settings != self._saved

    @property
    def can_undo(self) -> bool:
        """Whether there is an edit to undo."""
        return bool(self._undo)

    @property
    def can_redo(self) -> bool:
        """Whether there is an undone edit to redo."""
        return bool(self._redo)

    @property
    def history(self) -> tuple[RenderSettings, ...]:
        """Every snapshot, oldest first: the undo steps, the current settings, the redo steps."""
        return (*self._undo, self._settings, *reversed(self._redo))

    @property
    def undo_sections(self) -> tuple[str, ...]:
        """The settings sections the next undo changes, in ``SECTIONS`` order (empty: none)."""
        return changed_sections(self._undo[-1], self._settings) if self._undo else ()

    @property
    def redo_sections(self) -> tuple[str, ...]:
        """The settings sections the next redo changes, in ``SECTIONS`` order (empty: none)."""
        return changed_sections(self._redo[-1], self._settings) if self._redo else ()

    def section_signal(self, section: str) -> Any:
        """The signal emitted when settings section ``section`` changes."""
        if section not in SECTIONS:
            raise KeyError(f"unknown settings section {section!r}; known: {', '.join(SECTIONS)}")
        return getattr(self, f"{section}_changed")

    # -- opening and saving -----------------------------------------------------------------

    def open(
        self,
        volume: Volume,
        reference: VolumeReference,
        settings: RenderSettings | None = None,
        scene_path: str | os.PathLike[str] | None = None,
    ) -> None:
        """Show a new volume with ``settings`` (default: :func:`first_settings`).

        The history is cleared and the document counts as unmodified.
        """
        self._volume = volume
        self._reference = reference
        self._undo.clear()
        self._redo.clear()
        self._gesture_key = None
        old = self._settings
        self._settings = settings if settings is not None else first_settings(volume)
        was_modified = old != self._saved
        self._saved = self._settings
        self._set_scene_path(scene_path)
        self.volume_changed.emit(volume)
        self._emit_sections(old, self._settings, continuous=False, force=True)
        self.history_changed.emit()
        if was_modified:
            self.modified_changed.emit(False)

    def mark_saved(self, scene_path: str | os.PathLike[str]) -> None:
        """Record that the current scene was written to ``scene_path``."""
        was_modified = self.modified
        self._saved = self._settings
        self._set_scene_path(scene_path)
        if was_modified:
            self.modified_changed.emit(False)

    def _set_scene_path(self, scene_path: str | os.PathLike[str] | None) -> None:
        path = None if scene_path is None else os.fspath(scene_path)
        if path != self._scene_path:
            self._scene_path = path
            self.scene_path_changed.emit(path)

    # -- editing ----------------------------------------------------------------------------

    def update(self, *, coalesce: str | None = None, **sections: Any) -> bool:
        """Replace settings sections, e.g. ``update(camera=new_camera, coalesce="camera")``.

        Values are validated (``mode="mip"`` becomes ``RenderMode.MIP``). Returns whether
        anything changed.

        Raises
        ------
        KeyError
            A section name is unknown.
        pydantic.ValidationError
            A value is not valid for its section.
        """
        unknown = set(sections) - set(SECTIONS)
        if unknown:
            raise KeyError(
                f"unknown settings section(s) {sorted(unknown)}; known: {', '.join(SECTIONS)}"
            )
        return self.replace_settings(
            apply_changes(self._settings, sections.items()), coalesce=coalesce
        )

    def replace_settings(self, settings: RenderSettings, *, coalesce: str | None = None) -> bool:
        """Make ``settings`` the current snapshot (one undo step, or merged into the gesture)."""
        if settings == self._settings:
            return False
        now = self._clock()
        merging = (
            coalesce is not None
            and coalesce == self._gesture_key
            and now - self._last_edit_s <= self._coalesce_window_s
            and bool(self._undo)
        )
        if not merging:
            self._undo.append(self._settings)
            del self._undo[:-HISTORY_LIMIT]
        self._redo.clear()
        self._gesture_key = coalesce
        self._last_edit_s = now
        self._commit(settings, continuous=coalesce is not None)
        return True

    def end_gesture(self) -> None:
        """Close the current gesture: the next edit starts a new undo step."""
        self._gesture_key = None

    def resize_image(self, width: int, height: int) -> bool:
        """Render ``width × height`` pixels from now on, as the view's size changed.

        The size follows the window, so it is no edit of its own: it changes in every undo and
        redo step and in the saved snapshot too, which adds no undo step and leaves the
        modified flag as it was. Returns whether the size changed.

        Raises
        ------
        pydantic.ValidationError
            A size is out of range.
        """
        checked = ImageSettings(width=width, height=height)
        size = {"width": checked.width, "height": checked.height}
        if self._settings.image.model_dump(include=set(size)) == size:
            return False

        def sized(settings: RenderSettings) -> RenderSettings:
            return settings.model_copy(update={"image": settings.image.model_copy(update=size)})

        self._undo = [sized(settings) for settings in self._undo]
        self._redo = [sized(settings) for settings in self._redo]
        if self._saved is not None:
            self._saved = sized(self._saved)
        self._commit(sized(self._settings), continuous=False)
        return True

    def undo(self) -> bool:
        """Go back one step; returns whether there was one."""
        return self._step(self._undo, self._redo)

    def redo(self) -> bool:
        """Redo the last undone step; returns whether there was one."""
        return self._step(self._redo, self._undo)

    def _step(self, source: list[RenderSettings], target: list[RenderSettings]) -> bool:
        if not source:
            return False
        self._gesture_key = None
        target.append(self._settings)
        self._commit(source.pop(), continuous=False)
        return True

    def _commit(self, settings: RenderSettings, *, continuous: bool) -> None:
        old, was_modified = self._settings, self.modified
        self._settings = settings
        self._emit_sections(old, settings, continuous=continuous)
        self.history_changed.emit()
        if self.modified != was_modified:
            self.modified_changed.emit(self.modified)

    def _emit_sections(
        self, old: RenderSettings, new: RenderSettings, *, continuous: bool, force: bool = False
    ) -> None:
        for name in SECTIONS if force else changed_sections(old, new):
            self.section_signal(name).emit(getattr(new, name))
        self.settings_changed.emit(new, continuous)
