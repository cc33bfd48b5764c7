"""Phong shading constants (specification §2.2.2, docs/rendering.md)."""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from volvis.model.base import Frozen

NonNegative = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]


class Shading(Frozen):
    """I = Ia + Id·kd·max(0, N·L) + ks·max(0, N·H)^n, light at the eye."""

    enabled: bool = False
    ambient: NonNegative = Field(default=0.1, description="Ia")
    diffuse: NonNegative = Field(default=0.7, description="kd")
    specular: NonNegative = Field(default=0.2, description="ks")
    shininess: Annotated[float, Field(gt=0.0, le=1000.0)] = Field(default=10.0, description="n")
    light_intensity: NonNegative = Field(default=1.0, description="Id")
    two_sided: bool = Field(default=False, description="use |N·L| so inner walls are lit too")
