"""Transfer functions: the 1-D control-point curve and Levoy's 2-D triangle widgets.

The formulas are in docs/rendering.md, "Gradients and transfer functions".
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
from pydantic import Field, field_validator, model_validator

from volvis.model.base import Colour, Frozen, UnitFloat

#: Most control points of a 1-D transfer function (the largest scene must fit a PNG text chunk,
#: see ``volvis.model.scene.MAX_SCENE_JSON_BYTES``).
MAX_CONTROL_POINTS = 1024
#: Most triangle widgets of a 2-D transfer function (every sample evaluates each one).
MAX_WIDGETS = 64


class ControlPoint(Frozen):
    """One point of the 1-D transfer function: a value and its colour and opacity."""

    value: float
    r: UnitFloat = 1.0
    g: UnitFloat = 1.0
    b: UnitFloat = 1.0
    a: UnitFloat = 1.0


class TransferFunction1D(Frozen):
    """Piecewise-linear map from value to (r, g, b, a), clamped beyond the end points."""

    points: tuple[ControlPoint, ...] = Field(
        default=(ControlPoint(value=0.0, a=0.0), ControlPoint(value=255.0, a=1.0)),
        max_length=MAX_CONTROL_POINTS,
        description=f"control points sorted by value (1 to {MAX_CONTROL_POINTS})",
    )

    @field_validator("points")
    @classmethod
    def _sorted_non_empty(cls, points: tuple[ControlPoint, ...]) -> tuple[ControlPoint, ...]:
        if not points:
            raise ValueError("a 1-D transfer function needs at least one control point")
        return tuple(sorted(points, key=lambda p: p.value))

    @classmethod
    def ramp(cls, low: float, high: float) -> TransferFunction1D:
        """VolVis's default: transparent black at ``low``, opaque white at ``high``."""
        return cls(
            points=(
                ControlPoint(value=low, r=0.0, g=0.0, b=0.0, a=0.0),
                ControlPoint(value=high, r=1.0, g=1.0, b=1.0, a=1.0),
            )
        )

    def as_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """Control values ``(n,)`` and their RGBA ``(n, 4)`` as float64 arrays."""
        values = np.array([p.value for p in self.points], dtype=np.float64)
        rgba = np.array([(p.r, p.g, p.b, p.a) for p in self.points], dtype=np.float64)
        return values, rgba

    def evaluate(self, values: np.ndarray) -> np.ndarray:
        """RGBA ``(..., 4)`` of ``values`` by linear interpolation, clamped at the ends."""
        xs, rgba = self.as_arrays()
        values = np.asarray(values, dtype=np.float64)
        return np.stack([np.interp(values, xs, rgba[:, c]) for c in range(4)], axis=-1)


class TriangleWidget(Frozen):
    """Levoy's triangle in (intensity, gradient magnitude) space, with the g_base/g_min/g_max shear.

    Apex at ``(intensity, g_base)``, top edge from ``intensity ± radius`` at ``g_max``, cut off
    below ``g_min``.
    """

    intensity: float = Field(description="f_v: the value at the centre of the boundary")
    radius: Annotated[float, Field(gt=0.0)] = Field(
        description="half-width of the triangle's top edge, in value units"
    )
    opacity: UnitFloat = 0.3
    color: Colour = (0.0, 0.8, 0.6)
    g_base: Annotated[float, Field(ge=0.0)] = 0.0
    g_min: Annotated[float, Field(ge=0.0)] = 0.0
    g_max: Annotated[float, Field(gt=0.0)]

    @model_validator(mode="after")
    def _ordered(self) -> TriangleWidget:
        if not self.g_base <= self.g_min:
            raise ValueError(f"g_base ({self.g_base}) must not exceed g_min ({self.g_min})")
        if not self.g_min <= self.g_max:
            raise ValueError(f"g_min ({self.g_min}) must not exceed g_max ({self.g_max})")
        if not self.g_base < self.g_max:
            raise ValueError(f"g_max ({self.g_max}) must be larger than g_base ({self.g_base})")
        return self

    @classmethod
    def template(cls, value_max: float, gradient_max: float, **fields) -> TriangleWidget:
        """The default widget: at the VolVis template's intensity max/2, over the full gradient
        range, radius 0.35·max and opacity 0.6 in a light green (wide and opaque enough that
        surfaces show bright and whole at a step of one voxel)."""
        defaults = {
            "intensity": value_max / 2.0,
            "radius": max(0.35 * value_max, 1e-6),
            "opacity": 0.6,
            "color": (0.3, 0.95, 0.8),
            "g_base": 0.0,
            "g_min": 0.0,
            "g_max": max(gradient_max, 1e-6),
        }
        return cls(**(defaults | fields))

    def opacity_at(self, value: np.ndarray, gradient_magnitude: np.ndarray) -> np.ndarray:
        """Opacity of this widget at the given (value, |∇f|) pairs (docs/rendering.md), float64."""
        f = np.asarray(value, dtype=np.float64)
        g = np.asarray(gradient_magnitude, dtype=np.float64)
        g_rel = g - self.g_base
        r = self.radius / (self.g_max - self.g_base)
        distance = np.abs(self.intensity - f)
        inside_band = (g >= self.g_min) & (g <= self.g_max)
        with np.errstate(divide="ignore", invalid="ignore"):
            ramp = 1.0 - distance / (r * g_rel)
        alpha = np.where((g_rel > 0) & (distance <= r * g_rel), ramp, 0.0)
        alpha = np.where((g_rel == 0) & (distance == 0), 1.0, alpha)
        return self.opacity * np.where(inside_band, alpha, 0.0)


class TransferFunction2D(Frozen):
    """A set of triangle widgets; opacities combine as 1 − Π(1 − α_i), colours α-weighted."""

    widgets: tuple[TriangleWidget, ...] = Field(
        default=(),
        max_length=MAX_WIDGETS,
        description=f"the triangle widgets (at most {MAX_WIDGETS})",
    )

    def evaluate(self, value: np.ndarray, gradient_magnitude: np.ndarray) -> np.ndarray:
        """RGBA ``(..., 4)`` (colour not premultiplied) at (value, |∇f|) pairs, float64."""
        shape = np.broadcast(np.asarray(value), np.asarray(gradient_magnitude)).shape
        transparency = np.ones(shape)
        weighted = np.zeros((*shape, 3))
        total = np.zeros(shape)
        for widget in self.widgets:
            alpha = widget.opacity_at(value, gradient_magnitude)
            transparency *= 1.0 - alpha
            weighted += alpha[..., None] * np.asarray(widget.color)
            total += alpha
        with np.errstate(divide="ignore", invalid="ignore"):
            colour = np.where(total[..., None] > 0, weighted / total[..., None], 0.0)
        return np.concatenate([colour, (1.0 - transparency)[..., None]], axis=-1)


def opacity_for_step(alpha: np.ndarray, step_voxels: float) -> np.ndarray:
    """Opacity of a sample spaced ``step_voxels`` apart: ``1 − (1 − α)^step``."""
    return 1.0 - np.power(1.0 - np.asarray(alpha, dtype=np.float64), step_voxels)
