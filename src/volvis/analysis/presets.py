"""The built-in transfer-function presets, which volume each one fits, and a volume's first TFs.

CT presets are in Hounsfield units and fit only data detected as HU (:func:`is_hounsfield`);
the MR and generic presets are in fractions of the value range (MR intensities have no fixed
scale) and fit any volume. A maximum intensity projection is not a transfer function: volvis
has it as a render mode (``--mode mip`` with the grey window), so there is no "MIP" preset; a
TF that imitates one (Slicer's CT-MIP: white, opacity rising with the value) composites front
to back, so a dense part in front hides a denser one behind. The 2-D presets are Levoy triangle
widgets on the (value, |∇f|) arches of material boundaries; applying one switches to the 2-D
mode. A volume is first shown (:func:`first_transfer_functions`) with the CT presets
:data:`FIRST_CT` and :data:`FIRST_CT_2D` when it is CT, else with the automatic 1-D TF.
"""

from __future__ import annotations

import numpy as np

from volvis.analysis.auto_tf import auto_tf1d
from volvis.analysis.histograms import JointHistogram
from volvis.model import (
    ControlPoint,
    RenderMode,
    RenderSettings,
    Shading,
    TransferFunction1D,
    TransferFunction2D,
    TriangleWidget,
    Volume,
)
from volvis.model.preset import Preset, PresetUnits

#: Values below this, together with a maximum above :data:`HU_BONE`, look like Hounsfield units.
HU_AIR = -500.0
HU_BONE = 300.0

#: Slicer's shading of its CT presets: shaded surfaces with a little gloss.
CT_SHADING = Shading(enabled=True, ambient=0.1, diffuse=0.9, specular=0.2, shininess=10.0)

#: Colours of the CT presets.
SKIN = (0.93, 0.7, 0.58)
BONE = (0.96, 0.92, 0.82)
WHITE = (1.0, 1.0, 1.0)
FLESH = (0.85, 0.45, 0.35)
MUSCLE = (0.75, 0.2, 0.15)
BLOOD = (0.85, 0.1, 0.1)
LUNG = (0.95, 0.65, 0.6)
CONTRAST = (0.8, 0.25, 0.2)


class PresetMismatch(ValueError):
    """A preset whose units do not fit the volume (a CT preset on data that is not HU)."""


def _curve(*rows: tuple[float, tuple[float, float, float], float]) -> TransferFunction1D:
    """A function of ``(value, (r, g, b), opacity)`` rows."""
    return TransferFunction1D(
        points=tuple(ControlPoint(value=v, r=c[0], g=c[1], b=c[2], a=a) for v, c, a in rows)
    )


def _ct(name: str, description: str, *rows) -> Preset:
    return Preset(
        name=name,
        units=PresetUnits.HOUNSFIELD,
        tf1d=_curve(*rows),
        shading=CT_SHADING,
        description=description,
    )


def _boundary(
    name: str,
    units: PresetUnits,
    description: str,
    colour: tuple[float, float, float],
    opacity: float,
    value: float,
    radius: float,
    g_band: tuple[float, float],
) -> Preset:
    """A 2-D preset of one triangle widget: apex at ``value``, half-width ``radius`` at the top
    of the gradient band ``g_band`` (fractions of the largest gradient magnitude), shaded."""
    widget = TriangleWidget(
        intensity=value,
        radius=radius,
        opacity=opacity,
        color=colour,
        g_min=g_band[0],
        g_max=g_band[1],
    )
    return Preset(
        name=name,
        units=units,
        tf2d=TransferFunction2D(widgets=(widget,)),
        shading=CT_SHADING,
        description=description,
    )


