"""The controls beside the notebook's view (ipywidgets): each change is a settings change.

Mode, shading, step, presets, the 1-D transfer function's curve editor and the parameters of the
2-D transfer function's triangle widgets. A control edits the document
(:meth:`volvis.document.Document.update`), which validates the new snapshot; a value the
settings refuse (a ``g_min`` above ``g_max``) leaves the settings as they were and says why in
the status line. Sliders edit with a coalesce key of their own, so a slider's drag is one undo
step and renders as interactive frames, then the full frame after the idle pause. When the
settings change elsewhere (the view, a preset, code), the controls follow them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import ipywidgets as widgets
from pydantic import ValidationError

from volvis.analysis.presets import apply_preset
from volvis.document import Document
from volvis.io.presets import presets_for
from volvis.model.settings import MAX_STEP_VOXELS, MIN_STEP_VOXELS, RenderMode, RenderSettings
from volvis.model.transfer import TransferFunction2D, TriangleWidget
from volvis.notebook.events import GESTURES
from volvis.notebook.tf_editor import TransferFunctionEditor

#: Coalesce keys of the sliders (one undo step per slider drag).
STEP_KEY = "sampling.step"
TF2D_KEY = "tf2d.widget"
#: The preset list's first entry, which applies nothing.
NO_PRESET = "(choose a preset)"
#: The 2-D widget fields shown as sliders, in order.
TRIANGLE_FIELDS = ("intensity", "radius", "opacity", "g_base", "g_min", "g_max")
#: Width of the control column, CSS.
PANEL_WIDTH = "330px"


def colour_hex(colour: tuple[float, float, float]) -> str:
    """``#rrggbb`` of an RGB colour in [0, 1]."""
    return "#" + "".join(f"{round(255 * min(max(c, 0.0), 1.0)):02x}" for c in colour)


def hex_colour(text: str) -> tuple[float, float, float]:
    """The RGB colour in [0, 1] of ``#rrggbb``."""
    digits = text.lstrip("#")
    if len(digits) != 6:
        raise ValueError(f"expected a colour as #rrggbb, got {text!r}")
    return tuple(int(digits[i : i + 2], 16) / 255.0 for i in (0, 2, 4))  # type: ignore[return-value]


