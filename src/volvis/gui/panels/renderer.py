"""The renderer panel: technique, sampling, image, shading, slicer, grey window, isosurface."""

from __future__ import annotations

from PySide6.QtCore import QSignalBlocker, Qt, Signal, SignalInstance
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QPushButton,
    QScrollArea,
    QSlider,
    QVBoxLayout,
    QWidget,
)

from volvis.document import Document
from volvis.gui.frames import IDLE_DELAY_MS
from volvis.gui.widgets import (
    SECTION_NAMES,
    ColourButton,
    FieldBinding,
    bind_check,
    bind_colour,
    bind_combo,
    bind_spin,
    float_spin,
    int_spin,
)
from volvis.model.camera import Camera, Projection
from volvis.model.memory import MEMORY_BUDGET_FRACTION, physical_memory_bytes
from volvis.model.settings import GreyWindow, SlicerSettings
from volvis.model.volume import Volume
from volvis.render.budget import TARGET_FRAME_MS
from volvis.render.cut import frame_parts
from volvis.render.registry import MODES

#: The sections whose fields have a group of their own (titled by ``SECTION_NAMES``): a group is
#: greyed out in the modes whose registry entry does not read its section.
SECTION_GROUPS = ("shading", "slicer", "window", "isosurface")
#: Slicer offset slider positions per voxel (of the smallest spacing); arrow keys move a voxel.
OFFSET_STEPS_PER_VOXEL = 10
#: Coalesce key of the slicer offset slider.
OFFSET_KEY = "slicer.offset"


def _modes_reading(section: str) -> list[str]:
    """Labels of the modes whose registry entry reads ``section``."""
    return [entry.label for entry in MODES.values() if section in entry.sections]


