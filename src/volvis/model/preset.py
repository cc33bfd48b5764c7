"""A transfer-function preset: a named 1-D or 2-D transfer function, its units, optional shading.

The units say on which volumes the values mean something: Hounsfield units (CT data only), the
data's own values (any volume, as they stand) or fractions of a volume's value range (any
volume, stretched to its minimum..maximum). A 2-D preset's widgets take their intensity and
radius in those units and their gradient magnitudes (``g_base``, ``g_min``, ``g_max``) as
fractions of the volume's largest gradient magnitude, so they fit any spacing and scale.
"""

from __future__ import annotations

from enum import StrEnum

from pydantic import Field, model_validator

from volvis.model.base import Frozen
from volvis.model.shading import Shading
from volvis.model.transfer import TransferFunction1D, TransferFunction2D


class PresetUnits(StrEnum):
    """What the control points' values are measured in."""

    HOUNSFIELD = "HU"
    """Hounsfield units: only for CT data (air −1000, water 0)."""
    VALUE = "value"
    """The data's own values, whatever they are."""
    RANGE = "range"
    """Fractions of a volume's value range: 0 is its minimum, 1 its maximum."""


class Preset(Frozen):
    """A named 1-D or 2-D transfer function with the units of its values and, optionally,
    shading."""

    name: str = Field(min_length=1, description="the name it is listed and chosen by")
    units: PresetUnits = PresetUnits.VALUE
    tf1d: TransferFunction1D | None = Field(default=None, description="the 1-D function")
    tf2d: TransferFunction2D | None = Field(
        default=None,
        description="the 2-D function; gradient magnitudes as fractions of the volume's largest",
    )
    shading: Shading | None = Field(
        default=None, description="shading constants applied with it (None: keep the current)"
    )
    description: str = ""

    @model_validator(mode="after")
    def _has_a_function(self) -> Preset:
        if self.tf1d is None and self.tf2d is None:
            raise ValueError(f"preset {self.name!r} needs a 1-D or a 2-D transfer function")
        return self