class Controls(widgets.VBox):
    """The control column of a notebook explorer.

    Parameters
    ----------
    document
        The document the controls edit; it must have a volume.
    """

    def __init__(self, document: Document) -> None:
        if document.volume is None:
            raise ValueError("the controls need a document with a volume")
        self._document = document
        self._syncing = False
        self.status = widgets.HTML(layout=widgets.Layout(min_height="1.5em"))
        """The status line: what the view shows, or why an edit was refused."""
        self.mode = widgets.Dropdown(options=[m.value for m in RenderMode], description="Mode")
        self.shading = widgets.Checkbox(description="Phong shading", indent=False)
        self.step = widgets.FloatLogSlider(
            base=2.0,
            min=max(-3.0, math.log2(MIN_STEP_VOXELS)),
            max=min(2.0, math.log2(MAX_STEP_VOXELS)),
            step=0.125,
            description="Step (vox)",
            readout_format=".3g",
        )
        self.pre_integrated = widgets.Checkbox(
            description="Pre-integrated (1-D TF)",
            tooltip="classify each segment between two samples: coarse steps keep thin TF bands",
            indent=False,
        )
        self.preset = widgets.Dropdown(description="Preset")
        self.tf1d = TransferFunctionEditor(document)
        self.triangle = widgets.Dropdown(description="2-D widget")
        self.triangle_sliders = {
            name: widgets.FloatSlider(description=name, readout_format=".3g")
            for name in TRIANGLE_FIELDS
        }
        self.triangle_colour = widgets.ColorPicker(description="colour", concise=False)
        super().__init__(
            children=self._layout(), layout=widgets.Layout(width=PANEL_WIDTH, padding="0 8px")
        )
        self._fill_presets()
        self._connect()
        self.sync()
        document.settings_changed.connect(lambda _settings, _continuous: self.sync())
        document.volume_changed.connect(lambda _volume: self._fill_presets())

    def _layout(self) -> list[widgets.Widget]:
        gestures = "<br>".join(f"<b>{gesture}</b>: {effect}" for gesture, effect in GESTURES)
        return [
            self.mode,
            self.shading,
            self.step,
            self.pre_integrated,
            self.preset,
            widgets.HTML("<b>1-D TF</b> (drag points; double click adds or removes one)"),
            self.tf1d,
            widgets.HTML("<b>2-D TF</b> (mode tf2d)"),
            self.triangle,
            *self.triangle_sliders.values(),
            self.triangle_colour,
            self.status,
            widgets.HTML(f"<small>{gestures}</small>"),
        ]

    # -- from the controls to the document ---------------------------------------------------

    def _connect(self) -> None:
        self._on_change(self.mode, lambda value: self._edit(mode=value))
        self._on_change(self.shading, self._set_shading)
        self._on_change(self.step, lambda value: self._set_sampling(STEP_KEY, step_voxels=value))
        self._on_change(
            self.pre_integrated, lambda value: self._set_sampling(None, pre_integrated=bool(value))
        )
        self._on_change(self.preset, self._apply_preset)
        self._on_change(self.triangle, lambda _index: self.sync())
        for name, slider in self.triangle_sliders.items():
            self._on_change(slider, lambda value, name=name: self._set_triangle(name, value))
        self._on_change(
            self.triangle_colour, lambda value: self._set_triangle("color", hex_colour(value))
        )

    def _on_change(self, control: widgets.ValueWidget, apply: Callable[[Any], None]) -> None:
        """Call ``apply(new value)`` when the user changes ``control`` (not while syncing)."""

        def changed(change: dict[str, Any]) -> None:
            if not self._syncing:
                apply(change["new"])

        control.observe(changed, names="value")

    def _edit(self, coalesce: str | None = None, **sections: Any) -> None:
        """Change settings sections; a value the settings refuse is reported and undone."""
        try:
            self._document.update(coalesce=coalesce, **sections)
        except (ValidationError, ValueError) as error:
            self.say(f"not applied: {_first_line(error)}", error=True)
            self.sync()

    def _set_shading(self, enabled: bool) -> None:
        shading = self._document.settings.shading.model_copy(update={"enabled": bool(enabled)})
        self._edit(shading=shading)

    def _set_sampling(self, coalesce: str | None, **fields: Any) -> None:
        sampling = self._document.settings.sampling
        self._edit(sampling={**sampling.model_dump(), **fields}, coalesce=coalesce)

    def _apply_preset(self, name: str) -> None:
        if name == NO_PRESET:
            return
        preset = next(p for p in presets_for(self._document.volume) if p.name == name)
        settings = apply_preset(self._document.settings, preset, self._document.volume)
        self._document.replace_settings(settings)
        self._syncing = True
        try:
            self.preset.value = NO_PRESET
        finally:
            self._syncing = False

    def _set_triangle(self, name: str, value: Any) -> None:
        function = self._document.settings.tf2d
        index = self.triangle.value
        if index is None or index >= len(function.widgets):
            return
        widgets_now = list(function.widgets)
        fields = {**widgets_now[index].model_dump(), name: value}
        try:
            widgets_now[index] = TriangleWidget.model_validate(fields)
        except ValidationError as error:
            self.say(f"not applied: {_first_line(error)}", error=True)
            self.sync()
            return
        self._edit(tf2d=TransferFunction2D(widgets=tuple(widgets_now)), coalesce=TF2D_KEY)

    # -- from the document to the controls ---------------------------------------------------

    def sync(self) -> None:
        """Show the document's settings in the controls (without editing anything)."""
        self._syncing = True
        try:
            settings = self._document.settings
            self.mode.value = settings.mode.value
            self.shading.value = settings.shading.enabled
            self.step.value = settings.sampling.step_voxels
            self.pre_integrated.value = settings.sampling.pre_integrated
            self._sync_triangle(settings)
        finally:
            self._syncing = False

    def _sync_triangle(self, settings: RenderSettings) -> None:
        triangles = settings.tf2d.widgets
        options = [(f"widget {i + 1} at {w.intensity:.4g}", i) for i, w in enumerate(triangles)]
        if list(self.triangle.options) != options:
            chosen = self.triangle.value
            self.triangle.options = options
            self.triangle.value = chosen if chosen is not None and chosen < len(options) else 0
        index = self.triangle.value
        present = index is not None and bool(triangles)
        for slider in (*self.triangle_sliders.values(), self.triangle_colour, self.triangle):
            slider.disabled = not present
        if not present:
            return
        triangle = triangles[index]
        for name, (low, high) in self._triangle_ranges(triangle).items():
            slider = self.triangle_sliders[name]
            _set_range(slider, low, high)
            slider.step = (high - low) / 200.0
            slider.value = getattr(triangle, name)
        self.triangle_colour.value = colour_hex(triangle.color)

    def _triangle_ranges(self, triangle: TriangleWidget) -> dict[str, tuple[float, float]]:
        """Slider ranges of a triangle's fields: the value range, the gradient's, opacity's."""
        volume = self._document.volume
        low, high = volume.value_range
        span = high - low if high > low else 1.0
        g_top = max(volume.max_gradient, triangle.g_max, 1e-6)
        return {
            "intensity": (min(low, triangle.intensity), max(high, triangle.intensity)),
            "radius": (span / 1000.0, max(span, triangle.radius)),
            "opacity": (0.0, 1.0),
            "g_base": (0.0, g_top),
            "g_min": (0.0, g_top),
            "g_max": (g_top / 1000.0, g_top),
        }

    def _fill_presets(self) -> None:
        names = [preset.name for preset in presets_for(self._document.volume)]
        self._syncing = True
        try:
            self.preset.options = [NO_PRESET, *names]
            self.preset.value = NO_PRESET
        finally:
            self._syncing = False

    def say(self, text: str, *, error: bool = False) -> None:
        """Show ``text`` in the status line (in red for an error)."""
        colour = "#c0392b" if error else "inherit"
        self.status.value = f"<span style='color:{colour}'>{_escape(text)}</span>"


def _set_range(slider: widgets.FloatSlider, low: float, high: float) -> None:
    """Give ``slider`` the range ``[low, high]`` (in the order that never inverts it)."""
    if low > slider.max:
        slider.max, slider.min = high, low
    else:
        slider.min, slider.max = low, high


def _first_line(error: Exception) -> str:
    """The first informative line of an error's message."""
    if isinstance(error, ValidationError) and error.errors():
        first = error.errors()[0]
        where = ".".join(str(part) for part in first.get("loc", ()))
        return f"{where}: {first.get('msg', error)}" if where else str(first.get("msg", error))
    return str(error).splitlines()[0]


def _escape(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