class RendererPanel(QWidget):
    """Every render setting, bound to the document."""

    fit_requested = Signal()
    """The user asked for the image size to match the view."""
    idle_delay_changed = Signal(int)
    """The user changed the idle delay before the full frame, milliseconds."""
    frame_budget_changed = Signal(int)
    """The target frame time was edited (ms; 0: off)."""
    scheduler_changed = Signal(str)
    """Renderer ▸ Render on was edited: the address, or "" for this machine."""
    memory_budget_changed = Signal(str)
    """Renderer ▸ Memory for volumes was edited: a size (``4GiB``, ``25%``), or "" for the
    default."""
    """The "Render on" address was edited ("": this machine)."""
    """The user changed the target frame time while editing, milliseconds (0: off)."""

    def __init__(self, document: Document, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self._document = document
        self._bindings: list[FieldBinding] = []
        self._offset_step = 1.0
        self.groups: dict[str, QGroupBox] = {}
        """Group boxes by settings section (``SECTION_GROUPS``) or title."""
        content = QWidget()
        column = QVBoxLayout(content)
        for key, build in (
            ("Technique", self._technique),
            ("Sampling", self._sampling),
            ("Image", self._image),
            ("shading", self._shading),
            ("slicer", self._slicer),
            ("window", self._window),
            ("isosurface", self._isosurface),
        ):
            group = QGroupBox(SECTION_NAMES[key] if key in SECTION_GROUPS else key)
            if key in SECTION_GROUPS:
                group.setToolTip(f"Used by: {', '.join(_modes_reading(key))}")
            form = QFormLayout(group)
            build(form)
            column.addWidget(group)
            self.groups[key] = group
        column.addStretch(1)
        scroll = QScrollArea()
        scroll.setWidgetResizable(True)
        scroll.setWidget(content)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(scroll)
        document.mode_changed.connect(lambda _mode: self._show_sections())
        document.clip_changed.connect(lambda _clip: self._show_sections())
        document.slicer_changed.connect(self._on_slicer)
        document.camera_changed.connect(self._on_camera)
        document.window_changed.connect(self._on_window)
        document.volume_changed.connect(self._on_volume)
        self._show_sections()
        if document.volume is not None:
            self._on_volume(document.volume)

    def _bind(self, binding: FieldBinding) -> None:
        self._bindings.append(binding)

    # -- groups -----------------------------------------------------------------------------

    def _technique(self, form: QFormLayout) -> None:
        doc = self._document
        self.mode_box = QComboBox()
        for mode, entry in MODES.items():
            self.mode_box.addItem(entry.label, mode.value)
        self._bind(bind_combo(doc, "mode", None, self.mode_box))
        self.projection_box = QComboBox()
        for projection in Projection:
            self.projection_box.addItem(projection.value.capitalize(), projection.value)
        self._bind(bind_combo(doc, "camera", "projection", self.projection_box))
        self.fov_field = float_spin(2.0, 160.0, 1.0, 1, " °")
        self._bind(bind_spin(doc, "camera", "fov_deg", self.fov_field))
        form.addRow("Mode", self.mode_box)
        form.addRow("Projection", self.projection_box)
        form.addRow("Field of view", self.fov_field)

    def _sampling(self, form: QFormLayout) -> None:
        doc = self._document
        self.step_field = float_spin(0.05, 16.0, 0.1, 2, " voxels")
        self.termination_field = float_spin(0.01, 1.0, 0.01, 3)
        self.termination_field.setToolTip("Stop a ray once its opacity reaches this (1 disables)")
        self.factor_field = int_spin(1, 16)
        self.factor_field.setToolTip(
            "While you drag, every k-th pixel is cast and fills its k×k block (with a frame "
            "time set, k adapts to it and this is the first frame's)"
        )
        self.idle_field = int_spin(0, 10_000, 100, " ms")
        self.idle_field.setValue(IDLE_DELAY_MS)
        self.idle_field.setToolTip("Time without input before the full-resolution frame")
        self.idle_field.valueChanged.connect(self.idle_delay_changed)
        self.budget_field = int_spin(0, 1000, 1, " ms")
        self.budget_field.setSpecialValueText("off")
        self.budget_field.setValue(TARGET_FRAME_MS)
        self.budget_field.setToolTip(
            "Target time of a frame while you edit: k and, if need be, the step adapt to it "
            "(off: k as set, the step unchanged)"
        )
        self.budget_field.valueChanged.connect(self.frame_budget_changed)
        self.jitter_box = QCheckBox("Jittered ray starts")
        self.jitter_box.setToolTip(
            "Start each ray a fixed pseudo-random fraction of a step later: wood-grain rings "
            "at coarse steps become fine noise (the same pixels on every render)"
        )
        self._bind(bind_check(doc, "sampling", "jitter", self.jitter_box))
        self.pre_integration_box = QCheckBox("Pre-integrated classification")
        self.pre_integration_box.setToolTip(
            "Compositing through the 1-D TF: classify each segment between two samples by the "
            "TF's integral over the values it runs through (Engel et al. 2001), so a coarse step "
            "keeps thin features of the TF (about 1.5× the time per sample)"
        )
        self._bind(bind_check(doc, "sampling", "pre_integrated", self.pre_integration_box))
        self._bind(bind_spin(doc, "sampling", "step_voxels", self.step_field))
        self._bind(bind_spin(doc, "sampling", "early_termination", self.termination_field))
        self._bind(bind_spin(doc, "sampling", "interactive_factor", self.factor_field))
        form.addRow("Step", self.step_field)
        form.addRow("", self.jitter_box)
        form.addRow("", self.pre_integration_box)
        form.addRow("Early termination", self.termination_field)
        form.addRow("Interactive factor k", self.factor_field)
        form.addRow("Idle delay", self.idle_field)
        form.addRow("Frame time", self.budget_field)
        self.scheduler_field = text_field(
            "this machine",
            "Empty: frames are cast here. tcp://HOST:PORT of a Dask scheduler: full frames are "
            "cast on its workers, a sub-volume each (sort-last); frames while you drag stay "
            "here. Needs dask.distributed (pip install 'volvis[cluster]').",
            self.scheduler_changed,
        )
        form.addRow("Render on", self.scheduler_field)
        self.memory_field = text_field(
            f"default: {default_budget_text()}",
            "Memory the voxels of a volume opened from now on may take, e.g. 4GiB, 512MB or 25% "
            "(of this machine's memory). An OME-Zarr level larger than that is not read whole: "
            "a coarse level is held for an overview and full frames read the bricks they need.",
            self.memory_budget_changed,
        )
        form.addRow("Memory for volumes", self.memory_field)

    def _image(self, form: QFormLayout) -> None:
        doc = self._document
        self.width_field = int_spin(1, 16384, 16, " px")
        self.height_field = int_spin(1, 16384, 16, " px")
        self._bind(bind_spin(doc, "image", "width", self.width_field))
        self._bind(bind_spin(doc, "image", "height", self.height_field))
        self.fit_button = QPushButton("Fit to view")
        self.fit_button.setToolTip("Render exactly as many pixels as the view shows")
        self.fit_button.clicked.connect(self.fit_requested)
        self.background_button = ColourButton("Background colour")
        self._bind(bind_colour(doc, "image", "background", self.background_button))
        size = QHBoxLayout()
        size.addWidget(self.width_field)
        size.addWidget(QLabel("×"))
        size.addWidget(self.height_field)
        form.addRow("Size", size)
        form.addRow("", self.fit_button)
        form.addRow("Background", self.background_button)

    def _shading(self, form: QFormLayout) -> None:
        doc = self._document
        self.shading_box = QCheckBox("Enabled (Phong)")
        self.two_sided_box = QCheckBox("Two-sided lighting")
        self._bind(bind_check(doc, "shading", "enabled", self.shading_box))
        self._bind(bind_check(doc, "shading", "two_sided", self.two_sided_box))
        form.addRow(self.shading_box)
        form.addRow(self.two_sided_box)
        self.shading_fields = {
            "ambient": float_spin(0.0, 10.0, 0.05, 3),
            "light_intensity": float_spin(0.0, 10.0, 0.05, 3),
            "diffuse": float_spin(0.0, 10.0, 0.05, 3),
            "specular": float_spin(0.0, 10.0, 0.05, 3),
            "shininess": float_spin(0.1, 1000.0, 1.0, 1),
        }
        labels = {
            "ambient": "Ambient I_a",
            "light_intensity": "Light I_d",
            "diffuse": "Diffuse k_d",
            "specular": "Specular k_s",
            "shininess": "Shininess n",
        }
        for name, spin in self.shading_fields.items():
            self._bind(bind_spin(doc, "shading", name, spin))
            form.addRow(labels[name], spin)

    def _slicer(self, form: QFormLayout) -> None:
        doc = self._document
        self.offset_slider = QSlider(Qt.Orientation.Horizontal)
        self.offset_slider.setSingleStep(OFFSET_STEPS_PER_VOXEL)
        self.offset_slider.setPageStep(10 * OFFSET_STEPS_PER_VOXEL)
        self.offset_slider.setToolTip(
            "Distance of the slice from the volume's centre along the view direction"
        )
        self.offset_slider.valueChanged.connect(self._offset_moved)
        self.offset_slider.sliderReleased.connect(doc.end_gesture)
        self.offset_label = QLabel("0")
        self.slicer_tf_box = QCheckBox("Colour through the 1-D transfer function")
        self._bind(bind_check(doc, "slicer", "use_tf", self.slicer_tf_box))
        row = QHBoxLayout()
        row.addWidget(self.offset_slider, 1)
        row.addWidget(self.offset_label)
        form.addRow("Offset", row)
        form.addRow(self.slicer_tf_box)

    def _window(self, form: QFormLayout) -> None:
        self.window_auto_box = QCheckBox("Automatic (0 or the minimum … the maximum)")
        self.window_low_field = float_spin(-1e12, 1e12, 1.0, 3)
        self.window_high_field = float_spin(-1e12, 1e12, 1.0, 3)
        self.window_auto_box.toggled.connect(self._window_edited)
        self.window_low_field.valueChanged.connect(self._window_edited)
        self.window_high_field.valueChanged.connect(self._window_edited)
        form.addRow(self.window_auto_box)
        form.addRow("Black at", self.window_low_field)
        form.addRow("White at", self.window_high_field)

    def _isosurface(self, form: QFormLayout) -> None:
        doc = self._document
        self.iso_field = float_spin(-1e12, 1e12, 1.0, 3)
        self.iso_colour_button = ColourButton("Colour of the isosurface")
        self._bind(bind_spin(doc, "isosurface", "value", self.iso_field))
        self._bind(bind_colour(doc, "isosurface", "color", self.iso_colour_button))
        form.addRow("Iso value", self.iso_field)
        form.addRow("Colour", self.iso_colour_button)

    # -- custom bindings --------------------------------------------------------------------

    def set_frame_budget(self, target_ms: int) -> None:
        """Show the target frame time (from the saved preferences) without emitting."""
        with QSignalBlocker(self.budget_field):
            self.budget_field.setValue(int(target_ms))

    def set_scheduler(self, address: str) -> None:
        """Show the "Render on" address (from the preferences, or "" after a failed
        connection) without emitting."""
        with QSignalBlocker(self.scheduler_field):
            self.scheduler_field.setText(address)

    def set_memory_budget(self, text: str) -> None:
        """Show the memory budget (from the preferences) without emitting."""
        with QSignalBlocker(self.memory_field):
            self.memory_field.setText(text)

    def set_idle_delay(self, delay_ms: int) -> None:
        """Show the idle delay (from the saved preferences) without emitting."""
        with QSignalBlocker(self.idle_field):
            self.idle_field.setValue(int(delay_ms))

    def _on_volume(self, volume: Volume) -> None:
        self._offset_step = min(volume.spacing) / OFFSET_STEPS_PER_VOXEL
        self._on_camera(self._document.settings.camera)
        self._on_slicer(self._document.settings.slicer)
        self._on_window(self._document.settings.window)

    def _on_camera(self, camera: Camera) -> None:
        """Let the offset slider span the volume's depth along the view direction (its range is
        set only when that depth changes, not on every camera step)."""
        volume = self._document.volume
        if volume is None:
            return
        _right, _up, view = camera.basis()
        reach = round(volume.depth_along(view) / 2.0 / self._offset_step)
        if (self.offset_slider.minimum(), self.offset_slider.maximum()) != (-reach, reach):
            with QSignalBlocker(self.offset_slider):
                self.offset_slider.setRange(-reach, reach)
            self._on_slicer(self._document.settings.slicer)

    def _show_sections(self) -> None:
        """Grey out the groups no technique of the frame reads (with a cutting plane, the front
        half's technique reads them too)."""
        parts = frame_parts(self._document.settings)
        sections = frozenset().union(*(MODES[part.mode].sections for part in parts))
        for section in SECTION_GROUPS:
            self.groups[section].setEnabled(section in sections)
        self.step_field.setEnabled("sampling" in sections)
        self.pre_integration_box.setEnabled(any(MODES[part.mode].pre_integrable for part in parts))

    def _offset_moved(self, position: int) -> None:
        slicer = self._document.settings.slicer
        self._document.update(
            slicer=SlicerSettings(offset=position * self._offset_step, use_tf=slicer.use_tf),
            coalesce=OFFSET_KEY,
        )

    def _on_slicer(self, slicer: SlicerSettings) -> None:
        with QSignalBlocker(self.offset_slider):
            self.offset_slider.setValue(round(slicer.offset / self._offset_step))
        volume = self._document.volume
        unit = volume.length_unit if volume is not None else "units"
        self.offset_label.setText(f"{slicer.offset:+.5g} {unit}")

    def _on_window(self, window: GreyWindow) -> None:
        volume = self._document.volume
        automatic = window.low is None and window.high is None
        low, high = window.resolve(volume.value_range if volume is not None else (0.0, 1.0))
        with (
            QSignalBlocker(self.window_auto_box),
            QSignalBlocker(self.window_low_field),
            QSignalBlocker(self.window_high_field),
        ):
            self.window_auto_box.setChecked(automatic)
            self.window_low_field.setValue(low)
            self.window_high_field.setValue(high)
        self.window_low_field.setEnabled(not automatic)
        self.window_high_field.setEnabled(not automatic)

    def _window_edited(self, *_args: object) -> None:
        if self.window_auto_box.isChecked():
            window = GreyWindow()
        else:
            low, high = self.window_low_field.value(), self.window_high_field.value()
            if not low < high:
                self._on_window(self._document.settings.window)
                return
            window = GreyWindow(low=low, high=high)
        self._document.update(
            window=window, coalesce=None if self.sender() is self.window_auto_box else "window"
        )
        self._on_window(self._document.settings.window)


def default_budget_text() -> str:
    """The default memory budget in words: ``"50% of memory (11.8 GiB)"``."""
    physical = physical_memory_bytes()
    share = f"{MEMORY_BUDGET_FRACTION:.0%} of memory"
    return (
        share
        if physical is None
        else f"{share} ({physical * MEMORY_BUDGET_FRACTION / 2**30:.1f} GiB)"
    )


def text_field(placeholder: str, tooltip: str, finished: SignalInstance) -> QLineEdit:
    """A clearable line edit that emits ``finished`` with its stripped text when edited."""
    field = QLineEdit()
    field.setPlaceholderText(placeholder)
    field.setClearButtonEnabled(True)
    field.setToolTip(tooltip)
    field.editingFinished.connect(lambda: finished.emit(field.text().strip()))
    return field