#: The built-in presets, in the order they are listed.
BUILT_IN: tuple[Preset, ...] = (
    Preset(
        name="Grey ramp",
        units=PresetUnits.RANGE,
        tf1d=TransferFunction1D.ramp(0.0, 1.0),
        description="VolVis's default: transparent black at the minimum, opaque white at the "
        "maximum",
    ),
    Preset(
        name="MR: default",
        units=PresetUnits.RANGE,
        tf1d=_curve(
            (0.0, (0.0, 0.0, 0.0), 0.0),
            (0.02, (0.17, 0.0, 0.0), 0.0),
            (0.04, (0.4, 0.15, 0.08), 0.15),
            (0.12, (0.78, 0.61, 0.38), 0.3),
            (0.21, (0.85, 0.84, 0.79), 0.375),
            (1.0, WHITE, 0.5),
        ),
        description="brown to white over the value range (the shape of Slicer's MR-Default)",
    ),
    _ct(
        "CT: skin",
        "the skin surface, bone beneath",
        (-700.0, SKIN, 0.0),
        (-400.0, SKIN, 0.3),
        (150.0, SKIN, 0.3),
        (400.0, BONE, 0.8),
        (1200.0, WHITE, 0.9),
    ),
    _ct(
        "CT: bone",
        "bone only (above 150 HU)",
        (150.0, BONE, 0.0),
        (400.0, BONE, 0.5),
        (1000.0, WHITE, 0.9),
    ),
    _ct(
        "CT: soft tissue",
        "organs and muscle (0..150 HU) faint, fat fainter, bone opaque",
        (-150.0, SKIN, 0.0),
        (-70.0, SKIN, 0.01),
        (-20.0, FLESH, 0.0),
        (20.0, FLESH, 0.02),
        (80.0, FLESH, 0.08),
        (150.0, FLESH, 0.05),
        (300.0, BONE, 0.6),
        (1000.0, WHITE, 0.9),
    ),
    _ct(
        "CT: muscle",
        "muscle (about 40 HU) as a red tent, bone faint",
        (-20.0, MUSCLE, 0.0),
        (45.0, MUSCLE, 0.25),
        (110.0, MUSCLE, 0.0),
        (200.0, BONE, 0.0),
        (500.0, BONE, 0.2),
        (1200.0, WHITE, 0.3),
    ),
    _ct(
        "CT: bone and contrast",
        "bone white, contrast-filled organs and vessels (150..300 HU: kidneys, aorta) red; "
        "skin, fat and the table transparent",
        (150.0, CONTRAST, 0.0),
        (220.0, CONTRAST, 0.12),
        (300.0, (0.9, 0.5, 0.4), 0.45),
        (600.0, BONE, 0.75),
        (1200.0, WHITE, 0.9),
    ),
    _ct(
        "CT: lung",
        "lung tissue (−900..−500 HU) faint pink; the air in the airways transparent",
        (-950.0, LUNG, 0.0),
        (-850.0, LUNG, 0.03),
        (-550.0, LUNG, 0.03),
        (-450.0, LUNG, 0.0),
    ),
    _ct(
        "CT: vessels (contrast)",
        "contrast-filled vessels (150..450 HU) red, bone above them white",
        (100.0, BLOOD, 0.0),
        (180.0, BLOOD, 0.3),
        (350.0, (0.95, 0.35, 0.25), 0.6),
        (500.0, BONE, 0.7),
        (1200.0, WHITE, 0.85),
    ),
    _boundary(
        "CT: bone boundary (2-D)",
        PresetUnits.HOUNSFIELD,
        "the surface of bone: its boundary with soft tissue (about 500 HU, steep gradients)",
        BONE,
        0.8,
        500.0,
        400.0,
        (0.08, 0.6),
    ),
    _boundary(
        "CT: soft-tissue boundary (2-D)",
        PresetUnits.HOUNSFIELD,
        "organ and muscle surfaces against fat and air (about 60 HU), translucent",
        FLESH,
        0.3,
        60.0,
        100.0,
        (0.05, 0.3),
    ),
    _boundary(
        "Boundaries (2-D)",
        PresetUnits.RANGE,
        "every boundary between materials: the steeper its gradient, the wider its range of values",
        (0.9, 0.9, 0.85),
        0.6,
        0.5,
        0.5,
        (0.05, 1.0),
    ),
)

#: The presets a CT volume is first shown with: 1-D (the composite mode) and 2-D.
FIRST_CT = "CT: bone and contrast"
FIRST_CT_2D = "CT: bone boundary (2-D)"


def is_hounsfield(volume: Volume) -> bool:
    """Whether the values are Hounsfield units.

    A reader's modality decides where it gives one (a DICOM series: ``CT``, read with its
    rescale applied); without one the value range decides: air below −500 and bone above 300.
    """
    modality = str(volume.metadata.get("modality", "")).upper()
    if modality:
        return modality == "CT"
    low, high = volume.value_range
    return low <= HU_AIR and high >= HU_BONE


def fits(preset: Preset, volume: Volume) -> bool:
    """Whether the preset's units fit the volume: HU presets only on HU data."""
    return preset.units != PresetUnits.HOUNSFIELD or is_hounsfield(volume)


def cut_to(function: TransferFunction1D, low: float, high: float) -> TransferFunction1D:
    """``function`` cut to ``[low, high]`` and closed there by its values at the ends.

    The same colours and opacities at every value in the range; the editor's axis stays on it.
    """
    inner = tuple(p for p in function.points if low < p.value < high)
    first, last = (
        ControlPoint(value=v, **dict(zip("rgba", function.evaluate(np.array([v]))[0], strict=True)))
        for v in (low, high)
    )
    return TransferFunction1D(points=(first, *inner, last))


