"""A transfer-function preset: a named 1-D transfer function, its units and optional shading.

The units say on which volumes the control points mean something: Hounsfield units (CT data
only), the data's own values (any volume, as they stand) or fractions of a volume's value
range (any volume, stretched to its minimum..maximum).
"""

from __future__ import annotations

from enum import StrEnum

from pydantic import Field

from volvis.model.base import Frozen
from volvis.model.shading import Shading
from volvis.model.transfer import TransferFunction1D


class PresetUnits(StrEnum):
    """What the control points' values are measured in."""

    HOUNSFIELD = "HU"
    """Hounsfield units: only for CT data (air −1000, water 0)."""
    VALUE = "value"
    """The data's own values, whatever they are."""
    RANGE = "range"
    """Fractions of a volume's value range: 0 is its minimum, 1 its maximum."""


class Preset(Frozen):
    """A named 1-D transfer function with the units of its values and, optionally, shading."""

    name: str = Field(min_length=1, description="the name it is listed and chosen by")
    units: PresetUnits = PresetUnits.VALUE
    tf1d: TransferFunction1D
    shading: Shading | None = Field(
        default=None, description="shading constants applied with it (None: keep the current)"
    )
    description: str = ""
