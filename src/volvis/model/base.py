"""Common configuration of the frozen, validated value objects."""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field


class Frozen(BaseModel):
    """Base of every settings object: immutable, strict about unknown fields, JSON round trip."""

    model_config = ConfigDict(frozen=True, extra="forbid", validate_default=True)


#: A number in [0, 1].
UnitFloat = Annotated[float, Field(ge=0.0, le=1.0)]
#: An RGB colour with components in [0, 1].
Colour = tuple[UnitFloat, UnitFloat, UnitFloat]
