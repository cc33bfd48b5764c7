"""Phong shading constants (specification §2.2.2, docs/rendering.md)."""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from volvis.model.base import Frozen

#: Largest ambient, diffuse, specular and light intensity (the GUI offers up to 10; more only
#: saturates the colour).
MAX_COEFFICIENT = 100.0
#: A shading coefficient.
Coefficient = Annotated[float, Field(ge=0.0, le=MAX_COEFFICIENT)]


class Shading(Frozen):
    """I = Ia + Id·kd·max(0, N·L) + ks·max(0, N·H)^n, light at the eye."""

    enabled: bool = False
    ambient: Coefficient = Field(default=0.1, description="Ia")
    diffuse: Coefficient = Field(default=0.7, description="kd")
    specular: Coefficient = Field(default=0.2, description="ks")
    shininess: Annotated[float, Field(gt=0.0, le=1000.0)] = Field(default=10.0, description="n")
    light_intensity: Coefficient = Field(default=1.0, description="Id")
    two_sided: bool = Field(default=False, description="use |N·L| so inner walls are lit too")