def _check_fits(preset: Preset, volume: Volume) -> None:
    """A :class:`PresetMismatch` unless the preset's units fit ``volume``."""
    if not fits(preset, volume):
        low, high = volume.value_range
        raise PresetMismatch(
            f"preset {preset.name!r} is in Hounsfield units, but {volume.name} does not look "
            f"like CT (values {low:g}..{high:g}; HU data is a CT series or has air below "
            f"{HU_AIR:g} and bone above {HU_BONE:g})"
        )


def _value_scale(preset: Preset, volume: Volume) -> tuple[float, float]:
    """``(offset, factor)`` turning the preset's values into the volume's: ``offset + factor·v``."""
    if preset.units != PresetUnits.RANGE:
        return 0.0, 1.0
    low, high = volume.value_range
    return low, high - low if high > low else 1.0


def transfer_function(preset: Preset, volume: Volume) -> TransferFunction1D:
    """The preset's 1-D function on ``volume``'s values, cut to its value range.

    Raises
    ------
    PresetMismatch
        The preset is in Hounsfield units and the volume does not look like CT.
    ValueError
        The preset has no 1-D function.
    """
    _check_fits(preset, volume)
    if preset.tf1d is None:
        raise ValueError(f"preset {preset.name!r} has no 1-D transfer function")
    offset, factor = _value_scale(preset, volume)
    function = TransferFunction1D(
        points=tuple(
            p.model_copy(update={"value": offset + p.value * factor}) for p in preset.tf1d.points
        )
    )
    return cut_to(function, *volume.value_range)


def transfer_function_2d(preset: Preset, volume: Volume) -> TransferFunction2D:
    """The preset's 2-D widgets on ``volume``: values in its units, gradient magnitudes scaled
    by the volume's largest (computes the gradient volume if needed).

    Raises
    ------
    PresetMismatch
        The preset is in Hounsfield units and the volume does not look like CT.
    ValueError
        The preset has no 2-D function.
    """
    _check_fits(preset, volume)
    if preset.tf2d is None:
        raise ValueError(f"preset {preset.name!r} has no 2-D transfer function")
    offset, factor = _value_scale(preset, volume)
    g_max = max(volume.max_gradient, 1e-6)
    return TransferFunction2D(
        widgets=tuple(
            w.model_copy(
                update={
                    "intensity": offset + w.intensity * factor,
                    "radius": w.radius * factor,
                    "g_base": w.g_base * g_max,
                    "g_min": w.g_min * g_max,
                    "g_max": w.g_max * g_max,
                }
            )
            for w in preset.tf2d.widgets
        )
    )


def apply_preset(settings: RenderSettings, preset: Preset, volume: Volume) -> RenderSettings:
    """``settings`` with the preset's transfer functions (and shading, where it has one); a
    preset with a 2-D function also switches to the 2-D mode, where it shows."""
    update: dict[str, object] = {}
    if preset.tf1d is not None:
        update["tf1d"] = transfer_function(preset, volume)
    if preset.tf2d is not None:
        update |= {"tf2d": transfer_function_2d(preset, volume), "mode": RenderMode.TF2D}
    if preset.shading is not None:
        update["shading"] = preset.shading
    return settings.model_copy(update=update)


def built_in(name: str) -> Preset:
    """The built-in preset called ``name`` (a ``KeyError`` if there is none)."""
    return {preset.name: preset for preset in BUILT_IN}[name]


def first_transfer_functions(
    settings: RenderSettings, volume: Volume, joint: JointHistogram | None = None
) -> RenderSettings:
    """``settings`` with the transfer functions ``volume`` is first shown with (the mode kept).

    CT data (:func:`is_hounsfield`) gets the presets :data:`FIRST_CT` (1-D, with its shading)
    and :data:`FIRST_CT_2D` (2-D); other data the automatic 1-D TF
    (:func:`~volvis.analysis.auto_tf.auto_tf1d`, on ``joint`` if given), which shows its
    materials, shaded (unshaded, pig8's outer material was a flat white silhouette; shaded, the
    flowers on its surface show).
    """
    if not is_hounsfield(volume):
        shading = settings.shading.model_copy(update={"enabled": True})
        return settings.model_copy(update={"tf1d": auto_tf1d(volume, joint), "shading": shading})
    first = built_in(FIRST_CT)
    return settings.model_copy(
        update={
            "tf1d": transfer_function(first, volume),
            "tf2d": transfer_function_2d(built_in(FIRST_CT_2D), volume),
            "shading": first.shading,
        }
    )
