"""Common configuration of the frozen, validated value objects."""

from __future__ import annotations

import functools
import types
import typing
from typing import Annotated, Any, get_args, get_origin

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator
from pydantic_core import PydanticCustomError

#: The number types a boolean must not stand in for (pydantic's lax mode reads True as 1).
_NUMBERS = (int, float)


class Frozen(BaseModel):
    """Base of every settings object: immutable, strict about unknown fields, JSON round trip.

    Every float field refuses NaN and ±infinity (JSON has no such numbers, so they could not be
    written back), and every number field refuses booleans, wherever the number sits (in a
    tuple, a list, a dict or a union).
    """

    model_config = ConfigDict(
        frozen=True, extra="forbid", validate_default=True, allow_inf_nan=False
    )

    @field_validator("*", mode="before")
    @classmethod
    def _no_booleans_for_numbers(cls, value: Any, info: ValidationInfo) -> Any:
        if not isinstance(value, bool | list | tuple | dict):
            return value
        annotation = _number_annotation(cls, info.field_name)
        if annotation is not None and _boolean_for_number(annotation, value):
            raise PydanticCustomError("number_type", "Input should be a number, not a boolean")
        return value


@functools.cache
def _number_annotation(model: type[BaseModel], field: str) -> Any:
    """The annotation of ``model.field`` where it names a number type anywhere, else None."""
    annotation = model.model_fields[field].annotation
    return annotation if _names_number(annotation) else None


def _names_number(annotation: Any) -> bool:
    """Whether ``annotation`` is, or is built from, ``int`` or ``float``."""
    annotation = _bare(annotation)
    return annotation in _NUMBERS or any(_names_number(a) for a in get_args(annotation))


def _bare(annotation: Any) -> Any:
    """``annotation`` without its ``Annotated[...]`` metadata."""
    return get_args(annotation)[0] if get_origin(annotation) is Annotated else annotation


def _boolean_for_number(annotation: Any, value: Any) -> bool:
    """Whether ``value``, or an item of it, is a bool where ``annotation`` expects a number."""
    annotation = _bare(annotation)
    origin, args = get_origin(annotation), tuple(_bare(a) for a in get_args(annotation))
    if origin in (typing.Union, types.UnionType):
        if isinstance(value, bool):
            return bool not in args and any(a in _NUMBERS for a in args)
        return any(_boolean_for_number(a, value) for a in args)
    if isinstance(value, bool):
        return annotation in _NUMBERS
    if isinstance(value, list | tuple) and origin in (tuple, list):
        items = args if origin is tuple and Ellipsis not in args else args[:1] * len(value)
        return any(_boolean_for_number(a, v) for a, v in zip(items, value, strict=False))
    if isinstance(value, dict) and origin is dict:
        return any(_boolean_for_number(args[1], v) for v in value.values())
    return False


#: A number in [0, 1].
UnitFloat = Annotated[float, Field(ge=0.0, le=1.0)]
#: An RGB colour with components in [0, 1].
Colour = tuple[UnitFloat, UnitFloat, UnitFloat]
