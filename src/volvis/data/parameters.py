"""A phantom builder's contract: checked parameters in, a Volume recording them out.

Each check returns the value it was given (converted) or raises a ValueError naming the parameter,
the message the CLI's ``--phantom-param`` and a scene's phantom options show.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import DTypeLike

from volvis.model import Volume
from volvis.model.memory import usable_memory_bytes
from volvis.model.volume import SUPPORTED_DTYPES

#: Most voxels a phantom may have (512³), whatever the memory: absurd sizes are refused alike
#: on every machine.
MAX_PHANTOM_VOXELS = 512**3


def check_int(name: str, value: Any, low: int, high: int) -> int:
    """Return ``value`` if it is an integer in ``[low, high]``, else raise ValueError."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    if not low <= value <= high:
        raise ValueError(f"{name} must be in [{low}, {high}], got {value}")
    return int(value)


def check_float(name: str, value: Any, low: float, high: float, *, open_low: bool = False) -> float:
    """Return ``value`` as float if it is finite and in ``[low, high]`` (``(low, high]``)."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ValueError(f"{name} must be a number, got {value!r}")
    number = float(value)
    below = number <= low if open_low else number < low
    if not math.isfinite(number) or below or number > high:
        bracket = "(" if open_low else "["
        raise ValueError(f"{name} must be in {bracket}{low}, {high}], got {value}")
    return number


def check_sequence(name: str, value: Any) -> tuple:
    """Return ``value`` as a tuple if it is a sequence (not a string), else raise ValueError."""
    if isinstance(value, str | bytes) or not hasattr(value, "__len__"):
        raise ValueError(f"{name} must be a sequence, got {value!r}")
    return tuple(value)


def check_dtype(dtype: DTypeLike) -> np.dtype:
    """Return ``dtype`` as a supported volume dtype, else raise ValueError."""
    try:
        resolved = np.dtype(dtype)
    except TypeError as error:
        raise ValueError(f"dtype {dtype!r} is not a NumPy dtype") from error
    if resolved not in SUPPORTED_DTYPES:
        names = ", ".join(str(d) for d in SUPPORTED_DTYPES)
        raise ValueError(f"dtype {resolved} is not supported for volumes (use one of {names})")
    return resolved


def check_fits(name: str, value: float, dtype: np.dtype) -> None:
    """Raise ValueError if ``value`` cannot be stored in ``dtype``."""
    if np.issubdtype(dtype, np.integer):
        info = np.iinfo(dtype)
        if not info.min <= value <= info.max:
            raise ValueError(f"{name} {value} does not fit {dtype} [{info.min}, {info.max}]")


def check_grid(shape_xyz: Sequence[int], work_bytes_per_voxel: int) -> None:
    """Raise ValueError, before anything is allocated, for a grid of more than
    :data:`MAX_PHANTOM_VOXELS` or whose building needs more memory than is free now.

    Parameters
    ----------
    shape_xyz
        Voxels along (x, y, z).
    work_bytes_per_voxel
        Peak memory of the builder per voxel (its temporaries included), bytes.
    """
    voxels = math.prod(int(s) for s in shape_xyz)
    dims = "×".join(str(int(s)) for s in shape_xyz)
    if voxels > MAX_PHANTOM_VOXELS:
        raise ValueError(
            f"a phantom of {dims} voxels is too large: at most {MAX_PHANTOM_VOXELS:,} voxels"
        )
    needed, usable = voxels * work_bytes_per_voxel, usable_memory_bytes()
    if usable is not None and needed > usable:
        raise ValueError(
            f"a phantom of {dims} voxels needs about {needed:,} bytes to build, more than the "
            f"{usable:,} bytes of memory free now"
        )


def phantom_volume(
    name: str,
    data: np.ndarray,
    params: dict[str, Any],
    *,
    spacing: tuple[float, float, float] = (1.0, 1.0, 1.0),
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> Volume:
    """Wrap ``data`` as a phantom Volume with the standard metadata."""
    metadata = {"format": "phantom", "phantom": name, **params}
    return Volume(data=data, spacing=spacing, origin=origin, name=name, metadata=metadata)
